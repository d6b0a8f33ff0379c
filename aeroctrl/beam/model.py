"""Building the beam model: :func:`make_model` from plain arrays, :func:`build_beam` from a
``[beam]`` table, and the frames of a reference line (:func:`line_frames`).

The model, its state and its loads (:class:`BeamModel`, :class:`BeamState`, :class:`Loads`,
:class:`Member`) are the data types of :mod:`aeroctrl.beam.data`, where the node and material
frames of a model are described; they are re-exported here, so that
``from aeroctrl.beam.model import BeamModel, make_model`` keeps working.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..case.beam import BeamSpec
from ..errors import CaseError
from .data import BeamModel, BeamState, Loads, Member, _frozen
from .elements import gauss_legendre, shape_functions
from .rotations import crv2rot, crv2tan, crv_nearest, rot2crv, rotation_about

__all__ = ["BeamModel", "BeamState", "Loads", "Member", "build_beam", "line_frames",
           "make_model"]

# ---------------------------------------------------------------------------------------------
# construction


def make_model(
    members: Sequence[Member],
    nodes_per_element: int,
    *,
    clamped_nodes: Sequence[int] = (),
    free_flying: bool = False,
    body_node: int = 0,
    gravity: Sequence[float] = (0.0, 0.0, 0.0),
    lumped: Sequence[tuple[int, float, Sequence[float], np.ndarray]] = (),
    dead_loads: np.ndarray | None = None,
    follower_loads: np.ndarray | None = None,
    stiffness_quadrature: str = "reduced",
    load_steps: int = 10,
    tolerance: float = 1e-5,
    max_iterations: int = 50,
) -> BeamModel:
    """Build a :class:`BeamModel` from plain arrays.

    Parameters
    ----------
    members
        The members; member k > 0 may have ``parent = (j, i)`` with j < k.
    nodes_per_element
        2 or 3 for all elements.
    clamped_nodes
        Global node indices whose six DOFs are fixed.
    free_flying
        Add the rigid-body DOFs of the A frame, attached at ``body_node`` (whose DOFs are then
        fixed relative to A).
    body_node
        Global index of the node attached to the A frame (free-flying models only).
    gravity
        (3,) in the G frame (m/s^2).
    lumped
        ``(node, mass kg, offset (3,) m in the material frame, inertia about the centroid
        (3, 3) kg m^2 in the material frame)`` per lumped mass; ``node`` is a global index.
    dead_loads, follower_loads
        (nn, 6) default loads: dead in A, follower in each node's material frame.
    stiffness_quadrature
        ``"reduced"`` (npe - 1 Gauss points, avoids shear locking) or ``"full"`` (npe points).
        The mass terms always use npe points.
    load_steps, tolerance, max_iterations
        Default static solver settings.
    """
    npe = int(nodes_per_element)
    if npe not in (2, 3):
        raise ValueError(f"nodes_per_element = {npe}: must be 2 or 3")
    pos: list[np.ndarray] = []
    frame_n: list[np.ndarray] = []  # node-frame C_AN
    offs: list[np.ndarray] = []
    node_member: list[int] = []
    member_nodes: list[np.ndarray] = []
    conn: list[list[int]] = []
    elem_member: list[int] = []
    lam_members: list[np.ndarray] = []
    for k, m in enumerate(members):
        pts = np.asarray(m.points, float)
        frs = np.asarray(m.frames, float)
        n = pts.shape[0]
        if n < npe or (n - 1) % (npe - 1):
            raise ValueError(f"member {m.name!r}: {n} points do not make whole {npe}-noded "
                             "elements")
        if m.parent is None:
            lam = np.eye(3)
            ids = list(range(len(pos), len(pos) + n))
            start = 0
        else:
            pm, pn = m.parent
            if not 0 <= pm < k:
                raise ValueError(f"member {m.name!r}: parent member {pm} must precede it")
            root = int(member_nodes[pm][pn])
            if np.linalg.norm(pos[root] - pts[0]) > 1e-9 * max(1.0, np.abs(pts).max()):
                raise ValueError(f"member {m.name!r}: root {pts[0]} is not at its parent node "
                                 f"{pos[root]}")
            lam = frs[0].T @ frame_n[root]  # C_BN = C_BA C_AN
            ids = [root] + list(range(len(pos), len(pos) + n - 1))
            start = 1
        lam_members.append(lam)
        for i in range(start, n):
            pos.append(pts[i])
            frame_n.append(frs[i] @ lam)
            offs.append(lam)
            node_member.append(k)
        member_nodes.append(np.array(ids, dtype=np.int64))
        for e in range((n - 1) // (npe - 1)):
            conn.append(ids[e * (npe - 1): e * (npe - 1) + npe])
            elem_member.append(k)
    nn = len(pos)
    positions = np.array(pos)
    # continuous CRVs along each member
    crv = np.zeros((nn, 3))
    done = np.zeros(nn, bool)
    for ids in member_nodes:
        prev = None
        for i in ids:
            if not done[i]:
                p = rot2crv(np.ascontiguousarray(frame_n[i]))
                crv[i] = p if prev is None else crv_nearest(p, prev)
                done[i] = True
            prev = crv[i]
    connectivity = np.array(conn, dtype=np.int64)
    ne = connectivity.shape[0]
    elem_member_a = np.array(elem_member, dtype=np.int64)
    elem_off = np.array([lam_members[k] for k in elem_member])

    # arc length of each element and member (reference)
    x5, w5 = gauss_legendre(6)
    n5, d5 = shape_functions(x5, npe)
    elen = np.empty(ne)
    for e in range(ne):
        jac = np.linalg.norm(d5 @ positions[connectivity[e]], axis=1)
        elen[e] = np.sum(w5 * jac)
    eta_start = np.empty(ne)
    for k in range(len(members)):
        es = np.nonzero(elem_member_a == k)[0]
        cum = np.concatenate([[0.0], np.cumsum(elen[es])])
        eta_start[es] = cum[:-1] / cum[-1]
        elen_member = cum[-1]
        elen[es] = elen[es] / elen_member  # as fractions of the member length

    def quad(ng: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        xg, wg = gauss_legendre(ng)
        ng_, dg = shape_functions(xg, npe)
        dn = np.empty((ne, ng, npe))
        w = np.empty((ne, ng))
        eta = np.empty((ne, ng))
        for e in range(ne):
            t = dg @ positions[connectivity[e]]
            jac = np.linalg.norm(t, axis=1)
            dn[e] = dg / jac[:, None]
            w[e] = wg * jac
            # arc-length fraction along the element, from the integral of jac
            eta[e] = eta_start[e] + elen[e] * 0.5 * (xg + 1.0)
        return ng_, dn, w, eta

    ngk = npe - 1 if stiffness_quadrature == "reduced" else npe
    if stiffness_quadrature not in ("reduced", "full"):
        raise ValueError(f"stiffness_quadrature = {stiffness_quadrature!r}: reduced or full")
    nk, dnk, wk, etak = quad(ngk)
    nm, dnm, wm, etam = quad(npe)

    def lerp(arr: np.ndarray, eta: np.ndarray) -> np.ndarray:
        a = np.asarray(arr, float)
        return a[0][None] * (1 - eta).reshape(-1, *([1] * (a.ndim - 1))) + a[1][None] * \
            eta.reshape(-1, *([1] * (a.ndim - 1)))

    def node_frame_6(lam: np.ndarray) -> np.ndarray:
        big = np.zeros((6, 6))
        big[:3, :3] = lam
        big[3:, 3:] = lam
        return big

    stiff = np.empty((ne, ngk, 6, 6))
    mass = np.empty((ne, npe))
    cg = np.empty((ne, npe, 3))
    inertia = np.empty((ne, npe, 3, 3))
    stiff_nodes = np.empty((ne, npe, 6, 6))
    xi_nodes = np.array([-1.0, 1.0]) if npe == 2 else np.array([-1.0, 0.0, 1.0])
    for e in range(ne):
        m = members[elem_member_a[e]]
        big = node_frame_6(elem_off[e])
        lam = elem_off[e]
        s_mat = lerp(m.stiffness, etak[e])
        stiff[e] = np.einsum("ji,qjk,kl->qil", big, s_mat, big)
        eta_n = eta_start[e] + elen[e] * 0.5 * (xi_nodes + 1.0)
        stiff_nodes[e] = np.einsum("ji,qjk,kl->qil", big, lerp(m.stiffness, eta_n), big)
        mass[e] = lerp(m.mass_per_length, etam[e])
        cg[e] = lerp(m.mass_offset, etam[e]) @ lam  # xi_N = lam^T xi_B
        inertia[e] = np.einsum("ji,qjk,kl->qil", lam, lerp(m.inertia, etam[e]), lam)
    stiff = 0.5 * (stiff + np.swapaxes(stiff, -1, -2))

    # reference strains
    def ref_strains(nmat: np.ndarray, dn: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        ng = nmat.shape[0]
        g0 = np.empty((ne, ng, 3))
        k0 = np.empty((ne, ng, 3))
        for e in range(ne):
            rr = positions[connectivity[e]]
            pp = crv[connectivity[e]]
            for q in range(ng):
                ps = np.ascontiguousarray(nmat[q] @ pp)
                g0[e, q] = crv2rot(ps).T @ (dn[e, q] @ rr)
                k0[e, q] = crv2tan(ps) @ (dn[e, q] @ pp)
        return g0, k0

    gamma0, kappa0 = ref_strains(nk, dnk)
    _, dxn = shape_functions(xi_nodes, npe)
    dn_nodes = np.empty((ne, npe, npe))
    for e in range(ne):
        jac = np.linalg.norm(dxn @ positions[connectivity[e]], axis=1)
        dn_nodes[e] = dxn / jac[:, None]
    g0n = np.empty((ne, npe, 3))
    k0n = np.empty((ne, npe, 3))
    for e in range(ne):
        rr = positions[connectivity[e]]
        pp = crv[connectivity[e]]
        for k in range(npe):
            ps = np.ascontiguousarray(pp[k])
            g0n[e, k] = crv2rot(ps).T @ (dn_nodes[e, k] @ rr)
            k0n[e, k] = crv2tan(ps) @ (dn_nodes[e, k] @ pp)

    # lumped masses in node frames, inertia at the node
    offsets = np.array(offs)
    ln, lmass, lcg, linert = [], [], [], []
    for node, mval, off, jcg in lumped:
        lam = offsets[node]
        xi_b = np.asarray(off, float)
        j_ref = np.asarray(jcg, float) + mval * (xi_b @ xi_b * np.eye(3) - np.outer(xi_b, xi_b))
        ln.append(int(node))
        lmass.append(float(mval))
        lcg.append(lam.T @ xi_b)
        linert.append(lam.T @ j_ref @ lam)

    # degrees of freedom
    fixed = set(int(c) for c in clamped_nodes)
    if free_flying:
        fixed.add(int(body_node))
    node_dof = np.full(nn, -1, dtype=np.int64)
    d = 0
    for i in range(nn):
        if i not in fixed:
            node_dof[i] = d
            d += 6
    kl = 5
    for e in range(ne):
        ds = [node_dof[i] for i in connectivity[e] if node_dof[i] >= 0]
        if ds:
            kl = max(kl, max(ds) - min(ds) + 5)
    dead = np.zeros((nn, 6)) if dead_loads is None else np.asarray(dead_loads, float)
    fol = np.zeros((nn, 6)) if follower_loads is None else np.asarray(follower_loads, float)
    fol_n = np.empty_like(fol)
    fol_n[:, :3] = np.einsum("nji,nj->ni", offsets, fol[:, :3])
    fol_n[:, 3:] = np.einsum("nji,nj->ni", offsets, fol[:, 3:])
    return BeamModel(
        positions=_frozen(positions), crv=_frozen(crv), node_offset=_frozen(offsets),
        connectivity=_frozen(connectivity, np.int64), element_member=_frozen(elem_member_a,
                                                                              np.int64),
        node_member=_frozen(node_member, np.int64),
        member_nodes=tuple(_frozen(m, np.int64) for m in member_nodes),
        member_names=tuple(m.name for m in members), node_dof=_frozen(node_dof, np.int64),
        n_dof=d, free_flying=bool(free_flying), body_node=int(body_node) if free_flying else -1,
        nk=_frozen(nk), dnk=_frozen(dnk), wk=_frozen(wk), stiffness=_frozen(stiff),
        gamma0=_frozen(gamma0), kappa0=_frozen(kappa0), nm=_frozen(nm), wm=_frozen(wm),
        mass=_frozen(mass), cg=_frozen(cg), inertia=_frozen(inertia),
        lumped_node=_frozen(np.array(ln, dtype=np.int64), np.int64),
        lumped_mass=_frozen(np.array(lmass, float)),
        lumped_cg=_frozen(np.array(lcg, float).reshape(-1, 3)),
        lumped_inertia=_frozen(np.array(linert, float).reshape(-1, 3, 3)),
        dn_nodes=_frozen(dn_nodes), gamma0_nodes=_frozen(g0n), kappa0_nodes=_frozen(k0n),
        stiffness_nodes=_frozen(stiff_nodes), element_offset=_frozen(elem_off),
        gravity=_frozen(np.asarray(gravity, float)),
        loads=Loads(_frozen(dead), _frozen(fol_n)),
        load_steps=int(load_steps), tolerance=float(tolerance),
        max_iterations=int(max_iterations), kl=int(kl), ku=int(kl),
        free_range=_free_range(node_dof),
    )


def _free_range(node_dof: np.ndarray) -> tuple[int, int]:
    free = np.nonzero(node_dof >= 0)[0]
    if free.size == 0:
        return (0, 0)
    if free[-1] - free[0] + 1 == free.size:
        return int(free[0]), int(free[-1]) + 1
    return (-1, -1)


def line_frames(points: np.ndarray, normal: Sequence[float], twist_rad: np.ndarray,
                twist_sign: float = 1.0) -> np.ndarray:
    """Material frames ``C_AB`` (n, 3, 3) at nodes of a line.

    ``x_B`` is the tangent (second-order finite differences of the node positions, exact for
    straight lines), ``z_B`` the part of ``normal`` orthogonal to it, both then rotated by
    ``twist_rad`` about ``twist_sign * x_B``; ``y_B = z_B x x_B``.

    Parameters
    ----------
    points
        (n, 3) node positions along the line (m), A frame.
    normal
        (3,) direction of ``z_B`` before twist; must not be parallel to the line.
    twist_rad
        (n,) twist at each node (rad), right-handed about ``twist_sign * x_B``.
    twist_sign
        +1 or -1: the sign of the twist axis (-1 for the mirror image of a starboard line, so
        that nose-up twist stays positive).
    """
    p = np.asarray(points, float)
    n = p.shape[0]
    t = np.empty_like(p)
    if n == 2:
        t[:] = p[1] - p[0]
    else:
        t[1:-1] = p[2:] - p[:-2]
        t[0] = -3 * p[0] + 4 * p[1] - p[2]
        t[-1] = 3 * p[-1] - 4 * p[-2] + p[-3]
    t /= np.linalg.norm(t, axis=1)[:, None]
    nrm = np.asarray(normal, float)
    out = np.empty((n, 3, 3))
    for i in range(n):
        z = nrm - (nrm @ t[i]) * t[i]
        if np.linalg.norm(z) < 1e-8:
            raise CaseError(f"beam.normal = {list(nrm)}: parallel to the reference line; "
                            "choose a direction across it")
        z /= np.linalg.norm(z)
        y = np.cross(z, t[i])
        c = np.column_stack([t[i], y, z])
        if twist_rad[i] != 0.0:
            c = rotation_about(twist_sign * t[i], twist_rad[i]) @ c
        out[i] = c
    return out


def _line_nodes(points: Sequence[Sequence[float]], n_nodes: int,
                stations: np.ndarray | None = None) -> np.ndarray:
    p = np.asarray(points, float)
    if p.shape[0] == n_nodes and stations is None:
        return p.copy()
    seg = np.linalg.norm(np.diff(p, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    target = np.linspace(0.0, s[-1], n_nodes) if stations is None else stations * s[-1]
    return np.column_stack([np.interp(target, s, p[:, k]) for k in range(3)])


def _stations(values: Sequence[float], eta: np.ndarray) -> np.ndarray:
    v = np.asarray(values, float)
    if v.size == 1:
        return np.full_like(eta, v[0])
    return np.interp(eta, np.linspace(0.0, 1.0, v.size), v)


def build_beam(spec: BeamSpec, gravity: float | None = None, *,
               stations: Sequence[float] | np.ndarray | None = None) -> BeamModel:
    """Build the :class:`BeamModel` of a validated ``[beam]`` section.

    Parameters
    ----------
    spec
        From :func:`aeroctrl.case.beam.parse_beam`.
    gravity
        Magnitude of g (m/s^2), acting along -z_G; None for no gravity.
    stations
        (n,) arc-length fractions in [0, 1] of the nodes of every member, increasing from 0 to
        1, ``n = elements (nodes_per_element - 1) + 1`` (mid-nodes included); default equally
        spaced.  The aeroelastic coupling puts the nodes at the spanwise stations of the
        lattice this way (one lattice section per node, which may be unequally spaced).

    Returns
    -------
    BeamModel
        Members: the line (and its mirror image, sharing the root node).  ``clamped`` clamps
        the root; ``free_flying`` attaches the root to the A frame; the spec's tip loads act on
        every member's tip.
    """
    npe = spec.nodes_per_element
    n_nodes = spec.elements * (npe - 1) + 1
    fractions = None
    if stations is not None:
        fractions = np.asarray(stations, float).ravel()
        if (fractions.size != n_nodes or abs(fractions[0]) > 1e-12
                or abs(fractions[-1] - 1.0) > 1e-12 or np.any(np.diff(fractions) <= 0.0)):
            raise ValueError(f"build_beam: stations must be {n_nodes} increasing fractions "
                             f"from 0 to 1 (one per node), got {fractions.size} values "
                             f"{np.array2string(fractions, precision=4, threshold=6)}")
        fractions = fractions.copy()
        fractions[0], fractions[-1] = 0.0, 1.0
    stiff = np.zeros((2, 6, 6))
    for k, (name, v) in enumerate([("EA", spec.EA), ("GA2", spec.GA2), ("GA3", spec.GA3),
                                   ("GJ", spec.GJ), ("EI2", spec.EI2), ("EI3", spec.EI3)]):
        del name
        stiff[:, k, k] = v
    inertia = np.zeros((2, 3, 3))
    for k, v in enumerate((spec.I1, spec.I2, spec.I3)):
        inertia[:, k, k] = v
    mpl = np.asarray(spec.mass_per_length, float)
    members = []
    for line in spec.lines:
        pts = _line_nodes(line.points, n_nodes, fractions)
        seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        eta = np.concatenate([[0.0], np.cumsum(seg)]) / np.sum(seg)
        twist = np.radians(_stations(line.twist_deg, eta))
        frames = line_frames(pts, line.normal, twist, line.twist_axis_sign)
        off = np.asarray(line.mass_offset, float)
        members.append(Member(line.name, pts, frames, stiff.copy(), mpl.copy(), off,
                              inertia.copy(), parent=(0, 0) if line.parent_root else None))
    # nodes of each member: member 0 first, then the others without their shared root
    tips = []
    base = n_nodes
    tips.append(n_nodes - 1)
    node_index: list[np.ndarray] = [np.arange(n_nodes)]
    for line in spec.lines[1:]:
        ids = np.concatenate([[0], np.arange(base, base + n_nodes - 1)]) if line.parent_root \
            else np.arange(base, base + n_nodes)
        base += n_nodes - 1 if line.parent_root else n_nodes
        node_index.append(ids)
        tips.append(int(ids[-1]))
    nn = base
    dead = np.zeros((nn, 6))
    fol = np.zeros((nn, 6))
    for t in tips:
        dead[t, :3] += spec.tip_force
        dead[t, 3:] += spec.tip_moment
        fol[t, :3] += spec.tip_follower_force
        fol[t, 3:] += spec.tip_follower_moment
    lumped = []
    for lm in spec.lumped_masses:
        ids = node_index[lm.member]
        i = int(round(lm.span_fraction * (n_nodes - 1)))
        off = np.asarray(lm.offset, float)
        jcg = np.diag(np.asarray(lm.inertia, float))
        if lm.offset_frame == "body":  # A -> the member's material frame B at the node
            off = members[lm.member].frames[i].T @ off
        owner = 0 if ids[i] == 0 else lm.member  # a shared root node has member 0's frame
        if owner != lm.member:  # this member's B at the node -> the owner's (C_AB of each)
            rot = members[owner].frames[0].T @ members[lm.member].frames[i]
            off, jcg = rot @ off, rot @ jcg @ rot.T
        lumped.append((int(ids[i]), lm.mass, tuple(off), jcg))
    clamped = (0,) if spec.boundary == "clamped" else ()
    return make_model(
        members, npe, clamped_nodes=clamped, free_flying=spec.boundary == "free_flying",
        body_node=0, gravity=(0.0, 0.0, -gravity) if gravity else (0.0, 0.0, 0.0),
        lumped=lumped, dead_loads=dead, follower_loads=fol,
        stiffness_quadrature=spec.stiffness_quadrature, load_steps=spec.load_steps,
        tolerance=spec.tolerance, max_iterations=spec.max_iterations,
    )
