"""The beam's data: an immutable model built from plain arrays, its state and its loads.

A :class:`BeamModel` is a set of members (reference lines of 2- or 3-noded elements, thesis
section 3.1.3) that may share nodes (a member's root may be attached to any node of an earlier
member), initially curved and twisted, with 6x6 cross-sectional stiffness and mass matrices
(eq 3.18, mass-centroid offset included) varying linearly along each member, lumped masses,
clamped or free nodes, or a free-flying body frame A attached at one node. It is built by
:func:`aeroctrl.beam.model.make_model` (or :func:`~aeroctrl.beam.model.build_beam` from a
``[beam]`` table); every name here is also importable from :mod:`aeroctrl.beam.model`.

Node frames and material frames
-------------------------------
Each node carries one CRV (eq 3.23 interpolates these).  At a junction two members may have
different material frames; to keep one CRV per node, every member ``k`` has a constant rotation
``Lambda_k = C_{B N}`` from its *node frame* N to its material frame B, chosen so that the node
frames are continuous at its root.  Strains and section matrices transform by the constant
congruence ``L = diag(Lambda, Lambda)`` (``S_N = L^T S_B L``, ``M_N = L^T M_B L``), which is exact
for straight or curved members because ``Lambda`` is constant along the member.  Members without
a parent have ``Lambda = I`` (node frame = material frame).  Only tree-like connectivity is
supported (no closed loops).

Frames of reference: G inertial, A body (equal to G for clamped and free structures unless the
state says otherwise), B material (x_B along the line root to tip).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from .elements import gauss_legendre, shape_functions
from .rotations import crv2rot, rot2crv


def _frozen(a: np.ndarray, dtype: type = float) -> np.ndarray:
    out = np.ascontiguousarray(np.array(a, dtype=dtype))
    out.flags.writeable = False
    return out


@dataclass(frozen=True)
class Member:
    """Plain-array description of one member (input of :func:`make_model`).

    Attributes
    ----------
    name
        Member name.
    points
        (n, 3) node positions root to tip in the A frame (m), ``n = elements (npe - 1) + 1``
        (mid-nodes of 3-noded elements included).
    frames
        (n, 3, 3) material frames ``C_AB`` at the nodes (columns: x_B, y_B, z_B in A).
    stiffness
        (2, 6, 6) cross-sectional stiffness at root and tip in the material frame, order
        ``[gamma_1..3, kappa_1..3]`` (N, N m, N m^2); linear in arc length in between.
    mass_per_length
        (2,) kg/m at root and tip.
    mass_offset
        (2, 3) centroid offset xi_B (m) at root and tip (eq 3.18).
    inertia
        (2, 3, 3) sectional inertia J at the reference line in B (kg m) at root and tip.
    parent
        ``(member, node)``: the root is the ``node``-th node of an earlier member; or None.
    """

    name: str
    points: np.ndarray
    frames: np.ndarray
    stiffness: np.ndarray
    mass_per_length: np.ndarray
    mass_offset: np.ndarray
    inertia: np.ndarray
    parent: tuple[int, int] | None = None


@dataclass(frozen=True)
class Loads:
    """Nodal loads.

    Attributes
    ----------
    dead
        (nn, 6) ``[F_A, M_A]`` per node, A frame (N, N m).
    follower
        (nn, 6) ``[F, M]`` per node in the node frame (equal to the material frame except on
        members attached with a frame offset, see :func:`Loads.from_material`) (N, N m).
    """

    dead: np.ndarray
    follower: np.ndarray

    def __post_init__(self) -> None:
        # read-only float64 copies: immutable, and one Numba specialisation of the kernels
        for name in ("dead", "follower"):
            a = getattr(self, name)
            if not (isinstance(a, np.ndarray) and a.dtype == np.float64 and not a.flags.writeable
                    and a.flags.c_contiguous and a.ndim == 2 and a.shape[1] == 6):
                object.__setattr__(self, name, _frozen(np.asarray(a, float).reshape(-1, 6)))

    def __reduce__(self) -> tuple:
        # pickle / copy / deepcopy rebuild from the two arrays: read-only copies again, and no
        # attribute cached on this instance (the FSI load vector) is carried over
        return (type(self), (np.array(self.dead), np.array(self.follower)))

    @classmethod
    def owning(cls, dead: np.ndarray, follower: np.ndarray) -> Loads:
        """Loads that take two new arrays as they are, made read-only (no copy): for arrays
        no one else holds, e.g. a kernel's results; anything else is copied as
        :class:`Loads` does.

        Parameters
        ----------
        dead, follower
            (nn, 6) float64 arrays (N, N m), as the attributes.
        """
        for a in (dead, follower):
            if isinstance(a, np.ndarray):
                a.flags.writeable = False
        return cls(dead, follower)

    @staticmethod
    def zeros(n_nodes: int) -> Loads:
        """No loads.

        Parameters
        ----------
        n_nodes
            Number of nodes ``nn``.
        """
        return Loads(_frozen(np.zeros((n_nodes, 6))), _frozen(np.zeros((n_nodes, 6))))

    @staticmethod
    def from_material(model: BeamModel, dead: np.ndarray | None = None,
                      follower: np.ndarray | None = None) -> Loads:
        """Loads with follower components given in each node's material frame.

        Parameters
        ----------
        model
            The beam (its node-frame offsets ``Lambda``).
        dead
            (nn, 6) ``[F_A, M_A]`` per node in the A frame (N, N m); default zero.
        follower
            (nn, 6) ``[F_B, M_B]`` per node in its material frame (N, N m), converted here to
            node frames; default zero.
        """
        nn = model.n_nodes
        d = np.zeros((nn, 6)) if dead is None else np.asarray(dead, float).reshape(nn, 6)
        f = np.zeros((nn, 6)) if follower is None else np.asarray(follower, float).reshape(nn, 6)
        lam = model.node_offset
        fn = np.empty_like(f)
        fn[:, 0:3] = np.einsum("nji,nj->ni", lam, f[:, 0:3])
        fn[:, 3:6] = np.einsum("nji,nj->ni", lam, f[:, 3:6])
        return Loads(_frozen(d), _frozen(fn))

    @staticmethod
    def distributed(model: BeamModel, force_per_length: Sequence[float],
                    moment_per_length: Sequence[float] = (0.0, 0.0, 0.0), *,
                    follower: bool = True, members: Sequence[int] | None = None) -> Loads:
        """Consistent nodal loads ``int N_a q ds`` of a uniform distributed load.

        Parameters
        ----------
        model
            The beam.
        force_per_length, moment_per_length
            (3,) N/m and N m/m; in each element's material frame if ``follower`` (the load
            turns with the sections, lumped to nodes with the nodal rotations), else in A.
        follower
            Follower loads (default) or dead loads in A.
        members
            Members loaded (default all).
        """
        q = np.asarray(force_per_length, float)
        mq = np.asarray(moment_per_length, float)
        xg, wg = gauss_legendre(model.nodes_per_element + 1)
        ng, dg = shape_functions(xg, model.nodes_per_element)
        out = np.zeros((model.n_nodes, 6))
        for e in range(model.n_elements):
            if members is not None and int(model.element_member[e]) not in members:
                continue
            conn = model.connectivity[e]
            jac = np.linalg.norm(dg @ model.positions[conn], axis=1)
            wa = (wg * jac) @ ng  # (npe,) int N_a ds
            lam = model.element_offset[e] if follower else np.eye(3)
            for a, n in enumerate(conn):
                out[n, :3] += wa[a] * (lam.T @ q)
                out[n, 3:] += wa[a] * (lam.T @ mq)
        zero = np.zeros((model.n_nodes, 6))
        if follower:
            return Loads(_frozen(zero), _frozen(out))
        return Loads(_frozen(out), _frozen(zero))

    def scaled(self, factor: float) -> Loads:
        """The loads times ``factor``.

        Parameters
        ----------
        factor
            Scale of both dead and follower loads.
        """
        return Loads.owning(self.dead * factor, self.follower * factor)

    def __add__(self, other: Loads) -> Loads:
        return Loads.owning(self.dead + other.dead, self.follower + other.follower)


@dataclass(frozen=True)
class BeamModel:
    """An immutable discretised beam (see the module docstring).

    Attributes
    ----------
    positions, crv
        (nn, 3) reference nodal positions R (m, A frame) and node-frame CRVs (rad).
    node_offset
        (nn, 3, 3) ``Lambda`` of the member that owns each node (material = Lambda node frame).
    connectivity
        (ne, npe) node indices; 3-noded elements are ordered (end, middle, end).
    element_member, node_member
        (ne,), (nn,) member index of each element / node (a junction node belongs to the parent).
    member_nodes
        Node indices root to tip of each member.
    member_names
        Names of the members.
    node_dof
        (nn,) first global DOF of each node, -1 if clamped (or attached to the body frame).
    n_dof
        Number of structural DOFs (6 per unconstrained node).
    free_flying
        Whether the six rigid-body DOFs ``[v; omega]`` of the A frame follow the structural ones.
    body_node
        Node attached to the A frame (free-flying), else -1.
    nk, dnk, wk, stiffness, gamma0, kappa0
        Stiffness quadrature (see :func:`aeroctrl.beam.elements.element_terms`).
    nm, wm, mass, cg, inertia
        Mass quadrature.
    lumped_node, lumped_mass, lumped_cg, lumped_inertia
        Lumped masses (node frames; inertia at the node).
    dn_nodes, gamma0_nodes, kappa0_nodes, stiffness_nodes
        Element-node data for strain outputs: d/ds (ne, npe, npe), reference strains
        (ne, npe, 3), stiffness (ne, npe, 6, 6) in node frames.
    element_offset
        (ne, 3, 3) ``Lambda`` of each element's member.
    gravity
        (3,) gravitational acceleration in the G frame (m/s^2).
    loads
        Default loads (from the case file).
    load_steps, tolerance, max_iterations
        Default static solver settings (eq 4.16).
    kl, ku
        Lower/upper bandwidth of the structural matrices.
    free_range
        Unconstrained nodes as a slice ``(first, last + 1)`` when contiguous, else (-1, -1).
    """

    positions: np.ndarray
    crv: np.ndarray
    node_offset: np.ndarray
    connectivity: np.ndarray
    element_member: np.ndarray
    node_member: np.ndarray
    member_nodes: tuple[np.ndarray, ...]
    member_names: tuple[str, ...]
    node_dof: np.ndarray
    n_dof: int
    free_flying: bool
    body_node: int
    nk: np.ndarray
    dnk: np.ndarray
    wk: np.ndarray
    stiffness: np.ndarray
    gamma0: np.ndarray
    kappa0: np.ndarray
    nm: np.ndarray
    wm: np.ndarray
    mass: np.ndarray
    cg: np.ndarray
    inertia: np.ndarray
    lumped_node: np.ndarray
    lumped_mass: np.ndarray
    lumped_cg: np.ndarray
    lumped_inertia: np.ndarray
    dn_nodes: np.ndarray
    gamma0_nodes: np.ndarray
    kappa0_nodes: np.ndarray
    stiffness_nodes: np.ndarray
    element_offset: np.ndarray
    gravity: np.ndarray
    loads: Loads = field(repr=False)
    load_steps: int = 10
    tolerance: float = 1e-5
    max_iterations: int = 50
    kl: int = 0
    ku: int = 0
    free_range: tuple[int, int] = (-1, -1)
    """``(first, last + 1)`` if the unconstrained nodes are contiguous, else ``(-1, -1)``."""

    @property
    def n_nodes(self) -> int:
        """Number of nodes."""
        return self.positions.shape[0]

    @property
    def n_elements(self) -> int:
        """Number of elements."""
        return self.connectivity.shape[0]

    @property
    def nodes_per_element(self) -> int:
        """2 or 3."""
        return self.connectivity.shape[1]

    @property
    def n_total(self) -> int:
        """Structural plus rigid-body DOFs."""
        return self.n_dof + (6 if self.free_flying else 0)

    @property
    def has_mass(self) -> bool:
        """Whether any mass is present."""
        return bool(self.mass.max(initial=0.0) > 0 or self.lumped_mass.max(initial=0.0) > 0)

    def tip_node(self, member: int = 0) -> int:
        """Last node of a member.

        Parameters
        ----------
        member
            Member index (0: the first line).
        """
        return int(self.member_nodes[member][-1])

    def root_node(self, member: int = 0) -> int:
        """First node of a member.

        Parameters
        ----------
        member
            Member index (0: the first line).
        """
        return int(self.member_nodes[member][0])

    def material_crv(self, crv: np.ndarray) -> np.ndarray:
        """CRVs (nn, 3) of the material frames (rad).

        Parameters
        ----------
        crv
            (nn, 3) node-frame CRVs (rad).
        """
        out = np.empty_like(crv)
        for n in range(crv.shape[0]):
            out[n] = rot2crv(crv2rot(np.ascontiguousarray(crv[n])) @ self.node_offset[n].T)
        return out

    def dof_vector(self, nodal: np.ndarray, rigid: np.ndarray | None = None) -> np.ndarray:
        """Pack nodal values into a DOF vector ``(n_total,)``.

        Parameters
        ----------
        nodal
            (nn, 6) values per node ``[translation; rotation]``; constrained nodes are
            dropped.
        rigid
            (6,) rigid-body values ``[v; omega]`` (free-flying models only); default zero.
        """
        out = np.zeros(self.n_total)
        for n in range(self.n_nodes):
            d = self.node_dof[n]
            if d >= 0:
                out[d:d + 6] = nodal[n]
        if self.free_flying and rigid is not None:
            out[self.n_dof:] = rigid
        return out

    def nodal_array(self, q: np.ndarray) -> np.ndarray:
        """(nn, 6) nodal increments of a DOF vector (zero at constrained nodes).

        Parameters
        ----------
        q
            ``(n_dof,)`` or ``(n_total,)`` DOF vector; rigid-body entries are ignored.
        """
        out = np.zeros((self.n_nodes, 6))
        for n in range(self.n_nodes):
            d = self.node_dof[n]
            if d >= 0:
                out[n] = q[d:d + 6]
        return out


@dataclass(frozen=True)
class BeamState:
    """Configuration and motion of a beam (arrays read-only).

    Attributes
    ----------
    positions, crv
        (nn, 3) nodal R (m, A frame) and node-frame CRVs (rad).
    velocities, crv_rates, accelerations, crv_accelerations
        (nn, 3) their first and second time derivatives (m/s, rad/s, m/s^2, rad/s^2).
    beta, beta_dot
        (6,) A-frame velocity ``[v; omega]`` in A components (m/s, rad/s) and its rate.
    quaternion
        (4,) attitude of A in G, eq 3.2.
    origin
        (3,) position of the A origin in G (m).
    time
        (s).
    """

    positions: np.ndarray
    crv: np.ndarray
    velocities: np.ndarray
    crv_rates: np.ndarray
    accelerations: np.ndarray
    crv_accelerations: np.ndarray
    beta: np.ndarray
    beta_dot: np.ndarray
    quaternion: np.ndarray
    origin: np.ndarray
    time: float = 0.0

    @staticmethod
    def reference(model: BeamModel) -> BeamState:
        """The undeformed state at rest (A coincident with G).

        Parameters
        ----------
        model
            The beam (its reference positions and CRVs).
        """
        z = np.zeros((model.n_nodes, 3))
        return BeamState(_frozen(model.positions), _frozen(model.crv), _frozen(z), _frozen(z),
                         _frozen(z), _frozen(z), _frozen(np.zeros(6)), _frozen(np.zeros(6)),
                         _frozen([1.0, 0.0, 0.0, 0.0]), _frozen(np.zeros(3)))

    def replace(self, **changes: object) -> BeamState:
        """A copy with some fields replaced (arrays are copied and frozen)."""
        values = {k: getattr(self, k) for k in self.__dataclass_fields__}
        for k, v in changes.items():
            values[k] = v if k == "time" else _frozen(v)
        return BeamState(**values)

    def gravity_a(self, model: BeamModel) -> np.ndarray:
        """Gravity (3,) in A components (m/s^2).

        Parameters
        ----------
        model
            The beam (its gravity in G); the attitude is this state's quaternion.
        """
        from .rotations import quat2rot

        return np.ascontiguousarray(quat2rot(np.ascontiguousarray(self.quaternion)).T
                                    @ model.gravity)
