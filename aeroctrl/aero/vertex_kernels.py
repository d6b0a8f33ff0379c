"""Biot-Savart kernels that share each lattice vertex's distance (Numba).

The segments of a vortex lattice end on its vertices, each shared by about four segments, and
they come in *runs* of consecutive vertex pairs: the spanwise segments of a vertex row
(``e1 = v, e2 = v + 1``, runs of ``N``), the chordwise ones of a surface (``e1 = v, e2 = v +
N + 1``, one run of ``M (N + 1)``), the wake's the same.  The kernel of
:mod:`aeroctrl.aero.kernels` (:func:`~aeroctrl.aero.kernels.segment_velocity`) spends two
square roots and a division on each target-segment interaction, which bound its throughput.
Here, per target ``x``, the vectors ``x - v`` and ``1 / |x - v|`` are computed once per vertex
of the range the segments touch (one square root and one division per vertex), then each
segment of a run loads its two ends' values contiguously (no gathers) with its vector ``r0 =
p2 - p1`` and ``|r0|^2`` formed once per call::

    u = gamma / (4 pi) * (r0 x r1) * (d1 / |r1| - d2 / |r2|) / max(|r0 x r1|^2, c^2 |r0|^2)

with ``r1 = x - p1``, ``r2 = x - p2``, ``d1 = r0 . r1``, ``d2 = r0 . r2`` (from ``r2``, not
``d1 - |r0|^2``, which would lose accuracy for a target near ``p2``), zero when ``|r0 x
r1|^2 <= c^2 |r0|^2`` (the cut-off ``c`` of :mod:`aeroctrl.aero.kernels`): one division per
segment.  The same velocity as :func:`~aeroctrl.aero.kernels.segment_velocity`'s (the same
``r0``, ``r1``, ``r2``, cross and dot products; ``d1 n2 - d2 n1`` over ``n1 n2`` there, ``d1 /
n1 - d2 / n2`` here) to a few ulps of each term (tests/aero/test_vertex_kernels.py).

:class:`VertexRuns` holds one segment list's layout (the vertices it uses, its runs, the rings
on either side of each segment for the AIC); :func:`vertex_velocity` and
:func:`vertex_influence` are the calls.  A list whose runs are short (mean length below
:data:`MIN_MEAN_RUN`: scattered segments) goes to the kernels of :mod:`aeroctrl.aero.kernels`
instead, which gather nothing per vertex.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from .._kernel_cache import activate as _keyed_kernel_cache
from .kernels import (
    FASTMATH,
    FOUR_PI_INV,
    PARALLEL_THRESHOLD,
    TINY,
    induced_velocity_serial,
    induced_velocity_soa,
    influence_matrix_soa,
)

_keyed_kernel_cache()  # Numba imported: its keyed cache locator installed (even past import hooks)

VECTOR = 4
"""Doubles per AVX2 vector: :class:`VertexRuns` fills each run and the vertex list up to a
multiple of it."""

MAX_GAP = 2
"""Vertices between two runs that :class:`VertexRuns` bridges with phantom segments."""

MIN_MEAN_RUN = 3.0
"""Segments per run below which :func:`vertex_velocity` and :func:`vertex_influence` use the
per-segment kernels of :mod:`aeroctrl.aero.kernels` (a vertex's distance then serves too few
segments to pay for its pass)."""

BLOCK = 16
"""Targets per parallel work item of the parallel kernels (their per-vertex scratch arrays are
allocated once per item)."""


class VertexRuns:
    """The run layout of one segment list over a vertex array.

    Segments ``s, s + 1`` whose start and end vertices both step by one (in the ascending
    list of used vertices) are one run; each run is filled up with phantoms to a multiple of
    :data:`VECTOR` segments.  Two runs with the same offset between their end and
    start vertices, separated by at most :data:`MAX_GAP` vertices, are joined into one by
    *phantom* segments of zero circulation between them (``v -> v + 1`` from a spanwise
    row's last vertex to the next row's first): a phantom's velocity is finite or cut off
    (within the cut-off, or of zero length), so it adds exactly zero, and the kernel's loops
    run over fewer, longer runs.

    Parameters
    ----------
    first, second
        ``(S,)`` integer indices of each segment's start and end vertex, in the segments' order
        (the order of their circulations).
    rings
        ``(S, 2)`` rings traversing each segment forwards / backwards (``-1``: none), for
        :func:`vertex_influence`; ``None`` without.
    n_rings
        Number of rings (the influence matrix's columns).

    Attributes
    ----------
    used : (V,) int64
        The vertices the segments touch, ascending, then copies of the last up to a multiple
        of :data:`VECTOR` covering every run's reach.
    vertices : int
        The number of distinct vertices the segments touch.
    ptr : (R + 1,) int64
        Run ``r`` is padded segments ``ptr[r] .. ptr[r + 1] - 1``.
    start1, start2 : (R,) int64
        Positions in ``used`` of each run's first start and end vertex; padded segment
        ``ptr[r] + k`` runs from ``used[start1[r] + k]`` to ``used[start2[r] + k]``.
    slot : (S,) int64
        Each segment's padded position (the others, ``P - S``, are phantoms).
    first, second : (S,) int64
        The segments' vertex indices (copies), for the per-segment fallback.
    ring_plus, ring_minus : (S,) int64
        The two columns of ``rings`` (``-1`` everywhere without rings).
    pad_plus, pad_minus : (P,) int64
        The same in padded order, ``-1`` for the phantoms.
    ring_ptr : (Q + 1,) int64
        Ring runs: rings ``ring_ptr[q] .. ring_ptr[q + 1] - 1`` (a spanwise row of rings)
        whose segments all step by one from ring to ring.
    ring_add, ring_sub : (Q, W) int64
        Per ring run, its first ring's padded segments traversed forwards / backwards,
        ascending, filled up with ``P`` (a zero entry appended to the segments' values; a ring
        with fewer segments than ``W`` is a run of its own): the influence matrix sums each
        ring from contiguous slices instead of scattering each segment into two rings
        (read-modify-write chains through memory).
    n_rings : int
    mean_run : float
        Segments per run before joining (:data:`MIN_MEAN_RUN`).
    """

    def __init__(self, first: np.ndarray, second: np.ndarray, rings: np.ndarray | None = None,
                 n_rings: int = 0) -> None:
        e1 = np.array(first, dtype=np.int64).ravel()
        e2 = np.array(second, dtype=np.int64).ravel()
        if e1.shape != e2.shape:
            raise ValueError(f"VertexRuns: first and second must have one entry per segment; "
                             f"got {e1.size} and {e2.size}")
        self.first, self.second = e1, e2
        self.used = np.unique(np.concatenate([e1, e2]))
        l1 = np.searchsorted(self.used, e1).astype(np.int64)
        l2 = np.searchsorted(self.used, e2).astype(np.int64)
        brk = np.ones(e1.size, dtype=bool)  # a run starts where either end does not step by 1
        brk[1:] = (np.diff(l1) != 1) | (np.diff(l2) != 1)
        starts = np.nonzero(brk)[0]
        self.mean_run = e1.size / max(starts.size, 1)
        ends = np.append(starts[1:], e1.size) if starts.size else starts
        ptr, s1, s2, slot = [0], [], [], np.empty(e1.size, dtype=np.int64)
        pos = 0
        for a, b in zip(starts, ends, strict=True):
            n = int(b - a)
            if s1:  # join the run before when the gap is short and the offset the same
                end1 = s1[-1] + (pos - ptr[-1])
                gap = int(l1[a]) - end1
                if 0 <= gap <= MAX_GAP and l2[a] - l1[a] == s2[-1] - s1[-1]:
                    pos += gap
                    slot[a:b] = pos + np.arange(n)
                    pos += n
                    continue
                ptr.append(pos)
            s1.append(int(l1[a]))
            s2.append(int(l2[a]))
            slot[a:b] = pos + np.arange(n)
            pos += n
        if s1:
            ptr.append(pos)
        ptr = np.array(ptr, dtype=np.int64)
        # each run filled up with phantoms to a multiple of VECTOR, and the vertices to one
        # (copies of the last), so that no loop ends in scalar iterations
        length = np.diff(ptr)
        padded = -(-length // VECTOR) * VECTOR
        self.ptr = np.concatenate([[0], np.cumsum(padded)]).astype(np.int64)
        run_of = np.searchsorted(ptr, slot, side="right") - 1
        self.slot = (slot - ptr[run_of] + self.ptr[run_of]).astype(np.int64)
        self.start1 = np.array(s1, dtype=np.int64)
        self.start2 = np.array(s2, dtype=np.int64)
        reach = int(max((self.start1 + padded).max(initial=0),
                        (self.start2 + padded).max(initial=0), self.used.size))
        reach = -(-reach // VECTOR) * VECTOR
        self.vertices = self.used.size
        self.used = np.concatenate([self.used, np.full(reach - self.used.size,
                                                       self.used[-1] if self.used.size else 0,
                                                       dtype=np.int64)])
        pos = int(self.ptr[-1])
        if rings is None:
            self.ring_plus = np.full(e1.size, -1, dtype=np.int64)
            self.ring_minus = self.ring_plus.copy()
        else:
            r = np.asarray(rings)
            self.ring_plus = np.array(r[:, 0], dtype=np.int64)
            self.ring_minus = np.array(r[:, 1], dtype=np.int64)
        self.pad_plus = np.full(pos, -1, dtype=np.int64)
        self.pad_minus = np.full(pos, -1, dtype=np.int64)
        self.pad_plus[self.slot] = self.ring_plus
        self.pad_minus[self.slot] = self.ring_minus
        self.n_rings = int(n_rings)
        add = _ring_table(self.pad_plus, self.n_rings, pos)
        sub = _ring_table(self.pad_minus, self.n_rings, pos)
        table = np.concatenate([add, sub], axis=1)
        cut = np.ones(self.n_rings, dtype=bool)  # a ring run starts where a column does not
        cut[1:] = (np.diff(table, axis=0) != 1).any(axis=1)  # step by one
        first_ring = np.nonzero(cut)[0]
        self.ring_ptr = np.append(first_ring, self.n_rings).astype(np.int64)
        self.ring_add = np.ascontiguousarray(add[first_ring])
        self.ring_sub = np.ascontiguousarray(sub[first_ring])

    def __len__(self) -> int:
        """Number of segments (without phantoms)."""
        return self.first.size

    @property
    def padded(self) -> int:
        """Number of segments with the phantoms, ``P``."""
        return int(self.ptr[-1])

    @property
    def runs(self) -> bool:
        """Whether the vertex kernels are used (mean run length at least
        :data:`MIN_MEAN_RUN`)."""
        return self.mean_run >= MIN_MEAN_RUN

    def inputs(self, vertices: np.ndarray, cutoff: float) -> tuple[np.ndarray, ...]:
        """:func:`vertex_inputs` of a vertex array and a cut-off.

        Parameters
        ----------
        vertices
            ``(Kv, 3)`` vertex coordinates (m) the runs index.
        cutoff
            Cut-off distance from each segment's line (m).
        """
        return vertex_inputs(np.ascontiguousarray(vertices, dtype=np.float64), self.used,
                             self.ptr, self.start1, self.start2, float(cutoff))


def _ring_table(ring_of: np.ndarray, n_rings: int, fill: int) -> np.ndarray:
    """``(n_rings, W)`` int64: per ring the (padded) segments ``s`` with ``ring_of[s] ==
    ring``, ascending, filled up with ``fill``; ``W`` the most any ring has (at least 1)."""
    has = ring_of >= 0
    seg = np.nonzero(has)[0]
    ring = ring_of[has]
    order = np.argsort(ring, kind="stable")
    seg, ring = seg[order], ring[order]
    count = np.bincount(ring, minlength=n_rings) if ring.size else np.zeros(n_rings, int)
    w = max(int(count.max(initial=0)), 1)
    table = np.full((n_rings, w), fill, dtype=np.int64)
    first = np.concatenate([[0], np.cumsum(count)[:-1]]) if n_rings else np.zeros(0, int)
    table[ring, np.arange(ring.size) - first[ring]] = seg
    return table


@nb.njit(cache=True)
def vertex_inputs(vertices, used, ptr, start1, start2, cutoff):
    """The vertex kernels' per-call inputs: the used vertices' coordinates and each padded
    segment's vector ``r0 = p2 - p1`` and cut-off threshold ``cutoff^2 |r0|^2``.

    Parameters
    ----------
    vertices : (Kv, 3) float64, m
        Vertex coordinates.
    used : (V,) int64
        The vertices the segments touch (:class:`VertexRuns`).
    ptr, start1, start2 : int64
        The runs (:class:`VertexRuns`): ``(R + 1,)``, ``(R,)``, ``(R,)``.
    cutoff : float64, m
        Cut-off distance from each segment's line.

    Returns
    -------
    vx, vy, vz : (V,) float64, m
        The used vertices, structure of arrays.
    ex, ey, ez : (P,) float64, m
        Segment vectors ``p2 - p1``.
    thr : (P,) float64, m^4
        ``cutoff^2 |p2 - p1|^2``.
    """
    nv = used.shape[0]
    ns = ptr[ptr.shape[0] - 1]
    c2 = cutoff * cutoff
    vx = np.empty(nv)
    vy = np.empty(nv)
    vz = np.empty(nv)
    for v in range(nv):
        vx[v] = vertices[used[v], 0]
        vy[v] = vertices[used[v], 1]
        vz[v] = vertices[used[v], 2]
    ex = np.empty(ns)
    ey = np.empty(ns)
    ez = np.empty(ns)
    thr = np.empty(ns)
    for r in range(ptr.shape[0] - 1):
        a = start1[r] - ptr[r]
        b = start2[r] - ptr[r]
        for s in range(ptr[r], ptr[r + 1]):
            x = vx[b + s] - vx[a + s]
            y = vy[b + s] - vy[a + s]
            z = vz[b + s] - vz[a + s]
            ex[s] = x
            ey[s] = y
            ez[s] = z
            thr[s] = c2 * (x * x + y * y + z * z)
    return vx, vy, vz, ex, ey, ez, thr


@nb.njit(cache=True)
def padded_gamma(gamma, slot, n):
    """The circulations ``(S,)`` (m^2/s) in padded order ``(n,)``, zero for the phantoms.

    Parameters
    ----------
    gamma : (S,) float64, m^2/s
    slot : (S,) int64
        :attr:`VertexRuns.slot`.
    n : int
        Padded segment count ``P``.

    Returns
    -------
    (P,) float64, m^2/s
    """
    out = np.zeros(n)
    for s in range(slot.shape[0]):
        out[slot[s]] = gamma[s]
    return out


@nb.njit(cache=True, inline="always", fastmath=FASTMATH, error_model="numpy")
def _vertex_pass(px, py, pz, vx, vy, vz, rx, ry, rz, ri):
    """``x - v`` and ``1 / |x - v|`` of every vertex into the scratch arrays (vectorised)."""
    for v in range(vx.shape[0]):
        ax = px - vx[v]
        ay = py - vy[v]
        az = pz - vz[v]
        rx[v] = ax
        ry[v] = ay
        rz[v] = az
        ri[v] = 1.0 / np.sqrt(ax * ax + ay * ay + az * az + TINY)


@nb.njit(cache=True, inline="always", fastmath=FASTMATH, error_model="numpy")
def _segment_coefficient(x1, y1, z1, i1, x2, y2, z2, i2, r0x, r0y, r0z, thr):
    """``r0 x r1`` and ``(d1 / |r1| - d2 / |r2|) / |r0 x r1|^2`` of one segment (zero within
    the cut-off), from its ends' ``x - v`` and ``1 / |x - v|``: one division."""
    cx = r0y * z1 - r0z * y1
    cy = r0z * x1 - r0x * z1
    cz = r0x * y1 - r0y * x1
    cc = cx * cx + cy * cy + cz * cz
    d1 = r0x * x1 + r0y * y1 + r0z * z1
    d2 = r0x * x2 + r0y * y2 + r0z * z2  # from r2, not d1 - |r0|^2 (cancels near p2)
    coef = (d1 * i1 - d2 * i2) / max(cc, thr)
    return cx, cy, cz, coef if cc > thr else 0.0


@nb.njit(cache=True, inline="always", fastmath=FASTMATH, error_model="numpy")
def _run_term(rx, ry, rz, ri, a, b, s0, kk, ex, ey, ez, thr):
    """:func:`_segment_coefficient` of segment ``kk`` of a run (arguments as
    :func:`_run_velocity`'s); unsigned indices: no wrap-around test, so the callers' loops
    vectorise (as slices would, without their per-run set-up)."""
    k = np.uint64(kk)
    i = a + k
    j = b + k
    s = s0 + k
    return _segment_coefficient(rx[i], ry[i], rz[i], ri[i], rx[j], ry[j], rz[j], ri[j], ex[s],
                                ey[s], ez[s], thr[s])


@nb.njit(cache=True, inline="always", fastmath=FASTMATH, error_model="numpy")
def _run_velocity(rx, ry, rz, ri, a, b, s0, n, ex, ey, ez, thr, gamma):
    """``sum_s gamma_s coef_s (r0 x r1)_s`` over one run's ``n`` segments from ``s0`` whose
    start and end vertices' scratch entries (``x - v``, ``1 / |x - v|``) begin at ``a`` and
    ``b`` (unsigned; without the factor 1 / 4 pi)."""
    ux = 0.0
    uy = 0.0
    uz = 0.0
    for kk in range(n):
        s = s0 + np.uint64(kk)
        cx, cy, cz, coef = _run_term(rx, ry, rz, ri, a, b, s0, kk, ex, ey, ez, thr)
        coef = gamma[s] * coef
        ux += coef * cx
        uy += coef * cy
        uz += coef * cz
    return ux, uy, uz


@nb.njit(cache=True, inline="always", fastmath=FASTMATH, error_model="numpy")
def _run_projection(rx, ry, rz, ri, a, b, s0, n, ex, ey, ez, thr, dx, dy, dz, out):
    """``out_s = d . (coef_s (r0 x r1)_s)`` for one run's segments (arguments as
    :func:`_run_velocity`'s)."""
    for kk in range(n):
        cx, cy, cz, coef = _run_term(rx, ry, rz, ri, a, b, s0, kk, ex, ey, ez, thr)
        out[s0 + np.uint64(kk)] = coef * (dx * cx + dy * cy + dz * cz)


@nb.njit(cache=True, inline="always", fastmath=FASTMATH, error_model="numpy")
def _velocity_at(px, py, pz, vx, vy, vz, rx, ry, rz, ri, ptr, start1, start2, ex, ey, ez, thr,
                 gamma):
    """The velocity at one target of all runs' segments (m/s)."""
    _vertex_pass(px, py, pz, vx, vy, vz, rx, ry, rz, ri)
    ux = 0.0
    uy = 0.0
    uz = 0.0
    for r in range(ptr.shape[0] - 1):
        wx, wy, wz = _run_velocity(rx, ry, rz, ri, np.uint64(start1[r]), np.uint64(start2[r]),
                                   np.uint64(ptr[r]), np.uint64(ptr[r + 1] - ptr[r]), ex, ey,
                                   ez, thr, gamma)
        ux += wx
        uy += wy
        uz += wz
    return FOUR_PI_INV * ux, FOUR_PI_INV * uy, FOUR_PI_INV * uz


@nb.njit(cache=True, inline="always", fastmath=FASTMATH, error_model="numpy")
def _velocity_block(targets, t0, t1, vx, vy, vz, ptr, start1, start2, ex, ey, ez, thr, gamma,
                    out):
    """``out[t0:t1]`` of the velocity kernels, with its own scratch arrays."""
    nv = vx.shape[0]
    rx = np.empty(nv)
    ry = np.empty(nv)
    rz = np.empty(nv)
    ri = np.empty(nv)
    for t in range(t0, t1):
        out[t, 0], out[t, 1], out[t, 2] = _velocity_at(
            targets[t, 0], targets[t, 1], targets[t, 2], vx, vy, vz, rx, ry, rz, ri, ptr,
            start1, start2, ex, ey, ez, thr, gamma)


@nb.njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def vertex_velocity_serial(targets, vx, vy, vz, ptr, start1, start2, ex, ey, ez, thr, gamma):
    """Velocity induced at ``targets`` by the runs' segments; serial.

    Parameters
    ----------
    targets : (T, 3) float64, m
        Points where the velocity is wanted.
    vx, vy, vz : (V,) float64, m
        The used vertices (:func:`vertex_inputs`).
    ptr, start1, start2 : int64
        The runs (:class:`VertexRuns`): ``(R + 1,)``, ``(R,)``, ``(R,)``.
    ex, ey, ez, thr : (P,) float64
        Padded segment vectors (m) and cut-off thresholds (m^4) (:func:`vertex_inputs`).
    gamma : (P,) float64, m^2/s
        Padded segment circulations (:func:`padded_gamma`), positive by the right-hand rule
        about ``p2 - p1``.

    Returns
    -------
    (T, 3) float64, m/s
    """
    out = np.zeros((targets.shape[0], 3))
    _velocity_block(targets, 0, targets.shape[0], vx, vy, vz, ptr, start1, start2, ex, ey, ez,
                    thr, gamma, out)
    return out


@nb.njit(cache=True, parallel=True, fastmath=FASTMATH, error_model="numpy")
def vertex_velocity_parallel(targets, vx, vy, vz, ptr, start1, start2, ex, ey, ez, thr, gamma):
    """:func:`vertex_velocity_serial`, parallel over blocks of :data:`BLOCK` targets.

    Parameters
    ----------
    targets, vx, vy, vz, ptr, start1, start2, ex, ey, ez, thr, gamma
        As :func:`vertex_velocity_serial`.

    Returns
    -------
    (T, 3) float64, m/s
    """
    nt = targets.shape[0]
    out = np.zeros((nt, 3))
    for blk in nb.prange((nt + BLOCK - 1) // BLOCK):
        _velocity_block(targets, blk * BLOCK, min(nt, (blk + 1) * BLOCK), vx, vy, vz, ptr,
                        start1, start2, ex, ey, ez, thr, gamma, out)
    return out


@nb.njit(cache=True, inline="always", fastmath=FASTMATH, error_model="numpy")
def _add_slice(row, a):
    """``row += a`` (equal lengths)."""
    for k in range(row.shape[0]):
        row[k] += a[k]


@nb.njit(cache=True, inline="always", fastmath=FASTMATH, error_model="numpy")
def _sub_slice(row, a):
    """``row -= a`` (equal lengths)."""
    for k in range(row.shape[0]):
        row[k] -= a[k]


@nb.njit(cache=True, inline="always", fastmath=FASTMATH, error_model="numpy")
def _ring_run(out, t, q0, n, a, p0, p1, m0, m1):
    """``out[t, q0 + k] = a[p0 + k] + a[p1 + k] - a[m0 + k] - a[m1 + k]`` for ``k < n``: a
    ring run with two segments traversed each way (unsigned indices, vectorised)."""
    row = np.uint64(q0)
    for kk in range(n):
        k = np.uint64(kk)
        out[t, row + k] = (a[np.uint64(p0) + k] + a[np.uint64(p1) + k]) - (
            a[np.uint64(m0) + k] + a[np.uint64(m1) + k])


@nb.njit(cache=True, parallel=True, fastmath=FASTMATH, error_model="numpy")
def vertex_influence_matrix(targets, directions, vx, vy, vz, ptr, start1, start2, ex, ey, ez,
                            thr, ring_ptr, ring_add, ring_sub):
    """Ring influence matrix ``directions[t] . u_t`` per unit ring circulation, as
    :func:`~aeroctrl.aero.kernels.influence_matrix_soa` (each segment evaluated once, then
    each ring's entry summed from the segments it traverses forwards minus those it
    traverses backwards); parallel over blocks of :data:`BLOCK` targets.

    Parameters
    ----------
    targets, directions : (T, 3) float64
        The points (m, collocation points for the AIC) and the directions (-, their unit
        normals) the velocity is projected on there.
    vx, vy, vz, ptr, start1, start2, ex, ey, ez, thr
        As :func:`vertex_velocity_serial`.
    ring_ptr, ring_add, ring_sub : int64
        The ring runs ``(Q + 1,)`` and their first rings' padded segments traversed forwards /
        backwards ``(Q, W)``, filled up with ``P`` (:class:`VertexRuns`).

    Returns
    -------
    (T, n_rings) float64, 1/m
    """
    nt = targets.shape[0]
    nv = vx.shape[0]
    ns = ex.shape[0]
    wa = ring_add.shape[1]
    ws = ring_sub.shape[1]
    out = np.empty((nt, ring_ptr[ring_ptr.shape[0] - 1]))
    for blk in nb.prange((nt + BLOCK - 1) // BLOCK):
        rx = np.empty(nv)
        ry = np.empty(nv)
        rz = np.empty(nv)
        ri = np.empty(nv)
        a = np.empty(ns + 1)
        a[ns] = 0.0  # the tables' fill entry
        for t in range(blk * BLOCK, min(nt, (blk + 1) * BLOCK)):
            _vertex_pass(targets[t, 0], targets[t, 1], targets[t, 2], vx, vy, vz, rx, ry, rz,
                         ri)
            dx = FOUR_PI_INV * directions[t, 0]
            dy = FOUR_PI_INV * directions[t, 1]
            dz = FOUR_PI_INV * directions[t, 2]
            for r in range(ptr.shape[0] - 1):  # no scatter here: these loops vectorise
                _run_projection(rx, ry, rz, ri, np.uint64(start1[r]), np.uint64(start2[r]),
                                np.uint64(ptr[r]), np.uint64(ptr[r + 1] - ptr[r]), ex, ey, ez,
                                thr, dx, dy, dz, a)
            for q in range(ring_ptr.shape[0] - 1):
                q0 = ring_ptr[q]
                n = ring_ptr[q + 1] - q0
                if wa == 2 and ws == 2:  # a lattice's rings: one pass
                    _ring_run(out, t, q0, n, a, ring_add[q, 0], ring_add[q, 1], ring_sub[q, 0],
                              ring_sub[q, 1])
                    continue
                row = out[t, q0:q0 + n]
                first = ring_add[q, 0]
                row[:] = a[first:first + n]
                for w in range(1, wa):
                    _add_slice(row, a[ring_add[q, w]:ring_add[q, w] + n])
                for w in range(ws):
                    _sub_slice(row, a[ring_sub[q, w]:ring_sub[q, w] + n])
    return out


def _soa_ends(v: np.ndarray, runs: VertexRuns) -> tuple[np.ndarray, ...]:
    """The segments' ends ``x1, y1, z1, x2, y2, z2`` ``(S,)`` (m) for the per-segment kernels."""
    p1, p2 = v[runs.first], v[runs.second]
    return tuple(np.ascontiguousarray(p[:, d]) for p in (p1, p2) for d in range(3))


def vertex_velocity(targets: np.ndarray, runs: VertexRuns, vertices: np.ndarray,
                    gamma: np.ndarray, cutoff: float) -> np.ndarray:
    """Velocity induced by a run layout's segments.

    Parameters
    ----------
    targets
        ``(T, 3)`` float64 points (m).
    runs
        The segments' :class:`VertexRuns`.
    vertices
        ``(Kv, 3)`` the vertices ``runs`` indexes (m).
    gamma
        ``(S,)`` circulations (m^2/s) in the segments' order, positive by the right-hand rule
        about ``p2 - p1``.
    cutoff
        Cut-off distance from each segment's line (m).

    Returns
    -------
    numpy.ndarray
        ``(T, 3)`` velocities (m/s): :func:`~aeroctrl.aero.kernels.induced_velocity`'s to
        round-off.
    """
    t = np.ascontiguousarray(targets, dtype=np.float64).reshape(-1, 3)
    g = np.ascontiguousarray(gamma, dtype=np.float64)
    if g.size != len(runs):
        raise ValueError(f"vertex_velocity: gamma must have one entry per segment ({len(runs)});"
                         f" got {g.size}")
    if g.size == 0 or t.shape[0] == 0:
        return np.zeros((t.shape[0], 3))
    parallel = t.shape[0] * g.size > PARALLEL_THRESHOLD
    v = np.ascontiguousarray(vertices, dtype=np.float64)
    if not runs.runs:
        kernel = induced_velocity_soa if parallel else induced_velocity_serial
        return kernel(t, *_soa_ends(v, runs), g, float(cutoff))
    kernel = vertex_velocity_parallel if parallel else vertex_velocity_serial
    vx, vy, vz, ex, ey, ez, thr = runs.inputs(v, cutoff)
    return kernel(t, vx, vy, vz, runs.ptr, runs.start1, runs.start2, ex, ey, ez, thr,
                  padded_gamma(g, runs.slot, runs.padded))


def vertex_influence(targets: np.ndarray, directions: np.ndarray, runs: VertexRuns,
                     vertices: np.ndarray, cutoff: float) -> np.ndarray:
    """Ring influence matrix of a run layout's segments (the AIC with unit normals as
    ``directions``).

    Parameters
    ----------
    targets
        ``(T, 3)`` float64 points (m).
    directions
        ``(T, 3)`` float64 projection directions (-).
    runs
        The segments' :class:`VertexRuns` with their rings.
    vertices
        ``(Kv, 3)`` the vertices ``runs`` indexes (m).
    cutoff
        Cut-off distance from each segment's line (m).

    Returns
    -------
    numpy.ndarray
        ``(T, runs.n_rings)`` (1/m): :func:`~aeroctrl.aero.kernels.influence_matrix_soa`'s to
        round-off.
    """
    t = np.ascontiguousarray(targets, dtype=np.float64).reshape(-1, 3)
    d = np.ascontiguousarray(directions, dtype=np.float64).reshape(-1, 3)
    v = np.ascontiguousarray(vertices, dtype=np.float64)
    if not runs.runs or len(runs) == 0:
        return influence_matrix_soa(t, d, *_soa_ends(v, runs), runs.ring_plus, runs.ring_minus,
                                    runs.n_rings, float(cutoff))
    vx, vy, vz, ex, ey, ez, thr = runs.inputs(v, cutoff)
    return vertex_influence_matrix(t, d, vx, vy, vz, runs.ptr, runs.start1, runs.start2, ex,
                                   ey, ez, thr, runs.ring_ptr, runs.ring_add, runs.ring_sub)


def warm_up(parallel: bool = True) -> None:
    """Compile (or load from the on-disk cache) the kernels of this module once.

    Parameters
    ----------
    parallel
        Also the ``prange`` velocity kernel, which only problems above
        :data:`~aeroctrl.aero.kernels.PARALLEL_THRESHOLD` call (not the GLA demo's).
    """
    v = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0], [3.0, 0.0, 0.0]])
    runs = VertexRuns(np.arange(3), np.arange(1, 4), np.array([[0, -1]] * 3), 1)
    t = np.array([[0.5, 1.0, 0.0], [1.5, 0.0, 1.0]])
    vx, vy, vz, ex, ey, ez, thr = runs.inputs(v, 1e-6)
    g = padded_gamma(np.ones(3), runs.slot, runs.padded)
    for kernel in (vertex_velocity_serial, vertex_velocity_parallel)[:2 if parallel else 1]:
        kernel(t, vx, vy, vz, runs.ptr, runs.start1, runs.start2, ex, ey, ez, thr, g)
    vertex_influence_matrix(t, t, vx, vy, vz, runs.ptr, runs.start1, runs.start2, ex, ey, ez,
                            thr, runs.ring_ptr, runs.ring_add, runs.ring_sub)


__all__ = ["BLOCK", "MAX_GAP", "MIN_MEAN_RUN", "VertexRuns", "padded_gamma", "vertex_influence",
           "vertex_influence_matrix", "vertex_inputs", "vertex_velocity",
           "vertex_velocity_parallel", "vertex_velocity_serial", "warm_up"]
