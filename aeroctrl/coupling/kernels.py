"""Numba kernels of the fluid-structure interface (thesis eqs 4.2-4.3, 4.14-4.15 and their
linearisation).

Every kernel loops over lattice vertices ``p`` (``Kz``) or beam nodes once; the Python layer in
:mod:`aeroctrl.coupling.interface` only packs arguments and assembles sparse matrices from the
per-vertex 3x3 blocks returned here.  Notation (all float64):

* ``vertex_node`` (Kz,) int64: the beam node whose rigid section carries vertex ``p``, or -1 for
  a vertex fixed in the body frame A (a surface without a beam);
* ``x`` (Kz, 3): section coordinates of the vertices after the flap rotation -- in the node frame
  N of their node (m), or A-frame positions for body-fixed vertices; ``xd`` their rates (m/s);
  ``e`` = ``dx/dbeta`` = ``a x (x - h)`` for flap vertices (m/rad), zero otherwise;
* ``cab`` (nn, 3, 3): ``C_AN`` of every node; ``tan`` (nn, 3, 3): the tangential operator ``T``;
  ``om`` (nn, 3): the section angular velocity ``T psi_dot`` in N (rad/s);
* ``cga`` (3, 3): ``C_GA``; ``origin`` (3,): ``r_G`` (m); ``v``, ``w`` (3,): the A-frame
  translational and angular velocity in A components (m/s, rad/s).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .._kernel_cache import activate as _keyed_kernel_cache
from ..beam.quaternions import quat2rot
from ..beam.rotations import coefficients, crv2rot, crv2tan, dxtv, dxv, hess, xmat_into
from ..beam.rotations import cross as _cross
from ..beam.rotations import skew as _skew

_keyed_kernel_cache()  # Numba imported: its keyed cache locator installed (even past import hooks)


@njit(cache=True)
def _mv(c, x):
    """``c x`` for a 3x3 matrix (explicit loops: no BLAS call for tiny products)."""
    out = np.empty(3)
    for i in range(3):
        out[i] = c[i, 0] * x[0] + c[i, 1] * x[1] + c[i, 2] * x[2]
    return out


@njit(cache=True, inline="always")
def _mv_s(c, a0, a1, a2):
    """``c a`` for a 3x3 matrix and a 3-vector given as scalars, as a tuple (no array)."""
    return (c[0, 0] * a0 + c[0, 1] * a1 + c[0, 2] * a2,
            c[1, 0] * a0 + c[1, 1] * a1 + c[1, 2] * a2,
            c[2, 0] * a0 + c[2, 1] * a1 + c[2, 2] * a2)


@njit(cache=True, inline="always")
def _cross_s(a0, a1, a2, b0, b1, b2):
    """``a x b`` of two 3-vectors given as scalars, as a tuple (the arithmetic of
    :func:`aeroctrl.beam.linalg3.cross`)."""
    return (a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0)


@njit(cache=True, inline="always")
def _add_wrench(row, f0, f1, f2, m0, m1, m2):
    """``row += [f; m]`` for a ``(6,)`` force-moment row."""
    row[0] += f0
    row[1] += f1
    row[2] += f2
    row[3] += m0
    row[4] += m1
    row[5] += m2


@njit(cache=True)
def section_coordinates(xi, flap, hinge_point, hinge_axis, beta, beta_dot):
    """Section coordinates after flap rotations.

    Parameters
    ----------
    xi
        (Kz, 3) undeflected section coordinates (m).
    flap
        (Kz,) int64 control surface of each vertex, -1 for none.
    hinge_point, hinge_axis
        (Kz, 3) hinge point (m) and unit axis in the same frame as ``xi``.
    beta, beta_dot
        (nf,) deflections (rad, trailing edge down) and rates (rad/s).

    Returns
    -------
    x, xd, e
        (Kz, 3) rotated coordinates (m), their rates (m/s) and ``dx/dbeta`` (m/rad).
    """
    kz = xi.shape[0]
    x = xi.copy()
    xd = np.zeros((kz, 3))
    e = np.zeros((kz, 3))
    for p in range(kz):  # scalar temporaries, the arithmetic of the vector form
        f = flap[p]
        if f < 0:
            continue
        a0, a1, a2 = hinge_axis[p, 0], hinge_axis[p, 1], hinge_axis[p, 2]
        h0, h1, h2 = hinge_point[p, 0], hinge_point[p, 1], hinge_point[p, 2]
        r0, r1, r2 = xi[p, 0] - h0, xi[p, 1] - h1, xi[p, 2] - h2
        c = np.cos(beta[f])
        s = np.sin(beta[f])
        q0, q1, q2 = _cross_s(a0, a1, a2, r0, r1, r2)
        adr = a0 * r0 + a1 * r1 + a2 * r2
        x[p, 0] = h0 + r0 * c + q0 * s + a0 * adr * (1.0 - c)
        x[p, 1] = h1 + r1 * c + q1 * s + a1 * adr * (1.0 - c)
        x[p, 2] = h2 + r2 * c + q2 * s + a2 * adr * (1.0 - c)
        e0, e1, e2 = _cross_s(a0, a1, a2, x[p, 0] - h0, x[p, 1] - h1, x[p, 2] - h2)
        e[p, 0], e[p, 1], e[p, 2] = e0, e1, e2
        xd[p, 0] = beta_dot[f] * e0
        xd[p, 1] = beta_dot[f] * e1
        xd[p, 2] = beta_dot[f] * e2
    return x, xd, e


@njit(cache=True)
def node_frames(crv, crv_rate):
    """``C_AN`` (nn, 3, 3), ``T`` (nn, 3, 3) and ``omega_N = T psi_dot`` (nn, 3) of all nodes.

    Parameters
    ----------
    crv : (nn, 3) float64, rad
        Node-frame CRVs.
    crv_rate : (nn, 3) float64, rad/s
        Their rates.
    """
    nn = crv.shape[0]
    cab = np.empty((nn, 3, 3))
    tan = np.empty((nn, 3, 3))
    om = np.empty((nn, 3))
    for n in range(nn):  # crv2rot, crv2tan (xmat) and _mv written in place: no temporaries
        psi = crv[n]
        a, _, _, b, _, _ = coefficients(psi, 0)
        xmat_into(cab[n], psi, a, b)
        a, _, _, b, _, _ = coefficients(psi, 1)
        t = tan[n]
        xmat_into(t, psi, a, b)
        w = crv_rate[n]
        for i in range(3):
            om[n, i] = t[i, 0] * w[0] + t[i, 1] * w[1] + t[i, 2] * w[2]
    return cab, tan, om


@njit(cache=True)
def lattice_kinematics(vertex_node, x, xd, pos, vel, cab, om, cga, origin, v, w):
    """Vertices and vertex velocities in G (eqs 4.2-4.3), each (Kz, 3) (m, m/s).

    ``zeta = r_G + C_GA P``, ``P = R_j + C_AN x`` and
    ``zeta_dot = C_GA (v + w x P + R_dot_j + C_AN (omega_N x x + x_dot))``.

    Parameters
    ----------
    vertex_node : (Kz,) int64
        Node carrying each vertex, -1 for body-fixed vertices.
    x, xd : (Kz, 3) float64, m and m/s
        Section coordinates after the flap rotation and their rates (module docstring).
    pos, vel : (nn, 3) float64, m and m/s
        Nodal positions ``R`` and velocities in A.
    cab : (nn, 3, 3) float64
        ``C_AN`` of every node.
    om : (nn, 3) float64, rad/s
        Section angular velocities ``T psi_dot`` in N.
    cga : (3, 3) float64
        ``C_GA``.
    origin : (3,) float64, m
        ``r_G`` of the A origin.
    v, w : (3,) float64, m/s and rad/s
        A-frame velocity and angular velocity in A components.
    """
    kz = x.shape[0]
    zeta = np.empty((kz, 3))
    zdot = np.empty((kz, 3))
    # scalar temporaries (no per-vertex arrays); the arithmetic of the vector form
    for p in range(kz):
        j = vertex_node[p]
        x0, x1, x2 = x[p, 0], x[p, 1], x[p, 2]
        if j >= 0:
            w0, w1, w2 = _cross_s(om[j, 0], om[j, 1], om[j, 2], x0, x1, x2)
            w0 += xd[p, 0]
            w1 += xd[p, 1]
            w2 += xd[p, 2]
            c0, c1, c2 = _mv_s(cab[j], x0, x1, x2)
            d0, d1, d2 = _mv_s(cab[j], w0, w1, w2)
            p0, p1, p2 = pos[j, 0] + c0, pos[j, 1] + c1, pos[j, 2] + c2
            u0, u1, u2 = vel[j, 0] + d0, vel[j, 1] + d1, vel[j, 2] + d2
        else:
            p0, p1, p2 = x0, x1, x2
            u0, u1, u2 = xd[p, 0], xd[p, 1], xd[p, 2]
        e0, e1, e2 = _cross_s(w[0], w[1], w[2], p0, p1, p2)
        u0 += v[0] + e0
        u1 += v[1] + e1
        u2 += v[2] + e2
        g0, g1, g2 = _mv_s(cga, p0, p1, p2)
        h0, h1, h2 = _mv_s(cga, u0, u1, u2)
        zeta[p, 0] = origin[0] + g0
        zeta[p, 1] = origin[1] + g1
        zeta[p, 2] = origin[2] + g2
        zdot[p, 0] = h0
        zdot[p, 1] = h1
        zdot[p, 2] = h2
    return zeta, zdot


@njit(cache=True)
def nodal_loads(vertex_node, x, cab, cag, forces, n_nodes, body_node, body_position):
    """Nodal loads of vertex forces (eqs 4.14-4.15).

    Parameters
    ----------
    vertex_node : (Kz,) int64
        Node carrying each vertex, -1 for body-fixed vertices.
    x : (Kz, 3) float64, m
        Section coordinates (A-frame positions for body-fixed vertices).
    cab : (nn, 3, 3) float64
        ``C_AN`` of every node.
    cag : (3, 3) float64
        ``C_AG``.
    forces : (Kz, 3) float64, N
        Vertex forces in G.
    n_nodes : int
        ``nn``.
    body_node : int
        Node attached to the A frame (free-flying), or -1.
    body_position : (3,) float64, m
        Position of ``body_node`` in A (the moment reference of the dead loads).

    Returns
    -------
    follower
        (nn, 6) ``[F_N, M_N]`` in each node's frame N: ``F_N = C_NA C_AG sum f``,
        ``M_N = sum x x (C_NA C_AG f)`` (N, N m).
    dead
        (nn, 6) ``[F_A, M_A]`` (A frame, moment about the node) of the body-fixed vertices,
        on ``body_node`` (a free-flying model), else zero (the support takes them).
    """
    follower = np.zeros((n_nodes, 6))
    dead = np.zeros((n_nodes, 6))
    for p in range(x.shape[0]):  # scalar temporaries, the arithmetic of the vector form
        a0, a1, a2 = _mv_s(cag, forces[p, 0], forces[p, 1], forces[p, 2])
        j = vertex_node[p]
        if j >= 0:
            c = cab[j]
            f0 = c[0, 0] * a0 + c[1, 0] * a1 + c[2, 0] * a2
            f1 = c[0, 1] * a0 + c[1, 1] * a1 + c[2, 1] * a2
            f2 = c[0, 2] * a0 + c[1, 2] * a1 + c[2, 2] * a2
            m0, m1, m2 = _cross_s(x[p, 0], x[p, 1], x[p, 2], f0, f1, f2)
            _add_wrench(follower[j], f0, f1, f2, m0, m1, m2)
        elif body_node >= 0:
            m0, m1, m2 = _cross_s(x[p, 0] - body_position[0], x[p, 1] - body_position[1],
                                  x[p, 2] - body_position[2], a0, a1, a2)
            _add_wrench(dead[body_node], a0, a1, a2, m0, m1, m2)
    return follower, dead


@njit(cache=True)
def lattice_motion(vertex_node, xi, flap, hinge_point, hinge_axis, beta, beta_dot, crv,
                   crv_rate, pos, vel, quaternion, origin, frame_velocity):
    """Vertices and vertex velocities in G (eqs 4.2-4.3) from the beam state and flaps in one
    call: :func:`section_coordinates`, :func:`node_frames`, ``C_GA`` and
    :func:`lattice_kinematics` -- the same kernels on the same arguments, so the results are
    theirs bit for bit -- also returning the section coordinates and node frames for
    :func:`frame_nodal_loads` of the same state and flaps.

    Parameters
    ----------
    vertex_node : (Kz,) int64
        Node carrying each vertex, -1 for body-fixed vertices.
    xi, hinge_point, hinge_axis : (Kz, 3) float64, m
        Undeflected section coordinates, hinge points and unit hinge axes
        (:func:`section_coordinates`).
    flap : (Kz,) int64
        Control surface of each vertex, -1 for none.
    beta, beta_dot : (nf,) float64, rad and rad/s
        Flap deflections and rates.
    crv, crv_rate : (nn, 3) float64, rad and rad/s
        Node-frame CRVs and their rates.
    pos, vel : (nn, 3) float64, m and m/s
        Nodal positions and velocities in A.
    quaternion : (4,) float64
        Attitude of A in G (``C_GA``).
    origin : (3,) float64, m
        ``r_G`` of the A origin.
    frame_velocity : (6,) float64, m/s and rad/s
        ``[v; omega]`` of the A frame in A components.

    Returns
    -------
    zeta, zeta_dot : (Kz, 3) float64, m and m/s
        Vertices and their velocities in G.
    x : (Kz, 3) float64, m
        Section coordinates after the flap rotation.
    cab : (nn, 3, 3) float64
        ``C_AN`` of every node.
    """
    x, xd, _ = section_coordinates(xi, flap, hinge_point, hinge_axis, beta, beta_dot)
    cab, _, om = node_frames(crv, crv_rate)
    cga = quat2rot(quaternion)
    zeta, zdot = lattice_kinematics(vertex_node, x, xd, pos, vel, cab, om, cga, origin,
                                    frame_velocity[:3], frame_velocity[3:])
    return zeta, zdot, x, cab


@njit(cache=True)
def frame_nodal_loads(vertex_node, x, cab, quaternion, forces, n_nodes, body_node,
                      body_position):
    """:func:`nodal_loads` with ``C_AG`` formed from the attitude quaternion (the transpose of
    ``quat2rot``, copied contiguous: the matrix the interface passed), bit for bit.

    Parameters
    ----------
    vertex_node, x, cab, forces, n_nodes, body_node, body_position
        As :func:`nodal_loads` (``x`` and ``cab`` from :func:`lattice_motion`).
    quaternion : (4,) float64
        Attitude of A in G.

    Returns
    -------
    follower, dead : (nn, 6) float64, N and N m
        As :func:`nodal_loads`.
    """
    cag = np.ascontiguousarray(quat2rot(quaternion).T)
    return nodal_loads(vertex_node, x, cab, cag, forces, n_nodes, body_node, body_position)


@njit(cache=True)
def generalised_forces(vertex_node, node_dof, n_total, free_flying, x, pos, cab, tan, cag,
                       forces):
    """Generalised forces ``Q`` (n_total,) of vertex forces: ``dW = Q . d[eta; quasi-coords]``.

    Structural rows ``[C_AG sum f; T^T sum x x (C_NA C_AG f)]`` per free node; for a
    free-flying model the last six rows are the resultant force and moment about the A origin
    in A (conjugate to ``[v; omega]``).

    Parameters
    ----------
    vertex_node : (Kz,) int64
        Node carrying each vertex, -1 for body-fixed vertices.
    node_dof : (nn,) int64
        First DOF of each node, -1 if constrained.
    n_total : int
        Number of DOFs, rigid-body ones included.
    free_flying : bool
        Whether the last six DOFs are ``[v; omega]``.
    x : (Kz, 3) float64, m
        Section coordinates (A-frame positions for body-fixed vertices).
    pos : (nn, 3) float64, m
        Nodal positions in A.
    cab, tan : (nn, 3, 3) float64
        ``C_AN`` and ``T`` of every node.
    cag : (3, 3) float64
        ``C_AG``.
    forces : (Kz, 3) float64, N
        Vertex forces in G.
    """
    q = np.zeros(n_total)
    nd = n_total - 6 if free_flying else n_total
    for p in range(x.shape[0]):
        fa = cag @ forces[p]
        j = vertex_node[p]
        if j >= 0:
            c = cab[j]
            big_p = pos[j] + c @ x[p]
            d = node_dof[j]
            if d >= 0:
                mq = tan[j].T @ _cross(x[p], c.T @ fa)
                for i in range(3):
                    q[d + i] += fa[i]
                    q[d + 3 + i] += mq[i]
        else:
            big_p = x[p].copy()
        if free_flying:
            mo = _cross(big_p, fa)
            for i in range(3):
                q[nd + i] += fa[i]
                q[nd + 3 + i] += mo[i]
    return q


@njit(cache=True)
def kinematic_blocks(vertex_node, x, xd, e, flap, hinge_axis, beta_dot, pos, vel, crv,
                     crv_rate, cab, tan, om, cga, v, w):
    """Per-vertex Jacobian blocks of the lattice map (linearisation of eqs 4.2-4.3).

    Returns
    -------
    z_r, z_psi, z_th
        (Kz, 3, 3): ``d zeta / d R_j``, ``d zeta / d psi_j``, ``d zeta / d Theta``.
    z_b
        (Kz, 3): ``d zeta / d beta_f`` of the vertex's flap.
    v_r, v_psi, v_th
        (Kz, 3, 3): ``d zeta_dot / d R_j``, ``/ d psi_j``, ``/ d Theta``.
    v_b
        (Kz, 3): ``d zeta_dot / d beta_f``.
    v_w
        (Kz, 3, 3): ``d zeta_dot / d omega`` (``d zeta_dot / d v = C_GA``).

    ``Theta`` is a small rotation of A in A components (``C_GA -> C_GA (I + skew Theta)``);
    the rate Jacobians ``d zeta_dot / d(R_dot, psi_dot, beta_dot)`` equal the displacement
    ones.

    Parameters
    ----------
    vertex_node : (Kz,) int64
        Node carrying each vertex, -1 for body-fixed vertices.
    x, xd, e : (Kz, 3) float64, m, m/s and m/rad
        Section coordinates, their rates and ``dx/dbeta`` (:func:`section_coordinates`).
    flap : (Kz,) int64
        Control surface of each vertex, -1 for none.
    hinge_axis : (Kz, 3) float64
        Unit hinge axis of each vertex's flap, frame of ``x``.
    beta_dot : (nf,) float64, rad/s
        Flap rates.
    pos, vel : (nn, 3) float64, m and m/s
        Nodal positions and velocities in A.
    crv, crv_rate : (nn, 3) float64, rad and rad/s
        Node-frame CRVs and their rates.
    cab, tan : (nn, 3, 3) float64
        ``C_AN`` and ``T`` of every node.
    om : (nn, 3) float64, rad/s
        ``T psi_dot`` in N.
    cga : (3, 3) float64
        ``C_GA``.
    v, w : (3,) float64, m/s and rad/s
        A-frame velocity and angular velocity in A components.
    """
    kz = x.shape[0]
    z_r = np.zeros((kz, 3, 3))
    z_psi = np.zeros((kz, 3, 3))
    z_th = np.zeros((kz, 3, 3))
    z_b = np.zeros((kz, 3))
    v_r = np.zeros((kz, 3, 3))
    v_psi = np.zeros((kz, 3, 3))
    v_th = np.zeros((kz, 3, 3))
    v_b = np.zeros((kz, 3))
    v_w = np.zeros((kz, 3, 3))
    sw = _skew(w)
    for p in range(kz):
        j = vertex_node[p]
        f = flap[p]
        bd = beta_dot[f] if f >= 0 else 0.0
        axe = _cross(hinge_axis[p], e[p]) if f >= 0 else np.zeros(3)
        if j >= 0:
            c = cab[j]
            sx = _skew(x[p])
            wn = _cross(om[j], x[p]) + xd[p]
            big_p = pos[j] + c @ x[p]
            u = v + _cross(w, big_p) + vel[j] + c @ wn
            dpsi = -(c @ sx @ tan[j])
            a1 = dxv(crv[j].copy(), crv_rate[j].copy(), 1)
            z_r[p] = cga
            z_psi[p] = cga @ dpsi
            ce = c @ e[p]
            z_b[p] = cga @ ce
            v_r[p] = cga @ sw
            v_psi[p] = cga @ (sw @ dpsi - c @ _skew(wn) @ tan[j] - c @ sx @ a1)
            v_b[p] = cga @ (sw @ ce + c @ (_cross(om[j], e[p]) + bd * axe))
        else:
            big_p = x[p].copy()
            u = v + _cross(w, big_p) + xd[p]
            z_b[p] = cga @ e[p]
            v_b[p] = cga @ (sw @ e[p] + bd * axe)
        sp_ = _skew(big_p)
        z_th[p] = -(cga @ sp_)
        v_th[p] = -(cga @ _skew(u))
        v_w[p] = -(cga @ sp_)
    return z_r, z_psi, z_th, z_b, v_r, v_psi, v_th, v_b, v_w


@njit(cache=True)
def force_blocks(vertex_node, x, e, pos, crv, cab, tan, cag, forces):
    """Per-vertex blocks of the force maps' dependence on the configuration at fixed forces.

    With ``f_A = C_AG f``: the generalised moment ``Q_psi = D^T f_A`` (``D = d(C_AN x)/d psi``),
    the resultant moment ``Q_omega = P x f_A`` and the nodal follower loads
    ``F_N = C_NA f_A``, ``M_N = x x F_N``.

    Returns
    -------
    qpsi_psi, qpsi_th
        (Kz, 3, 3): ``d Q_psi / d psi_j`` (the Hessian of ``f_A . C_AN x``), ``/ d Theta``.
    qpsi_b
        (Kz, 3): ``d Q_psi / d beta_f``.
    qr_th
        (Kz, 3, 3): ``d Q_R / d Theta`` (= ``d Q_v / d Theta``) = ``skew(f_A)``.
    qw_r, qw_psi, qw_th
        (Kz, 3, 3): ``d Q_omega / d R_j``, ``/ d psi_j``, ``/ d Theta``.
    qw_b
        (Kz, 3): ``d Q_omega / d beta_f``.
    fn_f, mn_f
        (Kz, 3, 3): ``d F_N / d f``, ``d M_N / d f`` (f in G).
    fn_psi, mn_psi, fn_th, mn_th
        (Kz, 3, 3): their derivatives with respect to ``psi_j`` and ``Theta``.
    mn_b
        (Kz, 3): ``d M_N / d beta_f``.

    Parameters
    ----------
    vertex_node : (Kz,) int64
        Node carrying each vertex, -1 for body-fixed vertices.
    x, e : (Kz, 3) float64, m and m/rad
        Section coordinates and ``dx/dbeta``.
    pos : (nn, 3) float64, m
        Nodal positions in A.
    crv : (nn, 3) float64, rad
        Node-frame CRVs.
    cab, tan : (nn, 3, 3) float64
        ``C_AN`` and ``T`` of every node.
    cag : (3, 3) float64
        ``C_AG``.
    forces : (Kz, 3) float64, N
        Reference vertex forces in G.
    """
    kz = x.shape[0]
    qpsi_psi = np.zeros((kz, 3, 3))
    qpsi_th = np.zeros((kz, 3, 3))
    qpsi_b = np.zeros((kz, 3))
    qr_th = np.zeros((kz, 3, 3))
    qw_r = np.zeros((kz, 3, 3))
    qw_psi = np.zeros((kz, 3, 3))
    qw_th = np.zeros((kz, 3, 3))
    qw_b = np.zeros((kz, 3))
    fn_f = np.zeros((kz, 3, 3))
    mn_f = np.zeros((kz, 3, 3))
    fn_psi = np.zeros((kz, 3, 3))
    mn_psi = np.zeros((kz, 3, 3))
    fn_th = np.zeros((kz, 3, 3))
    mn_th = np.zeros((kz, 3, 3))
    mn_b = np.zeros((kz, 3))
    for p in range(kz):
        fa = cag @ forces[p]
        sf = _skew(fa)
        qr_th[p] = sf
        j = vertex_node[p]
        if j >= 0:
            c = cab[j]
            psi = crv[j].copy()
            xp = x[p].copy()
            sx = _skew(xp)
            dpsi = -(c @ sx @ tan[j])
            big_p = pos[j] + c @ xp
            qpsi_psi[p] = hess(psi, fa, xp, 0)
            qpsi_th[p] = dpsi.T @ sf
            fnp = c.T @ fa
            qpsi_b[p] = tan[j].T @ _cross(e[p], fnp)
            qw_r[p] = -sf
            qw_psi[p] = -(sf @ dpsi)
            qw_b[p] = _cross(c @ e[p], fa)
            fn_f[p] = c.T @ cag
            mn_f[p] = sx @ c.T @ cag
            dct = dxtv(psi, fa, 0)
            fn_psi[p] = dct
            mn_psi[p] = sx @ dct
            fn_th[p] = c.T @ sf
            mn_th[p] = sx @ c.T @ sf
            mn_b[p] = -(_skew(fnp) @ e[p])
        else:
            big_p = x[p].copy()
            qw_b[p] = _cross(e[p], fa)
        qw_th[p] = _skew(big_p) @ sf
    return (qpsi_psi, qpsi_th, qpsi_b, qr_th, qw_r, qw_psi, qw_th, qw_b, fn_f, mn_f, fn_psi,
            mn_psi, fn_th, mn_th, mn_b)


@njit(cache=True)
def root_strains(conn, pos, crv, dn, gamma0, kappa0, k):
    """Strains ``[gamma; kappa]`` (6,) at node ``k`` of one element (node frame; -, 1/m).

    Parameters
    ----------
    conn : (npe,) int64
        The element's nodes.
    pos, crv : (nn, 3) float64, m and rad
        Nodal positions and CRVs.
    dn : (npe, npe) float64, 1/m
        Shape-function derivatives d/ds at the element nodes.
    gamma0, kappa0 : (npe, 3) float64
        Reference strains (eq 3.9) at the element nodes.
    k : int
        Local index of the node in the element.
    """
    npe = conn.shape[0]
    rp = np.zeros(3)
    psp = np.zeros(3)
    for a in range(npe):
        for i in range(3):
            rp[i] += dn[k, a] * pos[conn[a], i]
            psp[i] += dn[k, a] * crv[conn[a], i]
    psi = crv[conn[k]].copy()
    g = crv2rot(psi).T @ rp
    h = crv2tan(psi) @ psp
    out = np.empty(6)
    for i in range(3):
        out[i] = g[i] - gamma0[k, i]
        out[3 + i] = h[i] - kappa0[k, i]
    return out


@njit(cache=True, error_model="numpy")  # a degenerate chord: NaN as numpy, no exception
def incidence_axes(g, rel):
    """The chord-averaged relative flow and the chord and normal directions of every spanwise
    station of one surface (the local incidence's geometry, thesis lattice conventions).

    The operations of the numpy expressions ``rel.mean(axis=0)``, ``chord / |chord|`` with
    ``chord = g[-1] - g[0]``, ``span = np.gradient(g[0], axis=0)`` and ``up = c x span``,
    ``up / |up|``, in numpy's order (sequential sums), so bit-identical to them.

    Parameters
    ----------
    g : (m + 1, n + 1, 3) float64, m
        The surface's vertices, chordwise rows leading edge first; ``n >= 1``.
    rel : (m + 1, n + 1, 3) float64, m/s
        Atmosphere minus vertex velocity at them.

    Returns
    -------
    v, c_hat, up : (n + 1, 3) float64
        Mean relative flow (m/s), unit chord (leading to trailing edge) and unit normal.
    """
    mr, ns = g.shape[0], g.shape[1]
    v = np.empty((ns, 3))
    c_hat = np.empty((ns, 3))
    up = np.empty((ns, 3))
    for j in range(ns):
        for d in range(3):
            acc = rel[0, j, d]
            for i in range(1, mr):
                acc += rel[i, j, d]
            v[j, d] = acc / mr
        c0 = g[mr - 1, j, 0] - g[0, j, 0]
        c1 = g[mr - 1, j, 1] - g[0, j, 1]
        c2 = g[mr - 1, j, 2] - g[0, j, 2]
        nc = np.sqrt(c0 * c0 + c1 * c1 + c2 * c2)
        c0, c1, c2 = c0 / nc, c1 / nc, c2 / nc
        if j == 0:
            s0, s1, s2 = g[0, 1, 0] - g[0, 0, 0], g[0, 1, 1] - g[0, 0, 1], g[0, 1, 2] - g[0, 0, 2]
        elif j == ns - 1:
            s0 = g[0, j, 0] - g[0, j - 1, 0]
            s1 = g[0, j, 1] - g[0, j - 1, 1]
            s2 = g[0, j, 2] - g[0, j - 1, 2]
        else:
            s0 = (g[0, j + 1, 0] - g[0, j - 1, 0]) / 2.0
            s1 = (g[0, j + 1, 1] - g[0, j - 1, 1]) / 2.0
            s2 = (g[0, j + 1, 2] - g[0, j - 1, 2]) / 2.0
        u0 = c1 * s2 - c2 * s1
        u1 = c2 * s0 - c0 * s2
        u2 = c0 * s1 - c1 * s0
        nu = np.sqrt(u0 * u0 + u1 * u1 + u2 * u2)
        c_hat[j, 0], c_hat[j, 1], c_hat[j, 2] = c0, c1, c2
        up[j, 0], up[j, 1], up[j, 2] = u0 / nu, u1 / nu, u2 / nu
    return v, c_hat, up


def _frozen(a: np.ndarray) -> np.ndarray:
    out = np.array(a)
    out.flags.writeable = False
    return out


def warm_up() -> None:
    """Compile (or load from the cache) every kernel of this module, on a one-vertex problem.

    The arguments have the types the interface and the plant pass -- read-only arrays where
    they pass the frozen model, interface and beam-state arrays, writable ones for what they
    compute -- so that these are the specialisations the library then loads (a test compares
    them with the interface's own calls). The whole package: :mod:`aeroctrl.workflows.warmup`.
    """
    i1 = _frozen(np.zeros(1, dtype=np.int64))
    ro13 = _frozen(np.zeros((1, 3)))
    ro3 = _frozen(np.zeros(3))
    z13 = np.zeros((1, 3))
    eye = np.eye(3)
    x, xd, e = section_coordinates(ro13, i1, ro13, ro13, np.zeros(1), np.zeros(1))
    cab, tan, om = node_frames(ro13, ro13)
    lattice_kinematics(i1, x, xd, ro13, ro13, cab, om, eye, ro3, ro3, ro3)
    quat = _frozen(np.array([1.0, 0.0, 0.0, 0.0]))
    _, _, xm, cabm = lattice_motion(i1, ro13, i1, ro13, ro13, np.zeros(1), np.zeros(1), ro13,
                                    ro13, ro13, ro13, quat, ro3, _frozen(np.zeros(6)))
    for body_position in (np.zeros(3), ro3):  # clamped; free-flying (the body node's row)
        nodal_loads(i1, x, cab, eye, z13, 1, -1, body_position)
        frame_nodal_loads(i1, xm, cabm, quat, z13, 1, -1, body_position)
    generalised_forces(i1, i1, 6, False, x, ro13, cab, tan, eye, z13)
    kinematic_blocks(i1, x, xd, e, i1, ro13, np.zeros(1), ro13, ro13, ro13, ro13, cab, tan, om,
                     eye, ro3, ro3)
    force_blocks(i1, x, e, ro13, ro13, cab, tan, eye, z13)
    root_strains(i1, ro13, ro13, _frozen(np.zeros((1, 1))), ro13, ro13, 0)
    qr_filter_keep(np.eye(2), np.ones(2), 1e-4)  # (IQN-ILS: fresh arrays from numpy)
    square = np.array([[[0.0, 0.0, 0.0], [0.0, 1.0, 0.0]], [[1.0, 0.0, 0.0], [1.0, 1.0, 0.0]]])
    incidence_axes(square, np.zeros((2, 2, 3)))


@njit(cache=True)
def weighted_difference_norm(w, a, b):
    """``max |w (a - b)|`` (0 for empty arrays, NaN when an entry is NaN), one pass: numpy's
    ``np.abs(w * (a - b)).max(initial=0.0)`` bit for bit (the same products; the maximum is
    exact).

    Parameters
    ----------
    w, a, b
        ``(n,)`` float64 weights and the two vectors (units of ``w a``).

    Returns
    -------
    float
        The weighted infinity norm of the difference.
    """
    m = 0.0
    for i in range(a.shape[0]):
        v = abs(w[i] * (a[i] - b[i]))
        if v > m:
            m = v
        elif v != v:
            return np.nan
    return m


@njit(cache=True)
def qr_filter_keep(r, norms, eps):
    """The columns the IQN-ILS QR filter keeps: indices ``i`` with ``|R_ii| > eps norms_i``,
    ``norms_i > 0`` and ``R_ii`` finite -- numpy's
    ``np.nonzero((d > eps * norms) & (norms > 0) & np.isfinite(d))[0]`` with
    ``d = |diag(R)|``, bit for bit (comparisons of the same products).

    Parameters
    ----------
    r : (k, m) float64
        The triangular factor (its first ``len(norms)`` diagonal entries are read).
    norms : (p,) float64
        The columns' 2-norms (units of ``r``), ``p <= min(k, m)``.
    eps : float
        The filter's relative threshold (-).

    Returns
    -------
    numpy.ndarray
        ``(kept,)`` int64 column indices, ascending.
    """
    p = norms.shape[0]
    keep = np.empty(p, dtype=np.int64)
    n = 0
    for i in range(p):
        d = abs(r[i, i])
        if d > eps * norms[i] and norms[i] > 0.0 and np.isfinite(d):
            keep[n] = i
            n += 1
    return keep[:n].copy()

