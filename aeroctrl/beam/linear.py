"""Consistent linearisation, natural modes and discrete-time state-space forms of the beam.

* :func:`linearise` -- tangent ``M, C, K`` (eqs 3.30-3.31) of the residual about any state
  (deformed, moving, rotating A frame), including gyroscopic damping and stiffness, follower-load
  and gravity stiffness, the attitude dependence of gravity and the input matrix of nodal loads.
* :func:`natural_modes` -- eq 3.33 with ``x_b = [eta; int beta]``, mass-orthonormalised; a
  free-flying model has six zero-frequency rigid-body modes.
* :func:`state_space` -- the implicit discrete-time model ``E x+ + F u+ = A x + B u`` of
  eq 3.38 obtained by applying the Newmark-beta rules (eq 3.34) to the linear equations, states
  ``x = [d eta; d eta_dot; d beta; d Theta]``.
* :func:`modal_state_space` -- the canonical modal form in the aerodynamics' reduced time,
  eqs 3.39-3.40 with zero-order hold, scaled by :class:`aeroctrl.scaling.Scaling`.

Sign convention: the linear equations are ``M x_ddot + C x_dot + K x + K_att dTheta = G u``,
where ``u`` are nodal forces and moments in the A frame (N, N m) at every node.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from ..scaling import Scaling
from .assembly import state_tangents
from .model import BeamModel, BeamState, Loads
from .rotations import crv2rot, crv2tan, skew


@dataclass(frozen=True)
class LinearBeam:
    """Linearised beam about a reference (eq 3.30).

    Attributes
    ----------
    M, C, K
        (n, n) tangent mass, damping and stiffness over ``[eta; beta]`` (n = ``model.n_total``);
        the rigid-body columns of ``K`` are zero.
    K_attitude
        (n, 3) derivative of the residual with respect to a small rotation of the A frame
        (gravity only), or zeros.
    G
        (n, 6 nn) generalised forces of unit nodal forces/moments in A (``d Q_ext / d u``).
    n_dof
        Structural DOFs; the last ``n - n_dof`` are ``[v; omega]``.
    free_flying
        Whether the model has rigid-body DOFs.
    """

    M: np.ndarray
    C: np.ndarray
    K: np.ndarray
    K_attitude: np.ndarray
    G: np.ndarray
    n_dof: int
    free_flying: bool


def input_matrix(model: BeamModel, state: BeamState) -> np.ndarray:
    """``G = d Q_ext / d u`` (n_total, 6 nn) for nodal forces and moments ``u`` in the A frame.

    A force ``F`` at node i does virtual work ``dR_i . F``; a moment ``M`` does
    ``d psi_i . T^T C_BA M`` (eq 3.20); the rigid-body rows carry the resultant force and moment
    about the A origin.

    Parameters
    ----------
    model
        The beam.
    state
        Reference configuration (its nodal CRVs and positions).

    Returns
    -------
    numpy.ndarray
        ``(n_total, 6 nn)``; input columns ``[F_A, M_A]`` per node (N, N m).
    """
    nn = model.n_nodes
    g = np.zeros((model.n_total, 6 * nn))
    for n in range(nn):
        psi = np.ascontiguousarray(state.crv[n])
        tm = crv2tan(psi).T @ crv2rot(psi).T
        d = model.node_dof[n]
        if d >= 0:
            g[d:d + 3, 6 * n:6 * n + 3] = np.eye(3)
            g[d + 3:d + 6, 6 * n + 3:6 * n + 6] = tm
        if model.free_flying:
            rb = model.n_dof
            g[rb:rb + 3, 6 * n:6 * n + 3] = np.eye(3)
            g[rb + 3:rb + 6, 6 * n:6 * n + 3] = skew(np.ascontiguousarray(state.positions[n]))
            g[rb + 3:rb + 6, 6 * n + 3:6 * n + 6] = np.eye(3)
    return g


def linearise(model: BeamModel, state: BeamState | None = None, loads: Loads | None = None, *,
              gravity: bool = True) -> LinearBeam:
    """Tangent matrices at ``state`` (default: undeformed, at rest) under ``loads``.

    Parameters
    ----------
    model
        The beam.
    state
        Reference condition (any deformation, rates and A-frame motion).
    loads
        The loads acting at the reference (their follower parts add load stiffness); default
        ``model.loads``.
    gravity
        Include ``model.gravity``.
    """
    state = BeamState.reference(model) if state is None else state
    k, c, m = state_tangents(model, state, loads, gravity=gravity)
    katt = np.zeros((model.n_total, 3))
    if model.free_flying and gravity and np.any(model.gravity != 0):
        # gravity enters as -g_A next to v_dot (elements.py): d r/d g_A = -d r/d v_dot, and a
        # small rotation dphi of A changes g_A by skew(g_A) dphi
        ga = state.gravity_a(model)
        katt = -m[:, model.n_dof:model.n_dof + 3] @ skew(np.ascontiguousarray(ga))
    return LinearBeam(m, c, k, katt, input_matrix(model, state), model.n_dof, model.free_flying)


def _is_symmetric(a: np.ndarray) -> bool:
    scale = max(np.abs(a).max(), 1e-300)
    return bool(np.abs(a - a.T).max() <= 1e-9 * scale)


def check_mass(model: BeamModel, what: str) -> None:
    """Refuse a beam without mass or with a non-finite mass matrix, in one line.

    Parameters
    ----------
    model
        The beam.
    what
        The computation that needs the mass, named in the message.

    Raises
    ------
    CaseError
        When the beam has no mass or its mass matrix overflowed.
    """
    from ..errors import CaseError

    if not model.has_mass:
        raise CaseError(f"{what}: the beam has no mass (beam.mass_per_length, I1 and the "
                        "lumped masses are all 0); natural modes and dynamics need mass")
    if not (np.all(np.isfinite(model.mass)) and np.all(np.isfinite(model.lumped_mass))):
        raise CaseError(f"{what}: the beam's mass matrix is not finite (overflow: check "
                        "the beam's length and section properties)")


def natural_modes(model: BeamModel, state: BeamState | None = None, n: int | None = None, *,
                  loads: Loads | None = None, gravity: bool = True
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Natural frequencies and mass-orthonormalised mode shapes (eqs 3.32-3.33).

    Parameters
    ----------
    model
        The beam (must have mass).
    state
        Static reference (default undeformed); rates are ignored except the A-frame motion.
    n
        Number of lowest modes (default all).
    loads
        Loads in equilibrium with ``state`` (default ``model.loads``).
    gravity
        Include ``model.gravity`` in the reference.

    Returns
    -------
    frequencies_hz
        (n,) ascending (Hz); exactly zero for the six rigid-body modes of an unconstrained
        structure (the six smallest ``|omega^2|`` if below ``1e-8 max(K_ii/M_ii)``, i.e. at
        round-off level); negative for unstable (``omega^2 < 0``) modes, as
        ``-sqrt(|omega^2|)/(2 pi)``.
    shapes
        (n_total, n) modes over ``[eta; int beta]`` with ``shapes^T M shapes = I``.
    """
    check_mass(model, "natural_modes")
    state = BeamState.reference(model) if state is None else state
    z = np.zeros_like(state.positions)
    state = state.replace(velocities=z, crv_rates=z, accelerations=z, crv_accelerations=z)
    lin = linearise(model, state, loads, gravity=gravity)
    k, m = lin.K, 0.5 * (lin.M + lin.M.T)
    if _is_symmetric(k):
        k = 0.5 * (k + k.T)
        sub = None if n is None else (0, min(n, k.shape[0]) - 1)
        lam, phi = scipy.linalg.eigh(k, m, subset_by_index=sub)
    else:
        lam, phi = scipy.linalg.eig(k, m)
        order = np.argsort(lam.real)
        lam, phi = lam.real[order], phi[:, order].real
        if n is not None:
            lam, phi = lam[:n], phi[:, :n]
        phi = phi / np.sqrt(np.einsum("ij,ik,kj->j", phi, m, phi))[None, :]
    # An unconstrained structure (free-flying, or no clamped node) has six rigid-body modes;
    # their eigenvalues come out as round-off (absolute error ~ eps lambda_max, with
    # lambda_max ~ max K_ii/M_ii) and are set to zero when below 1e-8 lambda_max.
    unconstrained = model.free_flying or bool(np.all(model.node_dof >= 0))
    if unconstrained:
        d = np.diag(m)
        lam_max = float(np.max(np.abs(np.diag(lin.K))[d > 0] / d[d > 0], initial=1.0))
        small = np.argsort(np.abs(lam))[:6]
        lam = lam.copy()
        lam[small[np.abs(lam[small]) < 1e-8 * lam_max]] = 0.0
    freq = np.sign(lam) * np.sqrt(np.abs(lam)) / (2.0 * np.pi)
    return freq, phi


@dataclass(frozen=True)
class BeamStateSpace:
    """Implicit discrete-time linear beam ``E x[n+1] + F u[n+1] = A x[n] + B u[n]``, eq 3.38.

    Attributes
    ----------
    E, F, A, B
        System matrices; states ``x = [d eta; d eta_dot; d beta; d Theta]`` (m, rad, m/s,
        rad/s; ``beta`` and ``Theta`` only when free-flying), inputs ``u`` nodal forces and moments
        in A at every node (N, N m), 6 per node.
    dt
        Sample time (s).
    n_dof
        Structural DOFs.
    free_flying
        Whether rigid-body and attitude states are present.
    """

    E: np.ndarray
    F: np.ndarray
    A: np.ndarray
    B: np.ndarray
    dt: float
    n_dof: int
    free_flying: bool

    @property
    def n_states(self) -> int:
        """Number of states."""
        return self.A.shape[0]

    def explicit(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(A_d, B0, B1)`` of ``x[n+1] = A_d x[n] + B0 u[n] + B1 u[n+1]``."""
        lu = scipy.linalg.lu_factor(self.E)
        return (scipy.linalg.lu_solve(lu, self.A), scipy.linalg.lu_solve(lu, self.B),
                -scipy.linalg.lu_solve(lu, self.F))


def newmark_parameters(alpha: float) -> tuple[float, float]:
    """``(theta1, theta2)`` of eq 3.27: ``1/2 + alpha`` and ``(theta1 + 1/2)^2 / 4``.

    Parameters
    ----------
    alpha
        Algorithmic damping (>= 0; 0 is the trapezoidal rule).
    """
    t1 = 0.5 + alpha
    return t1, 0.25 * (t1 + 0.5) ** 2


def state_space(model: BeamModel, dt: float, state: BeamState | None = None,
                loads: Loads | None = None, *, alpha: float = 0.0,
                gravity: bool = True, extra_stiffness: np.ndarray | None = None
                ) -> BeamStateSpace:
    """Discrete-time physical state-space model of eq 3.38.

    The Newmark rules of eq 3.34 (``theta1, theta2`` of eq 3.27 with algorithmic damping
    ``alpha``; midpoint rule for the attitude ``Theta``, a small rotation of A with
    ``Theta_dot = omega`` -- exact for a reference with zero angular velocity) are combined with
    the linear equations ``M a = G u - C v - K d - K_att Theta`` (eq 3.35) in a form that keeps
    ``E`` well conditioned: the velocity rule is multiplied by ``M``,

        (M + theta1 dt C) v+ + theta1 dt (K d+ + K_att Theta+) - theta1 dt G u+
            = (M - (1 - theta1) dt C) v - (1 - theta1) dt (K d + K_att Theta) + (1 - theta1) dt G u,

    and ``a+`` is eliminated from the displacement rule with the velocity rule,

        d+ - (theta2/theta1) dt P v+ = d + (1 - theta2/theta1) dt P v + c dt^2 P a,
        c = 1/2 - theta2 - theta2 (1 - theta1)/theta1,

    where ``a = M^-1 (G u - C v - K d - K_att Theta)`` appears only on the right-hand side and
    only for ``alpha > 0`` (c = 0 for the trapezoidal rule).  ``P`` selects ``eta`` from
    ``[eta; beta]``.

    Parameters
    ----------
    model, state, loads, gravity
        As :func:`linearise`.
    dt
        Sample time (s).
    alpha
        Newmark algorithmic damping (>= 0).
    extra_stiffness
        ``(n_total, n_dof)``, or ``(n_total, n_dof + 3)`` for a free-flying model (the last
        three columns added to ``K_attitude``): stiffness of loads that ``loads`` does not hold,
        added to ``K`` (e.g. minus the derivative of aerodynamic generalised forces at fixed
        vertex forces); default none.
    """
    lin = linearise(model, state, loads, gravity=gravity)
    nd = lin.n_dof
    if extra_stiffness is not None:
        extra = np.asarray(extra_stiffness, float)
        k_new = lin.K.copy()
        k_new[:, :nd] += extra[:, :nd]
        katt = lin.K_attitude + extra[:, nd:] if extra.shape[1] > nd else lin.K_attitude
        lin = LinearBeam(lin.M, lin.C, k_new, katt, lin.G, nd, lin.free_flying)
    nv = lin.M.shape[0]
    nat = 3 if lin.free_flying else 0
    nx = nd + nv + nat
    nu = lin.G.shape[1]
    t1, t2 = newmark_parameters(alpha)
    kd = lin.K[:, :nd]
    iv = slice(nd, nd + nv)
    ith = slice(nd + nv, nx)
    e = np.zeros((nx, nx))
    a = np.zeros((nx, nx))
    f = np.zeros((nx, nu))
    b = np.zeros((nx, nu))
    # displacement rows
    e[:nd, :nd] = np.eye(nd)
    e[:nd, nd:2 * nd] = -(t2 / t1) * dt * np.eye(nd)
    a[:nd, :nd] = np.eye(nd)
    a[:nd, nd:2 * nd] = (1.0 - t2 / t1) * dt * np.eye(nd)
    c = 0.5 - t2 - t2 * (1.0 - t1) / t1
    if abs(c) > 1e-15:
        lu = scipy.linalg.lu_factor(lin.M)
        rhs = np.zeros((nv, nx))
        rhs[:, :nd] = -kd
        rhs[:, iv] = -lin.C
        if nat:
            rhs[:, ith] = -lin.K_attitude
        acc_x = scipy.linalg.lu_solve(lu, rhs)[:nd]
        acc_u = scipy.linalg.lu_solve(lu, lin.G)[:nd]
        a[:nd] += c * dt**2 * acc_x
        b[:nd] = c * dt**2 * acc_u
    # velocity rows (multiplied by M)
    e[iv, :nd] = t1 * dt * kd
    e[iv, iv] = lin.M + t1 * dt * lin.C
    f[iv] = -t1 * dt * lin.G
    a[iv, :nd] = -(1.0 - t1) * dt * kd
    a[iv, iv] = lin.M - (1.0 - t1) * dt * lin.C
    b[iv] = (1.0 - t1) * dt * lin.G
    if nat:
        e[iv, ith] = t1 * dt * lin.K_attitude
        a[iv, ith] = -(1.0 - t1) * dt * lin.K_attitude
        # attitude (midpoint rule on omega, the last three of beta)
        e[ith, ith] = np.eye(3)
        e[ith, nx - 3 - 3:nx - 3] = -0.5 * dt * np.eye(3)
        a[ith, ith] = np.eye(3)
        a[ith, nx - 3 - 3:nx - 3] = 0.5 * dt * np.eye(3)
    return BeamStateSpace(e, f, a, b, float(dt), nd, lin.free_flying)


@dataclass(frozen=True)
class ModalStateSpace:
    """Discrete-time modal beam in reduced time, eq 3.40: ``x[n+1] = A x[n] + B Q[n]``.

    Attributes
    ----------
    A, B
        (2 nm, 2 nm), (2 nm, nm); states ``x_m = [q'; q]`` (' = d/d(reduced time)), inputs the
        nondimensional generalised forces ``Q = Phi^T Q_ext / (rho V^2 c^2)``.
    dt
        Nondimensional sample time ``dt V / (c/2)``.
    frequencies_hz
        (nm,) natural frequencies (Hz).
    reduced_frequencies
        (nm,) ``k = omega c / (2 V)``.
    scaling
        The :class:`~aeroctrl.scaling.Scaling` that makes it dimensional.
    """

    A: np.ndarray
    B: np.ndarray
    dt: float
    frequencies_hz: np.ndarray
    reduced_frequencies: np.ndarray
    scaling: Scaling


def modal_state_space(frequencies_hz: np.ndarray, scaling: Scaling, dt: float
                      ) -> ModalStateSpace:
    """Modal form of eqs 3.39-3.40 in the aerodynamics' reduced time, zero-order hold.

    With mass-orthonormal modes, ``q_ddot + Omega^2 q = Phi^T Q_ext`` (SI).  In reduced time
    ``t' = t / (c / 2V)`` (:attr:`Scaling.time`) and with ``Q_ext = rho V^2 c^2 Q``
    (:attr:`Scaling.force`) this is ``q'' + k^2 q = (rho c^4 / 4) Q``, i.e. for
    ``x_m = [q'; q]``::

        A_c = [[0, -k^2], [I, 0]],   B_c = [[(rho c^4 / 4) I], [0]].

    The zero-order-hold discretisation ``A_m = exp(dt' A_c)``,
    ``B_m = int_0^dt' exp(s A_c) ds B_c`` is computed from one augmented matrix exponential
    (Van Loan), which equals eq 3.40's ``A_c^-1 (exp(dt' A_c) - I) B_c`` when ``A_c`` is
    invertible and stays valid for rigid-body (k = 0) modes.

    Parameters
    ----------
    frequencies_hz
        (nm,) natural frequencies (Hz) of the mass-orthonormal modes used.
    scaling
        Reference chord, speed and density.
    dt
        Physical sample time (s), the aerodynamic time step.
    """
    f = np.asarray(frequencies_hz, float)
    nm = f.size
    k = scaling.reduced_frequency(np.maximum(f, 0.0))
    ac = np.zeros((2 * nm, 2 * nm))
    ac[:nm, nm:] = -np.diag(k**2)
    ac[nm:, :nm] = np.eye(nm)
    bc = np.zeros((2 * nm, nm))
    bc[:nm] = scaling.force * scaling.time**2 * np.eye(nm)  # = rho c^4 / 4
    dtn = scaling.time_step(dt)
    aug = np.zeros((3 * nm, 3 * nm))
    aug[:2 * nm, :2 * nm] = ac * dtn
    aug[:2 * nm, 2 * nm:] = bc * dtn
    ex = scipy.linalg.expm(aug)
    return ModalStateSpace(ex[:2 * nm, :2 * nm], ex[:2 * nm, 2 * nm:], float(dtn), f, k, scaling)


def modal_input_matrix(model: BeamModel, shapes: np.ndarray, state: BeamState | None = None
                       ) -> np.ndarray:
    """``Phi^T G`` (nm, 6 nn): generalised forces (SI) of nodal forces/moments in A.

    Parameters
    ----------
    model
        The beam.
    shapes
        (n_total, nm) mode shapes ``Phi`` (e.g. of :func:`natural_modes`).
    state
        Reference configuration of :func:`input_matrix`; default undeformed.
    """
    state = BeamState.reference(model) if state is None else state
    return shapes.T @ input_matrix(model, state)
