"""Compiled glue of one UVLM step (Numba): the lattice geometry, the right-hand side of the
non-penetration condition and the Joukowski forces with their resultants, each one call.

The nonlinear UVLM step (:meth:`aeroctrl.aero.uvlm.UVLM.step`) is Biot-Savart kernels and an
LU solve joined by a few dozen small array operations (normals, ring centres, segment
midpoints and ends, relative velocities, net segment circulations, Joukowski segment forces
and their distribution to the vertices, resultants) of 10-50 us each in numpy.  The kernels
here do each group in one compiled loop, with the arithmetic of the numpy code they replace
(the same formulas in the same order of operations; the CSR maps applied in the order of
their stored entries, :func:`~aeroctrl.aero.kernels.csr_row`), so that the results
agree with it to round-off:

* :func:`surface_geometry` -- unit normals, areas, ring centres and segment midpoints (the
  targets of the wake's induced velocity);
* :func:`boundary_rhs` -- the relative velocity ``nu - zeta_dot`` at the vertices and at the
  ring centres and the right-hand side ``-(W (nu - zeta_dot) + u_wake) . n`` of eq 2.3;
* :func:`net_circulation` -- the net circulation of each unique segment;
* :func:`joukowski_loads` -- the Joukowski vertex forces (eqs 2.8-2.11, as
  :func:`aeroctrl.aero.forces.joukowski` with the trailing edge's net circulation), their
  resultant and resultant moment (:func:`aeroctrl.aero.forces.loads_from_vertex_forces`);
* :func:`gather_segments` -- a wake index set's segment ends in structure-of-arrays form and
  their net circulation;
* :func:`shift_wake` -- the wake's convection and circulation shift (eqs 2.4-2.5) of
  :meth:`aeroctrl.aero.uvlm.UVLM.convect_wake`, bit-identical to the numpy code it replaced
  (the same ``wake + dt vel`` per element);
* :func:`gust_field` -- the free stream plus vertical gusts (uniform, '1 - cos', sinusoidal)
  at many points, :class:`~aeroctrl.aero.gusts.Atmosphere`'s numpy expression bit for bit;
* :func:`interpolation_direct`, :func:`interpolation_check` -- the far-wake interpolation's
  direct targets and its check (:mod:`aeroctrl.aero.far_wake_interp`), its numpy passes bit
  for bit.

Also here, for the FSI sub-iterations of one step (:meth:`aeroctrl.aero.uvlm.UVLM.
step_frozen_far_wake`): :class:`FarWake`, what they share, and :func:`refined_solve`, the AIC
solve by iterative refinement with a nearby lattice's LU factorisation.

:class:`StepGlue` holds a lattice topology's index arrays and CSR operators in the types the
kernels are compiled for (contiguous, writable, int64 indices, int32 CSR) and calls them.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numba as nb
import numpy as np
import scipy.linalg as sla

from .._kernel_cache import activate as _keyed_kernel_cache
from ..lattice import Lattice
from .kernels import csr_row

_keyed_kernel_cache()  # Numba imported: its keyed cache locator installed (even past import hooks)

REFINE_TOLERANCE = 1e-13
"""Iterative refinement with a nearby lattice's LU factorisation
(:meth:`aeroctrl.aero.uvlm.UVLM.step_frozen_far_wake`) stops when the correction is below this
fraction of the circulation (``||dGamma||_inf <= tol ||Gamma||_inf``, round-off level); it
falls back to a new factorisation when :data:`REFINE_ITERATIONS` corrections do not get
there."""
REFINE_ITERATIONS = 6
_DGETRS = sla.get_lapack_funcs("getrs", (np.zeros((1, 1)), np.zeros(1)))


@dataclass(frozen=True)
class FarWake:
    """The velocity the far wake induces on the lattice during one step
    (:meth:`aeroctrl.aero.uvlm.UVLM.step_frozen_far_wake`).

    Attributes
    ----------
    step
        The step it belongs to (the new state's ``step``).
    near_rows
        Wake vertex rows excluded (re-evaluated on every lattice).
    velocity
        ``(K + S, 3)`` velocity (m/s) at the collocation points then the segment midpoints of
        the lattice of the step's first evaluation.
    factor
        LU factorisation the first evaluation used (its own AIC's, or an earlier step's it
        refined with): the later evaluations solve their own AIC's system with it by
        iterative refinement (:data:`REFINE_TOLERANCE`), the same circulation to round-off
        without a new factorisation.
    """

    step: int
    near_rows: int
    velocity: np.ndarray
    factor: tuple | None = field(default=None, repr=False, compare=False)
    convected: tuple | None = field(default=None, repr=False, compare=False)
    """The step's convected wake ``(wake, wake_gamma, rows)`` of
    :meth:`aeroctrl.aero.uvlm.UVLM.convect_wake` (before the first row is attached to the
    trailing edge): the same in every evaluation."""
    interpolation_error: float | None = None
    """With the far wake interpolated (:mod:`aeroctrl.aero.far_wake_interp`): the
    a-posteriori check's error relative to the far wake's largest speed (``None``: evaluated
    at every target)."""


@nb.njit(cache=True)
def surface_geometry(zeta, corners, c_ptr, c_idx, c_w, m_ptr, m_idx, m_w):
    """Ring normals and areas, ring centres and segment midpoints.

    Parameters
    ----------
    zeta : (Kz, 3) float64, m
        Lattice vertices.
    corners : (K, 4) int64
        Ring corner vertices 1-4 (:meth:`aeroctrl.lattice.Lattice.corners`).
    c_ptr, c_idx, c_w : int32, int32, float64
        CSR arrays of the ``(K, Kz)`` vertex-to-centre operator (weights 1/4).
    m_ptr, m_idx, m_w : int32, int32, float64
        CSR arrays of the ``(S, Kz)`` vertex-to-midpoint operator (weights 1/2).

    Returns
    -------
    normals : (K, 3) float64
        Unit normals ``d1 x d2 / |d1 x d2|`` (``d1 = zeta_3 - zeta_1``, ``d2 = zeta_2 -
        zeta_4``).
    areas : (K,) float64, m^2
        ``|d1 x d2| / 2``.
    targets : (K + S, 3) float64, m
        Ring centres, then segment midpoints.
    """
    k = corners.shape[0]
    ns = m_ptr.shape[0] - 1
    normals = np.empty((k, 3))
    areas = np.empty(k)
    targets = np.empty((k + ns, 3))
    for r in range(k):
        c0, c1, c2, c3 = corners[r, 0], corners[r, 1], corners[r, 2], corners[r, 3]
        ax = zeta[c2, 0] - zeta[c0, 0]
        ay = zeta[c2, 1] - zeta[c0, 1]
        az = zeta[c2, 2] - zeta[c0, 2]
        bx = zeta[c1, 0] - zeta[c3, 0]
        by = zeta[c1, 1] - zeta[c3, 1]
        bz = zeta[c1, 2] - zeta[c3, 2]
        nx = ay * bz - az * by
        ny = az * bx - ax * bz
        nz = ax * by - ay * bx
        norm = np.sqrt(nx * nx + ny * ny + nz * nz)
        normals[r, 0] = nx / norm
        normals[r, 1] = ny / norm
        normals[r, 2] = nz / norm
        areas[r] = 0.5 * norm
        targets[r, 0], targets[r, 1], targets[r, 2] = csr_row(c_ptr, c_idx, c_w, zeta, r)
    for s in range(ns):
        targets[k + s, 0], targets[k + s, 1], targets[k + s, 2] = csr_row(m_ptr, m_idx, m_w,
                                                                           zeta, s)
    return normals, areas, targets


@nb.njit(cache=True)
def boundary_rhs(nu, zeta_dot, c_ptr, c_idx, c_w, u_wake, normals):
    """Relative velocities and the right-hand side of the non-penetration condition (eq 2.3).

    Parameters
    ----------
    nu, zeta_dot : (Kz, 3) float64, m/s
        Atmospheric velocity at the vertices and the vertices' velocities.
    c_ptr, c_idx, c_w
        CSR arrays of the vertex-to-centre operator (:func:`surface_geometry`).
    u_wake : (K + S, 3) float64, m/s
        Wake-induced velocity at the ring centres (first ``K`` rows used).
    normals : (K, 3) float64
        Unit normals.

    Returns
    -------
    rel : (Kz, 3) float64, m/s
        ``nu - zeta_dot``.
    rel_c : (K, 3) float64, m/s
        ``rel`` interpolated to the ring centres.
    rhs : (K,) float64, m/s
        ``-(rel_c + u_wake) . n``.
    """
    nz = nu.shape[0]
    k = normals.shape[0]
    rel = np.empty((nz, 3))
    for v in range(nz):
        for d in range(3):
            rel[v, d] = nu[v, d] - zeta_dot[v, d]
    rel_c = np.empty((k, 3))
    rhs = np.empty(k)
    for r in range(k):
        a, b, c = csr_row(c_ptr, c_idx, c_w, rel, r)
        rel_c[r, 0] = a
        rel_c[r, 1] = b
        rel_c[r, 2] = c
        rhs[r] = -((a + u_wake[r, 0]) * normals[r, 0] + (b + u_wake[r, 1]) * normals[r, 1]
                   + (c + u_wake[r, 2]) * normals[r, 2])
    return rel, rel_c, rhs


@nb.njit(cache=True)
def net_circulation(gamma, rings):
    """Net circulation ``Gamma[rings[s, 0]] - Gamma[rings[s, 1]]`` of each segment (a ring
    index ``-1`` counts as zero).

    Parameters
    ----------
    gamma : (K,) float64, m^2/s
        Ring circulation.
    rings : (S, 2) int64
        Rings with circulation +1 and -1 along each segment.

    Returns
    -------
    (S,) float64, m^2/s
    """
    ns = rings.shape[0]
    out = np.empty(ns)
    for s in range(ns):
        a = gamma[rings[s, 0]] if rings[s, 0] >= 0 else 0.0
        b = gamma[rings[s, 1]] if rings[s, 1] >= 0 else 0.0
        out[s] = a - b
    return out


@nb.njit(cache=True)
def joukowski_loads(zeta, seg_ends, seg_gamma, te_segments, wake_te_gamma, u_surf, u_wake,
                    rel, m_ptr, m_idx, m_w, mt_ptr, mt_idx, mt_w, ct_ptr, ct_idx, ct_w,
                    areas, normals, gamma_dot, density, reference):
    """Joukowski vertex forces (eqs 2.8-2.11) and their resultants.

    Parameters
    ----------
    zeta : (Kz, 3) float64, m
        Lattice vertices.
    seg_ends : (S, 2) int64
        Segment end vertices.
    seg_gamma : (S,) float64, m^2/s
        Net circulation of each segment (:func:`net_circulation`).
    te_segments : (N,) int64
        The trailing-edge segments, which also carry the first wake row's circulation.
    wake_te_gamma : (N,) float64, m^2/s
        That circulation (the first wake row's rings), zero without a wake.
    u_surf : (S, 3) float64, m/s
        The surface's velocity at the segment midpoints.
    u_wake : (K + S, 3) float64, m/s
        The wake's velocity at ring centres and midpoints (the last ``S`` rows used).
    rel : (Kz, 3) float64, m/s
        Atmospheric minus lattice velocity at the vertices.
    m_ptr, m_idx, m_w
        CSR arrays of the ``(S, Kz)`` vertex-to-midpoint operator.
    mt_ptr, mt_idx, mt_w
        CSR arrays of its transpose ``(Kz, S)``.
    ct_ptr, ct_idx, ct_w
        CSR arrays of the transposed vertex-to-centre operator ``(Kz, K)``.
    areas, normals : (K,), (K, 3) float64
        Ring areas (m^2) and unit normals.
    gamma_dot : (K,) float64, m^2/s^2
        Circulation rate.
    density : float
        Air density (kg/m^3).
    reference : (3,) float64, m
        Moment reference point.

    Returns
    -------
    fa : (Kz, 3) float64, N
        Vertex forces.
    force : (3,) float64, N
        Their sum.
    moment : (3,) float64, N m
        Their moment about ``reference``.
    """
    ns = seg_ends.shape[0]
    k = areas.shape[0]
    nz = zeta.shape[0]
    bound = seg_gamma.copy()
    for i in range(te_segments.shape[0]):
        bound[te_segments[i]] += wake_te_gamma[i]
    f_seg = np.empty((ns, 3))
    off = u_wake.shape[0] - ns
    for s in range(ns):
        a, b, c = csr_row(m_ptr, m_idx, m_w, rel, s)
        vx = u_surf[s, 0] + u_wake[off + s, 0] + a
        vy = u_surf[s, 1] + u_wake[off + s, 1] + b
        vz = u_surf[s, 2] + u_wake[off + s, 2] + c
        e0, e1 = seg_ends[s, 0], seg_ends[s, 1]
        lx = zeta[e1, 0] - zeta[e0, 0]
        ly = zeta[e1, 1] - zeta[e0, 1]
        lz = zeta[e1, 2] - zeta[e0, 2]
        g = density * bound[s]
        f_seg[s, 0] = g * (vy * lz - vz * ly)
        f_seg[s, 1] = g * (vz * lx - vx * lz)
        f_seg[s, 2] = g * (vx * ly - vy * lx)
    f_u = np.empty((k, 3))
    for r in range(k):
        g = density * (areas[r] * gamma_dot[r])
        f_u[r, 0] = g * normals[r, 0]
        f_u[r, 1] = g * normals[r, 1]
        f_u[r, 2] = g * normals[r, 2]
    fa = np.empty((nz, 3))
    force = np.zeros(3)
    moment = np.zeros(3)
    for v in range(nz):
        a, b, c = csr_row(mt_ptr, mt_idx, mt_w, f_seg, v)
        p, q, r_ = csr_row(ct_ptr, ct_idx, ct_w, f_u, v)
        fx = a + p
        fy = b + q
        fz = c + r_
        fa[v, 0] = fx
        fa[v, 1] = fy
        fa[v, 2] = fz
        force[0] += fx
        force[1] += fy
        force[2] += fz
        x = zeta[v, 0] - reference[0]
        y = zeta[v, 1] - reference[1]
        z = zeta[v, 2] - reference[2]
        moment[0] += y * fz - z * fy
        moment[1] += z * fx - x * fz
        moment[2] += x * fy - y * fx
    return fa, force, moment


@nb.njit(cache=True)
def gather_segments(vertices, first, second, gamma, rings):
    """Segment ends and net circulations of an index set of wake segments.

    Parameters
    ----------
    vertices : (Kzw, 3) float64, m
        Wake vertices.
    first, second : (S,) int64
        Start and end vertex of each segment of the set.
    gamma : (Kw,) float64, m^2/s
        Wake ring circulation.
    rings : (S, 2) int64
        Rings with circulation +1 and -1 along each segment (``-1``: none).

    Returns
    -------
    seg : (6, S) float64, m
        ``x1, y1, z1, x2, y2, z2`` (rows contiguous).
    seg_gamma : (S,) float64, m^2/s
    """
    ns = first.shape[0]
    seg = np.empty((6, ns))
    for s in range(ns):
        for d in range(3):
            seg[d, s] = vertices[first[s], d]
            seg[3 + d, s] = vertices[second[s], d]
    return seg, net_circulation(gamma, rings)


@nb.njit(cache=True)
def gather_ends(vertices, first, second):
    """The end points of an index set of segments, ``vertices[first]`` and
    ``vertices[second]`` (copies, in one pass).

    Parameters
    ----------
    vertices : (Kzw, 3) float64, m
        Vertices.
    first, second : (S,) int64
        Start and end vertex of each segment.

    Returns
    -------
    p1, p2 : (S, 3) float64, m
    """
    ns = first.shape[0]
    p1 = np.empty((ns, 3))
    p2 = np.empty((ns, 3))
    for s in range(ns):
        for d in range(3):
            p1[s, d] = vertices[first[s], d]
            p2[s, d] = vertices[second[s], d]
    return p1, p2


@nb.njit(cache=True)
def shift_wake(wake, vel, dt, dst, src, wake_gamma, ring_dst, ring_src, first_rings, te_gamma):
    """The wake's convection and circulation shift (eqs 2.4-2.5) in one loop.

    Parameters
    ----------
    wake : (Kzw, 3) float64, m
        Wake vertices at ``t_n``.
    vel : (Kzw, 3) float64, m/s
        Their convection velocity (zero where not moved).
    dt : float
        Time step (s).
    dst, src : (P,) int64
        Vertex pairs: vertex ``dst`` takes ``wake[src] + dt vel[src]``.
    wake_gamma : (Kw,) float64, m^2/s
        Wake ring circulation at ``t_n``.
    ring_dst, ring_src : (R,) int64
        Ring pairs of the circulation shift.
    first_rings : (N,) int64
        The first wake row's rings, which take ``te_gamma``.
    te_gamma : (N,) float64, m^2/s
        The trailing-edge rings' circulation at ``t_n``.

    Returns
    -------
    new_wake : (Kzw, 3) float64, m
    new_gamma : (Kw,) float64, m^2/s
    """
    out = wake.copy()
    for k in range(dst.shape[0]):
        a, b = dst[k], src[k]
        for d in range(3):
            out[a, d] = wake[b, d] + dt * vel[b, d]
    g = np.zeros_like(wake_gamma)
    for k in range(ring_dst.shape[0]):
        g[ring_dst[k]] = wake_gamma[ring_src[k]]
    for k in range(first_rings.shape[0]):
        g[first_rings[k]] = te_gamma[k]
    return out, g


class WakeShift:
    """The index sets of the wake's convection and circulation shift (:func:`shift_wake`), per
    number of formed rows, in the types the kernel is compiled for.

    Parameters
    ----------
    vertex_row
        ``(Kzw,)`` wake vertex row of each wake vertex.
    vertex_shift, ring_shift
        ``(destination, source)`` vertex and ring index pairs (row ``i + 1`` <- row ``i``).
    first_rings
        ``(N,)`` the first wake row's rings.
    """

    def __init__(self, vertex_row: np.ndarray, vertex_shift: tuple, ring_shift: tuple,
                 first_rings: np.ndarray) -> None:
        self.vertex_row = vertex_row
        self.vertex_shift = vertex_shift
        i8 = np.int64
        self.rings = (np.array(ring_shift[0], dtype=i8), np.array(ring_shift[1], dtype=i8),
                      np.array(first_rings, dtype=i8))
        self._sets: dict[int, tuple] = {}

    def _set(self, rows: int) -> tuple:
        if rows not in self._sets:  # the moved vertices and the vertex pairs kept
            dst, src = self.vertex_shift
            keep = self.vertex_row[src] <= rows - 1
            self._sets[rows] = (np.nonzero(self.vertex_row <= rows - 1)[0],
                                np.array(dst[keep], dtype=np.int64),
                                np.array(src[keep], dtype=np.int64))
        return self._sets[rows]

    def moved(self, rows: int) -> np.ndarray:
        """The wake vertices convected when ``rows`` rows are formed after the step.

        Parameters
        ----------
        rows
            Wake rows formed after the step.
        """
        return self._set(rows)[0]

    def __call__(self, wake: np.ndarray, vel: np.ndarray, dt: float, wake_gamma: np.ndarray,
                 te_gamma: np.ndarray, rows: int) -> tuple[np.ndarray, np.ndarray]:
        """:func:`shift_wake` of ``wake`` ``(Kzw, 3)`` (m) with velocities ``vel`` (m/s) over
        ``dt`` (s), ``wake_gamma`` ``(Kw,)`` and ``te_gamma`` ``(N,)`` (m^2/s), ``rows`` formed
        after the step."""
        f8 = np.float64
        _, dst, src = self._set(rows)
        return shift_wake(np.ascontiguousarray(wake, dtype=f8), vel, float(dt), dst, src,
                          np.ascontiguousarray(wake_gamma, dtype=f8), *self.rings,
                          np.ascontiguousarray(te_gamma, dtype=f8))


GUST_SHAPES = ("uniform", "one_minus_cos", "sinusoidal")
"""The :class:`~aeroctrl.aero.gusts.VerticalGust` shapes of :func:`gust_field`, by code."""


@nb.njit(cache=True)
def gust_field(points, speed, t, shapes, fronts, amplitudes, lengths):
    """The free stream along +x plus vertical gusts at many points, in one pass.

    The arithmetic of :meth:`aeroctrl.aero.gusts.VerticalGust.vertical` and
    :class:`~aeroctrl.aero.gusts.Atmosphere` (``xi = front + V t - x``, the phase
    ``2 pi xi / L``, the gusts added to ``w = 0`` in order), so the result equals theirs bit
    for bit; only the points inside a '1 - cos' gust evaluate the cosine.

    Parameters
    ----------
    points
        ``(P, 3)`` points (m), C-contiguous.
    speed
        Free-stream speed ``V`` (m/s), along +x.
    t
        Time (s).
    shapes
        ``(G,)`` int64 codes of :data:`GUST_SHAPES`.
    fronts, amplitudes, lengths
        ``(G,)`` each gust's front at ``t = 0`` (m), amplitude (m/s) and length (m).

    Returns
    -------
    numpy.ndarray
        ``(P, 3)`` velocity (m/s).
    """
    n = points.shape[0]
    v = np.zeros((n, 3))
    for i in range(n):
        v[i, 0] = speed
    for g in range(shapes.size):
        shape, amp, length = shapes[g], amplitudes[g], lengths[g]
        shift = fronts[g] + speed * t
        half = 0.5 * amp
        for i in range(n):
            if shape == 0:
                w = amp
            else:
                xi = shift - points[i, 0]
                w = 0.0
                if shape == 1:
                    if xi >= 0.0 and xi <= length:
                        w = half * (1.0 - np.cos(2.0 * np.pi * xi / length))
                elif xi >= 0.0:
                    w = amp * np.sin(2.0 * np.pi * xi / length)
            v[i, 2] += w
    return v


@nb.njit(cache=True)
def interpolation_direct(targets, interpolated, check, threshold):
    """The targets a far-wake interpolant is not used at
    (:meth:`aeroctrl.aero.far_wake_interp.FarWakeInterpolation.velocity`), bit for bit
    ``off = sqrt(((targets - interpolated)**2).sum(axis=1)) > threshold`` and
    ``np.union1d(check, np.nonzero(off)[0])``.

    Parameters
    ----------
    targets, interpolated : (T, 3) float64, m
        The targets and the interpolant of the lattice's nodes at them.
    check : (C,) int64
        The check targets, sorted, unique, in ``0 .. T - 1``.
    threshold : float, m
        The largest offset ``|targets - interpolated|`` served by the interpolant.

    Returns
    -------
    off : (T,) bool
        Targets off the interpolant by more than ``threshold``.
    direct : (D,) int64
        The check targets and those off, sorted, unique.
    """
    t = targets.shape[0]
    off = np.empty(t, dtype=np.bool_)
    mark = np.zeros(t, dtype=np.bool_)
    for c in range(check.shape[0]):
        mark[check[c]] = True
    count = 0
    for i in range(t):
        ex = targets[i, 0] - interpolated[i, 0]
        ey = targets[i, 1] - interpolated[i, 1]
        ez = targets[i, 2] - interpolated[i, 2]
        off[i] = np.sqrt(ex * ex + ey * ey + ez * ez) > threshold
        if off[i]:
            mark[i] = True
        if mark[i]:
            count += 1
    direct = np.empty(count, dtype=np.int64)
    j = 0
    for i in range(t):
        if mark[i]:
            direct[j] = i
            j += 1
    return off, direct


@nb.njit(cache=True)
def _max_abs(acc, x):
    """``max(acc, |x|)`` with NaN kept once met (numpy's ``max``)."""
    a = abs(x)
    return a if a > acc or a != a else acc


@nb.njit(cache=True)
def interpolation_check(out, u, n_nodes, check, off, direct):
    """The far-wake interpolant's check
    (:meth:`aeroctrl.aero.far_wake_interp.FarWakeInterpolation.velocity`), bit for bit
    ``np.abs(u).max(initial=0.0)`` and, with ``c = check[~off[check]]``,
    ``np.abs(out[c] - u[n_nodes + np.searchsorted(direct, c)]).max(initial=0.0)`` (NaN
    propagated as numpy's ``max`` does).

    Parameters
    ----------
    out : (T, 3) float64, m/s
        The interpolated velocity at the targets.
    u : (P + D, 3) float64, m/s
        The direct velocity at the nodes, then at the ``direct`` targets.
    n_nodes : int
        ``P``.
    check : (C,) int64
        The check targets (sorted; each in ``direct``).
    off : (T,) bool
        Targets off the interpolant (not checked).
    direct : (D,) int64
        The directly evaluated targets, sorted.

    Returns
    -------
    error : float, m/s
        The largest component difference at the checked targets.
    scale : float, m/s
        The largest component of ``u``.
    """
    scale = 0.0
    for i in range(u.shape[0]):
        for d in range(3):
            scale = _max_abs(scale, u[i, d])
    err = 0.0
    for c in range(check.shape[0]):
        r = check[c]
        if not off[r]:
            row = n_nodes + np.searchsorted(direct, r)
            for d in range(3):
                err = _max_abs(err, out[r, d] - u[row, d])
    return err, scale


def refined_solve(factor: tuple, a: np.ndarray, rhs: np.ndarray,
                  iterations: int = REFINE_ITERATIONS) -> np.ndarray | None:
    """``a^-1 rhs`` by iterative refinement with the LU ``factor`` of a nearby matrix, or
    ``None`` when it does not reach :data:`REFINE_TOLERANCE` in ``iterations`` corrections.

    The triangular solves call LAPACK's ``getrs`` directly: the routine
    ``scipy.linalg.lu_solve`` calls, bit for bit, without its per-call checks.

    Parameters
    ----------
    factor
        ``scipy.linalg.lu_factor`` of a ``(K, K)`` matrix close to ``a``.
    a
        ``(K, K)`` the AIC (1/m).
    rhs
        ``(K,)`` right-hand side (m/s).
    iterations
        Corrections allowed (default :data:`REFINE_ITERATIONS`).
    """
    lu, piv = factor
    x = _getrs(lu, piv, rhs)
    for _ in range(iterations):
        dx = _getrs(lu, piv, rhs - a @ x)
        x = x + dx
        if np.abs(dx).max(initial=0.0) <= REFINE_TOLERANCE * np.abs(x).max(initial=0.0):
            return x
    return None


def _getrs(lu: np.ndarray, piv: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``scipy.linalg.lu_solve((lu, piv), b, check_finite=False)`` for float64 ``(K,)``
    ``b``: the same LAPACK call (``dgetrs``)."""
    x, info = _DGETRS(lu, piv, b)
    if info != 0:
        raise ValueError(f"getrs: illegal value in argument {-info}")
    return x


def _csr(op) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The CSR arrays of a scipy matrix as contiguous, writable int32/int32/float64 copies."""
    return (np.array(op.indptr, dtype=np.int32), np.array(op.indices, dtype=np.int32),
            np.array(op.data, dtype=np.float64))


class StepGlue:
    """A lattice topology's index arrays and operators for the kernels of this module.

    Parameters
    ----------
    lattice
        The surface lattice (its topology; the vertices are passed to each call).
    te_segments
        ``(N,)`` the trailing-edge segments (those that coincide with the first wake row's
        leading segments).
    """

    def __init__(self, lattice: Lattice, te_segments: np.ndarray) -> None:
        ops = lattice.operators
        ends, rings = lattice.segments()
        self.corners = np.array(lattice.corners(), dtype=np.int64)
        self.seg_ends = np.array(ends, dtype=np.int64)
        self.seg_rings = np.array(rings, dtype=np.int64)
        self.te_segments = np.array(te_segments, dtype=np.int64)
        self.centre = _csr(ops.centre)
        self.midpoint = _csr(ops.midpoint)
        self.midpoint_t = _csr(ops.midpoint_t)
        self.centre_t = _csr(ops.centre_t)
        self.n_rings = lattice.n_rings

    def geometry(self, zeta: np.ndarray) -> tuple[np.ndarray, ...]:
        """:func:`surface_geometry` of a lattice.

        Parameters
        ----------
        zeta
            ``(Kz, 3)`` vertices (m).

        Returns
        -------
        normals, areas, targets
            ``(K, 3)``, ``(K,)`` (m^2), ``(K + S, 3)`` (m) ring centres then segment
            midpoints.
        """
        return surface_geometry(np.ascontiguousarray(zeta, dtype=np.float64), self.corners,
                                *self.centre, *self.midpoint)

    def rhs(self, nu: np.ndarray, zeta_dot: np.ndarray, u_wake: np.ndarray,
            normals: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:func:`boundary_rhs`.

        Parameters
        ----------
        nu, zeta_dot
            ``(Kz, 3)`` atmospheric velocity at the vertices and their velocities (m/s).
        u_wake
            ``(K + S, 3)`` the wake's velocity at ring centres and midpoints (m/s).
        normals
            ``(K, 3)`` unit normals.

        Returns
        -------
        rel, rel_c, rhs
            ``(Kz, 3)``, ``(K, 3)`` and ``(K,)`` (m/s).
        """
        f8 = np.float64
        return boundary_rhs(np.ascontiguousarray(nu, dtype=f8),
                            np.ascontiguousarray(zeta_dot, dtype=f8), *self.centre,
                            np.ascontiguousarray(u_wake, dtype=f8), normals)

    def net(self, gamma: np.ndarray) -> np.ndarray:
        """:func:`net_circulation`.

        Parameters
        ----------
        gamma
            ``(K,)`` ring circulation (m^2/s).

        Returns
        -------
        numpy.ndarray
            ``(S,)`` (m^2/s).
        """
        return net_circulation(np.ascontiguousarray(gamma, dtype=np.float64), self.seg_rings)

    def loads(self, zeta: np.ndarray, seg_gamma: np.ndarray, wake_te_gamma: np.ndarray,
              u_surf: np.ndarray, u_wake: np.ndarray, rel: np.ndarray, areas: np.ndarray,
              normals: np.ndarray, gamma_dot: np.ndarray, density: float,
              reference: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:func:`joukowski_loads` with this topology's indices and operators.

        Parameters
        ----------
        zeta
            ``(Kz, 3)`` vertices (m).
        seg_gamma
            ``(S,)`` net segment circulation (m^2/s), :meth:`net`.
        wake_te_gamma
            ``(N,)`` circulation of the first wake row's rings (m^2/s), zero without a wake.
        u_surf
            ``(S, 3)`` the surface's velocity at the segment midpoints (m/s).
        u_wake
            ``(K + S, 3)`` the wake's velocity at ring centres and midpoints (m/s).
        rel
            ``(Kz, 3)`` atmospheric minus vertex velocity (m/s).
        areas, normals
            ``(K,)`` ring areas (m^2) and ``(K, 3)`` unit normals.
        gamma_dot
            ``(K,)`` circulation rate (m^2/s^2).
        density
            Air density (kg/m^3).
        reference
            ``(3,)`` moment reference point (m).

        Returns
        -------
        fa, force, moment
            ``(Kz, 3)`` vertex forces (N), their resultant ``(3,)`` (N) and moment ``(3,)``
            (N m).
        """
        f8 = np.float64
        return joukowski_loads(
            np.ascontiguousarray(zeta, dtype=f8), self.seg_ends, seg_gamma, self.te_segments,
            np.ascontiguousarray(wake_te_gamma, dtype=f8),
            np.ascontiguousarray(u_surf, dtype=f8), np.ascontiguousarray(u_wake, dtype=f8),
            rel, *self.midpoint, *self.midpoint_t, *self.centre_t, areas, normals,
            np.ascontiguousarray(gamma_dot, dtype=f8), float(density),
            np.ascontiguousarray(reference, dtype=f8))


def warm_up() -> None:
    """Compile (or load from the on-disk cache) the kernels with plain arrays of the types
    :class:`StepGlue` passes (one ring, its four segments)."""
    zeta = np.array([[0.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0]])
    corners = np.array([[0, 1, 3, 2]], dtype=np.int64)
    ends = np.array([[0, 1], [2, 3], [0, 2], [1, 3]], dtype=np.int64)
    rings = np.array([[0, -1], [-1, 0], [-1, 0], [0, -1]], dtype=np.int64)
    i32 = np.int32
    c = (np.array([0, 4], dtype=i32), np.array([0, 1, 2, 3], dtype=i32), np.full(4, 0.25))
    m = (np.arange(0, 9, 2, dtype=i32), ends.ravel().astype(i32), np.full(8, 0.5))
    mt = (np.array([0, 2, 4, 6, 8], dtype=i32), np.array([0, 2, 0, 3, 1, 2, 1, 3], dtype=i32),
          np.full(8, 0.5))
    ct = (np.arange(5, dtype=i32), np.zeros(4, dtype=i32), np.full(4, 0.25))
    normals, areas, targets = surface_geometry(zeta, corners, *c, *m)
    rel, _, _ = boundary_rhs(zeta, zeta, *c, targets, normals)
    g = net_circulation(np.ones(1), rings)
    gather_segments(zeta, ends[:, 0].copy(), ends[:, 1].copy(), np.ones(1), rings)
    gather_ends(zeta, ends[:, 0].copy(), ends[:, 1].copy())
    pair = np.zeros(1, dtype=np.int64)
    shift_wake(zeta, zeta, 1.0, pair, pair, np.ones(1), pair, pair, pair, np.ones(1))
    joukowski_loads(zeta, ends, g, np.zeros(1, dtype=np.int64), np.zeros(1), targets[1:],
                    targets, rel, *m, *mt, *ct, areas, normals, np.ones(1), 1.0, np.zeros(3))
    gust_field(zeta, 1.0, 0.0, np.ones(1, dtype=np.int64), np.zeros(1), np.ones(1),
               np.ones(1))
    off, direct = interpolation_direct(targets, targets, np.zeros(1, dtype=np.int64), 1.0)
    interpolation_check(targets, targets, 0, direct, off, direct)
