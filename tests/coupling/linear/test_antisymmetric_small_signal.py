"""The trimmed swept flying wing's antisymmetric small signal: the nonlinear plant against the
linear model about the same trim under an aileron doublet (studies/sfw_small_signal_anti.py).

Findings, each a test below:

* down to 1e-4 rad the aileron doublet's plant-minus-linear differences fall with the
  amplitude (4 x 8, 30 m/s trim: 0.0001-0.0009 % of the linear peaks at 1e-3 and 1e-4 rad,
  the study); below, a floor of 0.02-0.10 % at 1e-5 and 1e-6 rad, exactly odd in the amplitude
  (a first-order difference), is the plant's Biot-Savart cut-off: a target within
  ``aero.vortex_cutoff`` (1e-6 of the chord) of a segment's line gets zero velocity.  The
  chordwise segments of an undeflected flap's lattice columns are collinear, and a flap
  deflection of ``beta`` moves the aft ones off the forward ones' lines by ``beta`` times their
  distance from the hinge -- under the cut-off for ``beta`` below about 1e-5 rad, where the
  plant's map is flat, while the linear model has the smooth field's slope (the limit on the
  line, :mod:`aeroctrl.aero.linear_kernels`), which the plant follows above the cut-off.  With a
  1e-10 cut-off the floor goes (the same doublets 0.00005-0.003 %); the elevator of the
  symmetric study never showed it because the trim deflects it;
* the 45 m/s antisymmetric root's growth on the plant (+1.00 1/s) against its eigenvalue
  (+0.684 1/s) was the measure, not the plant: the roll rate's amplitude at the root's
  frequency in 0.4 s windows grows at +1.000 1/s in the linear model's own response too (a
  decaying root 2.9 Hz away with 5.6 times its residue leaking into the fit); the plant's and
  the linear model's roll rates after the same pulse differ by 0.08 % of the peak over 3.8 s,
  their window amplitudes' log ratio has a slope of 0.001 1/s (the study).
"""

from __future__ import annotations

import numpy as np
import pytest

from aeroctrl import load_case
from aeroctrl.aero.kernels import segment_velocity
from aeroctrl.aero.linear_kernels import _segment_jacobian
from aeroctrl.coupling import LinearSettings, NonlinearPlant, PlantSettings, build_linear
from aeroctrl.workflows import free_flight as ff

TIGHT = {"tolerance": 1e-10, "fsi_tolerance": 1e-8, "fsi_near_wake_rows": None,
         "fsi_far_wake_precision": "double", "fsi_max_iterations": 60,
         "fsi_nonconvergence": "warn"}
COARSE = {"aero.chordwise_panels": 4, "aero.spanwise_panels": 4, "aero.wake_chords": 6.0,
          "flight.gravity": True}
OUTS = ("roll_rate", "attitude_x")
STEPS = 30  # the doublet (20 samples) and 10 more
AILERON = 0  # the "inner" (antisymmetric) pair: inputs (inner, outer)


def test_cut_off_makes_the_velocity_flat_where_the_smooth_field_has_a_slope():
    """A unit segment from the origin along x and a target beside its line's extension at
    ``(1.5, 0, d)`` (the midpoint of a collinear neighbour moved by ``d``): the smooth field is
    ``u_y = -s d`` with ``s = |1/|r2|^2 - 1/|r1|^2| / (8 pi |r0|) = (4 - 1/2.25) / (8 pi)``
    (the linear kernel's limit on the line, which it returns at ``d = 0``); the nonlinear
    kernel returns it to 1e-5 relative at ``d`` = 1e2 and 1e3 cut-offs (the next term is
    ``O(d^2)``: measured 3.3e-6 at 1e3) and exactly zero within the cut-off."""
    cut = 1e-6
    s = (4.0 - 1.0 / 2.25) / (8.0 * np.pi)
    jac = _segment_jacobian(1.5, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, cut * cut)
    assert jac[6] == pytest.approx(s, rel=1e-14)
    for d in (1e2 * cut, 1e3 * cut):
        u = segment_velocity(1.5, 0.0, d, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, cut * cut)
        assert u[0] == 0.0 and u[2] == 0.0
        assert u[1] == pytest.approx(-s * d, rel=1e-5)
    for d in (0.5 * cut, 0.99 * cut):
        assert segment_velocity(1.5, 0.0, d, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, cut * cut) \
            == (0.0, 0.0, 0.0)


def _doublet_difference(cutoff: float | None, amp: float) -> np.ndarray:
    """Largest plant-minus-linear roll rate and bank angle over :data:`STEPS` samples of an
    aileron doublet of ``amp`` rad, as fractions of the linear peaks (plant tightened, its
    unforced drift subtracted), at 4 x 4 panels trimmed at 30 m/s."""
    over = COARSE if cutoff is None else {**COARSE, "aero.vortex_cutoff": cutoff}
    lin = build_linear(load_case("models/swept_flying_wing.toml", over),
                       LinearSettings(n_modes=4, gust=False))
    sysd = lin.physical(newmark_damping=0.0, sparse=False)
    cols = [list(sysd.output_names).index(o) for o in OUTS]
    settings = PlantSettings(outputs=OUTS, **TIGHT)
    held = NonlinearPlant(lin.system, settings, reference=lin.trim).run(STEPS)
    _assert_fsi_converged(held, settings)
    u = np.zeros((STEPS, 2))
    u[:10, AILERON], u[10:20, AILERON] = amp, -amp
    w = np.zeros((STEPS + 1, sysd.n_inputs))
    w[1:, :2] = u  # the command at sample n is the linear model's input w[n+1]
    y_lin = sysd.simulate(w)[0][:, cols]
    run = NonlinearPlant(lin.system, settings, reference=lin.trim).run(STEPS, u)
    _assert_fsi_converged(run, settings)
    y = run["y"] - held["y"]
    return np.abs(y - y_lin).max(axis=0) / np.abs(y_lin).max(axis=0)


def _assert_fsi_converged(run: dict, settings: PlantSettings) -> None:
    """Every step's interface loads converged: the final relative residual of each step at or
    below ``fsi_tolerance`` (``fsi_nonconvergence = "warn"`` only lets an unconverged run
    finish, so that this names its residual instead of a bare ConvergenceError)."""
    res = run["fsi_residual"]
    assert res.shape == (STEPS,)
    assert res.max() <= settings.fsi_tolerance, (res.max(), int(res.argmax()))


def test_aileron_small_signal_floor_is_the_vortex_cut_off():
    """Aileron doublet of 1e-6 rad at 4 x 4 panels, every step's FSI converged to its
    tolerance: with a 1e-10 cut-off the roll rate and bank angle differ from the linear
    model's by less than 1e-4 of their peaks (measured 1.1e-5 / 2.6e-6; at 1e-4 rad both are
    1.3e-6 / 2.2e-7); with the case's cut-off (1e-6 of the chord) by less than 3e-3
    (measured 1.0e-3 / 6.4e-4, a characterisation of the cut-off's floor: a flap offset of
    ~1e-7 m is under the cut-off, the kernel flat there as the test above shows; the bound is
    on what matters, the small signal's agreement, and holds if the floor goes)."""
    assert _doublet_difference(None, 1e-6).max() < 3e-3
    assert _doublet_difference(1e-10, 1e-6).max() < 1e-4


def test_window_fit_bias_is_common_to_plant_and_linear():
    """Two signals with the 45 m/s root pair of the 4 x 8 model (35.26 Hz growing, 38.14 Hz at
    -1.878 1/s, 40x larger at the start), the growing root's rate 0.684 and 0.704 1/s.  The
    window fit at the root's frequency alone (0.4 s windows, the measure of
    ``sfw_bff_aileron.py``) is biased by the decaying root's leakage (characterisation, not
    asserted: measured -0.18 1/s; 0.6 s windows +0.24, 0.8 s -0.13), but the log slope of the
    ratio of the two signals' window amplitudes is their rates' difference, 0.02 1/s, to
    5e-3 1/s (the leakage nearly the same in both; measured error 2.7e-3): a rate difference
    of 0.3 1/s cannot hide in it.  Fitting the decaying root too in 0.8 s windows (the study's
    second measure) recovers the rate itself within 0.05 1/s (measured -0.025; the rest is the
    amplitudes' change within a window, which the constant-amplitude columns do not model)."""
    dt = 1.15 / (4 * 45.0)  # the 4 x 8 lattice's sample time at 45 m/s (s)
    t = np.arange(601) * dt
    decaying = 40.0 * np.exp(-1.878 * t) * np.cos(2 * np.pi * 38.144 * t + 1.5)

    def signal(rate: float) -> np.ndarray:
        return np.exp(rate * t) * np.cos(2 * np.pi * 35.26 * t) + decaying

    w_a = ff.window_amplitudes(t, signal(0.684), [35.26], 0.4)
    w_b = ff.window_amplitudes(t, signal(0.704), [35.26], 0.4)
    ratio = np.column_stack([w_a[:, 0], w_b[:, 1] / w_a[:, 1]])
    assert ff.window_growth(ratio) == pytest.approx(0.02, abs=5e-3)
    both = ff.window_amplitudes(t, signal(0.684), [35.26, 38.144], 0.8)
    assert ff.window_growth(both) == pytest.approx(0.684, abs=0.05)
