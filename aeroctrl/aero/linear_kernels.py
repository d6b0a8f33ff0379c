"""Numba kernels of the linearised UVLM: Jacobians of the Biot-Savart law (thesis appendix B).

The velocity per unit circulation induced at ``x`` by the straight segment ``p1 -> p2`` is (see
:mod:`aeroctrl.aero.kernels`)::

    u = K a c / |c|^2,   c = r1 x r2,   a = r0 . (r1/|r1| - r2/|r2|),   K = 1/(4 pi)

with ``r1 = x - p1``, ``r2 = x - p2``, ``r0 = r1 - r2``. As a function of ``(r1, r2)`` its
Jacobians are a rank-one matrix plus a skew-symmetric one::

    J1 = du/dr1 = q B1^T - s [r2]x,      J2 = du/dr2 = q B2^T + s [r1]x

with ``q = K c/|c|^2``, ``s = K a/|c|^2``, ``[r]x`` the cross-product matrix and

    B1 = (e1 - e2) + (I - e1 e1^T) r0/|r1| + 2 (a/|c|^2) c x r2,
    B2 = (e2 - e1) - (I - e2 e2^T) r0/|r2| - 2 (a/|c|^2) c x r1,     ei = ri/|ri|.

Translation invariance gives ``du/dx = J1 + J2``, ``du/dp1 = -J1``, ``du/dp2 = -J2``. This is the
differentiation of the matrix-vector products of appendix B (eqs B.2-B.11) done once per
target-source pair, so no third-order tensor is ever formed: each kernel contracts the
Jacobian at once with the circulation of the source and with a small left factor of the target
(the panel normal for the boundary condition, ``-Gamma_s [l_s]x / 2`` for a Joukowski force).

Points on a segment's line (``|c|^2 <= cutoff^2 |r0|^2``) get zero velocity as in the nonlinear
kernel. Their Jacobian is that of the smooth field, which is what the nonlinear UVLM sees as soon
as the perturbation exceeds the cut-off: zero on the segment itself (its own singular, excluded
self-induction) and, on the line's extension outside the segment, the limit
``u ~ (1/(8 pi |r0|)) |1/|r2|^2 - 1/|r1|^2| r1 x r2`` (the same sense of rotation beyond
either end), i.e. ``q = 0`` and ``s = |1/|r2|^2 - 1/|r1|^2| / (8 pi |r0|)`` (collinear
neighbouring segments, e.g. the chordwise segments of one lattice column).

All kernels take structure-of-arrays sources (``x1, y1, z1, x2, y2, z2`` each ``(S,)``) and are
parallel over independent output rows with ``prange``; lengths in any consistent unit (the
linear model passes chords).
"""

from __future__ import annotations

import numba as nb
import numpy as np

from .._kernel_cache import activate as _keyed_kernel_cache
from .kernels import FASTMATH, FOUR_PI_INV, TINY, segment_velocity

_keyed_kernel_cache()  # Numba imported: its keyed cache locator installed (even past import hooks)

EIGHT_PI_INV = 0.5 * FOUR_PI_INV


@nb.njit(cache=True, inline="always", fastmath=FASTMATH, error_model="numpy")
def _segment_jacobian(px, py, pz, x1, y1, z1, x2, y2, z2, cutoff2):
    """Velocity and Jacobian factors of one segment at one point.

    Returns ``(ux, uy, uz, qx, qy, qz, s, b1x, b1y, b1z, b2x, b2y, b2z)`` per unit circulation
    (see the module docstring: ``J1 = q B1^T - s [r2]x``, ``J2 = q B2^T + s [r1]x``).
    """
    r0x, r0y, r0z = x2 - x1, y2 - y1, z2 - z1
    r1x, r1y, r1z = px - x1, py - y1, pz - z1
    r2x, r2y, r2z = px - x2, py - y2, pz - z2
    cx = r0y * r1z - r0z * r1y
    cy = r0z * r1x - r0x * r1z
    cz = r0x * r1y - r0y * r1x
    c2 = cx * cx + cy * cy + cz * cz
    l2 = r0x * r0x + r0y * r0y + r0z * r0z
    m1 = r1x * r1x + r1y * r1y + r1z * r1z
    m2 = r2x * r2x + r2y * r2y + r2z * r2z
    if c2 <= cutoff2 * l2:
        t = (r1x * r0x + r1y * r0y + r1z * r0z) / (l2 + TINY)
        if (t >= 0.0 and t <= 1.0) or m1 <= TINY or m2 <= TINY:
            return (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        s = EIGHT_PI_INV * abs(1.0 / m2 - 1.0 / m1) / np.sqrt(l2)
        return (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, s, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    inv1 = 1.0 / np.sqrt(m1)
    inv2 = 1.0 / np.sqrt(m2)
    e1x, e1y, e1z = r1x * inv1, r1y * inv1, r1z * inv1
    e2x, e2y, e2z = r2x * inv2, r2y * inv2, r2z * inv2
    dx, dy, dz = e1x - e2x, e1y - e2y, e1z - e2z
    a = r0x * dx + r0y * dy + r0z * dz
    inv_c2 = 1.0 / c2
    sv = a * inv_c2
    p1 = r0x * e1x + r0y * e1y + r0z * e1z
    p2 = r0x * e2x + r0y * e2y + r0z * e2z
    # c x r2 and c x r1
    k2x = cy * r2z - cz * r2y
    k2y = cz * r2x - cx * r2z
    k2z = cx * r2y - cy * r2x
    k1x = cy * r1z - cz * r1y
    k1y = cz * r1x - cx * r1z
    k1z = cx * r1y - cy * r1x
    b1x = dx + (r0x - p1 * e1x) * inv1 + 2.0 * sv * k2x
    b1y = dy + (r0y - p1 * e1y) * inv1 + 2.0 * sv * k2y
    b1z = dz + (r0z - p1 * e1z) * inv1 + 2.0 * sv * k2z
    b2x = -dx - (r0x - p2 * e2x) * inv2 - 2.0 * sv * k1x
    b2y = -dy - (r0y - p2 * e2y) * inv2 - 2.0 * sv * k1y
    b2z = -dz - (r0z - p2 * e2z) * inv2 - 2.0 * sv * k1z
    qs = FOUR_PI_INV * inv_c2
    qx, qy, qz = qs * cx, qs * cy, qs * cz
    return (a * qx, a * qy, a * qz, qx, qy, qz, FOUR_PI_INV * sv,
            b1x, b1y, b1z, b2x, b2y, b2z)


@nb.njit(cache=True, parallel=True, fastmath=FASTMATH, error_model="numpy")
def velocity_gradient(targets, x1, y1, z1, x2, y2, z2, gamma, cutoff):
    """Induced velocity and its gradient at the targets.

    Parameters
    ----------
    targets
        ``(T, 3)`` points.
    x1, y1, z1, x2, y2, z2
        ``(S,)`` segment ends.
    gamma
        ``(S,)`` segment circulations.
    cutoff
        Cut-off distance from a segment's line.

    Returns
    -------
    u
        ``(T, 3)`` velocity ``sum_s gamma_s u_s``.
    grad
        ``(T, 3, 3)`` ``du_i/dx_j`` at fixed sources, ``sum_s gamma_s (J1 + J2)``.
    """
    nt = targets.shape[0]
    ns = x1.shape[0]
    u = np.zeros((nt, 3))
    grad = np.zeros((nt, 3, 3))
    c2 = cutoff * cutoff
    for t in nb.prange(nt):
        px, py, pz = targets[t, 0], targets[t, 1], targets[t, 2]
        g00 = g01 = g02 = g10 = g11 = g12 = g20 = g21 = g22 = 0.0
        ux = uy = uz = 0.0
        for s in range(ns):
            g = gamma[s]
            if g == 0.0:
                continue
            (vx, vy, vz, qx, qy, qz, sv, b1x, b1y, b1z, b2x, b2y, b2z) = _segment_jacobian(
                px, py, pz, x1[s], y1[s], z1[s], x2[s], y2[s], z2[s], c2)
            ux += g * vx
            uy += g * vy
            uz += g * vz
            bx, by, bz = g * (b1x + b2x), g * (b1y + b2y), g * (b1z + b2z)
            gs = g * sv
            r0x, r0y, r0z = x2[s] - x1[s], y2[s] - y1[s], z2[s] - z1[s]
            # q (B1 + B2)^T + s [r0]x
            g00 += qx * bx
            g01 += qx * by - gs * r0z
            g02 += qx * bz + gs * r0y
            g10 += qy * bx + gs * r0z
            g11 += qy * by
            g12 += qy * bz - gs * r0x
            g20 += qz * bx - gs * r0y
            g21 += qz * by + gs * r0x
            g22 += qz * bz
        u[t, 0], u[t, 1], u[t, 2] = ux, uy, uz
        grad[t, 0, 0], grad[t, 0, 1], grad[t, 0, 2] = g00, g01, g02
        grad[t, 1, 0], grad[t, 1, 1], grad[t, 1, 2] = g10, g11, g12
        grad[t, 2, 0], grad[t, 2, 1], grad[t, 2, 2] = g20, g21, g22
    return u, grad


@nb.njit(cache=True, parallel=True, fastmath=FASTMATH, error_model="numpy")
def source_jacobian(item_ptr, item_target, factors, targets, x1, y1, z1, x2, y2, z2, gamma,
                    col1, col2, n_cols, cutoff):
    """Derivative of weighted induced velocities with respect to the sources' end points.

    Output row group ``g`` (``R`` rows) collects, over its items ``i`` (target ``t_i`` with the
    left factor ``L_i`` ``(R, 3)``), ``L_i du(t_i)/dp`` for every source end ``p``:
    ``-gamma_s L_i J1`` at the vertex ``col1[s]`` and ``-gamma_s L_i J2`` at ``col2[s]``
    (``-1``: that end is fixed and contributes nothing).

    Parameters
    ----------
    item_ptr
        ``(G + 1,)`` CSR pointer of the items of each row group.
    item_target
        ``(I,)`` target of each item.
    factors
        ``(I, R, 3)`` left factor of each item.
    targets
        ``(T, 3)`` points.
    x1, y1, z1, x2, y2, z2, gamma
        ``(S,)`` sources and their circulations.
    col1, col2
        ``(S,)`` vertex (column block) of each source end, or ``-1``.
    n_cols
        Number of vertices; the output has ``3 n_cols`` columns.
    cutoff
        Cut-off distance.

    Returns
    -------
    numpy.ndarray
        ``(G R, 3 n_cols)``.
    """
    ng = item_ptr.shape[0] - 1
    nr = factors.shape[1]
    ns = x1.shape[0]
    out = np.zeros((ng * nr, 3 * n_cols))
    c2 = cutoff * cutoff
    for grp in nb.prange(ng):
        for it in range(item_ptr[grp], item_ptr[grp + 1]):
            t = item_target[it]
            px, py, pz = targets[t, 0], targets[t, 1], targets[t, 2]
            for s in range(ns):
                g = gamma[s]
                ca, cb = col1[s], col2[s]
                if g == 0.0 or (ca < 0 and cb < 0):
                    continue
                (vx, vy, vz, qx, qy, qz, sv, b1x, b1y, b1z, b2x, b2y, b2z) = _segment_jacobian(
                    px, py, pz, x1[s], y1[s], z1[s], x2[s], y2[s], z2[s], c2)
                r1x, r1y, r1z = px - x1[s], py - y1[s], pz - z1[s]
                r2x, r2y, r2z = px - x2[s], py - y2[s], pz - z2[s]
                for r in range(nr):
                    mx, my, mz = factors[it, r, 0], factors[it, r, 1], factors[it, r, 2]
                    mq = g * (mx * qx + my * qy + mz * qz)
                    gs = g * sv
                    row = grp * nr + r
                    if ca >= 0:  # -g m^T J1 = -(m.q) g B1 + g s (m x r2)
                        out[row, 3 * ca] += -mq * b1x + gs * (my * r2z - mz * r2y)
                        out[row, 3 * ca + 1] += -mq * b1y + gs * (mz * r2x - mx * r2z)
                        out[row, 3 * ca + 2] += -mq * b1z + gs * (mx * r2y - my * r2x)
                    if cb >= 0:  # -g m^T J2 = -(m.q) g B2 - g s (m x r1)
                        out[row, 3 * cb] += -mq * b2x - gs * (my * r1z - mz * r1y)
                        out[row, 3 * cb + 1] += -mq * b2y - gs * (mz * r1x - mx * r1z)
                        out[row, 3 * cb + 2] += -mq * b2z - gs * (mx * r1y - my * r1x)
    return out


@nb.njit(cache=True, parallel=True, fastmath=FASTMATH, error_model="numpy")
def weighted_influence(item_ptr, item_target, factors, targets, x1, y1, z1, x2, y2, z2,
                       ring_plus, ring_minus, n_rings, cutoff):
    """Ring influence on weighted velocities: row group ``g`` gets ``sum_i L_i u_r(t_i)``.

    ``u_r`` is the velocity induced by ring ``r`` of unit circulation: each unique segment is
    evaluated once and added to ``ring_plus`` and subtracted from ``ring_minus`` (``-1``: none),
    as in :func:`aeroctrl.aero.kernels.influence_matrix_soa`.

    Parameters
    ----------
    item_ptr : (G + 1,) int64
        CSR pointer of the items of each row group.
    item_target : (I,) int64
        Target of each item.
    factors : (I, R, 3) float64
        Left factor ``L_i`` of each item.
    targets : (T, 3) float64, L
        Points (any consistent length unit ``L``; the linear model passes chords).
    x1, y1, z1, x2, y2, z2 : (S,) float64, L
        Ends of the unique segments, structure of arrays.
    ring_plus, ring_minus : (S,) int64
        Ring traversing each segment forwards / backwards, ``-1`` for none.
    n_rings : int
        Number of rings (columns).
    cutoff : float64, L
        Cut-off distance from a segment's line.

    Returns
    -------
    (G R, n_rings) float64, 1/L times the factors' unit
    """
    ng = item_ptr.shape[0] - 1
    nr = factors.shape[1]
    ns = x1.shape[0]
    out = np.zeros((ng * nr, n_rings))
    c2 = cutoff * cutoff
    for grp in nb.prange(ng):
        for it in range(item_ptr[grp], item_ptr[grp + 1]):
            t = item_target[it]
            px, py, pz = targets[t, 0], targets[t, 1], targets[t, 2]
            for s in range(ns):
                vx, vy, vz = segment_velocity(px, py, pz, x1[s], y1[s], z1[s], x2[s], y2[s],
                                              z2[s], c2)
                rp = ring_plus[s]
                rm = ring_minus[s]
                for r in range(nr):
                    a = factors[it, r, 0] * vx + factors[it, r, 1] * vy + factors[it, r, 2] * vz
                    row = grp * nr + r
                    if rp >= 0:
                        out[row, rp] += a
                    if rm >= 0:
                        out[row, rm] -= a
    return out


def warm_up() -> None:
    """Compile (or load from the on-disk cache) every kernel of this module once."""
    t = np.array([[0.0, 0.0, 0.0], [0.3, 0.2, 1.0]])
    x = (np.zeros(1), np.zeros(1), np.zeros(1), np.ones(1), np.zeros(1), np.zeros(1))
    ptr = np.array([0, 1, 2], dtype=np.int64)
    tgt = np.array([0, 1], dtype=np.int64)
    fac = np.ones((2, 1, 3))
    ring = np.zeros(1, dtype=np.int64)
    velocity_gradient(t, *x, np.ones(1), 1e-6)
    source_jacobian(ptr, tgt, fac, t, *x, np.ones(1), ring, ring, 1, 1e-6)
    weighted_influence(ptr, tgt, fac, t, *x, ring, ring - 1, 1, 1e-6)
