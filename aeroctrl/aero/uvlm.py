"""Nonlinear unsteady vortex-lattice method (thesis eqs 2.3-2.5).

The solver marches the surface circulation ``Gamma`` ``(K,)``, the wake circulation
``Gamma_w`` ``(Kw,)`` and the wake vertices ``zeta_w`` ``(Kzw, 3)`` in time under prescribed
lattice kinematics and an atmospheric velocity field. One step ``n -> n+1``:

1. wake convection (eq 2.4): the first wake row is attached to the trailing edge at ``n+1``;
   every other row is the previous one moved by ``dt`` times the velocity at its vertices at
   ``n`` -- the atmosphere (prescribed wake) plus, for a free wake, the velocity induced by the
   surface and the wake (the ``A1 Gamma + A2 Gamma_w`` terms, evaluated with a regularised core);
2. circulation shift (eq 2.5): the new first row takes the trailing-edge rings' circulation at
   ``n``, the others shift downstream; the last row's vorticity leaves the finite wake;
3. non-penetration at the ring centres (eq 2.3): ``A Gamma = -Aw Gamma_w - W (nu - zeta_dot)``,
   with ``A`` rebuilt and factorised only when the lattice deforms: a lattice that is a rigid
   image of the last factorised one (tested on its vertices, :mod:`aeroctrl.aero.rigid`)
   reuses that factorisation, and (Joukowski forces) that lattice's ring-to-midpoint velocity
   matrix, rotated;
4. forces (:mod:`aeroctrl.aero.forces`) with ``dGamma/dt`` by backward difference.

The wake starts empty (an impulsive start) or fully developed from :meth:`UVLM.steady`.
Induced velocities are evaluated matrix-free with the Numba kernels of
:mod:`aeroctrl.aero.kernels`; only the surface AIC ``(K, K)`` is ever formed. A step's
geometry, right-hand side and Joukowski forces are compiled too (:mod:`.step_kernels`); the
step of a strongly coupled plant's sub-iterations with the far wake evaluated once per step is
:meth:`UVLM.step_frozen_far_wake` (:mod:`.uvlm_frozen`).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass, replace

import numpy as np
import scipy.linalg as sla

from ..case.load import Case
from ..lattice import Lattice, SurfaceGrid, build_lattice
from . import forces as F
from .far_wake_interp import FarWakePlans
from .farfield import check_tolerance, far_field_velocity
from .gusts import Atmosphere, VelocityField, atmosphere_from_case
from .kernels import (
    apply_operator,
    columns,
    induced_velocity,
    induced_velocity_single,
    influence_matrix_soa,
    soa,
)
from .rigid import SURFACE_MATRIX_BYTES, RigidReuse
from .step_kernels import (  # noqa: F401  (REFINE_*: re-exported)
    REFINE_ITERATIONS,
    REFINE_TOLERANCE,
    FarWake,
    StepGlue,
    WakeShift,
    gather_ends,
    net_circulation,
)
from .step_kernels import refined_solve as _refined_solve
from .uvlm_frozen import FrozenFarWakeStep
from .vertex_kernels import VertexRuns, vertex_influence, vertex_velocity
from .wake_tree import WakeForest

KEPT_NEAR_ROWS = 16
"""Wake index sets ``(first, rows)`` with ``rows`` at most this are kept between steps with their
gathered ends and vertex runs (:class:`~aeroctrl.aero.vertex_kernels.VertexRuns`; the near rows
of the frozen-far-wake step), besides the full wake's (:meth:`UVLM._keep`)."""


@dataclass(frozen=True)
class UVLMSettings:
    """Settings of the nonlinear UVLM.

    Parameters
    ----------
    time_step
        ``dt`` (s).
    wake_rows
        Chordwise wake rows ``Mw`` per surface (the wake's length is ``Mw`` steps).
    density
        Air density (kg/m^3).
    cutoff
        Biot-Savart cut-off distance (m).
    free_wake
        Convect the wake with the induced velocity too (roll-up).
    wake_core
        Regularisation radius (m) of the induced velocities that convect a free wake; ``0``
        uses the plain cut-off kernel.
    force_method
        ``"joukowski"`` or ``"katz_plotkin"``.
    moment_reference
        ``(3,)`` point for resultant moments (m).
    wake_far_field_tolerance
        ``None`` (default): the wake's induced velocities are exact. A number in ``(0, 0.1]``:
        they are evaluated with the treecode of :mod:`aeroctrl.aero.farfield` at that
        tolerance (its error bound is in the module docstring), on the lattice and, for a
        free wake, on the wake.
    """

    time_step: float
    wake_rows: int
    density: float
    cutoff: float = 1e-6
    free_wake: bool = False
    wake_core: float = 0.0
    force_method: str = "joukowski"
    moment_reference: tuple[float, float, float] = (0.0, 0.0, 0.0)
    wake_far_field_tolerance: float | None = None

    def __post_init__(self) -> None:
        check_tolerance(self.wake_far_field_tolerance, "UVLMSettings.wake_far_field_tolerance")
        if not self.time_step > 0:
            raise ValueError(f"UVLMSettings.time_step = {self.time_step}: must be positive")
        if self.wake_rows < 1:
            raise ValueError(f"UVLMSettings.wake_rows = {self.wake_rows}: must be at least 1")
        if self.force_method not in ("joukowski", "katz_plotkin"):
            raise ValueError(f"UVLMSettings.force_method = {self.force_method!r}: allowed "
                             "values are joukowski, katz_plotkin")

    @classmethod
    def from_case(cls, case: Case) -> UVLMSettings:
        """The settings of a case's ``[aero]`` and ``[flight]`` sections.

        Parameters
        ----------
        case
            A case with ``[flight]`` and ``[aero]``; its cut-off and free-wake core, given in
            reference chords, become metres here.
        """
        a = case.aero
        return cls(time_step=a.time_step, wake_rows=a.wake_panels, density=case.flight.density,
                   cutoff=a.vortex_cutoff * a.reference_chord, free_wake=a.wake == "free",
                   wake_core=a.free_wake_core * a.reference_chord,
                   force_method=a.force_method, moment_reference=a.moment_reference,
                   wake_far_field_tolerance=a.wake_far_field_tolerance)


@dataclass(frozen=True)
class UVLMState:
    """The state of the UVLM at one time (SI units).

    Attributes
    ----------
    step, time
        Step counter and time (s).
    zeta, zeta_dot
        ``(Kz, 3)`` surface vertices (m) and their velocities (m/s).
    gamma, gamma_dot
        ``(K,)`` ring circulation (m^2/s) and its rate (m^2/s^2).
    wake
        ``(Kzw, 3)`` wake vertices (m), ``Mw + 1`` rows per surface; rows past ``wake_rows``
        are not yet formed.
    wake_gamma
        ``(Kw,)`` wake ring circulation (m^2/s), zero in rows not yet formed.
    wake_rows
        Number of formed wake rows (``<= Mw``).
    loads
        Forces at this time, or ``None`` before the first solution.
    relative_velocity
        ``(Kz, 3)`` atmosphere minus vertex velocity ``nu - zeta_dot`` at the vertices at this
        time (m/s), as the step that made the state evaluated it (gusts included), or
        ``None``; valid for this state's ``zeta``, ``zeta_dot`` and ``time`` only (a state
        made from another by changing them must drop it).
    """

    step: int
    time: float
    zeta: np.ndarray
    zeta_dot: np.ndarray
    gamma: np.ndarray
    gamma_dot: np.ndarray
    wake: np.ndarray
    wake_gamma: np.ndarray
    wake_rows: int
    loads: F.Loads | None = None
    relative_velocity: np.ndarray | None = None


class UVLM(FrozenFarWakeStep):
    """Nonlinear UVLM on a fixed lattice topology.

    Holds only what does not change in time: the connectivity of surface and wake, their
    unique vortex segments and the settings; besides, what is reused only where it gives the
    same result to round-off: the last factorised lattice's AIC factorisation and midpoint
    velocity matrix (:class:`~aeroctrl.aero.rigid.RigidReuse`, for a rigid image of it) and,
    with a far-field tolerance, the trees of the wake's translated blocks
    (:class:`~aeroctrl.aero.wake_tree.WakeForest`, to the tree's truncation error). :meth:`step`
    is a function of its inputs.

    Parameters
    ----------
    lattice
        The surface lattice (its vertices are the reference geometry; the topology is fixed).
    settings
        :class:`UVLMSettings`.
    atmosphere
        Velocity field ``(points (P, 3), t) -> (P, 3)`` (m/s), e.g. :class:`Atmosphere`.
    """

    def __init__(self, lattice: Lattice, settings: UVLMSettings,
                 atmosphere: Atmosphere | VelocityField) -> None:
        self.lattice = lattice
        self.settings = settings
        self.atmosphere = atmosphere
        self.corners = lattice.corners()
        self.seg_ends, self.seg_rings = lattice.segments()
        mw = settings.wake_rows
        v_off = r_off = 0
        grids = []
        for s in lattice.surfaces:
            grids.append(SurfaceGrid(s.name, mw, s.n, v_off, r_off))
            v_off += (mw + 1) * (s.n + 1)
            r_off += mw * s.n
        self.wake_lattice = Lattice(np.zeros((v_off, 3)), tuple(grids))
        self.wake_seg_ends, self.wake_seg_rings = self.wake_lattice.segments()
        self.wake_vertex_row = np.concatenate(
            [np.repeat(np.arange(mw + 1), g.n + 1) for g in grids])
        self.wake_seg_row = self.wake_vertex_row[self.wake_seg_ends].max(axis=1)
        self._active: dict[tuple[int, int], np.ndarray] = {}  # _wake_segments' index sets
        self._gathered: dict[tuple[int, int], tuple] = {}  # and their ends and rings
        self._transient: dict[tuple[int, int], tuple[int, int]] = {}  # see _keep
        self.te_vertices = np.concatenate([s.trailing_edge_vertices() for s in lattice.surfaces])
        self.te_rings = np.concatenate([s.trailing_edge_rings() for s in lattice.surfaces])
        # Trailing-edge segments coincide with the first wake row's leading segments: for the
        # forces they carry the net circulation of both (zero in steady flow).
        te, chordwise, off = [], [], 0
        for s in lattice.surfaces:  # segment order of Lattice.segments: spanwise, chordwise
            te.append(off + s.m * s.n + np.arange(s.n))
            chordwise.append(off + (s.m + 1) * s.n + np.arange(s.m * (s.n + 1)))
            off += (s.m + 1) * s.n + s.m * (s.n + 1)
        self.te_segments = np.concatenate(te)
        self.chordwise = np.concatenate(chordwise)
        self.wake_first_vertices = np.concatenate([g.vertex(0, np.arange(g.n + 1))
                                                   for g in grids])
        self.wake_first_rings = np.concatenate([g.ring(0, np.arange(g.n)) for g in grids])
        # the step's first wake row <- trailing edge: slices where the index sets are runs
        self._first_row = (_run_or_index(self.wake_first_vertices),
                           _run_or_index(self.te_vertices))
        # shift maps (eqs 2.4-2.5) as (destination, source) index pairs: row i+1 <- row i
        dst_v, src_v, dst_r, src_r = [], [], [], []
        for g in grids:
            i, j = np.meshgrid(np.arange(mw), np.arange(g.n + 1), indexing="ij")
            dst_v.append(g.vertex(i + 1, j).ravel())
            src_v.append(g.vertex(i, j).ravel())
            i, j = np.meshgrid(np.arange(mw - 1), np.arange(g.n), indexing="ij")
            dst_r.append(g.ring(i + 1, j).ravel())
            src_r.append(g.ring(i, j).ravel())
        self.wake_vertex_shift = (np.concatenate(dst_v), np.concatenate(src_v))
        self.wake_ring_shift = (np.concatenate(dst_r), np.concatenate(src_r))
        self._shift = WakeShift(self.wake_vertex_row, self.wake_vertex_shift,
                                self.wake_ring_shift, self.wake_first_rings)
        self._rigid = RigidReuse()
        self._forest = WakeForest()  # the far field's trees of the marched wake's blocks
        self.far_plans = FarWakePlans(lattice)  # the far wake's interpolations
        self._surface_matrix_fits = (3 * len(self.seg_ends) * lattice.n_rings * 8
                                     <= SURFACE_MATRIX_BYTES)
        self._glue = StepGlue(lattice, self.te_segments)  # the step's compiled glue
        self._ring_columns = columns(self.seg_rings)
        # the surface segments' runs over the lattice's vertices (the AIC, the surface's own
        # velocity; aeroctrl.aero.vertex_kernels), and those of the wake's index sets
        self._surface_runs = VertexRuns(self.seg_ends[:, 0], self.seg_ends[:, 1],
                                        self.seg_rings, lattice.n_rings)
        self._wake_runs: dict[tuple[int, int], VertexRuns] = {}

    # --- building blocks ----------------------------------------------------------------------
    def _net(self, gamma: np.ndarray, rings: np.ndarray) -> np.ndarray:
        """Net circulation ``(S,)`` of segments between rings ``(S, 2)`` (index -1: none)
        (:func:`~aeroctrl.aero.step_kernels.net_circulation`, one compiled pass)."""
        return net_circulation(np.ascontiguousarray(gamma, dtype=np.float64),
                               np.ascontiguousarray(rings, dtype=np.int64))

    def _wake_segments(self, wake: np.ndarray, wake_gamma: np.ndarray, rows: int,
                       first: int = 0):
        """Ends ``(S, 3)`` and circulations ``(S,)`` of the formed wake segments whose row
        (largest vertex row of their ends) is in ``first..rows``."""
        key = (first, rows)
        active = self._active.get(key)
        if active is None:  # a handful of keys per run (fill-up rows, near/far split)
            r = self.wake_seg_row
            active = (np.nonzero((r <= rows) & (r >= first))[0] if rows > 0
                      else np.zeros(0, int))
            self._keep(self._active, key, active)
        gathered = self._gathered.get(key)
        if gathered is None:  # the index sets' end vertices and rings, gathered once per key
            ends = self.wake_seg_ends[active]
            gathered = (np.ascontiguousarray(ends[:, 0]), np.ascontiguousarray(ends[:, 1]),
                        self.wake_seg_rings[active])
            self._keep(self._gathered, key, gathered)
        e1, e2, rings = gathered
        return (*gather_ends(np.ascontiguousarray(wake, dtype=np.float64), e1, e2),
                self._net(wake_gamma, rings))

    def _keep(self, cache: dict, key: tuple[int, int], value: object) -> None:
        """``cache[key] = value`` for a wake index set's key ``(first, rows)``, bounded: the
        keys used again (the full wake, rows up to :data:`KEPT_NEAR_ROWS`) are kept, of the
        wake's filling-up row counts (each used once) only the latest per ``first`` (keeping
        them all would grow with ``wake_rows^2``: gigabytes at 1000 rows)."""
        first, rows = key
        if not (rows == self.settings.wake_rows or rows <= KEPT_NEAR_ROWS):
            slot = (id(cache), first)
            stale = self._transient.get(slot)
            if stale is not None and stale != key:
                cache.pop(stale, None)
            self._transient[slot] = key
        cache[key] = value

    def _wake_velocity(self, targets: np.ndarray, p1: np.ndarray, p2: np.ndarray,
                       gamma: np.ndarray, cutoff: float, birth: np.ndarray | None = None
                       ) -> np.ndarray:
        """Velocity ``(T, 3)`` (m/s) of wake segments at ``targets``: exact, or with the far
        field of :mod:`aeroctrl.aero.farfield` when the settings give a tolerance; with the
        segments' shedding steps ``birth`` ``(S,)`` (the formed wake of a marched step), the
        blocks' trees are kept while they translate (:mod:`aeroctrl.aero.wake_tree`)."""
        tol = self.settings.wake_far_field_tolerance
        if tol is None:
            return induced_velocity(targets, p1, p2, gamma, cutoff)
        if birth is not None:
            return self._forest.velocity(targets, p1, p2, gamma, birth, cutoff, tol)
        return far_field_velocity(targets, p1, p2, gamma, cutoff, tol)

    def _single_velocity(self, targets: np.ndarray, p1: np.ndarray, p2: np.ndarray,
                         gamma: np.ndarray, cutoff: float) -> np.ndarray:
        """:func:`~aeroctrl.aero.kernels.induced_velocity_single` (``(T, 3)`` m/s), called by
        its name in this module (which the benchmarks' kernel meter wraps)."""
        return induced_velocity_single(targets, p1, p2, gamma, cutoff)

    def _active_set(self, first: int, rows: int) -> np.ndarray:
        """The indices of the wake segments whose row is in ``first..rows``
        (:meth:`_wake_segments`' index set, cached)."""
        if (first, rows) not in self._active:
            self._wake_segments(self.wake_lattice.vertices, np.zeros(self.wake_lattice.n_rings),
                                rows, first)
        return self._active[(first, rows)]

    def _near_velocity(self, targets: np.ndarray, wake: np.ndarray, wake_gamma: np.ndarray,
                       rows: int, step: int | None = None) -> np.ndarray:
        """:meth:`_wake_velocity` at ``targets`` ``(T, 3)`` (m) of the wake segments of rows
        ``0..rows`` of ``wake`` ``(Kzw, 3)`` (m) with circulation ``wake_gamma`` ``(Kw,)``,
        by the vertex kernels for the exact evaluation (no far-field tolerance,
        :func:`~aeroctrl.aero.vertex_kernels.vertex_velocity`); ``step``: the new state's step,
        for the treecode's marched wake (all its formed rows)."""
        if self.settings.wake_far_field_tolerance is not None:
            w1, w2, wg = self._wake_segments(wake, wake_gamma, rows)
            birth = None if step is None else step - self.wake_seg_row[self._active[(0, rows)]]
            return self._wake_velocity(targets, w1, w2, wg, self.settings.cutoff, birth)
        self._active_set(0, rows)
        e1, e2, rings = self._gathered[(0, rows)]
        runs = self._wake_runs.get((0, rows))
        if runs is None:
            runs = VertexRuns(e1, e2)
            self._keep(self._wake_runs, (0, rows), runs)
        return vertex_velocity(targets, runs, wake, self._net(wake_gamma, rings),
                               self.settings.cutoff)

    def _joukowski(self, state: UVLMState, normals: np.ndarray, areas: np.ndarray,
                   mid: np.ndarray, rel: np.ndarray, u_wake: np.ndarray,
                   u_surf: np.ndarray | None) -> F.Loads:
        """The Joukowski loads of a stepped state by the compiled glue
        (:meth:`StepGlue.loads`): its normals ``(K, 3)``, areas ``(K,)`` (m^2), segment
        midpoints ``(S, 3)`` (m), ``rel = nu - zeta_dot`` ``(Kz, 3)``, the wake's velocity
        ``(K + S, 3)`` and, if known, the surface's at the midpoints ``(S, 3)`` (m/s; else by
        the vertex kernels)."""
        s = self.settings
        seg_gamma = self._glue.net(state.gamma)
        if u_surf is None:
            u_surf = vertex_velocity(mid, self._surface_runs, state.zeta, seg_gamma, s.cutoff)
        te_gamma = (state.wake_gamma[self.wake_first_rings] if state.wake_rows > 0
                    else np.zeros(len(self.te_segments)))
        ref = np.asarray(s.moment_reference, dtype=float)
        fa, force, moment = self._glue.loads(state.zeta, seg_gamma, te_gamma, u_surf, u_wake,
                                             rel, areas, normals, state.gamma_dot, s.density,
                                             ref)
        return F.Loads(fa, force, moment, ref)

    def aic(self, zeta: np.ndarray) -> np.ndarray:
        """Surface AIC ``A`` ``(K, K)``: normalwash at ring centres per unit ring circulation.

        Parameters
        ----------
        zeta
            ``(Kz, 3)`` surface vertices (m).

        Returns
        -------
        numpy.ndarray
            ``(K, K)`` (1/m).
        """
        lat = self.lattice.with_vertices(zeta)
        return self._aic(zeta, lat.normals_and_areas()[0],
                         apply_operator(lat.operators.centre, zeta))

    def _aic(self, zeta: np.ndarray, normals: np.ndarray, colloc: np.ndarray) -> np.ndarray:
        """:meth:`aic` of the lattice ``zeta`` ``(Kz, 3)`` (m) with its unit normals ``(K, 3)``
        (``Lattice.normals_and_areas``) and ring centres ``(K, 3)`` (m) already computed, by
        the vertex kernels (:func:`~aeroctrl.aero.vertex_kernels.vertex_influence`)."""
        return vertex_influence(colloc, normals, self._surface_runs, zeta, self.settings.cutoff)

    def _factorise(self, zeta: np.ndarray) -> tuple:
        """LU factorisation of the AIC of the lattice ``zeta`` ``(Kz, 3)`` (m)."""
        return sla.lu_factor(self.aic(zeta), check_finite=False)

    def _surface_matrix(self, zeta: np.ndarray) -> np.ndarray:
        """``(3 S, K)`` velocity (1/m) at the segment midpoints of the lattice ``zeta`` per unit
        ring circulation: the x components of all midpoints, then y, then z."""
        mid = apply_operator(self.lattice.operators.midpoint, zeta)
        axes = np.eye(3)
        return np.concatenate([
            vertex_influence(mid, np.ascontiguousarray(np.broadcast_to(axes[d], mid.shape)),
                             self._surface_runs, zeta, self.settings.cutoff)
            for d in range(3)])

    def initial_state(self, zeta: np.ndarray, zeta_dot: np.ndarray | None = None,
                      t: float = 0.0) -> UVLMState:
        """Zero circulation and no wake: the start of an impulsive run.

        Parameters
        ----------
        zeta
            ``(Kz, 3)`` surface vertices (m).
        zeta_dot
            ``(Kz, 3)`` their velocities (m/s); default zero.
        t
            Start time (s).
        """
        k = self.lattice.n_rings
        wake = np.zeros_like(self.wake_lattice.vertices)
        wake[self.wake_first_vertices] = zeta[self.te_vertices]
        return UVLMState(0, t, np.asarray(zeta, float),
                         np.zeros_like(zeta) if zeta_dot is None else np.asarray(zeta_dot, float),
                         np.zeros(k), np.zeros(k), wake, np.zeros(self.wake_lattice.n_rings), 0)

    # --- steady solution ----------------------------------------------------------------------
    def steady(self, zeta: np.ndarray | None = None, zeta_dot: np.ndarray | None = None,
               t: float = 0.0, far_field_chords: float | None = None,
               chord: float = 1.0) -> UVLMState:
        """Steady solution with a planar, fully developed prescribed wake.

        The wake rows trail along the atmospheric velocity at the trailing edge, each carrying
        its strip's trailing-edge circulation, so the result is the fixed point of
        :meth:`step` under constant inputs. With ``far_field_chords`` the last wake row is
        stretched to that many ``chord`` lengths, approximating horseshoe vortices (the
        classical steady VLM); such a state is not meant for time marching.

        Parameters
        ----------
        zeta, zeta_dot
            ``(Kz, 3)`` vertices (m) and velocities (m/s); default: the lattice at rest.
        t
            Time at which the atmosphere is evaluated (s).
        far_field_chords
            Length of the stretched last row in units of ``chord``, or ``None``.
        chord
            Length unit of ``far_field_chords`` (m).
        """
        zeta = self.lattice.vertices if zeta is None else np.asarray(zeta, float)
        zeta_dot = np.zeros_like(zeta) if zeta_dot is None else np.asarray(zeta_dot, float)
        mw, dt = self.settings.wake_rows, self.settings.time_step
        te = zeta[self.te_vertices]
        v_te = self.atmosphere(te, t)
        wake = np.zeros_like(self.wake_lattice.vertices)
        off = 0
        for g in self.wake_lattice.surfaces:
            n1 = g.n + 1
            base, vel = te[off:off + n1], v_te[off:off + n1]
            steps = np.arange(mw + 1, dtype=float)[:, None, None] * dt
            if far_field_chords is not None:
                speed = np.linalg.norm(vel, axis=1).mean()
                steps[-1] = steps[-2] + far_field_chords * chord / speed
            wake[g.vertex_offset:g.vertex_offset + g.vertices] = (base[None] + steps * vel[None]
                                                                  ).reshape(-1, 3)
            off += n1
        # Gamma_w = T Gamma: every wake ring takes its strip's trailing-edge value
        strip_of_wake = np.concatenate([np.tile(np.arange(g.n), mw) + sum(
            h.n for h in self.wake_lattice.surfaces[:i]) for i, g in
            enumerate(self.wake_lattice.surfaces)])
        a = self.aic(zeta)
        lat = self.lattice.with_vertices(zeta)
        normals, _ = lat.normals_and_areas()
        colloc = lat.collocation_points()
        p1, p2 = wake[self.wake_seg_ends[:, 0]], wake[self.wake_seg_ends[:, 1]]
        aw = influence_matrix_soa(colloc, normals, *soa(p1, p2), *columns(self.wake_seg_rings),
                                  self.wake_lattice.n_rings, self.settings.cutoff)
        aw_te = np.zeros_like(a)
        np.add.at(aw_te.T, self.te_rings[strip_of_wake], aw.T)
        rhs = -self._normalwash(zeta, zeta_dot, colloc, normals, t)
        gamma = np.linalg.solve(a + aw_te, rhs)
        wake_gamma = gamma[self.te_rings[strip_of_wake]]
        state = UVLMState(0, t, zeta, zeta_dot, gamma, np.zeros_like(gamma), wake, wake_gamma,
                          mw)
        return replace(state, loads=self.loads(state))

    def _normalwash(self, zeta, zeta_dot, colloc, normals, t) -> np.ndarray:
        """``W (nu - zeta_dot)``: relative velocity at the vertices interpolated to the ring
        centres (eq 2.3, bilinear weights 1/4) and projected on the normals, ``(K,)``."""
        rel = self.atmosphere(zeta, t) - zeta_dot
        return np.einsum("ij,ij->i", self.lattice.operators.centre @ rel, normals)

    # --- time marching ------------------------------------------------------------------------
    def convect_wake(self, state: UVLMState) -> tuple[np.ndarray, np.ndarray, int]:
        """Wake vertices and circulation after convection (eqs 2.4-2.5), before the first row
        is attached to the new trailing edge.

        Parameters
        ----------
        state
            State at ``t_n``.

        Returns
        -------
        wake
            ``(Kzw, 3)`` wake vertices (m).
        gamma_w
            ``(Kw,)`` wake circulation (m^2/s); the first row holds the trailing edge's.
        rows
            Number of formed wake rows after the step.
        """
        s = self.settings
        new_rows = min(state.wake_rows + 1, s.wake_rows)
        idx = self._shift.moved(new_rows)
        m = idx.size
        if m and idx[-1] == m - 1:  # the first m vertices (one wake surface): slices, and
            vel = np.empty_like(state.wake)  # zeros only where nothing moves
            vel[m:] = 0.0
            pts = state.wake[:m]
            vel[:m] = self.atmosphere(pts, state.time)
        else:
            vel = np.zeros_like(state.wake)
            pts = state.wake[idx]
            vel[idx] = self.atmosphere(pts, state.time)
        if s.free_wake:
            vel[idx] += self._induced_all(pts, state, s.wake_core)
        wake, wg = self._shift(state.wake, vel, s.time_step, state.wake_gamma,
                               state.gamma[self.te_rings], new_rows)
        return wake, wg, new_rows

    def _induced_all(self, pts: np.ndarray, state: UVLMState, core: float) -> np.ndarray:
        """Velocity induced at ``pts`` by surface and wake of ``state`` with a regularised core."""
        p1 = np.concatenate([state.zeta[self.seg_ends[:, 0]]])
        p2 = np.concatenate([state.zeta[self.seg_ends[:, 1]]])
        g = self._net(state.gamma, self.seg_rings)
        w1, w2, wg = self._wake_segments(state.wake, state.wake_gamma, state.wake_rows)
        cut = max(self.settings.cutoff, core)
        if self.settings.wake_far_field_tolerance is not None:
            return (induced_velocity(pts, p1, p2, g, cut)
                    + self._wake_velocity(pts, w1, w2, wg, cut))
        return induced_velocity(pts, np.concatenate([p1, w1]), np.concatenate([p2, w2]),
                                np.concatenate([g, wg]), cut)

    def step(self, state: UVLMState, zeta: np.ndarray, zeta_dot: np.ndarray,
             factor: tuple | None = None) -> tuple[UVLMState, tuple]:
        """Advance one time step.

        Parameters
        ----------
        state
            State at ``t_n``.
        zeta, zeta_dot
            ``(Kz, 3)`` lattice vertices (m) and velocities (m/s) at ``t_(n+1)``.
        factor
            LU factorisation of the AIC to reuse (rigid motion), or ``None`` to build it.

        Returns
        -------
        state
            State at ``t_(n+1) = t_n + dt`` with its loads.
        factor
            The AIC factorisation used (pass it back for rigid kinematics).
        """
        new, factor, _ = self._step(state, zeta, zeta_dot, factor, None, None)
        return new, factor

    def _step(self, state: UVLMState, zeta: np.ndarray, zeta_dot: np.ndarray,
              factor: tuple | None, near_rows: int | None, far: FarWake | None,
              single: bool = False, interpolation: tuple | None = None,
              reuse: tuple | None = None, reuse_iterations: int = 0
              ) -> tuple[UVLMState, tuple, FarWake | None]:
        """The step of :meth:`step`; with ``near_rows`` the far wake of
        :meth:`step_frozen_far_wake`; ``reuse``: the LU factorisation of an earlier lattice's
        AIC to solve this one's by iterative refinement in at most ``reuse_iterations``
        corrections (a new factorisation if that does not reach round-off)."""
        s = self.settings
        t_new = state.time + s.time_step
        zeta = np.asarray(zeta, float)
        zeta_dot = np.asarray(zeta_dot, float)
        if far is not None and far.convected is not None:  # the same in every evaluation
            wake, wake_gamma, rows = far.convected
            wake = wake.copy()
        else:
            wake, wake_gamma, rows = self.convect_wake(state)
        convected = (wake.copy(), wake_gamma, rows) if near_rows is not None else None
        first, te = self._first_row
        wake[first] = zeta[te]
        glue = self._glue
        normals, areas, targets = glue.geometry(zeta)  # one kernel: the lattice's geometry
        k = self.lattice.n_rings
        colloc, mid = targets[:k], targets[k:]
        if near_rows is None or rows <= near_rows:
            u_wake = self._near_velocity(targets, wake, wake_gamma, rows, state.step + 1)
        else:
            u_wake = self._near_velocity(targets, wake, wake_gamma, near_rows)
            if far is None:
                u_far, err = self._far_velocity(zeta, targets, wake, wake_gamma, rows,
                                                near_rows, single, interpolation)
                far = FarWake(state.step + 1, near_rows, u_far, convected=convected,
                              interpolation_error=err)
            u_wake = u_wake + far.velocity
        rel, rel_c, rhs = glue.rhs(self.atmosphere(zeta, t_new), zeta_dot, u_wake, normals)
        match = self._rigid.match(zeta)  # a rigid image of the last factorised lattice?
        if factor is None and match.rigid:
            factor = match.factor(self._factorise)
        gamma = a = None
        if factor is None and far is not None and far.factor is not None:
            a = self._aic(zeta, normals, colloc)
            gamma = _refined_solve(far.factor, a, rhs)
            factor = far.factor if gamma is not None else None
        elif factor is None and reuse is not None and reuse_iterations > 0:
            a = self._aic(zeta, normals, colloc)  # an earlier step's factorisation
            gamma = _refined_solve(reuse, a, rhs, reuse_iterations)
            factor = reuse if gamma is not None else None
        if gamma is None:
            if factor is None:  # not rigid: the lattice itself (its normals) is the reference
                factor = match.factor(lambda z: sla.lu_factor(
                    self._aic(z, normals, colloc) if a is None else a,
                    check_finite=False))
            gamma = sla.lu_solve(factor, rhs, check_finite=False)
        if far is not None and far.factor is None:  # made directly, not by replace
            far = FarWake(far.step, far.near_rows, far.velocity, factor, far.convected,
                          far.interpolation_error)
        gamma_dot = (gamma - state.gamma) / s.time_step
        args = (state.step + 1, t_new, zeta, zeta_dot, gamma, gamma_dot, wake, wake_gamma,
                rows)
        new = UVLMState(*args)
        joukowski = s.force_method == "joukowski"
        u_surf = (match.surface_velocity(gamma, self._surface_matrix)
                  if self._surface_matrix_fits and joukowski else None)
        if joukowski:
            loads = self._joukowski(new, normals, areas, mid, rel, u_wake, u_surf)
        else:
            loads = self._loads(new, self.lattice.with_vertices(zeta), normals, areas, colloc,
                                mid, rel, rel_c, u_wake, u_surf)
        # made directly, not by dataclasses.replace (a tenth of a millisecond per call)
        return UVLMState(*args, loads, rel), factor, far

    def loads(self, state: UVLMState) -> F.Loads:
        """Forces of a state (recomputing the wake-induced velocities).

        Parameters
        ----------
        state
            The state; the atmosphere is evaluated at its vertices and time.
        """
        nu = self.atmosphere(state.zeta, state.time)
        return self._loads_from_arrays(state, nu)

    def vertex_forces(self, zeta: np.ndarray, zeta_dot: np.ndarray, nu: np.ndarray,
                      gamma: np.ndarray, gamma_dot: np.ndarray, wake: np.ndarray,
                      wake_gamma: np.ndarray, wake_rows: int) -> np.ndarray:
        """Vertex forces ``fa`` ``(Kz, 3)`` (N) as a plain function of the UVLM variables.

        Parameters
        ----------
        zeta, zeta_dot, nu
            ``(Kz, 3)`` surface vertices (m), their velocities and the atmospheric velocity at
            them (m/s).
        gamma, gamma_dot
            ``(K,)`` ring circulation (m^2/s) and its rate (m^2/s^2).
        wake, wake_gamma, wake_rows
            Wake vertices ``(Kzw, 3)`` (m), circulation ``(Kw,)`` and number of formed rows.
        """
        state = UVLMState(0, 0.0, np.asarray(zeta, float), np.asarray(zeta_dot, float),
                          np.asarray(gamma, float), np.asarray(gamma_dot, float),
                          np.asarray(wake, float), np.asarray(wake_gamma, float), wake_rows)
        return self._loads_from_arrays(state, np.asarray(nu, float)).vertex_forces

    def boundary_residual(self, zeta: np.ndarray, zeta_dot: np.ndarray, nu: np.ndarray,
                          gamma: np.ndarray, wake: np.ndarray, wake_gamma: np.ndarray,
                          wake_rows: int) -> np.ndarray:
        """Normalwash at the ring centres ``A Gamma + Aw Gamma_w + W (nu - zeta_dot)`` (m/s),
        ``(K,)``: zero for a solution of eq 2.3.

        Parameters
        ----------
        zeta, zeta_dot, nu
            ``(Kz, 3)`` surface vertices (m), their velocities and the atmospheric velocity at
            them (m/s).
        gamma
            ``(K,)`` ring circulation (m^2/s).
        wake, wake_gamma, wake_rows
            Wake vertices ``(Kzw, 3)`` (m), circulation ``(Kw,)`` and number of formed rows.
        """
        zeta = np.asarray(zeta, float)
        lat = self.lattice.with_vertices(zeta)
        normals, _ = lat.normals_and_areas()
        colloc = lat.operators.centre @ zeta
        p1, p2 = zeta[self.seg_ends[:, 0]], zeta[self.seg_ends[:, 1]]
        w1, w2, wg = self._wake_segments(np.asarray(wake, float), np.asarray(wake_gamma, float),
                                         wake_rows)
        u = (induced_velocity(colloc, p1, p2, self._net(np.asarray(gamma, float),
                                                        self.seg_rings), self.settings.cutoff)
             + self._wake_velocity(colloc, w1, w2, wg, self.settings.cutoff)
             + lat.operators.centre @ (np.asarray(nu, float) - zeta_dot))
        return np.einsum("ij,ij->i", u, normals)

    def _loads_from_arrays(self, state: UVLMState, nu: np.ndarray) -> F.Loads:
        zeta = state.zeta
        lat = self.lattice.with_vertices(zeta)
        normals, areas = lat.normals_and_areas()
        ops = lat.operators
        colloc = ops.centre @ zeta
        mid = ops.midpoint @ zeta
        w1, w2, wg = self._wake_segments(state.wake, state.wake_gamma, state.wake_rows)
        u_wake = self._wake_velocity(np.concatenate([colloc, mid]), w1, w2, wg,
                                     self.settings.cutoff)
        rel = nu - state.zeta_dot
        rel_c = ops.centre @ rel
        return self._loads(state, lat, normals, areas, colloc, mid, rel, rel_c, u_wake)

    def _loads(self, state, lat, normals, areas, colloc, mid, rel, rel_c, u_wake,
               u_surf=None) -> F.Loads:
        """Forces of a state; ``u_surf`` ``(S, 3)``: the surface's velocity at the segment
        midpoints if known (Joukowski; m/s)."""
        s = self.settings
        k = lat.n_rings
        zeta = state.zeta
        seg_gamma = self._net(state.gamma, self.seg_rings)
        p1, p2 = zeta[self.seg_ends[:, 0]], zeta[self.seg_ends[:, 1]]
        if s.force_method == "joukowski":
            if u_surf is None:
                u_surf = induced_velocity(mid, p1, p2, seg_gamma, s.cutoff)
            v = u_surf + u_wake[k:] + apply_operator(lat.operators.midpoint, rel)
            bound = seg_gamma.copy()
            if state.wake_rows > 0:
                bound[self.te_segments] += state.wake_gamma[self.wake_first_rings]
            fa = F.joukowski(lat, self.seg_ends, bound, v, areas, normals, state.gamma_dot,
                             s.density)
        else:
            c = self.chordwise
            u_bc = induced_velocity(colloc, p1[c], p2[c], seg_gamma[c], s.cutoff)
            # The wake's first spanwise segments lie on the trailing edge; counted with the
            # surface's trailing-edge segments they leave only the shed vorticity.
            te = self.te_segments
            u_w = u_wake[:k] + induced_velocity(colloc, p1[te], p2[te], seg_gamma[te], s.cutoff)
            fa = F.katz_plotkin(lat, state.gamma, state.gamma_dot, rel_c, u_w, u_bc,
                                normals, areas, s.density)
        return F.loads_from_vertex_forces(zeta, fa, np.asarray(s.moment_reference))

    def run(self, kinematics: Callable[[float], tuple[np.ndarray, np.ndarray]], steps: int,
            state: UVLMState | None = None, rigid: bool | None = None,
            progress: bool = False) -> Iterator[UVLMState]:
        """Time-march ``steps`` steps, yielding the state after each.

        Parameters
        ----------
        kinematics
            ``t -> (zeta, zeta_dot)``, e.g. from :mod:`aeroctrl.aero.kinematics`.
        steps
            Number of steps.
        state
            Initial state; default an impulsive start from the kinematics at ``t = 0``.
        rigid
            Factorise the AIC once; default ``kinematics.rigid`` if present, else ``False``.
        progress
            Show a tqdm progress bar.
        """
        if rigid is None:
            rigid = bool(getattr(kinematics, "rigid", False))
        if state is None:
            z, zd = kinematics(0.0)
            state = self.initial_state(z, zd)
        factor = None
        it = range(steps)
        if progress:
            from tqdm.auto import tqdm

            it = tqdm(it, desc="UVLM", unit="step", leave=False)
        for _ in it:
            t = state.time + self.settings.time_step
            z, zd = kinematics(t)
            state, f = self.step(state, z, zd, factor if rigid else None)
            factor = f if rigid else None
            yield state


def _run_or_index(idx: np.ndarray) -> slice | np.ndarray:
    """``slice(a, b)`` for an index array that is the run ``a, a + 1, .., b - 1`` (the same
    elements, without a gather), else the array itself."""
    idx = np.asarray(idx, dtype=np.int64)
    if idx.size and np.array_equal(idx, np.arange(idx[0], idx[0] + idx.size)):
        return slice(int(idx[0]), int(idx[0]) + idx.size)
    return idx


def uvlm_from_case(case: Case, atmosphere: Atmosphere | None = None) -> tuple[UVLM, dict]:
    """The UVLM of a case with its undeformed lattice.

    Parameters
    ----------
    case
        A case with ``[flight]`` and ``[aero]`` sections.
    atmosphere
        Velocity field; default the case's free stream and ``[gust]``
        (:func:`~aeroctrl.aero.gusts.atmosphere_from_case`).

    Returns
    -------
    uvlm
        The :class:`UVLM`.
    sections
        Section geometry (:class:`~aeroctrl.lattice.SurfaceSections`) by surface name.
    """
    lattice, sections = build_lattice(case)
    atm = atmosphere if atmosphere is not None else atmosphere_from_case(case)
    return UVLM(lattice, UVLMSettings.from_case(case), atm), sections
