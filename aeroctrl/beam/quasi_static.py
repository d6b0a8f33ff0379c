"""The free-flying beam started on its quasi-static (relative-equilibrium) deformation.

A flexible structure moving with a rigid-body velocity ``beta = [v_A; omega_A]`` carries
inertial loads -- the centrifugal load of the spin and, for a body that is not spinning about a
principal axis, the Euler loads of its angular acceleration -- and in the limit of a very stiff
structure its deformation follows them quasi-statically: ``eta ~ K^-1 f(t) = O(1/stiffness)``.
Started *undeformed* under those loads, a stiff beam rings about that deformation at its
(high, undamped) natural frequencies with a velocity amplitude ``~ omega_n |eta| ~
stiffness^-1/2``, far above the ``O(1/stiffness)`` by which its rigid-body motion differs from
that of a rigid body with the same inertia.  :func:`relative_equilibrium` returns the start
without that initial-condition transient:

1. **Configuration.**  The elastic DOFs ``eta`` and the rigid-body acceleration ``beta_dot``
   solve all rows of the residual ``r(eta, eta_dot, eta_ddot = 0, beta, beta_dot) = 0`` of
   :func:`aeroctrl.beam.assembly.state_residual` (eq 3.24: the elastic rows are the
   equilibrium of the elastic forces with the inertial loads of the motion, the six rigid-body
   rows the Newton-Euler equations of the deformed body), by Newton iterations on
   ``x = [eta; beta_dot]`` with the Jacobian ``[K_eta | M_beta]`` of
   :func:`aeroctrl.beam.assembly.state_tangents`.
2. **Rates.**  Along the motion the quasi-static solution moves with ``beta``: differentiating
   ``r(x(t), beta(t)) = 0`` in time with the elastic accelerations' own rate neglected gives
   ``[K_eta | M_beta] [eta_dot; beta_ddot] = -C_beta beta_dot`` (``C_beta = d r / d beta``).
   Step 1 is repeated with these ``eta_dot`` (they enter the gyroscopic and momentum terms)
   until they settle.  Uniform gravity enters every row only as ``v_dot - g_A``: it changes
   ``beta_dot`` (by ``g_A``) and ``beta_ddot``, never the deformation or its rates, so the
   turning of ``g_A`` with the attitude needs no term here.

The neglected terms are the inertia of the quasi-static accelerations, ``M eta_ddot`` with
``eta_ddot = O(1/stiffness)``, a load that changes the deformation by ``O(1/stiffness^2)``: a
start ``O(stiffness^-3/2)`` off the slow motion in velocity, against the ``stiffness^-1/2`` of
the undeformed start (``tests/beam/test_rigid_limit.py``).  The body node stays fixed in A
(it carries the A frame), so the deformation is measured from it.
"""

from __future__ import annotations

import numpy as np

from ..errors import ConvergenceError
from .assembly import add_increment, state_residual, state_tangents
from .linear import check_mass
from .model import BeamModel, BeamState, Loads


def _vector(value: object, name: str, size: int) -> np.ndarray:
    a = np.asarray(value, float)
    if a.shape != (size,):
        raise ValueError(f"relative_equilibrium: {name} has shape {a.shape}; allowed: "
                         f"({size},)")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"relative_equilibrium: {name} = {a.tolist()}; allowed: finite values")
    return a


def relative_equilibrium(model: BeamModel, beta: np.ndarray, *,
                         quaternion: np.ndarray | None = None,
                         origin: np.ndarray | None = None, loads: Loads | None = None,
                         gravity: bool = True, rates: bool = True, tolerance: float = 1e-12,
                         max_iterations: int = 30) -> BeamState:
    """Free-flying beam state in the quasi-static deformation of a rigid-body motion.

    Parameters
    ----------
    model
        A free-flying beam (``boundary = "free_flying"``) with mass.
    beta
        (6,) A-frame velocity ``[v_A; omega_A]``, A components (m/s, rad/s).
    quaternion
        (4,) attitude of A in G (default identity); it sets the direction of gravity in A.
    origin
        (3,) position of the A origin in G (m); default zero.
    loads
        Loads fixed in A or following the nodes (constant in time); default none (free flight),
        not ``model.loads``.
    gravity
        Include ``model.gravity`` (uniform gravity does not deform a free body; it enters
        ``beta_dot``).
    rates
        Give the elastic DOFs the rates of the quasi-static solution along the motion (step 2
        of the module notes); False: elastic rates zero.
    tolerance
        Newton stops when the correction of the elastic DOFs is at most
        ``tolerance max(1 m, size)`` (m or rad; ``size`` the largest extent of the reference
        structure) and that of ``beta_dot`` at most ``tolerance (1 + |beta_dot|_inf)``; the
        rate passes stop when the elastic rates change by at most
        ``tolerance max(1 m, size) (1 + |beta|_inf)`` (1/s).
    max_iterations
        Newton iterations per pass, and rate passes.

    Returns
    -------
    BeamState
        Deformed positions and CRVs, elastic rates (or zero), zero elastic accelerations, the
        given ``beta``, the ``beta_dot`` of the rigid-body rows, the attitude and the origin.
        Every row of :func:`~aeroctrl.beam.assembly.state_residual` vanishes there to the
        Newton tolerance (round-off ``~eps`` times the elastic forces).

    Raises
    ------
    ValueError
        When the model is not free-flying, or ``beta`` / ``quaternion`` / ``origin`` have the
        wrong shape or non-finite values, or ``tolerance`` / ``max_iterations`` are not
        positive.
    ConvergenceError
        When the Newton iterations or the rate passes do not meet the tolerance.
    """
    if not model.free_flying:
        raise ValueError("relative_equilibrium: the model is not free-flying; allowed: a beam "
                         "with boundary = \"free_flying\"")
    check_mass(model, "relative_equilibrium")
    beta = _vector(beta, "beta", 6)
    quat = _vector([1.0, 0.0, 0.0, 0.0] if quaternion is None else quaternion, "quaternion", 4)
    if abs(np.linalg.norm(quat) - 1.0) > 1e-12:
        raise ValueError(f"relative_equilibrium: quaternion has norm {np.linalg.norm(quat):.6g};"
                         " allowed: unit quaternions")
    org = _vector(np.zeros(3) if origin is None else origin, "origin", 3)
    if not (tolerance > 0.0):
        raise ValueError(f"relative_equilibrium: tolerance = {tolerance!r}; allowed: > 0")
    if not (isinstance(max_iterations, int) and max_iterations >= 1):
        raise ValueError(f"relative_equilibrium: max_iterations = {max_iterations!r}; allowed: "
                         "integers >= 1")
    loads = Loads.zeros(model.n_nodes) if loads is None else loads
    nd = model.n_dof
    size = max(float(np.ptp(model.positions, axis=0).max()), 1.0)
    z = np.zeros((model.n_nodes, 3))
    state = BeamState.reference(model).replace(beta=beta, quaternion=quat, origin=org)
    eta_dot = np.zeros(nd)
    for _ in range(max_iterations):
        nodal = model.nodal_array(eta_dot)
        state = state.replace(velocities=nodal[:, :3], crv_rates=nodal[:, 3:],
                              accelerations=z, crv_accelerations=z)
        state = _configuration(model, state, loads, gravity, tolerance, size, max_iterations)
        if not rates:
            return state
        new = _elastic_rates(model, state, loads, gravity)
        change = float(np.abs(new - eta_dot).max(initial=0.0))
        eta_dot = new
        if change <= tolerance * size * (1.0 + float(np.abs(beta).max())):
            nodal = model.nodal_array(eta_dot)
            # the rates enter the residual (momentum of the elastic motion): one last solve
            state = state.replace(velocities=nodal[:, :3], crv_rates=nodal[:, 3:])
            return _configuration(model, state, loads, gravity, tolerance, size,
                                  max_iterations)
    raise ConvergenceError(f"relative_equilibrium: the elastic rates did not settle in "
                           f"{max_iterations} passes (last change {change:.3e} 1/s)")


def _configuration(model: BeamModel, state: BeamState, loads: Loads, gravity: bool,
                   tolerance: float, size: float, max_iterations: int) -> BeamState:
    """Newton on ``x = [eta; beta_dot]`` for ``r = 0`` at the state's rates (step 1)."""
    nd = model.n_dof
    pos = np.array(state.positions)
    crv = np.array(state.crv)
    beta_dot = np.array(state.beta_dot)
    history: list[float] = []
    for _ in range(max_iterations):
        st = state.replace(positions=pos, crv=crv, beta_dot=beta_dot)
        r = state_residual(model, st, loads, gravity)
        k, _, m = state_tangents(model, st, loads, gravity)
        jac = k.copy()
        jac[:, nd:] = m[:, nd:]
        dx = np.linalg.solve(jac, -r)
        history.append(float(np.abs(r).max()))
        add_increment(model, pos, crv, dx)
        beta_dot += dx[nd:]
        if (np.abs(dx[:nd]).max(initial=0.0) <= tolerance * size
                and np.abs(dx[nd:]).max() <= tolerance * (1.0 + np.abs(beta_dot).max())):
            return state.replace(positions=pos, crv=crv, beta_dot=beta_dot)
    hist = ", ".join(f"{h:.3e}" for h in history)
    raise ConvergenceError(f"relative_equilibrium: Newton did not meet tolerance {tolerance:.1e}"
                           f" in {max_iterations} iterations (residual history: {hist})",
                           history)


def _elastic_rates(model: BeamModel, state: BeamState, loads: Loads, gravity: bool
                   ) -> np.ndarray:
    """``eta_dot`` (n_dof,) of the quasi-static solution along the motion (step 2)."""
    nd = model.n_dof
    k, c, m = state_tangents(model, state, loads, gravity)
    jac = k.copy()
    jac[:, nd:] = m[:, nd:]
    return np.linalg.solve(jac, -c[:, nd:] @ np.asarray(state.beta_dot))[:nd]
