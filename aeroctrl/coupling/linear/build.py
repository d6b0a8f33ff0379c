"""Linear aeroelastic models of a case file: the one entry point from ``models/*.toml``.

:func:`build_linear` turns a case into its linearised pieces -- the linear UVLM, the linearised
fluid-structure interface (:meth:`aeroctrl.coupling.interface.Interface.linearise`, the
``Tas``/``Tsa`` of section 4.1.2), the in-vacuo modes, the flap input maps (one per control
surface, ``[beta, beta']``) and the gust lag states (eq 5.6) -- and
:class:`LinearAeroelastic` assembles from them:

* :meth:`LinearAeroelastic.modal_aero` -- the modal aerodynamics of eq 5.7 (nondimensional, one
  model for every speed and density);
* :meth:`LinearAeroelastic.modal` -- route (a),
  :func:`~aeroctrl.coupling.linear.coupled.modal_model`;
* :meth:`LinearAeroelastic.physical` -- route (b), :func:`~aeroctrl.coupling.linear.coupled.
  physical_model`, about the undeformed or the static aeroelastic equilibrium.

A free-flying case (``beam.boundary = "free_flying"``) is linearised about its level-flight
trim (``reference = "trim"``, with gravity; the default when ``flight.gravity = true``:
:func:`~aeroctrl.coupling.trim.solve_trim`, the A frame at rest in G pitched by the trim's
alpha, the air moving at ``V``, the elevator deflected, the structure deformed and loaded), or
about undeformed, unloaded flight without gravity (``reference = "undeformed"``, the default
without gravity; zero incidence).  Route (b): the beam state is eq 3.38's ``[eta; eta_dot;
v_A; omega_A; Theta]``, the body motion moves the lattice and the aerodynamic loads reach the
rigid-body rows; the extra outputs are
:data:`~aeroctrl.coupling.linear.coupled.RIGID_BODY_OUTPUTS` (``pitch_rate``, ``attitude_y``:
the pitch attitude) and, about a trim, ``load_factor_z`` (the change of ``n_z``).  About a trim
the beam carries gravity's stiffness (on ``eta`` and on the attitude ``Theta``, the rotation
of ``g_A`` with A: :func:`aeroctrl.beam.linear.linearise`) and the load stiffness of the trim's
aerodynamic forces at fixed forces (``force_eta``, ``force_attitude`` of the linearised
interface, rigid-body rows included); the thrust is a constant body-fixed force at the A
origin (no stiffness).  Route (a): the basis keeps the six rigid-body modes first (modes over
``[eta; int v_A; int omega_A]``, zero frequency), their rates moving the lattice through
``zetadot_rate``; unloaded references only.

Both coupled models are :class:`~aeroctrl.lti.DiscreteLTI` with inputs ``[flaps...; gust w/V]``
(rad, trailing edge down; gust velocity over the free-stream speed at the leading edge) and
outputs ``[root_bending_strain, root_torsion_strain (1/m), tip_displacement_z (m), q1..qn]``,
sample time ``c/(M V)`` of the case (``time_step_seconds``)::

    from aeroctrl import load_case
    from aeroctrl.coupling.linear.build import build_linear
    lin = build_linear(load_case("models/goland_gla.toml"))
    plant = lin.physical()            # or lin.modal(): DiscreteLTI, inputs ('flap', 'gust w/V')

:meth:`aeroctrl.lti.DiscreteLTI.to_arrays` stores such models as artifacts; the cache that
builds each model of a case once is :mod:`aeroctrl.workflows.models`.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING

import numpy as np
import scipy.sparse as sp

from ...aero.linear import LinearUVLM
from ...aero.linear_maps import GUST_INTERPOLATIONS, GustLag, InputMap, gust_lag
from ...aero.linear_wake import WakeMotion
from ...beam.linear import natural_modes
from ...beam.model import BeamState
from ...case.load import Case
from ...errors import CaseError
from ...lti import DiscreteLTI
from ...scaling import Scaling
from ..model import Aeroelastic, build_aeroelastic
from .coupled import PhysicalInterface, modal_model, physical_model, structural_outputs
from .interface import LinearInterface
from .modal_aero import ModalAerodynamics, ModalBasis, modal_aerodynamics
from .planar import StructuralMap

if TYPE_CHECKING:  # pragma: no cover
    from ..trim import TrimResult

REFERENCES = ("undeformed", "static", "trim")


@dataclass(frozen=True)
class LinearSettings:
    """Settings of the linear models of a case (part of an artifact's key).

    Attributes
    ----------
    n_modes
        Structural modes of the modal route and of the generalised-coordinate outputs (elastic
        modes; a free-flying case adds its six rigid-body modes in front).
    reference
        ``"undeformed"`` (the beam at rest, unloaded: the flutter and gust studies of the
        thesis at zero incidence), ``"static"`` (the static aeroelastic equilibrium of a clamped
        case, :func:`~aeroctrl.coupling.static.solve_static_aeroelastic`; route (b) only) or
        ``"trim"`` (the level-flight trim of a free-flying case, with gravity whatever
        ``flight.gravity`` says, :func:`~aeroctrl.coupling.trim.solve_trim`; route (b) only).
        Default ``None``: ``"trim"`` for a free-flying case with ``flight.gravity = true``,
        otherwise ``"undeformed"``.
    gust
        Include the gust lag states and the gust input.
    flap_rate
        ``"difference"`` (one input per flap) or ``"input"`` (``beta`` and ``beta'``).
    scheme
        Structural integration of route (a): ``"zoh"`` (eq 3.40) or ``"newmark"``.
    gust_interpolation
        Interpolation of the gust delay line in the delay
        (:func:`~aeroctrl.aero.linear_maps.delay_weights`): ``"linear"`` (default, thesis eq
        5.6: error at most ``(omega dt)^2 / 8`` of a sinusoid's amplitude, at mid-sample) or
        ``"cubic"`` (4-point Lagrange: ``3 (omega dt)^4 / 128`` at mid-sample of a centred
        stencil, at most ``(omega dt)^4 / 24`` on the one-sided stencil of delays below one
        step; one more gust state per station than the linear line, and at least four).
    """

    n_modes: int = 4
    reference: str | None = None
    gust: bool = True
    flap_rate: str = "difference"
    scheme: str = "zoh"
    gust_interpolation: str = "linear"

    def __post_init__(self) -> None:
        if self.reference is not None and self.reference not in REFERENCES:
            raise CaseError(f"reference = {self.reference!r}: allowed values are "
                            f"{', '.join(REFERENCES)}")
        if int(self.n_modes) < 1:
            raise CaseError(f"n_modes = {self.n_modes}: must be a positive integer")
        if self.gust_interpolation not in GUST_INTERPOLATIONS:
            raise CaseError(f"gust_interpolation = {self.gust_interpolation!r}: allowed values "
                            f"are {', '.join(GUST_INTERPOLATIONS)}")

    def as_dict(self) -> dict:
        """The settings as JSON (an artifact's key); ``gust_interpolation`` only when the
        model has gust states and it is not the default ``"linear"``, so that the keys of the
        artifacts built before the option existed are unchanged and a model without a gust is
        not stored twice."""
        out = {"n_modes": int(self.n_modes), "reference": self.reference,
               "gust": bool(self.gust), "flap_rate": self.flap_rate, "scheme": self.scheme}
        if self.gust and self.gust_interpolation != "linear":
            out["gust_interpolation"] = self.gust_interpolation
        return out


@dataclass(frozen=True)
class LinearAeroelastic:
    """The linearised pieces of a case (see the module docstring).

    Attributes
    ----------
    system
        The nonlinear coupled system (:func:`~aeroctrl.coupling.model.build_aeroelastic`).
    settings
        The settings.
    lm
        Linear UVLM about the reference.
    state
        Beam reference state.
    interface
        Linearised interface about ``state`` (with the reference forces if loaded).
    basis
        In-vacuo modes about ``state`` over the structural DOFs, with the structural outputs.
    flaps
        Flap input maps ``[beta, beta']``, one per control surface.
    gust
        Gust lag states, or ``None``.
    loaded
        Whether the reference carries aerodynamic load.
    trim
        The :class:`~aeroctrl.coupling.trim.TrimResult` of a trimmed reference, else ``None``.
    """

    system: Aeroelastic
    settings: LinearSettings
    lm: LinearUVLM
    state: BeamState
    interface: LinearInterface
    basis: ModalBasis
    flaps: tuple[InputMap, ...]
    gust: GustLag | None
    loaded: bool
    trim: TrimResult | None = None
    _cache: dict = field(default_factory=dict, repr=False, compare=False)

    @property
    def case(self) -> Case:
        return self.system.case

    @property
    def scaling(self) -> Scaling:
        return self.lm.scaling

    @property
    def sample_time(self) -> float:
        """Physical sample time (s) at the case's speed."""
        return self.lm.dt * self.scaling.time

    def modal_aero(self) -> ModalAerodynamics:
        """The modal aerodynamics of eq 5.7 (built once; unloaded references only)."""
        if "ma" not in self._cache:
            if self.loaded:
                raise CaseError(f"{self.case.source}: the modal aerodynamics need an unloaded "
                                "reference (flight.alpha_deg = 0, no gravity); use the physical "
                                "model (route b) about a loaded static equilibrium")
            li = self.interface
            rate = None
            if self.system.model.free_flying:
                # modes over [eta; int v_A; int omega_A]: the translation does not move the
                # lattice relative to the air (tests/coupling/linear/test_free_flying.py), the
                # rotation is the attitude (Theta' = omega at a reference at rest)
                n3 = li.zeta_eta.shape[0]
                fsi = StructuralMap(sp.hstack([li.zeta_eta, sp.csr_matrix((n3, 3)),
                                               sp.csr_matrix(li.zeta_attitude)], format="csr"))
                rate = StructuralMap(sp.csr_matrix(li.zetadot_rate))
            else:
                fsi = StructuralMap(li.zeta_eta)
            self._cache["ma"] = modal_aerodynamics(self.lm, fsi, self.basis, self.flaps,
                                                   self.gust, rate_map=rate)
        return self._cache["ma"]

    def modal(self, velocity: float | None = None, density: float | None = None,
              sparse: bool = True) -> DiscreteLTI:
        """Route (a) at a condition (default the case's): modal aerodynamics + modal beam.

        Parameters
        ----------
        velocity, density
            Flight condition (m/s, kg/m^3); default the case's.
        sparse
            Sparse (default) or dense matrices.
        """
        s = self.settings
        return modal_model(self.modal_aero(), velocity, density, flap_rate=s.flap_rate,
                           gust=s.gust, scheme=s.scheme, sparse=sparse)

    def physical_interface(self) -> PhysicalInterface:
        """The :class:`~aeroctrl.coupling.linear.coupled.PhysicalInterface` of route (b) (with
        the rigid-body and attitude maps when free-flying)."""
        li = self.interface
        if not self.system.model.free_flying:
            stiff = sp.csr_matrix(li.nodal_dead_eta) if self.loaded else None
            return PhysicalInterface(li.zeta_eta, li.nodal_dead, None, stiff,
                                     flap_loads=self._flap_loads())
        nd = li.n_dof
        # a loaded free-flying reference: the generalised load stiffness, rigid rows included
        force = (np.hstack([np.asarray(li.force_eta), np.asarray(li.force_attitude)])
                 if self.loaded else None)
        return PhysicalInterface(li.zeta_eta, li.nodal_dead, sp.csr_matrix(li.zetadot_eta),
                                 None, rigid_rate=sp.csr_matrix(li.zetadot_rate[:, nd:]),
                                 attitude=li.zeta_attitude, attitude_rate=li.zetadot_attitude,
                                 force_stiffness=force, flap_loads=self._flap_loads())

    def _flap_loads(self) -> np.ndarray | None:
        """The reference forces' dead nodal loads per rad of each flap (N m per rad) about a
        loaded reference with flaps (the interface's ``nodal_dead_flap``), else ``None``."""
        li = self.interface
        if not self.loaded or not li.flap_names:
            return None
        return np.asarray(li.nodal_dead_flap, float)

    def physical(self, velocity: float | None = None, density: float | None = None,
                 newmark_damping: float | None = None, sparse: bool = True) -> DiscreteLTI:
        """Route (b) at a condition (default the case's): monolithic model in beam DOFs.

        A loaded reference is exact at the case's condition only (its load stiffness is that of
        the reference loads).

        Parameters
        ----------
        velocity, density
            Flight condition (m/s, kg/m^3); default the case's (the only one allowed for a
            loaded reference).
        newmark_damping
            Newmark algorithmic damping ``alpha`` of the beam (eq 3.27), as in the nonlinear
            plant; default the case's ``beam.newmark_damping``.
        sparse
            Sparse (default) or dense matrices.
        """
        if newmark_damping is None:
            newmark_damping = self.case.beam.newmark_damping
        if self.loaded and (velocity is not None or density is not None):
            raise CaseError(f"{self.case.source}: the physical model about a loaded reference "
                            "holds at the case's condition only; change flight.velocity / "
                            "flight.density in the case instead")
        return physical_model(self.lm, self.system.model, self.physical_interface(),
                              self.basis, velocity, density, self.state, self.flaps, self.gust,
                              self.settings.flap_rate, newmark_damping, sparse,
                              gravity=_has_gravity(self.system.model),
                              weight=None if self.trim is None else self.trim.weight,
                              wake_motion=None if self.trim is None else self.wake_motion())

    def wake_motion(self) -> WakeMotion:
        """The wake-vertex motion blocks about the reference
        (:class:`~aeroctrl.aero.linear_wake.WakeMotion`), used by :meth:`physical` about a
        trim; zero about a reference without circulation."""
        return WakeMotion.of(self.lm)


def resolved_settings(case: Case, settings: LinearSettings | None = None) -> LinearSettings:
    """The settings with the default reference resolved for ``case``: ``"trim"`` for a
    free-flying case with ``flight.gravity = true``, else ``"undeformed"`` (so that equal
    models have equal settings, e.g. as cache keys).

    Parameters
    ----------
    case
        The case the settings are for.
    settings
        :class:`LinearSettings`; ``None`` for the defaults.
    """
    s = LinearSettings() if settings is None else settings
    if s.reference is None:
        free = case.beam is not None and case.beam.boundary == "free_flying"
        s = replace(s, reference="trim" if free and case.flight.gravity else "undeformed")
    return s


def build_linear(case: Case, settings: LinearSettings | None = None,
                 progress: bool = False) -> LinearAeroelastic:
    """Linearise a case (see the module docstring).

    Parameters
    ----------
    case
        A case with ``[[surfaces]]`` and a surface-following ``[beam]``.
    settings
        :class:`LinearSettings` (default 4 modes, undeformed reference, with gust).
    progress
        Progress output of the static solver (``reference = "static"``).

    The reference actually used is ``result.settings.reference`` (the default resolved).

    Raises
    ------
    CaseError
        Bad case or settings (one line).
    """
    s = resolved_settings(case, settings)
    # a trim balances the weight: its system has gravity whatever flight.gravity says
    system = build_aeroelastic(case, gravity=True if s.reference == "trim" else None)
    model = system.model
    if model.free_flying and s.reference == "static":
        raise CaseError(f"{case.source}: reference = 'static': a free-flying case has no static "
                        "equilibrium; allowed values here are trim (with flight.gravity = true), "
                        "undeformed (without gravity)")
    if s.reference == "trim" and not model.free_flying:
        raise CaseError(f"{case.source}: reference = 'trim': needs beam.boundary = free_flying; "
                        "allowed values for a clamped case are undeformed, static")
    if model.free_flying and s.reference == "undeformed" and _has_gravity(model):
        raise CaseError(f"{case.source}: reference = 'undeformed' with flight.gravity = true: "
                        "a free-flying wing under gravity is not in equilibrium there; use "
                        "reference = 'trim' or flight.gravity = false")
    nd = model.n_dof
    if s.n_modes > nd:
        raise CaseError(f"n_modes = {s.n_modes}: the beam has only {nd} DOFs; allowed 1 to "
                        f"{nd}")
    trim = None
    flaps_ref = None
    if s.reference == "trim":
        from ..trim import solve_trim

        trim = solve_trim(system)
        state, forces, flaps_ref = trim.beam, trim.forces, trim.flaps
        ref_aero = trim.reference_aero(system)
    elif s.reference == "static":
        from ..static import solve_static_aeroelastic

        sol = solve_static_aeroelastic(system, progress=progress)
        state, forces = sol.beam, sol.forces
        ref_aero = sol.reference_aero(system)
    else:
        state, forces = system.undeformed(), None
        ref_aero = system.uvlm.steady()
    lm = LinearUVLM(system.uvlm, ref_aero, case.scaling)
    load = float(np.abs(lm.forces0).max(initial=0.0))
    loaded = load > 1e-9 or (_has_gravity(model) and s.reference in ("static", "trim"))
    if model.free_flying and loaded and trim is None:
        raise CaseError(f"{case.source}: beam.boundary = free_flying: the reference carries "
                        f"aerodynamic load ({load:.3g} N at a vertex; flight.alpha_deg != 0?): "
                        "use flight.alpha_deg = 0, or flight.gravity = true for the trimmed "
                        "reference")
    li = system.interface.linearise(state, forces, flaps_ref)
    nrb = 6 if model.free_flying else 0  # the elastic modes follow the six rigid-body ones
    freq, shapes = natural_modes(model, state, s.n_modes + nrb, gravity=_has_gravity(model))
    freq = np.where(np.arange(freq.size) < nrb, 0.0, freq)
    shapes = _sign_convention(model, shapes)
    out, names = structural_outputs(model, shapes[:nd], state)
    # free-flying: modes over [eta; int v_A; int omega_A], the six rigid-body ones first
    basis = ModalBasis(freq, shapes if nrb else shapes[:nd], out, names)
    flaps = [interface_flap_map(lm, li, j) for j in range(len(li.flap_names))]
    gust = gust_lag(lm, interpolation=s.gust_interpolation) if s.gust else None
    return LinearAeroelastic(system, s, lm, state, li, basis, tuple(flaps), gust, loaded, trim)


def interface_flap_map(lm: LinearUVLM, li: LinearInterface, index: int) -> InputMap:
    """Inputs ``[beta, beta']`` (rad, rad per nondimensional time ``c/(2V)``) of a control
    surface from the linearised interface: the hinge rotation of the flap's vertices about the
    hinge line of the reference configuration (deformed or not; at the undeformed reference
    this is :func:`~aeroctrl.aero.linear_maps.flap_input_map`).

    Parameters
    ----------
    lm
        The linear UVLM (its vertices and scaling).
    li
        The linearised interface (its ``zeta_flap`` and ``zetadot_flap`` columns).
    index
        Control surface index, in the order of ``li.flap_names``.
    """
    name = li.flap_names[index]
    col = np.asarray(li.zeta_flap)[:, [index]]
    m = StructuralMap(sp.csr_matrix(col)).input_map(lm, names=(name,))  # columns [b', b]
    mat = sp.lil_matrix(m.matrix[:, [1, 0]])
    dot = np.asarray(li.zetadot_flap)[:, index]
    if np.any(dot):  # moving reference: d zeta_dot / d beta (m/s per rad) -> rate block
        mat[:3 * lm.n_vertices, 0] = (dot / (2.0 * lm.scaling.velocity))[:, None]
    return InputMap(mat.tocsr(), (name, name + "'"))


def _sign_convention(model, shapes: np.ndarray) -> np.ndarray:
    """Mode shapes signed so that the largest of the six tip-node components is positive (the
    same mode then has the same sign at every discretisation: modal FRFs Qi/qj compare)."""
    d = model.node_dof[model.tip_node()]
    if d < 0:
        return shapes
    tip = shapes[d:d + 6]
    sign = np.sign(tip[np.argmax(np.abs(tip), axis=0), np.arange(shapes.shape[1])])
    return shapes * np.where(sign == 0, 1.0, sign)[None, :]


def _has_gravity(model) -> bool:
    return bool(np.any(np.asarray(model.gravity) != 0.0))


# --- artifacts ------------------------------------------------------------------------------------
