"""The linearised fluid-structure interface (:class:`LinearInterface`), assembled
from the per-vertex Jacobian blocks of :mod:`aeroctrl.coupling.kernels`.

All matrices are assembled with vectorised index arithmetic (no Python loop over vertices).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import scipy.sparse as sp

from ...beam.model import BeamState
from ...beam.rotations import quat2rot
from .. import kernels as K

if TYPE_CHECKING:  # pragma: no cover
    from ..interface import Interface


def _c(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float64)


def _blocks(rows: np.ndarray, cols: np.ndarray, blocks: np.ndarray,
            shape: tuple[int, int]) -> sp.csr_matrix:
    """Sparse matrix with the 3x3 ``blocks`` (B, 3, 3) at scalar offsets ``(rows, cols)``."""
    i, j = np.meshgrid(np.arange(3), np.arange(3), indexing="ij")
    r = (rows[:, None, None] + i[None]).ravel()
    c = (cols[:, None, None] + j[None]).ravel()
    return sp.csr_matrix((blocks.ravel(), (r, c)), shape=shape)


def _dense_cols(rows: np.ndarray, cols: np.ndarray, vectors: np.ndarray,
                shape: tuple[int, int]) -> np.ndarray:
    """Dense matrix with 3-vectors ``vectors`` (B, 3) added at rows ``rows..rows+2``, column
    ``cols`` (repeated positions accumulate)."""
    out = np.zeros(shape)
    r = (rows[:, None] + np.arange(3)[None]).ravel()
    np.add.at(out, (r, np.repeat(cols, 3)), vectors.ravel())
    return out


def _add_dense(out: np.ndarray, rows: np.ndarray, cols: np.ndarray, blocks: np.ndarray) -> None:
    """``out[r:r+3, c:c+3] += block`` for every block (B, 3, 3) (repeats accumulate)."""
    i, j = np.meshgrid(np.arange(3), np.arange(3), indexing="ij")
    np.add.at(out, ((rows[:, None, None] + i[None]), (cols[:, None, None] + j[None])), blocks)


def _stack_rows(blocks: np.ndarray, n_rows: int) -> np.ndarray:
    """(Kz, 3, m) blocks stacked to a (3Kz, m) matrix."""
    return blocks.reshape(n_rows, -1)


def linearise_interface(iface: Interface, state: BeamState, forces: np.ndarray | None,
                        flaps: Sequence[float] | np.ndarray | None,
                        flap_rates: Sequence[float] | np.ndarray | None) -> LinearInterface:
    """The linearised interface; see :meth:`aeroctrl.coupling.interface.Interface.linearise`.

    Parameters
    ----------
    iface
        The interface.
    state
        Reference beam configuration and motion.
    forces
        (Kz, 3) reference vertex forces (N, G frame), or ``None`` for zero.
    flaps, flap_rates
        (nf,) reference deflections (rad, trailing edge down) and rates (rad/s), or ``None``.
    """

    m = iface.model
    kz = iface.n_vertices
    nf = iface.n_flaps
    nn = m.n_nodes
    nd, nt = m.n_dof, m.n_total
    b, bd = iface._flaps(flaps, flap_rates)
    x, xd, e = iface.section_coordinates(b, bd)
    crv, crv_rate = _c(state.crv), _c(state.crv_rates)
    cab, tan, om = K.node_frames(crv, crv_rate)
    cga = _c(quat2rot(_c(state.quaternion)))
    beta = np.asarray(state.beta, float)
    pos = _c(state.positions)
    f = np.zeros((kz, 3)) if forces is None else _c(np.asarray(forces, float).reshape(kz, 3))
    (z_r, z_psi, z_th, z_b, v_r, v_psi, v_th, v_b, v_w) = K.kinematic_blocks(
        iface.vertex_node, x, xd, e, iface.flap, _c(iface.hinge_axis), bd, pos,
        _c(state.velocities), crv, crv_rate, cab, tan, om, cga, _c(beta[:3]), _c(beta[3:]))
    (qpsi_psi, qpsi_th, qpsi_b, qr_th, qw_r, qw_psi, qw_th, qw_b, fn_f, mn_f, fn_psi, mn_psi,
     fn_th, mn_th, mn_b) = K.force_blocks(iface.vertex_node, x, e, pos, crv, cab, tan,
                                          _c(cga.T), f)

    node = iface.vertex_node
    attached = np.nonzero(node >= 0)[0]
    dof = np.where(node >= 0, m.node_dof[np.maximum(node, 0)], -1)
    free = np.nonzero(dof >= 0)[0]
    rows = 3 * free
    d = dof[free]
    shape_eta = (3 * kz, nd)
    zeta_eta = _blocks(np.concatenate([rows, rows]), np.concatenate([d, d + 3]),
                       np.concatenate([z_r[free], z_psi[free]]), shape_eta)
    zetadot_eta = _blocks(np.concatenate([rows, rows]), np.concatenate([d, d + 3]),
                          np.concatenate([v_r[free], v_psi[free]]), shape_eta)
    rate = zeta_eta
    if m.free_flying:
        all_rows = 3 * np.arange(kz)
        cga_blocks = np.broadcast_to(cga, (kz, 3, 3))
        rb = _blocks(np.concatenate([all_rows, all_rows]),
                     np.concatenate([np.full(kz, 0), np.full(kz, 3)]),
                     np.concatenate([cga_blocks, v_w]), (3 * kz, 6))
        rate = sp.hstack([zeta_eta, rb], format="csr")
    zetadot_rate = sp.csr_matrix(rate)
    zeta_attitude = _stack_rows(z_th, 3 * kz)
    zetadot_attitude = _stack_rows(v_th, 3 * kz)
    zeta_origin = np.tile(np.eye(3), (kz, 1))
    fl = np.nonzero(iface.flap >= 0)[0]
    zeta_flap = _dense_cols(3 * fl, iface.flap[fl], z_b[fl], (3 * kz, nf))
    zetadot_flap = _dense_cols(3 * fl, iface.flap[fl], v_b[fl], (3 * kz, nf))

    # generalised forces
    force = zetadot_rate.T.tocsr()
    force_eta = np.zeros((nt, nd))
    force_attitude = np.zeros((nt, 3))
    force_flap = np.zeros((nt, nf))
    if free.size:
        _add_dense(force_eta, d + 3, d + 3, qpsi_psi[free])  # Hessian of f . C_AN x
        _add_dense(force_attitude, d, np.zeros_like(d), qr_th[free])
        _add_dense(force_attitude, d + 3, np.zeros_like(d), qpsi_th[free])
        ff = free[iface.flap[free] >= 0]
        if ff.size:
            r = (dof[ff][:, None] + 3 + np.arange(3)[None]).ravel()
            np.add.at(force_flap, (r, np.repeat(iface.flap[ff], 3)), qpsi_b[ff].ravel())
    if m.free_flying:
        rb = nd
        force_attitude[rb:rb + 3] += qr_th.sum(axis=0)
        force_attitude[rb + 3:rb + 6] += qw_th.sum(axis=0)
        if free.size:
            rbd = np.full(d.size, rb + 3)
            _add_dense(force_eta, rbd, d, qw_r[free])
            _add_dense(force_eta, rbd, d + 3, qw_psi[free])
        if fl.size:
            r = (np.full(fl.size, rb + 3)[:, None] + np.arange(3)[None]).ravel()
            np.add.at(force_flap, (r, np.repeat(iface.flap[fl], 3)), qw_b[fl].ravel())

    # nodal loads (attached vertices only), 6 per node [F_N; M_N]
    att = attached
    nrow = 6 * node[att]
    vcol = 3 * att
    nodal = _blocks(np.concatenate([nrow, nrow + 3]), np.concatenate([vcol, vcol]),
                    np.concatenate([fn_f[att], mn_f[att]]), (6 * nn, 3 * kz))
    fa = free  # attached with free DOFs
    nrf = 6 * node[fa]
    nodal_eta = _blocks(np.concatenate([nrf, nrf + 3]),
                        np.concatenate([dof[fa] + 3, dof[fa] + 3]),
                        np.concatenate([fn_psi[fa], mn_psi[fa]]), (6 * nn, nd))
    nodal_attitude = np.zeros((6 * nn, 3))
    r3 = (nrow[:, None] + np.arange(3)[None]).ravel()
    np.add.at(nodal_attitude, r3, fn_th[att].reshape(-1, 3))
    np.add.at(nodal_attitude, r3 + 3, mn_th[att].reshape(-1, 3))
    nodal_flap = np.zeros((6 * nn, nf))
    af = att[iface.flap[att] >= 0]
    if af.size:
        r = (6 * node[af][:, None] + 3 + np.arange(3)[None]).ravel()
        np.add.at(nodal_flap, (r, np.repeat(iface.flap[af], 3)), mn_b[af].ravel())
    nodal_follower_input = _follower_input(m, state, cab, tan)
    nodal_dead, nodal_dead_eta, nodal_dead_flap = _dead_form(
        iface, m, state, x, cab, tan, cga, force_eta, force_flap)
    return LinearInterface(
        zeta_eta=zeta_eta, zetadot_eta=zetadot_eta, zetadot_rate=zetadot_rate,
        zeta_attitude=zeta_attitude, zetadot_attitude=zetadot_attitude,
        zeta_origin=zeta_origin, zeta_flap=zeta_flap, zetadot_flap=zetadot_flap, force=force,
        force_eta=force_eta, force_attitude=force_attitude, force_flap=force_flap,
        nodal=nodal, nodal_eta=nodal_eta, nodal_attitude=nodal_attitude,
        nodal_flap=nodal_flap, nodal_follower_input=nodal_follower_input,
        nodal_dead=nodal_dead, nodal_dead_eta=nodal_dead_eta, nodal_dead_flap=nodal_dead_flap,
        n_dof=nd,
        n_total=nt, flap_names=iface.flap_names)


def _follower_input(m, state: BeamState, cab: np.ndarray, tan: np.ndarray) -> sp.csr_matrix:
    """``dQ / d[F_N; M_N]`` (n_total, 6 nn) of follower nodal loads at the reference."""
    nn = m.n_nodes
    nodes = np.nonzero(m.node_dof >= 0)[0]
    d = m.node_dof[nodes]
    mats = [_blocks(d, 6 * nodes, cab[nodes], (m.n_total, 6 * nn)),
            _blocks(d + 3, 6 * nodes + 3, np.swapaxes(tan[nodes], 1, 2), (m.n_total, 6 * nn))]
    if m.free_flying:
        al = np.arange(nn)
        pos = np.asarray(state.positions, float)
        sk = np.zeros((nn, 3, 3))
        sk[:, 0, 1], sk[:, 0, 2] = -pos[:, 2], pos[:, 1]
        sk[:, 1, 0], sk[:, 1, 2] = pos[:, 2], -pos[:, 0]
        sk[:, 2, 0], sk[:, 2, 1] = -pos[:, 1], pos[:, 0]
        rb = np.full(nn, m.n_dof)
        mats += [_blocks(rb, 6 * al, cab, (m.n_total, 6 * nn)),
                 _blocks(rb + 3, 6 * al, sk @ cab, (m.n_total, 6 * nn)),
                 _blocks(rb + 3, 6 * al + 3, cab, (m.n_total, 6 * nn))]
    return sum(mats[1:], mats[0]).tocsr()


def _dead_form(iface: Interface, m, state: BeamState, x: np.ndarray, cab: np.ndarray,
               tan: np.ndarray, cga: np.ndarray, force_eta: np.ndarray, force_flap: np.ndarray
               ) -> tuple[sp.csr_matrix, np.ndarray, np.ndarray]:
    """Nodal loads as dead loads in A ``u = [F_A; M_A]`` (6 nn) per vertex force, and the
    configuration terms that reproduce the generalised ones through the beam's input matrix
    ``G`` at the reference (``G u = Q``; ``G`` inverted node by node on the free nodes)."""
    kz = iface.n_vertices
    nn = m.n_nodes
    node = iface.vertex_node
    att = np.nonzero(node >= 0)[0]
    cag = cga.T
    arm = np.einsum("pij,pj->pi", cab[node[att]], x[att])  # C_AN x in A
    sk = np.zeros((att.size, 3, 3))
    sk[:, 0, 1], sk[:, 0, 2] = -arm[:, 2], arm[:, 1]
    sk[:, 1, 0], sk[:, 1, 2] = arm[:, 2], -arm[:, 0]
    sk[:, 2, 0], sk[:, 2, 1] = -arm[:, 1], arm[:, 0]
    rows = [6 * node[att], 6 * node[att] + 3]
    blocks = [np.broadcast_to(cag, (att.size, 3, 3)), sk @ cag]
    bn = m.body_node
    body = np.nonzero(node < 0)[0] if bn >= 0 else np.zeros(0, dtype=np.int64)
    if body.size:
        r = x[body] - np.asarray(state.positions[bn])
        sb = np.zeros((body.size, 3, 3))
        sb[:, 0, 1], sb[:, 0, 2] = -r[:, 2], r[:, 1]
        sb[:, 1, 0], sb[:, 1, 2] = r[:, 2], -r[:, 0]
        sb[:, 2, 0], sb[:, 2, 1] = -r[:, 1], r[:, 0]
        rows += [np.full(body.size, 6 * bn), np.full(body.size, 6 * bn + 3)]
        blocks += [np.broadcast_to(cag, (body.size, 3, 3)), sb @ cag]
    cols = [3 * att, 3 * att] + ([3 * body, 3 * body] if body.size else [])
    dead = _blocks(np.concatenate(rows), np.concatenate(cols), np.concatenate(blocks),
                   (6 * nn, 3 * kz))
    # G = [I, 0; 0, T^T C_NA] per free node: invert it on the structural rows
    free = np.nonzero(m.node_dof >= 0)[0]
    d = m.node_dof[free]
    inv = np.einsum("nij,nkj->nik", cab[free], np.linalg.inv(tan[free]))  # C_AN T^-T

    def lift(q: np.ndarray) -> np.ndarray:
        out = np.zeros((6 * nn, q.shape[1]))
        for i in range(3):
            out[6 * free + i] = q[d + i]
        mom = np.stack([q[d + 3 + i] for i in range(3)], axis=1)  # (nf, 3, ncol)
        out_m = np.einsum("nij,njc->nic", inv, mom)
        for i in range(3):
            out[6 * free + 3 + i] = out_m[:, i]
        return out

    return dead, lift(force_eta), lift(force_flap)


@dataclass(frozen=True)
class LinearInterface:
    """Linearised fluid-structure interface about a reference (SI units, see the module
    docstring).

    Perturbation variables: ``d eta`` the structural DOFs (n_dof: ``[dR (m, A); dpsi (rad,
    CRV)]`` per free node, in the beam's order); ``d beta_rb = [dv; domega]`` (6, A components)
    for a free-flying model (``n_total = n_dof + 6``, else ``n_total = n_dof``); ``d Theta``
    (3) a small rotation of the A frame in A components, ``C_GA -> C_GA (I + skew dTheta)``;
    ``d r`` (3) a translation of the A origin in G; ``d flap`` (nf) the deflections (rad) and
    their rates.  Vertex quantities are vertex-major ``(3 Kz)``: ``dzeta.reshape(Kz, 3)``.

    Lattice (``Tas``)::

        dzeta     = zeta_eta dEta + zeta_attitude dTheta + zeta_origin dr + zeta_flap dFlap
        dzeta_dot = zetadot_eta dEta + zetadot_rate [dEta_dot; dBeta_rb]
                    + zetadot_attitude dTheta + zetadot_flap dFlap + zeta_flap dFlap_dot

    (the coefficient of ``dEta_dot`` is ``zeta_eta``, that of the flap rate ``zeta_flap``).

    Forces (``Tsa``), generalised (rows of the beam's residual, n_total)::

        dQ = force dF + force_eta dEta + force_attitude dTheta + force_flap dFlap

    with ``force = zetadot_rate^T`` (virtual work) and ``dF`` the vertex-force perturbation
    (N, G).  In a linear aeroelastic model ``M dEta_ddot + C dEta_dot + K dEta = dQ`` with
    ``K, C, M`` from :func:`aeroctrl.beam.linear.linearise` evaluated with the non-aerodynamic
    loads only (``force_eta`` already holds the rotation of the reference aerodynamic forces;
    linearising the beam with the aerodynamic loads as follower loads and then adding
    ``nodal_follower_input @ (nodal dF + nodal_eta dEta)`` is the equivalent alternative).

    Nodal loads of eqs 4.14-4.15 (6 per node ``[F_N; M_N]``, node frames, vertices attached to
    beam nodes only)::

        d[F_N; M_N] = nodal dF + nodal_eta dEta + nodal_attitude dTheta + nodal_flap dFlap

    Attributes
    ----------
    zeta_eta, zetadot_eta
        (3Kz, n_dof) sparse.
    zetadot_rate
        (3Kz, n_total) sparse.
    zeta_attitude, zetadot_attitude, zeta_origin
        (3Kz, 3) dense.
    zeta_flap, zetadot_flap
        (3Kz, nf) dense.
    force
        (n_total, 3Kz) sparse.
    force_eta
        (n_total, n_dof) dense (symmetric in the structural rows: the Hessian of
        ``f . zeta(eta)``).
    force_attitude, force_flap
        (n_total, 3), (n_total, nf) dense.
    nodal
        (6 nn, 3Kz) sparse.
    nodal_eta
        (6 nn, n_dof) sparse.
    nodal_attitude, nodal_flap
        (6 nn, 3), (6 nn, nf) dense.
    nodal_follower_input
        (n_total, 6 nn) sparse: generalised forces of follower nodal loads at the reference,
        ``[C_AN F_N; T^T M_N]`` (and the resultant about the A origin if free-flying).
    nodal_dead
        (6 nn, 3Kz) sparse: the same loads as dead loads in A, ``[F_A; M_A]`` per node
        (``F_A = C_AG sum f``, ``M_A = sum (C_AN x) x F_A`` about the node), the input of
        :func:`aeroctrl.beam.linear.linearise`'s ``G``: ``G @ nodal_dead = force``.
    nodal_dead_eta, nodal_dead_flap
        (6 nn, n_dof), (6 nn, nf) dense: dead-load perturbations that reproduce the
        configuration terms through ``G`` at the reference, ``G @ nodal_dead_eta = force_eta``
        and ``G @ nodal_dead_flap = force_flap`` on the structural rows (``G`` inverted node
        by node; rows of constrained nodes zero).  So a linear model written with dead nodal
        loads ``du`` (``M dEta_ddot + ... = G du``) is exact with
        ``du = nodal_dead dF + nodal_dead_eta dEta + nodal_dead_flap dFlap`` (clamped
        structures; a free-flying one should use the generalised ``force_*`` rows, except
        for ``nodal_dead_flap``: pure moments, whose rigid-body rows through ``G`` are
        ``force_flap``'s too, tests/coupling/linear/test_flap_terms.py).
    n_dof, n_total
        Structural and total beam DOFs.
    flap_names
        Control surfaces, in column order of the ``*_flap`` blocks.
    """

    zeta_eta: sp.csr_matrix
    zetadot_eta: sp.csr_matrix
    zetadot_rate: sp.csr_matrix
    zeta_attitude: np.ndarray
    zetadot_attitude: np.ndarray
    zeta_origin: np.ndarray
    zeta_flap: np.ndarray
    zetadot_flap: np.ndarray
    force: sp.csr_matrix
    force_eta: np.ndarray
    force_attitude: np.ndarray
    force_flap: np.ndarray
    nodal: sp.csr_matrix
    nodal_eta: sp.csr_matrix
    nodal_attitude: np.ndarray
    nodal_flap: np.ndarray
    nodal_follower_input: sp.csr_matrix
    nodal_dead: sp.csr_matrix
    nodal_dead_eta: np.ndarray
    nodal_dead_flap: np.ndarray
    n_dof: int
    n_total: int
    flap_names: tuple[str, ...]

    @property
    def Tas(self) -> sp.csr_matrix:  # noqa: N802 (thesis name)
        """Eq 4.10: ``[dzeta; dzeta_dot] = Tas [dEta; dEta_dot]`` (6Kz, 2 n_dof), structural
        DOFs only."""
        z = sp.csr_matrix(self.zeta_eta.shape)
        return sp.bmat([[self.zeta_eta, z],
                        [self.zetadot_eta, self.zetadot_rate[:, :self.n_dof]]], format="csr")

    @property
    def Tsa(self) -> sp.csr_matrix:  # noqa: N802 (thesis name)
        """``dQ = Tsa dF`` at fixed configuration (n_total, 3Kz): :attr:`force`."""
        return self.force
