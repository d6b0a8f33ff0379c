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
* spanwise: blocks of ``q`` Chebyshev-Lobatto nodes each (the blocks share their end nodes;
  the root and tip columns are nodes), a piecewise polynomial that is continuous across
  blocks.  The span is first cut at the reference lattice's **kinks** -- the columns where a
  chordwise row of vertices turns by more than :data:`KINK_ANGLE` (a mirrored wing's root
  chevron, a break of sweep, dihedral, taper or twist) -- and each piece is split into equal
  blocks, so that no block spans a kink (a polynomial in ``eta`` cannot follow one: on the
  swept flying wing a block across the root chevron left 928 of its 1008 targets off the
  interpolant).

A-priori choice of ``p`` and ``q`` from the tolerance (Trefethen, *Approximation Theory and
Approximation Practice*, thm 8.2: the degree ``n`` interpolant in Chebyshev points of a
function analytic and bounded by ``F`` in the Bernstein ellipse ``E_rho`` errs by at most
``4 F rho^-n / (rho - 1)``): for an interval of half-length ``h`` (m) whose nearest
singularity lies ``d`` beyond its end along it, ``rho = a + sqrt(a^2 - 1)`` with ``a = 1 + d /
h`` (chordwise: the far wake is behind the trailing edge); for one whose singularities lie
``d`` off its side, ``rho = (d + sqrt(d^2 + h^2)) / h`` (spanwise: the far wake is a chord
behind the whole span).  The smallest node counts with ``4 rho^-n / (rho - 1) <= tolerance /
2`` in each direction are taken (the spanwise block counts minimising the nodes), with ``F``
read as the far wake's speed scale -- which it is not near the singularity, so this is a
choice of node counts, **not a bound** on the error.

The **a-posteriori check** decides.  Every evaluation also evaluates the far wake directly at
the check targets and compares; the interpolation is accepted when ``max |u_interp - u| <=
CHECK_MARGIN tolerance max |u|`` there (``u`` the far wake's velocity at the nodes and check
targets, :data:`CHECK_MARGIN` = 1/2), otherwise the far wake is evaluated at every target
(counted in :attr:`FarWakeCounts.fallbacks`).  The check targets are where the error peaks: the
error of a tensor-product Lobatto interpolant is the chordwise interpolant's error plus the
spanwise one's, each largest midway between consecutive nodes (the nodal polynomial ``prod (x
- x_k)`` peaks there, and vanishes at the nodes), so they are the targets nearest to the
centres of the cells of the node grid (consecutive chordwise nodes times consecutive spanwise
nodes of a block), one per cell.  An earlier check on the
trailing, root and tip edges only reported half the true error on the Goland lattice (the
largest errors were at ``x/c`` 0.5-0.8) and accepted a velocity 1.23 times over the tolerance.
The targets are discrete, so the nearest one misses a cell's centre by up to half a panel and
the check is still a sample, not a maximum: the margin ``1/2`` covers that -- measured over a
sweep of singular fields (spanwise and streamwise vortex lines 0.15-0.9 chord above the
lattice at its leading edge, mid-chord, trailing edge and behind it, vortex sheets 0.9-1.5 m
behind, flap 0-0.2 rad; tests/aero/test_far_wake_interp.py), the largest error over every
target of an accepted interpolation was at most 1.20 times the check's on the Goland 8 x 20
lattice (1.18 for the lines, 1.20 for the sheets with a deflected flap), so an accepted
velocity was within 0.6 of the tolerance there.

Kinks of the deformed lattice: its bilinear map has a kink where a deflected flap's hinge line
and side edges are (and, far smaller, wherever the deformed lattice bends), which the
polynomial interpolant of the node positions does not follow.  The interpolated velocity is
that at the interpolant's position ``P(xi_t, eta_t)``, so a target ``x_t`` off it by ``e_t =
|x_t - P|`` gets an extra error of about ``|grad u| e_t``, with ``|grad u| ~ 3 max |u| / d``
(the gradient bound of a field whose sources are ``d`` away): targets with ``e_t > tolerance d
/ 6`` are evaluated directly (with the check targets, in the same kernel call), which keeps
that part below half the tolerance.  The kink also perturbs the interpolant elsewhere (its
nodes sample the kinked surface), which the check measures.  (An interpolated gradient cannot
correct for the offset: the far wake alone -- rows beyond the split, open vortex lines -- is
not irrotational, so its normal derivative does not follow from the tangential ones.)  When
nodes and direct targets together would be no fewer than the targets, every target is
evaluated directly (counted apart, :attr:`FarWakeCounts.all_direct`).

:class:`FarWakePlans` keeps one interpolation per tolerance and first interpolated row,
re-measures at every call the far wake's distance from the targets' bounding box (one pass
over the far segments' ends; a lower bound of ``d``) and plans again, with ``d`` itself (a k-d
tree of the targets), when that has shrunk by more than :data:`REPLAN_SHRINK`
(after a reset, or when a free wake or a manoeuvre brings the far rows closer); after
:data:`MAX_FAILED_CHECKS` consecutive failed checks it stops trying (evaluating every target
without the nodes and checks, :attr:`FarWakeCounts.skipped`) until the next re-plan.

Measured on the Goland GLA case (M = 8, N = 20, 8 near rows, ``d = 1.835`` m, the wake of 120
steps into the design gust with a 0.03 rad flap): tolerance ``1e-3`` -> 6 x 18 nodes (one
spanwise block) and 85 check targets -- the targets nearest the centres of the node grid's
5 x 17 cells -- instead of the 508 targets (the earlier edge-only check: 75);
error over every target ``9.5e-5`` (flap at 0), ``3.1e-4`` (0.02 rad), ``3.7e-4`` (0.05 rad)
of the far wake's largest speed (measured with the earlier edge-only check set; the nodes, so
the interpolant, are the same, and the check targets now get their direct values).  The
coarse plant-test lattice (M = 6, N = 8): 5 x 14 nodes and 48 check targets of 158.  The
swept flying wing (M = 8, N = 2 x 20, ``d = 1.72`` m): 5 x 27 nodes in two blocks (edges at
the tips and the root chevron) and 100 check targets of 1008, no target off the interpolant.

The nodes' bilinear map is a sparse matrix applied by the lattice's CSR kernel
(:func:`~aeroctrl.aero.kernels.csr_apply`), the interpolation a dense ``(K + S, P)`` matrix
product; the direct targets and the check are compiled passes
(:func:`~aeroctrl.aero.step_kernels.interpolation_direct`,
:func:`~aeroctrl.aero.step_kernels.interpolation_check`).
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np
import scipy.sparse as sp
from scipy.spatial import cKDTree

from ..lattice import Lattice
from .kernels import box_point_distance, csr_apply
from .step_kernels import interpolation_check, interpolation_direct

CHECK_MARGIN = 0.5
"""The check accepts an interpolation when its error at the check targets is at most this
fraction of the tolerance (module docstring: the largest error over every target was measured
at most 1.20 times the check's)."""

KINK_ANGLE = math.radians(1.0)
"""A column of the reference lattice is a kink when a chordwise row of vertices turns there by
more than this (rad): spanwise blocks end at kinks."""

REPLAN_SHRINK = 0.2
""":class:`FarWakePlans` plans again when the far wake's distance has shrunk by more than this
fraction of the planned one."""

MAX_FAILED_CHECKS = 3
"""Consecutive failed checks after which :class:`FarWakePlans` stops trying until the next
re-plan."""

SPANWISE_COARSENING = 2.0 / 3.0
"""A coarser level of :class:`FarWakeInterpolation` has this fraction of the a-priori spanwise
degree per block, per level (rounded up; at least degree 2, i.e. 3 points per block, as
:func:`coarser` keeps): on the Goland GLA lattice 6 x 18 nodes (level 0), 6 x 13 (level 1),
6 x 9 (level 2), 6 x 7 (level 3), 6 x 5 (level 4)."""

MAX_COARSENING = 4
"""The coarsest level :class:`FarWakePlans` may start from."""


def check_interpolation_tolerance(value: object, key: str) -> None:
    """Refuse a far-wake interpolation tolerance outside ``(0, 0.1]`` (``None``: off).

    Parameters
    ----------
    value
        The tolerance (relative to the far wake's largest speed on the lattice): any finite
        real number (Python or NumPy), not a bool.
    key
        The setting's name for the message.
    """
    if value is None:
        return
    if (isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Real)
            or not math.isfinite(float(value)) or not 0 < float(value) <= 0.1):
        raise ValueError(f"{key} = {value!r}: allowed values are None (direct evaluation) or "
                         "a relative tolerance 0 < tolerance <= 0.1")

def check_coarsening(value: object, key: str) -> None:
    """Refuse a coarsening level that is not an integer ``0 .. MAX_COARSENING``.

    Parameters
    ----------
    value
        Spanwise coarsening levels below the a-priori node count tried first.
    key
        The setting's name for the message.
    """
    if (isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Integral)
            or not 0 <= int(value) <= MAX_COARSENING):
        raise ValueError(f"{key} = {value!r}: allowed values are integers 0 .. "
                         f"{MAX_COARSENING} (0: the a-priori node count only)")


def coarser(plan: SurfacePlan, level: int) -> SurfacePlan:
    """``plan`` with its spanwise degree per block reduced ``level`` times by
    :data:`SPANWISE_COARSENING` (rounded up; at least 3 points per block), the chordwise count
    and the block edges kept.

    Parameters
    ----------
    plan
        The a-priori plan.
    level
        ``0`` (the plan itself) or more.
    """
    q = max(3, 1 + math.ceil((plan.per_block - 1) * SPANWISE_COARSENING ** level - 1e-9))
    return replace(plan, per_block=min(q, plan.per_block))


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
    """Bernstein parameter of an interval with a singularity beyond its end along it.

    Parameters
    ----------
    h
        The interval's half-length (m).
    d
        The singularity's distance beyond the interval's end (m).
    """
    a = 1.0 + d / h
    return a + math.sqrt(a * a - 1.0)


def rho_side(h: float, d: float) -> float:
    """Bernstein parameter of an interval with singularities off its side.

    Parameters
    ----------
    h
        The interval's half-length (m).
    d
        The singularities' distance from the interval (m).
    """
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
    edges
        ``B + 1`` block edges in ``eta`` (``0 .. N``; the reference lattice's kinks among
        them).
    """

    chordwise: int
    blocks: int
    per_block: int
    edges: tuple[float, ...] = ()

    @property
    def spanwise(self) -> int:
        """Spanwise node count ``B (q - 1) + 1``."""
        return self.blocks * (self.per_block - 1) + 1


@dataclass
class FarWakeCounts:
    """What the far-wake interpolation of one tolerance and split did, call by call.

    Attributes
    ----------
    evaluations
        Calls that evaluated nodes and check targets (the interpolation tried).
    interpolated
        Of those, accepted by the check.
    fallbacks
        Of those, rejected by the check at the a-priori node count: every target then
        evaluated as well.
    escalations
        Of those, rejected by the check at a coarser level (:class:`FarWakePlans`'
        ``coarsening``): tried again, in the same call, at the next finer level.
    all_direct
        Calls where nodes and direct targets would be no fewer than the targets: every target
        evaluated, no interpolation tried.
    skipped
        Calls after :data:`MAX_FAILED_CHECKS` consecutive failed checks: every target
        evaluated, no interpolation tried.
    replans
        Plans made again because the far wake came closer (:data:`REPLAN_SHRINK`).
    """

    evaluations: int = 0
    interpolated: int = 0
    fallbacks: int = 0
    all_direct: int = 0
    skipped: int = 0
    replans: int = 0
    escalations: int = 0

    def as_dict(self) -> dict[str, int]:
        """The counts by name."""
        return dict(vars(self))


class FarWakeInterpolation:
    """The interpolation of a far wake's velocity to a lattice's ring centres and segment
    midpoints (module docstring).

    Parameters
    ----------
    lattice
        The lattice (its topology; the reference vertices size the a-priori node counts and
        give the kinks).
    tolerance
        Relative tolerance of the interpolated velocity against the far wake's largest speed.
    distance
        ``d`` (m): the far wake's nearest distance from the lattice.
    counts
        The :class:`FarWakeCounts` to add to (a new one if ``None``).
    level
        Spanwise coarsening level (:func:`coarser`): ``0`` the a-priori node counts, ``k``
        their spanwise degree per block times ``SPANWISE_COARSENING^k``; the check (targets
        nearest the node grid's cell centres, half the tolerance) is the same at every level.
    """

    def __init__(self, lattice: Lattice, tolerance: float, distance: float,
                 counts: FarWakeCounts | None = None, level: int = 0) -> None:
        check_interpolation_tolerance(tolerance, "far-wake interpolation tolerance")
        if not distance > 0:
            raise ValueError(f"far-wake interpolation: distance = {distance!r}: must be "
                             "positive (m)")
        self.tolerance = float(tolerance)
        self.distance = float(distance)
        self.level = int(level)
        self.counts = counts if counts is not None else FarWakeCounts()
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
            span = np.linalg.norm(np.diff(grid[0], axis=0), axis=1)  # (n,) panel widths
            plans.append(coarser(_plan(self.tolerance, self.distance, chord, span, eta,
                                       _kinks(grid)), self.level))
        self.plans = tuple(plans)
        ops = lattice.operators
        tp = np.concatenate([ops.centre @ param, ops.midpoint @ param])  # targets' (xi, eta)
        n_targets = tp.shape[0]
        for si, (s, plan, (xi, eta)) in enumerate(zip(lattice.surfaces, plans, rows_xy,
                                                       strict=True)):
            xs = lobatto(plan.chordwise, 0.0, float(s.m))
            edges = np.asarray(plan.edges)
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
            blk = np.clip(np.searchsorted(edges, tp[t, 1], side="right") - 1, 0,
                          plan.blocks - 1)
            q = plan.per_block
            ly = np.zeros((t.size, ny))
            for b in range(plan.blocks):
                sel = blk == b
                cols = b * (q - 1) + np.arange(q)
                ly[np.ix_(sel, cols)] = lagrange_weights(ys[cols], tp[t[sel], 1])
            weights.append((np.repeat(t, nx * ny), np.tile(offset + np.arange(nx * ny), t.size),
                            (lx[:, :, None] * ly[:, None, :]).ravel()))
            # check targets: the one nearest to the centre of every cell of the node grid
            # (where the nodal polynomials peak), in lengths (m) along the chord and span
            cx, cy = 0.5 * (xs[1:] + xs[:-1]), 0.5 * (ys[1:] + ys[:-1])
            sx, sy = chord / s.m, float(span.sum()) / s.n
            tree = cKDTree(np.stack([tp[t, 0] * sx, tp[t, 1] * sy], axis=1))
            cgx, cgy = np.meshgrid(cx * sx, cy * sy, indexing="ij")
            _, nearest = tree.query(np.stack([cgx.ravel(), cgy.ravel()], axis=1))
            checks.append(np.unique(t[nearest]))
            offset += nx * ny
        self.n_nodes = offset
        self.n_targets = n_targets
        node_op = sp.csr_matrix((np.concatenate(node_w), (np.concatenate(node_rows),
                                                          np.concatenate(node_cols))),
                                shape=(offset, kz))
        rows, cols, vals = (np.concatenate(c) for c in zip(*weights, strict=True))
        self.check = np.unique(np.concatenate(checks)).astype(np.int64)
        self._node_op = _csr(node_op)
        # dense: the (T, P) weights of a surface are all non-zero, and a BLAS product of a
        # few hundred rows beats the CSR loop
        self._weights = sp.csr_matrix((vals, (rows, cols)), shape=(n_targets, offset)).toarray()

    @property
    def fallbacks(self) -> int:
        """Failed checks so far (:attr:`FarWakeCounts.fallbacks`)."""
        return self.counts.fallbacks

    @property
    def evaluations(self) -> int:
        """Interpolations tried so far (:attr:`FarWakeCounts.evaluations`)."""
        return self.counts.evaluations

    @property
    def points(self) -> int:
        """Points evaluated per call: nodes plus check targets."""
        return self.n_nodes + self.check.size

    def nodes(self, zeta: np.ndarray) -> np.ndarray:
        """``(P, 3)`` node positions (m) on a lattice.

        Parameters
        ----------
        zeta
            ``(Kz, 3)`` lattice vertices (m).
        """
        return csr_apply(*self._node_op, np.ascontiguousarray(zeta, dtype=np.float64))

    def interpolate(self, u_nodes: np.ndarray) -> np.ndarray:
        """``(K + S, 3)`` velocities at the targets (m/s), interpolated.

        Parameters
        ----------
        u_nodes
            ``(P, 3)`` velocities at the nodes (m/s).
        """
        return self._weights @ np.asarray(u_nodes, dtype=np.float64)

    def velocity(self, zeta: np.ndarray, targets: np.ndarray,
                 evaluate: Callable[[np.ndarray], np.ndarray], fallback: bool = True
                 ) -> tuple[np.ndarray | None, float | None]:
        """The far wake's velocity at the targets, interpolated and checked.

        Parameters
        ----------
        zeta
            ``(Kz, 3)`` lattice vertices (m).
        targets
            ``(K + S, 3)`` ring centres then segment midpoints of that lattice (m).
        evaluate
            ``points (P, 3) -> (P, 3)``: the far wake's velocity (m/s) evaluated directly.
        fallback
            On a failed check, evaluate every target (``True``), or return ``None`` for the
            velocity (counted in :attr:`FarWakeCounts.escalations`: the caller tries more
            nodes).

        Returns
        -------
        velocity
            ``(K + S, 3)`` (m/s): interpolated (accepted when the check's error is at most
            ``CHECK_MARGIN tolerance``), or direct at every target (``None`` after a failed
            check without ``fallback``).
        error
            The check's ``max |u_interp - u| / max |u|`` (``0`` without far-wake velocity), or
            ``None`` when no interpolation was tried (every target direct).
        """
        nodes = self.nodes(zeta)
        # the targets the interpolant cannot follow: the lattice's bilinear map departs from
        # the interpolant of its own nodes by more than tolerance d / 6 there (module
        # docstring): evaluated directly
        targets = np.ascontiguousarray(targets, dtype=np.float64)
        interpolated = self.interpolate(nodes)
        # the compiled pass indexes without bounds checks: the targets must be this plan's
        if targets.shape != interpolated.shape:
            raise ValueError(f"FarWakeInterpolation.velocity: targets of shape "
                             f"{targets.shape}; allowed: the plan's lattice targets, "
                             f"{interpolated.shape}")
        off, direct = interpolation_direct(targets, interpolated, self.check,
                                           self.tolerance * self.distance / 6.0)
        nn = self.n_nodes
        if nn + direct.size >= targets.shape[0]:  # no fewer points than the targets
            self.counts.all_direct += 1
            self.last_error = 0.0
            self.last_direct = targets.shape[0]
            return evaluate(targets), None
        u = evaluate(np.concatenate([nodes, targets[direct]]))
        out = self.interpolate(u[:nn])
        # at the check targets the interpolant would serve (not off it)
        err, scale = interpolation_check(out, np.ascontiguousarray(u, dtype=np.float64), nn,
                                         self.check, off, direct)
        err = err / scale if scale > 0 else 0.0
        self.counts.evaluations += 1
        self.last_error = err
        self.last_direct = direct.size
        if err > CHECK_MARGIN * self.tolerance:
            if not fallback:
                self.counts.escalations += 1
                return None, err
            self.counts.fallbacks += 1
            return evaluate(targets), err
        self.counts.interpolated += 1
        out[direct] = u[nn:]  # the direct values where they were computed
        return out, err


@dataclass
class _Entry:
    interpolation: FarWakeInterpolation  # of the current level
    box_distance: float  # the far wake's distance from the targets' bounding box when planned
    failed: int = 0  # consecutive failed checks
    counts: FarWakeCounts = field(default_factory=FarWakeCounts)
    levels: dict[int, FarWakeInterpolation] = field(default_factory=dict)  # built so far

    def finer(self, lattice: Lattice) -> None:
        """Move to the next finer level (built on first use, with the same ``d``)."""
        level = self.interpolation.level - 1
        if level not in self.levels:
            fi = self.interpolation
            self.levels[level] = FarWakeInterpolation(lattice, fi.tolerance, fi.distance,
                                                      self.counts, level)
        self.interpolation = self.levels[level]


class FarWakePlans:
    """The far-wake interpolations of one lattice, one per tolerance, first interpolated
    row and coarsening (the FSI sub-iterations' far wake,
    :meth:`aeroctrl.aero.uvlm.UVLM.step_frozen_far_wake`), planned again when the far wake
    comes closer (module docstring).

    **Adaptive node count** (``coarsening = c > 0`` in :meth:`velocity`): a plan starts at the
    spanwise coarsening level ``c`` (:func:`coarser`: fewer spanwise nodes, so fewer cells and
    check targets) and moves to the next finer level when the check fails -- in the same
    call, on the same lattice, until a level's check passes or the a-priori level 0 fails
    too (then every target is evaluated, as without coarsening).  The level is kept for the
    later calls (it only grows) until the plan is made again.  The check and its tolerance are
    the same at every level, so an accepted velocity is accepted by the same criterion; what
    a failed coarse check costs is its evaluation (counted in
    :attr:`FarWakeCounts.escalations`).

    **Whose state.**  The level reached, the planned distance, the failed-check count and
    the counters are the history of the calls made with one instance: each
    :class:`~aeroctrl.coupling.plant.NonlinearPlant` has its own (``plant.far_plans``, new on
    ``reset``), so a plant's bits do not depend on another plant built on the same UVLM;
    :meth:`aeroctrl.aero.uvlm.UVLM.step_frozen_far_wake` without ``plans`` uses the UVLM's
    own (``UVLM.far_plans``).

    Parameters
    ----------
    lattice
        The lattice.
    """

    def __init__(self, lattice: Lattice) -> None:
        self.lattice = lattice
        self._entries: dict[tuple[float, int], _Entry] = {}

    def values(self):
        """The current :class:`FarWakeInterpolation` of each tolerance and split."""
        return [e.interpolation for e in self._entries.values()]

    def counts(self) -> FarWakeCounts:
        """The :class:`FarWakeCounts` summed over every tolerance and split."""
        total = FarWakeCounts()
        for e in self._entries.values():
            for k, v in e.counts.as_dict().items():
                setattr(total, k, getattr(total, k) + v)
        return total

    def velocity(self, zeta: np.ndarray, targets: np.ndarray, rows: int, near_rows: int,
                 interpolation: tuple[float, int] | tuple[float, int, int] | None,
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
            ``(tolerance, beyond)`` or ``(tolerance, beyond, coarsening)``: the rows beyond
            ``max(near_rows, beyond)`` interpolated (:class:`FarWakeInterpolation`, planned
            with their distance from the targets, again when it shrinks by more than
            :data:`REPLAN_SHRINK`; starting ``coarsening`` spanwise levels below the a-priori
            node count, default 0, class docstring), those between at every target;
            ``None``: every row at every target.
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
        coarsening = int(interpolation[2]) if len(interpolation) > 2 else 0
        check_coarsening(coarsening, "far-wake interpolation coarsening")
        key = (float(interpolation[0]), split, coarsening)
        p1, p2, _ = segments(split + 1, rows)
        # cheap per call: the distance from the targets' bounding box, a lower bound of d that
        # follows it for a wake behind the lattice; the plan's own d is the full one
        box = box_distance(targets, p1, p2)
        entry = self._entries.get(key)
        if entry is None or box < (1.0 - REPLAN_SHRINK) * entry.box_distance:
            d = wake_distance(targets, p1, p2)
            counts = entry.counts if entry is not None else FarWakeCounts()
            if entry is not None:
                counts.replans += 1
            fi = FarWakeInterpolation(self.lattice, interpolation[0], d, counts, coarsening)
            entry = _Entry(fi, box, counts=counts, levels={coarsening: fi})
            self._entries[key] = entry
        far = lambda p: evaluate(split + 1, rows, p)  # noqa: E731
        if entry.failed >= MAX_FAILED_CHECKS:
            entry.counts.skipped += 1
            u, err = far(targets), None
        else:
            before = entry.counts.fallbacks
            while True:  # from the entry's level to finer ones while the check fails
                last = entry.interpolation.level == 0
                u, err = entry.interpolation.velocity(zeta, targets, far, fallback=last)
                if u is not None:
                    break
                entry.finer(self.lattice)
            if entry.counts.fallbacks > before:
                entry.failed += 1
            elif err is not None:
                entry.failed = 0
        if split > near_rows:  # the rows between: every target
            u = u + evaluate(near_rows + 1, split, targets)
        return u, err


def box_distance(targets: np.ndarray, p1: np.ndarray, p2: np.ndarray) -> float:
    """The smallest distance (m) between the axis-aligned bounding box of the targets and the
    segments' ends: a lower bound (within half a segment) of :func:`wake_distance`, at the cost
    of one pass over the ends (:func:`~aeroctrl.aero.kernels.box_point_distance`).

    Parameters
    ----------
    targets
        ``(T, 3)`` points (m).
    p1, p2
        ``(S, 3)`` segment ends (m).

    Raises
    ------
    ValueError
        No target (the box is undefined; the compiled pass would read past the array, numpy's
        ``min`` raised) or arrays not of ``(n, 3)``.
    """
    t = np.ascontiguousarray(targets, dtype=np.float64)
    a = np.ascontiguousarray(p1, dtype=np.float64)
    b = np.ascontiguousarray(p2, dtype=np.float64)
    if t.ndim != 2 or t.shape[1] != 3 or t.shape[0] == 0:
        raise ValueError(f"box_distance: targets of shape {t.shape}: allowed shape is (T, 3), "
                         "T >= 1")
    if a.ndim != 2 or a.shape[1] != 3 or b.shape != a.shape:
        raise ValueError(f"box_distance: p1 {a.shape} and p2 {b.shape}: allowed are two (S, 3) "
                         "arrays")
    return float(box_point_distance(t, a, b))


def wake_distance(targets: np.ndarray, p1: np.ndarray, p2: np.ndarray) -> float:
    """The smallest distance (m) between the targets and the ends and midpoints of the
    segments: the far wake's ``d`` (within half a segment's length of the distance to the
    segments themselves; a k-d tree of the targets).

    Parameters
    ----------
    targets
        ``(T, 3)`` points (m).
    p1, p2
        ``(S, 3)`` segment ends (m), from ``p1`` to ``p2``.
    """
    pts = np.concatenate([p1, p2, 0.5 * (p1 + p2)])
    dist, _ = cKDTree(np.asarray(targets, dtype=np.float64)).query(pts)
    return float(np.min(dist))


def _plan(tolerance: float, distance: float, chord: float, widths: np.ndarray,
          eta: np.ndarray, kinks: np.ndarray) -> SurfacePlan:
    """Node counts and block edges of one surface of ``chord`` (m) with spanwise panel
    ``widths`` ``(N,)`` (m), column parameters ``eta`` ``(N + 1,)`` and kink columns
    ``kinks`` (module docstring): the common ``q`` and the per-piece block counts that
    minimise the spanwise nodes."""
    p = nodes_for(tolerance, rho_end(0.5 * chord, distance))
    n = widths.size
    cuts = np.concatenate([[0], np.asarray(kinks, dtype=int), [n]])
    pieces = [(int(a), int(b)) for a, b in zip(cuts[:-1], cuts[1:], strict=True) if b > a]
    lengths = [float(widths[a:b].sum()) for a, b in pieces]
    best = None
    for q in range(3, 64):
        counts = []
        for (a, b), length in zip(pieces, lengths, strict=True):
            nb = next((k for k in range(1, b - a + 1)
                       if nodes_for(tolerance, rho_side(0.5 * length / k, distance)) <= q),
                      None)
            if nb is None:
                break
            counts.append(nb)
        else:
            total = sum(counts) * (q - 1) + 1
            if best is None or total < best[0]:
                best = (total, q, counts)
    if best is None:  # too close for any count: one block per panel, the largest q needed
        counts = [b - a for a, b in pieces]
        q = max(nodes_for(tolerance, rho_side(0.5 * float(widths.max()), distance)), 3)
        best = (0, q, counts)
    _, q, counts = best
    edges = [0.0]
    for (a, b), nb in zip(pieces, counts, strict=True):
        edges.extend(np.linspace(float(eta[a]), float(eta[b]), nb + 1)[1:].tolist())
    edges[-1] = float(n)
    return SurfacePlan(p, int(sum(counts)), int(q), tuple(edges))


def _kinks(grid: np.ndarray) -> np.ndarray:
    """Interior columns of a surface's reference vertices ``(M + 1, N + 1, 3)`` (m) where a
    chordwise row of vertices turns by more than :data:`KINK_ANGLE`."""
    t = np.diff(grid, axis=1)  # (M + 1, N, 3) spanwise edges
    t = t / np.linalg.norm(t, axis=2, keepdims=True)
    cos = np.clip((t[:, 1:] * t[:, :-1]).sum(axis=2), -1.0, 1.0)  # (M + 1, N - 1)
    return np.nonzero(np.arccos(cos).max(axis=0, initial=0.0) > KINK_ANGLE)[0] + 1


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
