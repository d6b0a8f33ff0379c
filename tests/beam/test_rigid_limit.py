"""The rigid-body limit of the free-flying beam and its quasi-static (relative-equilibrium) start.

A very stiff beam must fly as the rigid body with its mass properties, up to its compliance:
errors ``O(1/stiffness)`` in every rigid-body quantity once it starts on the quasi-static
deformation of its motion (:func:`aeroctrl.beam.quasi_static.relative_equilibrium`); started
undeformed it rings instead.  The helper itself is checked on its residual, on the closed-form
stretch of a spinning bar and on the time derivative of its deformation along the motion.
"""

from functools import cache

import numpy as np
import pytest

from aeroctrl.beam import BeamState, Loads, build_beam, simulate
from aeroctrl.beam.assembly import state_residual
from aeroctrl.beam.quasi_static import relative_equilibrium
from aeroctrl.beam.rigid import mass_properties, simulate_rigid
from aeroctrl.case.beam import parse_beam

from .test_free import SPIN, _flying


@cache
def _rigid_limit_errors(stiffness: float, start: str) -> tuple[float, float, float]:
    """Largest errors of beta (relative), attitude and origin (m) of the tumbling beam of
    uniform section stiffness against the rigid body, 100 steps of 10 ms (1 s)."""
    model = _flying(stiffness)
    if start == "quasi-static":
        state = relative_equilibrium(model, SPIN)
    else:
        state = BeamState.reference(model).replace(beta=SPIN)
    dt, n = 0.01, 100
    states = simulate(model, state, dt, n, Loads.zeros(model.n_nodes), tolerance=1e-12,
                      abs_tolerance=1e-14)
    rigid = simulate_rigid(mass_properties(model), SPIN, dt, n)
    beta = np.array([s.beta for s in states])
    quat = np.array([s.quaternion for s in states])
    origin = np.array([s.origin for s in states])
    return (float(np.abs(beta - rigid.beta).max() / np.abs(rigid.beta).max()),
            float(np.abs(quat - rigid.quaternion).max()),
            float(np.abs(origin - rigid.origin).max()))


def test_very_stiff_beam_flies_as_the_rigid_body():
    # the tumbling beam (SPIN: not about a principal axis, so centrifugal and Euler loads) with
    # all section stiffnesses S, started on its quasi-static deformation, against the rigid body
    # with its (undeformed) mass properties; both integrated by the same Newmark and attitude
    # rules (the time-integration error cancels), so what remains is the compliance, O(1/S).
    # Measured (beta relative, attitude, origin m):
    #   S = 1e8   1.12e-10  1.01e-11  8.37e-11
    #   S = 1e9   1.53e-11  1.01e-12  8.37e-12
    #   S = 1e10  3.40e-12  1.02e-13  8.36e-13
    # Attitude and origin fall exactly 10-fold per decade; beta 7.3-fold from 1e8 to 1e9 and
    # 4.5-fold to 1e10, where round-off joins in: the elastic residual's round-off
    # (~1e2 eps S, 7.5e-6 N at 1e10) becomes elastic accelerations of ~eps S / mass in the
    # consistent start, which the trapezoidal rule cancels in the velocities only to the
    # Newton tolerance of each step.  Bounds: the requirement 1e-8 everywhere; 3x the measured
    # errors at 1e8; 1/S convergence of attitude and origin within 20 % per decade and of
    # beta at least 5-fold from 1e8 to 1e9; beta at 1e10 below 1e-10 (30x, round-off).
    errors = np.array([_rigid_limit_errors(s, "quasi-static") for s in (1e8, 1e9, 1e10)])
    assert np.all(errors < 1e-8), errors
    assert np.all(errors[0] < np.array([3.4e-10, 3e-11, 2.5e-10])), errors[0]
    ratios = errors[:-1] / errors[1:]
    assert np.all(np.abs(ratios[:, 1:] / 10.0 - 1.0) < 0.2), ratios
    assert ratios[0, 0] > 5.0 and errors[2, 0] < 1e-10, (ratios, errors)


def test_undeformed_start_rings_about_the_rigid_motion():
    # the same beam started undeformed under its centrifugal load: it rings (undamped,
    # trapezoidal rule) about the quasi-static deformation ~1/S, at velocity amplitude
    # omega_n / S ~ S^-1/2 -- an initial-condition artefact the quasi-static start removes.
    # Measured beta errors 9.16e-5 (S = 1e6) and 8.87e-6 (1e8): 10.3-fold for 100-fold S,
    # against 1.12e-10 from the quasi-static start at 1e8 (8e4 times smaller).  (Above ~1e9
    # the trapezoidal rule's phase of the stiff modes, 4 n / (omega_n dt) after n steps, has
    # not turned the displacement into velocity within the 100 steps, and the measured error
    # falls faster, 2.2e-7 at 1e10.)  Bounds: the S^-1/2 ratio 10 within 30 %; the
    # quasi-static start at least 1e4 times better.
    rigid6 = _rigid_limit_errors(1e6, "undeformed")[0]
    rigid8 = _rigid_limit_errors(1e8, "undeformed")[0]
    assert abs(rigid6 / rigid8 / 10.0 - 1.0) < 0.3, (rigid6, rigid8)
    assert rigid8 > 1e4 * _rigid_limit_errors(1e8, "quasi-static")[0], rigid8


def test_newmark_step_converges_the_rigid_body_rows():
    # the step's round-off floor of the elastic forces (1e2 eps max S = 2.2e-6 N at S = 1e8)
    # does not accept the six rigid-body rows, which carry no elastic forces: they meet
    # eps2 |r_0| (here 1e-12 of the predictor's 6.6 N) or the absolute floor.  Measured
    # rigid-body residuals after each of 5 steps <= 3.2e-16 N (accepted at the elastic floor,
    # as before, they were 1.1e-8 N: the drift of beta that the rigid-limit test measures);
    # the elastic rows stay at their floor (7e-8 N).  Bound: eps2 |r_0| = 1e-11 N.
    from aeroctrl.beam import initial_accelerations, step

    model = _flying(1e8)
    state = initial_accelerations(model, relative_equilibrium(model, SPIN))
    for _ in range(5):
        state = step(model, state, 0.01, Loads.zeros(model.n_nodes), tolerance=1e-12,
                     abs_tolerance=1e-14)
        r = state_residual(model, state)
        assert np.abs(r[model.n_dof:]).max() < 1e-11, np.abs(r[model.n_dof:]).max()
        assert np.abs(r[:model.n_dof]).max() < 1e2 * np.finfo(float).eps * 1e8


# ---------------------------------------------------------------------------------------------
# the quasi-static start itself


BAR_A, BAR_MU, BAR_OMEGA = 1.0, 1.0, 2.0  # half-length (m), mass per length (kg/m), spin (rad/s)


def _spinning_bar(elements: int, ea: float):
    # a uniform bar along y from -A to A, free-flying with its A frame on the end node at -A
    table = dict(start=[0, -BAR_A, 0], end=[0, BAR_A, 0], elements=elements, EA=ea, GA=ea,
                 GJ=1e3, EI2=1e3, EI3=1e3, mass_per_length=BAR_MU, I1=0.01, I2=0.005,
                 I3=0.005, boundary="free_flying")
    return build_beam(parse_beam(table, "s"))


def _spinning_bar_errors(elements: int) -> tuple[float, float]:
    """Errors of the axial stretch (relative to the tip's) and of the A origin's acceleration
    against the closed form, spin BAR_OMEGA about z through the midpoint, EA = 1e4 N."""
    ea = 1e4
    model = _spinning_bar(elements, ea)
    state = relative_equilibrium(model, np.array([0.0, 0.0, 0.0, 0.0, 0.0, BAR_OMEGA]))
    y = model.positions[:, 1]
    w = state.positions[:, 1] - y
    # EA w'' + mu (Omega^2 (y + w) - a_y) = 0, w(-A) = 0, EA w'(+-A) = 0 (free ends), with a_y
    # the A origin's acceleration along y that keeps the centre of mass inertial:
    # k = (mu Omega^2 / EA)^1/2, c = a_y / Omega^2 = tan(k A) / k - A,
    # w = -(A + c) cos(k (y + A)) + sin(k (y + A)) / k - y + c  (exact for the straight bar:
    # its axial strain is w', the centrifugal load follows the stretched radius)
    k = np.sqrt(BAR_MU * BAR_OMEGA**2 / ea)
    c = np.tan(k * BAR_A) / k - BAR_A
    exact = -(BAR_A + c) * np.cos(k * (y + BAR_A)) + np.sin(k * (y + BAR_A)) / k - y + c
    return (float(np.abs(w - exact).max() / exact[-1]),
            float(abs(state.beta_dot[1] / (BAR_OMEGA**2 * c) - 1.0)))


def test_spinning_bar_stretch_matches_the_closed_form():
    # axial strain mu Omega^2 A^2 / (2 EA) = 2e-4 at the middle (N = mu Omega^2 (A^2 - s^2) / 2
    # to first order); the closed form includes the stretched radius.  Measured relative
    # errors of the nodal stretch 1.06e-7 (4 quadratic elements) and 7.2e-9 (8), of the A
    # origin's acceleration 1.04e-7 and 6.5e-9: discretisation of the trigonometric solution,
    # falling 15-16-fold per halving (h^4).  Bounds: 3x the measured errors at 8 elements and
    # at least 12-fold convergence.  No bending, twist or rates, the spin being steady: the
    # lateral displacements and CRV changes measured 1.4e-15 and 0 of the tip stretch
    # (2.67e-4 m), the rates 1e-22; bounds 1e-9 of the stretch plus 100 ulps of the
    # coordinates (round-off of the symmetric problem, independent of the iteration path).
    coarse = np.array(_spinning_bar_errors(4))
    fine = np.array(_spinning_bar_errors(8))
    assert np.all(fine < np.array([2.2e-8, 2e-8])), fine
    assert np.all(coarse / fine > 12.0), (coarse, fine)
    model = _spinning_bar(4, 1e4)
    state = relative_equilibrium(model, np.array([0.0, 0.0, 0.0, 0.0, 0.0, BAR_OMEGA]))
    stretch = state.positions[-1, 1] - BAR_A
    ulps = 1e2 * np.finfo(float).eps
    assert np.abs(state.positions[:, [0, 2]]).max() < 1e-9 * stretch + ulps * BAR_A
    assert (np.abs(state.crv - model.crv).max()
            < 1e-9 * stretch + ulps * np.abs(model.crv).max())
    assert np.abs(state.velocities).max() < 1e-9 * stretch
    assert np.abs(state.crv_rates).max() < 1e-9 * stretch


@pytest.mark.parametrize("stiffness", [None, 1e10])
def test_residual_vanishes_at_the_quasi_static_state(stiffness):
    # every row of the residual (elastic: elastic forces against the inertial loads of the
    # motion; rigid-body: Newton-Euler of the deformed body) at the returned state, with its
    # elastic rates and zero elastic accelerations: Newton to 1e-12 m, then round-off of the
    # elastic forces ~eps S |strain| per point.  Measured max |r| 4.6e-11 N (flexible beam,
    # S <= 1e5) and 7.5e-6 N (S = 1e10, 1e2 eps S = 2.2e-4 N); bound 1e2 eps max S (+1e-9 N).
    model = _flying(stiffness)
    state = relative_equilibrium(model, SPIN)
    r = state_residual(model, state)
    bound = 1e2 * np.finfo(float).eps * float(np.abs(model.stiffness).max()) + 1e-9
    assert np.abs(r).max() < bound, (np.abs(r).max(), bound)
    # the rigid-body rows carry no elastic forces: at their own round-off
    assert np.abs(r[model.n_dof:]).max() < 1e-12, np.abs(r[model.n_dof:]).max()
    assert np.abs(state.accelerations).max() == 0.0 and np.abs(state.beta - SPIN).max() == 0.0


def test_elastic_rates_are_the_time_derivative_of_the_deformation():
    # along the motion d/dt of the quasi-static deformation is its directional derivative in
    # beta along beta_dot: central differences of the helper's positions and CRVs at
    # beta +- h beta_dot, h = 1e-3 s (truncation O(h^2 |beta_ddot / beta_dot|^2) ~ 1e-6).  The
    # helper neglects the inertia of the quasi-static elastic accelerations, relative
    # (omega / omega_n)^2 ~ 8e-6 at S = 1e4 (omega_n ~ 540 rad/s).  Measured relative errors
    # 4.2e-6 (velocities) and 1.5e-5 (CRV rates); bound 5e-5.
    model = _flying(1e4)
    state = relative_equilibrium(model, SPIN)
    h = 1e-3
    plus = relative_equilibrium(model, SPIN + h * state.beta_dot)
    minus = relative_equilibrium(model, SPIN - h * state.beta_dot)
    for fd, rate in (((plus.positions - minus.positions) / (2 * h), state.velocities),
                     ((plus.crv - minus.crv) / (2 * h), state.crv_rates)):
        err = np.abs(fd - rate).max() / np.abs(rate).max()
        assert err < 5e-5, err
    # without the rates: zero elastic rates, every row of the residual still at round-off
    # (measured 8.7e-12 N; bound 1e-9 N as for the flexible beam above)
    still = relative_equilibrium(model, SPIN, rates=False)
    assert np.abs(still.velocities).max() == 0.0 and np.abs(still.crv_rates).max() == 0.0
    assert np.abs(state_residual(model, still)).max() < 1e-9


def test_bad_input_is_refused_in_one_line():
    model = _flying()
    with pytest.raises(ValueError, match=r"beta has shape \(5,\); allowed: \(6,\)"):
        relative_equilibrium(model, np.zeros(5))
    with pytest.raises(ValueError, match="quaternion has shape"):
        relative_equilibrium(model, SPIN, quaternion=np.ones(3))
    with pytest.raises(ValueError, match="unit quaternions"):
        relative_equilibrium(model, SPIN, quaternion=np.array([2.0, 0.0, 0.0, 0.0]))
    with pytest.raises(ValueError, match="origin = .*allowed: finite values"):
        relative_equilibrium(model, SPIN, origin=np.array([0.0, np.nan, 0.0]))
    with pytest.raises(ValueError, match="max_iterations"):
        relative_equilibrium(model, SPIN, max_iterations=0)
    with pytest.raises(ValueError, match="tolerance"):
        relative_equilibrium(model, SPIN, tolerance=0.0)
    clamped = build_beam(parse_beam(dict(start=[0, 0, 0], end=[0, 2.0, 0], elements=2,
                                         EA=1e5, GA=1e5, GJ=60.0, EI2=100.0, EI3=150.0,
                                         mass_per_length=1.0, I1=0.01, I2=0.005, I3=0.005),
                                    "c"))
    with pytest.raises(ValueError, match="not free-flying"):
        relative_equilibrium(clamped, SPIN)


def test_gravity_changes_only_the_rigid_acceleration():
    # uniform gravity enters every row of the residual only as v_dot - g_A (g_A = C_AG g, the
    # attitude's): a free body falls without deforming.  At a tilted attitude the deformation
    # and the elastic rates with gravity are those without (measured 3.6e-19 m against a
    # deflection of 1.8e-5 m, rates within 1.0e-11 relative: the Newton iterates differ), and
    # beta_dot gains exactly g_A in its v part (round-off, 1e-15 of g).  Bounds: 1e-9 of the
    # deflection plus 100 ulps of the coordinates (two Newton solves need not land on the same
    # bits), 1e-9 relative, 1e-13 of g.
    from aeroctrl.beam.rotations import quat2rot

    table = dict(start=[0, 0, 0], end=[0, 2.0, 0], elements=2, EA=1e5, GA=1e5, GJ=60.0,
                 EI2=100.0, EI3=150.0, mass_per_length=1.0, I1=0.01, I2=0.005, I3=0.005,
                 mass_offset=[0, 0.02, 0.01], boundary="free_flying")
    weightless = build_beam(parse_beam(table, "f"))
    heavy = build_beam(parse_beam(table, "f"), gravity=9.81)
    quat = np.array([0.9, 0.3, -0.2, 0.1]) / np.linalg.norm([0.9, 0.3, -0.2, 0.1])
    free = relative_equilibrium(weightless, SPIN, quaternion=quat)
    falling = relative_equilibrium(heavy, SPIN, quaternion=quat)
    deflection = np.abs(free.positions - weightless.positions).max()
    ulps = 1e2 * np.finfo(float).eps
    assert (np.abs(falling.positions - free.positions).max()
            < 1e-9 * deflection + ulps * np.abs(free.positions).max())
    assert np.abs(falling.crv - free.crv).max() < (1e-9 + ulps) * np.abs(free.crv).max()
    for a, b in ((falling.velocities, free.velocities), (falling.crv_rates, free.crv_rates)):
        assert np.abs(a - b).max() < 1e-9 * np.abs(b).max()
    g_a = quat2rot(quat).T @ heavy.gravity
    shift = np.asarray(falling.beta_dot) - np.asarray(free.beta_dot)
    assert np.abs(shift - np.concatenate([g_a, np.zeros(3)])).max() < 1e-13 * 9.81, shift
    assert np.abs(np.asarray(falling.quaternion) - quat).max() == 0.0
