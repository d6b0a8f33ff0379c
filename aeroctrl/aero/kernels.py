"""Biot-Savart kernels of straight vortex segments (Numba).

The velocity induced at ``x`` by a straight segment from ``p1`` to ``p2`` of circulation
``gamma`` is (thesis eq 2.2, Katz & Plotkin eq 10.115)::

    u = gamma / (4 pi) * (r0 x r1) / |r0 x r1|^2 * (r0.r1 / |r1| - r0.r2 / |r2|)

with ``r0 = p2 - p1``, ``r1 = x - p1``, ``r2 = x - p2`` (note ``r1 x r2 = r0 x r1``). Written with
``r0 x r1`` rather than ``r1 x r2`` it keeps its accuracy for very long segments (the
aerofoil's 1e5-chord spanwise segments), where ``|r1||r2| + r1.r2`` would cancel.

Cut-off: the velocity is set to zero when ``|r0 x r1|^2 <= cutoff^2 |r0|^2``, i.e. when the
target lies within ``cutoff`` (m) of the segment's line. On the line outside the segment the
exact velocity tends to zero, so the cut-off only changes it on the segment itself, where it is
singular (the self-induced velocity of the Joukowski method is thereby excluded, thesis 2.2.1).

All kernels take structure-of-arrays sources (``x1, y1, z1, x2, y2, z2`` each ``(S,)``, metres)
so that the inner loop over sources vectorises; targets are ``(T, 3)``. They are parallel over
targets with ``prange`` and compiled with ``cache=True``.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from .._kernel_cache import activate as _keyed_kernel_cache

_keyed_kernel_cache()  # Numba imported: its keyed cache locator installed (even past import hooks)

FOUR_PI_INV = 1.0 / (4.0 * np.pi)
TINY = 1e-300  # keeps 0/0 out of the vectorised loop when a target sits on a vertex
# No nnan/ninf: the cut-off relies on selects. error_model="numpy" drops the ZeroDivisionError
# checks that otherwise stop the inner loops from vectorising.
FASTMATH = {"nsz", "arcp", "contract", "afn", "reassoc"}


@nb.njit(cache=True, inline="always", fastmath=FASTMATH, error_model="numpy")
def segment_velocity(px, py, pz, x1, y1, z1, x2, y2, z2, cutoff2):
    """Velocity per unit circulation at ``p`` of the segment ``(x1,y1,z1) -> (x2,y2,z2)``.

    Parameters
    ----------
    px, py, pz : float64, m
        Target point.
    x1, y1, z1, x2, y2, z2 : float64, m
        Segment start and end points.
    cutoff2 : float64, m^2
        Square of the cut-off distance from the segment's line.

    Returns
    -------
    tuple of float64, 1/m
        ``(ux, uy, uz)``, zero within the cut-off.
    """
    r0x, r0y, r0z = x2 - x1, y2 - y1, z2 - z1
    r1x, r1y, r1z = px - x1, py - y1, pz - z1
    r2x, r2y, r2z = px - x2, py - y2, pz - z2
    cx = r0y * r1z - r0z * r1y
    cy = r0z * r1x - r0x * r1z
    cz = r0x * r1y - r0y * r1x
    c2 = cx * cx + cy * cy + cz * cz
    l2 = r0x * r0x + r0y * r0y + r0z * r0z
    n1 = np.sqrt(r1x * r1x + r1y * r1y + r1z * r1z + TINY)
    n2 = np.sqrt(r2x * r2x + r2y * r2y + r2z * r2z + TINY)
    d1 = r0x * r1x + r0y * r1y + r0z * r1z
    d2 = r0x * r2x + r0y * r2y + r0z * r2z
    # one division: (d1/n1 - d2/n2)/c2 = (d1 n2 - d2 n1) / (n1 n2 c2)
    thr = cutoff2 * l2
    coef = FOUR_PI_INV * (d1 * n2 - d2 * n1) / (n1 * n2 * max(c2, thr))
    coef = coef if c2 > thr else 0.0
    return coef * cx, coef * cy, coef * cz


def soa(p1: np.ndarray, p2: np.ndarray) -> tuple[np.ndarray, ...]:
    """Structure-of-arrays copy of segment ends.

    Parameters
    ----------
    p1, p2 : (S, 3) float64, m
        Segment start and end points.

    Returns
    -------
    tuple of six (S,) float64, m
        Contiguous ``(x1, y1, z1, x2, y2, z2)``.
    """
    return tuple(np.ascontiguousarray(a[:, d]) for a in (p1, p2) for d in range(3))


def columns(pairs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The two columns of an index array as contiguous, writable int64 arrays.

    Numba compiles a kernel once per argument type: a column view is non-contiguous, and
    read-only when the lattice's arrays are, so passing views would compile the ring kernels a
    second (and third) time next to the plain arrays a user passes.

    Parameters
    ----------
    pairs
        ``(S, 2)`` integer indices: segment ends, or the rings on either side of each segment
        (``-1`` for none).

    Returns
    -------
    first, second
        ``(S,)`` int64 copies of the two columns.
    """
    a = np.asarray(pairs)
    return np.array(a[:, 0], dtype=np.int64), np.array(a[:, 1], dtype=np.int64)


@nb.njit(cache=True, inline="always", fastmath=FASTMATH, error_model="numpy")
def _velocity_at(px, py, pz, x1, y1, z1, x2, y2, z2, gamma, c2):
    """Velocity at one point of all segments (the vectorised inner loop)."""
    ux = 0.0
    uy = 0.0
    uz = 0.0
    for s in range(x1.shape[0]):
        vx, vy, vz = segment_velocity(px, py, pz, x1[s], y1[s], z1[s], x2[s], y2[s], z2[s], c2)
        g = gamma[s]
        ux += g * vx
        uy += g * vy
        uz += g * vz
    return ux, uy, uz


# Two kernels with their own names: Numba's on-disk cache is keyed by the function's name and
# line, so one Python function jitted twice (parallel and serial) would share a cache entry and
# silently run the serial code in the parallel dispatcher.
@nb.njit(cache=True, parallel=True, fastmath=FASTMATH, error_model="numpy")
def induced_velocity_soa(targets, x1, y1, z1, x2, y2, z2, gamma, cutoff):
    """Velocity induced at ``targets`` by straight segments; parallel over targets.

    Parameters
    ----------
    targets : (T, 3) float64, m
        Points where the velocity is wanted.
    x1, y1, z1, x2, y2, z2 : (S,) float64, m
        Segment start and end points, structure of arrays (:func:`soa`).
    gamma : (S,) float64, m^2/s
        Segment circulations, positive by the right-hand rule about ``p2 - p1``.
    cutoff : float64, m
        Cut-off distance from each segment's line.

    Returns
    -------
    (T, 3) float64, m/s
    """
    out = np.zeros((targets.shape[0], 3))
    c2 = cutoff * cutoff
    for t in nb.prange(targets.shape[0]):
        out[t, 0], out[t, 1], out[t, 2] = _velocity_at(targets[t, 0], targets[t, 1],
                                                       targets[t, 2], x1, y1, z1, x2, y2, z2,
                                                       gamma, c2)
    return out


@nb.njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def induced_velocity_serial(targets, x1, y1, z1, x2, y2, z2, gamma, cutoff):
    """Serial twin of :func:`induced_velocity_soa` for small problems.

    Parameters
    ----------
    targets, x1, y1, z1, x2, y2, z2, gamma, cutoff
        As :func:`induced_velocity_soa`.
    """
    out = np.zeros((targets.shape[0], 3))
    c2 = cutoff * cutoff
    for t in range(targets.shape[0]):
        out[t, 0], out[t, 1], out[t, 2] = _velocity_at(targets[t, 0], targets[t, 1],
                                                       targets[t, 2], x1, y1, z1, x2, y2, z2,
                                                       gamma, c2)
    return out


PARALLEL_THRESHOLD = 200_000
"""Target-source interactions below which the serial kernel is used (thread start-up and
synchronisation cost more than they save on small problems)."""


def induced_velocity(targets: np.ndarray, p1: np.ndarray, p2: np.ndarray, gamma: np.ndarray,
                     cutoff: float) -> np.ndarray:
    """Velocity induced by straight vortex segments.

    Parameters
    ----------
    targets
        ``(T, 3)`` points (m).
    p1, p2
        ``(S, 3)`` segment start and end points (m).
    gamma
        ``(S,)`` circulations (m^2/s), positive by the right-hand rule about ``p2 - p1``.
    cutoff
        Cut-off distance from each segment's line (m).

    Returns
    -------
    numpy.ndarray
        ``(T, 3)`` velocities (m/s).
    """
    t = np.ascontiguousarray(targets, dtype=np.float64).reshape(-1, 3)
    g = np.ascontiguousarray(gamma, dtype=np.float64)
    if g.size == 0 or t.shape[0] == 0:
        return np.zeros((t.shape[0], 3))
    kernel = induced_velocity_soa if t.shape[0] * g.size > PARALLEL_THRESHOLD else (
        induced_velocity_serial)
    return kernel(t, *soa(np.asarray(p1, float), np.asarray(p2, float)), g, float(cutoff))


def induced_velocity_segments(targets: np.ndarray, seg: np.ndarray, gamma: np.ndarray,
                              cutoff: float) -> np.ndarray:
    """:func:`induced_velocity` of segments given in structure-of-arrays form.

    Parameters
    ----------
    targets
        ``(T, 3)`` float64 C-contiguous points (m).
    seg
        ``(6, S)`` float64 C-contiguous segment ends ``x1, y1, z1, x2, y2, z2`` (m).
    gamma
        ``(S,)`` float64 circulations (m^2/s).
    cutoff
        Cut-off distance from each segment's line (m).

    Returns
    -------
    numpy.ndarray
        ``(T, 3)`` velocities (m/s), the same as :func:`induced_velocity`'s.
    """
    if gamma.size == 0 or targets.shape[0] == 0:
        return np.zeros((targets.shape[0], 3))
    kernel = induced_velocity_soa if targets.shape[0] * gamma.size > PARALLEL_THRESHOLD else (
        induced_velocity_serial)
    return kernel(targets, seg[0], seg[1], seg[2], seg[3], seg[4], seg[5], gamma,
                  float(cutoff))


SINGLE_BLOCK = 512
"""Segments summed in float32 before their partial sum is added in float64
(:func:`induced_velocity_single`): the rounding of a sum grows with its number of terms."""


@nb.njit(cache=True, inline="always", fastmath=FASTMATH, error_model="numpy")
def _velocity_at_single(px, py, pz, x1, y1, z1, ex, ey, ez, gamma, c2):
    """:func:`_velocity_at` in float32 arithmetic (float32 point, first ends ``x1, y1, z1``,
    segment vectors ``ex, ey, ez = p2 - p1`` formed in float64, and ``c2``); blocks of
    :data:`SINGLE_BLOCK` float32 sums added in float64."""
    four_pi_inv = np.float32(FOUR_PI_INV)
    tiny = np.float32(1e-30)
    zero = np.float32(0.0)
    ns = x1.shape[0]
    ux = 0.0
    uy = 0.0
    uz = 0.0
    for b0 in range(0, ns, SINGLE_BLOCK):
        bx = zero
        by = zero
        bz = zero
        for s in range(b0, min(b0 + SINGLE_BLOCK, ns)):
            # the segment vector comes rounded from double precision: differencing rounded
            # ends would put an error ~u L / |r0| into r0 (L the coordinates' magnitude)
            r0x, r0y, r0z = ex[s], ey[s], ez[s]
            r1x, r1y, r1z = px - x1[s], py - y1[s], pz - z1[s]
            r2x, r2y, r2z = r1x - r0x, r1y - r0y, r1z - r0z
            cx = r0y * r1z - r0z * r1y
            cy = r0z * r1x - r0x * r1z
            cz = r0x * r1y - r0y * r1x
            cc = cx * cx + cy * cy + cz * cz
            l2 = r0x * r0x + r0y * r0y + r0z * r0z
            n1 = np.sqrt(r1x * r1x + r1y * r1y + r1z * r1z + tiny)
            n2 = np.sqrt(r2x * r2x + r2y * r2y + r2z * r2z + tiny)
            d1 = r0x * r1x + r0y * r1y + r0z * r1z
            d2 = r0x * r2x + r0y * r2y + r0z * r2z
            # d1 n2 - d2 n1 = cc (d1 + d2) / (d1 n2 + d2 n1) (with n_i^2 l2 = d_i^2 + cc and
            # d1 - d2 = l2): no cancellation beyond the segment's ends (d1 d2 > 0), where
            # the first form cancels in single precision; between them it does not cancel
            out_ = d1 * d2 > zero
            num = d1 + d2 if out_ else d1 * n2 - d2 * n1
            thr = c2 * l2
            den = d1 * n2 + d2 * n1 if out_ else max(cc, thr)
            coef = gamma[s] * four_pi_inv * num / (n1 * n2 * den)
            coef = coef if cc > thr else zero
            bx += coef * cx
            by += coef * cy
            bz += coef * cz
        ux += np.float64(bx)
        uy += np.float64(by)
        uz += np.float64(bz)
    return ux, uy, uz


@nb.njit(cache=True, parallel=True, fastmath=FASTMATH, error_model="numpy")
def induced_velocity_single_soa(tx, ty, tz, x1, y1, z1, ex, ey, ez, gamma, cutoff2):
    """:func:`induced_velocity_soa` in single precision; parallel over targets.

    Parameters
    ----------
    tx, ty, tz : (T,) float32, m
        Targets, structure of arrays, relative to a local origin.
    x1, y1, z1 : (S,) float32, m
        Segments' first ends relative to the same origin.
    ex, ey, ez : (S,) float32, m
        Segment vectors ``p2 - p1``, formed in double precision before rounding.
    gamma : (S,) float32, m^2/s
        Segment circulations.
    cutoff2 : float32, m^2
        Square of the cut-off distance.

    Returns
    -------
    (T, 3) float64, m/s
    """
    out = np.zeros((tx.shape[0], 3))
    for t in nb.prange(tx.shape[0]):
        out[t, 0], out[t, 1], out[t, 2] = _velocity_at_single(tx[t], ty[t], tz[t], x1, y1, z1,
                                                              ex, ey, ez, gamma, cutoff2)
    return out


@nb.njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def induced_velocity_single_serial(tx, ty, tz, x1, y1, z1, ex, ey, ez, gamma, cutoff2):
    """Serial twin of :func:`induced_velocity_single_soa`.

    Parameters
    ----------
    tx, ty, tz, x1, y1, z1, ex, ey, ez, gamma, cutoff2
        As :func:`induced_velocity_single_soa`.
    """
    out = np.zeros((tx.shape[0], 3))
    for t in range(tx.shape[0]):
        out[t, 0], out[t, 1], out[t, 2] = _velocity_at_single(tx[t], ty[t], tz[t], x1, y1, z1,
                                                              ex, ey, ez, gamma, cutoff2)
    return out


def induced_velocity_single(targets: np.ndarray, p1: np.ndarray, p2: np.ndarray,
                            gamma: np.ndarray, cutoff: float) -> np.ndarray:
    """:func:`induced_velocity` in single-precision arithmetic, for distant sources.

    The coordinates are taken relative to the centre of the targets' bounding box and rounded
    to float32 (unit roundoff ``u = 2^-24 = 6.0e-8``); the segment vectors ``p2 - p1`` are
    formed in float64 before rounding (relative error ``u``, whatever the segments' length
    against the coordinates'), the per-segment arithmetic is float32 and blocks of
    :data:`SINGLE_BLOCK` segments are summed in float32, their sums in float64.  The numerator
    ``d1 n2 - d2 n1`` of :func:`segment_velocity` cancels for a target near the extension of a
    segment's line; beyond the segment's ends (``d1 d2 > 0``) it is evaluated as ``|r0 x
    r1|^2 (d1 + d2) / (d1 n2 + d2 n1)`` (the same value: ``n_i^2 |r0|^2 = d_i^2 + |r0 x
    r1|^2`` and ``d1 - d2 = |r0|^2``), which does not cancel.  Error (first order in ``u``):
    each term carries a relative error of a few tens of ``u`` from its arithmetic plus ``~3 u L
    / r`` from the rounded coordinates (``L`` the largest coordinate magnitude about the
    origin, ``r`` the target's distance from the segment), and each block sum at most
    ``SINGLE_BLOCK u`` times the sum of its terms' magnitudes, so ``|u_single - u_exact| <= (c
    + 3 L / r_min + SINGLE_BLOCK) u U_abs`` with ``U_abs = sum_s |Gamma_s| |v_s|`` (the speed
    were every term aligned; near a segment's line extension ``|v_s|`` is to be read as its
    side-on magnitude, the cross product ``r0 x r1`` keeping an absolute error ``~u |r0|
    |r1|``), ``c`` a few tens: ``~5e-5 U_abs`` for sources whose distance is a tenth of ``L`` or
    more.  Measured on the Goland GLA wake beyond its 9th row on the lattice: ``7e-8 U_abs``
    (the roundoff cancels).  The float32 sums are vectorised for the host CPU (fast-math
    reassociation), so the last bits of a result may differ between machines, within the
    bound.  Not for sources near the targets: the cut-off test and near-singular terms need
    double precision.

    Parameters
    ----------
    targets, p1, p2, gamma, cutoff
        As :func:`induced_velocity`: ``(T, 3)`` points (m), ``(S, 3)`` segment ends (m),
        ``(S,)`` circulations (m^2/s), cut-off distance (m).

    Returns
    -------
    numpy.ndarray
        ``(T, 3)`` velocities (m/s), float64.
    """
    t = np.ascontiguousarray(targets, dtype=np.float64).reshape(-1, 3)
    g = np.ascontiguousarray(gamma, dtype=np.float64)
    if g.size == 0 or t.shape[0] == 0:
        return np.zeros((t.shape[0], 3))
    p1 = np.ascontiguousarray(p1, dtype=np.float64).reshape(-1, 3)
    p2 = np.ascontiguousarray(p2, dtype=np.float64).reshape(-1, 3)
    if not p1.shape[0] == p2.shape[0] == g.size:
        raise ValueError(f"induced_velocity_single: p1, p2 and gamma must have one row per "
                         f"segment; got {p1.shape[0]}, {p2.shape[0]} and {g.size}")
    kernel = (induced_velocity_single_soa if t.shape[0] * g.size > PARALLEL_THRESHOLD
              else induced_velocity_single_serial)
    return kernel(*single_inputs(t, p1, p2, g), np.float32(float(cutoff) ** 2))


@nb.njit(cache=True)
def single_inputs(t, p1, p2, g):
    """The float32 structure-of-arrays inputs of :func:`induced_velocity_single_soa`, in one
    pass: the targets ``t`` ``(T >= 1, 3)`` (m) and the segments' first ends ``p1`` ``(S, 3)``
    (m) relative to the centre ``o`` of the targets' bounding box, the segment vectors ``p2 -
    p1`` (formed in float64), and the circulations ``g`` ``(S,)`` (m^2/s), each rounded to
    float32 -- the arithmetic of the numpy expressions ``(t[:, d] - o[d]).astype(float32)``
    etc. (bit-identical; no fast-math here).

    Parameters
    ----------
    t, p1, p2, g
        C-contiguous float64 arrays as above.

    Returns
    -------
    tuple
        ``(tx, ty, tz, x1, y1, z1, ex, ey, ez, gamma)``, float32 arrays ``(T,)`` and ``(S,)``.
    """
    nt, ns = t.shape[0], p1.shape[0]
    o = np.empty(3)
    for d in range(3):
        lo = t[0, d]
        hi = t[0, d]
        for i in range(1, nt):
            lo = min(lo, t[i, d])
            hi = max(hi, t[i, d])
        o[d] = 0.5 * (lo + hi)
    tc = np.empty((3, nt), np.float32)  # rows: the contiguous arrays returned
    for i in range(nt):
        for d in range(3):
            tc[d, i] = np.float32(t[i, d] - o[d])
    sc = np.empty((7, ns), np.float32)
    for i in range(ns):
        for d in range(3):
            sc[d, i] = np.float32(p1[i, d] - o[d])
            sc[3 + d, i] = np.float32(p2[i, d] - p1[i, d])
        sc[6, i] = np.float32(g[i])
    return tc[0], tc[1], tc[2], sc[0], sc[1], sc[2], sc[3], sc[4], sc[5], sc[6]


@nb.njit(cache=True, parallel=True, fastmath=FASTMATH, error_model="numpy")
def influence_matrix_soa(targets, directions, x1, y1, z1, x2, y2, z2, ring_plus, ring_minus,
                         n_rings, cutoff):
    """Ring influence matrix: ``directions[t] . u_t`` per unit ring circulation.

    Each unique segment is evaluated once and added to the ring that traverses it along
    ``p1 -> p2`` (``ring_plus``) and subtracted from the one traversing it backwards
    (``ring_minus``); ``-1`` marks a missing ring.

    Parameters
    ----------
    targets : (T, 3) float64, m
        Points where the velocity is projected (collocation points).
    directions : (T, 3) float64
        Direction of the projection at each target (unit normals for the AIC).
    x1, y1, z1, x2, y2, z2 : (S,) float64, m
        Ends of the unique segments, structure of arrays.
    ring_plus, ring_minus : (S,) int64
        Ring traversing each segment forwards / backwards, ``-1`` for none.
    n_rings : int
        Number of rings (columns).
    cutoff : float64, m
        Cut-off distance from each segment's line.

    Returns
    -------
    (T, n_rings) float64, 1/m
    """
    nt = targets.shape[0]
    ns = x1.shape[0]
    out = np.zeros((nt, n_rings))
    c2 = cutoff * cutoff
    for t in nb.prange(nt):
        px, py, pz = targets[t, 0], targets[t, 1], targets[t, 2]
        dx, dy, dz = directions[t, 0], directions[t, 1], directions[t, 2]
        # two passes: the segment loop without the scatter vectorises (the scatter in the same
        # loop kept it scalar, ~5x slower); the scatter then adds in segment order as before
        a = np.empty(ns)
        for s in range(ns):
            vx, vy, vz = segment_velocity(px, py, pz, x1[s], y1[s], z1[s], x2[s], y2[s], z2[s], c2)
            a[s] = dx * vx + dy * vy + dz * vz
        for s in range(ns):
            rp = ring_plus[s]
            rm = ring_minus[s]
            if rp >= 0:
                out[t, rp] += a[s]
            if rm >= 0:
                out[t, rm] -= a[s]
    return out


@nb.njit(cache=True, parallel=True, fastmath=FASTMATH, error_model="numpy")
def velocity_matrix_soa(targets, x1, y1, z1, x2, y2, z2, ring_plus, ring_minus, n_rings, cutoff):
    """Velocity influence: velocity at each target per unit ring circulation (the matrix ``A3``
    of eq 2.1 stacked over targets).

    Parameters
    ----------
    targets : (T, 3) float64, m
        Points where the velocity is wanted.
    x1, y1, z1, x2, y2, z2, ring_plus, ring_minus, n_rings, cutoff
        As :func:`influence_matrix_soa`.

    Returns
    -------
    (T, 3, n_rings) float64, 1/m
    """
    nt = targets.shape[0]
    ns = x1.shape[0]
    out = np.zeros((nt, 3, n_rings))
    c2 = cutoff * cutoff
    for t in nb.prange(nt):
        px, py, pz = targets[t, 0], targets[t, 1], targets[t, 2]
        for s in range(ns):
            vx, vy, vz = segment_velocity(px, py, pz, x1[s], y1[s], z1[s], x2[s], y2[s], z2[s], c2)
            rp = ring_plus[s]
            rm = ring_minus[s]
            if rp >= 0:
                out[t, 0, rp] += vx
                out[t, 1, rp] += vy
                out[t, 2, rp] += vz
            if rm >= 0:
                out[t, 0, rm] -= vx
                out[t, 1, rm] -= vy
                out[t, 2, rm] -= vz
    return out


@nb.njit(cache=True)
def csr_row(indptr, indices, data, x, i):
    """Row ``i`` of ``A x`` for a CSR matrix and ``(C, 3)`` values, summed in the order of the
    stored entries.

    Parameters
    ----------
    indptr, indices, data, x
        As :func:`csr_apply`.
    i : int
        The row.

    Returns
    -------
    tuple of three float64
        The row's three components, in the unit of ``x``.
    """
    a = 0.0
    b = 0.0
    c = 0.0
    for q in range(indptr[i], indptr[i + 1]):
        j = indices[q]
        w = data[q]
        a += w * x[j, 0]
        b += w * x[j, 1]
        c += w * x[j, 2]
    return a, b, c


@nb.njit(cache=True)
def csr_apply(indptr, indices, data, x):
    """``A x`` for a sparse ``(R, C)`` matrix in CSR form and ``(C, 3)`` vertex values, row by
    row in the order of the stored entries (the arithmetic of scipy's CSR product, without
    its per-call overhead on these small operators).

    Parameters
    ----------
    indptr : (R + 1,) int32
        Row pointers.
    indices : (nnz,) int32
        Column indices.
    data : (nnz,) float64
        Entries (weights, -).
    x : (C, 3) float64
        Vertex values (any unit).

    Returns
    -------
    (R, 3) float64
        In the unit of ``x``.
    """
    r = indptr.shape[0] - 1
    out = np.zeros((r, 3))
    for i in range(r):
        out[i, 0], out[i, 1], out[i, 2] = csr_row(indptr, indices, data, x, i)
    return out


def apply_operator(op, x: np.ndarray) -> np.ndarray:
    """``op @ x`` for a scipy CSR operator ``(R, C)`` and ``(C, 3)`` values with
    :func:`csr_apply`.

    Parameters
    ----------
    op
        ``scipy.sparse.csr_matrix`` ``(R, C)`` (int32 indices).
    x
        ``(C, 3)`` values.

    Returns
    -------
    numpy.ndarray
        ``(R, 3)``.
    """
    return csr_apply(op.indptr, op.indices, op.data, np.ascontiguousarray(x, dtype=np.float64))


def ring_velocity(targets: np.ndarray, corners: np.ndarray, gamma: float = 1.0,
                  cutoff: float = 1e-9) -> np.ndarray:
    """Velocity induced by one vortex ring traversed 1 -> 2 -> 3 -> 4 -> 1.

    Parameters
    ----------
    targets
        ``(T, 3)`` points (m).
    corners
        ``(4, 3)`` ring corners in traversal order (m).
    gamma
        Ring circulation (m^2/s), positive by the right-hand rule about the traversal.
    cutoff
        Cut-off distance from each segment's line (m).

    Returns
    -------
    numpy.ndarray
        ``(T, 3)`` velocities (m/s).
    """
    c = np.asarray(corners, dtype=float)
    return induced_velocity(targets, c, np.roll(c, -1, axis=0), np.full(4, float(gamma)), cutoff)


@nb.njit(cache=True)
def box_point_distance(targets, p1, p2):
    """The smallest distance (m) between the axis-aligned bounding box ``[lo, hi]`` of the
    ``targets`` ``(T >= 1, 3)`` (m) and the points ``p1`` and ``p2`` ``(S, 3)`` (m): ``inf``
    without points.  The arithmetic of ``sqrt(sum(max(lo - p, p - hi, 0)^2))`` in numpy's
    order (bit-identical), in one pass without temporaries; the square root taken once, of
    the smallest sum (the correctly rounded root is monotone, so the minimum of the roots is
    the root of the minimum, bit for bit).

    Parameters
    ----------
    targets
        ``(T, 3)`` points (m), ``T >= 1``, C-contiguous float64.
    p1, p2
        ``(S, 3)`` points (m), C-contiguous float64.

    Returns
    -------
    float
        The distance (m).
    """
    lo = targets[0].copy()
    hi = targets[0].copy()
    for i in range(1, targets.shape[0]):
        for d in range(3):
            lo[d] = min(lo[d], targets[i, d])
            hi[d] = max(hi[d], targets[i, d])
    best = np.inf
    for p in (p1, p2):
        for i in range(p.shape[0]):
            s = 0.0
            for d in range(3):
                g = max(max(lo[d] - p[i, d], p[i, d] - hi[d]), 0.0)
                s = s + g * g if d else g * g
            if s < best:
                best = s
    return np.sqrt(best)


def warm_up(unused: bool = True) -> None:
    """Compile (or load from the on-disk cache) the kernels once in this process.

    Parameters
    ----------
    unused
        Also :func:`velocity_matrix_soa`, a public kernel that the library itself (the GLA
        demo included) never calls.
    """
    t = np.zeros((2, 3))
    t[1, 2] = 1.0
    x = (np.zeros(1), np.zeros(1), np.zeros(1), np.ones(1), np.zeros(1), np.zeros(1))
    ring = np.zeros(1, dtype=np.int64)
    for kernel in (induced_velocity_soa, induced_velocity_serial):
        kernel(t, *x, np.ones(1), 1e-6)
    x4 = tuple(a.astype(np.float32) for a in x)
    t4 = tuple(np.ascontiguousarray(t[:, d], dtype=np.float32) for d in range(3))
    for kernel in (induced_velocity_single_soa, induced_velocity_single_serial):
        kernel(*t4, *x4, np.ones(1, dtype=np.float32), np.float32(1e-12))
    influence_matrix_soa(t, t, *x, ring, ring - 1, 1, 1e-6)
    csr_apply(np.array([0, 1], dtype=np.int32), np.array([0], dtype=np.int32), np.ones(1), t)
    if unused:
        velocity_matrix_soa(t, *x, ring, ring - 1, 1, 1e-6)
    box_point_distance(t, t, t)
    single_inputs(t, t, t, np.ones(2))
