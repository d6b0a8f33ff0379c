"""The far wake's velocity on a lattice by interpolation in the lattice's own coordinates.

The wake beyond its first rows (:meth:`aeroctrl.aero.uvlm.UVLM.step_frozen_far_wake`) is at
least a distance ``d`` (its nearest segment's distance from the lattice, about a chord at the
Goland GLA case's 8 near rows) from every target, so its velocity is an analytic function of
position over the lattice with no singularity nearer than ``d``.  Instead of the ``K + S``
targets (ring centres and segment midpoints) it is evaluated at a tensor-product grid of
nodes in each surface's parametric coordinates ``(xi, eta)`` (``xi`` from ``0`` at the leading
edge to ``M`` at the trailing edge, ``eta`` from ``0`` to ``N`` across the span, each
proportional to the reference lattice's mean arc length along its columns and rows, so that
the map is affine on a flat wing whatever its panel spacing), placed on the lattice by its own
bilinear map (a vertex of row ``i`` and column ``j`` is at ``(xi_i, eta_j)``, a ring centre and
a segment midpoint at the mean of their corners' or ends' parameters), and interpolated to the
targets:

* chordwise: one Chebyshev-Lobatto interpolant of ``p`` nodes over ``[0, M]`` (nodes at the
  leading and trailing edges);
* spanwise: ``B`` equal blocks of ``[0, N]``, each with ``q`` Chebyshev-Lobatto nodes (the
  blocks share their end nodes; the root and tip columns are nodes), a piecewise polynomial
  that is continuous across blocks.

A-priori choice of ``p``, ``B`` and ``q`` from the tolerance (Trefethen, *Approximation
Theory and Approximation Practice*, thm 8.2: the degree ``n`` interpolant in Chebyshev points of
a function analytic and bounded by ``F`` in the Bernstein ellipse ``E_rho`` errs by at most
``4 F rho^-n / (rho - 1)``): for an interval of half-length ``h`` (m) whose nearest singularity
lies ``d`` beyond its end along it, ``rho = a + sqrt(a^2 - 1)`` with ``a = 1 + d / h``
(chordwise: the far wake is behind the trailing edge); for one whose singularities lie ``d``
off its side, ``rho = (d + sqrt(d^2 + h^2)) / h`` (spanwise: the far wake is a chord behind
the whole span).  The smallest node counts with ``4 rho^-n / (rho - 1) <= tolerance / 2`` in
each direction are taken (the spanwise block count minimising the nodes), with ``F`` read as
the far-wake speed's scale -- which it is not near the singularity, so the constant is not a
bound: the **a-posteriori check** is.  Every evaluation also evaluates the far wake directly at
the check targets -- those on the trailing edge and on the root and tip edges, nearest to the
far wake and at the interpolants' ends -- and compares: the interpolated velocity is accepted
when ``max |u_interp - u| <= tolerance max |u|`` there (``u`` the far wake's velocity at the
nodes and check targets), otherwise the far wake is evaluated at every target (counted in
:attr:`FarWakeInterpolation.fallbacks`).

Kinks: the lattice's bilinear map has a kink where a deflected flap's hinge line and side
edges are (and, far smaller, wherever the deformed lattice bends), which the polynomial
interpolant of the node positions does not follow.  The interpolated velocity is that at the
interpolant's position ``P(xi_t, eta_t)``, so a target ``x_t`` off it by ``e_t = |x_t - P|`` gets
an extra error of about ``|grad u| e_t``, with ``|grad u| ~ 3 max |u| / d`` (the gradient bound
of a field whose sources are ``d`` away): targets with ``e_t > tolerance d / 6`` are evaluated
directly (with the check targets, in the same kernel call), which keeps that part below half the
tolerance.  The kink also perturbs the interpolant elsewhere (its nodes sample the kinked
surface); the check measures that on the edges, the trailing edge being where a flap moves
most.  (An interpolated gradient cannot correct for the offset: the far wake alone -- rows
beyond the split, open vortex lines -- is not irrotational, so its normal derivative does not
follow from the tangential ones.)  With the GLA case's flap at 0.02-0.05 rad, 50-105 of the
508 targets are evaluated so (tolerance ``1e-3``); when nodes and direct targets together
would be no fewer than the targets, every target is evaluated directly.

Measured on the Goland GLA case (M = 8, N = 20, 8 near rows, ``d = 1.835`` m, the wake of 120
steps into the design gust with a 0.03 rad flap; tests/aero/test_far_wake_interp.py checks the
coarse size): tolerance ``1e-3`` -> 6 x 18 nodes + 36 check targets instead of 508, error over
every target ``9.5e-5`` (flap at 0), ``3.1e-4`` (0.02 rad), ``3.7e-4`` (0.05 rad) of the far
wake's largest speed; ``1e-2`` -> 4 x 14 nodes, ``3.2e-3``.

The nodes' bilinear map is a sparse matrix applied by the lattice's CSR kernel
(:func:`~aeroctrl.aero.kernels.csr_apply`), the interpolation a dense ``(K + S, P)`` matrix
product: no kernel of its own.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ..lattice import Lattice
from .kernels import csr_apply


def check_interpolation_tolerance(value: object, key: str) -> None:
    """Refuse a far-wake interpolation tolerance outside ``(0, 0.1]`` (``None``: off).

    Parameters
    ----------
    value
        The tolerance (relative to the far wake's largest speed on the lattice).
    key
        The setting's name for the message.
    """
    if value is None:
        return
    if isinstance(value, bool) or not isinstance(value, int | float) or not 0 < value <= 0.1:
        raise ValueError(f"{key} = {value!r}: allowed values are None (direct evaluation) or "
                         "a relative tolerance 0 < tolerance <= 0.1")


def lobatto(n: int, a: float, b: float) -> np.ndarray:
    """``n >= 2`` Chebyshev-Lobatto points on ``[a, b]``, ascending.

    Parameters
    ----------
    n
        Number of points.
    a, b
        Interval ends.
    """
    k = np.arange(n)
    return 0.5 * (a + b) - 0.5 * (b - a) * np.cos(np.pi * k / (n - 1))


def lagrange_weights(nodes: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Lagrange basis ``(len(x), len(nodes))`` of the interpolant in ``nodes`` at ``x``
    (barycentric form; exact ``1`` at a node).

    Parameters
    ----------
    nodes
        ``(n,)`` distinct points.
    x
        ``(T,)`` evaluation points.
    """
    nodes = np.asarray(nodes, float)
    x = np.asarray(x, float)
    w = np.array([1.0 / np.prod(nodes[i] - np.delete(nodes, i)) for i in range(nodes.size)])
    diff = x[:, None] - nodes[None, :]
    hit = np.isclose(diff, 0.0, rtol=0.0, atol=1e-12)
    with np.errstate(divide="ignore", invalid="ignore"):
        terms = w[None, :] / diff
        out = terms / terms.sum(axis=1, keepdims=True)
    rows = hit.any(axis=1)
    out[rows] = hit[rows].astype(float)
    return out


def nodes_for(tolerance: float, rho: float) -> int:
    """Smallest Lobatto point count ``n + 1`` (degree ``n >= 2``) with ``4 rho^-n / (rho - 1)
    <= tolerance / 2`` (module docstring).

    Parameters
    ----------
    tolerance
        Relative tolerance of the interpolation.
    rho
        Bernstein ellipse parameter ``> 1``.
    """
    n = math.log(8.0 / (tolerance * (rho - 1.0))) / math.log(rho)
    return max(3, math.ceil(n) + 1)


def rho_end(h: float, d: float) -> float:
    """Bernstein parameter of an interval of half-length ``h`` with a singularity ``d`` beyond
    its end along it (m)."""
    a = 1.0 + d / h
    return a + math.sqrt(a * a - 1.0)


def rho_side(h: float, d: float) -> float:
    """Bernstein parameter of an interval of half-length ``h`` with singularities ``d`` off
    its side (m)."""
    return (d + math.sqrt(d * d + h * h)) / h


@dataclass(frozen=True)
class SurfacePlan:
    """Node layout of one surface (module docstring).

    Attributes
    ----------
    chordwise
        ``p`` Lobatto points over ``[0, M]``.
    blocks, per_block
        ``B`` spanwise blocks of ``q`` Lobatto points each.
    """

    chordwise: int
    blocks: int
    per_block: int

    @property
    def spanwise(self) -> int:
        """Spanwise node count ``B (q - 1) + 1``."""
        return self.blocks * (self.per_block - 1) + 1


class FarWakeInterpolation:
    """The interpolation of a far wake's velocity to a lattice's ring centres and segment
    midpoints (module docstring).

    Parameters
    ----------
    lattice
        The lattice (its topology; the reference vertices size the a-priori node counts).
    tolerance
        Relative tolerance of the interpolated velocity against the far wake's largest speed.
    distance
        ``d`` (m): the far wake's nearest distance from the lattice.
    """

    def __init__(self, lattice: Lattice, tolerance: float, distance: float) -> None:
        check_interpolation_tolerance(tolerance, "far-wake interpolation tolerance")
        if not distance > 0:
            raise ValueError(f"far-wake interpolation: distance = {distance!r}: must be "
                             "positive (m)")
        self.tolerance = float(tolerance)
        self.distance = float(distance)
        self.fallbacks = 0
        self.evaluations = 0
        self.last_error = 0.0
        self.last_direct = 0
        zeta = lattice.vertices
        kz = lattice.n_vertices
        param = np.zeros((kz, 3))  # xi, eta, surface number
        plans, node_rows, node_cols, node_w, weights, checks, rows_xy = ([], [], [], [], [], [],
                                                                          [])
        offset = 0
        for si, s in enumerate(lattice.surfaces):
            grid = zeta[s.vertex_offset:s.vertex_offset + s.vertices].reshape(s.m + 1, s.n + 1,
                                                                               3)
            # the rows' and columns' parameters: proportional to the reference lattice's mean
            # arc length along its columns and rows (affine in position on a flat wing)
            xi = _arc(np.linalg.norm(np.diff(grid, axis=0), axis=2).mean(axis=1), s.m)
            eta = _arc(np.linalg.norm(np.diff(grid, axis=1), axis=2).mean(axis=0), s.n)
            rows_xy.append((xi, eta))
            i, j = np.meshgrid(np.arange(s.m + 1), np.arange(s.n + 1), indexing="ij")
            v = s.vertex(i, j).ravel()
            param[v, 0], param[v, 1], param[v, 2] = xi[i.ravel()], eta[j.ravel()], si
            chord = float(np.linalg.norm(grid[-1] - grid[0], axis=1).max())
            span = float(np.linalg.norm(np.diff(grid[0], axis=0), axis=1).sum())
            plans.append(_plan(self.tolerance, self.distance, chord, span, s.n))
        self.plans = tuple(plans)
        ops = lattice.operators
        tp = np.concatenate([ops.centre @ param, ops.midpoint @ param])  # targets' (xi, eta)
        n_targets = tp.shape[0]
        for si, (s, plan, (xi, eta)) in enumerate(zip(lattice.surfaces, plans, rows_xy,
                                                       strict=True)):
            xs = lobatto(plan.chordwise, 0.0, float(s.m))
            edges = np.linspace(0.0, float(s.n), plan.blocks + 1)
            ys = np.concatenate([lobatto(plan.per_block, edges[b], edges[b + 1])[:-1]
                                 for b in range(plan.blocks)] + [[float(s.n)]])
            nx, ny = xs.size, ys.size
            # nodes on the lattice: bilinear in the cell containing (xi, eta)
            gx, gy = np.meshgrid(xs, ys, indexing="ij")
            gx, gy = gx.ravel(), gy.ravel()
            i0 = np.clip(np.searchsorted(xi, gx, side="right") - 1, 0, s.m - 1)
            j0 = np.clip(np.searchsorted(eta, gy, side="right") - 1, 0, s.n - 1)
            fx = (gx - xi[i0]) / (xi[i0 + 1] - xi[i0])
            fy = (gy - eta[j0]) / (eta[j0 + 1] - eta[j0])
            rows = offset + np.arange(gx.size)
            for di, dj, w in ((0, 0, (1 - fx) * (1 - fy)), (1, 0, fx * (1 - fy)),
                              (0, 1, (1 - fx) * fy), (1, 1, fx * fy)):
                node_rows.append(rows)
                node_cols.append(s.vertex(i0 + di, j0 + dj))
                node_w.append(w)
            # targets of this surface: chordwise weights times the spanwise block's weights
            t = np.nonzero(np.isclose(tp[:, 2], si))[0]
            lx = lagrange_weights(xs, tp[t, 0])  # (T, nx)
            blk = np.minimum((tp[t, 1] / (s.n / plan.blocks)).astype(int), plan.blocks - 1)
            q = plan.per_block
            ly = np.zeros((t.size, ny))
            for b in range(plan.blocks):
                sel = blk == b
                cols = b * (q - 1) + np.arange(q)
                ly[np.ix_(sel, cols)] = lagrange_weights(ys[cols], tp[t[sel], 1])
            weights.append((np.repeat(t, nx * ny), np.tile(offset + np.arange(nx * ny), t.size),
                            (lx[:, :, None] * ly[:, None, :]).ravel()))
            # check targets: the last ring row (nearest to the far wake) and the trailing,
            # root and tip edges
            on_edge = ((tp[t, 0] > xi[s.m - 1]) | np.isclose(tp[t, 1], 0.0)
                       | np.isclose(tp[t, 1], s.n))
            checks.append(t[on_edge])
            offset += nx * ny
        self.n_nodes = offset
        self.n_targets = n_targets
        node_op = sp.csr_matrix((np.concatenate(node_w), (np.concatenate(node_rows),
                                                          np.concatenate(node_cols))),
                                shape=(offset, kz))
        rows, cols, vals = (np.concatenate(c) for c in zip(*weights, strict=True))
        self.check = np.sort(np.concatenate(checks)).astype(np.int64)
        self._node_op = _csr(node_op)
        # dense: the (T, P) weights of a surface are all non-zero, and a BLAS product of a
        # few hundred rows beats the CSR loop
        self._weights = sp.csr_matrix((vals, (rows, cols)), shape=(n_targets, offset)).toarray()

    @property
    def points(self) -> int:
        """Points evaluated per call: nodes plus check targets."""
        return self.n_nodes + self.check.size

    def nodes(self, zeta: np.ndarray) -> np.ndarray:
        """``(P, 3)`` node positions (m) on the lattice ``zeta`` ``(Kz, 3)`` (m)."""
        return csr_apply(*self._node_op, np.ascontiguousarray(zeta, dtype=np.float64))

    def interpolate(self, u_nodes: np.ndarray) -> np.ndarray:
        """``(K + S, 3)`` velocities at the targets from ``(P, 3)`` node velocities (m/s)."""
        return self._weights @ np.asarray(u_nodes, dtype=np.float64)

    def velocity(self, zeta: np.ndarray, targets: np.ndarray,
                 evaluate: Callable[[np.ndarray], np.ndarray]) -> tuple[np.ndarray, float]:
        """The far wake's velocity at the targets, interpolated and checked.

        Parameters
        ----------
        zeta
            ``(Kz, 3)`` lattice vertices (m).
        targets
            ``(K + S, 3)`` ring centres then segment midpoints of that lattice (m).
        evaluate
            ``points (P, 3) -> (P, 3)``: the far wake's velocity (m/s) evaluated directly.

        Returns
        -------
        velocity
            ``(K + S, 3)`` (m/s): interpolated, or direct where the check failed.
        error
            The check's ``max |u_interp - u| / max |u|`` (``0`` without far-wake velocity).
        """
        nodes = self.nodes(zeta)
        # the targets the interpolant cannot follow: the lattice's bilinear map departs from
        # the interpolant of its own nodes by more than tolerance d / 6 there (module
        # docstring): evaluated directly
        e = np.ascontiguousarray(targets, dtype=np.float64) - self.interpolate(nodes)
        off = np.sqrt((e * e).sum(axis=1)) > self.tolerance * self.distance / 6.0
        direct = np.union1d(self.check, np.nonzero(off)[0])
        nn = self.n_nodes
        if nn + direct.size >= targets.shape[0]:  # no fewer points than the targets
            self.evaluations += 1
            self.last_error = 0.0
            self.last_direct = targets.shape[0]
            return evaluate(targets), 0.0
        u = evaluate(np.concatenate([nodes, targets[direct]]))
        out = self.interpolate(u[:nn])
        scale = float(np.abs(u).max(initial=0.0))
        check = self.check[~off[self.check]]  # the edge targets the interpolant would serve
        err = float(np.abs(out[check] - u[nn + np.searchsorted(direct, check)]
                           ).max(initial=0.0))
        err = err / scale if scale > 0 else 0.0
        self.evaluations += 1
        self.last_error = err
        self.last_direct = direct.size
        if err > self.tolerance:
            self.fallbacks += 1
            return evaluate(targets), err
        out[direct] = u[nn:]  # the direct values where they were computed
        return out, err


class FarWakePlans:
    """The far-wake interpolations of one lattice, planned once per tolerance and first
    interpolated row (the FSI sub-iterations' far wake,
    :meth:`aeroctrl.aero.uvlm.UVLM.step_frozen_far_wake`).

    Parameters
    ----------
    lattice
        The lattice.
    """

    def __init__(self, lattice: Lattice) -> None:
        self.lattice = lattice
        self.plans: dict[tuple[float, int], FarWakeInterpolation] = {}

    def values(self):
        """The :class:`FarWakeInterpolation` planned so far."""
        return self.plans.values()

    def velocity(self, zeta: np.ndarray, targets: np.ndarray, rows: int, near_rows: int,
                 interpolation: tuple[float, int] | None,
                 segments: Callable[[int, int], tuple[np.ndarray, ...]],
                 evaluate: Callable[[int, int, np.ndarray], np.ndarray]
                 ) -> tuple[np.ndarray, float | None]:
        """The velocity of the wake rows ``near_rows + 1 .. rows`` at the targets.

        Parameters
        ----------
        zeta, targets
            ``(Kz, 3)`` lattice vertices and ``(K + S, 3)`` its targets (m).
        rows, near_rows
            The formed wake rows and those excluded.
        interpolation
            ``(tolerance, beyond)``: the rows beyond ``max(near_rows, beyond)`` interpolated
            (:class:`FarWakeInterpolation`, planned at the first call with their distance from
            the targets), those between at every target; ``None``: every row at every target.
        segments
            ``(first, last) -> (p1, p2, gamma)``: ``(S, 3)`` ends (m) and ``(S,)`` circulations
            (m^2/s) of the segments of rows ``first..last``.
        evaluate
            ``(first, last, points (P, 3)) -> (P, 3)``: their velocity (m/s).

        Returns
        -------
        velocity, error
            ``(K + S, 3)`` (m/s) and the check's relative error (``None`` if not
            interpolated).
        """
        split = max(near_rows, interpolation[1]) if interpolation else rows
        if split >= rows:
            return evaluate(near_rows + 1, rows, targets), None
        key = (float(interpolation[0]), split)
        if key not in self.plans:
            p1, p2, _ = segments(split + 1, rows)
            self.plans[key] = FarWakeInterpolation(self.lattice, interpolation[0],
                                                   wake_distance(targets, p1, p2))
        u, err = self.plans[key].velocity(zeta, targets,
                                          lambda p: evaluate(split + 1, rows, p))
        if split > near_rows:  # the rows between: every target
            u = u + evaluate(near_rows + 1, split, targets)
        return u, err


def wake_distance(targets: np.ndarray, p1: np.ndarray, p2: np.ndarray) -> float:
    """The smallest distance (m) between ``targets`` ``(T, 3)`` and the ends and midpoints of
    the segments ``p1 -> p2`` ``(S, 3)`` (m): the far wake's ``d`` (within half a segment's
    length of the distance to the segments themselves)."""
    pts = np.concatenate([p1, p2, 0.5 * (p1 + p2)])
    return min(float(np.sqrt(((targets - p) ** 2).sum(axis=1)).min()) for p in pts)


def _plan(tolerance: float, distance: float, chord: float, span: float, n: int
          ) -> SurfacePlan:
    """Node counts of one surface of ``chord`` and ``span`` (m) with ``n`` spanwise panels
    (module docstring)."""
    p = nodes_for(tolerance, rho_end(0.5 * chord, distance))
    best = None
    for b in range(1, n + 1):
        q = nodes_for(tolerance, rho_side(0.5 * span / b, distance))
        total = b * (q - 1) + 1
        if best is None or total < best[0]:
            best = (total, b, q)
    assert best is not None
    return SurfacePlan(p, best[1], best[2])


def _arc(lengths: np.ndarray, n: int) -> np.ndarray:
    """``(n + 1,)`` parameters ``0..n`` proportional to the cumulative ``lengths`` ``(n,)``."""
    c = np.concatenate([[0.0], np.cumsum(lengths)])
    out = n * c / c[-1]
    out[-1] = float(n)
    return out


def _csr(m: sp.csr_matrix) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    m = m.tocsr()
    m.sort_indices()
    return (np.array(m.indptr, dtype=np.int32), np.array(m.indices, dtype=np.int32),
            np.array(m.data, dtype=np.float64))
