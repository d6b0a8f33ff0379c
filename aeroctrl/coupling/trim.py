"""Level-flight trim of a free-flying aeroelastic case with gravity.

The A frame is at rest in G and the air moves at ``V`` along ``+x_G`` (the convention of the
free-flying models); level flight at the case's speed and density with gravity ``g`` along
``-z_G`` (``flight.gravity_acceleration``).  The unknowns are

* the angle of attack ``alpha`` (rad): the attitude ``C_GA`` is the pitch about ``y`` by
  ``alpha`` (in level flight the pitch attitude equals the angle of attack);
* the elevator ``delta`` (rad, trailing edge down): one deflection of every control surface
  in ``trim.elevator`` (symmetric ganging; default every symmetric control surface);
* the thrust ``T`` (N, positive forward), a body-fixed force ``-T x_A`` through the A origin
  (``x_A`` points aft, leading edge to trailing edge; applied as a dead load on the body node,
  which lies on the ``x_A`` axis, so it has no moment about the origin), if ``trim.thrust``
  -- otherwise drag is ignored: no thrust, and the horizontal force is left unbalanced
  (reported);
* the flexible deformation ``eta`` (the beam's DOFs relative to A).

The equations are the static aeroelastic equations of the flexible structure (steady UVLM on
the deformed lattice, follower aerodynamic loads, gravity, thrust; the structure held at its
body node, :func:`aeroctrl.coupling.static.solve_static_aeroelastic` with ``hold_body``) and the
rigid-body rows of the free-flying beam's residual: the resultant force and moment on the body,
about the A origin in A, zero.  In a symmetric case the lateral rows vanish by symmetry (they
are reported); the trim balances ``F_x, F_z, M_y`` (A components) with thrust, or ``F_z`` of G
and ``M_y`` without.

Solution: Newton on the augmented system with ``eta`` eliminated -- each evaluation of the trim
residual ``R(alpha, delta, T)`` solves the flexible equations to convergence (warm started from
the last equilibrium, eq 4.16 measure below ``1e-3`` of the trim tolerance; if that fails, as
the beam's Newton can from a distant configuration, load-stepped from the undeformed wing in
``beam.load_steps``), so ``R`` is the
augmented residual on the flexible equilibrium manifold and its Jacobian is the Schur complement
of the augmented one.  The Jacobian columns of ``alpha`` and ``delta`` are forward finite
differences (step :data:`FD_STEP` rad, each one more flexible solve); the thrust column is exact
(``d F_x / d T = -1`` on the force rows, zero on the moment: the thrust does not deform the held
structure).  Convergence: ``max(|F| / W, |M| / (W c_ref)) < trim.tolerance`` with ``W = m g``
the weight; otherwise :class:`~aeroctrl.errors.ConvergenceError` with the history.  A trim
outside :data:`ALPHA_LIMIT` or :data:`ELEVATOR_LIMIT` (no level flight at this speed for this
potential-flow model) is refused with the same error.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..aero.uvlm import UVLMState
from ..beam.assembly import state_residual
from ..beam.model import BeamState, Loads
from ..beam.rigid import mass_properties
from ..beam.rotations import rot2quat
from ..errors import CaseError, ConvergenceError
from .model import Aeroelastic
from .static import StaticSolution, solve_static_aeroelastic
from .threads import limited_threads

FD_STEP = 1e-4
"""Finite-difference step of the ``alpha`` and ``delta`` Jacobian columns (rad)."""

ALPHA_LIMIT = np.radians(20.0)
"""Largest angle of attack accepted while iterating (rad): beyond it the attached-flow UVLM
has no meaning and the case has no level flight at this speed."""

ELEVATOR_LIMIT = np.radians(30.0)
"""Largest elevator deflection accepted while iterating (rad)."""


@dataclass(frozen=True)
class TrimResult:
    """A level-flight trim (see the module docstring); the reference of the trimmed linear
    model and of the free-flying nonlinear plant.

    Attributes
    ----------
    beam
        Trimmed beam state: deformation relative to A, zero rates, ``beta = 0`` (A at rest, the
        air moving), attitude ``quaternion`` = :attr:`attitude`.
    attitude
        (4,) quaternion of ``C_GA`` (pitch about y by ``alpha``).
    alpha
        Angle of attack = pitch attitude (rad).
    elevator
        Elevator deflection (rad, trailing edge down).
    thrust
        Thrust (N, positive forward: the force ``-T x_A`` at the A origin); 0 when
        ``trim.thrust = false``.
    flaps
        (nf,) deflection of every control surface (rad): ``elevator`` on the elevator
        surfaces, zero elsewhere (the plant's and the linear model's flap reference).
    elevator_surfaces
        Names of the surfaces deflected as the elevator.
    thrust_loads
        The thrust as beam loads (dead, A frame, on the body node).
    static
        The flexible static aeroelastic equilibrium at the trim: lattice ``zeta`` (m, G),
        vertex ``forces`` (N, G), ring ``circulation`` (m^2/s), beam ``loads`` (aerodynamic
        follower loads + thrust).
    resultant
        (6,) resultant ``[F; M]`` (N, N m) on the body about the A origin in A at the trim
        (aerodynamic + gravity + thrust): zero to the tolerance on the balanced rows.
    weight
        ``m g`` (N).
    iterations
        Newton iterations.
    history
        Convergence measure per Newton iteration (the first before any step).
    """

    beam: BeamState
    attitude: np.ndarray
    alpha: float
    elevator: float
    thrust: float
    flaps: np.ndarray
    elevator_surfaces: tuple[str, ...]
    thrust_loads: Loads
    static: StaticSolution
    resultant: np.ndarray
    weight: float
    iterations: int
    history: tuple[float, ...]

    @property
    def zeta(self) -> np.ndarray:
        """(Kz, 3) trimmed lattice (m, G)."""
        return self.static.zeta

    @property
    def forces(self) -> np.ndarray:
        """(Kz, 3) aerodynamic vertex forces at the trim (N, G)."""
        return self.static.forces

    @property
    def circulation(self) -> np.ndarray:
        """(K,) ring circulation of the steady solution at the trim (m^2/s)."""
        return self.static.circulation

    @property
    def loads(self) -> Loads:
        """Beam loads at the trim: aerodynamic follower loads plus thrust."""
        return self.static.loads

    def reference_aero(self, system: Aeroelastic, t: float = 0.0) -> UVLMState:
        """The steady UVLM state on the trimmed lattice with the system's own wake: the fixed
        point of the plant's time stepping and the reference of linearised UVLM models.

        Parameters
        ----------
        system
            The coupled system this trim was solved for.
        t
            Time at which the atmosphere is evaluated (s).
        """
        return self.static.reference_aero(system, t)


def elevator_vector(system: Aeroelastic) -> tuple[np.ndarray, tuple[str, ...]]:
    """(nf,) unit elevator map (1 on the elevator surfaces) and their names.

    Parameters
    ----------
    system
        The coupled system (its case's ``[trim]`` and control surfaces).

    Raises
    ------
    CaseError
        If the case has no symmetric control surface to trim with.
    """
    case = system.case
    controls = [c for s in case.surfaces for c in s.control_surfaces]
    names = case.trim.elevator
    if names is None:
        names = tuple(c.name for c in controls if c.ganging == "symmetric")
    if not names:
        raise CaseError(f"{case.source}: trim.elevator: the case has no symmetric control "
                        "surface to trim with; add [[surfaces.control_surfaces]] with ganging = "
                        "\"symmetric\" (an elevator)")
    plain = [c.name for c in controls]
    vec = np.array([1.0 if n in names else 0.0 for n in plain])
    if vec.size != system.interface.n_flaps:  # pragma: no cover - one list builds both
        raise ValueError("control surfaces of the case and of the interface differ")
    return vec, tuple(names)


def pitch_attitude(alpha: float) -> np.ndarray:
    """(4,) quaternion of a nose-up pitch about y.

    Parameters
    ----------
    alpha
        Pitch angle (rad, nose up).
    """
    c, s = np.cos(alpha), np.sin(alpha)
    return rot2quat(np.ascontiguousarray([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]]))


def thrust_loads(system: Aeroelastic, thrust: float) -> Loads:
    """A thrust on the body node: the dead load ``-T x_A`` (A frame; ``x_A`` points aft).

    Parameters
    ----------
    system
        A free-flying coupled system.
    thrust
        Thrust (N, positive forward).
    """
    m = system.model
    dead = np.zeros((m.n_nodes, 6))
    dead[m.body_node, 0] = -thrust
    return Loads(dead, np.zeros((m.n_nodes, 6)))


def body_resultant(system: Aeroelastic, sol: StaticSolution, attitude: np.ndarray
                   ) -> np.ndarray:
    """(6,) resultant ``[F; M]`` (N, N m) of the applied loads and gravity on the body about
    the A origin, A components (minus the rigid-body rows of the beam residual at rest).

    Parameters
    ----------
    system
        The coupled system.
    sol
        A held-body equilibrium (its beam state and loads).
    attitude
        (4,) the attitude it was solved at.
    """
    m = system.model
    st = sol.beam.replace(quaternion=attitude)
    return -state_residual(m, st, sol.loads, gravity=True)[m.n_dof:]


def solve_trim(system: Aeroelastic, *, tolerance: float | None = None,
               max_iterations: int | None = None, thrust: bool | None = None,
               threads: int | None = 1) -> TrimResult:
    """Trim a free-flying case in level flight with gravity (see the module docstring).

    Parameters
    ----------
    system
        From :func:`~aeroctrl.coupling.model.build_aeroelastic` of a free-flying case with an
        elevator, with gravity (``flight.gravity = true``, or ``gravity=True`` there).
    tolerance, max_iterations, thrust
        Override ``trim.tolerance``, ``trim.max_iterations`` and ``trim.thrust``.
    threads
        Numba and BLAS threads (see :mod:`aeroctrl.coupling.threads`).

    Returns
    -------
    TrimResult

    Raises
    ------
    CaseError
        A clamped structure, no gravity, or no elevator (one line naming the key).
    ConvergenceError
        Not converged in ``max_iterations``, a trim outside the angle limits, or a flexible
        solve that fails; with the history.
    """
    case = system.case
    model = system.model
    if not model.free_flying:
        raise CaseError(f"{case.source}: beam.boundary = {case.beam.boundary!r}: a trim needs "
                        "a free-flying structure (beam.boundary = \"free_flying\"); use "
                        "solve_static_aeroelastic for a clamped one")
    if not np.any(np.asarray(model.gravity) != 0.0):
        raise CaseError(f"{case.source}: flight.gravity = false: a level-flight trim balances "
                        "the weight; set flight.gravity = true or build the system with "
                        "build_aeroelastic(case, gravity=True)")
    spec = case.trim
    tol = spec.tolerance if tolerance is None else float(tolerance)
    n_max = spec.max_iterations if max_iterations is None else int(max_iterations)
    use_thrust = spec.thrust if thrust is None else bool(thrust)
    unit, names = elevator_vector(system)
    with limited_threads(threads):
        return _newton(system, unit, names, tol, n_max, use_thrust)


def _newton(system: Aeroelastic, unit: np.ndarray, names: tuple[str, ...], tol: float,
            n_max: int, use_thrust: bool) -> TrimResult:
    model = system.model
    weight = mass_properties(model).mass * float(np.linalg.norm(model.gravity))
    chord = system.case.aero.reference_chord
    inner_tol = min(1e-3 * tol, 1e-9)
    cache: dict[str, BeamState] = {"state": system.undeformed()}

    def evaluate(p: np.ndarray) -> tuple[np.ndarray, np.ndarray, StaticSolution]:
        q = pitch_attitude(p[0])
        kw = dict(tolerance=inner_tol, flaps=p[1] * unit, attitude=q,
                  extra_loads=thrust_loads(system, p[2]), hold_body=True, threads=None)
        try:
            try:  # warm start from the last equilibrium
                sol = solve_static_aeroelastic(system, load_steps=1, initial=cache["state"],
                                               **kw)
            except ConvergenceError:  # far from it: load-stepped from the undeformed wing
                sol = solve_static_aeroelastic(system, initial=system.undeformed(), **kw)
        except ConvergenceError as exc:
            raise ConvergenceError(
                f"trim: the flexible equilibrium at alpha = {np.degrees(p[0]):.4g} deg, "
                f"elevator = {np.degrees(p[1]):.4g} deg did not converge ({exc})",
                list(history)) from None
        cache["state"] = sol.beam
        res = body_resultant(system, sol, q)
        return _balanced(res, p[0], use_thrust), res, sol

    scale = np.array([weight, weight, weight * chord])
    p = np.zeros(3)
    history: list[float] = []
    r, res, sol = evaluate(p)
    for it in range(n_max + 1):
        measure = float(np.abs(r / scale).max())
        history.append(measure)
        if measure < tol:
            return _result(system, p, unit, names, sol, res, weight, it, history)
        if it == n_max or not np.isfinite(measure):
            break
        base = cache["state"]
        jac = np.zeros((3, 3))
        for j in (0, 1):
            dp = p.copy()
            dp[j] += FD_STEP
            jac[:, j] = (evaluate(dp)[0] - r) / FD_STEP
            cache["state"] = base
        jac[:, 2] = _thrust_column(p[0], use_thrust)
        if not use_thrust:
            jac[0, 2] = 1.0  # the unused thrust row and column: T stays 0
        try:
            step = np.linalg.solve(jac, -r)
        except np.linalg.LinAlgError:
            break
        p = p + step
        if abs(p[0]) > ALPHA_LIMIT or abs(p[1]) > ELEVATOR_LIMIT:
            hist = ", ".join(f"{h:.3e}" for h in history)
            raise ConvergenceError(
                f"trim: no level flight within |alpha| <= {np.degrees(ALPHA_LIMIT):.0f} deg, "
                f"|elevator| <= {np.degrees(ELEVATOR_LIMIT):.0f} deg at V = "
                f"{system.case.flight.velocity:g} m/s (Newton reached alpha = "
                f"{np.degrees(p[0]):.3g} deg, elevator = {np.degrees(p[1]):.3g} deg; history: "
                f"{hist}); raise flight.velocity or check the elevator and the mass",
                history)
        r, res, sol = evaluate(p)
    hist = ", ".join(f"{h:.3e}" for h in history)
    raise ConvergenceError(
        f"trim did not converge in {n_max} Newton iterations: measure {history[-1]:.3e} >= "
        f"tolerance {tol:.1e} (history: {hist}); raise trim.max_iterations or check the case",
        history)


def _balanced(res: np.ndarray, alpha: float, use_thrust: bool) -> np.ndarray:
    """The balanced rows: ``[F_x, F_z, M_y]`` in A with thrust; without, ``[0, F_zG, M_y]``
    (the horizontal force left unbalanced)."""
    if use_thrust:
        return np.array([res[0], res[2], res[4]])
    c, s = np.cos(alpha), np.sin(alpha)
    return np.array([0.0, -s * res[0] + c * res[2], res[4]])


def _thrust_column(alpha: float, use_thrust: bool) -> np.ndarray:
    """``d balanced / d T``: the thrust is ``-x_A`` on the force resultant, no moment."""
    return np.array([-1.0, 0.0, 0.0]) if use_thrust else np.zeros(3)


def _result(system: Aeroelastic, p: np.ndarray, unit: np.ndarray, names: tuple[str, ...],
            sol: StaticSolution, res: np.ndarray, weight: float, it: int,
            history: list[float]) -> TrimResult:
    q = pitch_attitude(p[0])
    beam = sol.beam.replace(quaternion=q)
    return TrimResult(beam=beam, attitude=np.array(q), alpha=float(p[0]),
                      elevator=float(p[1]), thrust=float(p[2]), flaps=p[1] * unit,
                      elevator_surfaces=names, thrust_loads=thrust_loads(system, p[2]),
                      static=sol, resultant=np.array(res), weight=float(weight),
                      iterations=it, history=tuple(history))


def trim_summary(system: Aeroelastic, trim: TrimResult) -> dict:
    """JSON-ready trim results (the ``aeroctrl static`` keys of a free-flying case).

    Keys: ``alpha_deg``, ``elevator_deg``, ``thrust_N``, ``elevator_surfaces``,
    ``tip_deflection`` (m, vertical displacement of the starboard tip node relative to the
    trimmed A frame, i.e. the elastic deflection along ``z_A``), ``tip_displacement`` (m, A
    frame), ``resultant`` (``force`` N, ``moment`` N m about the A origin, A frame),
    ``weight_N``, ``lift_N`` (aerodynamic force along ``z_G``), ``drag_N`` (along ``x_G``),
    ``iterations``, ``history``, ``final_measure``.

    Parameters
    ----------
    system
        The coupled system.
    trim
        Its trim (:func:`solve_trim`).
    """
    m = system.model
    tip = system.tip_node
    disp = np.asarray(trim.beam.positions[tip]) - m.positions[tip]
    force = trim.forces.sum(axis=0)
    return {
        "case": system.case.name,
        "alpha_deg": float(np.degrees(trim.alpha)),
        "elevator_deg": float(np.degrees(trim.elevator)),
        "thrust_N": trim.thrust,
        "elevator_surfaces": list(trim.elevator_surfaces),
        "tip_deflection": float(disp[2]),
        "tip_displacement": disp.tolist(),
        "resultant": {"force": trim.resultant[:3].tolist(),
                      "moment": trim.resultant[3:].tolist(), "frame": "A",
                      "about": "A origin"},
        "weight_N": trim.weight,
        "lift_N": float(force[2]),
        "drag_N": float(force[0]),
        "velocity": system.case.flight.velocity,
        "density": system.case.flight.density,
        "iterations": trim.iterations,
        "history": list(trim.history),
        "final_measure": float(trim.history[-1]),
    }
