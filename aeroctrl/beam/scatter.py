"""Global assembly kernels: scatter element/nodal terms into dense or band matrices (Numba).

DOF numbering (:func:`aeroctrl.beam.model.make_model`): ``node_dof[n]`` is the first of the
six DOFs ``[R, psi]`` of node n, or -1 if the node is clamped (or attached to the body frame);
when present, the six rigid-body DOFs ``[v, omega]`` are last.  Band matrices use LAPACK
``gbsv`` storage, ``A[i, j] = ab[kl + ku + i - j, j]``.
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np
from numba import njit

from .._kernel_cache import activate as _keyed_kernel_cache
from .elements import _element_fixed, _has_load, _lumped, _node_load
from .points import NO_REFCOUNT, new_work

_keyed_kernel_cache()  # Numba imported: its keyed cache locator installed (even past import hooks)


@njit(cache=True)
def assemble_dense(conn, node_dof, ndof, rigid, res_e, kel, cel, mel, res_n, kn, cn, mn,
                   ck, cc, cm):
    """Global residual (ndof,) and matrix ``ck K + cc C + cm M`` (ndof, ndof), dense.

    Parameters
    ----------
    conn : (ne, npe) int64
        Node indices of each element.
    node_dof : (nn,) int64
        First global DOF of each node, or -1 if it is clamped.
    ndof : int
        Total number of DOFs, rigid-body ones included.
    rigid : bool
        The last six global DOFs are the rigid-body ``[v; omega]``.
    res_e, kel, cel, mel : (ne, nd) and (ne, nd, nd) float64
        Element residuals and tangents of :func:`~aeroctrl.beam.elements.element_terms`,
        ``nd = 6 npe + 6``.
    res_n, kn, cn, mn : (nn, 12) and (nn, 12, 12) float64
        Nodal residuals and tangents of :func:`~aeroctrl.beam.elements.nodal_terms`.
    ck, cc, cm : float
        Weights of ``K``, ``C``, ``M``.
    """
    ne, npe = conn.shape
    r = np.zeros(ndof)
    a = np.zeros((ndof, ndof))
    rb = ndof - 6
    nd = 6 * npe + 6
    idx = np.empty(nd, dtype=np.int64)
    for e in range(ne):
        for k in range(npe):
            d0 = node_dof[conn[e, k]]
            for i in range(6):
                idx[6 * k + i] = -1 if d0 < 0 else d0 + i
        for i in range(6):
            idx[6 * npe + i] = rb + i if rigid else -1
        for i in range(nd):
            gi = idx[i]
            if gi < 0:
                continue
            r[gi] += res_e[e, i]
            for j in range(nd):
                gj = idx[j]
                if gj < 0:
                    continue
                a[gi, gj] += ck * kel[e, i, j] + cc * cel[e, i, j] + cm * mel[e, i, j]
    nidx = np.empty(12, dtype=np.int64)
    for n in range(node_dof.shape[0]):
        d0 = node_dof[n]
        for i in range(6):
            nidx[i] = -1 if d0 < 0 else d0 + i
            nidx[6 + i] = rb + i if rigid else -1
        for i in range(12):
            gi = nidx[i]
            if gi < 0:
                continue
            r[gi] += res_n[n, i]
            for j in range(12):
                gj = nidx[j]
                if gj < 0:
                    continue
                a[gi, gj] += ck * kn[n, i, j] + cc * cn[n, i, j] + cm * mn[n, i, j]
    return r, a


@njit(cache=True)
def assemble_band(conn, node_dof, ndof, kl, ku, res_e, kel, cel, mel, res_n, kn, cn, mn,
                  ck, cc, cm):
    """As :func:`assemble_dense` without rigid-body DOFs, in LAPACK ``gbsv`` band storage.

    Parameters
    ----------
    conn, node_dof
        As :func:`assemble_dense`.
    ndof : int
        Number of structural DOFs.
    kl, ku : int
        Lower and upper bandwidth.
    res_e, kel, cel, mel, res_n, kn, cn, mn, ck, cc, cm
        As :func:`assemble_dense` (the rigid-body rows and columns are ignored).

    Returns
    -------
    r : (ndof,) float64
        Residual.
    ab : (2 kl + ku + 1, ndof) float64
        ``A[i, j] = ab[kl + ku + i - j, j]``.
    """
    ne, npe = conn.shape
    r = np.zeros(ndof)
    ab = np.zeros((2 * kl + ku + 1, ndof))
    off = kl + ku
    nd = 6 * npe
    idx = np.empty(nd, dtype=np.int64)
    for e in range(ne):
        for k in range(npe):
            d0 = node_dof[conn[e, k]]
            for i in range(6):
                idx[6 * k + i] = -1 if d0 < 0 else d0 + i
        for i in range(nd):
            gi = idx[i]
            if gi < 0:
                continue
            r[gi] += res_e[e, i]
            for j in range(nd):
                gj = idx[j]
                if gj < 0:
                    continue
                ab[off + gi - gj, gj] += ck * kel[e, i, j] + cc * cel[e, i, j] + cm * mel[e, i, j]
    for n in range(node_dof.shape[0]):
        d0 = node_dof[n]
        if d0 < 0:
            continue
        for i in range(6):
            r[d0 + i] += res_n[n, i]
            for j in range(6):
                ab[off + i - j, d0 + j] += ck * kn[n, i, j] + cc * cn[n, i, j] + cm * mn[n, i, j]
    return r, ab


BandWork = namedtuple("BandWork", ["res1", "mat1", "res12", "mat12", "idx", "zero3", "work"])
"""Scratch of :func:`system_band_into`: one element's residual (1, nd) and matrix (1, nd, nd)
(``nd = 6 npe + 6``), one node's (1, 12) and (1, 12, 12), the element's global DOFs (6 npe,),
a zero 3-vector and the point kernels' :class:`~aeroctrl.beam.points.Work`."""


@njit(cache=True)
def new_band_work(npe: int) -> BandWork:
    """A fresh :class:`BandWork`.

    Parameters
    ----------
    npe : int
        Nodes per element.
    """
    nd = 6 * npe + 6
    return BandWork(np.zeros((1, nd)), np.zeros((1, nd, nd)), np.zeros((1, 12)),
                    np.zeros((1, 12, 12)), np.empty(6 * npe, dtype=np.int64), np.zeros(3),
                    new_work())


@njit(cache=True)
def system_band(conn, node_dof, ndof, kl, ku, pos, crv, vel, crv_rate, acc, crv_acc, g,
                nk, dnk, wk, stiff, gamma0, kappa0, nm, wm, mass, cg, inertia,
                lumped_node, lumped_mass, lumped_cg, lumped_inertia, dead, follower,
                inertia_mode, ck, cc, cm, want_jac):
    """Residual (ndof,) and band matrix ``ck K + cc C + cm M`` of a structure on a fixed A frame.

    One pass over elements, lumped masses and loaded nodes, each scattered at once into LAPACK
    ``gbsv`` band storage (``A[i, j] = ab[kl + ku + i - j, j]``): what the Newton iterations
    of the static and dynamic solvers of clamped/free structures need, without the element
    arrays of :func:`~aeroctrl.beam.elements.element_terms`.  Without ``want_jac`` only the
    residual is computed (``ab`` is returned empty, shape (1, 1)).  The outputs and the scratch
    are allocated here, the work is :func:`system_band_into`'s, into a Fortran-ordered view
    of the band (the layout in which :func:`~aeroctrl.beam.band_newton.newton_band` assembles
    its matrix, so that both calls share one specialisation of :func:`system_band_into` and
    its callees, ~5 s of compile CPU), returned as a C-ordered copy (as before).

    Parameters
    ----------
    conn, node_dof, ndof, kl, ku
        As :func:`assemble_band`.
    pos, crv, vel, crv_rate, acc, crv_acc, g
        As :func:`~aeroctrl.beam.elements.element_terms` (``beta = beta_dot = 0``).
    nk, dnk, wk, stiff, gamma0, kappa0
        Stiffness quadrature, as :func:`~aeroctrl.beam.elements.element_terms`.
    nm, wm, mass, cg, inertia
        Mass quadrature, as :func:`~aeroctrl.beam.elements.element_terms`.
    lumped_node, lumped_mass, lumped_cg, lumped_inertia, dead, follower
        Lumped masses and nodal loads, as :func:`~aeroctrl.beam.elements.nodal_terms`.
    inertia_mode, want_jac
        As :func:`~aeroctrl.beam.elements.element_terms`.
    ck, cc, cm : float
        Weights of ``K``, ``C``, ``M`` in the band matrix.
    """
    r = np.zeros(ndof)
    # assembled into the gbsv storage as the Fortran-ordered transpose of a C array, as
    # newton_band builds it (one specialisation of system_band_into), returned in C order
    abf = (np.zeros((ndof, 2 * kl + ku + 1)) if want_jac else np.zeros((1, 1))).T
    system_band_into(r, abf, new_band_work(conn.shape[1]), conn, node_dof, kl, ku, pos, crv,
                     vel, crv_rate, acc, crv_acc, g, nk, dnk, wk, stiff, gamma0, kappa0, nm, wm,
                     mass, cg, inertia, lumped_node, lumped_mass, lumped_cg, lumped_inertia,
                     dead, follower, inertia_mode, ck, cc, cm, want_jac)
    return r, np.ascontiguousarray(abf)


@njit(cache=True)
def system_band_into(r, ab, bw, conn, node_dof, kl, ku, pos, crv, vel, crv_rate, acc, crv_acc,
                     g, nk, dnk, wk, stiff, gamma0, kappa0, nm, wm, mass, cg, inertia,
                     lumped_node, lumped_mass, lumped_cg, lumped_inertia, dead, follower,
                     inertia_mode, ck, cc, cm, want_jac):
    """:func:`system_band` into given outputs and scratch (allocates nothing itself).

    The elements and the applied loads are scattered by kernels without reference counting
    (:data:`aeroctrl.beam.points.NO_REFCOUNT`), as the element, point and nodal-load kernels
    they call, which allocate nothing either (they write into ``bw``); the lumped masses
    between them keep it (their kernel allocates).  The arithmetic is :func:`system_band`'s,
    in the same order (a Newton loop that calls this with buffers reused over its iterations
    gets the same results bit for bit).

    Parameters
    ----------
    r : (ndof,) float64
        Overwritten by the residual (N, N m).
    ab : (2 kl + ku + 1, ndof) float64
        With ``want_jac``, the band matrix is added into it (``gbsv`` storage, C or Fortran
        order; zeros from the caller: a new array needs no second pass); untouched without.
    bw : BandWork
        Scratch of :func:`new_band_work` (not shared between threads).
    conn, node_dof, kl, ku, pos, crv, vel, crv_rate, acc, crv_acc, g, nk, dnk, wk, stiff, gamma0,
    kappa0, nm, wm, mass, cg, inertia, lumped_node, lumped_mass, lumped_cg, lumped_inertia,
    dead, follower, inertia_mode, ck, cc, cm, want_jac
        As :func:`system_band`.
    """
    res1, mat1, res12, mat12, idx, zero3, work = bw
    r.fill(0.0)
    _band_elements_into(r, ab, res1, mat1, idx, zero3, work, conn, node_dof, kl, ku, pos, crv,
                        vel, crv_rate, acc, crv_acc, g, nk, dnk, wk, stiff, gamma0, kappa0, nm,
                        wm, mass, cg, inertia, inertia_mode, ck, cc, cm, want_jac)
    off = kl + ku
    if inertia_mode > 0:
        for k in range(lumped_node.shape[0]):
            d0 = node_dof[lumped_node[k]]
            if d0 < 0:
                continue
            res12.fill(0.0)
            mat12.fill(0.0)
            _lumped(k, 0, res12, mat12, mat12, mat12, ck, cc, cm, pos, crv, vel, crv_rate, acc,
                    crv_acc, zero3, zero3, zero3, zero3, g, lumped_node, lumped_mass, lumped_cg,
                    lumped_inertia, inertia_mode, want_jac)
            for i in range(6):
                r[d0 + i] += res12[0, i]
                if want_jac:
                    for j in range(6):
                        ab[off + i - j, d0 + j] += mat12[0, i, j]
    _band_loads_into(r, ab, res12, mat12, work, node_dof, kl, ku, pos, crv, dead, follower, ck,
                     want_jac)


@njit(**NO_REFCOUNT)  # allocation-free (works in the given scratch): no reference counting
def _band_elements_into(r, ab, res1, mat1, idx, zero3, work, conn, node_dof, kl, ku, pos, crv,
                        vel, crv_rate, acc, crv_acc, g, nk, dnk, wk, stiff, gamma0, kappa0, nm,
                        wm, mass, cg, inertia, inertia_mode, ck, cc, cm, want_jac):
    """The elements of :func:`system_band_into`, added into ``r`` and (``want_jac``) ``ab``."""
    ne, npe = conn.shape
    off = kl + ku
    # row 0 and "frame at rest" as plain int64 / bool, not literals: the element kernel then
    # has the argument types the element drivers give it, one compilation (literals would be
    # further specialisations, 5.5 s of compile CPU)
    slot0 = np.int64(0)
    at_rest = np.bool_(True)
    for e in range(ne):
        res1.fill(0.0)
        if want_jac:
            mat1.fill(0.0)
        _element_fixed(e, slot0, res1, mat1, mat1, mat1, ck, cc, cm, conn, pos, crv, vel,
                       crv_rate, acc, crv_acc, zero3, zero3, zero3, zero3, g, nk, dnk, wk, stiff,
                       gamma0, kappa0, nm, wm, mass, cg, inertia, inertia_mode, want_jac,
                       at_rest, work)
        for k in range(npe):
            d0 = node_dof[conn[e, k]]
            for i in range(6):
                idx[6 * k + i] = -1 if d0 < 0 else d0 + i
        for i in range(6 * npe):
            gi = idx[i]
            if gi < 0:
                continue
            r[gi] += res1[0, i]
            if not want_jac:
                continue
            for j in range(6 * npe):
                gj = idx[j]
                if gj >= 0:
                    ab[off + gi - gj, gj] += mat1[0, i, j]


@njit(**NO_REFCOUNT)  # allocation-free (works in the given scratch): no reference counting
def _band_loads_into(r, ab, res12, mat12, work, node_dof, kl, ku, pos, crv, dead, follower, ck,
                     want_jac):
    """The applied nodal loads of :func:`system_band_into`, added into ``r`` and ``ab``."""
    off = kl + ku
    slot0 = np.int64(0)
    no_rigid = np.bool_(False)
    for n in range(pos.shape[0]):
        d0 = node_dof[n]
        if d0 < 0 or not _has_load(dead, follower, n):
            continue
        res12.fill(0.0)
        mat12.fill(0.0)
        _node_load(n, slot0, res12, mat12, ck, pos, crv, dead, follower, want_jac, no_rigid,
                   work)
        for i in range(6):
            r[d0 + i] += res12[0, i]
            if want_jac:
                for j in range(6):
                    ab[off + i - j, d0 + j] += mat12[0, i, j]


@njit(**NO_REFCOUNT)  # allocation-free: no reference counting
def newmark_correct(acc, crva, vel, crvr, pos, crv, node_dof, da, c_vel, c_pos):
    """In place: add the acceleration correction ``da`` (structural DOF vector) to the nodal
    accelerations, ``c_vel da`` to the rates and ``c_pos da`` to the positions/CRVs (Newmark).

    Parameters
    ----------
    acc, crva, vel, crvr, pos, crv : (nn, 3) float64
        Nodal accelerations (m/s^2) and CRV accelerations (rad/s^2), velocities and CRV rates,
        positions (m) and CRVs (rad); updated in place at unconstrained nodes.
    node_dof : (nn,) int64
        First DOF of each node, -1 if constrained.
    da : (ndof,) float64
        Acceleration correction (m/s^2, rad/s^2), ``[R, psi]`` per node.
    c_vel, c_pos : float
        Newmark factors ``theta1 dt`` (s) and ``theta2 dt^2`` (s^2) (eq 3.27).
    """
    for n in range(node_dof.shape[0]):
        d0 = node_dof[n]
        if d0 < 0:
            continue
        for i in range(3):
            a = da[d0 + i]
            b = da[d0 + 3 + i]
            acc[n, i] += a
            crva[n, i] += b
            vel[n, i] += c_vel * a
            crvr[n, i] += c_vel * b
            pos[n, i] += c_pos * a
            crv[n, i] += c_pos * b
