"""Strong coupling of one aeroelastic time step: the interface fixed point, its convergence
measure and its accelerators (constant relaxation, Aitken, IQN-ILS).

The unknown of a step ``n -> n+1`` is the vector ``x`` of aerodynamic nodal loads that the beam
step receives (:class:`~aeroctrl.beam.model.Loads` ``[dead; follower]`` of every node,
flattened, ``(12 nn,)``, N and N m).  One *interface evaluation* ``x~ = H(x)`` is the beam step
from the state at ``n`` under ``x`` (plus the model's own loads), the lattice kinematics of the
new beam state and flap, the UVLM step from the UVLM state at ``n`` and the nodal loads of the
new forces on the new beam state; the step is converged when ``x`` reproduces itself.

Convergence measure (relative, on the nodal load vector)::

    rho_k = ||W (x~_k - x_k)||_inf / max(||W (x~_k - x_ref)||_inf, floor)

with ``W`` dividing the moment components by a reference length (the chord: forces and moments
per chord are then both N) and ``x_ref`` the loads of the plant's reference state.  The
residual is measured against the *deviation* of the loads from the reference, because that is
the signal a linear model about the same reference predicts: at small amplitude the relative
error of the response is then of the order of the tolerance whatever the reference loads are
(a loaded, deflected reference has large total loads and small deviations; an unloaded one has
zero).  ``floor = 1e-10 ||W x_ref|| + 1e-12 rho V^2 c^2`` is the round-off level of the load
evaluation (so that a plant at rest on its reference converges instead of chasing round-off).
The load residual is preferred over a displacement residual because it is what is exchanged
(the beam consumes loads), it costs nothing extra (a displacement residual needs another beam
solve per iterate) and it is directly comparable with the loads of the linear model.

Accelerators (``x_(k+1)`` from the iterates so far; ``r_k = x~_k - x_k``):

* ``"none"`` -- constant relaxation ``x_(k+1) = x_k + omega r_k`` (``omega = 1``: the block
  Gauss-Seidel fixed point);
* ``"aitken"`` -- Aitken's dynamic relaxation (Kuttler & Wall 2008):
  ``omega_k = -omega_(k-1) r_(k-1)^T W^2 (r_k - r_(k-1)) / ||W (r_k - r_(k-1))||^2``,
  the first ``omega`` of a step the last of the previous one (capped at 1);
* ``"iqn-ils"`` -- the interface quasi-Newton inverse least-squares method (Degroote, Bathe &
  Vierendeels 2009): with ``V = [Delta r]`` and ``Wt = [Delta x~]`` the differences of
  consecutive iterates, ``alpha = argmin ||W (V alpha + r_k)||`` and
  ``x_(k+1) = x~_k + Wt alpha``.  The secant pairs of the last ``reuse`` time steps are kept
  (IQN-ILS(q)): they are exact for a linear interface map and remain good while its Jacobian
  changes slowly, so that from the second step on the first update already lands close to the
  fixed point.  Columns are ordered newest first and a column that is nearly a combination of
  newer ones (``|R_ii| < 1e-4 ||v_i||`` in the QR factorisation) is dropped (the QR filter of
  Haelterman et al. 2016).  Without any secant pair the update is ``x_k + omega r_k``.

Every step starts from the caller's predictor ``x_0``: the plant's default extrapolates the
loads of its last three steps quadratically in time (``PlantSettings.fsi_predictor =
"extrapolated"``; fewer sub-iterations at the same tolerance); with ``"previous"`` it is the
loads of step ``n`` (the staggered scheme's loads), and the first interface evaluation is then
exactly the loosely coupled step of thesis eq 4.17.
"""

from __future__ import annotations

import warnings
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..beam.model import Loads
from ..errors import ConvergenceError
from .kernels import qr_filter_keep, weighted_difference_norm

COUPLINGS = ("strong", "staggered")
"""``"strong"``: sub-iterations to the interface fixed point; ``"staggered"``: one interface
evaluation with the loads of step n (thesis eq 4.17)."""
ACCELERATIONS = ("iqn-ils", "aitken", "none")
NONCONVERGENCE = ("raise", "warn")


class FSIConvergenceWarning(RuntimeWarning):
    """A strongly coupled step accepted without meeting its tolerance (``"warn"`` mode)."""


@dataclass(frozen=True)
class FSIRecord:
    """What the coupling of one time step did.

    Attributes
    ----------
    iterations
        Interface evaluations (beam step + UVLM step) of the step, ``>= 1``.
    residual
        Final relative residual ``rho`` (see the module docstring); for the staggered scheme
        the relative interface defect of its single evaluation (what strong coupling would
        remove), not a convergence measure.
    converged
        Whether ``residual <= tolerance``; ``None`` for the staggered scheme (no check made).
    history
        ``rho`` of every evaluation, in order.
    """

    iterations: int
    residual: float
    converged: bool | None
    history: tuple[float, ...]


EXACT = FSIRecord(1, 0.0, True, (0.0,))
"""The record of a step whose loads do not feed back (rigid structure or no aerodynamics)."""


_VECTOR = "_load_vector"  # the attribute of a Loads holding its vector (LoadVector.vector)


class LoadVector:
    """Flattening of :class:`~aeroctrl.beam.model.Loads` and the norm of the residual.

    Parameters
    ----------
    n_nodes
        Beam nodes ``nn``.
    length
        Reference length (m) dividing the moment components in norms and least squares.
    """

    def __init__(self, n_nodes: int, length: float) -> None:
        self.n_nodes = int(n_nodes)
        w = np.ones((2, self.n_nodes, 6))
        w[:, :, 3:] = 1.0 / float(length)
        self.weights = w.ravel()

    def vector(self, loads: Loads) -> np.ndarray:
        """``(12 nn,)`` ``[dead; follower]`` (N, N m), unscaled (exact round trip); read-only,
        made once per :class:`Loads` (its arrays are read-only) and kept with it.

        Parameters
        ----------
        loads
            Nodal loads, ``dead`` and ``follower`` ``(nn, 6)`` ``[F; M]`` (N, N m).
        """
        v = loads.__dict__.get(_VECTOR)
        if v is None:
            v = np.concatenate([loads.dead.ravel(), loads.follower.ravel()])
            v.flags.writeable = False
            object.__setattr__(loads, _VECTOR, v)
        return v

    def loads(self, x: np.ndarray) -> Loads:
        """The :class:`Loads` of a vector (exact inverse of :meth:`vector`): views of one
        read-only copy of ``x``, which is also their :meth:`vector`.

        Parameters
        ----------
        x
            ``(12 nn,)`` ``[dead; follower]`` (N, N m).
        """
        nn = self.n_nodes
        y = np.array(x, dtype=np.float64)
        y.flags.writeable = False
        out = Loads(y[:6 * nn].reshape(nn, 6), y[6 * nn:].reshape(nn, 6))
        if y.shape == (12 * nn,):
            object.__setattr__(out, _VECTOR, y)
        return out

    def norm(self, x: np.ndarray) -> float:
        """``||W x||_inf`` (N): moments divided by the reference length.

        Parameters
        ----------
        x
            ``(12 nn,)`` load vector or residual (N, N m).
        """
        return float(np.abs(self.weights * x).max(initial=0.0))

    def difference_norm(self, a: np.ndarray, b: np.ndarray) -> float:
        """``||W (a - b)||_inf`` (N), :meth:`norm` of ``a - b`` bit for bit in one pass.

        Parameters
        ----------
        a, b
            ``(12 nn,)`` load vectors (N, N m).
        """
        f8 = np.float64
        return float(weighted_difference_norm(self.weights, np.ascontiguousarray(a, f8),
                                              np.ascontiguousarray(b, f8)))


class Relaxation:
    """Constant relaxation ``x + omega r`` (``omega = 1``: plain fixed-point iteration).

    Parameters
    ----------
    omega
        Relaxation factor (-), ``0 < omega <= 1`` for a contraction.
    """

    def __init__(self, omega: float = 1.0) -> None:
        self.omega = float(omega)

    def reset(self) -> None:
        """Forget everything (nothing to forget)."""

    def start(self) -> None:
        """A new time step begins."""

    def update(self, x: np.ndarray, xt: np.ndarray) -> np.ndarray:
        """The next input from the current input ``x`` and its output ``xt``.

        Parameters
        ----------
        x
            ``(12 nn,)`` interface loads given to the evaluation (N, N m).
        xt
            ``(12 nn,)`` loads the evaluation returned for them (N, N m).

        Returns
        -------
        np.ndarray
            ``(12 nn,)`` the next input (N, N m).
        """
        return x + self.omega * (xt - x)

    def commit(self, x: np.ndarray, xt: np.ndarray) -> None:
        """The time step converged at input ``x`` with output ``xt``: keep what is
        reusable.

        Parameters
        ----------
        x
            ``(12 nn,)`` interface loads given to the evaluation (N, N m).
        xt
            ``(12 nn,)`` loads the evaluation returned for them (N, N m).
        """


class Aitken(Relaxation):
    """Aitken's dynamic relaxation (module docstring), weighted by ``weights``.

    Parameters
    ----------
    weights
        ``(n,)`` weights ``W`` of the inner products (1 for forces, 1/length for moments).
    omega
        Relaxation factor of a step's first update (-); later steps start from the last
        converged factor (at most 1).
    """

    def __init__(self, weights: np.ndarray, omega: float = 1.0) -> None:
        super().__init__(omega)
        self.w2 = np.asarray(weights, float) ** 2
        self.reset()

    def reset(self) -> None:
        self._last_omega = self.omega
        self._r: np.ndarray | None = None

    def start(self) -> None:
        self._r = None
        self._w = min(self._last_omega, 1.0)

    def update(self, x: np.ndarray, xt: np.ndarray) -> np.ndarray:
        """The next input, relaxed by the Aitken factor.

        Parameters
        ----------
        x
            ``(12 nn,)`` interface loads given to the evaluation (N, N m).
        xt
            ``(12 nn,)`` loads the evaluation returned for them (N, N m).
        """
        r = xt - x
        if self._r is not None:
            dr = r - self._r
            den = float(np.dot(self.w2 * dr, dr))
            if den > 0.0:
                self._w = -self._w * float(np.dot(self.w2 * self._r, dr)) / den
        self._r = r
        return x + self._w * r

    def commit(self, x: np.ndarray, xt: np.ndarray) -> None:
        """Keep the converged relaxation factor for the next step.

        Parameters
        ----------
        x
            ``(12 nn,)`` interface loads given to the evaluation (N, N m).
        xt
            ``(12 nn,)`` loads the evaluation returned for them (N, N m).
        """
        self._last_omega = self._w


class IQNILS(Relaxation):
    """Interface quasi-Newton, inverse least squares, with secant reuse (module docstring).

    Parameters
    ----------
    weights
        ``(n,)`` weights ``W`` of the least-squares problem.
    reuse
        Time steps whose secant pairs are kept (0: each step starts afresh).
    omega
        Relaxation of the update without secant information.
    qr_filter
        QR filter threshold (relative).
    """

    def __init__(self, weights: np.ndarray, reuse: int = 16, omega: float = 1.0,
                 qr_filter: float = 1e-4) -> None:
        super().__init__(omega)
        self.weights = np.asarray(weights, float)
        self.reuse = int(reuse)
        self.qr_filter = float(qr_filter)
        self.reset()

    def reset(self) -> None:
        self._old: deque[tuple[np.ndarray, np.ndarray]] = deque(maxlen=max(self.reuse, 1))
        # the kept steps' columns stacked newest first (hstack of reversed(_old)), or None
        self._stacked: tuple[np.ndarray, np.ndarray] | None = None
        self._stacked_wide = False  # a kept step with two or more columns
        self.start()

    def start(self) -> None:
        self._r: list[np.ndarray] = []
        self._xt: list[np.ndarray] = []

    def _differences(self) -> tuple[np.ndarray, np.ndarray]:
        """``(V, Wt)`` ``(n, k)`` of this step's consecutive iterates, newest first."""
        n = self.weights.size
        k = len(self._r) - 1
        if k < 1:
            return np.zeros((n, 0)), np.zeros((n, 0))
        r, xt = np.array(self._r).T, np.array(self._xt).T
        return (r[:, 1:] - r[:, :-1])[:, ::-1], (xt[:, 1:] - xt[:, :-1])[:, ::-1]

    def _columns(self) -> tuple[np.ndarray, np.ndarray]:
        """``(V, Wt)`` newest first: this step's differences, then the kept steps'."""
        cur_v, cur_w = self._differences()
        if self.reuse > 0 and self._old:
            old_v, old_w = self._stacked
            k = cur_v.shape[1]
            if k == 0:  # read only: the kept block itself (C order, as it was)
                return old_v, old_w
            # the memory order np.hstack([cur, *kept steps]) gave: Fortran when a block of
            # two or more columns (the differences' reversed Fortran views) decided it and
            # none in C order did (numpy's concatenate, PyArray_CreateMultiSortedStridePerm:
            # one-column blocks do not decide, the empty current block is C order); the
            # products and norms that follow depend on it (BLAS or not, pairwise sums)
            order = "F" if k >= 2 or self._stacked_wide else "C"
            out = []
            for cur, kept in ((cur_v, old_v), (cur_w, old_w)):
                a = np.empty((cur.shape[0], k + kept.shape[1]), order=order)
                a[:, :k] = cur
                a[:, k:] = kept
                out.append(a)
            return out[0], out[1]
        return cur_v, cur_w

    def update(self, x: np.ndarray, xt: np.ndarray) -> np.ndarray:
        """The quasi-Newton update from this step's and the kept steps' secant pairs.

        Parameters
        ----------
        x
            ``(12 nn,)`` interface loads given to the evaluation (N, N m).
        xt
            ``(12 nn,)`` loads the evaluation returned for them (N, N m).
        """
        r = xt - x
        self._r.append(r)
        self._xt.append(xt)
        v, wt = self._columns()
        if v.shape[1] == 0:
            return x + self.omega * r
        vs = self.weights[:, None] * v
        keep, qr = _qr_filter(vs, self.qr_filter)
        if keep.size < vs.shape[1]:  # columns dropped: the QR of those kept
            vs, wt = vs[:, keep], wt[:, keep]
            if vs.shape[1] == 0:
                return x + self.omega * r
            qr = _qr(vs)
        q, rr = qr
        alpha = _solve(rr, -(q.T @ (self.weights * r)))
        return xt + wt @ alpha

    def commit(self, x: np.ndarray, xt: np.ndarray) -> None:
        """Keep this step's secant pairs for the next ``reuse`` steps.

        Parameters
        ----------
        x
            ``(12 nn,)`` interface loads given to the evaluation (N, N m).
        xt
            ``(12 nn,)`` loads the evaluation returned for them (N, N m).
        """
        self._r.append(xt - x)
        self._xt.append(xt)
        if self.reuse > 0 and len(self._r) > 1:
            new_v, new_w = self._differences()
            full = len(self._old) == self._old.maxlen
            # the new step's columns first, the oldest step's dropped if it goes; C order
            # (what the former hstack gave with this step's empty block first)
            if self._stacked is None or not self._old:
                self._stacked = (np.ascontiguousarray(new_v), np.ascontiguousarray(new_w))
            else:
                keep = self._stacked[0].shape[1] - (self._old[0][0].shape[1] if full else 0)
                stacked = []
                for new, kept in ((new_v, self._stacked[0]), (new_w, self._stacked[1])):
                    k = new.shape[1]
                    a = np.empty((new.shape[0], k + keep))
                    a[:, :k] = new
                    a[:, k:] = kept[:, :keep]
                    stacked.append(a)
                self._stacked = (stacked[0], stacked[1])
            self._old.append((new_v, new_w))
            self._stacked_wide = any(o[0].shape[1] >= 2 for o in self._old)


def _qr_filter(v: np.ndarray, eps: float) -> tuple[np.ndarray, tuple | None]:
    """Indices of the columns of ``v`` ``(n, m)`` kept by the QR filter: a column is dropped
    when its component orthogonal to the columns before it (newest first), ``|R_ii|`` of the
    QR factorisation, is at most ``eps`` of its norm; at most ``n`` columns are kept.  (One
    factorisation: a dropped column adds nothing to the span of those before it, so the later
    ``|R_ii|`` are those of the filtered set to ``O(eps)``.)  Also returns that factorisation
    ``(Q, R)`` (of the first ``min(n, m)`` columns; ``None`` for no columns), the one of the
    kept columns when none is dropped."""
    n, m = v.shape
    if m == 0:
        return np.zeros(0, dtype=int), None
    q, r = _qr(v[:, :min(n, m)])
    x = v[:, :min(r.shape)]
    norms = np.sqrt(np.add.reduce(x * x, axis=0))  # np.linalg.norm(x, axis=0)'s operations
    return qr_filter_keep(r, norms, float(eps)), (q, r)


# numpy.linalg's LAPACK gufuncs, called as numpy.linalg.qr (reduced) and numpy.linalg.solve
# call them, without their wrappers' per-call checks (the same routines on the same arrays:
# the same results bit for bit; tests/coupling/test_plant_glue_calls.py)
try:
    from numpy.linalg import _umath_linalg as _lapack
except ImportError:  # pragma: no cover - numpy without the module: its public functions
    _lapack = None
if _lapack is not None and not all(hasattr(_lapack, f) for f in ("qr_r_raw", "qr_reduced",
                                                                   "solve1")):
    _lapack = None  # pragma: no cover - a numpy whose private gufuncs differ: the public ones

_LOWER: dict[tuple[int, int], tuple[np.ndarray, np.ndarray]] = {}  # triu's zeros


def _raise_qr(err: str, flag: int) -> None:
    raise np.linalg.LinAlgError("Incorrect argument found while performing QR factorization")


def _raise_singular(err: str, flag: int) -> None:
    raise np.linalg.LinAlgError("Singular matrix")


def _qr(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``numpy.linalg.qr(a)`` (reduced) of a real ``(n, m)`` array: ``(Q, R)``, ``(n, k)`` and
    ``(k, m)``, ``k = min(n, m)``, bit for bit (LAPACK ``geqrf`` and ``orgqr`` through
    numpy's own gufuncs on a copy, ``R`` the upper triangle with exact zeros below)."""
    if _lapack is None:  # pragma: no cover
        return tuple(np.linalg.qr(a))
    a = a.astype(np.float64, copy=True)
    k = min(a.shape)
    with np.errstate(call=_raise_qr, invalid="call", over="ignore", divide="ignore",
                     under="ignore"):
        tau = _lapack.qr_r_raw(a, signature="d->d")
        q = _lapack.qr_reduced(a, tau, signature="dd->d")
    r = a[:k].copy()
    lower = _LOWER.get(r.shape)
    if lower is None:
        lower = _LOWER[r.shape] = np.tril_indices(k, -1, r.shape[1])
    r[lower] = 0.0  # numpy.triu: +0.0 below the diagonal
    return q, r


def _solve(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``numpy.linalg.solve(a, b)`` of a real square ``a`` ``(k, k)`` and ``b`` ``(k,)``, bit
    for bit (LAPACK ``gesv`` through numpy's gufunc); a singular ``a`` raises
    ``numpy.linalg.LinAlgError`` as numpy does."""
    if _lapack is None:  # pragma: no cover
        return np.linalg.solve(a, b)
    with np.errstate(call=_raise_singular, invalid="call", over="ignore", divide="ignore",
                     under="ignore"):
        return _lapack.solve1(a, b, signature="dd->d")


def _private_gufuncs_agree() -> bool:
    """Whether :func:`_qr` and :func:`_solve` through the private gufuncs give the public
    functions' results bit for bit on a fixed small system (they rely on undocumented details,
    e.g. ``qr_r_raw`` writing the factors into its input): checked once at import, else the
    public functions are used."""
    a = np.array([[4.0, -2.0, 1.0], [3.0, 6.0, -4.0], [2.0, 1.0, 8.0], [1.0, -1.0, 2.0]])
    b = np.array([1.0, -2.0, 3.0])
    try:
        q, r = _qr(a)
        q0, r0 = np.linalg.qr(a)
        x = _solve(r[:, :3], b)
        return (np.array_equal(q, q0) and np.array_equal(r, r0)
                and np.array_equal(x, np.linalg.solve(r0[:, :3], b)))
    except Exception:  # noqa: BLE001 - any failure of the private path: the public one
        return False


if _lapack is not None and not _private_gufuncs_agree():
    _lapack = None  # pragma: no cover


def accelerator(kind: str, weights: np.ndarray, reuse: int, omega: float) -> Relaxation:
    """The accelerator ``kind`` of :data:`ACCELERATIONS`.

    Parameters
    ----------
    kind
        ``"iqn-ils"``, ``"aitken"`` or ``"none"`` (constant relaxation).
    weights
        ``(n,)`` weights of the inner products and least squares.
    reuse
        Time steps of secant pairs IQN-ILS keeps.
    omega
        Relaxation factor without secant information (-).
    """
    if kind == "iqn-ils":
        return IQNILS(weights, reuse, omega)
    if kind == "aitken":
        return Aitken(weights, omega)
    if kind == "none":
        return Relaxation(omega)
    raise ValueError(f"fsi acceleration = {kind!r}: allowed values are "
                     f"{', '.join(ACCELERATIONS)}")


def solve_step(evaluate: Callable[[Loads | np.ndarray], tuple[np.ndarray, Any]],
               x0: Loads, space: LoadVector, x_ref: np.ndarray, floor: float,
               acc: Relaxation, tolerance: float, max_iterations: int,
               nonconvergence: str = "raise", where: str = "") -> tuple[Any, FSIRecord]:
    """Iterate one step's interface loads to their fixed point.

    Parameters
    ----------
    evaluate
        ``x -> (x~, result)``: one interface evaluation from the input loads (the
        :class:`Loads` ``x0`` itself at the first evaluation, vectors afterwards), returning the
        output load vector ``(12 nn,)`` and whatever the caller needs of the evaluation (the
        new beam and UVLM states).
    x0
        Predictor: the aerodynamic loads of step n, or their extrapolation in time.
    space
        Flattening and norm.
    x_ref
        ``(12 nn,)`` reference loads (the deviation from them scales the residual).
    floor
        Round-off level of the loads (N), the smallest denominator of ``rho``.
    acc
        The accelerator (its memory of earlier steps is used and updated).
    tolerance, max_iterations
        ``rho`` to reach and interface evaluations allowed.
    nonconvergence
        ``"raise"`` (:class:`~aeroctrl.errors.ConvergenceError`) or ``"warn"``
        (:class:`FSIConvergenceWarning`; the last evaluation is accepted).
    where
        Description of the step for messages (e.g. its time).

    Returns
    -------
    result, record
        The ``result`` of the accepted (last) evaluation and the step's :class:`FSIRecord`.
    """
    acc.start()
    history: list[float] = []
    x: Loads | np.ndarray = x0
    xv = space.vector(x0)
    for k in range(max_iterations):
        xt, result = evaluate(x)
        rho = space.difference_norm(xt, xv) / max(space.difference_norm(xt, x_ref), floor)
        history.append(rho)
        if rho <= tolerance:
            acc.commit(xv, xt)
            return result, FSIRecord(k + 1, rho, True, tuple(history))
        if not np.isfinite(rho):
            break
        if k + 1 < max_iterations:
            xv = acc.update(xv, xt)
            x = xv
    hist = ", ".join(f"{h:.3e}" for h in history)
    msg = (f"strongly coupled step{(' ' + where) if where else ''}: interface loads not "
           f"converged after {len(history)} evaluations (fsi_max_iterations = "
           f"{max_iterations}), relative residual {history[-1]:.3e} > fsi_tolerance = "
           f"{tolerance:.3e} (history: {hist})")
    if nonconvergence == "warn" and np.isfinite(history[-1]):
        warnings.warn(msg, FSIConvergenceWarning, stacklevel=3)
        acc.start()  # do not keep secant pairs of an unconverged step
        return result, FSIRecord(len(history), history[-1], False, tuple(history))
    raise ConvergenceError(msg, history)
