"""The beam step's clamped band path: the compiled call's Python side and the shared tangent.

:func:`aeroctrl.beam.dynamic.step` of a banded model without rigid-body DOFs on an A frame at
rest, by modified Newton, is one call of the compiled loop
:func:`aeroctrl.beam.band_newton.newton_band`; this module packs its arguments, turns a failure
into the :class:`~aeroctrl.errors.ConvergenceError` of the Python loop (the same messages, also
used by that loop) and wraps the results in a :class:`~aeroctrl.beam.data.BeamState`.  Also
here: :class:`SharedTangent` (the predictor's factorised Newton matrix shared by the FSI
sub-iterations of one step, by both loops) and the per-model constants of a step
(:func:`_model_constants`: the round-off floor, the kernels' inertia mode, the storage and,
for the compiled call, the model's 20 constant arguments as two tuples built once per model,
so that a call only adds the state, loads and step's scalars).

Everything here is re-exported by :mod:`aeroctrl.beam.dynamic`
(``from aeroctrl.beam.dynamic import SharedTangent`` keeps working).
"""

from __future__ import annotations

import weakref

import numpy as np

from ..errors import ConvergenceError
from .assembly import inertia_mode_of, use_band
from .band_newton import CONVERGED, SINGULAR, newton_band
from .data import _frozen as _frozen_copy
from .inertial_loads import to_body
from .model import BeamModel, BeamState, Loads
from .rotations import quat2rot

__all__ = ["SharedTangent"]


class SharedTangent:
    """The factorised Newton matrix of a modified-Newton :func:`step`, for the next solves of
    the same step: repeated from the same state with the same ``dt`` under other loads (the
    FSI sub-iterations of a strongly coupled plant), they start from the same predictor, where
    the matrix differs only by the loads' follower terms.  A solve that finds the matrix of its
    own state and ``dt`` here starts with it instead of building and factorising it; it still
    iterates to its own tolerance (``||r_k|| <= eps_2 ||r_0||`` with its own first residual)
    and rebuilds the matrix where an iteration reduces the residual less than 4-fold, as
    modified Newton does with its own.  Not used by ``newton = "full"`` (nor free-flying
    models), nor by the sub-steps of the fallback.

    Attributes
    ----------
    state, dt
        The state and time step the matrix was built for (``state`` by identity).
    key
        What else the matrix depends on: the model (by identity), the Newmark damping
        ``alpha``, gravity on or off and the storage (banded or dense); a solve with another
        key builds its own matrix.
    factors
        Its factorisation, or ``None``: the Python loop's from
        :func:`aeroctrl.beam.assembly.factorize` (LAPACK ``gbtrf`` / ``getrf``), the compiled
        loop's from :func:`aeroctrl.beam.band_newton.band_lu` (the transpose of ``gbtrf``'s;
        its own ``key``).
    reused
        Solves that started from it (a count, for diagnostics).
    """

    def __init__(self) -> None:
        self.state: BeamState | None = None
        self.dt = 0.0
        self.key: tuple | None = None
        self.factors: tuple | None = None
        self.reused = 0


def _no_convergence(state: BeamState, dt: float, what: str,
                    history: list[float]) -> ConvergenceError:
    """The error of a step whose Newton iterations did not converge (``what``: the bound)."""
    hist = ", ".join(f"{h:.3e}" for h in history)
    return ConvergenceError(
        f"dynamic beam step at t = {state.time + dt:.6g} s (dt = {dt:.3g} s): no "
        f"convergence after {len(history) - 1} Newton iterations, {what} (history: {hist})",
        history)


def _singular(state: BeamState, dt: float, info: int, history: list[float]
              ) -> ConvergenceError:
    """The error of a step whose Newton matrix is singular (LAPACK-style ``info``)."""
    return ConvergenceError(f"dynamic beam step at t = {state.time + dt:.6g} s: singular "
                            f"iteration matrix (LAPACK info {info})", history)


_NO_FACTORS = (np.zeros((1, 1)), np.zeros(1, dtype=np.int32))

ModelConstants = tuple[float, int, bool, bool, tuple, tuple, list]
"""What :func:`_model_constants` returns: ``(floor, mode, band, no_gravity, head, arrays,
gravity_a)``."""

_MODEL_CONSTANTS: dict[int, tuple[weakref.ref, ModelConstants]] = {}


def _model_constants(model: BeamModel) -> ModelConstants:
    """What every step of ``model`` needs from its (read-only) arrays, computed once per model.

    Cached by identity; the entry goes with the model (a weak reference).

    Returns
    -------
    floor : float
        The round-off floor of the elastic forces ``1e2 eps max|S|`` (eps |S| |R'| per
        quadrature point, summed over a few points; N, N m).
    mode : int
        The kernels' inertia mode.
    band : bool
        Band storage (:func:`~aeroctrl.beam.assembly.use_band`).
    no_gravity : bool
        Whether its gravity vector is zero.
    head, arrays : tuple
        The model's constant arguments of :func:`~aeroctrl.beam.band_newton.newton_band`, the
        same objects as the model's attributes: ``head`` its first five (``connectivity,
        node_dof, n_dof, kl, ku``), ``arrays`` its arguments 13-27 (``nk, dnk, wk, stiffness,
        gamma0, kappa0, nm, wm, mass, cg, inertia, lumped_node, lumped_mass, lumped_cg,
        lumped_inertia``): packed once here instead of read attribute by attribute per call.
    gravity_a : list
        ``[attitude, g_A]``: the last gravity vector in A of the compiled call
        (:func:`_gravity_a`) and the bytes of the quaternion it is for (``None`` at first).
    """
    key = id(model)
    hit = _MODEL_CONSTANTS.get(key)
    if hit is not None and hit[0]() is model:
        return hit[1]
    m = model
    floor = 1e2 * np.finfo(float).eps * float(np.abs(m.stiffness).max(initial=0.0))
    head = (m.connectivity, m.node_dof, m.n_dof, m.kl, m.ku)
    arrays = (m.nk, m.dnk, m.wk, m.stiffness, m.gamma0, m.kappa0, m.nm, m.wm, m.mass, m.cg,
              m.inertia, m.lumped_node, m.lumped_mass, m.lumped_cg, m.lumped_inertia)
    values = (floor, inertia_mode_of(m, True, np.ones(3)), use_band(m),
              not bool(np.any(m.gravity)), head, arrays, [None])
    _MODEL_CONSTANTS[key] = (weakref.ref(m, lambda _, k=key: _MODEL_CONSTANTS.pop(k, None)),
                             values)
    return values


def _gravity_a(model: BeamModel, constants: ModelConstants, q0: np.ndarray) -> np.ndarray:
    """Gravity in A, ``C_GA(q0)^T g`` (3,) (m/s^2), for the attitude quaternion ``q0`` (4,):
    computed again only when ``q0``'s bytes differ from the last call's (a clamped model's
    attitude is that of every step), else the same array (not to be modified: the compiled
    call only reads it)."""
    slot = constants[6]  # [(attitude bytes, gravity)]: one tuple, read and replaced whole
    attitude = q0.tobytes()
    kept = slot[0]
    if kept is None or kept[0] != attitude:
        kept = (attitude, np.ascontiguousarray(quat2rot(q0).T @ model.gravity))
        slot[0] = kept
    return kept[1]


def _frozen(a: np.ndarray) -> np.ndarray:
    """``a`` if it is a read-only C-contiguous float64 array (a state's), else such a copy: the
    arrays of a state, neither copied nor of a second Numba type."""
    if isinstance(a, np.ndarray) and a.dtype == np.float64:
        flags = a.flags
        if not flags.writeable and flags.c_contiguous:
            return a
    return _frozen_copy(a)


def _newton_step_band(model: BeamModel, state: BeamState, dt: float, loads: Loads,
                      inertial: np.ndarray | None, gravity: bool, mode: int, t1: float,
                      t2: float, tolerance: float, abs_tolerance: float, floor: float,
                      max_iterations: int, offset: np.ndarray | None,
                      shared: SharedTangent | None, key: tuple,
                      constants: ModelConstants) -> tuple[BeamState, list[float], int]:
    """:func:`aeroctrl.beam.dynamic._newton_step` of a banded structure on an A frame at rest
    by modified Newton: the compiled loop :func:`aeroctrl.beam.band_newton.newton_band` (the
    same predictor, residuals, matrix reuse rule and convergence tests).  ``gravity``: a
    non-zero gravity vector is on; ``mode``: the kernels' inertia mode; ``floor``: the
    round-off floor (N, N m); the rest as ``_newton_step``.  Its factors go into ``shared``
    under ``key`` + ``("compiled",)`` in :func:`~aeroctrl.beam.band_newton.band_lu`'s storage
    (the transpose of LAPACK ``gbtrf``'s: ``lu0.T`` is what ``dgbtrf`` returns; not mixed with
    the Python loop's factors, which are ``gbtrf``'s own).  ``constants``: the model's
    :func:`_model_constants` (its ``head`` and ``arrays`` are passed as they are).  Returns
    the state, the residual history and 0 line-search cuts."""
    key = key + ("compiled",)
    if offset is not None:
        shared = None
    q0 = _frozen(state.quaternion)
    # gravity in A (zero without gravity: then the attitude is not needed)
    g = _gravity_a(model, constants, q0) if gravity else np.zeros(3)
    ld = to_body(loads, inertial, q0)
    lu, piv = _NO_FACTORS
    use_shared = False
    if (shared is not None and shared.state is state and shared.dt == dt
            and shared.key == key and shared.factors is not None):
        lu, piv = shared.factors[0], shared.factors[1]
        use_shared = True
        shared.reused += 1
    off = _NO_FACTORS[0][0] if offset is None else np.ascontiguousarray(offset, dtype=float)
    if offset is not None and off.shape != (model.n_dof,):
        raise ValueError(f"offset of shape {off.shape}: allowed shape is ({model.n_dof},), the "
                         "number of DOFs")
    (status, n_hist, hist, info, pos, crv, vel, crvr, acc, crva, lu0, piv0,
     built0) = newton_band(
        *constants[4], _frozen(state.positions), _frozen(state.crv),
        _frozen(state.velocities), _frozen(state.crv_rates), _frozen(state.accelerations),
        _frozen(state.crv_accelerations), g, *constants[5], ld.dead, ld.follower, mode,
        float(dt), 0.5 * dt**2,
        t2 * dt**2, t1 * dt, t1 * dt, t2 * dt**2, off, offset is not None, float(tolerance),
        float(abs_tolerance), float(floor), int(max_iterations), lu, piv, use_shared)
    history = hist[:n_hist].tolist()
    if shared is not None and built0:  # the matrix at the predictor
        shared.state, shared.dt, shared.key, shared.factors = state, dt, key, (lu0, piv0, 0)
    if status == SINGULAR:
        raise _singular(state, dt, info, history)
    if status != CONVERGED:
        res, r0 = history[-1], history[0]
        raise _no_convergence(state, dt, f"residual {res:.3e} > "
                              f"{max(tolerance * r0, abs_tolerance, floor):.3e}", history)
    for a in (pos, crv, vel, crvr, acc, crva):
        a.setflags(write=False)
    new = BeamState(pos, crv, vel, crvr, acc, crva, _frozen(state.beta),
                    _frozen(state.beta_dot), _frozen(state.quaternion), _frozen(state.origin),
                    state.time + dt)
    return new, history, 0
