"""Free flight of the nonlinear plant: its reference and its flight outputs.

A free-flying case (``beam.boundary = "free_flying"``) carries a body frame A whose velocity
``beta = [v_A; omega_A]`` (A components), attitude quaternion (of ``C_GA``) and origin ``r_G``
the beam integrates with its Newmark step (:func:`aeroctrl.beam.dynamic.step`: the velocity
rule for ``beta``, the exact rotation for the mean rate for the attitude, the trapezoidal rule
on ``C_GA v_A`` for the origin).  The plant steps it like the clamped wing; what free flight
adds is here.

Frames and free stream (the convention of the free-flying linear model,
:mod:`aeroctrl.coupling.linear.build`): the UVLM, its wake and the gusts live in the inertial
frame G, in which the *air moves* at the case's free stream ``V`` along ``x_G`` (the UVLM's
atmosphere) and the aircraft is at rest at its reference (``beta = 0``).  A body velocity
``v_A`` is therefore a deviation from the reference flight: ``body_velocity_x > 0`` is the
aircraft drifting aft (downstream), i.e. an airspeed loss.  The lattice follows A (its
vertices ``r_G + C_GA (R + ...)`` and velocities include ``C_GA (v_A + omega_A x R)``,
:meth:`aeroctrl.coupling.interface.Interface.lattice_kinematics`), the wake is shed from the
moving trailing edge and convected in G, and the gusts are evaluated at the lattice's inertial
positions.  Gravity (``flight.gravity``) acts along ``-z_G`` and follows the attitude in A.

Reference: by default a free-flying plant starts from the undeformed, unloaded aircraft at
rest in G (A = the case frame pitched by ``flight.alpha_deg``) with the steady UVLM solution
and a planar wake on it -- an equilibrium of the stepping only for a symmetric wing at zero
incidence without gravity (the reference of the free-flying linear model); otherwise it is the
start of the untrimmed aircraft's motion.  A :class:`FlightReference` passes another start
(deformed beam state, attitude, circulation, flap deflections, constant body loads) to
:class:`~aeroctrl.coupling.plant.NonlinearPlant`.

Trimmed level flight (:meth:`FlightReference.from_trim`, or a
:class:`~aeroctrl.coupling.trim.TrimResult` passed as the plant's ``reference``): the trim's
deformed beam at its attitude, the flaps at their trim deflections (the plant's flap command
is the deviation from them), the thrust (:attr:`TrimResult.thrust_loads`, a dead load in A on
the body node: body-fixed, as in the trimmed linear model) carried as a constant load of every
step, and the steady UVLM solution on the trimmed lattice with the plant's own planar wake of
``Mw`` rows (:meth:`TrimResult.reference_aero`).  The trim solved its steady UVLM with one
stretched wake row of the same length, which gives the same circulation to round-off (the
steady wake's interior segments carry no net circulation), so the start is the converged
steady wake of the trim and there is no start transient: the plant's system must have gravity
(``build_aeroelastic(case, gravity=True)``) and :func:`trim_reference` refuses, in one line, a
trim whose resultant on the body with the plant's aerodynamics is not the trim's own (a trim of
another case or flight condition).  A trim without thrust (``trim.thrust = false``) leaves the
drag unbalanced (:attr:`TrimResult.resultant`): the plant then starts at that state and slows
down; with thrust the start is an equilibrium.

Flight outputs (:data:`aeroctrl.coupling.channels.FLIGHT_OUTPUTS`): ``v_A`` and ``omega_A``
(A components), the attitude rotation ``Theta`` of A from the reference attitude (the
rotation vector of ``C_GA,ref^T C_GA``, A components; ``attitude_y`` is the pitch attitude,
nose-up), the altitude (``z_G`` of the A origin, up) and the load factor ``n_z`` (the
aerodynamic force along ``z_A`` over the aircraft's weight ``m g``, ``g`` the case's
``flight.gravity_acceleration`` whether gravity is on or not: 1 in trimmed level flight).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

from ..aero.uvlm import UVLMState
from ..beam.assembly import state_residual
from ..beam.model import BeamState, Loads
from ..beam.rotations import quat2rot, rot2crv
from .model import Aeroelastic
from .static import StaticSolution

if TYPE_CHECKING:  # pragma: no cover
    from .trim import TrimResult

TRIM_CHECK_FACTOR = 100.0
"""A trim is accepted as the plant's start when the resultant on the body with the plant's
aerodynamics, gravity and thrust, in the trim's measure (``max(|F| / W, |M| / (W c_ref))``),
is below this many times the case's ``trim.tolerance`` (or 1e-6 if larger): room for the
round-off between the trim's one-row steady wake and the plant's ``Mw`` rows, far below the
resultant of a trim of another flight condition (order 1e-2 and more)."""


@dataclass(frozen=True)
class FlightReference:
    """Where a free-flying plant starts, and what its outputs are deviations from.

    Attributes
    ----------
    beam
        Beam state: deformation (``positions``, ``crv`` (m, rad, A frame)), attitude
        (``quaternion`` of ``C_GA``), ``origin`` (m, G) and body velocity ``beta``
        (``[v_A; omega_A]``, m/s and rad/s, A; zero for the aircraft at rest in the moving
        air, the convention of the module docstring); its accelerations are made consistent
        with the loads by the plant.
    flaps
        ``(nf,)`` control-surface deflections (rad, trailing edge down); default zero.
    circulation
        ``(K,)`` ring circulation (m^2/s) of the reference lattice, e.g. from a trim solver;
        the planar wake of the case's length takes the trailing-edge values of its strips.
        Default: the steady UVLM solution on the reference lattice (the fixed point of the
        stepping when the reference is an equilibrium).
    loads
        Constant loads added to the case's own in every step (e.g. a trim's thrust: a dead
        load in A on the body node, body-fixed); default none.
    """

    beam: BeamState
    flaps: np.ndarray | None = None
    circulation: np.ndarray | None = None
    loads: Loads | None = None

    @staticmethod
    def from_trim(trim: TrimResult) -> FlightReference:
        """The start of trimmed level flight: the trim's beam state and attitude, its flap
        deflections and its thrust as a constant load; the circulation is the steady solution
        with the plant's own wake (the trim's to round-off, see the module docstring).

        Parameters
        ----------
        trim
            From :func:`aeroctrl.coupling.trim.solve_trim`.
        """
        return FlightReference(trim.beam, np.array(trim.flaps, float), None, trim.thrust_loads)

    @staticmethod
    def undeformed(system: Aeroelastic) -> FlightReference:
        """The untrimmed reference: the undeformed aircraft at rest in G, attitude the case's
        incidence, flaps zero, steady circulation.

        Parameters
        ----------
        system
            The coupled system.
        """
        return FlightReference(system.undeformed())

    def resolve(self, system: Aeroelastic, aerodynamics: bool = True
                ) -> tuple[StaticSolution, UVLMState]:
        """The reference as the plant holds it: a :class:`StaticSolution` (geometry, forces,
        loads of the reference) and the UVLM state the plant starts from.

        Parameters
        ----------
        system
            The coupled system (its UVLM, interface and beam).
        aerodynamics
            ``False``: the UVLM state is the steady solution at rest (no loads are used).

        Raises
        ------
        ValueError
            Arrays of the wrong size (one line naming the attribute).
        """
        iface = system.interface
        nf = iface.n_flaps
        flaps = np.zeros(nf) if self.flaps is None else np.asarray(self.flaps, float).ravel()
        if flaps.size != nf:
            raise ValueError(f"FlightReference.flaps has {flaps.size} entries: allowed are "
                             f"{nf} deflections (rad), one per control surface "
                             f"{list(iface.flap_names)}")
        zeta, zeta_dot = iface.lattice_kinematics(self.beam, flaps, np.zeros(nf))
        uv = system.uvlm
        aero = uv.steady(zeta, zeta_dot if aerodynamics else np.zeros_like(zeta))
        if self.circulation is not None:
            gamma = np.asarray(self.circulation, float).ravel()
            if gamma.size != aero.gamma.size or not np.all(np.isfinite(gamma)):
                raise ValueError(f"FlightReference.circulation: {gamma.size} values; allowed "
                                 f"are {aero.gamma.size} finite ring circulations (m^2/s)")
            # the steady wake's rings carry their strip's trailing-edge value (Gamma_w = T Gamma)
            wake_gamma = gamma[_wake_source_rings(uv)]
            aero = replace(aero, gamma=gamma, wake_gamma=wake_gamma, loads=None)
            aero = replace(aero, loads=uv.loads(aero))
        forces = aero.loads.vertex_forces if aerodynamics else np.zeros_like(zeta)
        own = system.model.loads if self.loads is None else system.model.loads + self.loads
        loads = iface.nodal_loads(self.beam, forces, flaps) + own if aerodynamics else own
        sol = StaticSolution(self.beam, zeta, forces, np.array(aero.gamma), loads, flaps,
                             bool(np.any(system.model.gravity)), (), ())
        return sol, aero


def trim_reference(system: Aeroelastic, trim: TrimResult, aerodynamics: bool = True
                   ) -> FlightReference:
    """:meth:`FlightReference.from_trim`, checked against the plant's system: a free-flying
    structure with gravity, the trim's sizes, and the trim an equilibrium of it (the resultant
    on the body within :data:`TRIM_CHECK_FACTOR` times ``trim.tolerance`` of the weight).

    Parameters
    ----------
    system
        The plant's coupled system.
    trim
        A :class:`~aeroctrl.coupling.trim.TrimResult`.
    aerodynamics
        Whether the plant has aerodynamics (without, the resultant is not checked).

    Raises
    ------
    ValueError
        One line naming what does not fit.
    """
    m = system.model
    src = system.case.source
    if not m.free_flying:
        raise ValueError(f"{src}: reference = TrimResult: allowed for a free-flying case only "
                         "(beam.boundary = \"free_flying\"); this beam is clamped")
    if not np.any(np.asarray(m.gravity) != 0.0):
        raise ValueError(f"{src}: reference = TrimResult with flight.gravity = false: the trim "
                         "balances the weight; allowed: a system with gravity "
                         "(build_aeroelastic(case, gravity=True), or flight.gravity = true)")
    sizes = {"beam nodes": (np.shape(trim.beam.positions)[0], m.n_nodes),
             "control surfaces": (np.size(trim.flaps), system.interface.n_flaps),
             "lattice rings": (np.size(trim.circulation), system.lattice.n_rings)}
    for what, (got, want) in sizes.items():
        if got != want:
            raise ValueError(f"{src}: reference = TrimResult: the trim has {got} {what}, this "
                             f"case {want}: it is a trim of another case; allowed: "
                             "solve_trim(system) of this plant's system")
    ref = FlightReference.from_trim(trim)
    if aerodynamics:
        sol, _ = ref.resolve(system, True)
        measure = trim_measure(system, sol, trim.weight, trim.resultant)
        tol = max(TRIM_CHECK_FACTOR * system.case.trim.tolerance, 1e-6)
        if not measure < tol:
            raise ValueError(f"{src}: reference = TrimResult: the resultant on the body with this "
                             f"plant's aerodynamics, gravity and thrust differs from the trim's by "
                             f"{measure:.3g} of the weight (allowed below {tol:.1g}): it is a trim "
                             "of another case or flight condition; allowed: solve_trim(system) "
                             "of this plant's system")
    return ref


def require_trimmable(system: Aeroelastic) -> None:
    """Refuse ``reference = "trim"`` for a clamped system or one without gravity (one line).

    Parameters
    ----------
    system
        The plant's coupled system.
    """
    src = system.case.source
    if not system.model.free_flying:
        raise ValueError(f"{src}: reference = 'trim': allowed for a free-flying case only "
                         "(beam.boundary = \"free_flying\"); this beam is clamped")
    if not np.any(np.asarray(system.model.gravity) != 0.0):
        raise ValueError(f"{src}: reference = 'trim' with flight.gravity = false: the trim "
                         "balances the weight; allowed: a system with gravity "
                         "(build_aeroelastic(case, gravity=True), or NonlinearPlant.from_case)")


def trim_measure(system: Aeroelastic, sol: StaticSolution, weight: float,
                 offset: np.ndarray | None = None) -> float:
    """The trim's convergence measure ``max(|F| / W, |M| / (W c_ref))`` of the resultant
    ``[F; M]`` on the body (aerodynamic, thrust and gravity loads of ``sol``, about the A origin,
    A components) at rest, less ``offset``.

    Parameters
    ----------
    system
        The coupled system (with gravity).
    sol
        A reference (its beam state and loads, e.g. from :meth:`FlightReference.resolve`).
    weight
        ``m g`` (N).
    offset
        ``(6,)`` resultant subtracted first (N, N m; e.g. :attr:`TrimResult.resultant`, whose
        horizontal force a trim without thrust leaves unbalanced); default zero.
    """
    m = system.model
    res = -state_residual(m, sol.beam, sol.loads, gravity=True)[m.n_dof:]
    if offset is not None:
        res = res - np.asarray(offset, float)
    chord = system.case.aero.reference_chord
    return float(max(np.abs(res[:3]).max() / weight, np.abs(res[3:]).max() / (weight * chord)))


def _wake_source_rings(uv) -> np.ndarray:
    """``(Kw,)`` the bound (trailing-edge) ring whose circulation each ring of the UVLM's
    steady planar wake carries (as :meth:`aeroctrl.aero.uvlm.UVLM.steady` sets it)."""
    surfaces = uv.wake_lattice.surfaces
    mw = uv.settings.wake_rows
    strip = np.concatenate([np.tile(np.arange(g.n), mw) + sum(h.n for h in surfaces[:i])
                            for i, g in enumerate(surfaces)])
    return np.asarray(uv.te_rings)[strip]


@dataclass(frozen=True)
class FlightState:
    """The flight quantities of one sample (totals).

    Attributes
    ----------
    body_velocity, body_rates
        ``(3,)`` ``v_A`` (m/s) and ``omega_A`` (rad/s), A components.
    attitude
        ``(3,)`` rotation vector of A from the reference attitude (rad, A components).
    origin
        ``(3,)`` A origin in G (m).
    load_factor
        ``n_z`` (-): aerodynamic force along ``z_A`` over ``m g``.
    """

    body_velocity: np.ndarray
    body_rates: np.ndarray
    attitude: np.ndarray
    origin: np.ndarray
    load_factor: float


def flight_state(beam: BeamState, reference_quaternion: np.ndarray, aero_force: np.ndarray,
                 weight: float) -> FlightState:
    """The :class:`FlightState` of a beam state.

    Parameters
    ----------
    beam
        The beam state (``beta``, ``quaternion``, ``origin``).
    reference_quaternion
        ``(4,)`` attitude of the reference.
    aero_force
        ``(3,)`` aerodynamic resultant (N, G).
    weight
        ``m g`` (N) dividing the load factor.
    """
    c = quat2rot(np.ascontiguousarray(beam.quaternion))
    c0 = quat2rot(np.ascontiguousarray(reference_quaternion))
    theta = rot2crv(np.ascontiguousarray(c0.T @ c))
    nz = float((c.T @ np.asarray(aero_force, float))[2]) / weight
    b = np.asarray(beam.beta, float)
    return FlightState(b[:3].copy(), b[3:].copy(), np.asarray(theta, float),
                       np.array(beam.origin, float), nz)
