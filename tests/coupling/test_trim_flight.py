"""The nonlinear free-flying plant started at the level-flight trim with gravity and thrust
(``reference = trim``, :meth:`aeroctrl.coupling.plant_flight.FlightReference.from_trim`),
against the trim itself and the linear model about the same trim.

Case: the swept flying wing (models/swept_flying_wing.toml, thesis 5.4.2) at 4 x 8 panels per
side with a 6-chord wake (dt = c / (M V) = 9.58 ms at 30 m/s), gravity on, trimmed with thrust
(alpha 6.35 deg, elevator -8.19 deg on the "outer" surfaces, thrust 25.1 N).  The plant's flap
command is the deviation from the trim's deflections; the linear model is route (b) about the
same :class:`~aeroctrl.coupling.trim.TrimResult` (the plant is built on the linear model's
system and trim, so both start from the identical reference).
"""

from __future__ import annotations

import numpy as np
import pytest

from aeroctrl import load_case
from aeroctrl.beam.assembly import state_residual
from aeroctrl.coupling import LinearSettings, NonlinearPlant, PlantSettings, build_linear
from aeroctrl.coupling.channels import FLIGHT_OUTPUTS
from aeroctrl.coupling.model import build_aeroelastic
from aeroctrl.coupling.plant_flight import FlightReference, trim_measure

CASE = "models/swept_flying_wing.toml"
COARSE = {"aero.chordwise_panels": 4, "aero.spanwise_panels": 8, "aero.wake_chords": 6.0,
          "flight.gravity": True}
PLANT_OUTS = ("pitch_rate", "load_factor", "attitude_y", "root_bending_strain",
              "tip_displacement_z", "body_velocity_z")
LINEAR_OUTS = ("pitch_rate", "load_factor_z", "attitude_y", "root_bending_strain",
               "tip_displacement_z", "body_velocity_z")
"""The same channels by the plant's and the linear model's names."""
STEPS = 100  # 0.96 s: the short period (2.3 Hz) twice over
DOUBLET = 10  # samples up, then as many down
ELEVATOR = 1  # the "outer" (symmetric) surfaces: inputs (inner, outer)


@pytest.fixture(scope="module")
def linear():
    """Route (b) about the trim, no Newmark damping (the plant's default)."""
    return build_linear(load_case(CASE, COARSE), LinearSettings(n_modes=4, gust=False))


def _plant(linear, outputs=PLANT_OUTS) -> NonlinearPlant:
    return NonlinearPlant(linear.system, PlantSettings(outputs=outputs), reference=linear.trim)


@pytest.fixture(scope="module")
def doublets(linear):
    """Plant and linear responses to elevator doublets of 1e-3 and 1e-2 rad."""
    sysd = linear.physical(newmark_damping=0.0, sparse=False)
    cols = [list(sysd.output_names).index(o) for o in LINEAR_OUTS]
    out = {}
    for amp in (1e-3, 1e-2):
        u = np.zeros((STEPS, 2))
        u[:DOUBLET, ELEVATOR] = amp
        u[DOUBLET:2 * DOUBLET, ELEVATOR] = -amp
        run = _plant(linear).run(STEPS, u)
        w = np.zeros((STEPS + 1, 2))
        w[1:] = u  # the command at sample n is the linear model's input w[n+1]
        y_lin, _ = sysd.simulate(w)
        out[amp] = (run["y"], y_lin[:, cols])
    return out


def test_the_trim_start_is_the_trims_converged_steady_wake(linear):
    """Started at the trim, the plant holds the trim's flaps as its flap reference, its thrust
    as a constant load, and the steady UVLM solution on the trimmed lattice with its own 6-chord
    wake: the same lattice (exactly), the same vertex forces and circulation as the trim's
    one-row steady solve to 1e-12 of their size (round-off: measured 3e-16), so there is no
    wake start transient.  The resultant on the body in the trim's measure is below ten times
    trim.tolerance (1e-8; measured 2.3e-8 -- the trim's own residual, which the trim converges
    to below 1e-8 on its balanced rows and leaves at round-off on the others)."""
    trim = linear.trim
    plant = _plant(linear)
    ref = plant.reference
    assert np.array_equal(ref.zeta, trim.zeta)
    assert np.abs(ref.forces - trim.forces).max() <= 1e-12 * np.abs(trim.forces).max()
    assert (np.abs(ref.circulation - trim.circulation).max()
            <= 1e-12 * np.abs(trim.circulation).max())
    assert np.array_equal(plant.reference_state.flaps, trim.flaps)
    assert trim.thrust > 1.0  # N: the induced drag at 6.3 deg (25.1 N)
    body = linear.system.model.body_node
    assert plant.constant_loads.dead[body, 0] == pytest.approx(-trim.thrust, rel=1e-15)
    assert trim_measure(linear.system, ref, trim.weight) < 10 * linear.system.case.trim.tolerance
    # the start's load factor: the aerodynamic force along z_A balances the weight's component
    # cos(alpha) there (the thrust acts along x_A), to the trim tolerance (bound 1e-6)
    nz = plant.reference_output.value("load_factor")
    assert nz == pytest.approx(np.cos(trim.alpha), abs=1e-6), (nz, np.cos(trim.alpha))
    ref2 = FlightReference.from_trim(trim)
    assert ref2.loads is trim.thrust_loads and ref2.circulation is None


def test_the_trimmed_aircraft_holds_level_flight(linear):
    """100 steps (0.96 s) from the trim without input: body velocity, rates, attitude and
    altitude stay at the trim.  What moves it is the start residual: the beam residual at the
    trim with zero accelerations (on the earlier fitted geometry 9e-5 N on the elastic rows, the
    static solve's round-off floor, 6e-7 of the largest nodal load, and 4e-5 N on the rigid-body
    rows, 2.6e-8 of the weight: the trim tolerance; asserted below relative to those scales);
    the free-flying beam turns the elastic part into accelerations of the light rotational DOFs,
    a small elastic transient.  Bounds: 1e-3 of the response to the 1e-3 rad elevator doublet
    (peaks w 5.8e-3 m/s, q 1.4e-2 rad/s, theta 6.6e-4 rad), i.e. a drift the size of a 1e-6 rad
    elevator input: w 5.8e-6 m/s, q 1.4e-5 rad/s, theta 6.6e-7 rad, lateral velocity and rates
    1e-6, n_z 1e-5; the altitude is the integral of the vertical velocity, so its bound is that
    of w times the 0.96 s (5.6e-6 m).  Measured: w 1.8e-6 m/s, q 3.5e-6 rad/s, theta 7.7e-8
    rad, altitude 3.9e-7 m, u 8.9e-8 m/s, v 1.5e-7 m/s, p 5.9e-8 rad/s, r 2.0e-8 rad/s, n_z
    5.9e-7.  (On the earlier geometry tightening the trim tolerance to 1e-11 did not change
    them, to 1e-3: they are not the trim's iteration error but its structural round-off.)"""
    plant = _plant(linear, FLIGHT_OUTPUTS)
    y = plant.run(STEPS)["y"]
    peak = dict(zip(FLIGHT_OUTPUTS, np.abs(y).max(axis=0), strict=True))
    bounds = {"body_velocity_x": 1e-6, "body_velocity_y": 1e-6, "body_velocity_z": 5.8e-6,
              "roll_rate": 1e-6, "pitch_rate": 1.4e-5, "yaw_rate": 1e-6,
              "attitude_x": 1e-7, "attitude_y": 6.6e-7, "attitude_z": 1e-7,
              "altitude": 5.8e-6 * STEPS * plant.dt, "load_factor": 1e-5}
    for name, bound in bounds.items():
        assert peak[name] < bound, (name, peak[name], bound)
    # the start residual the bounds follow from
    m = linear.system.model
    st = plant.reference_state
    r = state_residual(m, st.beam.replace(accelerations=np.zeros_like(st.beam.accelerations),
                                          crv_accelerations=np.zeros_like(st.beam.accelerations),
                                          beta_dot=np.zeros(6)), st.loads, gravity=True)
    assert np.abs(r[:m.n_dof]).max() < 1e-6 * np.abs(st.loads.follower).max()
    assert np.abs(r[m.n_dof:]).max() < 1e-7 * linear.trim.weight


def test_small_doublet_is_the_linear_model_about_the_trim(doublets):
    """Target: elevator doublets of 1e-3 and 1e-2 rad, pitch rate, load factor, pitch
    attitude, root bending strain, elastic tip displacement and heave velocity within 1 % of
    their peaks.  With the wake-vertex motion states of the linear model about the trim
    (:mod:`aeroctrl.coupling.linear.wake`) and the flap's two terms about the trim, measured
    (q, n_z, theta, bending, tip, w): 0.027, 0.022, 0.036, 0.035, 0.031, 0.098 % at 1e-3 rad;
    0.16, 0.23, 0.36, 0.25, 0.25, 0.86 % at 1e-2 rad (without the flap terms 0.055-0.10 % and
    0.17-0.85 %; the tip 0.60 % at both before the linear tip row took the plant's definition,
    in the reference attitude's axes: ``tip_displacement_row``).  (On the earlier fitted geometry,
    without the lumped inertias, the 1e-2 rad tip missed the bound at 1.06 %.)"""
    for amp, (y, y_lin) in doublets.items():
        peak = np.abs(y_lin).max(axis=0)
        err = np.abs(y - y_lin).max(axis=0) / peak
        assert np.all(err < 0.01), (amp, err)


def test_the_doublet_difference_grows_with_the_amplitude(doublets):
    """At 1e-3 rad the plant-minus-linear difference is below 1 % of peak on every channel
    (measured 0.022-0.098 %), and on every channel it grows with the input: the 1e-2 rad
    difference is larger (ratio 1e-2 over 1e-3 above 1.3; measured 6.1, 10.4, 9.9, 7.1, 7.9,
    8.7 for q, n_z, theta, bending, tip, w; 3.2-8.3 without the flap's two terms about the
    trim), i.e. it is the plant's nonlinearity, not a
    difference of small-signal models (the tip's ratio was 1.0008 while the linear tip row was
    the body-frame one: a 0.60 % small-signal remainder, tests/coupling/linear/
    test_small_signal.py).  The peaks themselves scale with the input to 2 % (a small-signal
    response; measured within 0.17 %)."""
    errs, peaks = {}, {}
    for amp, (y, y_lin) in doublets.items():
        peaks[amp] = np.abs(y).max(axis=0) / amp
        errs[amp] = np.abs(y - y_lin).max(axis=0) / np.abs(y_lin).max(axis=0)
    assert np.all(errs[1e-3] < 0.01), errs[1e-3]
    ratio = errs[1e-2] / errs[1e-3]
    assert np.all(ratio > 1.3), ratio
    assert np.all(np.abs(peaks[1e-2] / peaks[1e-3] - 1.0) < 0.02), peaks


def test_bad_trim_input_is_one_line(linear):
    """A trim given to a plant it does not fit is one ValueError line: a clamped case, a
    system without gravity, a lattice of another size, another flight speed (the trim's
    resultant with this plant's aerodynamics is then percents of the weight)."""
    trim = linear.trim
    clamped = build_aeroelastic(load_case(CASE, {**COARSE, "beam.boundary": "clamped",
                                                 "beam.lumped_masses": []}))
    cases = [(clamped, "allowed for a free-flying case only"),
             (build_aeroelastic(load_case(CASE, COARSE), gravity=False),
              "with flight.gravity = false"),
             (build_aeroelastic(load_case(CASE, {**COARSE, "aero.spanwise_panels": 4})),
              "it is a trim of another case"),
             (build_aeroelastic(load_case(CASE, {**COARSE, "flight.velocity": 33.0})),
              "of the weight")]
    for system, match in cases:
        with pytest.raises(ValueError, match=match) as err:
            NonlinearPlant(system, PlantSettings(outputs=("root_bending_strain",)),
                           reference=trim)
        assert "\n" not in str(err.value), str(err.value)
    with pytest.raises(ValueError, match="reference = 'trim': allowed for a free-flying"):
        NonlinearPlant(clamped, reference="trim")


def test_reference_trim_solves_the_trim_with_gravity(linear):
    """``NonlinearPlant.from_case(case, reference="trim")`` builds the system with gravity
    whatever ``flight.gravity`` says and trims it: the same trim as the linear model's (thrust
    and attitude to 1e-9 relative: the same Newton on the same equations; only BLAS threading
    can differ, at round-off) and the same start (lattice to 1e-12 m)."""
    case = load_case(CASE, {**COARSE, "flight.gravity": False})
    plant = NonlinearPlant.from_case(case, PlantSettings(outputs=("pitch_rate",)),
                                     reference="trim")
    trim = linear.trim
    body = plant.system.model.body_node
    assert plant.constant_loads.dead[body, 0] == pytest.approx(-trim.thrust, rel=1e-9)
    np.testing.assert_allclose(plant.reference_state.beam.quaternion, trim.attitude,
                               rtol=0, atol=1e-9)
    assert np.abs(plant.reference.zeta - trim.zeta).max() <= 1e-12
