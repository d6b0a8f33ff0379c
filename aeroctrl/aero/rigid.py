"""Reuse of a rigid lattice's self-influence: detected from the geometry, never assumed.

The surface AIC of a lattice (normalwash at the ring centres per unit ring circulation) is
invariant under a rigid motion ``x -> R x + t``: the points, segments and normals all move
with it. The velocity the lattice's own rings induce at its segment midpoints rotates with
it: ``u(R x + t) = R u_ref(x)``. So when a lattice is a rigid image of a reference lattice,
the reference's LU factorisation of the AIC solves its system exactly, and its midpoint
velocity is the reference's ring-to-midpoint matrix times the circulation, rotated.

Detection (:func:`rigid_rotation`): a lattice whose vertices' distances from their centroid
changed by more than twice the tolerance is rejected at once (no rigid motion within the
tolerance could have done it); otherwise the best-fit rotation of the reference vertices onto the
current ones (Kabsch: the SVD of their ``3 x 3`` cross-covariance) is accepted only when it
maps every vertex within :data:`RIGID_TOLERANCE` of the reference's extent of its current
position: round-off of the kinematics (``~1e-16`` of the extent) passes, any deformation
larger than that fails. A lattice whose vertices are nearly collinear is never matched (the
rotation about its line would be undetermined). Nothing is ever reused on a deforming
lattice: a miss makes the current lattice the new reference.
"""

from __future__ import annotations

from collections.abc import Callable

import numba as nb
import numpy as np

from .._kernel_cache import activate as _keyed_kernel_cache
from .kernels import FASTMATH

_keyed_kernel_cache()  # Numba imported: its keyed cache locator installed (even past import hooks)

RIGID_TOLERANCE = 1e-12
"""Largest vertex mismatch of an accepted rigid motion, relative to the reference's extent
(the largest vertex distance from its centroid)."""
SURFACE_MATRIX_BYTES = 1 << 26
"""Largest ring-to-midpoint velocity matrix kept (64 MiB: ``3 S K`` float64 for ``S``
segments and ``K`` rings; 32 MB at 16 x 50); larger lattices use the kernel every step."""


@nb.njit(cache=True)
def centred_spread(ref, cur):
    """The centred points and the early rejection's numbers of :func:`rigid_rotation`, one pass.

    numpy's ``ref - ref.mean(axis=0)`` (rows summed in order, divided by ``P``), the row
    norms ``sqrt((a * a).sum(axis=1))`` (``(x^2 + y^2) + z^2``) and their maxima, bit for bit.

    Parameters
    ----------
    ref, cur
        ``(P, 3)`` C-contiguous points (m), ``P >= 1``.

    Returns
    -------
    a, b
        ``(P, 3)`` the points minus their centroids (m).
    extent
        Largest distance of ``ref`` from its centroid (m); NaN when a distance is NaN.
    finite
        Whether every entry of ``b`` is finite.
    spread
        Largest change of a point's distance from the centroid, ``max |  |b_i| - |a_i|  |``
        (m); meaningful when ``extent`` is finite and ``finite``.
    """
    n = ref.shape[0]
    ma = np.empty(3)
    mb = np.empty(3)
    for j in range(3):
        ma[j] = ref[0, j]
        mb[j] = cur[0, j]
    for i in range(1, n):
        for j in range(3):
            ma[j] += ref[i, j]
            mb[j] += cur[i, j]
    for j in range(3):
        ma[j] = ma[j] / n
        mb[j] = mb[j] / n
    a = np.empty((n, 3))
    b = np.empty((n, 3))
    top = 0.0
    nan = False
    finite = True
    spread = 0.0
    for i in range(n):
        for j in range(3):
            a[i, j] = ref[i, j] - ma[j]
            b[i, j] = cur[i, j] - mb[j]
            if not np.isfinite(b[i, j]):
                finite = False
        sa = (a[i, 0] * a[i, 0] + a[i, 1] * a[i, 1]) + a[i, 2] * a[i, 2]
        sb = (b[i, 0] * b[i, 0] + b[i, 1] * b[i, 1]) + b[i, 2] * b[i, 2]
        if sa != sa:
            nan = True
        elif sa > top:
            top = sa
        d = abs(np.sqrt(sb) - np.sqrt(sa))
        if d > spread:
            spread = d
    extent = np.nan if nan else np.sqrt(top)
    return a, b, extent, finite, spread


def rigid_rotation(reference: np.ndarray, current: np.ndarray,
                   tolerance: float = RIGID_TOLERANCE) -> np.ndarray | None:
    """The rotation ``R`` with ``current = reference R^T + t`` to round-off, or ``None``.

    Parameters
    ----------
    reference, current
        ``(P, 3)`` the same points (m) before and after the motion.
    tolerance
        Accepted mismatch relative to the reference's extent (-).

    Returns
    -------
    numpy.ndarray or None
        ``(3, 3)`` proper rotation, or ``None`` when no rigid motion maps ``reference`` onto
        ``current`` within ``tolerance`` (or the points are nearly collinear).
    """
    ref = np.asarray(reference, float)
    cur = np.asarray(current, float)
    if ref.shape != cur.shape or ref.ndim != 2 or ref.shape[1] != 3 or ref.shape[0] < 3:
        return None
    a, b, extent, finite, spread = centred_spread(np.ascontiguousarray(ref),
                                                  np.ascontiguousarray(cur))
    if not extent > 0.0 or not finite:
        return None
    # A necessary condition, cheaper than the SVD (a deforming lattice fails it): an accepted
    # motion moves each centred point by at most sqrt(3) tolerance extent from a rotation of
    # it, which keeps its distance from the centroid; 2 (> sqrt(3)) leaves room for round-off.
    if spread > 2.0 * tolerance * extent:
        return None
    u, s, vt = np.linalg.svd(a.T @ b)
    if s[1] <= 1e-6 * s[0]:  # collinear: the rotation about the line is not determined
        return None
    d = np.sign(np.linalg.det(vt.T @ u.T))
    r = vt.T @ np.diag([1.0, 1.0, d]) @ u.T
    if np.abs(a @ r.T - b).max() > tolerance * extent:
        return None
    return r


@nb.njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def matvec(a, x):
    """``a @ x``, serial: a threaded BLAS ``gemv`` on a matrix streamed from memory spins its
    threads against other load.

    Parameters
    ----------
    a : (R, C) float64
        The matrix.
    x : (C,) float64
        The vector.

    Returns
    -------
    (R,) float64
    """
    out = np.empty(a.shape[0])
    for i in range(a.shape[0]):
        s = 0.0
        for j in range(a.shape[1]):
            s += a[i, j] * x[j]
        out[i] = s
    return out


class _Reference:
    """A reference lattice and what has been built on it (filled lazily)."""

    def __init__(self, zeta: np.ndarray) -> None:
        self.zeta = zeta
        self.factor: tuple | None = None
        self.surface: np.ndarray | None = None


class RigidMatch:
    """The current lattice against the reference of :class:`RigidReuse`.

    Parameters
    ----------
    ref
        The reference (internal).
    rotation
        As the attribute.

    Attributes
    ----------
    rotation
        ``(3, 3)`` rotation from the reference, or ``None`` when the lattice is not a rigid
        image of it (then the lattice itself is the new reference).
    """

    def __init__(self, ref: _Reference, rotation: np.ndarray | None) -> None:
        self._ref = ref
        self.rotation = rotation

    @property
    def rigid(self) -> bool:
        """Whether the lattice is a rigid image of an earlier reference."""
        return self.rotation is not None

    def factor(self, build: Callable[[np.ndarray], tuple]) -> tuple:
        """LU factorisation of the AIC: the reference's, built once with ``build(zeta_ref)``.

        Parameters
        ----------
        build
            ``zeta (Kz, 3) -> scipy.linalg.lu_factor`` of that lattice's AIC.
        """
        ref = self._ref
        if ref.factor is None:
            ref.factor = build(ref.zeta)
        return ref.factor

    def surface_velocity(self, gamma: np.ndarray,
                         build: Callable[[np.ndarray], np.ndarray]) -> np.ndarray | None:
        """Velocity ``(S, 3)`` (m/s) of the rings at the segment midpoints, or ``None`` when
        the lattice is not a rigid image of the reference.

        Parameters
        ----------
        gamma
            ``(K,)`` ring circulation (m^2/s).
        build
            ``zeta (Kz, 3) -> (3 S, K)`` the reference's ring-to-midpoint velocity matrix
            (x components of all midpoints, then y, then z; 1/m), built once.
        """
        if self.rotation is None:
            return None
        ref = self._ref
        if ref.surface is None:
            ref.surface = build(ref.zeta)
        u = matvec(ref.surface, np.ascontiguousarray(gamma, dtype=np.float64)).reshape(3, -1)
        return (self.rotation @ u).T


class RigidReuse:
    """Holds one reference lattice and matches each new lattice against it.

    Not a result cache: what it returns equals a fresh computation to round-off. Concurrent
    use is safe (a race only costs a rebuild): each match keeps its own reference.
    """

    def __init__(self) -> None:
        self._ref: _Reference | None = None

    def match(self, zeta: np.ndarray) -> RigidMatch:
        """Match a lattice against the reference; on a miss it becomes the reference (a copy).

        Parameters
        ----------
        zeta
            ``(Kz, 3)`` lattice vertices (m).
        """
        ref = self._ref
        if ref is not None:
            r = rigid_rotation(ref.zeta, zeta)
            if r is not None:
                return RigidMatch(ref, r)
        ref = _Reference(np.array(zeta, dtype=float))
        self._ref = ref
        return RigidMatch(ref, None)
