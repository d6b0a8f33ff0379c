"""Far field of many vortex segments: a Barnes-Hut treecode with quadrupole expansions (Numba).

The velocity a cluster of straight segments induces at a far target is the Biot-Savart
integral ``u(x) = 1/(4 pi) sum_s Gamma_s int dl x G(x - y)``, ``G(r) = r / |r|^3``. With the
cluster's centre ``c``, ``r = x - c`` and ``d = y - c``, ``G(r - d)`` is expanded in ``d`` to
second order (a Cartesian quadrupole expansion)::

    u_a = 1/(4 pi) eps_abc [A_b G_c - M_bj d_j G_c + 1/2 Q_bjk d_j d_k G_c]      (d_j = d/dr_j)

with the moments, exact for straight segments (``l = p2 - p1``, ``m`` = midpoint ``- c``)::

    A_b   = sum Gamma l_b
    M_bj  = sum Gamma l_b m_j
    Q_bjk = sum Gamma l_b (m_j m_k + l_j l_k / 12)

Tree: the segments are sorted into a binary tree by splitting each node's box across its longest
side at its middle (by the segments' midpoints; at the median position instead when that leaves
fewer than an eighth on one side), down to leaves of at most :data:`LEAF_SIZE` segments. Each
node has a centre (middle of the box of its segments' ends), a radius ``R`` enclosing all of
its segments, and moments (leaves from their segments, parents by shifting their children's,
exactly). A target at ``r = |x - c|`` uses a node's expansion when ``R <= theta r`` and
``r - R > cutoff`` (every segment is then outside the cut-off, where the cut-off kernel is the
plain Biot-Savart law); otherwise it opens the node, and evaluates a leaf's segments with the
exact kernel of :mod:`aeroctrl.aero.kernels`.

Tolerance and error bound. The user gives a tolerance ``tol`` in ``(0, 0.1]``; the opening
angle is ``theta = tol ** (1/3)`` (the truncation error of a quadrupole expansion scales with
``(R/r)^3``). The remainder of the expansion of ``G`` for a source within ``R`` of the centre
is bounded by the Legendre series of ``1/|r - d|`` (Salmon & Warren 1994)::

    |dG| <= ((p + 2) - (p + 1) rho) rho^(p+1) / (1 - rho)^2 / r^2,   rho = R / r,   p = 2

so every accepted node adds at most ``C tol S / (4 pi r^2)`` to the error, with
``S = sum |Gamma| |l|`` its absolute strength and ``C = 4 / (1 - theta)^2``. Summed over the
nodes, and since every segment midpoint ``m_s`` of a node is within ``(1 + theta) r`` of the
target, the error of the velocity at ``x`` is bounded by (:func:`error_bound`)::

    |u_tree(x) - u_exact(x)| <= tol 4 (1 + theta)^2 / (1 - theta)^2 U_abs(x),
    U_abs(x) = sum_s |Gamma_s| |l_s| / (4 pi |x - m_s|^2)

``U_abs`` is the speed the segments would induce were they all aligned; the actual error is
far smaller, the segments of a vortex lattice cancelling (measured: 1 % of the bound or less).

Targets walk the tree in groups (:func:`grouped_velocity`, the leaves of a tree of the
targets): a node is expanded for the whole group when the test holds for every point of the
group's sphere, so each target meets it. The walk lists the group's expanded nodes and near
leaves; every target then sums over the two lists.

Arrays are structure-of-arrays like the exact kernels (``x1, y1, z1, x2, y2, z2`` ``(S,)`` m),
targets ``(T, 3)`` m, circulations ``(S,)`` m^2/s, velocities ``(T, 3)`` m/s.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from .._kernel_cache import activate as _keyed_kernel_cache
from .kernels import FASTMATH, FOUR_PI_INV, TINY, induced_velocity, segment_velocity, soa

_keyed_kernel_cache()  # Numba imported: its keyed cache locator installed (even past import hooks)

LEAF_SIZE = 32
"""Most segments in a leaf of the tree (evaluated directly when the leaf is near)."""
MIN_SEGMENTS = 2048
"""Below this many segments the exact kernel is used (the tree would save little); the result
is then exact whatever the tolerance."""
GROUP_SIZE = 32
"""Most targets in a group that walks the source tree together (:func:`grouped_velocity`)."""
ORDER = 2
"""Expansion order ``p`` (quadrupole)."""
GOLDEN = 0.5 * (np.sqrt(5.0) - 1.0)
"""Stride of the order in which the threads take the groups (scatters neighbours)."""


def opening_angle(tolerance: float) -> float:
    """Opening angle ``theta = tol^(1/3)`` of a tolerance (see the module docstring).

    Parameters
    ----------
    tolerance
        Relative tolerance in ``(0, 1)``.

    Returns
    -------
    float
        ``theta`` (-).
    """
    return float(tolerance) ** (1.0 / (ORDER + 1))


def check_tolerance(tolerance: float | None, key: str = "tolerance") -> float | None:
    """``tolerance`` as a float in ``(0, 0.1]``, or ``None`` (exact). Above 0.1 the opening
    angle would pass 0.46 and the error bound 3 times the absolute-strength scale ``U_abs``.

    Parameters
    ----------
    tolerance
        The value to check.
    key
        Its name in the error message.

    Raises
    ------
    ValueError
        One line naming ``key`` and the allowed values.
    """
    if tolerance is None:
        return None
    try:
        t = float(tolerance)
    except (TypeError, ValueError):
        t = float("nan")
    if not 0.0 < t <= 0.1 or isinstance(tolerance, bool):
        raise ValueError(f"{key} = {tolerance!r}: allowed values are None (exact) or a number "
                         "in (0, 0.1]")
    return t


@nb.njit(cache=True)
def _partition(perm, key, s, e, split):
    """Reorder ``perm[s:e]`` so that the keys below ``split`` come first; returns the index of
    the first of the others (two-pointer partition)."""
    i, j = s, e - 1
    while i <= j:
        if key[perm[i]] < split:
            i += 1
        else:
            perm[i], perm[j] = perm[j], perm[i]
            j -= 1
    return i


@nb.njit(cache=True)
def _select(perm, key, s, e, h):
    """Reorder ``perm[s:e]`` so that ``key[perm[h]]`` has its median rank: smaller keys before,
    larger after (quickselect with Hoare partitions)."""
    lo, hi = s, e - 1
    while lo < hi:
        pivot = key[perm[(lo + hi) // 2]]
        i, j = lo, hi
        while i <= j:
            while key[perm[i]] < pivot:
                i += 1
            while key[perm[j]] > pivot:
                j -= 1
            if i <= j:
                perm[i], perm[j] = perm[j], perm[i]
                i += 1
                j -= 1
        if h <= j:
            hi = j
        elif h >= i:
            lo = i
        else:
            return


@nb.njit(cache=True)
def add_shifted(mi, mc, sv):
    """Add a child node's moments, shifted exactly to its parent's centre.

    Parameters
    ----------
    mi : (39,) float64
        The parent's moments (layout of :func:`build_tree`), added to in place.
    mc : (39,) float64
        The child's moments about its own centre.
    sv : (3,) float64, m
        The child's centre minus the parent's.
    """
    for b_ in range(3):
        a_ = mc[b_]
        mi[b_] += a_
        for j in range(3):
            mbj = mc[3 + 3 * b_ + j]
            mi[3 + 3 * b_ + j] += mbj + a_ * sv[j]
            for kk in range(3):
                mi[12 + 9 * b_ + 3 * j + kk] += (
                    mc[12 + 9 * b_ + 3 * j + kk] + mbj * sv[kk]
                    + mc[3 + 3 * b_ + kk] * sv[j] + a_ * sv[j] * sv[kk])


@nb.njit(cache=True)
def build_tree(x1, y1, z1, x2, y2, z2, gamma, leaf_size):
    """Binary tree of segments with their quadrupole moments.

    Parameters
    ----------
    x1, y1, z1, x2, y2, z2 : (S,) float64, m
        Segment ends.
    gamma : (S,) float64, m^2/s
        Segment circulations.
    leaf_size : int
        Most segments per leaf.

    Returns
    -------
    perm : (S,) int64
        Segment order of the tree: node ``i`` holds ``perm[start[i]:end[i]]``.
    start, end, left, right : (N,) int64
        Each node's range in ``perm`` and its children (``-1`` for a leaf); node 0 is the root
        and children follow their parent.
    centre : (N, 3) float64, m
    radius : (N,) float64, m
        Sphere holding every segment of the node.
    mom : (N, 39) float64
        Moments about ``centre``: ``A`` (3, m^3/s), ``M`` (9, row-major ``M_bj``, m^4/s),
        ``Q`` (27, ``Q_bjk`` at ``9 b + 3 j + k``, m^5/s).
    """
    ns = x1.shape[0]
    perm = np.arange(ns)
    cap = 2 * ns + 1  # every leaf holds a segment at least: at most 2 S - 1 nodes
    start = np.empty(cap, np.int64)
    end = np.empty(cap, np.int64)
    left = np.full(cap, -1, np.int64)
    right = np.full(cap, -1, np.int64)
    centre = np.zeros((cap, 3))
    radius = np.zeros(cap)
    mx = 0.5 * (x1 + x2)
    my = 0.5 * (y1 + y2)
    mz = 0.5 * (z1 + z2)
    start[0] = 0
    end[0] = ns
    n_nodes = 1
    stack = np.empty(cap, np.int64)
    top = 0
    stack[0] = 0
    top = 1
    while top > 0:
        top -= 1
        i = stack[top]
        s, e = start[i], end[i]
        lx = ly = lz = np.inf
        hx = hy = hz = -np.inf
        for q in range(s, e):
            k = perm[q]
            lx = min(lx, x1[k], x2[k])
            ly = min(ly, y1[k], y2[k])
            lz = min(lz, z1[k], z2[k])
            hx = max(hx, x1[k], x2[k])
            hy = max(hy, y1[k], y2[k])
            hz = max(hz, z1[k], z2[k])
        cx, cy, cz = 0.5 * (lx + hx), 0.5 * (ly + hy), 0.5 * (lz + hz)
        centre[i, 0], centre[i, 1], centre[i, 2] = cx, cy, cz
        r2 = 0.0
        for q in range(s, e):
            k = perm[q]
            d1 = (x1[k] - cx) ** 2 + (y1[k] - cy) ** 2 + (z1[k] - cz) ** 2
            d2 = (x2[k] - cx) ** 2 + (y2[k] - cy) ** 2 + (z2[k] - cz) ** 2
            r2 = max(r2, d1, d2)
        radius[i] = np.sqrt(r2)
        if e - s <= leaf_size:
            continue
        ex, ey, ez = hx - lx, hy - ly, hz - lz
        axis = 0 if ex >= ey and ex >= ez else (1 if ey >= ez else 2)
        key = mx if axis == 0 else (my if axis == 1 else mz)
        h = _partition(perm, key, s, e, 0.5 * ((lx, ly, lz)[axis] + (hx, hy, hz)[axis]))
        least = max(1, (e - s) // 8)
        if h - s < least or e - h < least:  # lopsided (or empty): split at the median
            h = s + (e - s) // 2
            _select(perm, key, s, e, h)
        a, b = n_nodes, n_nodes + 1
        n_nodes += 2
        start[a], end[a], start[b], end[b] = s, h, h, e
        left[i], right[i] = a, b
        stack[top] = b
        stack[top + 1] = a
        top += 2
    mom = np.zeros((n_nodes, 39))
    lv = np.empty(3)
    mv = np.empty(3)
    sv = np.empty(3)
    for i in range(n_nodes - 1, -1, -1):  # children have larger indices than their parent
        mi = mom[i]
        if left[i] < 0:
            for q in range(start[i], end[i]):
                k = perm[q]
                g = gamma[k]
                lv[0], lv[1], lv[2] = x2[k] - x1[k], y2[k] - y1[k], z2[k] - z1[k]
                mv[0] = mx[k] - centre[i, 0]
                mv[1] = my[k] - centre[i, 1]
                mv[2] = mz[k] - centre[i, 2]
                for b_ in range(3):
                    gl = g * lv[b_]
                    mi[b_] += gl
                    for j in range(3):
                        mi[3 + 3 * b_ + j] += gl * mv[j]
                        for kk in range(3):
                            mi[12 + 9 * b_ + 3 * j + kk] += gl * (mv[j] * mv[kk]
                                                                  + lv[j] * lv[kk] / 12.0)
        else:
            for ch in (left[i], right[i]):
                for j in range(3):
                    sv[j] = centre[ch, j] - centre[i, j]
                add_shifted(mi, mom[ch], sv)
    return (perm, start[:n_nodes].copy(), end[:n_nodes].copy(), left[:n_nodes].copy(),
            right[:n_nodes].copy(), centre[:n_nodes].copy(), radius[:n_nodes].copy(), mom)


@nb.njit(cache=True, inline="always", fastmath=FASTMATH, error_model="numpy")
def _expansion(rx, ry, rz, m):
    """Velocity per ``4 pi`` at ``r = x - c`` of one node's moments ``m`` ``(39,)``."""
    r2 = rx * rx + ry * ry + rz * rz
    ir = 1.0 / np.sqrt(r2)
    ir2 = ir * ir
    ir3 = ir * ir2
    ir5 = ir3 * ir2
    ir7 = ir5 * ir2
    ax, ay, az = m[0], m[1], m[2]
    # M_bj at 3 + 3 b + j
    wx = m[3 + 5] - m[3 + 7]  # M_yz - M_zy
    wy = m[3 + 6] - m[3 + 2]  # M_zx - M_xz
    wz = m[3 + 1] - m[3 + 3]  # M_xy - M_yx
    mrx = m[3] * rx + m[4] * ry + m[5] * rz
    mry = m[6] * rx + m[7] * ry + m[8] * rz
    mrz = m[9] * rx + m[10] * ry + m[11] * rz
    # q_(3b+c) = Qr_bc = sum_j Q_bcj r_j, Q_bcj at 12 + 9 b + 3 c + j
    q0 = m[12] * rx + m[13] * ry + m[14] * rz
    q1 = m[15] * rx + m[16] * ry + m[17] * rz
    q2 = m[18] * rx + m[19] * ry + m[20] * rz
    q3 = m[21] * rx + m[22] * ry + m[23] * rz
    q4 = m[24] * rx + m[25] * ry + m[26] * rz
    q5 = m[27] * rx + m[28] * ry + m[29] * rz
    q6 = m[30] * rx + m[31] * ry + m[32] * rz
    q7 = m[33] * rx + m[34] * ry + m[35] * rz
    q8 = m[36] * rx + m[37] * ry + m[38] * rz
    vx = q5 - q7
    vy = q6 - q2
    vz = q1 - q3
    tx = m[12] + m[16] + m[20]
    ty = m[21] + m[25] + m[29]
    tz = m[30] + m[34] + m[38]
    qx = q0 * rx + q1 * ry + q2 * rz
    qy = q3 * rx + q4 * ry + q5 * rz
    qz = q6 * rx + q7 * ry + q8 * rz
    # A x r / r^3 - w / r^3 + 3 (Mr x r) / r^5 - 3 v / r^5 - 1.5 (T x r) / r^5
    # + 7.5 (Qrr x r) / r^7
    bx = ax * ir3 + 3.0 * mrx * ir5 - 1.5 * tx * ir5 + 7.5 * qx * ir7
    by = ay * ir3 + 3.0 * mry * ir5 - 1.5 * ty * ir5 + 7.5 * qy * ir7
    bz = az * ir3 + 3.0 * mrz * ir5 - 1.5 * tz * ir5 + 7.5 * qz * ir7
    ux = by * rz - bz * ry - wx * ir3 - 3.0 * vx * ir5
    uy = bz * rx - bx * rz - wy * ir3 - 3.0 * vy * ir5
    uz = bx * ry - by * rx - wz * ir3 - 3.0 * vz * ir5
    return ux, uy, uz


@nb.njit(cache=True, parallel=True, fastmath=FASTMATH, error_model="numpy")
def grouped_velocity(tx, ty, tz, group_start, group_end, group_centre, group_radius, x1, y1,
                     z1, x2, y2, z2, gamma, start, end, left, right, centre, radius, mom, roots,
                     theta, cutoff):
    """Velocity at groups of nearby targets of the segments of a tree; parallel over groups.

    Each group (a leaf of a tree of the targets) walks the source tree once: a node is
    expanded for all of the group's targets when ``radius <= theta (d - R_t)`` and
    ``d - R_t - radius > cutoff`` (``d``: distance of the centres, ``R_t``: the group's
    radius), so that every target ``x`` of the group has ``radius <= theta |x - c|`` and is
    farther than ``cutoff`` from all of the node; other nodes are opened, a leaf's segments
    evaluated with the exact kernel. The walk only lists the group's accepted nodes and near
    leaves; their moments and segments are then copied into contiguous local arrays, and each
    target sums over the whole list in one loop (long, unit-stride inner loops that
    vectorise, rather than one short loop per node).

    Parameters
    ----------
    tx, ty, tz : (T,) float64, m
        Targets in the order of their groups.
    group_start, group_end : (G,) int64
        Each group's range of targets.
    group_centre : (G, 3) float64, m
    group_radius : (G,) float64, m
        Sphere holding every target of a group.
    x1, y1, z1, x2, y2, z2 : (S,) float64, m
        Segment ends in the tree's order (``a[perm]`` of :func:`build_tree`).
    gamma : (S,) float64, m^2/s
        Circulations in the tree's order.
    start, end, left, right, centre, radius, mom
        The tree of :func:`build_tree` (without ``perm``), or several such trees one after the
        other (a forest: node and segment indices offset).
    roots : (R,) int64
        The root node of each tree (``[0]`` for one tree).
    theta : float64
        Opening angle (-).
    cutoff : float64, m
        Cut-off distance of the exact kernel.

    Returns
    -------
    (T, 3) float64, m/s
        In the targets' (group) order.
    """
    nt = tx.shape[0]
    out = np.zeros((nt, 3))
    c2 = cutoff * cutoff
    n_nodes = left.shape[0]
    for gi in nb.prange(group_start.shape[0]):
        t0, t1 = group_start[gi], group_end[gi]
        gx, gy, gz = group_centre[gi, 0], group_centre[gi, 1], group_centre[gi, 2]
        rt = group_radius[gi]
        stack = np.empty(n_nodes + 1, np.int64)  # never more than the forest's nodes
        far = np.empty(n_nodes, np.int64)
        near = np.empty(n_nodes, np.int64)
        nf = nn = ns = 0
        top = 0
        for r in roots[::-1]:
            stack[top] = r
            top += 1
        while top > 0:
            top -= 1
            i = stack[top]
            cx, cy, cz = centre[i, 0], centre[i, 1], centre[i, 2]
            d = np.sqrt((gx - cx) ** 2 + (gy - cy) ** 2 + (gz - cz) ** 2) - rt
            rad = radius[i]
            if rad <= theta * d and d - rad > cutoff:
                far[nf] = i
                nf += 1
            elif left[i] < 0:
                near[nn] = i
                nn += 1
                ns += end[i] - start[i]
            else:
                stack[top] = right[i]
                stack[top + 1] = left[i]
                top += 2
        fm = np.empty((42, nf))  # the accepted nodes' moments (39) and centres (3), by column
        for f in range(nf):
            i = far[f]
            for k in range(39):
                fm[k, f] = mom[i, k]
            for k in range(3):
                fm[39 + k, f] = centre[i, k]
        sx1 = np.empty(ns)
        sy1 = np.empty(ns)
        sz1 = np.empty(ns)
        sx2 = np.empty(ns)
        sy2 = np.empty(ns)
        sz2 = np.empty(ns)
        sg = np.empty(ns)
        q = 0
        for a in range(nn):
            for s in range(start[near[a]], end[near[a]]):
                sx1[q], sy1[q], sz1[q] = x1[s], y1[s], z1[s]
                sx2[q], sy2[q], sz2[q] = x2[s], y2[s], z2[s]
                sg[q] = gamma[s]
                q += 1
        for t in range(t0, t1):
            px, py, pz = tx[t], ty[t], tz[t]
            ex = ey = ez = 0.0
            for f in range(nf):
                vx, vy, vz = _expansion(px - fm[39, f], py - fm[40, f], pz - fm[41, f],
                                        fm[:, f])
                ex += vx
                ey += vy
                ez += vz
            ex *= FOUR_PI_INV
            ey *= FOUR_PI_INV
            ez *= FOUR_PI_INV
            for s in range(ns):
                vx, vy, vz = segment_velocity(px, py, pz, sx1[s], sy1[s], sz1[s], sx2[s],
                                              sy2[s], sz2[s], c2)
                g = sg[s]
                ex += g * vx
                ey += g * vy
                ez += g * vz
            out[t, 0] = ex
            out[t, 1] = ey
            out[t, 2] = ez
    return out


def far_field_velocity(targets: np.ndarray, p1: np.ndarray, p2: np.ndarray, gamma: np.ndarray,
                       cutoff: float, tolerance: float | None) -> np.ndarray:
    """Velocity induced by straight vortex segments, with the treecode far field.

    Parameters
    ----------
    targets, p1, p2, gamma, cutoff
        As :func:`aeroctrl.aero.kernels.induced_velocity`: ``(T, 3)`` points, ``(S, 3)``
        segment ends (m), ``(S,)`` circulations (m^2/s), cut-off distance (m).
    tolerance
        Relative tolerance in ``(0, 0.1]`` (module docstring: the error bound), or ``None``
        for the exact kernel (:func:`aeroctrl.aero.kernels.induced_velocity`).

    Returns
    -------
    numpy.ndarray
        ``(T, 3)`` velocities (m/s).
    """
    tol = check_tolerance(tolerance)
    g = np.ascontiguousarray(gamma, dtype=np.float64)
    if tol is None or g.size < MIN_SEGMENTS:
        return induced_velocity(targets, p1, p2, g, cutoff)
    return _tree_path(targets, p1, p2, g, cutoff, tol)


def _tree_path(targets, p1, p2, g, cutoff, tol) -> np.ndarray:
    """:func:`far_field_velocity` through the trees, whatever the number of segments."""
    t = np.ascontiguousarray(targets, dtype=np.float64).reshape(-1, 3)
    seg = soa(np.asarray(p1, float), np.asarray(p2, float))
    tree = build_tree(*seg, g, LEAF_SIZE)
    perm = tree[0]
    src = tuple(np.ascontiguousarray(a[perm]) for a in seg)
    return forest_velocity(t, src, np.ascontiguousarray(g[perm]), tree[1:],
                           np.zeros(1, np.int64), cutoff, tol)


def forest_velocity(t: np.ndarray, src: tuple, g: np.ndarray, tree: tuple, roots: np.ndarray,
                    cutoff: float, tol: float) -> np.ndarray:
    """Velocity ``(T, 3)`` (m/s) at targets ``t`` ``(T, 3)`` (m) of segments in tree order.

    Parameters
    ----------
    t
        ``(T, 3)`` targets (m).
    src
        Six ``(S,)`` segment-end coordinates in the tree's (forest's) order (m).
    g
        ``(S,)`` their circulations (m^2/s).
    tree
        ``(start, end, left, right, centre, radius, mom)`` of one tree or a forest
        (:func:`grouped_velocity`).
    roots
        ``(R,)`` root nodes.
    cutoff, tol
        Cut-off distance (m) and tolerance.
    """
    t = np.ascontiguousarray(t, dtype=np.float64).reshape(-1, 3)
    tcols = soa(t, t)[:3]
    groups = build_tree(*tcols, *tcols, np.zeros(t.shape[0]), GROUP_SIZE)
    order, gs, ge, gl = groups[:4]
    leaf = np.nonzero(gl < 0)[0]
    # groups in a scattered order, so that the threads' contiguous shares of the groups mix
    # near and far ones (the tree's order puts the costly groups next to each other)
    leaf = leaf[np.argsort((np.arange(leaf.size) * GOLDEN) % 1.0, kind="stable")]
    tp = tuple(np.ascontiguousarray(a[order]) for a in tcols)
    u = grouped_velocity(*tp, gs[leaf], ge[leaf], np.ascontiguousarray(groups[5][leaf]),
                         groups[6][leaf], *src, g, *tree, roots, opening_angle(tol),
                         float(cutoff))
    out = np.empty_like(u)
    out[order] = u
    return out


def error_bound(targets: np.ndarray, p1: np.ndarray, p2: np.ndarray, gamma: np.ndarray,
                tolerance: float) -> np.ndarray:
    """Bound of ``|far_field_velocity - exact|`` at each target (module docstring).

    Parameters
    ----------
    targets
        ``(T, 3)`` points (m).
    p1, p2
        ``(S, 3)`` segment ends (m).
    gamma
        ``(S,)`` circulations (m^2/s).
    tolerance
        The tolerance of the far-field evaluation.

    Returns
    -------
    numpy.ndarray
        ``(T,)`` bound (m/s): ``tol 4 (1 + theta)^2 / (1 - theta)^2 U_abs``.
    """
    theta = opening_angle(tolerance)
    p1, p2 = np.asarray(p1, float), np.asarray(p2, float)
    strength = np.abs(np.asarray(gamma, float)) * np.linalg.norm(p2 - p1, axis=1)
    mid = 0.5 * (p1 + p2)
    t = np.asarray(targets, float).reshape(-1, 3)
    out = np.empty(t.shape[0])
    for i0 in range(0, t.shape[0], 256):
        d2 = ((t[i0:i0 + 256, None, :] - mid[None]) ** 2).sum(axis=2) + TINY
        out[i0:i0 + 256] = (strength[None] / d2).sum(axis=1) * FOUR_PI_INV
    return tolerance * (ORDER + 2) * (1 + theta) ** 2 / (1 - theta) ** 2 * out


def warm_up() -> None:
    """Compile (or load from the on-disk cache) the treecode kernels once in this process."""
    rng = np.random.default_rng(0)
    p1 = rng.random((4, 3))
    g = np.ones(4)
    t = np.array([[5.0, 5.0, 5.0], [0.5, 0.5, 0.5]])
    _tree_path(t, p1, p1 + 0.1, g, 1e-6, 1e-2)
