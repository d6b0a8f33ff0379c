"""Point kernels: strain-energy and inertial-force densities at one quadrature point (Numba).

Derivation (ours, from thesis eqs 3.9-3.24, Hesse's formulation)
----------------------------------------------------------------
Degrees of freedom are nodal positions ``R_i`` (A frame, m) and CRVs ``psi_i`` (rad), interpolated
with the Lagrange shape functions of the element (eq 3.23); ``(.)'`` is the derivative with respect
to the arc length s of the reference line.  ``C = C_BA(psi)``, ``T = T(psi)`` (see
:mod:`aeroctrl.beam.rotations`).

*Elastic forces.*  The strain energy per unit length is ``u = 1/2 eps^T S eps`` with
``eps = [gamma; kappa]``, ``gamma = C R' - gamma_0``, ``kappa = T psi' - kappa_0`` (eq 3.9) and the
6x6 cross-sectional stiffness ``S`` (eq 3.16), so ``delta U = delta eps^T [F; M]``.  At each
quadrature point we evaluate the gradient of ``u`` with respect to the point values
``z = (R', psi, psi')``::

    du/dR'   = C^T F
    du/dpsi  = (d(C R')/dpsi)^T F + A1(psi, psi')^T M        (eq 3.11, 3.12)
    du/dpsi' = T^T M

and, for the tangent, its Hessian ``B^T S B + G`` with ``B = d eps / dz`` and the geometric part
``G = d^2 (F . C R' + M . T psi') / dz^2`` at fixed ``F, M`` (second variations of ``C`` and ``T``,
closed forms in :mod:`~aeroctrl.beam.rotations`).  The elastic tangent is therefore symmetric.
The element vectors follow from ``R' = sum dN_a R_a`` etc.

*Inertial forces.*  Rather than differentiating the kinetic energy (eq 3.17) we use the equivalent
d'Alembert form of eq 3.21 for a rigid cross-section: with the inertial acceleration of the
reference point in A components (A translating with ``v``, rotating with ``omega``, both in A;
gravity ``g_A`` enters as a uniform field, i.e. as ``-g_A`` added to every acceleration)::

    a_A    = R'' + v_dot + omega_dot x R + 2 omega x R_dot + omega x v + omega x (omega x R) - g_A
    Omega  = T psi_dot + C omega                                          (eq 3.10)
    Omega_dot = T psi_ddot + A1(psi, psi_dot) psi_dot - (T psi_dot) x (C omega) + C omega_dot

the force and moment (about the reference point, B frame) per unit length that the section's
momenta ``P_B, H_B`` of eq 3.17 (mass matrix eq 3.18 with mass ``m``, centroid ``xi``, inertia
``J`` at the reference point) require are::

    f_B = m (C a_A + Omega_dot x xi + Omega x (Omega x xi))       (= P_dot + Omega x P)
    m_B = m xi x (C a_A) + J Omega_dot + Omega x J Omega          (= H_dot + Omega x H + V x P)

and their virtual work against ``delta R`` (A), ``delta Phi_B = T delta psi`` and the A-frame
virtual translation/rotation gives the generalised inertial forces::

    Q_R = C^T f_B,  Q_psi = T^T m_B,  Q_v = C^T f_B,  Q_omega = R x C^T f_B + C^T m_B.

Their exact Jacobians with respect to the point values of (R, psi), rates, accelerations, the
rigid-body velocities and their rates are assembled by the chain rule (3 x 30 Jacobians of
``a_A, Omega, Omega_dot``); they are the tangent stiffness, gyroscopic damping and mass of
eqs 3.30-3.31 (``K, C, M``), including the rigid-body couplings.

*Applied nodal loads.*  A dead force ``F_A`` and moment ``M_A`` (A frame) and a follower force
``F_B`` and moment ``M_B`` (node frame) do virtual work
``delta R . (F_A + C^T F_B) + delta psi . T^T (C M_A + M_B)`` (eq 3.20), plus the corresponding
rigid-body resultants about the A origin; their derivatives give the load stiffness.

The residual assembled from these is ``Q_inertial + Q_elastic - Q_applied`` (the equations of
motion, eq 3.24, are residual = 0); see :mod:`aeroctrl.beam.elements` for the element loops.

*Implementation.*  The ``*_into`` kernels write into caller-provided arrays and use a
:class:`Work` of scratch 3-vectors and 3x3 matrices allocated once per call, so that a point
costs no heap allocation (small allocations dominated the run time); the plain versions
allocate and are kept for tests and the less frequent paths.
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np
from numba import njit

from .._kernel_cache import activate as _keyed_kernel_cache
from .rotations import (
    coefficients_pair,
    cross,
    cross_into,
    dx_co,
    dx_into,
    dxtv_co,
    dxtv_into,
    dxv_co,
    dxv_into,
    hess_co,
    hess_into,
    hess_rows_into,
    matmul,
    matTmul,
    matTvec,
    matvec,
    mm3_into,
    mmt3_into,
    mtm3_into,
    mtv3_into,
    mv3_into,
    put,
    skew,
    skew_into,
    transpose3,
    xmat,
    xmat_co,
    xmat_into,
)

_keyed_kernel_cache()  # Numba imported: its keyed cache locator installed (even past import hooks)

Work = namedtuple("Work", ["m", "v", "b", "sb", "p9", "kp", "eps", "p6", "jp", "rows", "e"])
"""Scratch arrays: ``m`` (24, 3, 3) (``m[k]`` a 3x3 matrix), ``v`` (16, 3) (``v[k]`` a 3-vector),
``b``/``sb`` (6, 9), the outputs of the point kernels ``p9`` (9,), ``kp`` (9, 9), ``eps`` (6,),
``p6`` (6,), ``jp`` (6, 12), and for the element loops ``rows`` (6, 9) and ``e`` (9, 3) (the
point values interpolated from the nodes and a zero vector; the point kernels never touch
them).  The matrices and vectors are rows of one array each, not tuples of arrays, and all
are views of one array: one allocation for a work space, and a small value to pass to a kernel
(a tuple of 24 arrays is passed as their 168 fields)."""

_WORK_SIZES = (216, 48, 54, 54, 9, 81, 6, 6, 72, 54, 27)
_WORK_SIZE = sum(_WORK_SIZES)

NO_REFCOUNT = {"cache": True, "_nrt": False}
"""``njit`` options of the point kernels that work in a :class:`Work` and allocate nothing (and of
the frame-at-rest element kernel, the band scatter and the band LU that call them or work in
given arrays): Numba's reference counting off (their arrays are the caller's, borrowed for the
call).  With it on, each array taken out of the work space or passed on is an atomic increment
and decrement,
about 70 % of ``elastic_point_into``'s time (1.23 -> 0.34 us per residual, measured); the
arithmetic, and so every result, is the same.  Numba refuses an allocation written in such a
kernel itself, but not one inside a function it calls: an array a callee returns (``skew``,
``cross``, ``xmat``, ``.copy()``, fancy indexing) is then never freed (a leak per call), and
typing fails when the callee is first compiled there (an empty cache).  So these kernels, and
everything they call, only write into arrays they are given (the ``*_into`` helpers); a test
counts the runtime's allocations and frees around them."""


@njit(cache=True)
def new_work() -> Work:
    """A fresh :class:`Work`: views of one zeroed array (a single allocation)."""
    buf = np.zeros(_WORK_SIZE)
    parts = []
    k = 0
    for size in _WORK_SIZES:
        parts.append(buf[k:k + size])
        k += size
    return Work(parts[0].reshape((24, 3, 3)), parts[1].reshape((16, 3)),
                parts[2].reshape((6, 9)), parts[3].reshape((6, 9)), parts[4],
                parts[5].reshape((9, 9)), parts[6], parts[7], parts[8].reshape((6, 12)),
                parts[9].reshape((6, 9)), parts[10].reshape((9, 3)))


@njit(**NO_REFCOUNT)
def elastic_point_into(rp, psi, psip, s, gamma0, kappa0, jac, p, kp, eps, w):
    """Gradient and Hessian of the strain-energy density at one point, in place.

    Parameters
    ----------
    rp, psi, psip
        ``R'`` (3,) (-), ``psi`` (3,) (rad), ``psi'`` (3,) (rad/m).
    s
        Cross-sectional stiffness (6, 6) in the node frame (N, N m, N m^2).
    gamma0, kappa0
        Reference strains (3,) of eq 3.9.
    jac
        Whether to compute ``kp``.
    p, kp, eps
        Outputs: (9,) ``[du/dR', du/dpsi, du/dpsi']`` (N, N m, N m^2); (9, 9) its Jacobian with
        respect to ``(R', psi, psi')``; (6,) strains ``[gamma; kappa]``.
    w
        Scratch :class:`Work`.
    """
    ca, ca1, ca2, cb, cb1, cb2, ta, ta1, ta2, tb, tb1, tb2 = coefficients_pair(psi)
    cab, t, g1, g2 = w.m[0], w.m[1], w.m[2], w.m[3]
    xmat_into(cab, psi, ca, cb)
    xmat_into(t, psi, ta, tb)
    dxtv_into(g1, psi, rp, ca, ca1, cb, cb1)  # d gamma / d psi = d(C_BA R')/dpsi
    dxv_into(g2, psi, psip, ta, ta1, tb, tb1)  # d kappa / d psi = A1(psi, psi')
    gv, hv, f, mo = w.v[0], w.v[1], w.v[2], w.v[3]
    mtv3_into(gv, cab, rp)
    mv3_into(hv, t, psip)
    for i in range(3):
        eps[i] = gv[i] - gamma0[i]
        eps[3 + i] = hv[i] - kappa0[i]
    for i in range(3):
        fi = 0.0
        mi = 0.0
        for j in range(6):
            fi += s[i, j] * eps[j]
            mi += s[3 + i, j] * eps[j]
        f[i] = fi
        mo[i] = mi
    # p = B^T [F; M], B = [[C_BA, G1, 0], [0, G2, T]]
    for i in range(3):
        p[i] = cab[i, 0] * f[0] + cab[i, 1] * f[1] + cab[i, 2] * f[2]
        p[3 + i] = (g1[0, i] * f[0] + g1[1, i] * f[1] + g1[2, i] * f[2]
                    + g2[0, i] * mo[0] + g2[1, i] * mo[1] + g2[2, i] * mo[2])
        p[6 + i] = t[0, i] * mo[0] + t[1, i] * mo[1] + t[2, i] * mo[2]
    if not jac:
        return
    b, sb = w.b, w.sb
    for i in range(3):
        for j in range(3):
            b[i, j] = cab[j, i]
            b[i, 3 + j] = g1[i, j]
            b[i, 6 + j] = 0.0
            b[3 + i, j] = 0.0
            b[3 + i, 3 + j] = g2[i, j]
            b[3 + i, 6 + j] = t[i, j]
    for i in range(6):
        for j in range(9):
            acc = 0.0
            for k in range(6):
                acc += s[i, k] * b[k, j]
            sb[i, j] = acc
    for i in range(9):
        for j in range(9):
            acc = 0.0
            for k in range(6):
                acc += b[k, i] * sb[k, j]
            kp[i, j] = acc
    # geometric terms (F, M fixed)
    grp, gpp, h1, h2 = w.m[4], w.m[5], w.m[6], w.m[7]
    dxv_into(grp, psi, f, ca, ca1, cb, cb1)  # d(C_AB F)/dpsi = d(du/dR')/dpsi
    dxtv_into(gpp, psi, mo, ta, ta1, tb, tb1)  # d(T^T M)/dpsi
    hess_into(h1, psi, rp, f, ca, ca1, ca2, cb, cb1, cb2)
    hess_into(h2, psi, mo, psip, ta, ta1, ta2, tb, tb1, tb2)
    for i in range(3):
        for j in range(3):
            kp[i, 3 + j] += grp[i, j]
            kp[3 + j, i] += grp[i, j]
            kp[6 + i, 3 + j] += gpp[i, j]
            kp[3 + j, 6 + i] += gpp[i, j]
            kp[3 + i, 3 + j] += h1[i, j] + h2[i, j]


@njit(cache=True)
def inertial_point(r, psi, rd, psid, rdd, psidd, v, om, vd, omd, g, mass, xi, jmat, jac):
    """Generalised inertial (and gravity) forces at one point and their Jacobians.

    Parameters
    ----------
    r, psi
        Position (3,) in A (m) and CRV (3,) (rad).
    rd, psid, rdd, psidd
        Their first (m/s, rad/s) and second (m/s^2, rad/s^2) time derivatives (3,).
    v, om, vd, omd
        A-frame velocity (m/s), angular velocity (rad/s) and their rates (3,), A components.
    g
        Gravitational acceleration (3,) in A components (m/s^2).
    mass, xi, jmat
        Mass per length (kg/m), centroid offset (3,) and inertia (3, 3) at the reference point
        in the node frame (m, kg m) -- or a lumped mass (kg, m, kg m^2).
    jac
        Whether to compute the Jacobian.

    Returns
    -------
    p
        (12,) ``[Q_R, Q_psi, Q_v, Q_omega]`` per unit length (N/m, N m/m).
    jp
        (12, 30) Jacobian with respect to
        ``[R, psi, R_dot, psi_dot, R_ddot, psi_ddot, v, omega, v_dot, omega_dot]``.
    """
    ca, ca1, ca2, cb, cb1, cb2, ta, ta1, ta2, tb, tb1, tb2 = coefficients_pair(psi)
    cab = xmat_co(psi, ca, cb)
    cba = transpose3(cab)
    t = xmat_co(psi, ta, tb)
    # acceleration of the reference point, A components
    a = (rdd + vd + cross(omd, r) + 2.0 * cross(om, rd) + cross(om, v)
         + cross(om, cross(om, r)) - g)
    ab = matvec(cba, a)
    opsi = matvec(t, psid)
    w = matvec(cba, om)
    omg = opsi + w
    a1d = dxv_co(psi, psid, ta, ta1, tb, tb1)
    omgd = matvec(t, psidd) + matvec(a1d, psid) - cross(opsi, w) + matvec(cba, omd)
    oxi = cross(omg, xi)
    f = mass * (ab + cross(omgd, xi) + cross(omg, oxi))
    jo = matvec(jmat, omg)
    mm = mass * cross(xi, ab) + matvec(jmat, omgd) + cross(omg, jo)
    p_r = matvec(cab, f)
    p_p = matTvec(t, mm)
    p_o = cross(r, p_r) + matvec(cab, mm)
    p = np.empty(12)
    for i in range(3):
        p[i] = p_r[i]
        p[3 + i] = p_p[i]
        p[6 + i] = p_r[i]
        p[9 + i] = p_o[i]
    jp = np.zeros((12, 30))
    if not jac:
        return p, jp
    eye = np.eye(3)
    # d a / d z  (3 x 30)
    da = np.zeros((3, 30))
    so = skew(om)
    put(da, 0, 0, skew(omd) + matmul(so, so), 1.0)
    put(da, 0, 6, so, 2.0)
    put(da, 0, 12, eye, 1.0)
    put(da, 0, 18, so, 1.0)
    orr = om[0] * r[0] + om[1] * r[1] + om[2] * r[2]
    dww = -2.0 * skew(rd) - skew(v)
    for i in range(3):
        for j in range(3):
            dww[i, j] += om[i] * r[j] - 2.0 * r[i] * om[j]
        dww[i, i] += orr
    put(da, 0, 21, dww, 1.0)
    put(da, 0, 24, eye, 1.0)
    put(da, 0, 27, skew(r), -1.0)
    # d(C a)/dz
    dab = matmul(cba, da)
    put(dab, 0, 3, dxtv_co(psi, a, ca, ca1, cb, cb1), 1.0)
    # d Omega / dz
    dom = np.zeros((3, 30))
    dw_psi = dxtv_co(psi, om, ca, ca1, cb, cb1)
    put(dom, 0, 3, a1d + dw_psi, 1.0)
    put(dom, 0, 9, t, 1.0)
    put(dom, 0, 21, cba, 1.0)
    # d Omega_dot / dz
    domd = np.zeros((3, 30))
    hrow = np.zeros((3, 3))
    e = np.zeros(3)
    for i in range(3):
        for j in range(3):
            e[j] = 0.0
        e[i] = 1.0
        hv = matvec(hess_co(psi, e, psid, ta, ta1, ta2, tb, tb1, tb2), psid)
        for j in range(3):
            hrow[i, j] = hv[j]
    sw = skew(w)
    sop = skew(opsi)
    put(domd, 0, 3, dxv_co(psi, psidd, ta, ta1, tb, tb1) + hrow + matmul(sw, a1d)
        - matmul(sop, dw_psi) + dxtv_co(psi, omd, ca, ca1, cb, cb1), 1.0)
    put(domd, 0, 9, a1d + dx_co(psi, psid, ta, ta1, tb, tb1) + matmul(sw, t), 1.0)
    put(domd, 0, 15, t, 1.0)
    put(domd, 0, 21, matmul(sop, cba), -1.0)
    put(domd, 0, 27, cba, 1.0)
    # d f / dz
    sxi = skew(xi)
    oxx = omg[0] * xi[0] + omg[1] * xi[1] + omg[2] * xi[2]
    dtrip = np.zeros((3, 3))  # d(Omega x (Omega x xi))/dOmega
    for i in range(3):
        for j in range(3):
            dtrip[i, j] = omg[i] * xi[j] - 2.0 * xi[i] * omg[j]
        dtrip[i, i] += oxx
    df = mass * (dab - matmul(sxi, domd) + matmul(dtrip, dom))
    dm = (mass * matmul(sxi, dab) + matmul(jmat, domd)
          + matmul(matmul(skew(omg), jmat) - skew(jo), dom))
    # outputs
    dpr = matmul(cab, df)
    put(dpr, 0, 3, dxv_co(psi, f, ca, ca1, cb, cb1), 1.0)
    dpp = matTmul(t, dm)
    put(dpp, 0, 3, dxtv_co(psi, mm, ta, ta1, tb, tb1), 1.0)
    dpo = matmul(skew(r), dpr) + matmul(cab, dm)
    put(dpo, 0, 0, skew(p_r), -1.0)
    put(dpo, 0, 3, dxv_co(psi, mm, ca, ca1, cb, cb1), 1.0)
    put(jp, 0, 0, dpr, 1.0)
    put(jp, 3, 0, dpp, 1.0)
    put(jp, 6, 0, dpr, 1.0)
    put(jp, 9, 0, dpo, 1.0)
    return p, jp


@njit(**NO_REFCOUNT)
def inertial_point_fixed_into(psi, psid, rdd, psidd, g, mass, xi, jmat, jac, p, jp, w):
    """:func:`inertial_point` for a fixed A frame (``v = omega = 0``), in place.

    Then ``a_A = R'' - g_A``, ``Omega = T psi_dot`` and
    ``Omega_dot = T psi_ddot + A1(psi, psi_dot) psi_dot`` do not depend on ``R`` or ``R_dot``, and
    the Jacobian has four 3x3 column blocks, computed directly.

    Parameters
    ----------
    psi, psid, rdd, psidd, g, mass, xi, jmat, jac
        As :func:`inertial_point`.
    p, jp
        Outputs: (6,) ``[Q_R, Q_psi]``; (6, 12) Jacobian with respect to
        ``[psi, psi_dot, R_ddot, psi_ddot]``.
    w
        Scratch :class:`Work`.
    """
    ca, ca1, ca2, cb, cb1, cb2, ta, ta1, ta2, tb, tb1, tb2 = coefficients_pair(psi)
    m_ = w.m
    v_ = w.v
    cab, t, a1d = m_[0], m_[1], m_[2]
    xmat_into(cab, psi, ca, cb)
    xmat_into(t, psi, ta, tb)
    dxv_into(a1d, psi, psid, ta, ta1, tb, tb1)
    a, ab, omg, omgd, tmp, oxi, f, jo, mm = v_[0], v_[1], v_[2], v_[3], v_[4], v_[5], v_[6], \
        v_[7], v_[8]
    t1, t2, t3 = v_[9], v_[10], v_[11]
    for i in range(3):
        a[i] = rdd[i] - g[i]
    mtv3_into(ab, cab, a)
    mv3_into(omg, t, psid)
    mv3_into(omgd, t, psidd)
    mv3_into(tmp, a1d, psid)
    for i in range(3):
        omgd[i] += tmp[i]
    cross_into(oxi, omg, xi)
    cross_into(t1, omgd, xi)
    cross_into(t2, omg, oxi)
    for i in range(3):
        f[i] = mass * (ab[i] + t1[i] + t2[i])
    mv3_into(jo, jmat, omg)
    cross_into(t1, xi, ab)
    mv3_into(t2, jmat, omgd)
    cross_into(t3, omg, jo)
    for i in range(3):
        mm[i] = mass * t1[i] + t2[i] + t3[i]
    mv3_into(t1, cab, f)
    mtv3_into(t2, t, mm)
    for i in range(3):
        p[i] = t1[i]
        p[3 + i] = t2[i]
    if not jac:
        return
    ga, dp, dd, sxi, dtrip, wm, s1, s2 = m_[3], m_[4], m_[5], m_[6], m_[7], m_[8], m_[9], m_[10]
    x1, x2, x3 = m_[11], m_[12], m_[13]
    dxtv_into(ga, psi, a, ca, ca1, cb, cb1)  # d(C_BA a)/dpsi
    hess_rows_into(dp, psi, psid, psid, ta, ta1, ta2, tb, tb1, tb2)
    dxv_into(x1, psi, psidd, ta, ta1, tb, tb1)
    dx_into(dd, psi, psid, ta, ta1, tb, tb1)
    for i in range(3):
        for j in range(3):
            dp[i, j] += x1[i, j]  # d Omega_dot / dpsi
            dd[i, j] += a1d[i, j]  # d Omega_dot / dpsi_dot
    skew_into(sxi, xi)
    oxx = omg[0] * xi[0] + omg[1] * xi[1] + omg[2] * xi[2]
    for i in range(3):
        for j in range(3):
            dtrip[i, j] = omg[i] * xi[j] - 2.0 * xi[i] * omg[j]  # d(Omega x (Omega x xi))
        dtrip[i, i] += oxx
    skew_into(s1, omg)
    mm3_into(wm, s1, jmat)
    skew_into(s2, jo)
    for i in range(3):
        for j in range(3):
            wm[i, j] -= s2[i, j]  # d(Omega x J Omega)/dOmega
    # force blocks f_psi, f_psid, f_psidd (f_Rdd = m C_BA) and moment blocks
    fp, fd, fs = m_[14], m_[15], m_[16]
    mp, md, mr, ms = m_[17], m_[18], m_[19], m_[20]
    mm3_into(x1, sxi, dp)
    mm3_into(x2, dtrip, a1d)
    for i in range(3):
        for j in range(3):
            fp[i, j] = mass * (ga[i, j] - x1[i, j] + x2[i, j])
    mm3_into(x1, dtrip, t)
    mm3_into(x2, sxi, dd)
    for i in range(3):
        for j in range(3):
            fd[i, j] = mass * (x1[i, j] - x2[i, j])
    mm3_into(fs, sxi, t)
    mm3_into(x1, sxi, ga)
    mm3_into(x2, jmat, dp)
    mm3_into(x3, wm, a1d)
    for i in range(3):
        for j in range(3):
            fs[i, j] *= -mass
            mp[i, j] = mass * x1[i, j] + x2[i, j] + x3[i, j]
    mm3_into(x1, jmat, dd)
    mm3_into(x2, wm, t)
    mmt3_into(mr, sxi, cab)
    mm3_into(ms, jmat, t)
    for i in range(3):
        for j in range(3):
            md[i, j] = x1[i, j] + x2[i, j]
            mr[i, j] *= mass
    # rows: Q_R = C_AB f (+ d(C_AB)/dpsi f), Q_psi = T^T m (+ d(T^T)/dpsi m)
    o1, o2 = m_[21], m_[22]
    mm3_into(o1, cab, fp)
    dxv_into(o2, psi, f, ca, ca1, cb, cb1)
    for i in range(3):
        for j in range(3):
            jp[i, j] = o1[i, j] + o2[i, j]
    mm3_into(o1, cab, fd)
    mm3_into(o2, cab, fs)
    for i in range(3):
        for j in range(3):
            jp[i, 3 + j] = o1[i, j]
            jp[i, 6 + j] = mass if i == j else 0.0  # C_AB m C_BA = m I
            jp[i, 9 + j] = o2[i, j]
    mtm3_into(o1, t, mp)
    dxtv_into(o2, psi, mm, ta, ta1, tb, tb1)
    for i in range(3):
        for j in range(3):
            jp[3 + i, j] = o1[i, j] + o2[i, j]
    mtm3_into(o1, t, md)
    mtm3_into(o2, t, mr)
    mtm3_into(x1, t, ms)
    for i in range(3):
        for j in range(3):
            jp[3 + i, 3 + j] = o1[i, j]
            jp[3 + i, 6 + j] = o2[i, j]
            jp[3 + i, 9 + j] = x1[i, j]


@njit(cache=True)
def kinetic_density(r, psi, rd, psid, v, om, mass, xi, jmat):
    """Kinetic energy per unit length (J/m) ``1/2 [V; Omega]^T M_cs [V; Omega]``, eqs 3.10, 3.17.

    Parameters
    ----------
    r, psi
        Position (3,) in A (m) and CRV (3,) (rad).
    rd, psid
        Their rates (3,) (m/s, rad/s).
    v, om
        A-frame velocity (m/s) and angular velocity (rad/s) (3,), A components.
    mass, xi, jmat
        Mass per length (kg/m), centroid offset (3,) (m) and inertia (3, 3) (kg m) at the
        reference point in the node frame -- or a lumped mass (kg, m, kg m^2; then J).
    """
    cab = xmat(psi, 0)
    vb = matTvec(cab, rd + v + cross(om, r))
    omg = matvec(xmat(psi, 1), psid) + matTvec(cab, om)
    oxi = cross(omg, xi)
    vcg = vb + oxi
    return 0.5 * mass * np.sum(vcg * vcg) + 0.5 * np.sum(omg * matvec(jmat, omg)) - 0.5 * mass * (
        np.sum(oxi * oxi))


# ---------------------------------------------------------------------------------------------
# element and nodal kernels
