"""Command-rate-penalised output feedback (:mod:`aeroctrl.workflows.free_flight_rate`) and the
several-input flights of :func:`aeroctrl.workflows.free_flight.fly`.

The augmentation, the law's step, the loop matrix and the loop margins are checked against
their closed forms on small random models (exact to round-off); the swept flying wing's two
surface pairs against the model's mirror symmetry: the antisymmetrically ganged ``inner`` pair
(an aileron) moves no symmetric output and the symmetric ``outer`` pair (the elevator) no
antisymmetric one, in the linear model and on the nonlinear plant (4 x 8 panels as
``studies/sfw_bff_control.py``, 2-chord wake, 45 m/s; built here without the cache in a few
seconds).
"""

from __future__ import annotations

import tomllib

import numpy as np
import pytest
import scipy.linalg as sla

from aeroctrl import load_case
from aeroctrl.io import SOURCE_ROOT
from aeroctrl.lti import DiscreteLTI
from aeroctrl.workflows import free_flight as ff
from aeroctrl.workflows import free_flight_rate as fr

SYMMETRIC = ("body_velocity_x", "body_velocity_z", "pitch_rate", "attitude_y")
ANTISYMMETRIC = ("body_velocity_y", "roll_rate", "yaw_rate", "attitude_x", "attitude_z")


def _model(n: int, m: int, p: int, seed: int, feedthrough: bool = True) -> DiscreteLTI:
    rng = np.random.default_rng(seed)
    a = rng.standard_normal((n, n))
    a *= 0.9 / np.abs(np.linalg.eigvals(a)).max()
    d = rng.standard_normal((p, m)) if feedthrough else np.zeros((p, m))
    return DiscreteLTI(A=a, B=rng.standard_normal((n, m)), C=rng.standard_normal((p, n)),
                       D=d, dt=0.01, input_names=tuple(f"u{i}" for i in range(m)),
                       output_names=tuple(f"y{i}" for i in range(p)))


def test_rate_augmented_is_its_closed_form_and_the_model_driven_by_the_summed_increments():
    """``A_a = [[A, B], [0, I]]``, ``B_a = [[B], [I]]``, ``C_a = [[C, D], [0, I]]``, no
    feedthrough (exactly); driven by increments ``du`` its outputs are the model's measured
    ``y[k] = C x[k] + D u[k-1]`` under ``u = cumsum(du)`` followed by ``u[k-1]`` (to 1e-12
    relative: round-off of 30 steps)."""
    rom = _model(5, 2, 3, 0)
    aug = fr.rate_augmented(rom)
    a, b, c, d = rom.A, rom.B, rom.C, rom.D
    assert np.array_equal(aug.A, np.block([[a, b], [np.zeros((2, 5)), np.eye(2)]]))
    assert np.array_equal(aug.B, np.vstack([b, np.eye(2)]))
    assert np.array_equal(aug.C, np.block([[c, d], [np.zeros((2, 5)), np.eye(2)]]))
    assert np.array_equal(aug.D, np.zeros((5, 2)))
    assert aug.input_names == ("d u0", "d u1")
    assert aug.output_names[-2:] == ("u0 previous", "u1 previous")
    du = np.random.default_rng(1).standard_normal((30, 2))
    u = np.cumsum(du, axis=0)
    x, xa, u_prev = np.zeros(5), np.zeros(7), np.zeros(2)
    for k in range(30):
        y_ref = np.concatenate([c @ x + d @ u_prev, u_prev])
        y_aug = aug.C @ xa
        assert np.allclose(y_aug, y_ref, rtol=1e-12, atol=1e-12 * np.abs(y_ref).max())
        x, xa, u_prev = a @ x + b @ u[k], aug.A @ xa + aug.B @ du[k], u[k]
    with pytest.raises(ValueError, match="descriptor"):
        fr.rate_augmented(DiscreteLTI(A=a, B=b, C=c, D=d, dt=0.01, E=2 * np.eye(5)))


def test_incremental_law_step_is_the_filter_and_gain_recursion():
    """Unsaturated, ``u[k] = u[k-1] - Kx x_hat[k] - Ku u[k-1]`` with ``x_hat`` the Kalman
    recursion of the ROM from the applied ``u[k-1]`` (``hold`` included); bounded, the
    command never leaves ``u_max`` and the clipped steps are counted (1e-12 relative)."""
    rom = _model(4, 1, 2, 2)
    d = fr.RateDesign.on(rom, [1.0, 1.0], 1.0, 10.0, 1e6, 1e8)
    assert d.lqr.law.K.shape == (1, 5)
    kf = d.lqr.estimator
    lg = kf.gain
    rng = np.random.default_rng(3)
    ys = rng.standard_normal((12, 2))
    law = d.lqr
    law.reset()
    law.hold(np.array([0.3]))
    x, u_prev, started = np.zeros(4), np.array([0.3]), False
    for y in ys:
        xp = rom.A @ x + rom.B @ u_prev if started else x
        x = xp + lg @ (y - rom.C @ xp - rom.D @ u_prev)
        started = True
        u_ref = u_prev - d.Kx @ x - d.Ku @ u_prev
        u = law.step(y)
        assert np.allclose(u, u_ref, rtol=1e-12, atol=1e-12)
        u_prev = u_ref
    law.reset()
    bound = 0.5 * np.abs(np.array([law.step(y) for y in ys])).max()
    small = fr.RateDesign.on(rom, [1.0, 1.0], 1.0, 10.0, bound, 1e8, kalman_flap=1e6).lqr
    small.reset()
    us = np.array([small.step(y) for y in np.vstack([ys, ys])])
    assert np.abs(us).max() <= bound * (1 + 1e-15)
    assert small.counters["on_input_limit"] == int(np.sum(np.isclose(np.abs(us), bound,
                                                                     rtol=1e-15)))
    assert small.counters["on_input_limit"] > 0
    with pytest.raises(ValueError, match="allowed values"):
        small.hold(np.array([0.1, 0.2]))
    with pytest.raises(ValueError, match="output_scales"):
        fr.RateDesign.on(rom, [1.0], 1.0, 10.0, 1.0, 1.0)


def test_incremental_loop_with_unit_ku_is_the_compensator_loop():
    """With ``Ku = I`` the increment law is ``u = -Kx x_hat``: the loop's eigenvalues are those
    of :func:`~aeroctrl.workflows.free_flight.closed_loop_matrix` plus ``m`` at zero (to 1e-9:
    eigenvalues of a non-normal 15-state matrix)."""
    plant = _model(8, 2, 3, 4, feedthrough=False)
    rom = _model(5, 2, 3, 5)
    rng = np.random.default_rng(6)
    k, lg = 0.1 * rng.standard_normal((2, 5)), 0.1 * rng.standard_normal((5, 3))
    z_ref = sla.eigvals(ff.closed_loop_matrix(plant, ff.Compensator(rom, k, lg)))
    z = sla.eigvals(fr.incremental_loop_matrix(plant, rom, k, np.eye(2), lg))
    assert z.size == z_ref.size + 2
    near = np.array([np.min(np.abs(z - x)) for x in z_ref])
    assert near.max() < 1e-9
    assert np.sum(np.abs(z) < 1e-9) >= 2
    # the gain enters the plant's input: gain 0 leaves the plant's own poles in the loop
    z0 = sla.eigvals(fr.incremental_loop_matrix(plant, rom, k, np.eye(2), lg, 0.0))
    assert max(np.min(np.abs(z0 - x)) for x in sla.eigvals(plant.A)) < 1e-9


def test_input_loop_closed_is_the_nominal_loop():
    """Broken at either input, ``a + b c`` (closing ``v = u`` on that channel) is the nominal
    :func:`~aeroctrl.workflows.free_flight_rate.incremental_loop_matrix` (to 1e-13: round-off
    of entries of order one), and the open channel's plant column is ``b``; a channel out of
    range names the allowed ones."""
    plant = _model(6, 2, 3, 7, feedthrough=False)
    rom = _model(4, 2, 3, 8)
    rng = np.random.default_rng(9)
    kx, ku, lg = (0.1 * rng.standard_normal((2, 4)), np.eye(2) + 0.1 * rng.standard_normal(
        (2, 2)), 0.1 * rng.standard_normal((4, 3)))
    nominal = fr.incremental_loop_matrix(plant, rom, kx, ku, lg)
    for ch in (0, 1):
        a, b, c = fr.input_loop(plant, rom, kx, ku, lg, ch)
        assert np.allclose(a + np.outer(b, c), nominal, rtol=0, atol=1e-13)
        assert np.array_equal(b[:6], plant.B[:, ch]) and not b[6:].any()
    with pytest.raises(ValueError, match="allowed values are 0 .. 1"):
        fr.input_loop(plant, rom, kx, ku, lg, 2)


def test_loop_margins_of_a_first_order_loop():
    """``L(z) = k / (z - p)`` (``a = p``, ``b = 1``, ``c = -k``), ``p = 0.5``, ``k = 0.8``:
    closed-loop pole ``p - k = -0.3``; ``g L = -1`` at ``z = -1`` for ``g = (1 + p) / k =
    1.875``; ``|S - 1/2| = |z - p - k| / (2 |z - p + k|)`` peaks at ``z = -1`` (2.3 / 1.4),
    so ``alpha = 1.4 / 2.3 = 0.6087`` and the disk's gain bound equals the gain margin; the
    phase margin where ``|z - p| = k``.  Tolerances: the grid's linear interpolation
    (4000 points: 1e-6 on the gains, 0.01 deg on the phase)."""
    p, k = 0.5, 0.8
    mg = fr.loop_margins(np.array([[p]]), np.array([1.0]), np.array([-k]), 0.01)
    alpha = 1.4 / 2.3
    assert mg["disk_alpha"] == pytest.approx(alpha, rel=1e-9)
    assert mg["disk_gain"][1] == pytest.approx(1.875, rel=1e-9)
    assert mg["gain_margin"] == [0.0, pytest.approx(1.875, rel=1e-6)]
    th = np.arccos(1.25 - k ** 2)
    lc = k / (np.exp(1j * th) - p)
    assert mg["phase_margin_deg"] == pytest.approx(abs(np.degrees(np.angle(-lc))), abs=0.01)


def _small_case(velocity: float = 45.0):
    raw = tomllib.loads((SOURCE_ROOT / "models" / "swept_flying_wing.toml").read_text())
    raw["aero"].update({"chordwise_panels": 4, "spanwise_panels": 8, "wake_chords": 2.0})
    raw["flight"]["velocity"] = velocity
    return load_case(raw)


@pytest.fixture(scope="module")
def small():
    case = _small_case()
    return case, ff.full_model(case, cache=False)


def test_aileron_and_elevator_columns_follow_the_mirror_symmetry(small):
    """Impulse responses (40 samples) of the linear free-flying model: the aileron (``inner``,
    antisymmetric ganging) moves the antisymmetric outputs and none of the symmetric ones, the
    elevator the reverse -- each to 1e-6 of the moved outputs' peak (round-off of a
    mirror-symmetric assembly, made explicit by ``E^-1`` and grown by the unstable BFF root
    over the 40 samples: measured 1e-7 and 2e-9; outputs in SI units)."""
    _, full = small
    sym_out = SYMMETRIC + ("root_bending_strain",)
    for name, moved, still in (("inner", ANTISYMMETRIC, SYMMETRIC),
                               ("outer", sym_out, ANTISYMMETRIC)):
        m = ff.channel_model(full, (name,), moved + still)
        a, b, c = np.asarray(m.A), np.asarray(m.B)[:, 0], np.asarray(m.C)
        x, peak = b.copy(), np.zeros(c.shape[0])
        for _ in range(40):
            peak = np.maximum(peak, np.abs(c @ x))
            x = a @ x
        big = peak[:len(moved)].max()
        assert big > 0
        assert peak[len(moved):].max() < 1e-6 * big, (name, peak)


def test_fly_with_two_inputs_pulses_the_aileron_alone(small):
    """The nonlinear plant, 12 samples after a 0.5 deg, 3-sample aileron pulse: the ``flaps``
    history has the pulse in the aileron's column and zero elevator; roll rate moves, pitch
    rate stays at round-off (1e-6 of the roll rate's peak, the plant's mirror symmetry;
    measured 4e-8); a surface the case lacks is one error naming the allowed ones."""
    case, _ = small
    r = ff.fly(case, 12, None, (np.radians(0.5), 3), inputs=("outer", "inner"),
               pulse_input="inner")
    assert r.flaps.shape == (13, 2) and r.inputs == ("outer", "inner")
    assert np.allclose(r.flaps[1:4, 1], np.radians(0.5), rtol=1e-12)
    assert np.all(r.flaps[:, 0] == 0.0) and np.array_equal(r.flap, r.flaps[:, 0])
    p = np.abs(r.output("roll_rate")).max()
    assert p > 0
    assert np.abs(r.output("pitch_rate")).max() < 1e-6 * p
    with pytest.raises(ValueError, match="pulse_input = 'rudder': allowed values are"):
        ff.fly(case, 2, None, (0.01, 1), pulse_input="rudder")
