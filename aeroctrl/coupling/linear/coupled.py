"""Coupled linear aeroelastic models: modal (eqs 5.7 + 3.40) and monolithic physical (4.18-4.19).

Two routes to the same dynamics, both returned as a descriptor
:class:`~aeroctrl.lti.DiscreteLTI` ``E X[n+1] = A X[n] + B w[n+1]``, ``y = C X`` in the
aerodynamics' nondimensional time (``dt = 2 V dt_s / c``, the model carries its
:class:`~aeroctrl.scaling.Scaling`, so ``time_step_seconds`` and ``ln(z)/time_step_seconds``
are physical):

(a) :func:`modal_model` / :func:`couple_modal` -- modal aerodynamics (the full-order model of
    :mod:`aeroctrl.coupling.linear.modal_aero`, or ANY nondimensional aerodynamic LTI with inputs
    ``[q'; q] (+ flaps, gusts)`` and outputs ``Q``, e.g. a balanced ROM) in feedback with the
    modal beam of eq 3.40 in reduced time. The aerodynamics are nondimensional, so a change of
    speed or density only rebuilds the ``2 nm x 2 nm`` structural blocks
    (:func:`modal_structure`). With ``scheme="zoh"`` (default, the thesis) the staggering is
    that of section 2.4 / fig 4.1: the structure advances with the forces of step ``n``, the
    fluid then sees its new kinematics::

        x_m[n+1] = A_m x_m[n] + B_m Q[n],     Q[n] = C_q x_a[n] + D_q x_m[n] (+ flaps, gusts)
        E x_a[n+1] = F x_a[n] + B_q x_m[n+1] (+ flaps, gusts);

    with ``scheme="newmark"`` the structure uses the trapezoidal rule, implicit in ``Q[n+1]``,
    the scheme of route (b): with every mode the two routes are then the same equations in
    other coordinates (tests/flutter). The one-step lag of the zero-order hold is an
    ``O(dt)`` phase error of the aerodynamic forces: on the coarse Goland model
    (M = 6) it moves the critical eigenvalue by 1.4 % of its modulus.

(b) :func:`physical_model` -- the monolithic model of eqs 4.18-4.19 in physical beam coordinates:
    the linear UVLM and the Newmark beam of eq 3.38 (:func:`aeroctrl.beam.linear.state_space`),
    the nodal loads of step ``n + 1`` entering the implicit structural update, about any static
    reference of the beam (the interface maps are given, planar or general); a free-flying
    beam adds the rigid-body velocities and the attitude of eq 3.38.

States: ``[x_a; gust lags; structure; input history]`` with ``x_a = [dGamma; dGamma_w;
dGamma']`` (nondimensional) and the structure ``[q'; q]`` (a) or ``[d eta; d eta_dot]`` (b, SI).
Inputs: each control surface's deflection ``beta`` (rad, trailing edge down) -- its rate
``beta'`` by backward difference (``flap_rate="difference"``, as a single control input) or as a
separate input (``"input"``) -- then the gust ``w/V`` at each station (eq 5.6). Outputs: root
bending and torsion strains (1/m), tip vertical displacement (m) and the generalised coordinates
``q`` (mass-normalised, m kg^0.5).

A flap's kinematics reach the forces without delay (the ``D`` of eq 2.40), while the structure
uses the forces of the previous step, so the flap inputs of earlier steps are kept as
input-history states.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
import scipy.sparse as sp

from ...aero.linear import LinearUVLM
from ...aero.linear_maps import GustLag, InputMap
from ...aero.linear_wake import WakeMotion
from ...beam.linear import input_matrix, linearise, modal_state_space, state_space
from ...beam.model import BeamModel, BeamState
from ...beam.quaternions import quat2rot
from ...beam.strains import root_strain_matrix
from ...lti import DiscreteLTI
from ...scaling import Scaling
from ..channels import STRUCTURAL_OUTPUTS
from .modal_aero import ModalAerodynamics, ModalBasis
from .planar import StructuralMap, nodal_load_map
from .wake import append_wake_gust_states, append_wake_states

FLAP_RATES = ("difference", "input")
RIGID_BODY_OUTPUTS = ("body_velocity_x", "body_velocity_y", "body_velocity_z", "roll_rate",
                      "pitch_rate", "yaw_rate", "attitude_x", "attitude_y", "attitude_z")
"""Extra outputs of a free-flying :func:`physical_model`: ``v_A`` (m/s), ``omega_A`` (rad/s;
``pitch_rate = omega_y`` is nose-up positive with x aft, y starboard, z up) in A components,
and the small attitude rotation ``Theta`` of A (rad, A components; ``attitude_y`` nose up)."""


# --- structural blocks -----------------------------------------------------------------------
SCHEMES = ("zoh", "newmark")


@dataclass(frozen=True)
class ModalStructure:
    """The modal beam of eq 3.40 at one flight condition, in reduced time.

    ``E x_m[n+1] - B1 Q[n+1] = A x_m[n] + B0 Q[n]`` with ``x_m = [q'; q]`` (rates per
    nondimensional time ``c/(2V)``, ``q`` mass-normalised, m kg^0.5) and ``Q`` the
    nondimensional generalised forces ``Phi^T Q_ext / (rho V^2 c^2)``:

    * ``"zoh"`` -- eq 3.40: zero-order hold on ``Q[n]`` (``E = I``, ``B1 = 0``), exact for
      piecewise-constant forces; in feedback with the aerodynamics this is the staggered
      scheme of the thesis (fig 4.1), the structure lagging the forces by one step;
    * ``"newmark"`` -- the trapezoidal rule (Newmark ``theta1 = 1/2``, ``theta2 = 1/4``, the
      scheme of eq 3.38 and of :func:`physical_model`), implicit in ``Q[n+1]``.

    Attributes
    ----------
    E, A
        ``(2 nm, 2 nm)``.
    B0, B1
        ``(2 nm, nm)``.
    scaling
        The condition's scaling (reference chord, speed, density).
    dt
        Nondimensional time step.
    scheme
        ``"zoh"`` or ``"newmark"``.
    """

    E: np.ndarray
    A: np.ndarray
    B0: np.ndarray
    B1: np.ndarray
    scaling: Scaling
    dt: float
    scheme: str = "zoh"

    @property
    def B(self) -> np.ndarray:  # noqa: N802
        """``B0`` (the input matrix of eq 3.40 for the zero-order hold)."""
        return self.B0


def condition(model: object, velocity: float | None = None,
              density: float | None = None) -> Scaling:
    """The scaling at another speed and/or density (same chord and nondimensional step).

    Parameters
    ----------
    model
        Anything with a ``scaling`` (:class:`ModalAerodynamics`,
        :class:`~aeroctrl.aero.linear.LinearUVLM`, a nondimensional
        :class:`~aeroctrl.lti.DiscreteLTI`).
    velocity
        Free-stream speed (m/s, > 0); default the model's.
    density
        Air density (kg/m^3, >= 0); default the model's.
    """
    sc = model.scaling
    if sc is None:
        raise ValueError("the aerodynamic model carries no Scaling: it must be nondimensional")
    v = sc.velocity if velocity is None else float(velocity)
    rho = sc.density if density is None else float(density)
    if not (v > 0 and rho >= 0):
        raise ValueError(f"flight condition velocity = {v} m/s, density = {rho} kg/m^3: "
                         "need velocity > 0 and density >= 0")
    return Scaling(sc.chord, v, rho)


def modal_structure(basis: ModalBasis, scaling: Scaling, dt: float,
                    scheme: str = "zoh") -> ModalStructure:
    """The modal beam (eqs 3.39-3.40) of ``basis`` at ``scaling``, nondimensional step ``dt``.

    Parameters
    ----------
    basis
        Mass-orthonormal modes (their frequencies, Hz).
    scaling
        Flight condition.
    dt
        Nondimensional time step of the aerodynamics.
    scheme
        ``"zoh"`` (eq 3.40, :func:`aeroctrl.beam.linear.modal_state_space`) or ``"newmark"``.
    """
    nm = basis.n_modes
    if scheme == "zoh":
        mss = modal_state_space(basis.frequencies_hz, scaling, dt * scaling.time)
        return ModalStructure(np.eye(2 * nm), mss.A, mss.B, np.zeros_like(mss.B), scaling,
                              float(dt), scheme)
    if scheme != "newmark":
        raise ValueError(f"scheme = {scheme!r}: allowed values are {', '.join(SCHEMES)}")
    k = scaling.reduced_frequency(np.maximum(basis.frequencies_hz, 0.0))
    ac = np.zeros((2 * nm, 2 * nm))
    ac[:nm, nm:] = -np.diag(k**2)
    ac[nm:, :nm] = np.eye(nm)
    bc = np.zeros((2 * nm, nm))
    bc[:nm] = scaling.force * scaling.time**2 * np.eye(nm)  # rho c^4 / 4
    h = 0.5 * float(dt)
    return ModalStructure(np.eye(2 * nm) - h * ac, np.eye(2 * nm) + h * ac, h * bc, h * bc,
                          scaling, float(dt), scheme)


@dataclass(frozen=True)
class _InputHistory:
    """External flap inputs ``w`` and the aerodynamic flap inputs ``v = P0 w[n] + P1 w[n-1]``."""

    p0: np.ndarray
    p1: np.ndarray
    names: tuple[str, ...]

    @property
    def n_inputs(self) -> int:
        return self.p0.shape[1]

    @property
    def n_states(self) -> int:
        """History states: ``w[n]`` always, ``w[n-1]`` when rates are differenced."""
        return self.n_inputs * (2 if np.any(self.p1) else 1)


def _flap_history(names: Sequence[str], dt: float, flap_rate: str) -> _InputHistory:
    """Pair the aerodynamic inputs ``[beta, beta', ...]`` into external flap inputs."""
    if flap_rate not in FLAP_RATES:
        raise ValueError(f"flap_rate = {flap_rate!r}: allowed values are {', '.join(FLAP_RATES)}")
    names = tuple(names)
    nv = len(names)
    if flap_rate == "input" or nv == 0:
        return _InputHistory(np.eye(nv), np.zeros((nv, nv)), names)
    if nv % 2 or any(names[2 * i + 1] != names[2 * i] + "'" for i in range(nv // 2)):
        raise ValueError(f"flap inputs {names}: expected pairs (beta, beta') for "
                         "flap_rate='difference'")
    nw = nv // 2
    p0, p1 = np.zeros((nv, nw)), np.zeros((nv, nw))
    for i in range(nw):
        p0[2 * i, i] = 1.0
        p0[2 * i + 1, i] = 1.0 / dt
        p1[2 * i + 1, i] = -1.0 / dt
    return _InputHistory(p0, p1, names[::2])


def _history_blocks(hist: _InputHistory) -> tuple[sp.csr_matrix, sp.csr_matrix, sp.csr_matrix]:
    """``(E, A, B)`` rows of the history states ``[w[n]; w[n-1]]``."""
    nw, nh = hist.n_inputs, hist.n_states
    e = sp.identity(nh, format="csr")
    a = sp.csr_matrix((nh, nh))
    b = sp.vstack([sp.identity(nw), sp.csr_matrix((nh - nw, nw))], format="csr")
    if nh > nw:
        a = sp.block_array([[sp.csr_matrix((nw, nw)), None],
                            [sp.identity(nw), sp.csr_matrix((nw, nw))]], format="csr")
    return e, a, b


def _history_gain(hist: _InputHistory) -> tuple[np.ndarray, np.ndarray]:
    """``(V_now, V_next)``: aerodynamic flap inputs of step n and n+1 from the history states
    (``v[n] = V_now h[n]``; ``v[n+1] = P0 w[n+1] + V_next h[n]``)."""
    nw = hist.n_inputs
    if hist.n_states > nw:
        return np.hstack([hist.p0, hist.p1]), np.hstack([hist.p1, np.zeros_like(hist.p1)])
    return hist.p0, hist.p1[:, :nw]


# --- (a) modal aerodynamics + modal beam ---------------------------------------------------------
def _external_history(names: Sequence[str], dt: float, flap_rate: str) -> _InputHistory:
    """History of the external inputs for the aerodynamic extra inputs ``names`` (flaps
    ``beta, beta'`` and gusts): a name followed by its rate ``name'`` is one flap input
    (differenced when ``flap_rate="difference"``); any other name passes through."""
    if flap_rate not in FLAP_RATES:
        raise ValueError(f"flap_rate = {flap_rate!r}: allowed values are {', '.join(FLAP_RATES)}")
    names = tuple(names)
    nv = len(names)
    cols: list[tuple[int, int | None]] = []  # (value column, rate column)
    i = 0
    while i < nv:
        pair = (flap_rate == "difference" and i + 1 < nv and names[i + 1] == names[i] + "'")
        cols.append((i, i + 1 if pair else None))
        i += 2 if pair else 1
    nw = len(cols)
    p0, p1 = np.zeros((nv, nw)), np.zeros((nv, nw))
    for j, (v, r) in enumerate(cols):
        p0[v, j] = 1.0
        if r is not None:
            p0[r, j] = 1.0 / dt
            p1[r, j] = -1.0 / dt
    return _InputHistory(p0, p1, tuple(names[v] for v, _ in cols))


def couple_modal(aero: DiscreteLTI, basis: ModalBasis, velocity: float | None = None,
                 density: float | None = None, scheme: str = "zoh",
                 flap_rate: str = "difference", sparse: bool | None = None) -> DiscreteLTI:
    """Couple ANY nondimensional modal aerodynamic model to the modal beam (route (a)).

    This is the coupling of a full-order :class:`ModalAerodynamics` (:func:`modal_model`) and of
    a reduced one (e.g. ``aeroctrl.rom.reduce(ma.lti(), r)``, thesis table 6.1) alike.

    Parameters
    ----------
    aero
        Nondimensional :class:`~aeroctrl.lti.DiscreteLTI` (explicit or descriptor, inputs at the
        current or the next step) with a :class:`~aeroctrl.scaling.Scaling`; inputs
        ``[q1'..qn', q1..qn, extra...]`` (rates per nondimensional time), the extra inputs being
        flaps ``beta, beta'`` (rad, rad per nondimensional time) and gusts ``w/V`` in any order;
        outputs ``Q1..Qn`` (nondimensional generalised forces ``Phi^T Q_ext/(rho V^2 c^2)``),
        for the ``n`` modes of ``basis``.
    basis
        The modes (frequencies, structural outputs).
    velocity, density
        Flight condition (m/s, kg/m^3); default the model's scaling. Only the structural blocks
        depend on it (the aerodynamics are nondimensional about an unloaded reference).
    scheme
        Structural time integration, ``"zoh"`` (eq 3.40, the thesis) or ``"newmark"``
        (:class:`ModalStructure`).
    flap_rate
        ``"difference"``: one input per flap, ``beta'[n] = (beta[n] - beta[n-1])/dt``;
        ``"input"``: ``beta`` and ``beta'`` are separate inputs.
    sparse
        Sparse matrices (default: as ``aero.A``).

    Returns
    -------
    DiscreteLTI
        Descriptor model, inputs at the next step, in nondimensional time with the condition's
        :class:`~aeroctrl.scaling.Scaling` (``time_step_seconds`` is physical). States
        ``[x_aero; q'; q; input history]`` (:func:`modal_state_slices`); inputs the extra inputs
        (flaps, gusts); outputs ``basis.output_names`` (root strains 1/m, tip displacement m)
        then ``q1..qn``.
    """
    nm = basis.n_modes
    if aero.n_outputs != nm or aero.n_inputs < 2 * nm:
        raise ValueError(f"aerodynamic model with {aero.n_inputs} inputs and {aero.n_outputs} "
                         f"outputs: expected inputs [q'; q] (+ extras) and outputs Q for "
                         f"{nm} modes")
    sc = condition(aero, velocity, density)
    st = modal_structure(basis, sc, aero.dt, scheme)
    use_sparse = sp.issparse(aero.A) if sparse is None else bool(sparse)
    z = sp.csr_matrix
    na = aero.n_states
    e_a = z(aero._e())
    a_a = z(aero.A)
    b_all = z(aero.B)
    c_a = z(aero.C)
    d_all = np.asarray(aero.D.toarray() if sp.issparse(aero.D) else aero.D)
    b_q, b_e = b_all[:, :2 * nm], b_all[:, 2 * nm:]
    d_q, d_e = d_all[:, :2 * nm], d_all[:, 2 * nm:]
    names_e = tuple(aero.input_names[2 * nm:]) if aero.input_names else tuple(
        f"u{i + 1}" for i in range(aero.n_inputs - 2 * nm))
    hist = _external_history(names_e, aero.dt, flap_rate)
    v_now, v_next = _history_gain(hist)
    nw = hist.n_inputs
    b0, b1 = st.B0, st.B1
    if aero.inputs_at_next_step:
        e_rows = [[e_a, -b_q, None]]
        a_rows = [[a_a, None, b_e @ z(v_next)]]
        b_rows = [[b_e @ z(hist.p0)]]
    else:
        e_rows = [[e_a, None, None]]
        a_rows = [[a_a, b_q, b_e @ z(v_now)]]
        b_rows = [[z((na, nw))]]
    e_rows.append([z(-b1 @ c_a), z(st.E - b1 @ d_q), None])
    a_rows.append([z(b0 @ c_a), z(st.A + b0 @ d_q),
                   z(b0 @ d_e @ v_now + b1 @ d_e @ v_next)])
    b_rows.append([z(b1 @ d_e @ hist.p0)])
    he, ha, hb = _history_blocks(hist)
    e_rows.append([None, None, he])
    a_rows.append([None, None, ha])
    b_rows.append([hb])
    e = sp.block_array(e_rows, format="csr")
    a = sp.block_array(a_rows, format="csr")
    b = sp.block_array(b_rows, format="csr")
    # drop history states nothing depends on (e.g. a gust's w[n] when only w[n+1] acts)
    keep = np.ones(e.shape[0], bool)
    history = np.arange(e.shape[0]) >= na + 2 * nm
    while True:
        used = np.asarray(abs(a[np.nonzero(keep)[0]]).sum(axis=0)).ravel() > 0
        drop = keep & history & ~used
        if not drop.any():
            break
        keep &= ~drop
    idx = np.nonzero(keep)[0]
    e, a, b = e[idx][:, idx], a[idx][:, idx], b[idx]
    out = np.vstack([basis.outputs, np.eye(nm)])
    c = sp.lil_matrix((out.shape[0], idx.size))
    c[:, na + nm:na + 2 * nm] = out
    mats = [e, a, b, c.tocsr(), sp.csr_matrix((out.shape[0], nw))]
    if not use_sparse:
        mats = [m.toarray() for m in mats]
    e, a, b, c, d = mats
    return DiscreteLTI(A=a, B=b, C=c, D=d, dt=aero.dt, E=e, inputs_at_next_step=True,
                       scaling=sc, input_names=hist.names,
                       output_names=tuple(basis.output_names) + basis.names)


def modal_model(ma: ModalAerodynamics, velocity: float | None = None,
                density: float | None = None, flap_rate: str = "difference",
                gust: bool = True, scheme: str = "zoh", sparse: bool = True) -> DiscreteLTI:
    """Route (a): the modal aerodynamics (eq 5.7) in feedback with the modal beam (eq 3.40).

    :func:`couple_modal` of :meth:`ModalAerodynamics.lti`.

    Parameters
    ----------
    ma
        The modal aerodynamics (nondimensional, unloaded reference).
    velocity, density
        Flight condition (m/s, kg/m^3); default that of ``ma``.
    flap_rate, scheme
        As :func:`couple_modal`.
    gust
        Keep the gust lag states and inputs (if ``ma`` has them).
    sparse
        scipy sparse matrices (default) or dense arrays.

    Returns
    -------
    DiscreteLTI
        States ``[x_a; gust lags; q'; q; history]`` (:func:`modal_state_slices`), inputs
        ``[flaps; gusts]``, outputs ``[root strains, tip displacement; q1..qn]``.
    """
    src = ma if (gust or ma.gust is None) else replace(ma, gust=None)
    return couple_modal(src.lti(sparse=True), ma.basis, velocity, density, scheme, flap_rate,
                        sparse)


def modal_state_slices(ma: ModalAerodynamics, gust: bool = True) -> dict[str, slice]:
    """Where the blocks of :func:`modal_model`'s state vector are: ``aero``, ``gust``,
    ``rates`` (``q'``), ``q``.

    Parameters
    ----------
    ma
        The modal aerodynamics the model was built from.
    gust
        Whether the model keeps the gust lag states (as :func:`modal_model`).
    """
    na, nm = ma.n_aero_states, ma.n_modes
    ng = ma.gust.n_states if (gust and ma.gust is not None) else 0
    return {"aero": slice(0, na), "gust": slice(na, na + ng),
            "rates": slice(na + ng, na + ng + nm), "q": slice(na + ng + nm, na + ng + 2 * nm)}


# --- (b) monolithic model in physical coordinates ---------------------------------------------
@dataclass(frozen=True)
class PhysicalInterface:
    """The linear FSI of route (b): lattice kinematics of beam DOFs, nodal loads of forces.

    Attributes
    ----------
    displacement
        ``(3Kz, n)`` ``d zeta / d eta`` (m per m or rad), also ``d zeta_dot / d eta_dot``.
    loads
        ``(6 nn, 3Kz)`` nodal forces and moments in A (N, N m) per vertex force (N).
    velocity_displacement
        ``(3Kz, n)`` ``d zeta_dot / d eta`` at a moving reference (1/s), or ``None``.
    load_stiffness
        ``(6 nn, n)`` change of the nodal loads with the DOFs at fixed vertex forces (a loaded
        reference), or ``None``.
    rigid_rate
        ``(3Kz, 6)`` ``d zeta_dot / d [v_A; omega_A]`` (m/s per m/s or rad/s, G frame) of a
        free-flying beam, or ``None`` (clamped).
    attitude, attitude_rate
        ``(3Kz, 3)`` ``d zeta / d Theta`` (m/rad) and ``d zeta_dot / d Theta`` (m/s per rad) for
        a small rotation ``Theta`` of the A frame (A components), free-flying only.
    force_stiffness
        ``(n_total, n_dof + 3)`` derivative of the generalised forces of the reference vertex
        forces with respect to ``[eta; Theta]`` at fixed forces (N per m or rad; the
        ``force_eta`` and ``force_attitude`` of the linearised interface): the load stiffness of
        a loaded free-flying reference (a trim), rigid-body rows included; or ``None``.
    flap_loads
        ``(6 nn, nf)`` dead nodal loads in A per radian of each flap deflection at fixed
        reference vertex forces ``F0`` (N m per rad: the moments ``C_AG (dzeta x F0)`` of the
        forces at the vertices the flap moves, the interface's ``nodal_dead_flap``), one
        column per flap in the order of :func:`physical_model`'s ``flaps``; or ``None``
        (an unloaded reference).
    """

    displacement: sp.csr_matrix
    loads: sp.csr_matrix
    velocity_displacement: sp.csr_matrix | None = None
    load_stiffness: sp.csr_matrix | None = None
    rigid_rate: sp.csr_matrix | None = None
    attitude: np.ndarray | None = None
    attitude_rate: np.ndarray | None = None
    force_stiffness: np.ndarray | None = None
    flap_loads: np.ndarray | None = None


def planar_interface(model: BeamModel, fsi: StructuralMap,
                     state: BeamState | None = None) -> PhysicalInterface:
    """The :class:`PhysicalInterface` of a planar map (reference at rest, unloaded).

    Parameters
    ----------
    model
        The beam.
    fsi
        Planar structural map of the lattice (:mod:`aeroctrl.coupling.linear.planar`).
    state
        Beam reference for the nodal load map (default undeformed).
    """
    return PhysicalInterface(fsi.displacement, nodal_load_map(model, fsi, state))


def _kinematic_inputs(lm: LinearUVLM, interface: PhysicalInterface, nd: int, ns: int,
                      sc: Scaling, free: bool) -> sp.csr_matrix:
    """``S`` (9 Kz, ns): beam state of eq 3.38 -> aerodynamic inputs ``[zeta'; zeta; nu]``.

    Beam state ``[eta; eta_dot]`` (clamped) or ``[eta; eta_dot; v_A; omega_A; Theta]``
    (free-flying); nondimensional outputs ``zeta / c`` and ``zeta' = zeta_dot (c / 2V) / c``.
    The air velocity ``nu`` is not a beam quantity (zero rows).  The A origin's translation is
    no state (as in eq 3.38): a uniform flow is translation invariant, and the frozen-wake term
    it would add vanishes at a planar reference; about a loaded reference it is carried by the
    wake-vertex states of :mod:`aeroctrl.coupling.linear.wake` (``wake_motion``).
    """
    n3 = 3 * lm.n_vertices
    t = sp.csr_matrix(interface.displacement)[:, :nd]
    # beam state [eta; eta_dot] -> aerodynamic inputs [zeta'; zeta; nu] (nondimensional)
    s_rate = t * (sc.time / sc.chord)
    if interface.velocity_displacement is not None:
        s_disp_rate = sp.csr_matrix(interface.velocity_displacement)[:, :nd] * (sc.time / sc.chord)
    else:
        s_disp_rate = sp.csr_matrix((n3, nd))
    if not free:
        s_mat = sp.vstack([sp.hstack([s_disp_rate, s_rate]),
                           sp.hstack([t / sc.chord, sp.csr_matrix((n3, nd))]),
                           sp.csr_matrix((n3, 2 * nd))], format="csr")
        return sp.hstack([s_mat, sp.csr_matrix((9 * lm.n_vertices, ns - 2 * nd))], format="csr")
    # free-flying: columns [eta (nd), eta_dot (nd), v_A, omega_A (6), Theta (3)]
    if ns != 2 * nd + 9:
        raise ValueError(f"free-flying beam state of {ns} states: expected 2 n_dof + 9")
    rb = sp.csr_matrix(interface.rigid_rate) * (sc.time / sc.chord)
    att = sp.csr_matrix(np.asarray(interface.attitude, float))
    att_rate = (sp.csr_matrix(np.asarray(interface.attitude_rate, float))
                if interface.attitude_rate is not None else sp.csr_matrix((n3, 3)))
    z = sp.csr_matrix
    return sp.vstack([sp.hstack([s_disp_rate, s_rate, rb, att_rate * (sc.time / sc.chord)]),
                      sp.hstack([t / sc.chord, z((n3, nd + 6)), att / sc.chord]),
                      z((n3, ns))], format="csr")


def physical_model(lm: LinearUVLM, model: BeamModel, interface: PhysicalInterface,
                   basis: ModalBasis | None = None, velocity: float | None = None,
                   density: float | None = None, state: BeamState | None = None,
                   flaps: Sequence[InputMap] = (), gust: GustLag | None = None,
                   flap_rate: str = "difference", newmark_damping: float = 0.0,
                   sparse: bool = True, gravity: bool = False,
                   weight: float | None = None,
                   wake_motion: WakeMotion | None = None) -> DiscreteLTI:
    """Route (b): the monolithic model of eqs 4.18-4.19 in physical beam coordinates.

    ``E_sys X[n+1] = A_sys X[n] + B_sys w[n+1]`` with ``X = [x_a; g; eta; eta_dot; history]``::

        E_a x_a+ - G_a S x_s+ = F_a x_a (+ flaps, gusts)
        E_s x_s+ + F_s u+ = A_s x_s + B_s u,   u = q_inf L (C_a x_a + D_a S x_s) + K_L eta

    where ``S`` maps the beam state to the aerodynamic inputs (``zeta/c``, ``zeta_dot c/(2V)/c``),
    ``L`` the vertex forces to nodal loads, ``q_inf = rho V^2 c^2`` and ``K_L`` the load stiffness
    of a loaded reference; its flaps also move the reference forces (``interface.flap_loads``)
    and, with ``wake_motion``, the trailing edge the wake is shed from.

    Parameters
    ----------
    lm
        Linear UVLM about the aerodynamic reference (the lattice of the beam reference).
    model
        The beam, clamped (state ``[eta; eta_dot]``) or free-flying (state ``[eta; eta_dot;
        v_A; omega_A; Theta]`` of eq 3.38: the body motion enters the lattice kinematics
        through ``interface.rigid_rate`` and ``interface.attitude``, the aerodynamic loads the
        rigid-body rows through the beam's ``G``).
    interface
        The linear FSI (:func:`planar_interface`, or from :mod:`aeroctrl.coupling.interface`).
    basis
        Modes for the generalised-coordinate outputs ``q = Phi^T M eta`` (default none).
    velocity, density
        Flight condition (default ``lm``'s); the aerodynamics are rescaled only, which is exact
        for an unloaded reference.
    state
        Beam reference (default undeformed).
    flaps
        Flap input maps ``[beta, beta']`` (:func:`~aeroctrl.aero.linear_maps.flap_input_map`).
    gust
        Gust lag states, or ``None``.
    flap_rate
        As :func:`modal_model`.
    newmark_damping
        Newmark algorithmic damping ``alpha`` of eq 3.27 (0: trapezoidal rule).
    sparse
        Sparse (default) or dense matrices.
    gravity
        Linearise the beam with ``model.gravity`` (a deformed reference under gravity).
    weight
        ``m g`` (N) of a free-flying model: adds the output ``load_factor_z``, the change of
        the aerodynamic resultant along ``z_A`` over the weight (the perturbation of ``n_z``;
        positive up); default none.
    wake_motion
        Wake-vertex displacement states (:mod:`aeroctrl.coupling.linear.wake`), appended after
        all other states; default none (frozen wake beyond the attached row).  Skipped when its
        blocks are zero (a reference without circulation).
    """
    if wake_motion is not None and wake_motion.is_zero:
        wake_motion = None
    if model.free_flying and interface.rigid_rate is None:
        raise ValueError("physical_model: a free-flying beam needs the rigid-body and attitude "
                         "maps of the interface (PhysicalInterface.rigid_rate, attitude)")
    sc = condition(lm, velocity, density)
    dt_s = lm.dt * sc.time
    extra = (None if interface.force_stiffness is None
             else -np.asarray(interface.force_stiffness, float))
    bss = state_space(model, dt_s, state, alpha=newmark_damping, gravity=gravity,
                      extra_stiffness=extra)
    nd = model.n_dof
    ns = bss.n_states
    s_mat = _kinematic_inputs(lm, interface, nd, ns, sc, model.free_flying)
    flap_map = (sp.hstack([m.matrix for m in flaps], format="csr") if flaps
                else sp.csr_matrix((9 * lm.n_vertices, 0)))
    flap_names = tuple(n for m in flaps for n in m.names)
    hist = _flap_history(flap_names, lm.dt, flap_rate)
    v_now, v_next = _history_gain(hist)
    nh = hist.n_states
    q_inf = sc.force
    lmat = sp.csr_matrix(interface.loads)
    mats = lm.matrices(sparse=True)
    e_a, f_a = mats["E"], mats["F"]
    na = e_a.shape[0]
    k = lm.n_rings
    rows_k = sp.vstack([sp.identity(k), sp.csr_matrix((na - k, k))], format="csr")
    g_s = rows_k @ sp.csr_matrix(lm.apply_G1(s_mat))
    g_v = rows_k @ sp.csr_matrix(lm.apply_G1(flap_map))
    # loads per aerodynamic state and per beam state
    lc = np.hstack([np.asarray(lmat @ lm.C_gamma), np.asarray(lmat @ lm.C_wake),
                    np.asarray((lm.C_rate.T @ lmat.T).T.toarray())])  # (6nn, na)
    ld_s = np.asarray(lmat @ lm.apply_D(s_mat.toarray()))  # (6nn, ns)
    ld_v = np.asarray(lmat @ lm.apply_D(flap_map.toarray()))  # (6nn, nv)
    if interface.flap_loads is not None and flap_names:  # reference forces at moved vertices
        ld_v += _flap_load_columns(interface.flap_loads, flap_names) / q_inf
    if interface.load_stiffness is not None:
        ld_s[:, :nd] += np.asarray(sp.csr_matrix(interface.load_stiffness)[:, :nd].todense()) \
            / q_inf
    fb, bb = bss.F, bss.B
    z = sp.csr_matrix
    g = gust
    ng = 0 if g is None else g.n_states
    if g is not None:
        tg = g.to_inputs
        g_g = rows_k @ sp.csr_matrix(lm.apply_G1(tg))
        ld_g = np.asarray(lmat @ lm.apply_D(tg.toarray()))
    e_rows = [[e_a, None if g is None else -g_g, -g_s, None]]
    a_rows = [[f_a, None, None, g_v @ z(v_next) if nh else None]]
    b_rows = [[g_v @ z(hist.p0) if nh else z((na, hist.n_inputs)),
               None if g is None else z((na, g.input.shape[1]))]]
    if g is not None:
        e_rows.append([None, sp.identity(ng), None, None])
        a_rows.append([None, g.shift, None, None])
        b_rows.append([z((ng, hist.n_inputs)), g.input])
    # structure: E_s x+ + q F_s (Lc x_a+ + LD_s x_s+ + LD_g g+ + LD_v v+) = A_s x + q B_s (...)
    # (the history part of v[n+1] is a state of step n: it moves to the right-hand side)
    e_rows.append([z(q_inf * fb @ lc), None if g is None else z(q_inf * fb @ ld_g),
                   z(bss.E + q_inf * fb @ ld_s), None])
    a_rows.append([z(q_inf * bb @ lc), None if g is None else z(q_inf * bb @ ld_g),
                   z(bss.A + q_inf * bb @ ld_s),
                   z(q_inf * (bb @ ld_v @ v_now - fb @ ld_v @ v_next)) if nh else None])
    b_rows.append([z(-q_inf * fb @ ld_v @ hist.p0) if nh else z((ns, hist.n_inputs)),
                   None if g is None else z((ns, g.input.shape[1]))])
    if nh:
        he, ha, hb = _history_blocks(hist)
        e_rows.append([None, None, None, he])
        a_rows.append([None, None, None, ha])
        b_rows.append([hb, None if g is None else z((nh, g.input.shape[1]))])
    keep = [0] + ([1] if g is not None else []) + [2] + ([3] if nh else [])
    e = sp.block_array([[r[c] for c in keep] for r in e_rows], format="csr")
    a = sp.block_array([[r[c] for c in keep] for r in a_rows], format="csr")
    bcols = [0] + ([1] if g is not None else [])
    b = sp.block_array([[r[c] for c in bcols] for r in b_rows], format="csr")
    n_core = e.shape[0]
    if wake_motion is not None:
        # the wake is shed from the deflected flap's trailing edge: row 1 fed zeta_flap beta[n]
        flap_zeta = sp.csr_matrix(flap_map[3 * lm.n_vertices:6 * lm.n_vertices] @ z(v_now)) \
            if nh else None
        e, a, b, ld_w = append_wake_states(e, a, b, wake_motion, lm, lmat, s_mat, fb, bb,
                                           q_inf, state, model, dt_s, sc.chord, na + ng, ns,
                                           flap_zeta)
        if g is not None:  # the plant's wake also rises with the gust
            e, a, b = append_wake_gust_states(e, a, b, wake_motion, g, na, n_core,
                                              lm.n_vertices, dt_s * sc.velocity / sc.chord)
    # outputs
    ref = BeamState.reference(model) if state is None else state
    rows = [root_strain_matrix(model, ref)[:, :nd]]
    names = list(STRUCTURAL_OUTPUTS[:2])
    tip = model.tip_node()
    if model.node_dof[tip] >= 0:
        rows.append(tip_displacement_row(model, ref))
        names.append(STRUCTURAL_OUTPUTS[2])
    if basis is not None and not model.free_flying:
        mass = linearise(model, ref, gravity=False).M[:nd, :nd]
        rows.append(basis.shapes[:nd].T @ mass)
        names += list(basis.names)
    out = np.vstack(rows)
    x0 = na + ng
    if model.free_flying:  # [v_A; omega_A; Theta] of the beam state, after eta and eta_dot
        out = np.hstack([out, np.zeros((out.shape[0], ns - nd))])
        out = np.vstack([out, np.hstack([np.zeros((9, 2 * nd)), np.eye(9)])])
        names += list(RIGID_BODY_OUTPUTS)
    c = sp.lil_matrix((out.shape[0], e.shape[0]))
    c[:, x0:x0 + out.shape[1]] = out
    if model.free_flying and weight is not None:
        # resultant force along z_A of the aerodynamic loads at step n, over the weight
        gz = input_matrix(model, ref)[nd + 2]
        row = np.zeros(e.shape[0])
        row[:na] = q_inf * gz @ lc
        if g is not None:
            row[na:na + ng] = q_inf * gz @ ld_g
        row[x0:x0 + ns] = q_inf * gz @ ld_s
        if interface.force_stiffness is not None:
            fs = np.asarray(interface.force_stiffness, float)[nd + 2]
            row[x0:x0 + nd] += fs[:nd]
            row[x0 + ns - 3:x0 + ns] += fs[nd:]
        if nh:
            row[x0 + ns:n_core] = q_inf * gz @ ld_v @ v_now
        if wake_motion is not None:
            row[n_core:n_core + ld_w.shape[1]] = q_inf * gz @ ld_w
        c = sp.vstack([c.tocsr(), sp.csr_matrix(row[None] / weight)], format="lil")
        names.append("load_factor_z")
    mats_out = [e, a, b, c.tocsr(), sp.csr_matrix((c.shape[0], b.shape[1]))]
    if not sparse:
        mats_out = [m.toarray() for m in mats_out]
    e, a, b, c, d = mats_out
    return DiscreteLTI(A=a, B=b, C=c, D=d, dt=lm.dt, E=e, inputs_at_next_step=True,
                       scaling=sc, input_names=hist.names + (() if g is None else tuple(g.names)),
                       output_names=tuple(names))


def _flap_load_columns(flap_loads: np.ndarray, names: Sequence[str]) -> np.ndarray:
    """The flaps' dead nodal loads ``(6 nn, nf)`` (N m per rad) as columns of the aerodynamic
    flap inputs ``names`` (``beta`` columns; zero at the rates ``beta'``)."""
    loads = np.asarray(flap_loads, float)
    cols = [i for i, n in enumerate(names) if not n.endswith("'")]
    if loads.ndim != 2 or loads.shape[1] != len(cols):
        raise ValueError(f"PhysicalInterface.flap_loads of shape {loads.shape}: expected "
                         f"(6 n_nodes, {len(cols)}), one column per flap of {tuple(names)}")
    out = np.zeros((loads.shape[0], len(names)))
    out[:, cols] = loads
    return out


def physical_state_slices(lm: LinearUVLM, model: BeamModel, gust: GustLag | None = None
                          ) -> dict[str, slice]:
    """Where the blocks of :func:`physical_model`'s state vector are: ``aero``, ``gust``,
    ``eta``, ``eta_dot`` and, free-flying, ``rigid_body`` (``[v_A; omega_A]``, 6) and
    ``attitude`` (``Theta``, 3).

    Parameters
    ----------
    lm
        The linear UVLM of the model.
    model
        The beam (its ``n_dof``).
    gust
        The model's gust lag states, or ``None``.
    """
    na, nd = lm.n_states, model.n_dof
    ng = 0 if gust is None else gust.n_states
    out = {"aero": slice(0, na), "gust": slice(na, na + ng),
           "eta": slice(na + ng, na + ng + nd), "eta_dot": slice(na + ng + nd, na + ng + 2 * nd)}
    if model.free_flying:
        x0 = na + ng + 2 * nd
        out["rigid_body"] = slice(x0, x0 + 6)
        out["attitude"] = slice(x0 + 6, x0 + 9)
    return out


def tip_displacement_row(model: BeamModel, ref: BeamState) -> np.ndarray:
    """Tip vertical displacement (m) per structural DOF: ``(1, n_dof)``.

    Clamped, the tip node's ``z`` position DOF.  Free flying, the plant's definition
    (:class:`~aeroctrl.coupling.plant_state.PlantOutput`): the elastic displacement relative
    to A in the reference attitude's axes, ``z`` row of ``C_GA,ref (R_tip - R_tip,ref)`` --
    about a trim at incidence ``alpha`` that is ``cos(alpha) dz_A - sin(alpha) dx_A``, not the
    A-frame ``dz_A`` alone (a first-order difference of ``1 - cos(alpha)`` plus the sweep's
    axial tip motion).

    Parameters
    ----------
    model
        The beam (its tip node unconstrained).
    ref
        Reference state (its attitude ``C_GA,ref``).
    """
    row = np.zeros((1, model.n_dof))
    k = model.node_dof[model.tip_node()]
    if model.free_flying:
        row[0, k:k + 3] = quat2rot(np.ascontiguousarray(ref.quaternion, float))[2]
    else:
        row[0, k + 2] = 1.0
    return row


def structural_outputs(model: BeamModel, shapes: np.ndarray, state: BeamState | None = None
                       ) -> tuple[np.ndarray, tuple[str, ...]]:
    """Root bending/torsion strain (1/m) and tip vertical displacement (m) per unit modal
    coordinate: ``(3, nm)`` rows and their names.

    Parameters
    ----------
    model
        The beam (the tip row is left out if its tip node is constrained).
    shapes
        ``(n_dof, nm)`` mode shapes over the structural DOFs.
    state
        Reference of the strain linearisation (default undeformed).
    """
    ref = BeamState.reference(model) if state is None else state
    rows = [root_strain_matrix(model, ref)[:, :shapes.shape[0]] @ shapes]
    names = list(STRUCTURAL_OUTPUTS[:2])
    tip = model.tip_node()
    if model.node_dof[tip] >= 0:
        rows.append(tip_displacement_row(model, ref)[:, :shapes.shape[0]] @ shapes)
        names.append(STRUCTURAL_OUTPUTS[2])
    return np.vstack(rows), tuple(names)
