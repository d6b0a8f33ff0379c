"""Element and nodal loops of the geometrically-exact beam (Numba kernels).

The point kernels and the derivation of the residuals and consistent tangents (thesis eqs
3.9-3.24) are in :mod:`aeroctrl.beam.points`; this module integrates them over elements with
the Lagrange shape functions of eq 3.23 (``R = sum N_a R_a``, ``psi = sum N_a psi_a``, ``(.)' =
d/ds`` in the reference arc length) and adds lumped masses and applied nodal loads:

*Applied nodal loads.*  A dead force ``F_A`` and moment ``M_A`` (A frame) and a follower force
``F_B`` and moment ``M_B`` (node frame) do virtual work
``delta R . (F_A + C_AB F_B) + delta psi . T^T (C_BA M_A + M_B)`` (eq 3.20), plus the
corresponding rigid-body resultants about the A origin; their derivatives give the load stiffness.

The residual is ``Q_inertial + Q_elastic - Q_applied`` (the equations of motion, eq 3.24, are
residual = 0).  Element arrays have, per element node, 6 rows (3 R then 3 psi) followed by 6
rigid-body rows (v then omega, A frame) that are only meaningful for free-flying structures.

*Quadrature.*  The elastic terms use ``npe - 1`` Gauss points by default (one for 2-noded, two for
3-noded elements: free of shear locking, no spurious mechanisms) or ``npe`` ("full", the choice
that reproduces the thesis's 3-noded rows of tables 5.1/5.2); the inertial terms always use
``npe`` points (a consistent, non-singular mass matrix).

*Kernels.*  :func:`element_terms` / :func:`nodal_terms` return per-element/per-node residuals and
the three tangents (for linearisation); :func:`aeroctrl.beam.scatter.system_band` accumulates
the residual and one combined matrix ``ck K + cc C + cm M`` directly in band storage (for the
Newton iterations of structures on a fixed A frame).  With the A frame at rest,
:func:`~aeroctrl.beam.points.inertial_point_fixed_into` replaces
:func:`~aeroctrl.beam.points.inertial_point` (same equations with ``v = omega = 0``, only the
non-zero blocks).

*Compilation.*  The element kernel exists twice, from one source: :func:`_element` and
:func:`_element_fixed`, in which a closure constant prunes the moving-frame inertial branch, so
that a serial driver of a frame at rest does not contain (or compile) it: a clamped structure
without lumped masses (the GLA demo's wing) never compiles the moving-frame inertial point
kernel, the largest of the beam, nor the lumped-mass kernel (see :func:`nodal_terms`).  The
arithmetic is that of one element loop.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from .._kernel_cache import activate as _keyed_kernel_cache
from .points import (
    NO_REFCOUNT,
    elastic_point_into,
    inertial_point,
    inertial_point_fixed_into,
    kinetic_density,
    new_work,
)
from .rotations import (
    coefficients_pair,
    dxtv_into,
    dxv_into,
    matTvec,
    matvec,
    mtm3_into,
    mtv3_into,
    mv3_into,
    skew_into,
    xmat,
    xmat_into,
)

_keyed_kernel_cache()  # Numba imported: its keyed cache locator installed (even past import hooks)

# ---------------------------------------------------------------------------------------------
# quadrature and shape functions


def gauss_legendre(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre points (n,) on [-1, 1] and weights (n,).

    Parameters
    ----------
    n
        Number of points (exact for polynomials of degree ``2n - 1``).
    """
    x, w = np.polynomial.legendre.leggauss(n)
    return np.ascontiguousarray(x), np.ascontiguousarray(w)


def shape_functions(xi: np.ndarray, nodes_per_element: int) -> tuple[np.ndarray, np.ndarray]:
    """Lagrange shape functions and their derivatives at xi.

    Parameters
    ----------
    xi
        Points (n,) in [-1, 1].
    nodes_per_element
        2 (linear, nodes at -1, 1) or 3 (quadratic, nodes at -1, 0, 1 in that order).

    Returns
    -------
    N, dN
        (n, nodes_per_element) values and derivatives d/dxi.
    """
    xi = np.asarray(xi, dtype=float)
    if nodes_per_element == 2:
        n = np.stack([0.5 * (1 - xi), 0.5 * (1 + xi)], axis=-1)
        d = np.stack([-0.5 * np.ones_like(xi), 0.5 * np.ones_like(xi)], axis=-1)
    elif nodes_per_element == 3:
        n = np.stack([0.5 * xi * (xi - 1), 1 - xi**2, 0.5 * xi * (xi + 1)], axis=-1)
        d = np.stack([xi - 0.5, -2 * xi, xi + 0.5], axis=-1)
    else:
        raise ValueError(f"nodes_per_element = {nodes_per_element}: must be 2 or 3")
    return np.ascontiguousarray(n), np.ascontiguousarray(d)


# ---------------------------------------------------------------------------------------------
# element and nodal kernels


def _make_element(fixed_only):
    """The element kernel (``njit``); with ``fixed_only`` without the moving-frame inertial
    terms (:func:`_element_fixed`: ``fixed`` must be true)."""

    def _element(e, slot, res, kel, cel, mel, ck, cc, cm, conn, pos, crv, vel, crv_rate, acc,
                 crv_acc, v, om, vd, omd, g, nk, dnk, wk, stiff, gamma0, kappa0, nm, wm, mass, cg,
                 inertia, inertia_mode, want_jac, fixed, work):
        """Residual and tangents of element ``e`` added into row ``slot`` of the outputs.

        The tangents are accumulated as ``ck K`` into ``kel``, ``cc C`` into ``cel`` and ``cm M``
        into ``mel``; passing the same array three times accumulates ``ck K + cc C + cm M``.
        ``fixed``: the A frame is at rest (no rigid-body DOFs), so the cheaper
        :func:`~aeroctrl.beam.points.inertial_point_fixed_into` applies and the rigid-body rows
        stay zero.  ``work`` is a :class:`~aeroctrl.beam.points.Work` (not shared between threads).
        With ``fixed_only`` (a closure constant) the kernel treats every frame as at rest and
        Numba prunes the moving-frame branch: it neither types nor compiles it.
        """
        npe = conn.shape[1]
        ngk = nk.shape[0]
        ngm = nm.shape[0]
        rb = 6 * npe
        # the point values in the work space's element vectors (no allocation: the kernel of a
        # frame at rest runs without reference counting)
        ev = work.e
        rp, ps, psp, r, rd, psd, rdd, psdd, zero3 = (ev[0], ev[1], ev[2], ev[3], ev[4], ev[5],
                                                     ev[6], ev[7], ev[8])
        for i in range(3):
            zero3[i] = 0.0
        wk_ = work
        rows = work.rows
        p = work.p9
        kp = work.kp
        eps = work.eps
        pf = work.p6
        jf = work.jp
        # --- elastic
        for q in range(ngk):
            for i in range(3):
                rp[i] = 0.0
                ps[i] = 0.0
                psp[i] = 0.0
            for a in range(npe):
                nda = conn[e, a]
                da = dnk[e, q, a]
                na = nk[q, a]
                for i in range(3):
                    rp[i] += da * pos[nda, i]
                    ps[i] += na * crv[nda, i]
                    psp[i] += da * crv[nda, i]
            elastic_point_into(rp, ps, psp, stiff[e, q], gamma0[e, q], kappa0[e, q], want_jac, p,
                               kp, eps, wk_)
            w = wk[e, q]
            for a in range(npe):
                na = nk[q, a]
                da = dnk[e, q, a]
                for i in range(3):
                    res[slot, 6 * a + i] += w * da * p[i]
                    res[slot, 6 * a + 3 + i] += w * (na * p[3 + i] + da * p[6 + i])
            w = w * ck
            if want_jac and ck != 0.0:
                # rows of node a: R rows = w da kp[R', :], psi rows = w (na kp[psi]
                # + da kp[psi']); columns of node b: R cols = row[:, R'] db, psi cols =
                # row[:, psi] nb + row[:, psi'] db
                for a in range(npe):
                    na = w * nk[q, a]
                    da = w * dnk[e, q, a]
                    for i in range(3):
                        for j in range(9):
                            rows[i, j] = da * kp[i, j]
                            rows[3 + i, j] = na * kp[3 + i, j] + da * kp[6 + i, j]
                    for b in range(npe):
                        nb = nk[q, b]
                        db = dnk[e, q, b]
                        for i in range(6):
                            ri = 6 * a + i
                            for j in range(3):
                                kel[slot, ri, 6 * b + j] += rows[i, j] * db
                                kel[slot, ri, 6 * b + 3 + j] += (rows[i, 3 + j] * nb
                                                                 + rows[i, 6 + j] * db)
        if inertia_mode == 0:
            return
        # --- inertial / gravity
        for q in range(ngm):
            for i in range(3):
                r[i] = 0.0
                ps[i] = 0.0
                rd[i] = 0.0
                psd[i] = 0.0
                rdd[i] = 0.0
                psdd[i] = 0.0
            for a in range(npe):
                nda = conn[e, a]
                na = nm[q, a]
                for i in range(3):
                    r[i] += na * pos[nda, i]
                    ps[i] += na * crv[nda, i]
                    if inertia_mode == 2:
                        rd[i] += na * vel[nda, i]
                        psd[i] += na * crv_rate[nda, i]
                        rdd[i] += na * acc[nda, i]
                        psdd[i] += na * crv_acc[nda, i]
            w = wm[e, q]
            if fixed or fixed_only:
                inertial_point_fixed_into(ps, psd, rdd, psdd, g, mass[e, q], cg[e, q],
                                          inertia[e, q], want_jac, pf, jf, wk_)
                for a in range(npe):
                    na = nm[q, a]
                    for i in range(6):
                        res[slot, 6 * a + i] += w * na * pf[i]
                if not want_jac:
                    continue
                for a in range(npe):
                    for b in range(npe):
                        c = w * nm[q, a] * nm[q, b]
                        c1 = c * ck
                        c2 = c * cc
                        c3 = c * cm
                        for i in range(6):
                            for j in range(3):
                                kel[slot, 6 * a + i, 6 * b + 3 + j] += c1 * jf[i, j]
                                cel[slot, 6 * a + i, 6 * b + 3 + j] += c2 * jf[i, 3 + j]
                                mel[slot, 6 * a + i, 6 * b + j] += c3 * jf[i, 6 + j]
                                mel[slot, 6 * a + i, 6 * b + 3 + j] += c3 * jf[i, 9 + j]
                continue
            # one call site with writable C-contiguous copies: the same specialisation of
            # inertial_point as _lumped's (a read-only view would compile a second one)
            # (and a single call site, not one per inertia mode: half the inlined code)
            if inertia_mode == 2:
                a_rd, a_psd, a_rdd, a_psdd, a_v, a_om, a_vd, a_omd = (rd, psd, rdd, psdd, v, om,
                                                                      vd, omd)
            else:
                a_rd, a_psd, a_rdd, a_psdd, a_v, a_om, a_vd, a_omd = (zero3, zero3, zero3, zero3,
                                                                      zero3, zero3, zero3, zero3)
            pg, jp = inertial_point(r, ps, a_rd, a_psd, a_rdd, a_psdd, a_v, a_om, a_vd, a_omd, g,
                                    mass[e, q], cg[e, q].copy(), inertia[e, q].copy(), want_jac)
            for a in range(npe):
                na = nm[q, a]
                for i in range(6):
                    res[slot, 6 * a + i] += w * na * pg[i]
            for i in range(6):
                res[slot, rb + i] += w * pg[6 + i]
            if not want_jac:
                continue
            for a in range(npe + 1):
                na = 1.0 if a == npe else nm[q, a]
                ro = rb if a == npe else 6 * a
                po = 6 if a == npe else 0
                for b in range(npe):
                    c = w * na * nm[q, b]
                    for i in range(6):
                        for j in range(6):
                            kel[slot, ro + i, 6 * b + j] += ck * c * jp[po + i, j]
                            cel[slot, ro + i, 6 * b + j] += cc * c * jp[po + i, 6 + j]
                            mel[slot, ro + i, 6 * b + j] += cm * c * jp[po + i, 12 + j]
                for i in range(6):
                    for j in range(6):
                        cel[slot, ro + i, rb + j] += cc * w * na * jp[po + i, 18 + j]
                        mel[slot, ro + i, rb + j] += cm * w * na * jp[po + i, 24 + j]

    # a frame at rest allocates nothing (its point kernels work in ``work``): no reference
    # counting (:data:`~aeroctrl.beam.points.NO_REFCOUNT`); the moving frame's inertial point
    # kernel returns new arrays, which need it
    return njit(**NO_REFCOUNT)(_element) if fixed_only else njit(cache=True)(_element)


_element = _make_element(False)
_element_fixed = _make_element(True)


def _make_driver(parallel, fixed_frame):
    """An element driver (``njit``; ``parallel``: ``prange`` over elements) calling
    :func:`_element`, or with ``fixed_frame`` :func:`_element_fixed` (a closure constant: Numba
    prunes the other branch, which is then neither typed nor compiled)."""

    def driver(conn, pos, crv, vel, crv_rate, acc, crv_acc, beta, beta_dot, g,
               nk, dnk, wk, stiff, gamma0, kappa0,
               nm, wm, mass, cg, inertia, inertia_mode, want_jac, fixed, ck, cc, cm, combined):
        ne, npe = conn.shape
        nd = 6 * npe + 6
        res = np.zeros((ne, nd))
        kel = np.zeros((ne, nd, nd))
        if combined:
            cel = kel
            mel = kel
        else:
            cel = np.zeros((ne, nd, nd))
            mel = np.zeros((ne, nd, nd))
        v = np.empty(3)
        om = np.empty(3)
        vd = np.empty(3)
        omd = np.empty(3)
        for i in range(3):
            v[i] = beta[i]
            om[i] = beta[3 + i]
            vd[i] = beta_dot[i]
            omd[i] = beta_dot[3 + i]
        work = new_work()
        for e in prange(ne):
            # prange: one work space per element (threads must not share it)
            we = new_work() if parallel else work
            if fixed_frame:
                _element_fixed(e, e, res, kel, cel, mel, ck, cc, cm, conn, pos, crv, vel,
                               crv_rate, acc, crv_acc, v, om, vd, omd, g, nk, dnk, wk, stiff,
                               gamma0, kappa0, nm, wm, mass, cg, inertia, inertia_mode, want_jac,
                               fixed, we)
            else:
                # prange's index is unsigned: as int64, the serial driver's specialisation of
                # the element kernel serves both (6.6 s of compile CPU)
                ei = np.int64(e)
                _element(ei, ei, res, kel, cel, mel, ck, cc, cm, conn, pos, crv, vel, crv_rate,
                         acc, crv_acc, v, om, vd, omd, g, nk, dnk, wk, stiff, gamma0, kappa0, nm,
                         wm, mass, cg, inertia, inertia_mode, want_jac, fixed, we)
        return res, kel, cel, mel

    return njit(cache=True, parallel=parallel)(driver)


_element_terms_serial = _make_driver(False, False)
_element_terms_parallel = _make_driver(True, False)
# the serial driver of an A frame at rest (clamped structures: the common case) does not
# contain the moving-frame inertial terms, a third of the general driver's compilation
_element_terms_fixed = _make_driver(False, True)
PARALLEL_MIN_ELEMENTS = 64
"""Models with at least this many elements use the ``prange`` driver."""


def element_terms(conn, pos, crv, vel, crv_rate, acc, crv_acc, beta, beta_dot, g,
                  nk, dnk, wk, stiff, gamma0, kappa0,
                  nm, wm, mass, cg, inertia, inertia_mode, want_jac, fixed=False,
                  combine=None):
    """Residuals and tangents of all elements.

    Parameters
    ----------
    conn
        (ne, npe) int64 node indices of each element.
    pos, crv, vel, crv_rate, acc, crv_acc
        (nn, 3) nodal R (m), psi (rad), their rates and accelerations.
    beta, beta_dot
        (6,) A-frame ``[v; omega]`` (m/s, rad/s) and rates, A components.
    g
        (3,) gravity in A components (m/s^2).
    nk, dnk, wk
        Stiffness quadrature: shape functions (ngk, npe), d/ds (ne, ngk, npe) (1/m) and weights
        times ds/dxi (ne, ngk) (m).
    stiff, gamma0, kappa0
        (ne, ngk, 6, 6) stiffness in node frames; (ne, ngk, 3) reference strains.
    nm, wm, mass, cg, inertia
        Mass quadrature: (ngm, npe), (ne, ngm) (m), (ne, ngm) kg/m, (ne, ngm, 3) m,
        (ne, ngm, 3, 3) kg m.
    inertia_mode
        0: no inertial terms, 1: gravity only (rates ignored), 2: full dynamics.
    want_jac
        Whether to compute the tangents.
    fixed
        The A frame is at rest and there are no rigid-body DOFs (cheaper inertial kernel; the
        rigid-body rows are left zero).
    combine
        ``(ck, cc, cm)``: return the single matrix ``ck K + cc C + cm M`` (as all three outputs,
        the same array) instead of three; what the Newton solvers need.

    Returns
    -------
    res, kel, cel, mel
        (ne, nd) residuals and (ne, nd, nd) tangents ``d res / d(q, q_dot, q_ddot)`` with
        nd = 6 npe + 6 (last six: rigid-body rows/columns v, omega).  Elements are independent:
        models with at least :data:`PARALLEL_MIN_ELEMENTS` elements are evaluated with
        ``prange`` (thread start-up costs more than it saves on small models, and more so on a
        shared machine).
    """
    fn = _element_terms_parallel if conn.shape[0] >= PARALLEL_MIN_ELEMENTS else \
        _element_terms_fixed if fixed else _element_terms_serial
    if combine is None:
        ck, cc, cm, comb = 1.0, 1.0, 1.0, False
    else:
        ck, cc, cm, comb = float(combine[0]), float(combine[1]), float(combine[2]), True
    return fn(conn, pos, crv, vel, crv_rate, acc, crv_acc, beta, beta_dot, g, nk, dnk, wk,
              stiff, gamma0, kappa0, nm, wm, mass, cg, inertia, inertia_mode, want_jac,
              bool(fixed), ck, cc, cm, comb)


@njit(cache=True)
def _lumped(k, slot, res, kn, cn, mn, ck, cc, cm, pos, crv, vel, crv_rate, acc, crv_acc, v, om,
            vd, omd, g, lumped_node, lumped_mass, lumped_cg, lumped_inertia, inertia_mode,
            want_jac):
    """Lumped mass ``k``: residual and tangents added into row ``slot`` (12 rows/columns)."""
    n = lumped_node[k]
    zero3 = np.zeros(3)
    # a single call site (one inlined copy of the kernel, not one per inertia mode)
    if inertia_mode == 2:
        a_rd, a_psd, a_rdd, a_psdd = (vel[n].copy(), crv_rate[n].copy(), acc[n].copy(),
                                      crv_acc[n].copy())
        a_v, a_om, a_vd, a_omd = v, om, vd, omd
    else:
        a_rd, a_psd, a_rdd, a_psdd = zero3, zero3, zero3, zero3
        a_v, a_om, a_vd, a_omd = zero3, zero3, zero3, zero3
    p, jp = inertial_point(pos[n].copy(), crv[n].copy(), a_rd, a_psd, a_rdd, a_psdd, a_v, a_om,
                           a_vd, a_omd, g, lumped_mass[k], lumped_cg[k].copy(),
                           lumped_inertia[k].copy(), want_jac)
    for i in range(12):
        res[slot, i] += p[i]
    if want_jac:
        for i in range(12):
            for j in range(6):
                kn[slot, i, j] += ck * jp[i, j]
                cn[slot, i, j] += cc * jp[i, 6 + j]
                mn[slot, i, j] += cm * jp[i, 12 + j]
                cn[slot, i, 6 + j] += cc * jp[i, 18 + j]
                mn[slot, i, 6 + j] += cm * jp[i, 24 + j]


@njit(cache=True)
def _has_load(dead, follower, n):
    for i in range(6):
        if dead[n, i] != 0.0 or follower[n, i] != 0.0:
            return True
    return False


@njit(**NO_REFCOUNT)  # allocation-free (works in ``w``): no reference counting
def _node_load(n, slot, res, kn, ck, pos, crv, dead, follower, want_jac, rigid, w):
    """Applied loads at node ``n``: residual and load stiffness added into row ``slot``.

    Rows/columns: the node's 6 DOFs then (if ``rigid``) the 6 rigid-body DOFs.  ``w`` is a
    :class:`~aeroctrl.beam.points.Work` (no allocation).
    """
    fa, ma, fb, mb, psi, r = w.v[0], w.v[1], w.v[2], w.v[3], w.v[4], w.v[5]
    wv, ftot, gm, tmp = w.v[6], w.v[7], w.v[8], w.v[9]
    has_ma = False
    has_fb = False
    has_mb = False
    for i in range(3):
        fa[i] = dead[n, i]
        ma[i] = dead[n, 3 + i]
        fb[i] = follower[n, i]
        mb[i] = follower[n, 3 + i]
        psi[i] = crv[n, i]
        r[i] = pos[n, i]
        has_ma = has_ma or ma[i] != 0.0
        has_fb = has_fb or fb[i] != 0.0
        has_mb = has_mb or mb[i] != 0.0
    ca, ca1, _, cb, cb1, _, ta, ta1, _, tb, tb1, _ = coefficients_pair(psi)
    cab, t = w.m[0], w.m[1]
    xmat_into(cab, psi, ca, cb)
    xmat_into(t, psi, ta, tb)
    mtv3_into(wv, cab, ma)
    mv3_into(ftot, cab, fb)
    for i in range(3):
        wv[i] += mb[i]
        ftot[i] += fa[i]
    mtv3_into(gm, t, wv)
    for i in range(3):
        res[slot, i] -= ftot[i]
        res[slot, 3 + i] -= gm[i]
    if rigid:
        mv3_into(tmp, cab, mb)  # moment about the A origin: R x F + M_A + C_AB M_B
        for i in range(3):
            res[slot, 6 + i] -= ftot[i]
        res[slot, 9] -= r[1] * ftot[2] - r[2] * ftot[1] + ma[0] + tmp[0]
        res[slot, 10] -= r[2] * ftot[0] - r[0] * ftot[2] + ma[1] + tmp[1]
        res[slot, 11] -= r[0] * ftot[1] - r[1] * ftot[0] + ma[2] + tmp[2]
    if not want_jac:
        return
    dmom, x1, dfb, dmb = w.m[2], w.m[3], w.m[4], w.m[5]
    dxtv_into(dmom, psi, wv, ta, ta1, tb, tb1)
    if has_ma:
        dxtv_into(x1, psi, ma, ca, ca1, cb, cb1)
        mtm3_into(dfb, t, x1)
        for i in range(3):
            for j in range(3):
                dmom[i, j] += dfb[i, j]
    if has_fb:
        dxv_into(dfb, psi, fb, ca, ca1, cb, cb1)
    else:
        dfb.fill(0.0)
    for i in range(3):
        for j in range(3):
            kn[slot, i, 3 + j] -= ck * dfb[i, j]
            kn[slot, 3 + i, 3 + j] -= ck * dmom[i, j]
    if not rigid:
        return
    if has_mb:
        dxv_into(dmb, psi, mb, ca, ca1, cb, cb1)
    else:
        dmb.fill(0.0)
    sr, sf = w.m[6], w.m[7]  # not used above: free scratch
    skew_into(sr, r)
    skew_into(sf, ftot)
    for i in range(3):
        for j in range(3):
            kn[slot, 6 + i, 3 + j] -= ck * dfb[i, j]
    # rigid-body moment row: d(R x F_tot + M_A + C_AB M_B)
    for i in range(3):
        for j in range(3):
            kn[slot, 9 + i, j] += ck * sf[i, j]
            acc_ij = dmb[i, j]
            for k in range(3):
                acc_ij += sr[i, k] * dfb[k, j]
            kn[slot, 9 + i, 3 + j] -= ck * acc_ij


def _make_nodal(lumped):
    """The nodal kernel (``njit``) of :func:`nodal_terms`, with or without (``lumped``, a
    closure constant: Numba prunes the other branch) the lumped-mass terms."""

    def nodal(pos, crv, vel, crv_rate, acc, crv_acc, beta, beta_dot, g, lumped_node, lumped_mass,
              lumped_cg, lumped_inertia, dead, follower, inertia_mode, want_jac, ck, cc, cm,
              combined):
        nn = pos.shape[0]
        res = np.zeros((nn, 12))
        kn = np.zeros((nn, 12, 12))
        if combined:
            cn = kn
            mn = kn
        else:
            cn = np.zeros((nn, 12, 12))
            mn = np.zeros((nn, 12, 12))
        if lumped:
            v = np.empty(3)
            om = np.empty(3)
            vd = np.empty(3)
            omd = np.empty(3)
            for i in range(3):
                v[i] = beta[i]
                om[i] = beta[3 + i]
                vd[i] = beta_dot[i]
                omd[i] = beta_dot[3 + i]
            for k in range(lumped_node.shape[0]):
                n = lumped_node[k]
                res1 = np.zeros((1, 12))
                k1 = np.zeros((1, 12, 12))
                c1 = np.zeros((1, 12, 12))
                m1 = np.zeros((1, 12, 12))
                _lumped(k, 0, res1, k1, c1, m1, ck, cc, cm, pos, crv, vel, crv_rate, acc,
                        crv_acc, v, om, vd, omd, g, lumped_node, lumped_mass, lumped_cg,
                        lumped_inertia, inertia_mode, want_jac)
                for i in range(12):
                    res[n, i] += res1[0, i]
                    for j in range(12):
                        kn[n, i, j] += k1[0, i, j]
                        cn[n, i, j] += c1[0, i, j]
                        mn[n, i, j] += m1[0, i, j]
        work = new_work()
        rigid = np.bool_(True)
        for n in range(nn):
            if _has_load(dead, follower, n):
                # rigid rows as a plain bool (as the band kernel passes it): one specialisation
                _node_load(n, n, res, kn, ck, pos, crv, dead, follower, want_jac, rigid, work)
        return res, kn, cn, mn

    return njit(cache=True)(nodal)


_nodal_lumped = _make_nodal(True)
_nodal_loads = _make_nodal(False)


def nodal_terms(pos, crv, vel, crv_rate, acc, crv_acc, beta, beta_dot, g,
                lumped_node, lumped_mass, lumped_cg, lumped_inertia,
                dead, follower, inertia_mode, want_jac, ck=1.0, cc=1.0, cm=1.0, combined=False):
    """Residuals and tangents of lumped masses and applied nodal loads.

    Parameters
    ----------
    pos, crv, vel, crv_rate, acc, crv_acc, beta, beta_dot, g
        As :func:`element_terms`.
    lumped_node, lumped_mass, lumped_cg, lumped_inertia
        (nl,) int64 node, (nl,) kg, (nl, 3) offset in node frame (m), (nl, 3, 3) inertia at the
        node in the node frame (kg m^2).
    dead, follower
        (nn, 6) nodal loads: dead ``[F_A, M_A]`` (A frame) and follower ``[F_B, M_B]`` (node
        frame) (N, N m).
    inertia_mode, want_jac
        As :func:`element_terms` (lumped masses contribute only if ``inertia_mode > 0``).
    ck, cc, cm
        Weights of ``K``, ``C``, ``M`` in the accumulated tangents (1 each: the plain
        tangents).
    combined
        Accumulate the single matrix ``ck K + cc C + cm M`` (see Returns).

    Returns
    -------
    res, kn, cn, mn
        (nn, 12) and (nn, 12, 12): rows and columns are the node's 6 DOFs then the 6 rigid-body
        DOFs; with ``combined`` one array ``ck K + cc C + cm M`` is returned three times.

    Two kernels: with lumped masses (and ``inertia_mode > 0``) and without, which does not
    contain (and compile) the lumped-mass terms and their moving-frame inertial point kernel.
    """
    fn = _nodal_lumped if inertia_mode > 0 and lumped_node.shape[0] > 0 else _nodal_loads
    return fn(pos, crv, vel, crv_rate, acc, crv_acc, beta, beta_dot, g, lumped_node, lumped_mass,
              lumped_cg, lumped_inertia, dead, follower, inertia_mode, want_jac, float(ck),
              float(cc), float(cm), bool(combined))


@njit(cache=True)
def element_energy(conn, pos, crv, vel, crv_rate, beta, nk, dnk, wk, stiff, gamma0, kappa0,
                   nm, wm, mass, cg, inertia):
    """Strain and kinetic energy (J) of all elements with the quadrature of the residuals.

    Parameters
    ----------
    conn, pos, crv, vel, crv_rate, beta
        As :func:`element_terms` (accelerations do not enter).
    nk, dnk, wk, stiff, gamma0, kappa0
        Stiffness quadrature, as :func:`element_terms`.
    nm, wm, mass, cg, inertia
        Mass quadrature, as :func:`element_terms`.

    Returns
    -------
    strain, kinetic
        Energies (J); gravity and applied loads have no potential here.
    """
    ne, npe = conn.shape
    strain = 0.0
    kinetic = 0.0
    v = np.empty(3)
    om = np.empty(3)
    for i in range(3):
        v[i] = beta[i]
        om[i] = beta[3 + i]
    for e in range(ne):
        for q in range(nk.shape[0]):
            rp = np.zeros(3)
            ps = np.zeros(3)
            psp = np.zeros(3)
            for a in range(npe):
                for i in range(3):
                    rp[i] += dnk[e, q, a] * pos[conn[e, a], i]
                    ps[i] += nk[q, a] * crv[conn[e, a], i]
                    psp[i] += dnk[e, q, a] * crv[conn[e, a], i]
            gg = matTvec(xmat(ps, 0), rp)
            hh = matvec(xmat(ps, 1), psp)
            eps = np.empty(6)
            for i in range(3):
                eps[i] = gg[i] - gamma0[e, q, i]
                eps[3 + i] = hh[i] - kappa0[e, q, i]
            strain += 0.5 * wk[e, q] * np.sum(eps * matvec(stiff[e, q], eps))
        for q in range(nm.shape[0]):
            r = np.zeros(3)
            ps = np.zeros(3)
            rd = np.zeros(3)
            psd = np.zeros(3)
            for a in range(npe):
                na = nm[q, a]
                for i in range(3):
                    r[i] += na * pos[conn[e, a], i]
                    ps[i] += na * crv[conn[e, a], i]
                    rd[i] += na * vel[conn[e, a], i]
                    psd[i] += na * crv_rate[conn[e, a], i]
            kinetic += wm[e, q] * kinetic_density(r, ps, rd, psd, v, om, mass[e, q], cg[e, q],
                                                  inertia[e, q])
    return strain, kinetic


@njit(cache=True)
def element_strains(conn, pos, crv, dn_nodes, gamma0_nodes, kappa0_nodes):
    """Strains ``[gamma; kappa]`` (eq 3.9) at the nodes of every element.

    Parameters
    ----------
    conn
        (ne, npe) node indices.
    pos, crv
        (nn, 3) positions (m) and CRVs (rad).
    dn_nodes
        (ne, npe, npe) shape-function derivatives d/ds at each element node (1/m).
    gamma0_nodes, kappa0_nodes
        (ne, npe, 3) reference strains at the element nodes.

    Returns
    -------
    eps
        (ne, npe, 6) strains in the node frames (-, 1/m).
    """
    ne, npe = conn.shape
    out = np.zeros((ne, npe, 6))
    for e in range(ne):
        for k in range(npe):
            rp = np.zeros(3)
            psp = np.zeros(3)
            for a in range(npe):
                for i in range(3):
                    rp[i] += dn_nodes[e, k, a] * pos[conn[e, a], i]
                    psp[i] += dn_nodes[e, k, a] * crv[conn[e, a], i]
            ps = crv[conn[e, k]].copy()
            gg = matTvec(xmat(ps, 0), rp)
            hh = matvec(xmat(ps, 1), psp)
            for i in range(3):
                out[e, k, i] = gg[i] - gamma0_nodes[e, k, i]
                out[e, k, 3 + i] = hh[i] - kappa0_nodes[e, k, i]
    return out


# ---------------------------------------------------------------------------------------------
# assembly
