"""Nonlinear beam dynamics: modified Newmark-beta (eqs 3.26-3.27) with Newton sub-iterations.

Each step solves the discrete equations of motion (eq 3.24) at ``t + dt`` for the accelerations
``a = [eta_ddot; beta_dot]``; displacements and velocities follow the Newmark rules

    eta+  = eta + dt eta_dot + (1/2 - theta2) dt^2 eta_ddot + theta2 dt^2 eta_ddot+
    x_dot+ = x_dot + (1 - theta1) dt x_ddot + theta1 dt x_ddot+      (x = eta, and beta)

with ``theta1 = 1/2 + alpha``, ``theta2 = (theta1 + 1/2)^2 / 4`` (``alpha = 0``: trapezoidal rule,
no algorithmic damping).  The Newton matrix is ``M + theta1 dt C + theta2 dt^2 K`` from the
consistent tangents (rebuilt every iteration, or -- the default -- reused within the step while
the residual falls at least 4-fold per iteration); iterations stop when
``||r_k||_inf <= eps2 ||r_0||_inf`` (thesis section 4.2.2, eps2 = 1e-5 by default) or
``||r_k||_inf`` is below an absolute floor, or below the round-off level ``1e2 eps max |S|``
of the elastic forces (the strains in ``S eps`` carry round-off ``eps``), or when it stops
decreasing once below ``1e-7 ||r_0||`` (quadratic convergence has hit round-off).  That floor
is not applied to the six rigid-body rows of a free-flying model, which carry no elastic
forces: they must meet ``eps2 ||r_0||_inf`` or the absolute floor themselves, or stop falling
(at least 2-fold per iteration); accepted at the elastic floor they left a rigid-body
acceleration error ``~ floor / mass`` that integrated into a drift of ``beta`` (3e-9 relative
in 1 s on a beam of stiffness 1e8-1e9, ``tests/beam/test_rigid_limit.py``).

Free-flying models also advance the A frame: ``beta = [v; omega]`` with the velocity rule, the
attitude quaternion by the exact rotation for the mean rate ``(omega + omega+)/2`` (eq 3.3) and
the origin ``r_G`` by the trapezoidal rule on ``C_GA v``; gravity in A follows the attitude.

Robustness (full Newton, hence every free-flying step): each correction is shortened by a
backtracking line search on the residual's 2-norm, and a step whose iterations still fail is
redone as two steps of ``dt / 2`` (at most :data:`MAX_HALVINGS` deep) -- the same scheme, a
documented fallback reported by :func:`step_with_report` (:class:`StepReport`).  Why: on the
swept flying wing's undamped elevon doublets the constant-acceleration predictor lands where
the Newton matrix is nearly singular (the tangent stiffness there has an eigenvalue
``lambda ~ -0.94 / (theta2 dt^2)`` relative to the mass) and full Newton corrections overshoot
without bound, though the tangent is consistent (central differences, 1.6e-9 relative,
``tests/beam/test_free_newton.py``).  :func:`step_residual` exposes the step's residual and
Newton matrix as functions of the acceleration correction for such checks.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from numbers import Integral, Real

import numpy as np

from ..errors import ConvergenceError
from .assembly import (
    Terms,
    add_increment,
    assemble,
    back_substitute,
    band_system,
    evaluate,
    factorize,
    inertia_mode_of,
    solve,
    use_band,
)
from .band_newton import newton_band  # noqa: F401  (re-exported: the compiled loop)
from .band_step import (  # noqa: F401  (re-exported: the band path and the shared tangent)
    _MODEL_CONSTANTS,
    _NO_FACTORS,
    SharedTangent,
    _frozen,
    _model_constants,
    _newton_step_band,
    _no_convergence,
    _singular,
)
from .inertial_loads import attitude_columns, check_inertial, to_body
from .linear import newmark_parameters
from .model import BeamModel, BeamState, Loads
from .rotations import crv2tan, quat2rot, quat_step, skew
from .scatter import newmark_correct


def initial_accelerations(model: BeamModel, state: BeamState, loads: Loads | None = None, *,
                          gravity: bool = True, inertial: np.ndarray | None = None
                          ) -> BeamState:
    """The state with accelerations that satisfy the equations of motion at its time.

    Solves ``M a = -r(a = 0)`` (the residual is linear in the accelerations).

    Parameters
    ----------
    model
        The beam (every free DOF needs mass or inertia).
    state
        Positions, rates and A-frame velocity; its accelerations are replaced.
    loads
        Loads at the state's time; default ``model.loads``.
    gravity
        Include ``model.gravity``.
    inertial
        (nn, 6) dead loads ``[F_G, M_G]`` fixed in the inertial frame G (N, N m), at the
        state's time and attitude (:mod:`aeroctrl.beam.inertial_loads`); default none.
    """
    loads = model.loads if loads is None else loads
    loads = to_body(loads, check_inertial(model, inertial), state.quaternion)
    g = state.gravity_a(model) if gravity else np.zeros(3)
    z = np.zeros_like(state.positions)
    t = evaluate(model, state.positions, state.crv, state.velocities, state.crv_rates, z, z,
                 state.beta, np.zeros(6), g, loads, inertia_mode_of(model, True, g), True)
    r, m = assemble(model, t, 0.0, 0.0, 1.0, False)
    a, info = solve(model, np.ascontiguousarray(m), -r, False)
    if info != 0:
        raise ConvergenceError("initial accelerations: singular mass matrix (does every free "
                               "DOF have mass or inertia?)")
    acc = np.array(state.accelerations)
    crva = np.array(state.crv_accelerations)
    acc[:] = 0.0
    crva[:] = 0.0
    add_increment(model, acc, crva, a)
    bd = a[model.n_dof:] if model.free_flying else np.zeros(6)
    return state.replace(accelerations=acc, crv_accelerations=crva, beta_dot=bd)


LINE_SEARCH_CUTS = 10
"""Halvings of the full-Newton correction allowed by the backtracking line search (down to
1/1024 of the Newton step) before the step is declared stalled."""

MAX_HALVINGS = 3
"""Default depth of the sub-stepping fallback of :func:`step` (down to ``dt / 8``)."""

COMPILED_NEWTON = True
"""Modified-Newton steps of a banded structure on an A frame at rest (a clamped wing) run the
compiled loop of :func:`aeroctrl.beam.band_newton.newton_band` (the same iterations, criteria
and results to round-off); ``False``: the Python loop of :func:`_newton_step` for them too (the
reference of ``tests/beam/test_band_newton.py`` and of the ``beam_step`` benchmark)."""


@dataclass(frozen=True)
class StepReport:
    """Diagnostics of one :func:`step`.

    Attributes
    ----------
    substeps
        Newmark steps taken (1: the step converged at ``dt``; more: the fallback split it into
        steps of ``dt / 2^k``).
    dt_min
        Smallest sub-step (s).
    iterations
        Newton iterations of each accepted (sub-)step, in time order.
    line_search_cuts
        Halvings of Newton corrections by the line search, summed over the accepted steps.
    failures
        One line per attempt that raised :class:`~aeroctrl.errors.ConvergenceError` (its
        message), in the order they happened; empty when the step converged at ``dt``.
    load_interpolation
        How the sub-steps' loads were interpolated in time: ``"none"`` (no sub-steps),
        ``"loads"`` (linearly between ``start_loads`` / ``start_inertial`` and the end loads)
        or ``"generalised"`` (no start loads given: the start state's generalised forces, see
        :func:`step`).
    """

    substeps: int
    dt_min: float
    iterations: tuple[int, ...]
    line_search_cuts: int
    failures: tuple[str, ...]
    load_interpolation: str


def _attitude_columns(model: BeamModel, t: Terms, g: np.ndarray, omega0: np.ndarray,
                      omega1: np.ndarray, dt: float, t1: float) -> np.ndarray:
    """Derivative (n_total, 3) of the residual with respect to the angular-rate correction
    through gravity in A, which follows the attitude.

    ``chi+ = chi exp(phi)`` with ``phi = dt (omega + omega+) / 2``, so ``g_A = C(phi)^T g_0``
    and ``delta g_A = skew(g_A) T(phi) delta phi`` (``T`` of eq 3.6, body-frame
    perturbation); the residual depends on ``g_A`` as ``-(d r / d v_dot) g_A`` and
    ``omega+`` moves by ``theta1 dt`` per unit correction.  ``T(phi) ~ I`` for small
    ``phi``; the exact operator keeps the tangent consistent at large rates.
    """
    nd = model.n_dof
    phi = np.ascontiguousarray(0.5 * dt * (np.asarray(omega0) + np.asarray(omega1)))
    m_v = assemble(model, t, 0.0, 0.0, 1.0, False)[1][:, nd:nd + 3]
    return -(m_v @ skew(np.ascontiguousarray(g)) @ crv2tan(phi)) * 0.5 * dt * t1 * dt


def _residual(model: BeamModel, pos: np.ndarray, crv: np.ndarray, vel: np.ndarray,
              crvr: np.ndarray, acc: np.ndarray, crva: np.ndarray, beta: np.ndarray,
              beta_dot: np.ndarray, beta0: np.ndarray, q0: np.ndarray, dt: float,
              g_g: np.ndarray, loads: Loads, mode: int, coef: tuple[float, float, float],
              fast: bool, attitude_term: bool, inertial: np.ndarray | None = None
              ) -> np.ndarray:
    """The residual (n_total,) of the step's equations at an iterate (as in the Newton loop)."""
    band = use_band(model)
    g = g_g
    if model.free_flying:
        quat = quat_step(q0, np.ascontiguousarray(0.5 * (beta0[3:] + beta[3:])), dt)
        g = quat2rot(quat).T @ g_g
    else:
        quat = q0
        g = quat2rot(q0).T @ g_g
    loads = to_body(loads, inertial, quat)
    if fast:
        return band_system(model, pos, crv, vel, crvr, acc, crva, g, loads, mode, *coef,
                           want_jac=False)[0]
    t = evaluate(model, pos, crv, vel, crvr, acc, crva, beta, beta_dot, g, loads, mode, False,
                 None if attitude_term else coef)
    return assemble(model, t, *(coef if attitude_term else (1.0, 0.0, 0.0)), band)[0]


def step_residual(model: BeamModel, state: BeamState, dt: float, correction: np.ndarray,
                  loads: Loads | None = None, *, alpha: float = 0.0, gravity: bool = True,
                  jacobian: bool = False, inertial: np.ndarray | None = None
                  ) -> tuple[np.ndarray, np.ndarray | None]:
    """The residual of the Newmark step from ``state`` and its Newton matrix, as functions of
    the acceleration correction from the predictor.

    The unknowns of :func:`step` are the accelerations at ``t + dt``; the predictor keeps those
    of ``state``, and ``correction`` (n_total,) is added to them (and, through the Newmark
    rules, ``theta1 dt correction`` to the rates and ``theta2 dt^2 correction`` to the
    positions/CRVs and their A-frame counterparts; the attitude follows the mean rate).  The
    Newton matrix of :func:`step` must be the derivative of this residual with respect to
    ``correction`` (checked by central differences in ``tests/beam/test_free_newton.py``).

    Parameters
    ----------
    model, state, dt, loads, alpha, gravity, inertial
        As :func:`step`.
    correction
        (n_total,) acceleration correction (m/s^2, rad/s^2; rigid-body rows: ``beta_dot``).
    jacobian
        Also return the Newton matrix ``M + theta1 dt C + theta2 dt^2 K`` (with the attitude
        term of gravity) at this iterate, dense (n_total, n_total).

    Returns
    -------
    residual, matrix
        (n_total,) (N, N m) and the matrix or None.
    """
    loads = model.loads if loads is None else loads
    inertial = check_inertial(model, inertial)
    t1, t2 = newmark_parameters(alpha)
    nd = model.n_dof
    da = np.asarray(correction, float)
    acc = np.array(state.accelerations)
    crva = np.array(state.crv_accelerations)
    vel = np.array(state.velocities) + dt * acc
    crvr = np.array(state.crv_rates) + dt * crva
    pos = np.array(state.positions) + dt * np.asarray(state.velocities) + 0.5 * dt**2 * acc
    crv = np.array(state.crv) + dt * np.asarray(state.crv_rates) + 0.5 * dt**2 * crva
    newmark_correct(acc, crva, vel, crvr, pos, crv, model.node_dof,
                    np.ascontiguousarray(da[:nd]), t1 * dt, t2 * dt**2)
    beta_dot = np.array(state.beta_dot)
    beta = np.array(state.beta) + dt * beta_dot
    if model.free_flying:
        beta_dot += da[nd:]
        beta += t1 * dt * da[nd:]
    g_g = model.gravity if gravity else np.zeros(3)
    q0 = np.ascontiguousarray(state.quaternion)
    quat = quat_step(q0, np.ascontiguousarray(0.5 * (state.beta[3:] + beta[3:])), dt) \
        if model.free_flying else q0
    g = quat2rot(quat).T @ g_g
    mode = inertia_mode_of(model, True, np.ones(3))
    coef = (t2 * dt**2, t1 * dt, 1.0)
    t = evaluate(model, pos, crv, vel, crvr, acc, crva, beta, beta_dot, g,
                 to_body(loads, inertial, quat), mode, jacobian, None)
    r, a = assemble(model, t, *coef, False)
    if not jacobian:
        return r, None
    if model.free_flying and np.any(g_g != 0):
        a[:, nd + 3:] += _attitude_columns(model, t, g, state.beta[3:], beta[3:], dt, t1)
    if model.free_flying and inertial is not None:
        phi = 0.5 * dt * (np.asarray(state.beta[3:]) + beta[3:])
        a[:, nd + 3:] += attitude_columns(model, pos, crv, inertial, quat, phi,
                                          0.5 * dt * t1 * dt)
    return r, a


def _start_residual(model: BeamModel, state: BeamState, loads: Loads,
                    gravity: bool, inertial: np.ndarray | None = None) -> np.ndarray:
    """The residual (n_total,) of the equations at ``state`` (its own accelerations and
    attitude) under ``loads``: the difference between the generalised forces of ``loads`` and
    of the loads ``state`` is in equilibrium with, at its configuration."""
    g = state.gravity_a(model) if gravity else np.zeros(3)
    loads = to_body(loads, inertial, state.quaternion)
    t = evaluate(model, state.positions, state.crv, state.velocities, state.crv_rates,
                 state.accelerations, state.crv_accelerations, state.beta, state.beta_dot, g,
                 loads, inertia_mode_of(model, True, np.ones(3)), False, None)
    return assemble(model, t, 1.0, 0.0, 0.0, use_band(model))[0]


def _newton_step(model: BeamModel, state: BeamState, dt: float, loads: Loads, alpha: float,
                 tolerance: float, abs_tolerance: float, max_iterations: int, gravity: bool,
                 newton: str, offset: np.ndarray | None = None,
                 inertial: np.ndarray | None = None, shared: SharedTangent | None = None
                 ) -> tuple[BeamState, list[float], int]:
    """One Newmark step of ``dt`` by Newton iterations (see :func:`step`); returns the state,
    the residual history and the number of line-search cuts.  ``offset`` (n_total,): a constant
    added to the residual (the load interpolation of sub-steps); ``inertial`` (nn, 6): dead
    loads fixed in G, turned into A by the iterate's attitude; ``shared``: the matrix of an
    earlier solve from ``state`` (:class:`SharedTangent`, modified Newton only).  Raises
    ConvergenceError."""
    t1, t2 = newmark_parameters(alpha)
    nd = model.n_dof
    ff = model.free_flying
    full = newton == "full" or ff
    constants = _model_constants(model)
    floor, mode, band, no_gravity = constants[:4]
    key = (id(model), float(alpha), bool(gravity), bool(band))
    if (COMPILED_NEWTON and band and not full and not np.count_nonzero(state.beta)
            and not np.count_nonzero(state.beta_dot)):  # (the band kernel's case: A at rest)
        return _newton_step_band(model, state, dt, loads, inertial, gravity and not no_gravity,
                                 mode, t1, t2, tolerance, abs_tolerance, floor, max_iterations,
                                 offset, shared, key, constants)
    # predictor: accelerations kept constant over the step
    acc = np.array(state.accelerations)
    crva = np.array(state.crv_accelerations)
    vel = np.array(state.velocities) + dt * acc
    crvr = np.array(state.crv_rates) + dt * crva
    pos = np.array(state.positions) + dt * np.asarray(state.velocities) + 0.5 * dt**2 * acc
    crv = np.array(state.crv) + dt * np.asarray(state.crv_rates) + 0.5 * dt**2 * crva
    beta_dot = np.array(state.beta_dot)
    beta = np.array(state.beta) + dt * beta_dot
    q0 = np.ascontiguousarray(state.quaternion)
    quat = q0.copy()
    g_g = model.gravity if gravity else np.zeros(3)
    attitude_term = ff and bool(np.any(g_g != 0))
    coef = (t2 * dt**2, t1 * dt, 1.0)
    history: list[float] = []
    rigid_history: list[float] = []
    factors = None
    if shared is not None and (full or offset is not None):
        shared = None
    if (shared is not None and shared.state is state and shared.dt == dt
            and shared.key == key):
        factors = shared.factors  # the predictor's matrix of an earlier solve of this step
        shared.reused += factors is not None
    r0 = 0.0
    g = quat2rot(quat).T @ g_g
    # band kernel: fixed A frame (the rates of a prescribed frame motion stay as given)
    fast = band and not (np.any(beta) or np.any(beta_dot))
    cuts = 0
    trial = None  # residual of the accepted line-search trial: the next iterate's residual
    ld = to_body(loads, inertial, quat)
    for it in range(max_iterations + 1):
        if ff:
            quat = quat_step(q0, np.ascontiguousarray(0.5 * (state.beta[3:] + beta[3:])), dt)
            g = quat2rot(quat).T @ g_g
            ld = to_body(loads, inertial, quat)
        need_matrix = factors is None
        if trial is not None and not need_matrix:
            r = trial
        elif fast:
            r, a = band_system(model, pos, crv, vel, crvr, acc, crva, g, ld, mode, *coef,
                               want_jac=need_matrix)
        else:
            t = evaluate(model, pos, crv, vel, crvr, acc, crva, beta, beta_dot, g, ld, mode,
                         need_matrix, None if attitude_term else coef)
            if attitude_term:
                r, a = assemble(model, t, coef[0], coef[1], coef[2], band)
            else:
                r, a = assemble(model, t, 1.0, 0.0, 0.0, band)
        if offset is not None and r is not trial:
            r = r + offset
        res = float(np.abs(r).max()) if r.size else 0.0
        history.append(res)
        if it == 0:
            r0 = res
        # the rigid-body rows carry no elastic forces, so the elastic round-off floor does not
        # apply to them: accepted at it, they leave an acceleration error ~ floor / mass that
        # the step integrates into a drift of beta.  They meet the tolerances themselves, or
        # stop falling (their own round-off).
        rigid = float(np.abs(r[nd:]).max()) if ff else 0.0
        rigid_history.append(rigid)
        rigid_done = (rigid <= max(tolerance * r0, abs_tolerance)
                      or (it >= 1 and rigid > 0.5 * rigid_history[-2]))
        if res <= max(tolerance * r0, abs_tolerance, floor) and rigid_done:
            break
        # stagnation far below the first residual: Newton has reached round-off
        if it >= 2 and res > 0.5 * history[-2] and res < 1e-7 * r0 and rigid_done:
            break
        if it == max_iterations or not np.isfinite(res):
            bound = max(tolerance * r0, abs_tolerance, floor)
            what = f"residual {res:.3e} > {bound:.3e}"
            if res <= bound and not rigid_done:
                what = (f"rigid-body rows' residual {rigid:.3e} > "
                        f"{max(tolerance * r0, abs_tolerance):.3e} (all rows {res:.3e})")
            raise _no_convergence(state, dt, what, history)
        if it > 0 and factors is not None and (full or res > 0.25 * history[-2]):
            # rebuild the iteration matrix at this iterate
            factors = None
            if fast:
                r, a = band_system(model, pos, crv, vel, crvr, acc, crva, g, ld, mode,
                                   *coef, want_jac=True)
            else:
                t = evaluate(model, pos, crv, vel, crvr, acc, crva, beta, beta_dot, g, ld,
                             mode, True, None if attitude_term else coef)
                r, a = assemble(model, t, *(coef if attitude_term else (1.0, 0.0, 0.0)),
                                band)
            if offset is not None:
                r = r + offset
        if factors is None:
            if attitude_term:
                a[:, nd + 3:] += _attitude_columns(model, t, g, state.beta[3:], beta[3:], dt, t1)
            if ff and inertial is not None:  # free-flying: dense matrix (never banded)
                phi = 0.5 * dt * (np.asarray(state.beta[3:]) + beta[3:])
                a[:, nd + 3:] += attitude_columns(model, pos, crv, inertial, quat, phi,
                                                  0.5 * dt * t1 * dt)
            if not band:
                a = np.ascontiguousarray(a)
            factors = factorize(model, a, band)
            if factors[2] != 0:
                raise _singular(state, dt, factors[2], history)
            if shared is not None and it == 0:  # the matrix at the predictor
                shared.state, shared.dt, shared.key, shared.factors = state, dt, key, factors
        da = back_substitute(model, factors[0], factors[1], -r, band)
        trial = None
        lam, done = 0.0, 1.0  # fraction of the Newton step applied, fraction to apply
        for cut in range(LINE_SEARCH_CUTS + 1):
            inc = (done - lam) * da
            lam = done
            newmark_correct(acc, crva, vel, crvr, pos, crv, model.node_dof, inc, t1 * dt,
                            t2 * dt**2)
            if ff:
                beta_dot += inc[nd:]
                beta += t1 * dt * inc[nd:]
            if not full:
                break
            # backtracking on the residual norm (the matrix is the tangent at this iterate)
            trial = _residual(model, pos, crv, vel, crvr, acc, crva, beta, beta_dot, state.beta,
                              q0, dt, g_g, loads, mode, coef, fast, attitude_term, inertial)
            if offset is not None:
                trial = trial + offset
            rt = float(np.abs(trial).max()) if trial.size else 0.0
            # merit: the 2-norm, for which the Newton direction of the exact tangent descends
            if (np.linalg.norm(trial) <= (1.0 - 1e-4 * lam) * np.linalg.norm(r)
                    or rt <= max(tolerance * r0, abs_tolerance, floor)):
                break
            if cut == LINE_SEARCH_CUTS:
                hist = ", ".join(f"{h:.3e}" for h in history)
                raise ConvergenceError(
                    f"dynamic beam step at t = {state.time + dt:.6g} s (dt = {dt:.3g} s): the "
                    f"Newton direction of iteration {it} does not reduce the residual "
                    f"{res:.3e} down to a step of {lam:.3g} of it (history: {hist})", history)
            cuts += 1
            done = 0.5 * lam
    origin = np.array(state.origin)
    if ff:
        c0 = quat2rot(q0)
        c1 = quat2rot(quat)
        origin = origin + 0.5 * dt * (c0 @ state.beta[:3] + c1 @ beta[:3])
    new = state.replace(positions=pos, crv=crv, velocities=vel, crv_rates=crvr,
                        accelerations=acc, crv_accelerations=crva, beta=beta,
                        beta_dot=beta_dot, quaternion=quat, origin=origin,
                        time=state.time + dt)
    return new, history, cuts


def step(model: BeamModel, state: BeamState, dt: float, loads: Loads | None = None, *,
         alpha: float = 0.0, tolerance: float = 1e-5, abs_tolerance: float = 1e-9,
         max_iterations: int = 30, gravity: bool = True, newton: str = "modified",
         max_halvings: int = MAX_HALVINGS, start_loads: Loads | None = None,
         inertial: np.ndarray | None = None, start_inertial: np.ndarray | None = None,
         tangent: SharedTangent | None = None) -> BeamState:
    """Advance one time step.

    Parameters
    ----------
    model
        The beam.
    state
        State at time t (its accelerations must satisfy the equations, e.g. from
        :func:`initial_accelerations` or a previous step).
    dt
        Time step (s).
    loads
        Loads at ``t + dt`` (default ``model.loads``).
    alpha
        Algorithmic damping of eq 3.27 (>= 0).
    tolerance, abs_tolerance
        eps2 (relative to the first residual of the step) and an absolute floor (N, N m).
    max_iterations
        Newton iterations allowed.
    gravity
        Include ``model.gravity``.
    newton
        ``"full"``: the consistent iteration matrix ``M + theta1 dt C + theta2 dt^2 K`` is
        rebuilt and factorised every iteration (Newton-Raphson), each correction shortened by
        a backtracking line search (halvings, at most :data:`LINE_SEARCH_CUTS`) until the
        residual's 2-norm falls (Armijo, ``|r(s)| <= (1 - 1e-4 s) |r|``: the Newton direction
        of the consistent tangent descends in it); ``"modified"``: it is
        built at the predictor and reused while each iteration reduces the residual at least
        4-fold, rebuilt otherwise (the converged state is the same to the tolerance; fewer,
        cheaper kernel evaluations per step).  Free-flying models always use ``"full"``: with
        the rigid-body freedoms the iteration matrix of a flexible, spinning structure can be
        ill-conditioned (condition ~1e8 measured for a 2 m beam with dt = 0.01 s), and a
        matrix one iteration old then sends the iterate off after a first good correction.
    max_halvings
        Sub-stepping fallback: when the Newton iterations at ``dt`` fail, the step is redone as
        two steps of ``dt / 2`` (each of which may split again), at most ``max_halvings``
        times deep (0: no fallback).  The sub-steps are the same Newmark scheme with the same
        ``alpha`` and tolerances -- a smaller step of the same second-order rule, not a
        change of the equations -- and the returned state is at ``t + dt`` with accelerations
        that satisfy the equations there.  Why it is needed: the iteration matrix is
        ``M (I + theta2 dt^2 M^-1 K) + ...``; where the tangent stiffness ``K`` has an
        eigenvalue ``lambda < 0`` relative to ``M`` (geometric stiffness of large internal
        forces on a freedom with little inertia), it is singular at
        ``lambda = -1 / (theta2 dt^2)`` and Newton diverges near it (measured on the swept
        flying wing, ``tests/beam/test_free_newton.py``); ``dt / 2`` moves the singularity 4
        times further away.  What happened is in :func:`step_with_report`.
    start_loads
        Loads at ``t`` (those ``state`` is in equilibrium with); sub-steps then use loads
        interpolated linearly in time.  Without them the generalised forces are interpolated:
        ``state`` satisfies ``I(q_t) = F(q_t; f_t)`` (inertial and elastic against applied
        forces), so a sub-step ending at ``t + w dt`` solves
        ``r(q; f_end) - (1 - w) r(q_t; f_end) = 0``, which is the linear interpolation of the
        loads up to the change of the follower (and dead-moment) generalised forces with the
        configuration over the step (``StepReport.load_interpolation = "generalised"``); the
        last sub-step ends on the exact equations at ``t + dt``.
    inertial
        (nn, 6) dead loads ``[F_G, M_G]`` per node whose direction is fixed in the inertial
        frame G (N, N m), at ``t + dt``; default none.  They are added to the dead A-frame
        loads as ``C_AG [F_G, M_G]`` with the attitude of each Newton iterate, and the Newton
        matrix carries their dependence on the angular rate
        (:func:`aeroctrl.beam.inertial_loads.attitude_columns`).  On a clamped model (A fixed)
        this is a constant rotation by the state's attitude.
    start_inertial
        (nn, 6) the same at ``t``: sub-steps then interpolate them linearly in time (and the
        A-frame loads between ``start_loads`` and ``loads``, constant without
        ``start_loads``); without either the generalised forces are interpolated.
    tangent
        A :class:`SharedTangent` shared by repeated solves of this step from ``state`` (FSI
        sub-iterations): the first one stores its Newton matrix at the predictor there, the
        later ones start from it (``newton = "modified"``; the same tolerance); default none.

    Returns
    -------
    BeamState
        The state at ``t + dt``.

    Raises
    ------
    ConvergenceError
        Naming the time and the residual history of the step at ``dt`` (its ``history``),
        with the failure of the deepest sub-step when the fallback did not converge either.
    """
    return step_with_report(model, state, dt, loads, alpha=alpha, tolerance=tolerance,
                            abs_tolerance=abs_tolerance, max_iterations=max_iterations,
                            gravity=gravity, newton=newton, max_halvings=max_halvings,
                            start_loads=start_loads, inertial=inertial,
                            start_inertial=start_inertial, tangent=tangent)[0]


def step_with_report(model: BeamModel, state: BeamState, dt: float, loads: Loads | None = None,
                     *, alpha: float = 0.0, tolerance: float = 1e-5,
                     abs_tolerance: float = 1e-9, max_iterations: int = 30,
                     gravity: bool = True, newton: str = "modified",
                     max_halvings: int = MAX_HALVINGS, start_loads: Loads | None = None,
                     inertial: np.ndarray | None = None,
                     start_inertial: np.ndarray | None = None,
                     tangent: SharedTangent | None = None
                     ) -> tuple[BeamState, StepReport]:
    """:func:`step`, also returning its :class:`StepReport` (sub-steps, iterations, failures).

    Parameters
    ----------
    model, state, dt, loads, alpha, tolerance, abs_tolerance, max_iterations, gravity, newton,
    max_halvings, start_loads, inertial, start_inertial, tangent
        As :func:`step`.
    """
    if newton not in ("full", "modified"):
        raise ValueError(f"newton = {newton!r}: allowed values are full, modified")
    if not (isinstance(max_halvings, int) and max_halvings >= 0):
        raise ValueError(f"max_halvings = {max_halvings!r}: allowed values are integers >= 0")
    if not ((type(max_iterations) is int or (isinstance(max_iterations, Integral)
                                              and not isinstance(max_iterations, bool)))
            and max_iterations >= 0):
        raise ValueError(f"max_iterations = {max_iterations!r}: allowed values are integers >= 0")
    if not ((type(dt) is float or isinstance(dt, Real)) and math.isfinite(dt) and dt > 0.0):
        raise ValueError(f"dt = {dt!r}: allowed values are finite numbers > 0 (s)")
    loads = model.loads if loads is None else loads
    inertial = check_inertial(model, inertial)
    start_inertial = check_inertial(model, start_inertial)
    args = (alpha, tolerance, abs_tolerance, max_iterations, gravity, newton)
    t0 = state.time
    prior = None  # the first attempt's failure, which the fallback below starts from
    if abs((t0 + dt - t0) / dt - 1.0) < 1e-12:  # (load_at's test: the end loads as given)
        # the first attempt, at dt under the end loads: what the fallback's first call does
        try:
            new, hist, c = _newton_step(model, state, dt, loads, *args, offset=None,
                                        inertial=inertial, shared=tangent)
        except ConvergenceError as exc:
            prior = exc
        else:
            return new, StepReport(1, dt, (len(hist) - 1,), c, (), "none")
    iterations: list[int] = []
    sizes: list[float] = []
    failures: list[str] = []
    cuts = [0]
    first: list[ConvergenceError] = []

    start_residual: list[np.ndarray] = []

    def load_at(time: float) -> tuple[Loads, np.ndarray | None, np.ndarray | None]:
        w = (time - t0) / dt
        if abs(w - 1.0) < 1e-12:
            return loads, None, inertial
        if start_loads is not None or start_inertial is not None:
            sl = loads if start_loads is None else start_loads
            ig = inertial
            if start_inertial is not None:
                ig = check_inertial(model, (1.0 - w) * start_inertial
                                    + w * _or_zero(model, inertial))
            return sl.scaled(1.0 - w) + loads.scaled(w), None, ig
        if not start_residual:
            start_residual.append(_start_residual(model, state, loads, gravity, inertial))
        return loads, -(1.0 - w) * start_residual[0], inertial

    def advance(st: BeamState, h: float, depth: int) -> BeamState:
        try:
            if depth == 0 and prior is not None:
                raise prior  # the first attempt above failed: not repeated
            ld, off, ig = load_at(st.time + h)
            new, hist, c = _newton_step(model, st, h, ld, *args, offset=off, inertial=ig,
                                        shared=tangent if depth == 0 else None)
        except ConvergenceError as exc:
            failures.append(str(exc))
            if not first:
                first.append(exc)
            if depth >= max_halvings:
                raise
            mid = advance(st, 0.5 * h, depth + 1)
            return advance(mid, 0.5 * h, depth + 1)
        iterations.append(len(hist) - 1)
        sizes.append(h)
        cuts[0] += c
        return new

    try:
        new = advance(state, dt, 0)
    except ConvergenceError as exc:
        if exc is first[0]:
            raise
        raise ConvergenceError(
            f"{str(first[0]).split(' (history')[0]}; halving dt {max_halvings} times did not "
            f"converge either: {exc}", first[0].history) from exc
    n = len(iterations)
    how = "none" if n == 1 else ("loads" if start_loads is not None or start_inertial is not None
                                 else "generalised")
    return new, StepReport(n, min(sizes), tuple(iterations), cuts[0], tuple(failures), how)


def _or_zero(model: BeamModel, a: np.ndarray | None) -> np.ndarray:
    return np.zeros((model.n_nodes, 6)) if a is None else a


def simulate(model: BeamModel, state: BeamState, dt: float, n_steps: int,
             loads: Loads | Callable[[float], Loads] | None = None, *,
             alpha: float = 0.0, tolerance: float = 1e-5, abs_tolerance: float = 1e-9,
             max_iterations: int = 30, gravity: bool = True,
             consistent_start: bool = True, newton: str = "modified",
             inertial: np.ndarray | Callable[[float], np.ndarray] | None = None
             ) -> list[BeamState]:
    """Integrate ``n_steps`` steps; returns the states at ``t0, t0 + dt, ...`` (n_steps + 1).

    Parameters
    ----------
    model
        The beam.
    state
        Initial state at ``t0``.
    dt
        Time step (s).
    n_steps
        Number of steps.
    loads
        Fixed loads, or a function of time (s) giving the loads at that time; default
        ``model.loads``.
    alpha, tolerance, abs_tolerance, max_iterations, gravity, newton
        As :func:`step`.
    consistent_start
        Compute the initial accelerations from the equations of motion
        (:func:`initial_accelerations`); otherwise ``state``'s must already satisfy them.
    inertial
        Dead loads fixed in the inertial frame (see :func:`step`): a (nn, 6) array
        ``[F_G, M_G]`` per node (N, N m), or a function of time (s) giving it; default none.
        Sub-steps of the fallback interpolate the generalised forces (see :func:`step`).
    """
    def at(time: float) -> Loads | None:
        return loads(time) if callable(loads) else loads

    def inertial_at(time: float) -> np.ndarray | None:
        return inertial(time) if callable(inertial) else inertial

    if consistent_start:
        state = initial_accelerations(model, state, at(state.time), gravity=gravity,
                                      inertial=inertial_at(state.time))
    out = [state]
    for _ in range(n_steps):
        state = step(model, state, dt, at(state.time + dt), alpha=alpha, tolerance=tolerance,
                     abs_tolerance=abs_tolerance, max_iterations=max_iterations,
                     gravity=gravity, newton=newton, inertial=inertial_at(state.time + dt))
        out.append(state)
    return out
