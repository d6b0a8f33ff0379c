"""Settings of the nonlinear aeroelastic plant and its range limits (validated on construction).

:class:`PlantSettings` is what :class:`~aeroctrl.coupling.plant.NonlinearPlant` is configured
with (structure, coupling, tolerances, actuator limits, outputs); :data:`DEFAULT_FLAP_LIMIT` and
:data:`ATTACHED_FLOW_DEG` are the edges of the range the UVLM represents, and
:class:`PlantRangeWarning` is raised when a run leaves it.  All names are importable from
:mod:`aeroctrl.coupling.plant`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..aero.far_wake_interp import check_coarsening, check_interpolation_tolerance
from .channels import FLIGHT_OUTPUTS, OUTPUTS
from .fsi import ACCELERATIONS, COUPLINGS, NONCONVERGENCE

DEFAULT_FLAP_LIMIT = float(np.radians(30.0))
"""Default flap deflection limit (rad, 30 deg): beyond it a plain flap separates, which the UVLM
(attached potential flow) cannot represent."""

ATTACHED_FLOW_DEG = 15.0
"""Default edge of the attached-flow range of local incidence (deg): a thin wing stalls near
it, and the UVLM, which has no stall, over-predicts the loads beyond."""


class PlantRangeWarning(UserWarning):
    """The plant ran outside the range its aerodynamics represent (local incidence beyond the
    attached-flow range: the UVLM has no stall)."""


@dataclass(frozen=True)
class PlantSettings:
    """Settings of the nonlinear plant.

    Parameters
    ----------
    structure
        ``"flexible"`` (the beam moves) or ``"rigid"`` (the beam is held at the reference:
        pure UVLM with flap motion; refused for a free-flying case, which it would hold in
        space).
    aerodynamics
        ``False`` drops the aerodynamic loads (and skips the UVLM): pure beam dynamics.
    newmark_damping
        Algorithmic damping ``alpha`` of eq 3.27 (``theta1 = 1/2 + alpha``); the thesis's gust
        runs use 0.005 ("0.5 % Newmark damping"), 0 is the energy-conserving trapezoidal rule.
        A linear model compared with the plant must use the same value.
    tolerance
        ``eps_2`` of the Newton sub-iterations (thesis 1e-5).
    newton
        ``"modified"`` (reuse the iteration matrix within a step) or ``"full"``.
    flap_limit
        Largest flap deflection magnitude (rad), default :data:`DEFAULT_FLAP_LIMIT` (30 deg);
        ``inf`` for none (on purpose: the UVLM has no flap separation).
    flap_rate_limit
        Largest flap rate magnitude (rad/s); ``inf`` for none.
    attached_flow_deg
        Local incidence (deg) beyond which the plant warns (:class:`PlantRangeWarning`),
        default :data:`ATTACHED_FLOW_DEG`; ``0 < attached_flow_deg < 90``.
    outputs
        Names from :data:`~aeroctrl.coupling.channels.OUTPUTS` (and, for a free-flying case,
        :data:`~aeroctrl.coupling.channels.FLIGHT_OUTPUTS`) returned by
        :meth:`NonlinearPlant.step`, in order.
    threads
        Numba and BLAS threads used inside a step (``None``: leave as they are).
    coupling
        ``"strong"`` (default: FSI sub-iterations in every step until the interface loads are
        consistent, see the module docstring) or ``"staggered"`` (the thesis's loosely coupled
        scheme, eq 4.17: the beam steps under the loads of step ``n``).
    fsi_tolerance
        Strong coupling: relative residual ``rho`` of the interface loads to reach in every
        step (:mod:`aeroctrl.coupling.fsi`: change of the nodal loads over the last
        sub-iteration relative to their deviation from the reference).
    fsi_max_iterations
        Strong coupling: interface evaluations (beam step + UVLM step) allowed per step.
    fsi_acceleration
        ``"iqn-ils"`` (interface quasi-Newton, default), ``"aitken"`` (dynamic relaxation) or
        ``"none"`` (constant relaxation ``fsi_relaxation``).
    fsi_reuse
        IQN-ILS: time steps whose secant pairs are reused (0: none).
    fsi_relaxation
        Relaxation factor of an update without secant information (the first of a run, every
        update with ``"none"``; Aitken's initial factor).
    fsi_nonconvergence
        ``"raise"`` (default: :class:`~aeroctrl.errors.ConvergenceError` with the residual
        history) or ``"warn"`` (:class:`~aeroctrl.coupling.fsi.FSIConvergenceWarning`, the last
        sub-iteration is accepted and recorded as not converged).
    fsi_near_wake_rows
        Strong coupling: wake vertex rows (from the trailing edge) whose induced velocity is
        re-evaluated on the lattice of every FSI sub-iteration; the rows beyond are the same
        in every sub-iteration of a step and their velocity is evaluated once per step, on the
        first sub-iteration's lattice (:meth:`aeroctrl.aero.uvlm.UVLM.step_frozen_far_wake`).
        ``None``: every row on every sub-iteration (the exact path).  The difference is the far
        wake's velocity change over the lattice's motion between sub-iterations of one step
        (first order in that motion: ``|grad u| |d zeta|``); on the Goland GLA case it is
        below the FSI tolerance with 2 rows (the default) as with 8 (the earlier default; the
        coarse closed loop of tests/coupling/test_plant_speed.py: the same outputs to 4.5e-8
        of peak; tests/coupling/test_frozen_wake.py measures the velocity change, 1.4e-7 m/s
        for a lattice motion of 1.3e-7 m between sub-iterations).
    fsi_far_wake_precision
        Arithmetic of that once-per-step far wake (with ``fsi_near_wake_rows``): ``"single"``
        (default: float32 per segment, :func:`aeroctrl.aero.kernels.induced_velocity_single`;
        2.2x faster, error below ``5e-5`` of the absolute-strength speed, measured ``7e-8``
        of it on the Goland GLA case) or ``"double"``.  The float32 sums are vectorised for
        the host CPU, so results differ between machines in the last ~1e-7; their order is not
        mirror-symmetric, so a symmetric wing's antisymmetric modes are seeded at that level
        (an unstable antisymmetric root, hidden in a symmetric run, then grows from ~1e-7:
        ``"double"`` for long runs where that matters).
    fsi_far_wake_interpolation
        That once-per-step far wake (with ``fsi_near_wake_rows``) evaluated at a grid of nodes
        in the lattice's parametric coordinates and interpolated to its ring centres and
        segment midpoints (:mod:`aeroctrl.aero.far_wake_interp`: Chebyshev-Lobatto in chord,
        piecewise in span with blocks ending at the lattice's kinks, node counts from the
        tolerance, an a-posteriori check at the targets nearest the node grid's cell centres
        accepting at half the tolerance, direct values where a
        deflected flap's kink leaves the interpolant, every target evaluated when the check
        fails): the relative tolerance ``0 < tol <= 0.1`` (any finite real) of the
        interpolated velocity against the far wake's largest speed on the lattice (default
        ``1e-3``: on the Goland GLA case 108 nodes and 85 check targets instead of 508
        targets, error measured ``9.5e-5``-``3.7e-4`` of that speed; coarse closed loop
        within 1e-5 of the exact path's peaks, tests/coupling/test_plant_speed.py), or
        ``None`` (every target).
    fsi_far_wake_interpolation_rows
        With ``fsi_far_wake_interpolation``: only the wake rows beyond ``max(
        fsi_near_wake_rows, fsi_far_wake_interpolation_rows)`` are interpolated (their
        distance from the lattice sets the node counts); the rows between are evaluated at
        every target once per step.  Integer ``>= 1``, default 8 (a chord behind the trailing
        edge on the Goland GLA case).
    fsi_far_wake_coarsening
        With ``fsi_far_wake_interpolation``: the interpolation starts with this many spanwise
        levels fewer nodes than the a-priori count (each ``2/3`` of the spanwise degree:
        on the Goland GLA case 6 x 18 nodes at level 0, 6 x 13 at 1, 6 x 9 at 2) and moves to
        the next finer level, in the same call, whenever the check fails; the level is kept
        until the plan is made again (:class:`aeroctrl.aero.far_wake_interp.FarWakePlans`).
        The check and the tolerance are unchanged, so an accepted velocity meets the same
        criterion.  Integers ``0 .. 4``, default 1 (on the Goland GLA case 78 nodes and 58
        check targets instead of 108 and 85, never grown in the 551 steps of the benchmark;
        open-loop outputs within 4.7e-7 of peak of the exact path, 4.1e-7 at 0; starting at 2
        it grows once, at step 84, and the outputs are within 2.7e-6); ``0``: the a-priori
        count only.
    fsi_predictor
        First interface loads of a strongly coupled step: ``"extrapolated"`` (default: the
        loads of the last three steps extrapolated quadratically to the new one, linearly
        after two, the loads of step ``n`` after a reset; fewer sub-iterations at the same
        ``fsi_tolerance``; a step whose extrapolated start fails to converge is solved again
        from the loads of step ``n``) or ``"previous"`` (the loads of step ``n``: with
        ``fsi_near_wake_rows = None`` the first evaluation is then exactly the staggered
        step).
    fsi_beam_tangent
        The beam's Newton matrix in the sub-iterations of a strongly coupled step:
        ``"shared"`` (default: the later sub-iterations, which start the beam from the same
        predictor under other loads, begin with the first one's factorised matrix at that
        predictor, :class:`aeroctrl.beam.dynamic.SharedTangent`; each still converges to
        ``tolerance`` and rebuilds the matrix where modified Newton would) or ``"own"`` (each
        builds its own).  Only with ``newton = "modified"``.
    fsi_aic_reuse
        With ``fsi_near_wake_rows``: the first sub-iteration of a step solves its AIC's system
        by iterative refinement with the factorisation of an earlier step's AIC (the one the
        step before used), to the same round-off level as the later sub-iterations
        (:data:`aeroctrl.aero.step_kernels.REFINE_TOLERANCE`), in at most this many
        corrections; when they do not get there it factorises its own AIC, which the next
        steps then reuse.  The circulation is the direct solve's to round-off (on the Goland
        GLA case 2-3 corrections with a factorisation 50 steps old).  Integers ``>= 0``,
        default 3; ``0``: a new factorisation every step.
    """

    structure: str = "flexible"
    aerodynamics: bool = True
    newmark_damping: float = 0.0
    tolerance: float = 1e-5
    newton: str = "modified"
    flap_limit: float = DEFAULT_FLAP_LIMIT
    flap_rate_limit: float = float("inf")
    attached_flow_deg: float = ATTACHED_FLOW_DEG
    outputs: tuple[str, ...] = ("root_bending_strain", "root_torsion_strain")
    threads: int | None = 1
    coupling: str = "strong"
    fsi_tolerance: float = 1e-6
    fsi_max_iterations: int = 30
    fsi_acceleration: str = "iqn-ils"
    fsi_reuse: int = 16
    fsi_relaxation: float = 1.0
    fsi_nonconvergence: str = "raise"
    fsi_near_wake_rows: int | None = 2
    fsi_far_wake_precision: str = "single"
    fsi_far_wake_interpolation: float | None = 1e-3
    fsi_far_wake_interpolation_rows: int = 8
    fsi_far_wake_coarsening: int = 1
    fsi_predictor: str = "extrapolated"
    fsi_beam_tangent: str = "shared"
    fsi_aic_reuse: int = 3

    def __post_init__(self) -> None:
        for key, allowed in (("coupling", COUPLINGS), ("fsi_acceleration", ACCELERATIONS),
                             ("fsi_nonconvergence", NONCONVERGENCE),
                             ("fsi_far_wake_precision", ("single", "double")),
                             ("fsi_predictor", ("extrapolated", "previous")),
                             ("fsi_beam_tangent", ("shared", "own"))):
            if getattr(self, key) not in allowed:
                raise ValueError(f"PlantSettings.{key} = {getattr(self, key)!r}: allowed values "
                                 f"are {', '.join(allowed)}")
        if not (isinstance(self.fsi_tolerance, int | float) and 0 < self.fsi_tolerance < 1):
            raise ValueError(f"PlantSettings.fsi_tolerance = {self.fsi_tolerance!r}: allowed "
                             "values are 0 < fsi_tolerance < 1 (relative residual)")
        near = self.fsi_near_wake_rows
        if near is not None and (isinstance(near, bool) or not isinstance(near, int)
                                 or near < 1):
            raise ValueError(f"PlantSettings.fsi_near_wake_rows = {near!r}: allowed values are "
                             "integers >= 1 or None (every wake row in every sub-iteration)")
        check_interpolation_tolerance(self.fsi_far_wake_interpolation,
                                      "PlantSettings.fsi_far_wake_interpolation")
        check_coarsening(self.fsi_far_wake_coarsening, "PlantSettings.fsi_far_wake_coarsening")
        for key, low in (("fsi_max_iterations", 1), ("fsi_reuse", 0),
                         ("fsi_far_wake_interpolation_rows", 1), ("fsi_aic_reuse", 0)):
            v = getattr(self, key)
            if isinstance(v, bool) or not isinstance(v, int) or v < low:
                raise ValueError(f"PlantSettings.{key} = {v!r}: allowed values are integers "
                                 f">= {low}")
        if not 0 < self.fsi_relaxation <= 1:
            raise ValueError(f"PlantSettings.fsi_relaxation = {self.fsi_relaxation!r}: allowed "
                             "values are 0 < fsi_relaxation <= 1")
        if self.structure not in ("flexible", "rigid"):
            raise ValueError(f"PlantSettings.structure = {self.structure!r}: allowed values "
                             "are flexible, rigid")
        if self.newton not in ("modified", "full"):
            raise ValueError(f"PlantSettings.newton = {self.newton!r}: allowed values are "
                             "modified, full")
        if self.newmark_damping < 0:
            raise ValueError(f"PlantSettings.newmark_damping = {self.newmark_damping}: must be "
                             ">= 0")
        for key, unit in (("flap_limit", "rad"), ("flap_rate_limit", "rad/s")):
            v = getattr(self, key)
            if isinstance(v, bool) or not isinstance(v, int | float) or not v > 0:
                raise ValueError(f"PlantSettings.{key} = {v!r}: allowed values are positive "
                                 f"numbers ({unit}) or inf for no limit")
        a = self.attached_flow_deg
        if isinstance(a, bool) or not isinstance(a, int | float) or not 0 < a < 90:
            raise ValueError(f"PlantSettings.attached_flow_deg = {a!r}: allowed values are 0 < "
                             "attached_flow_deg < 90 (deg)")
        bad = [o for o in self.outputs if o not in OUTPUTS + FLIGHT_OUTPUTS]
        if bad:
            raise ValueError(f"PlantSettings.outputs: unknown {bad}; allowed: {list(OUTPUTS)}, "
                             f"and for a free-flying case {list(FLIGHT_OUTPUTS)}")

