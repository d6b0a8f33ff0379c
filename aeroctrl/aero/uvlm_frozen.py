"""The UVLM step of a strongly coupled plant's FSI sub-iterations: the far wake's induced
velocity evaluated once per step and reused (:class:`FrozenFarWakeStep`, a base of
:class:`aeroctrl.aero.uvlm.UVLM`).

The convected wake of a step depends only on the state at ``t_n`` except its first vertex row,
so the velocity of its rows beyond a few near ones is evaluated once, with the first
sub-iteration's lattice -- optionally in single precision and interpolated on the lattice
(:mod:`aeroctrl.aero.far_wake_interp`) -- and added as it is in the later sub-iterations; the
near rows are evaluated on every lattice (docs/plant-speed.md).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .far_wake_interp import FarWakePlans, check_coarsening, check_interpolation_tolerance
from .step_kernels import FarWake

if TYPE_CHECKING:
    from .uvlm import UVLMState


class FrozenFarWakeStep:
    """:meth:`step_frozen_far_wake` and the far wake's velocity of the step; mixed into
    :class:`aeroctrl.aero.uvlm.UVLM` (it uses that class's ``_step``, ``_wake_segments``,
    ``_wake_velocity``, ``_single_velocity``, ``settings`` and ``far_plans``)."""

    def step_frozen_far_wake(self, state: UVLMState, zeta: np.ndarray, zeta_dot: np.ndarray,
                             near_rows: int, far: FarWake | None = None,
                             factor: tuple | None = None, single: bool = False,
                             interpolation: float | None = None, interpolation_rows: int = 8,
                             interpolation_coarsening: int = 0,
                             plans: FarWakePlans | None = None,
                             reuse: tuple | None = None, reuse_iterations: int = 0
                             ) -> tuple[UVLMState, tuple, FarWake]:
        """:meth:`step` with the far wake's induced velocity reused between repeated
        evaluations of the same step (the FSI sub-iterations of a strongly coupled plant).

        The convected wake of a step depends only on the state at ``t_n`` -- except its
        first vertex row, attached to the new trailing edge. The segments of rows
        ``near_rows + 1 ..`` (counted from the trailing edge; a segment's row is the larger
        vertex row of its ends) are therefore the same in every evaluation of the step: their
        velocity at the collocation points and segment midpoints is evaluated once, with the
        first evaluation's lattice, and added as it is in the later ones, while rows
        ``0 .. near_rows`` are evaluated exactly on every lattice.  The approximation is that
        the far wake's velocity is not updated for the small motion of the lattice between
        sub-iterations of one step (of the order of the load correction's displacement, far
        below the step's own motion); it is exact for the first evaluation and for a lattice
        that does not move between evaluations.  The later evaluations also reuse the first
        one's AIC factorisation: their own AIC's system is solved with it by iterative
        refinement to round-off (:func:`_refined_solve`; a new factorisation if that fails).
        The first evaluation can do the same with an earlier step's factorisation
        (``reuse``).

        Parameters
        ----------
        state, zeta, zeta_dot
            As :meth:`step`: the state at ``t_n``, the ``(Kz, 3)`` lattice (m) and its
            velocities (m/s) at ``t_(n+1)``.
        near_rows
            Wake vertex rows ``>= 1`` re-evaluated exactly on every call.
        far
            The :class:`FarWake` returned by an earlier call for the same ``state`` (and
            ``near_rows``), or ``None`` (the first evaluation of the step: computed here).
        factor
            As :meth:`step`.
        single
            Evaluate the far wake's velocity in single precision
            (:func:`~aeroctrl.aero.kernels.induced_velocity_single`: its error is below
            ``5e-5`` of the absolute-strength speed ``U_abs``, measured ``7e-8``), unless a
            ``wake_far_field_tolerance`` is set (the treecode then).
        interpolation, interpolation_rows
            ``None``: the far wake at every target.  A relative tolerance in ``(0, 0.1]``:
            the rows beyond ``max(near_rows, interpolation_rows)`` interpolated from nodes on
            the lattice (:mod:`aeroctrl.aero.far_wake_interp`, the check's error in
            :attr:`FarWake.interpolation_error`), those between at every target.
        interpolation_coarsening
            With ``interpolation``: start the node count that many spanwise levels below the
            a-priori one and grow it on a failed check (``0 .. 4``;
            :class:`~aeroctrl.aero.far_wake_interp.FarWakePlans`).
        plans
            The :class:`~aeroctrl.aero.far_wake_interp.FarWakePlans` that keep the
            interpolations between calls (a plant's own, so that its results do not depend on
            another plant's history); default this UVLM's ``far_plans``.
        reuse, reuse_iterations
            The first evaluation of the step (``far = None``): the LU factorisation of an
            earlier step's AIC (the ``factor`` a call returned) with which this lattice's AIC
            system is solved by iterative refinement to the same round-off level
            (:data:`~aeroctrl.aero.step_kernels.REFINE_TOLERANCE`) in at most
            ``reuse_iterations`` corrections, else factorised anew; ``None`` or ``0``: always
            factorised anew.  The circulation is that of the direct solve to round-off.

        Returns
        -------
        state, factor
            As :meth:`step`.
        far
            The far wake's velocities of this step and its first AIC factorisation (pass it
            to the next evaluation).
        """
        if far is not None and (far.step != state.step + 1 or far.near_rows != near_rows):
            far = None
        check_interpolation_tolerance(interpolation, "step_frozen_far_wake: interpolation")
        check_coarsening(interpolation_coarsening,
                         "step_frozen_far_wake: interpolation_coarsening")
        if plans is not None and plans.lattice is not self.lattice:
            raise ValueError("step_frozen_far_wake: plans belong to another lattice; allowed: "
                             "FarWakePlans(uvlm.lattice) of this UVLM, or None")
        if not (isinstance(reuse_iterations, int | np.integer) and reuse_iterations >= 0):
            raise ValueError(f"step_frozen_far_wake: reuse_iterations = {reuse_iterations!r}: "
                             "allowed values are integers >= 0")
        return self._step(state, zeta, zeta_dot, factor, int(near_rows), far, single,
                          None if interpolation is None
                          else (float(interpolation), int(interpolation_rows),
                                int(interpolation_coarsening),
                                self.far_plans if plans is None else plans),
                          reuse if far is None else None, int(reuse_iterations))

    def _far_velocity(self, zeta: np.ndarray, targets: np.ndarray, wake: np.ndarray,
                      wake_gamma: np.ndarray, rows: int, near_rows: int, single: bool,
                      interpolation: tuple[float, int, int, FarWakePlans] | None
                      ) -> tuple[np.ndarray, float | None]:
        """:meth:`FarWakePlans.velocity` of the wake rows beyond ``near_rows`` at ``targets``
        ``(T, 3)`` (m) of the lattice ``zeta``: ``(T, 3)`` (m/s) and the check's error."""
        s = self.settings
        exact = s.wake_far_field_tolerance is None

        built: dict[tuple[int, int], tuple[np.ndarray, ...]] = {}  # each range built once

        def segments(first: int, last: int) -> tuple[np.ndarray, ...]:
            if (first, last) not in built:
                built[first, last] = self._wake_segments(wake, wake_gamma, last, first)
            return built[first, last]

        def evaluate(first: int, last: int, pts: np.ndarray) -> np.ndarray:
            f1, f2, fg = segments(first, last)
            return (self._single_velocity(pts, f1, f2, fg, s.cutoff) if single and exact
                    else self._wake_velocity(pts, f1, f2, fg, s.cutoff))

        plans = self.far_plans if interpolation is None else interpolation[3]
        return plans.velocity(zeta, targets, rows, near_rows,
                              interpolation[:3] if exact and interpolation else None,
                              segments, evaluate)

