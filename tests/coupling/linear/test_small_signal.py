"""The trimmed swept flying wing's small-signal limit: the nonlinear plant against the linear
model about the same trim as the input tends to zero (studies/sfw_small_signal.py).

Case: the swept flying wing at 4 x 8 panels, 6-chord wake, 30 m/s, trimmed with gravity (as in
tests/coupling/test_trim_flight.py); the plant tightened so its own convergence error is far
below the response (beam tolerance 1e-10, FSI tolerance 1e-6 relative to the step's deviation,
every wake row in double precision on every sub-iteration) and its unforced trim drift
subtracted.  Every step must converge (``fsi_nonconvergence = "raise"``): at 1e-5 amplitude
the relative FSI residual stalls at a round-off floor (multiples of 3.6e-9, 1.4e-8 ... 2e-7
once converged, with isolated excursions to 5e-7 and 1.5e-6), so the former 1e-8 left step
36 (and with Prescott OpenBLAS step 40) unconverged after 60 sub-iterations, an iteration
path that depended on round-off; 1e-6 is five times the floor's band and is reached on the
geometric descent (about ten-fold per sub-iteration) before it, after 13-24 sub-iterations.
Every measured difference below moved by less than 1 % of its bound with it.  Findings,
each a test below:

* the tip displacement channel had a 0.59 % floor at every amplitude: the plant defines it in
  the reference attitude's axes (``C_GA,ref (R_tip - R_tip,ref)``, z row), the linear model
  took the A-frame ``dz_A`` (a first-order difference of ``1 - cos(alpha)`` and
  ``sin(alpha) dx_A``); the linear output row is now the plant's definition;
* the plant convects its wake with the whole atmosphere, so a gust lifts the wake vertices; the
  linear model's wake-vertex states now carry that lift (one gust state per carried vertex);
* what is left of the gust floor is the gust delay line's linear interpolation in the delay, a
  linear-model discretisation of the input: at most ``(V dt)^2 (2 pi / L)^2 / 16`` of the gust
  amplitude for a '1 - cos' gust of length ``L`` (0.20 % at 10 m), falling as ``1/L^2``;
  the cubic delay line (``gust_interpolation = "cubic"``) closes it to 0.002-0.005 %;
* the doublet's former floor (0.04-0.06 % at every amplitude) was two first-order terms of
  the flap's deflection the linear model about a trim left out: the wake shed from the
  deflected flap's trailing edge and the trim's forces at the moved flap vertices; with them
  (now in :func:`aeroctrl.coupling.linear.coupled.physical_model`, tested against the
  nonlinear operators in test_flap_terms.py) the doublet's differences scale with the
  amplitude (0.0002-0.0006 % at 1e-5 rad).
"""

from __future__ import annotations

import numpy as np
import pytest

from aeroctrl import load_case
from aeroctrl.aero.gusts import gust_input, one_minus_cos
from aeroctrl.coupling import LinearSettings, NonlinearPlant, PlantSettings, build_linear
from aeroctrl.coupling.linear.coupled import physical_state_slices

from ..test_trim_flight import CASE, COARSE, ELEVATOR, LINEAR_OUTS, PLANT_OUTS

TIGHT = {"tolerance": 1e-10, "fsi_tolerance": 1e-6, "fsi_near_wake_rows": None,
         "fsi_far_wake_precision": "double", "fsi_max_iterations": 60,
         "fsi_nonconvergence": "raise"}
STEPS = 40  # 0.38 s: the doublet (20 samples) and the short period's first swing
AMP = 1e-5  # rad, w/V: three decades below the 1e-2 where nonlinearity shows (study)


@pytest.fixture(scope="module")
def linear():
    return build_linear(load_case(CASE, COARSE), LinearSettings(n_modes=4, gust=True))


@pytest.fixture(scope="module")
def model(linear):
    return linear.physical(newmark_damping=0.0, sparse=False)


def _wake_rel(plant: NonlinearPlant) -> np.ndarray:
    """Plant wake vertices relative to the A origin (m, G): ``(Kzw, 3)``."""
    st = plant.state
    return np.asarray(st.aero.wake, float) - np.asarray(st.beam.origin, float)


def _run(linear, case, kind: str | None, length: float = 10.0, amp: float = AMP) -> dict:
    """Plant outputs ``(STEPS + 1, 6)`` and wakes relative to A ``(STEPS + 1, Kzw, 3)``
    under nothing, an elevator doublet or a '1 - cos' gust (amplitude ``amp``, rad or
    ``w/V``), and the linear inputs."""
    settings = PlantSettings(outputs=PLANT_OUTS, **TIGHT)
    w = np.zeros((STEPS + 1, 3))
    u = np.zeros((STEPS, 2))
    if kind == "gust":
        x_ref = float(linear.gust.x_ref)
        gust = one_minus_cos(amp * case.flight.velocity, length, front=x_ref)
        w[:, 2] = gust_input(case, STEPS, x_ref, gust)
        plant = NonlinearPlant.from_case(case, settings, gust=gust, reference=linear.trim)
    else:
        if kind == "doublet":
            u[:10, ELEVATOR], u[10:20, ELEVATOR] = amp, -amp
            w[1:, :2] = u  # the command at sample n is the linear model's input w[n+1]
        plant = NonlinearPlant(linear.system, settings, reference=linear.trim)
    ys, wakes = [plant.output()], [_wake_rel(plant)]
    for k in range(STEPS):
        ys.append(plant.step(u[k]))
        wakes.append(_wake_rel(plant))
    return {"y": np.array(ys), "wake": np.array(wakes), "w": w}


@pytest.fixture(scope="module")
def case():
    return load_case(CASE, COARSE)


@pytest.fixture(scope="module")
def hold(linear, case):
    return _run(linear, case, None)


@pytest.fixture(scope="module")
def doublet(linear, case):
    return _run(linear, case, "doublet")


@pytest.fixture(scope="module")
def doublet_1e4(linear, case):
    return _run(linear, case, "doublet", amp=10 * AMP)


@pytest.fixture(scope="module")
def gust(linear, case):
    return _run(linear, case, "gust")


def _relative(run, hold, model):
    cols = [list(model.output_names).index(o) for o in LINEAR_OUTS]
    y_lin, x_lin = model.simulate(run["w"])
    y = run["y"] - hold["y"]
    return np.abs(y - y_lin[:, cols]).max(axis=0) / np.abs(y_lin[:, cols]).max(axis=0), x_lin


def test_doublet_difference_scales_with_the_amplitude(linear, model, doublet, doublet_1e4,
                                                       hold):
    """A 1e-5 rad elevator doublet: every channel within 2e-5 of its linear peak (measured
    1.7e-6 ... 6.4e-6 over these 40 steps; the former floor without the flap's two terms was
    3.7e-4 ... 6.2e-4 at every amplitude).  The bound is the measured amplitude law: the
    differences are proportional to the amplitude, the largest channel (heave velocity)
    0.85 ``a`` over the study's 100 steps at 1e-3 and 1e-4 rad (0.62 ``a`` here), i.e.
    8.5e-6 at 1e-5, with a factor 2.4 for the plant's own convergence error (at 1e-6 the study's
    differences no longer fall, 1e-6 ... 7e-6).  The 1e-4 rad doublet's differences are 5 to 20
    times the 1e-5 one's in every channel (measured 8.6-10.7; a floor gives 1: the former
    model's 0.99-1.0).  The tip displacement in the A frame (the former linear output row,
    ``dz_A``) misses the plant's by more than 0.4 % (measured 0.59 %, the former floor)."""
    d, x = _relative(doublet, hold, model)
    assert np.all(d < 2e-5), dict(zip(PLANT_OUTS, d, strict=True))
    d10, _ = _relative(doublet_1e4, hold, model)
    ratio = d10 / d
    assert np.all((ratio > 5) & (ratio < 20)), dict(zip(PLANT_OUTS, ratio, strict=True))
    m = linear.system.model
    x0 = physical_state_slices(linear.lm, m, linear.gust)["eta"].start
    k = m.node_dof[m.tip_node()]
    tip_a = x[:, x0 + k + 2]
    tip = doublet["y"][:, PLANT_OUTS.index("tip_displacement_z")] \
        - hold["y"][:, PLANT_OUTS.index("tip_displacement_z")]
    miss = np.abs(tip - tip_a).max() / np.abs(tip_a).max()
    assert miss > 4e-3, miss


def _wake_states(run, hold, linear, model) -> tuple[np.ndarray, np.ndarray]:
    """The plant's wake vertices relative to its A origin minus the unforced plant's (chords),
    and the linear wake-vertex states of the same run: ``(steps, 3 Nw)`` each."""
    _, x = _relative(run, hold, model)
    wm = linear.wake_motion()
    nw3 = wm.n_states
    s0 = model.E.shape[0] - nw3 - nw3 // 3  # [..., wake vertices (3 Nw), their gust (Nw)]
    s_pl = np.array([wm.displacement(a, b) for a, b in zip(run["wake"], hold["wake"],
                                                           strict=True)]) / linear.scaling.chord
    return s_pl, x[:, s0:s0 + nw3]


def test_wake_states_follow_the_plants_wake_in_a_doublet(linear, model, doublet, hold):
    """The 1e-5 rad doublet: the linear wake-vertex states (chords, relative to A) against the
    plant's wake vertices relative to its A origin, minus the unforced plant's, within 1e-4 of
    their peak (measured 9.0e-6: the plant's nonlinearity at this amplitude, as the outputs';
    without the wake shed from the deflected flap's trailing edge 0.21)."""
    s_pl, s_lin = _wake_states(doublet, hold, linear, model)
    peak = np.abs(s_pl).max()
    assert peak > 0
    err = np.abs(s_pl - s_lin).max() / peak
    assert err < 1e-4, err


def test_tip_row_is_the_reference_attitude_z_row(linear, model):
    """The linear tip output per tip-node A-frame displacement is the z row of the trim's
    ``C_GA`` (``[-sin(alpha), 0, cos(alpha)]`` for a pitch-only trim), to round-off."""
    m = linear.system.model
    x0 = physical_state_slices(linear.lm, m, linear.gust)["eta"].start
    k = m.node_dof[m.tip_node()]
    row = np.array(model.C)[list(model.output_names).index("tip_displacement_z")]
    a = linear.trim.alpha
    assert np.abs(row[x0 + k:x0 + k + 3] - [-np.sin(a), 0.0, np.cos(a)]).max() < 1e-12
    row[x0 + k:x0 + k + 3] = 0.0
    assert not np.any(row)


def test_wake_states_follow_the_plants_wake_in_a_gust(linear, model, gust, hold):
    """A 1e-5 w/V '1 - cos' gust of 10 m: the linear wake-vertex states (chords, relative to A)
    against the plant's wake vertices relative to its A origin, minus the unforced plant's,
    over the run: within 1 % of their peak (measured 0.31 %).  The peak (3.7e-5 chords) is the
    gust's lift of the wake (``dt w`` per step over up to 24 rows: 6e-5 at the gust's crest);
    without the wake's gust states the linear wake would miss it."""
    s_pl, s_lin = _wake_states(gust, hold, linear, model)
    peak = np.abs(s_pl).max()
    assert peak > 3e-5 * AMP / 1e-5
    assert np.abs(s_pl - s_lin).max() < 1e-2 * peak, np.abs(s_pl - s_lin).max() / peak


def test_gust_small_signal_floor_is_the_delay_line(linear, model, gust, hold, case):
    """The 10 m gust's remaining floor (0.16-0.26 % of the linear peaks at 1e-5, as at 1e-3
    ... 1e-6 in the study) is the linear model's input: its delay line interpolates the gust
    linearly between samples, an error of at most ``(V dt)^2 (2 pi / L)^2 / 16`` of the
    amplitude (0.204 %; attained within 1e-3 of it where a vertex sits half-way between two
    delays at the crest; measured 0.2038 %).  Asserted: the outputs within 0.35 % (the
    interpolation bound and its effect through the dynamics: measured at most 0.26 %), and
    the delay line's vertex gust against the plant's field within the closed form."""
    d, _ = _relative(gust, hold, model)
    assert np.all(d < 3.5e-3), dict(zip(PLANT_OUTS, d, strict=True))
    g, lm, v = linear.gust, linear.lm, case.flight.velocity
    dt = linear.sample_time
    u = AMP * v
    field = one_minus_cos(u, 10.0, front=float(g.x_ref))
    w = gust_input(case, STEPS, float(g.x_ref), field)
    atm = NonlinearPlant.from_case(case, PlantSettings(outputs=PLANT_OUTS), gust=field,
                                   reference=linear.trim).system.uvlm.atmosphere
    zeta = lm.zeta0 * lm.scaling.chord
    kz, xg, err = lm.n_vertices, np.zeros(g.n_states), 0.0
    for n in range(STEPS + 1):
        xg = g.shift @ xg + g.input @ np.array([w[n]])
        lin_w = (g.to_inputs @ xg)[6 * kz + 2::3] * v
        err = max(err, np.abs(lin_w - atm(zeta, n * dt)[:, 2]).max())
    bound = (v * dt) ** 2 * (2 * np.pi / 10.0) ** 2 / 16
    assert 0.5 * bound < err / u < bound * (1 + 1e-3), (err / u, bound)


def test_cubic_gust_interpolation_closes_the_gust_floor(model, gust, hold, case):
    """The same 1e-5 gust against the linear model with the cubic delay line
    (``gust_interpolation = "cubic"``, 4-point Lagrange: bound ``theta^4 |prod| / 24`` of the
    sinusoid, 0.0020 % of the 1-cos amplitude at 10 m against the linear's 0.204 %): every
    channel within 0.01 % of its linear peak (measured 0.0017-0.0046 % over these 40 steps,
    0.0020-0.0046 % over the study's 100: the bound times the dynamics' gain, which the linear
    line showed to be 0.8-1.3), 16 times below the linear line's smallest channel (measured
    34)."""
    lin = build_linear(case, LinearSettings(n_modes=4, gust=True, gust_interpolation="cubic"))
    cubic = lin.physical(newmark_damping=0.0, sparse=False)
    d_cub, _ = _relative(gust, hold, cubic)
    d_lin, _ = _relative(gust, hold, model)
    assert np.all(d_cub < 1e-4), dict(zip(PLANT_OUTS, d_cub, strict=True))
    assert d_cub.max() < d_lin.min() / 16, (d_cub, d_lin)
