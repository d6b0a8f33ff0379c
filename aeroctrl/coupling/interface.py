"""The fluid-structure interface: beam kinematics to the lattice and lattice forces to the beam
(thesis section 4.1), nonlinear and consistently linearised about any deformed reference.

Frames (thesis fig 3.1): G inertial (x downstream, y starboard, z up; the lattice and the free
stream live here), A body-fixed (the beam's frame; for a clamped wing ``C_GA`` is the pitch by
the angle of attack), N the node frame of a beam node (equal to the material frame B except on
the mirrored image member, where ``C_BN`` is a constant offset, see :mod:`aeroctrl.beam.model`).

Every lattice vertex ``p`` belongs to the rigid cross-section of one beam node ``j`` (one
lattice section per node: the beam's nodes sit at the spanwise stations of the lattice) and has
constant section coordinates ``xi_p`` in N; a flap deflection ``beta`` (rad, trailing edge down)
rotates the flap's vertices about its hinge line inside the section, ``x_p = h + R(a, beta)
(xi_p - h)``.  Vertices of surfaces without a beam are fixed in A.  The nonlinear map is
(eqs 4.2-4.3)::

    zeta_p     = r_G + C_GA (R_j + C_AN(psi_j) x_p)
    zeta_dot_p = C_GA (v_A + omega_A x P_p + R_dot_j + C_AN (T(psi_j) psi_dot_j x x_p + x_dot_p))

with ``P_p = R_j + C_AN x_p``; and vertex forces ``f_p`` (G, N) give the follower nodal loads of
eqs 4.14-4.15, ``F_N = C_NA C_AG sum f_p`` and ``M_N = sum x_p x (C_NA C_AG f_p)`` (node frame),
whose generalised forces on the beam DOFs ``[R; psi]`` are ``Q_R = C_AG sum f_p`` and
``Q_psi = T^T M_N``.  The map conserves energy: ``Q . q_dot = sum f_p . zeta_dot_p`` for any
motion (the force map is the transpose of the velocity map), which the tests check.

The linearisation (:meth:`Interface.linearise`,
:class:`~aeroctrl.coupling.linear.interface.LinearInterface`) is the ``Tas`` / ``Tsa`` pair of
section 4.1.2 about any configuration (deformed, moving, rotated A frame, deflected flaps) and any
reference forces; it is dimensional (SI), vertex-major (``zeta.ravel()`` of ``(Kz, 3)``, the
ordering of :mod:`aeroctrl.aero.linear`), and its structural columns follow the beam's DOF vector (6
per free node ``[dR; dpsi]``, then ``[v; omega]`` for a free-flying model), so it combines directly
with :func:`aeroctrl.beam.linear.linearise`.  Nondimensionalisation is the job of the linear model's
:class:`~aeroctrl.scaling.Scaling`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from ..aero.kinematics import flap_hinge
from ..beam.model import BeamModel, BeamState, Loads
from ..beam.rotations import crv2rot, quat2rot
from ..case.sections import SurfaceSpec
from ..errors import CaseError
from ..lattice import Lattice, SurfaceSections
from . import kernels as K

if TYPE_CHECKING:  # pragma: no cover
    from .linear.interface import LinearInterface


def _frozen(a: np.ndarray, dtype: type = float) -> np.ndarray:
    out = np.ascontiguousarray(np.array(a, dtype=dtype))
    out.flags.writeable = False
    return out


def _c(a: np.ndarray) -> np.ndarray:
    """A C-contiguous float64 array (one Numba specialisation per kernel)."""
    return np.ascontiguousarray(a, dtype=np.float64)


class SectionFrames(NamedTuple):
    """The section coordinates and node frames of one beam state and flap deflection
    (:meth:`Interface.lattice_motion`), for :meth:`Interface.frame_loads` on that state.

    Attributes
    ----------
    state
        The beam state.
    x
        (Kz, 3) section coordinates after the flap rotation (m; frames of
        :attr:`Interface.xi`).
    cab
        (nn, 3, 3) ``C_AN`` of every node.
    """

    state: BeamState
    x: np.ndarray
    cab: np.ndarray


@dataclass(frozen=True)
class Interface:
    """Rigid-section attachment of a lattice to a beam (see the module docstring).

    Attributes
    ----------
    lattice
        The undeformed lattice (G frame, m).
    model
        The beam.
    vertex_node
        (Kz,) beam node carrying each vertex, -1 for a vertex fixed in A.
    xi
        (Kz, 3) undeflected section coordinates: in the node frame N of the vertex's node (m),
        or the A-frame position of a body-fixed vertex.
    flap
        (Kz,) index of the control surface each vertex belongs to, -1 for none.
    hinge_point, hinge_axis
        (Kz, 3) hinge point (m) and unit hinge axis of the vertex's flap, in the frame of
        ``xi``; zero for other vertices.  Positive rotation about the axis (which points to
        starboard) moves the trailing edge down.
    flap_names
        Names of the control surfaces (``"<surface>.<name>"`` if a name repeats).
    attitude
        (4,) quaternion of ``C_GA`` in the reference (the angle of attack of the case).
    section_nodes
        ``{surface: (N+1,) node of each vertex column}`` for surfaces carried by the beam.
    """

    lattice: Lattice
    model: BeamModel
    vertex_node: np.ndarray
    xi: np.ndarray
    flap: np.ndarray
    hinge_point: np.ndarray
    hinge_axis: np.ndarray
    flap_names: tuple[str, ...]
    attitude: np.ndarray
    section_nodes: Mapping[str, np.ndarray]

    @property
    def n_vertices(self) -> int:
        """Number of lattice vertices ``Kz``."""
        return self.xi.shape[0]

    @property
    def n_flaps(self) -> int:
        """Number of control surfaces."""
        return len(self.flap_names)

    # --- nonlinear map ------------------------------------------------------------------------
    def _flaps(self, flaps: Sequence[float] | np.ndarray | None,
               rates: Sequence[float] | np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        nf = self.n_flaps
        b = np.zeros(nf) if flaps is None else np.asarray(flaps, float).reshape(nf)
        bd = np.zeros(nf) if rates is None else np.asarray(rates, float).reshape(nf)
        return _c(b), _c(bd)

    def section_coordinates(self, flaps: Sequence[float] | np.ndarray | None = None,
                            flap_rates: Sequence[float] | np.ndarray | None = None
                            ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Section coordinates ``x`` (Kz, 3) (m) after flap rotation, their rates (m/s) and
        ``dx/dbeta`` (m/rad), in the frames of :attr:`xi`.

        Parameters
        ----------
        flaps, flap_rates
            (nf,) deflections (rad, trailing edge down) and rates (rad/s); default zero.
        """
        b, bd = self._flaps(flaps, flap_rates)
        return K.section_coordinates(self.xi, self.flap, self.hinge_point, self.hinge_axis, b,
                                     bd)

    def lattice_kinematics(self, state: BeamState,
                           flaps: Sequence[float] | np.ndarray | None = None,
                           flap_rates: Sequence[float] | np.ndarray | None = None
                           ) -> tuple[np.ndarray, np.ndarray]:
        """Lattice vertices and velocities in G (eqs 4.2-4.3).

        Parameters
        ----------
        state
            Beam configuration and motion: nodal positions R (m, A) and CRVs (rad), their rates,
            the A-frame origin ``r_G`` (m), attitude quaternion and velocities ``[v; omega]``
            (A components, m/s and rad/s).
        flaps, flap_rates
            (nf,) deflections (rad, trailing edge down) and rates (rad/s); default zero.

        Returns
        -------
        zeta, zeta_dot
            (Kz, 3) vertices (m) and their velocities (m/s), G frame.
        """
        x, xd, _ = self.section_coordinates(flaps, flap_rates)
        cab, _, om = K.node_frames(_c(state.crv), _c(state.crv_rates))
        beta = np.asarray(state.beta, float)
        return K.lattice_kinematics(self.vertex_node, x, xd, _c(state.positions),
                                    _c(state.velocities), cab, om, _c(quat2rot(
                                        _c(state.quaternion))), _c(state.origin),
                                    _c(beta[:3]), _c(beta[3:]))

    def lattice_motion(self, state: BeamState,
                       flaps: Sequence[float] | np.ndarray | None = None,
                       flap_rates: Sequence[float] | np.ndarray | None = None
                       ) -> tuple[np.ndarray, np.ndarray, SectionFrames]:
        """:meth:`lattice_kinematics` in one compiled call (bit for bit the same vertices and
        velocities), also returning the section coordinates and node frames of ``state`` and
        ``flaps`` for :meth:`frame_loads` (the nodal loads of forces on the same state: an
        interface evaluation's loads, without computing them again).

        Parameters
        ----------
        state, flaps, flap_rates
            As :meth:`lattice_kinematics`.

        Returns
        -------
        zeta, zeta_dot : numpy.ndarray
            (Kz, 3) vertices (m) and their velocities (m/s), G frame.
        frames : SectionFrames
            The section coordinates and node frames of ``state`` and ``flaps``.
        """
        b, bd = self._flaps(flaps, flap_rates)
        zeta, zdot, x, cab = K.lattice_motion(
            self.vertex_node, self.xi, self.flap, self.hinge_point, self.hinge_axis, b, bd,
            _c(state.crv), _c(state.crv_rates), _c(state.positions), _c(state.velocities),
            _c(state.quaternion), _c(state.origin), _c(state.beta))
        return zeta, zdot, SectionFrames(state, x, cab)

    def frame_loads(self, frames: SectionFrames, forces: np.ndarray) -> Loads:
        """:meth:`nodal_loads` of vertex forces on the state and flaps of ``frames`` (from
        :meth:`lattice_motion`), bit for bit, without recomputing the section coordinates and
        node frames.

        Parameters
        ----------
        frames
            From :meth:`lattice_motion` of the beam state the forces act on.
        forces
            (Kz, 3) vertex forces (N), G frame.

        Returns
        -------
        Loads
            As :meth:`nodal_loads`.
        """
        state = frames.state
        bn = self.model.body_node
        bpos = _c(state.positions[bn]) if bn >= 0 else np.zeros(3)
        fol, dead = K.frame_nodal_loads(self.vertex_node, frames.x, frames.cab,
                                        _c(state.quaternion), _c(forces), self.model.n_nodes,
                                        bn, bpos)
        return Loads.owning(dead, fol)

    def nodal_loads(self, state: BeamState, forces: np.ndarray,
                    flaps: Sequence[float] | np.ndarray | None = None) -> Loads:
        """Beam loads of vertex forces (eqs 4.14-4.15).

        Parameters
        ----------
        state
            Beam configuration (positions, CRVs and attitude are used).
        forces
            (Kz, 3) vertex forces (N), G frame.
        flaps
            (nf,) deflections (rad), which move the moment arms of the flap vertices.

        Returns
        -------
        Loads
            ``follower`` ``[F_N, M_N]`` per node in its node frame (N, N m) -- the material
            frame of eqs 4.14-4.15 except on a mirrored image member, where the node frame is
            the one the beam's follower loads use; ``dead`` holds the loads of body-fixed
            vertices on the body node of a free-flying model (A frame), otherwise zero.
        """
        x, _, _ = self.section_coordinates(flaps, None)
        cab, _, _ = K.node_frames(_c(state.crv), _c(state.crv_rates))
        cag = quat2rot(_c(state.quaternion)).T
        bn = self.model.body_node
        bpos = _c(state.positions[bn]) if bn >= 0 else np.zeros(3)
        fol, dead = K.nodal_loads(self.vertex_node, x, cab, _c(cag), _c(forces),
                                  self.model.n_nodes, bn, bpos)
        return Loads(dead, fol)

    def material_loads(self, state: BeamState, forces: np.ndarray,
                       flaps: Sequence[float] | np.ndarray | None = None) -> np.ndarray:
        """Eqs 4.14-4.15 literally: ``[f_B; m_B]`` (nn, 6) per node in its material frame B
        (N, N m); equal to :meth:`nodal_loads` ``.follower`` except on a mirrored image
        member, whose node frames differ from B by the constant ``C_BN``.

        Parameters
        ----------
        state, forces, flaps
            As :meth:`nodal_loads`.
        """
        fol = self.nodal_loads(state, forces, flaps).follower
        lam = self.model.node_offset  # C_BN per node
        return np.concatenate([np.einsum("nij,nj->ni", lam, fol[:, :3]),
                               np.einsum("nij,nj->ni", lam, fol[:, 3:])], axis=1)

    def generalised_forces(self, state: BeamState, forces: np.ndarray,
                           flaps: Sequence[float] | np.ndarray | None = None) -> np.ndarray:
        """Generalised forces ``Q`` (n_total,) of vertex forces ``(Kz, 3)`` (N, G frame).

        ``Q . q_dot = sum_p f_p . zeta_dot_p`` (virtual work); rows follow the beam's DOF vector
        (``[Q_R; Q_psi]`` per free node, then the resultant ``[F; M]`` about the A origin in A
        for a free-flying model).  Equal to the generalised forces the beam computes from
        :meth:`nodal_loads`.

        Parameters
        ----------
        state, forces, flaps
            As :meth:`nodal_loads`.
        """
        x, _, _ = self.section_coordinates(flaps, None)
        cab, tan, _ = K.node_frames(_c(state.crv), _c(state.crv_rates))
        cag = quat2rot(_c(state.quaternion)).T
        m = self.model
        return K.generalised_forces(self.vertex_node, m.node_dof, m.n_total, m.free_flying, x,
                                    _c(state.positions), cab, tan, _c(cag), _c(forces))

    # --- linearisation ------------------------------------------------------------------------
    def linearise(self, state: BeamState, forces: np.ndarray | None = None,
                  flaps: Sequence[float] | np.ndarray | None = None,
                  flap_rates: Sequence[float] | np.ndarray | None = None) -> LinearInterface:
        """Consistent linearisation of the interface about a configuration (section 4.1.2).

        Parameters
        ----------
        state
            Reference beam configuration and motion (any deformation, rates, A-frame attitude
            and velocities).
        forces
            (Kz, 3) reference vertex forces (N, G); their rotation with the structure gives the
            ``force_*`` and ``nodal_*`` configuration terms.  Default zero.
        flaps, flap_rates
            Reference deflections (rad) and rates (rad/s).

        Returns
        -------
        LinearInterface
            Checked against central finite differences of :meth:`lattice_kinematics`,
            :meth:`generalised_forces` and :meth:`nodal_loads` in ``tests/coupling``.
        """
        from .linear.interface import linearise_interface

        return linearise_interface(self, state, forces, flaps, flap_rates)




# --- construction -------------------------------------------------------------------------------
def _rot_y(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def build_interface(lattice: Lattice, sections: Mapping[str, SurfaceSections],
                    surfaces: Sequence[SurfaceSpec], model: BeamModel, beam_surface: str,
                    alpha_deg: float, source: str = "<case>") -> Interface:
    """Attach a lattice to a surface-following beam with rigid sections.

    Parameters
    ----------
    lattice, sections
        From :func:`aeroctrl.lattice.build_lattice` (undeformed, pitched by ``alpha_deg``).
    surfaces
        The case's surfaces (for the control surfaces).
    model
        The beam, built with its nodes at the lattice's spanwise stations
        (:func:`aeroctrl.coupling.model.build_aeroelastic` does this); member 0 carries the
        starboard columns, member 1 (its image) the port columns of a mirrored surface.
    beam_surface
        Name of the surface the beam follows.
    alpha_deg
        Angle of attack: ``C_GA`` is the pitch about y by this angle.
    source
        Case file name for error messages.

    Raises
    ------
    CaseError
        If the beam's nodes are not one per lattice column.
    """
    from ..beam.rotations import rot2quat

    cga = _rot_y(np.radians(alpha_deg))
    cag = cga.T
    kz = lattice.n_vertices
    vertex_node = np.full(kz, -1, dtype=np.int64)
    zeta_a = lattice.vertices @ cag.T  # undeformed vertices in A (r_G = 0)
    xi = zeta_a.copy()
    section_nodes: dict[str, np.ndarray] = {}
    grid = lattice.surface(beam_surface)
    sec = sections[beam_surface]
    n_cols = grid.n + 1
    members = model.member_nodes
    mirrored = bool(np.any(sec.eta < 0))
    side = grid.n // 2 if mirrored else grid.n
    if mirrored and len(members) < 2:
        raise CaseError(f"{source}: beam.mirror = false: surface {beam_surface!r} is mirrored, "
                        "so its port half needs the beam's image member (beam.mirror = true)")
    for nodes in members[: 2 if mirrored else 1]:
        if nodes.size != side + 1:
            spec_elems = (model.n_elements // len(members))
            raise CaseError(
                f"{source}: beam.elements = {spec_elems}: the beam has {nodes.size} nodes per "
                f"member but surface {beam_surface!r} has {side + 1} spanwise lattice stations "
                f"per side; the coupling needs one lattice section per beam node, i.e. "
                f"beam.elements = {side // (model.nodes_per_element - 1)} for "
                f"{model.nodes_per_element}-noded elements (or omit beam.elements)"
                if side % (model.nodes_per_element - 1) == 0 else
                f"{source}: beam.elements = {spec_elems}: the beam has {nodes.size} nodes per "
                f"member but surface {beam_surface!r} has {side + 1} spanwise lattice stations "
                f"per side, which {model.nodes_per_element}-noded elements cannot match; use an "
                "even spanwise_panels or beam.nodes_per_element = 2")
    cols = np.arange(n_cols)
    if mirrored:
        node_of_col = np.where(cols >= side, members[0][np.clip(cols - side, 0, side)],
                               members[1][np.clip(side - cols, 0, side)])
    else:
        node_of_col = members[0][cols]
    section_nodes[beam_surface] = _frozen(node_of_col, np.int64)
    # elastic-axis points must coincide with the nodes (consistency of the two discretisations)
    ea_a = sec.elastic_axis @ cag.T
    gap = np.abs(ea_a - model.positions[node_of_col]).max()
    scale = max(1.0, float(np.abs(model.positions).max()))
    if gap > 1e-8 * scale:
        raise CaseError(f"{source}: beam.surface = {beam_surface!r}: the beam nodes are up to "
                        f"{gap:.3g} m from the lattice's elastic-axis stations; build the beam "
                        "with build_aeroelastic (nodes at the lattice stations)")
    ii, jj = np.meshgrid(np.arange(grid.m + 1), cols, indexing="ij")
    verts = np.asarray(grid.vertex(ii.ravel(), jj.ravel()))
    nodes = node_of_col[jj.ravel()]
    vertex_node[verts] = nodes
    c_an = np.array([crv2rot(np.ascontiguousarray(model.crv[n])) for n in range(model.n_nodes)])
    rel = zeta_a[verts] - model.positions[nodes]
    xi[verts] = np.einsum("nji,nj->ni", c_an[nodes], rel)  # C_NA (zeta_A - R)
    # control surfaces
    flap = np.full(kz, -1, dtype=np.int64)
    hinge_point = np.zeros((kz, 3))
    hinge_axis = np.zeros((kz, 3))
    names: list[tuple[str, str]] = []
    for spec in surfaces:
        for control in spec.control_surfaces:
            h = flap_hinge(lattice, sections, spec.name, control)
            f = len(names)
            names.append((spec.name, control.name))
            v = h.vertices
            flap[v] = f
            pa = h.points @ cag.T
            aa = h.axes @ cag.T
            n = vertex_node[v]
            att = n >= 0
            hp = pa.copy()
            ax = aa.copy()
            if np.any(att):
                cn = c_an[n[att]]
                hp[att] = np.einsum("nji,nj->ni", cn, pa[att] - model.positions[n[att]])
                ax[att] = np.einsum("nji,nj->ni", cn, aa[att])
            hinge_point[v] = hp
            hinge_axis[v] = ax
    plain = [c for _, c in names]
    flap_names = tuple(c if plain.count(c) == 1 else f"{s}.{c}" for s, c in names)
    return Interface(
        lattice=lattice, model=model, vertex_node=_frozen(vertex_node, np.int64), xi=_frozen(xi),
        flap=_frozen(flap, np.int64), hinge_point=_frozen(hinge_point),
        hinge_axis=_frozen(hinge_axis), flap_names=flap_names,
        attitude=_frozen(rot2quat(np.ascontiguousarray(cga))), section_nodes=section_nodes)
