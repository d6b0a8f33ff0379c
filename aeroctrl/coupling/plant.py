"""The nonlinear aeroelastic plant: UVLM-beam time stepping (thesis section 4.2.2, fig 4.3),
strongly coupled by default, behind a ``step(u) -> y`` interface.

One step ``n -> n+1``:

1. flap command ``u`` (rad, deviation from the reference deflection) through the actuator
   limits: ``|beta_(n+1) - beta_n| <= rate_limit dt``, then ``|beta_(n+1)| <= limit``;
   ``beta_dot_(n+1) = (beta_(n+1) - beta_n) / dt``.  The flap at ``n+1`` is prescribed by the
   command: it is not iterated;
2. an *interface evaluation* with beam loads ``Q``: the beam advances from its state at ``n`` by
   Newmark-beta with Newton sub-iterations (:func:`aeroctrl.beam.step`, convergence
   ``||r_k|| / ||r_0|| < eps_2``; its accelerations at ``n+1`` satisfy the equations of motion
   under ``Q`` plus gravity and the case's own loads); the lattice and its velocities follow
   from the new beam state and flap (eqs 4.2-4.3); the UVLM steps from its state at ``n`` on
   them (:meth:`aeroctrl.aero.uvlm.UVLM.step`, a pure function: wake convection, prescribed or
   free, in the atmosphere with its gusts at ``t_(n+1)``; circulation; Joukowski or
   Katz-Plotkin forces); the new forces give the follower nodal loads ``Q~`` on the new beam
   state (eqs 4.14-4.15);
3. the coupling (``PlantSettings.coupling``):

   * ``"strong"`` (default): evaluations are repeated from the same states at ``n`` until the
     loads are consistent, ``Q~ = Q`` to ``fsi_tolerance`` (relative change of the nodal load
     vector against its deviation from the reference; :mod:`aeroctrl.coupling.fsi`), the
     first with the loads of the last three steps extrapolated to ``n+1`` (``fsi_predictor``;
     the loads of step ``n`` with ``"previous"`` or after a reset), the next ones from an
     interface quasi-Newton update
     (IQN-ILS reusing the secant pairs of the last ``fsi_reuse`` steps; Aitken relaxation or
     constant relaxation as options).  The beam thus steps under the aerodynamic loads of
     ``n+1``: the residual of eq 4.17 with ``Q_ext`` at ``n+1``.  Each step records its
     iteration count and final residual (:attr:`PlantState.fsi`,
     :attr:`NonlinearPlant.fsi_history`, the ``fsi_*`` arrays of :meth:`NonlinearPlant.run`);
     a step that does not converge within ``fsi_max_iterations`` raises
     :class:`~aeroctrl.errors.ConvergenceError` with the residual history (or warns,
     ``fsi_nonconvergence = "warn"``);
   * ``"staggered"``: the thesis's loosely coupled scheme (eq 4.17): one evaluation with the
     loads of step ``n`` -- exactly the first evaluation of the strong scheme with
     ``fsi_predictor = "previous"`` and ``fsi_near_wake_rows = None``.  It lags the
     loads by a step, which adds numerical damping (Goland GLA case, 140 m/s, M = 6, N = 8:
     the flutter mode's damping ratio 0.029 becomes 0.070, and the response to a flap step
     differs from the monolithic model's by 21 % of its peak in torsion).

   With a rigid structure or without aerodynamics the loads do not feed back: one evaluation,
   whatever the coupling.

   The sub-iterations of one step share what does not depend on the iterate: the convected
   wake, the velocity of the wake beyond its first ``fsi_near_wake_rows`` rows (evaluated once
   per step on the first sub-iteration's lattice; ``None`` re-evaluates every row, the exact
   path), that far wake evaluated in single precision (``fsi_far_wake_precision``) and beyond
   ``fsi_far_wake_interpolation_rows`` interpolated from nodes on the lattice to a tolerance
   (``fsi_far_wake_interpolation``, :mod:`aeroctrl.aero.far_wake_interp`), and the
   first sub-iteration's AIC factorisation (later ones solve their own AIC by iterative
   refinement to round-off; the first one does the same with an earlier step's,
   ``fsi_aic_reuse``) and the beam's Newton matrix at the step's predictor
   (``fsi_beam_tangent``; each solve still converges to its tolerance); see
   :meth:`aeroctrl.aero.uvlm.UVLM.step_frozen_far_wake` and docs/plant-speed.md (results and
   speed of this fast path against the exact one on the Goland GLA case).

The converged plant is the discrete system of the monolithic linear model
(:func:`aeroctrl.coupling.linear.coupled.physical_model`, thesis eqs 4.18-4.19): the Newmark beam of
eq 3.38 whose update ``n -> n+1`` uses the loads of ``n`` and of ``n+1`` (``u`` and ``u+``),
with ``u[n+1]`` the loads of the linear UVLM's forces at ``n+1`` on the beam state at ``n+1``
(eq 2.40's ``C x_a+ + D (S x_s+ + flaps + gust)``), and the UVLM at ``n+1`` on the lattice of
the beam at ``n+1`` with the flap and gust inputs of ``n+1``.  At small amplitude the two agree
to the solver tolerances (tests/coupling/test_strong_coupling.py).  Flap timing: the command
``u`` passed to :meth:`NonlinearPlant.step` at sample ``n`` is the deflection at ``n+1``, i.e.
the linear model's input ``w[n+1]`` (``inputs_at_next_step``: ``DiscreteLTI.simulate`` with
``w[n+1] = u[n]``, ``w[0] = 0``).  This is the project's one timing convention: the linear
plants of :mod:`aeroctrl.sim` and the controllers take such models in their command form
(:meth:`aeroctrl.lti.DiscreteLTI.command_form`), so a closed loop on the linear model and on
this plant agree (tests/workflows/test_gla.py).

Range (the UVLM is inviscid potential flow over a thin lattice: it has no stall and no flap
separation). The flap is limited by default to :data:`DEFAULT_FLAP_LIMIT` (30 deg) whatever is
commanded (``PlantSettings.flap_limit``; ``inf`` to lift it on purpose), a NaN or infinite
command is a ``ValueError`` at :meth:`NonlinearPlant.step`, a case with
``|flight.alpha_deg| >= 90`` is refused, and the plant watches the local incidence of every
spanwise station (the angle between the relative flow, averaged along the chord, and the chord
line of the deformed lattice, flap included): beyond ``PlantSettings.attached_flow_deg``
(:data:`ATTACHED_FLOW_DEG`, 15 deg) -- at the reference or when a gust drives it there -- it
warns (:class:`PlantRangeWarning`, once per run), records the event in
:attr:`NonlinearPlant.range_warnings` (which the closed-loop runner copies into its result's
``warnings``) and reports the largest incidence per sample (``incidence_deg`` of
:meth:`NonlinearPlant.run`, :attr:`PlantOutput.incidence_deg`).

The plant starts at its reference: by default the static aeroelastic equilibrium
(:func:`~aeroctrl.coupling.static.solve_static_aeroelastic`) with the steady UVLM solution on it
and a fully developed planar wake of the case's length -- a fixed point of the stepping, so the
plant stays there without a disturbance.  Outputs are deviations from that reference; the same
reference is what linear models are built about, and :meth:`NonlinearPlant.linear_state`
(:mod:`aeroctrl.coupling.coordinates`) expresses the plant's state in their coordinates.

The per-step work is Numba (interface maps, Biot-Savart, beam element loops) and LAPACK (AIC
and beam factorisations); the Python layer only sequences it.  On a loaded 2-core machine the
small dense factorisations run far faster single-threaded, so by default each step limits Numba
and BLAS to one thread (``PlantSettings.threads``; BLAS limiting needs ``threadpoolctl``).

Free flight (``beam.boundary = "free_flying"``, :mod:`~aeroctrl.coupling.plant_flight`): the
same step with the body freedoms -- the beam integrates the A frame's velocity, attitude and
position, the lattice follows A in the inertial frame G where the air moves at the free stream
(the convention of the free-flying linear model), the wake is shed and convected in G, gusts
act at the lattice's inertial positions, gravity (``flight.gravity``) follows the attitude.
The reference is the undeformed aircraft at rest in the moving air unless a
:class:`~aeroctrl.coupling.plant_flight.FlightReference` or a level-flight trim
(:class:`~aeroctrl.coupling.trim.TrimResult`, ``"trim"``: gravity, thrust as a constant body
load, the trim's flaps as the flap reference, its converged steady wake) is given;
outputs add :data:`~aeroctrl.coupling.channels.FLIGHT_OUTPUTS` (body velocity and rates,
attitude, altitude, load factor) and the tip displacement becomes the elastic one (relative
to A).  Checked against the free-flying linear model in tests/coupling/test_free_flying_plant.py.

Modules: this one holds :class:`NonlinearPlant` (construction, the step and its FSI loop);
:mod:`~aeroctrl.coupling.plant_eval` the interface evaluation, the first loads of a step and
the state record; :mod:`~aeroctrl.coupling.plant_settings` the settings and range limits,
:mod:`~aeroctrl.coupling.plant_state` the state and output records,
:mod:`~aeroctrl.coupling.plant_runs` the runs and the local incidence.  Their public names are
importable from here.
"""

from __future__ import annotations

import copy
import time
import warnings
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from ..aero.far_wake_interp import FarWakePlans
from ..aero.gusts import SampledGust, VerticalGust, atmosphere_from_case, gust_series
from ..beam.dynamic import SharedTangent
from ..beam.model import BeamState, Loads
from ..beam.rigid import mass_properties
from ..beam.rotations import crv2rot, quat2rot
from ..beam.static import solve_static
from ..beam.strains import root_loads
from ..case.load import Case
from ..errors import ConvergenceError
from . import coordinates as _coords
from . import plant_eval as _eval
from . import plant_flight as _flight
from . import plant_runs as _runs
from .channels import FLIGHT_OUTPUTS, OUTPUTS
from .coordinates import StateLayout
from .fsi import EXACT, FSIRecord, LoadVector, accelerator, solve_step
from .model import Aeroelastic, build_aeroelastic
from .plant_flight import FlightReference
from .plant_settings import (
    ATTACHED_FLOW_DEG,
    DEFAULT_FLAP_LIMIT,
    PlantRangeWarning,
    PlantSettings,
)
from .plant_state import PlantOutput, PlantState
from .static import StaticSolution, solve_static_aeroelastic
from .threads import limited_threads as _threads
from .trim import TrimResult, solve_trim

__all__ = ["ATTACHED_FLOW_DEG", "DEFAULT_FLAP_LIMIT", "FLIGHT_OUTPUTS", "OUTPUTS",
           "FlightReference", "NonlinearPlant", "PlantOutput", "PlantRangeWarning",
           "PlantSettings", "PlantState", "StateLayout"]


class NonlinearPlant:
    """The nonlinear aeroelastic plant (see the module docstring).

    Parameters
    ----------
    system
        From :func:`aeroctrl.coupling.model.build_aeroelastic` (its UVLM's atmosphere carries
        the gusts).
    settings
        :class:`PlantSettings`.
    reference
        The reference condition: a :class:`StaticSolution`, a
        :class:`~aeroctrl.coupling.plant_flight.FlightReference` (free flying: initial beam
        state and attitude, circulation, flaps, constant loads), a
        :class:`~aeroctrl.coupling.trim.TrimResult` or ``"trim"`` (free flying: trimmed level
        flight with gravity, thrust and the trim's flaps, solved here for ``"trim"``;
        :meth:`FlightReference.from_trim`), ``"undeformed"``, or
        ``None`` for the default (the static aeroelastic equilibrium; the undeformed wing for a
        rigid structure; the beam's static equilibrium without aerodynamics; free flying, the
        undeformed aircraft at rest in the moving air, :mod:`~aeroctrl.coupling.plant_flight`).
    progress
        Progress bar for the reference's static solution.

    Examples
    --------
    >>> plant = NonlinearPlant.from_case(load_case("models/goland.toml"),   # doctest: +SKIP
    ...                                  gust=one_minus_cos(17.07, 20.0))
    >>> y = plant.step([0.0])            # one sample, flap at its reference deflection
    """

    def __init__(self, system: Aeroelastic, settings: PlantSettings | None = None,
                 reference: StaticSolution | FlightReference | TrimResult | str | None = None,
                 progress: bool = False) -> None:
        self.system = system
        self.settings = settings or PlantSettings()
        s = self.settings
        alpha = float(system.case.flight.alpha_deg)
        if s.aerodynamics and not abs(alpha) < 90.0:
            raise ValueError(f"flight.alpha_deg = {alpha:g}: the UVLM is attached potential "
                             "flow with no stall; allowed values are |alpha_deg| < 90 (it warns "
                             f"beyond +-{s.attached_flow_deg:g} deg)")
        self._range_reference: str | None = None  # the reference beyond the range
        self._range_first: tuple[float, int] | None = None  # first sample beyond, this run
        self._range_peak = 0.0
        self.dt = float(system.uvlm.settings.time_step)
        m = system.model
        ff = m.free_flying
        bad = [o for o in s.outputs if o in FLIGHT_OUTPUTS] if not ff else []
        if bad:
            raise ValueError(f"PlantSettings.outputs: {bad} are free-flight outputs; this case's "
                             f"beam is clamped (beam.boundary), allowed: {list(OUTPUTS)}")
        if ff and s.structure == "rigid":
            raise ValueError("PlantSettings.structure = 'rigid' holds the beam at its reference, "
                             "which would hold a free-flying aircraft in space; allowed for "
                             "beam.boundary = free_flying: flexible (a stiff beam for a rigid "
                             "aircraft)")
        aero0 = None
        with _threads(s.threads):
            if ff and (reference is None or reference == "undeformed"):
                reference = FlightReference.undeformed(system)
            if reference == "trim" or isinstance(reference, TrimResult):
                if reference == "trim":
                    _flight.require_trimmable(system)
                    reference = solve_trim(system, threads=None)
                reference = _flight.trim_reference(system, reference, s.aerodynamics)
            if isinstance(reference, FlightReference):
                if not ff:
                    raise ValueError("reference = FlightReference: allowed for a free-flying "
                                     "case only (beam.boundary = \"free_flying\"); this beam is "
                                     "clamped")
                ref, aero0 = reference.resolve(system, s.aerodynamics)
            elif isinstance(reference, StaticSolution):
                ref = reference
            elif reference == "undeformed" or (reference is None and s.structure == "rigid"):
                ref = self._undeformed_reference()
            elif reference is None and not s.aerodynamics:
                ref = self._beam_reference()
            elif reference is None:
                ref = solve_static_aeroelastic(system, progress=progress)
            else:
                raise ValueError(f"reference = {reference!r}: allowed are a StaticSolution, a "
                                 "FlightReference or a TrimResult or 'trim' (free flying), "
                                 "'undeformed' or None")
            self.reference = ref
            if aero0 is None:
                aero0 = ref.reference_aero(system) if s.aerodynamics else system.uvlm.steady(
                    ref.zeta, np.zeros_like(ref.zeta))
        # the case's own loads plus a reference's constant ones (a trim's thrust)
        extra = reference.loads if isinstance(reference, FlightReference) else None
        self.constant_loads = m.loads if extra is None else m.loads + extra
        """Loads of every step besides the aerodynamic ones: the case's tip loads plus a
        :class:`FlightReference`'s constant loads (a trim's thrust)."""
        e0 = int(np.nonzero(m.element_member == 0)[0][0])
        self._root = (np.ascontiguousarray(m.connectivity[e0]),
                      np.ascontiguousarray(m.dn_nodes[e0]),
                      np.ascontiguousarray(m.gamma0_nodes[e0]),
                      np.ascontiguousarray(m.kappa0_nodes[e0]),
                      int(list(m.connectivity[e0]).index(m.root_node(0))))
        # free flight: the reference attitude and the weight m g dividing the load factor
        self._flight = ((np.array(ref.beam.quaternion, float),
                         mass_properties(m, ref.beam).mass
                         * system.case.flight.gravity_acceleration) if ff else None)
        c_tip = quat2rot(np.ascontiguousarray(ref.beam.quaternion)) if ff else system.rotation
        self._tip0 = c_tip @ m.positions[system.tip_node]
        # the tip node and its undeformed node frame C_NA (transposed view), for the twist
        tn = system.tip_node
        self._tip_frame = (tn, crv2rot(np.ascontiguousarray(m.crv[tn])).T)
        self.timing = {"structure": 0.0, "interface": 0.0, "aerodynamics": 0.0, "steps": 0,
                       "evaluations": 0}
        self.far_plans = FarWakePlans(system.uvlm.lattice)
        """This plant's far-wake interpolations (their node levels and re-plans follow its own
        history only; new ones on :meth:`reset`)."""
        self._initial = self._with_incidence(
            self._make_state(ref.beam, aero0, ref.flaps, np.zeros_like(ref.flaps), 0))
        self.reference_output = self._initial.output
        self._reference_values: tuple = (None, (), [])  # (reference, names, their values)
        self._state = self._initial
        # strong coupling: the load space, its scales and the accelerator's memory
        sc = system.case.scaling
        self._space = LoadVector(m.n_nodes, sc.chord)
        self._x_ref = self._space.vector(self._initial.aero_loads)
        self._floor = 1e-10 * self._space.norm(self._x_ref) + 1e-12 * sc.force
        self._accelerator = accelerator(s.fsi_acceleration, self._space.weights, s.fsi_reuse,
                                        s.fsi_relaxation)
        self.fsi_history: list[FSIRecord] = []
        """One :class:`~aeroctrl.coupling.fsi.FSIRecord` per step since construction or the
        last :meth:`reset`."""
        # the last states this plant stepped to, newest last (fsi_predictor)
        self._recent: deque[PlantState] = deque(maxlen=3)
        lim = s.attached_flow_deg
        if self._initial.output.incidence_deg > lim:
            self._range_reference = (
                f"local incidence {self._initial.output.incidence_deg:.3g} deg at the "
                f"reference, beyond the attached-flow range +-{lim:g} deg "
                "(PlantSettings.attached_flow_deg): the UVLM has no stall")
            warnings.warn(f"NonlinearPlant: {self._range_reference}", PlantRangeWarning,
                          stacklevel=2)

    # --- construction -------------------------------------------------------------------------
    @classmethod
    def from_case(cls, case: Case, settings: PlantSettings | None = None, *,
                  gust: VerticalGust | SampledGust | Sequence[VerticalGust | SampledGust]
                  | np.ndarray | None = None,
                  reference: StaticSolution | FlightReference | TrimResult | str | None = None,
                  progress: bool = False) -> NonlinearPlant:
        """The plant of a case file: its free stream and ``[gust]``, plus ``gust``.

        Parameters
        ----------
        case
            A case with ``[[surfaces]]`` and a surface-following ``[beam]``.
        settings
            :class:`PlantSettings` (default: strongly coupled, no Newmark damping).
        gust
            Further gusts: one or more :class:`~aeroctrl.aero.gusts.VerticalGust` (e.g. from
            :func:`aeroctrl.aero.gusts.one_minus_cos`) or
            :class:`~aeroctrl.aero.gusts.SampledGust` (turbulence,
            :func:`aeroctrl.aero.gusts.von_karman`), or an arbitrary time series: ``(N,)``
            vertical velocity (m/s, positive up) felt at the most upstream leading edge at
            ``t = k dt`` (the case's ``aero.time_step``), convected downstream with the free
            stream (:func:`aeroctrl.aero.gusts.gust_series`).
        reference
            As for :class:`NonlinearPlant`; with ``"trim"`` or a
            :class:`~aeroctrl.coupling.trim.TrimResult` the system is built with gravity
            whatever ``flight.gravity`` says (the trim balances the weight).
        progress
            Progress bar of the reference's static solution.
        """
        atm = atmosphere_from_case(case)
        if isinstance(gust, np.ndarray):
            front = float(min(sf.origin[0] for sf in case.surfaces))
            gust = gust_series(gust, case.aero.time_step, case.flight.velocity, front)
        if gust is not None:
            single = isinstance(gust, VerticalGust | SampledGust)
            atm = atm.with_gusts([gust] if single else list(gust))
        from .._progress import compile_notice

        with compile_notice("nonlinear plant"):
            trimmed = reference == "trim" or isinstance(reference, TrimResult)
            system = build_aeroelastic(case, atmosphere=atm, gravity=True if trimmed else None)
            return cls(system, settings, reference, progress)

    def _undeformed_reference(self) -> StaticSolution:
        sysm = self.system
        st = sysm.undeformed()
        nf = sysm.interface.n_flaps
        z, _ = sysm.interface.lattice_kinematics(st)
        return StaticSolution(st, z, np.zeros_like(z), np.zeros(sysm.lattice.n_rings),
                              sysm.model.loads, np.zeros(nf), bool(np.any(sysm.model.gravity)),
                              (), ())

    def _beam_reference(self) -> StaticSolution:
        sysm = self.system
        m = sysm.model
        st = sysm.undeformed()
        if np.any(m.gravity) or np.any(m.loads.dead) or np.any(m.loads.follower):
            st = solve_static(m, m.loads, initial=st)
        z, _ = sysm.interface.lattice_kinematics(st)
        nf = sysm.interface.n_flaps
        return StaticSolution(st, z, np.zeros_like(z), np.zeros(sysm.lattice.n_rings), m.loads,
                              np.zeros(nf), bool(np.any(m.gravity)), (), ())

    # --- interface ----------------------------------------------------------------------------
    @property
    def input_names(self) -> tuple[str, ...]:
        """The inputs: flap deflections (rad, deviation from the reference)."""
        return self.system.interface.flap_names

    @property
    def output_names(self) -> tuple[str, ...]:
        """The outputs of :meth:`step` (deviations from the reference)."""
        return self.settings.outputs

    @property
    def n_inputs(self) -> int:
        return len(self.input_names)

    @property
    def n_outputs(self) -> int:
        return len(self.output_names)

    @property
    def state(self) -> PlantState:
        """The current state (immutable)."""
        return self._state

    @property
    def time(self) -> float:
        return self._state.time

    @property
    def reference_state(self) -> PlantState:
        """The plant's reference sample (t = 0): the static equilibrium (``.beam``) with the
        steady UVLM state on it and the plant's fully developed wake (``.aero``) -- the
        reference a linear model must be built about (with :attr:`reference`'s forces for
        :meth:`aeroctrl.coupling.interface.Interface.linearise`)."""
        return self._initial

    def reset(self, state: PlantState | BeamState | None = None) -> None:
        """Back to the reference, or to a given state.

        Clears :attr:`fsi_history` and the secant memory of the strong coupling (a reset plant
        repeats its results).

        Parameters
        ----------
        state
            ``None`` (the reference), a :class:`PlantState`, or a
            :class:`~aeroctrl.beam.model.BeamState` with the reference aerodynamics (its
            accelerations are made consistent).
        """
        self.fsi_history = []
        self._accelerator.reset()
        self._recent.clear()
        self.far_plans = FarWakePlans(self.system.uvlm.lattice)
        self._range_first = None
        self._range_peak = 0.0
        if state is None:
            self._state = self._initial
        elif isinstance(state, PlantState):
            self._state = state
        else:
            s0 = self._initial
            self._state = self._make_state(state, s0.aero, s0.flaps, s0.flap_rates, 0)

    def output(self, state: PlantState | None = None) -> np.ndarray:
        """The outputs of a state as deviations from the reference.

        Parameters
        ----------
        state
            Default the current one.

        Returns
        -------
        np.ndarray
            ``(n_outputs,)`` in :attr:`output_names` order.
        """
        out = (state or self._state).output
        names = self.settings.outputs
        ref = self._reference_values
        if ref[0] is not self.reference_output or ref[1] != names:  # read once per reference
            ref = self._reference_values = (self.reference_output, names,
                                            [self.reference_output.value(n) for n in names])
        return np.array([out.value(n) - r for n, r in zip(names, ref[2], strict=True)])

    def root_loads(self, state: PlantState | None = None) -> np.ndarray:
        """``[F; M]`` (6,) that the wing exerts on its root support at a state (default the
        current one), G frame (N, N m, moment about the root node): internal, inertial,
        gravity and applied (aerodynamic) forces balanced at the root node
        (:func:`aeroctrl.beam.strains.root_loads`); for a mirrored wing the shared root node
        carries both halves.

        Parameters
        ----------
        state
            Default the current one.
        """
        st = state or self._state
        m = self.system.model
        rl = root_loads(m, st.beam, st.loads, node=m.root_node(0))
        c = quat2rot(np.ascontiguousarray(st.beam.quaternion))
        return np.concatenate([c @ rl[:3], c @ rl[3:]])

    def step(self, u: Sequence[float] | np.ndarray | None = None) -> np.ndarray:
        """Advance one sample ``dt``.

        Parameters
        ----------
        u
            ``(n_inputs,)`` flap command (rad, deviation from the reference deflection): the
            flap deflection the actuator reaches at the end of the step (within its limits),
            ramping linearly over it; ``None`` for zero.

        Returns
        -------
        np.ndarray
            The outputs at the new time (deviations, :attr:`output_names`).
        """
        nf = self.n_inputs
        if u is None:
            u = np.zeros(nf)
        else:
            try:
                u = np.asarray(u, float).reshape(-1)
            except (TypeError, ValueError):
                raise ValueError(f"NonlinearPlant.step: u = {u!r:.40}: allowed values are "
                                 f"({nf},) finite flap commands (rad)") from None
            if u.size != nf:
                raise ValueError(f"NonlinearPlant.step: u has {u.size} entries, the plant has "
                                 f"{nf} flap inputs {list(self.input_names)} (rad)")
            if not np.all(np.isfinite(u)):
                raise ValueError(f"NonlinearPlant.step: u = {u.tolist()}: flap commands must "
                                 "be finite (rad)")
        with _threads(self.settings.threads):
            self._state = self._advance(self._state, self.reference.flaps + u)
        self._recent.append(self._state)
        return self.output()

    def run(self, steps: int, inputs: np.ndarray | Callable[[float, np.ndarray], Any] |
            None = None, progress: bool = False) -> dict[str, np.ndarray]:
        """Run ``steps`` samples from the current state.

        Parameters
        ----------
        steps
            Number of samples.
        inputs
            ``(steps, n_inputs)`` flap commands (rad), or ``(t, y) -> u`` called with the time
            of the sample being computed and the last outputs; default zero.
        progress
            Show a progress bar.

        Returns
        -------
        dict
            ``time`` (steps + 1,), ``y`` (steps + 1, n_outputs) deviations, ``u``
            (steps, n_inputs), ``flaps`` (steps + 1, nf), ``root_strains`` (steps + 1, 6),
            ``tip_displacement`` (steps + 1, 3) (from undeformed), ``aero_force``
            (steps + 1, 3), ``incidence_deg`` (steps + 1,) (largest local incidence
            magnitude, :attr:`PlantOutput.incidence_deg`), plus every output of
            :data:`OUTPUTS` (free flying also of :data:`FLIGHT_OUTPUTS`) by name (totals), and per
            step ``fsi_iterations`` (steps,) (interface evaluations: 1 for the staggered
            scheme) and ``fsi_residual`` (steps,) (final relative residual of the interface
            loads, :class:`~aeroctrl.coupling.fsi.FSIRecord`).
        """
        return _runs.run(self, steps, inputs, progress)

    # --- stepping -----------------------------------------------------------------------------
    def _advance(self, st: PlantState, command: np.ndarray) -> PlantState:
        s = self.settings
        dt = self.dt
        b_prev = st.flaps
        b = np.clip(command, b_prev - s.flap_rate_limit * dt, b_prev + s.flap_rate_limit * dt)
        b = np.clip(b, -s.flap_limit, s.flap_limit)
        b_rate = (b - b_prev) / dt

        iterate = (s.coupling == "strong" and s.structure == "flexible" and s.aerodynamics)
        # the far wake of this step, shared by its sub-iterations (fsi_near_wake_rows)
        far: list = [None] if iterate and s.fsi_near_wake_rows is not None else []
        # the beam's Newton matrix at this step's predictor, shared by its sub-iterations
        tangent = SharedTangent() if iterate and s.fsi_beam_tangent == "shared" else None

        def evaluate(x: Loads | np.ndarray) -> tuple[np.ndarray, tuple]:
            loads = x if isinstance(x, Loads) else self._space.loads(x)
            new = self._evaluate(st, loads, b, b_rate, far, tangent)
            return self._space.vector(new[-1]), new

        if not iterate:  # one evaluation: the staggered scheme, or loads that do not feed back
            xt, new = evaluate(st.aero_loads)
            record = EXACT if s.coupling == "strong" else self._staggered_record(st, xt)
        else:
            where = f"at t = {st.time + dt:.6g} s (step {st.step + 1})"
            start = self._predictor(st)
            try:
                new, record = solve_step(evaluate, start, self._space, self._x_ref, self._floor,
                                         self._accelerator, s.fsi_tolerance,
                                         s.fsi_max_iterations, s.fsi_nonconvergence, where)
            except ConvergenceError:
                if start is st.aero_loads:
                    raise
                # an extrapolated start can overshoot after a jump in the loads (2x the jump
                # for the quadratic): once more from the loads of step n, the secant history
                # of the failed attempt discarded
                self._accelerator.reset()
                new, record = solve_step(evaluate, st.aero_loads, self._space, self._x_ref,
                                         self._floor, self._accelerator, s.fsi_tolerance,
                                         s.fsi_max_iterations, s.fsi_nonconvergence,
                                         where + ", retried from the previous loads")
        # the state and outputs of the accepted evaluation only; its local incidence from the
        # relative velocity the UVLM step evaluated on the same lattice at the same time
        aero = new[1]
        peak = (self._incidence_peak(_runs.local_incidence_deg(
            self.system, aero, aero.time, aero.relative_velocity))
            if s.aerodynamics and aero.relative_velocity is not None else None)
        t0 = time.perf_counter()
        new = self._make_state(*new, fsi=record, incidence_deg=peak)
        self.timing["interface"] += time.perf_counter() - t0
        self.timing["steps"] += 1
        self.fsi_history.append(record)
        if peak is None:
            new = self._with_incidence(new)
        self._check_range(new)
        return new

    # --- range --------------------------------------------------------------------------------
    @property
    def range_warnings(self) -> tuple[str, ...]:
        """One line per range event: the reference beyond the attached-flow range, and the
        samples since construction or the last :meth:`reset` whose local incidence went
        beyond it (first time and peak)."""
        out = [] if self._range_reference is None else [self._range_reference]
        if self._range_first is not None:
            t, k = self._range_first
            out.append(f"local incidence up to {self._range_peak:.3g} deg, beyond the "
                       f"attached-flow range +-{self.settings.attached_flow_deg:g} deg from "
                       f"t = {t:.6g} s (step {k}) (PlantSettings.attached_flow_deg): the UVLM "
                       "has no stall, so the loads there are those of a wing that cannot "
                       "stall")
        return tuple(out)

    def local_incidence_deg(self, state: PlantState | None = None) -> np.ndarray:
        """The local incidence (deg) of every spanwise station of every surface: the angle
        between the relative flow (atmosphere, gusts included, minus the lattice velocity,
        averaged along the chord) and the chord line (leading to trailing edge of the
        deformed lattice, flap included), positive nose-up; empty without aerodynamics.

        Parameters
        ----------
        state
            Default the current one.
        """
        st = state or self._state
        if not self.settings.aerodynamics:
            return np.zeros(0)
        return _runs.local_incidence_deg(self.system, st.aero, st.time)

    @staticmethod
    def _incidence_peak(inc: np.ndarray) -> float:
        """The largest ``|local incidence|`` (deg) of a :meth:`local_incidence_deg` array."""
        return float(np.max(np.abs(inc))) if inc.size else 0.0

    def _with_incidence(self, st: PlantState) -> PlantState:
        peak = self._incidence_peak(self.local_incidence_deg(st))
        return replace(st, output=replace(st.output, incidence_deg=peak))

    def _check_range(self, st: PlantState) -> None:
        """Record (and warn, once per run) a local incidence beyond the attached-flow range."""
        lim = self.settings.attached_flow_deg
        peak = st.output.incidence_deg
        if not peak > lim:
            return
        self._range_peak = max(self._range_peak, peak)
        if self._range_first is None:
            self._range_first = (st.time, st.step)
            warnings.warn(f"NonlinearPlant: local incidence {peak:.3g} deg at t = "
                          f"{st.time:.6g} s (step {st.step}), beyond the attached-flow range "
                          f"+-{lim:g} deg: the UVLM has no stall (see range_warnings)",
                          PlantRangeWarning, stacklevel=4)

    # --- the interface evaluation and the state record (coupling.plant_eval) --------------
    _predictor = _eval.predictor
    _staggered_record = _eval.staggered_record
    _evaluate = _eval.evaluate
    _aero_loads = _eval.aero_nodal_loads
    _make_state = _eval.make_state

    # --- linear coordinates -------------------------------------------------------------------
    def linear_state(self, layout: StateLayout | None = None,
                     state: PlantState | None = None) -> np.ndarray:
        """The plant's state in the coordinates of a linear model about the same reference
        (:func:`aeroctrl.coupling.coordinates.linear_state`).

        Parameters
        ----------
        layout
            Which blocks, in which order and scaling (:class:`StateLayout`); default the
            thesis's eq 4.19 (SI).
        state
            Default the current state.

        Returns
        -------
        np.ndarray
            Deviation from the reference, concatenated in ``layout.blocks`` order.
        """
        return _coords.linear_state(self, layout, state)

    def state_from_linear(self, x: np.ndarray, layout: StateLayout | None = None
                          ) -> PlantState:
        """The plant state at the reference time whose :meth:`linear_state` is ``x`` -- the
        inverse map (:func:`aeroctrl.coupling.coordinates.state_from_linear`), e.g. to start
        the plant on a linear model's eigenvector; pass it to :meth:`reset`.

        Parameters
        ----------
        x
            The linear model's state vector (deviations from the reference).
        layout
            Its :class:`StateLayout` (default eq 4.19's, SI).
        """
        return _coords.state_from_linear(self, x, layout)

    def warm_up(self) -> float:
        """Compile (or load) the kernels with one step from a copy of the reference; returns
        seconds. The plant's state is left unchanged."""
        t0 = time.perf_counter()
        saved, timing = self._state, dict(self.timing)
        history, acc = list(self.fsi_history), copy.deepcopy(self._accelerator)
        recent, plans = copy.copy(self._recent), self.far_plans
        self.far_plans = FarWakePlans(self.system.uvlm.lattice)
        try:
            self.step()
        finally:
            self._state, self.timing, self.far_plans = saved, timing, plans
            self.fsi_history, self._accelerator, self._recent = history, acc, recent
        return time.perf_counter() - t0

