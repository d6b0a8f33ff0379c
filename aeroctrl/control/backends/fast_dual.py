"""The dual active-set iteration of the ``fast`` backend (:mod:`aeroctrl.control.backends.fast`).

On the least-distance problem ``min 1/2 |w|^2, l - A v_unc <= M w <= u - A v_unc`` (Goldfarb-Idnani
in range space): the multipliers of the working set solve ``G_WW lambda = -b_W`` through an
LDL' factor (:mod:`~aeroctrl.control.backends.ldl`) updated by one row when a constraint is
added and by a rank-one update when one is removed; the primal slack of every constraint is
``G[:, W] lambda``; linearly dependent additions take the dual step along the null direction
(and report infeasibility if it is unbounded). A warm start is the previous working set
shifted one step, first offered to the primal check of a structured set
(:func:`~aeroctrl.control.backends.fast_primal._primal_check`).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..._kernel_cache import activate as _keyed_kernel_cache
from .fast_layout import (
    _F_G,
    _F_TOL,
    _I_FWD,
    _IW_NW,
    _IW_PRIMAL,
    _IW_W,
    _W_BL,
    _W_BU,
    _W_C,
    _W_DF,
    _W_LAM,
    _W_LF,
    _W_LST,
    _W_MW,
    _W_Z,
)
from .fast_primal import _primal_check
from .ldl import _append, _remove, _solve_ldl, _solve_ldl_back

_keyed_kernel_cache()  # Numba imported: its keyed cache locator installed (even past import hooks)


@njit(cache=True)
def _dual_active_set(fd, idd, fw, iw, nv, nc, maxit, warm, advance):
    """The dual active-set iteration on the LDP; returns (status, iterations)."""
    g = fd[idd[_F_G]:idd[_F_G] + nc * nc]
    tol = fd[idd[_F_TOL]:idd[_F_TOL] + 3]
    primal_tol, dual_tol, sing_tol = tol[0], tol[1], tol[2]
    bwd = idd[idd[_I_FWD]:idd[_I_FWD] + nc]
    lam = fw[idd[_W_LAM]:idd[_W_LAM] + nv + 1]
    lst = fw[idd[_W_LST]:idd[_W_LST] + nv + 1]
    mw = fw[idd[_W_MW]:idd[_W_MW] + nc]
    bl = fw[idd[_W_BL]:idd[_W_BL] + nc]
    bu = fw[idd[_W_BU]:idd[_W_BU] + nc]
    lf = fw[idd[_W_LF]:idd[_W_LF] + (nv + 1) * (nv + 1)].reshape(nv + 1, nv + 1)
    df = fw[idd[_W_DF]:idd[_W_DF] + nv + 1]
    z = fw[idd[_W_Z]:idd[_W_Z] + nv + 1]
    cc = fw[idd[_W_C]:idd[_W_C] + nv + 1]
    wset = iw[_IW_W:_IW_W + nv + 1]
    sgn = iw[_IW_W + nv + 1:_IW_W + 2 * (nv + 1)]
    inw = iw[_IW_W + 2 * (nv + 1):_IW_W + 2 * (nv + 1) + nc]
    oldw = iw[_IW_W + 2 * (nv + 1) + nc:_IW_W + 3 * (nv + 1) + nc]
    olds = iw[_IW_W + 3 * (nv + 1) + nc:_IW_W + 4 * (nv + 1) + nc]

    # working set to start from: the previous one shifted one step (new row k takes the
    # status of old row src[k]; a last-step row with no source keeps that of the old last
    # step), or empty
    nold = iw[_IW_NW] if warm else 0
    for k in range(nc):
        inw[k] = 0
    for i in range(nold):
        inw[wset[i]] = sgn[i]  # old membership and sign
    nw = 0
    if nold > 0:
        for k in range(nc):
            src = k
            if advance:
                src = bwd[k] if bwd[k] >= 0 else k
            sk = inw[src]
            if sk == 0:
                continue
            oldw[nw] = k
            olds[nw] = sk
            nw += 1
            if nw >= nv:
                break
    ncand = nw
    iw[_IW_PRIMAL] = 0
    if ncand > 0:
        nfix, ncand = _primal_check(fd, idd, fw, iw, nv, nc, ncand, primal_tol, dual_tol)
        if nfix > 0:
            iw[_IW_NW] = nfix
            iw[_IW_PRIMAL] = 1
            return 0, 1
    for k in range(nc):
        inw[k] = -1
    nw = 0
    for i in range(ncand):
        k = oldw[i]
        sk = olds[i]
        if (sk > 0 and not np.isfinite(bu[k])) or (sk < 0 and not np.isfinite(bl[k])):
            continue
        if nw >= nv:
            break
        piv = _append(lf, df, nw, g, wset, sgn, k, sk, z, nc)
        if piv <= sing_tol * g[k * nc + k]:
            continue
        df[nw] = piv
        wset[nw] = k
        sgn[nw] = sk
        inw[k] = nw
        lam[nw] = 0.0
        nw += 1

    it = 0
    status = 1
    while it < maxit:
        it += 1
        # full step: G~_WW lambda* = -d~_W
        for i in range(nw):
            k = wset[i]
            z[i] = -bu[k] if sgn[i] > 0 else bl[k]
        _solve_ldl(lf, df, nw, z, lst)
        big = 1.0
        for i in range(nw):
            if abs(lst[i]) > big:
                big = abs(lst[i])
        jblock = -1
        alpha = 1.0
        for i in range(nw):
            if lst[i] < -dual_tol * big:
                step = lam[i] / (lam[i] - lst[i])
                if step < alpha or jblock < 0:
                    alpha = step
                    jblock = i
        if jblock >= 0:
            # partial step and remove the blocking constraint
            for i in range(nw):
                lam[i] += alpha * (lst[i] - lam[i])
            _remove(lf, df, nw, jblock, wset, sgn, lam, inw)
            nw -= 1
            continue
        for i in range(nw):
            lam[i] = lst[i]
        # primal slacks M w = -G[:, W] S lambda of every constraint
        for k in range(nc):
            mw[k] = 0.0
        for i in range(nw):
            f = -sgn[i] * lam[i]
            grow = g[wset[i] * nc:wset[i] * nc + nc]
            for k in range(nc):
                mw[k] += f * grow[k]
        worst = primal_tol
        kadd = -1
        sadd = 0
        for k in range(nc):
            if inw[k] >= 0:
                continue
            vu = mw[k] - bu[k]
            vl = bl[k] - mw[k]
            if vu > worst:
                worst = vu
                kadd = k
                sadd = 1
            if vl > worst:
                worst = vl
                kadd = k
                sadd = -1
        if kadd < 0:
            status = 0
            break
        # add the most violated constraint; a dependent one takes the null-direction step
        lam_new = 0.0
        while True:
            piv = _append(lf, df, nw, g, wset, sgn, kadd, sadd, z, nc)
            if piv > sing_tol * g[kadd * nc + kadd] and nw < nv:
                break
            for i in range(nw):
                cc[i] = z[i]
            _solve_ldl_back(lf, df, nw, cc)
            jblock = -1
            alpha = 0.0
            for i in range(nw):
                if cc[i] > 0.0:
                    step = lam[i] / cc[i]
                    if jblock < 0 or step < alpha:
                        alpha = step
                        jblock = i
            if jblock < 0:
                status = 2
                break
            for i in range(nw):
                lam[i] -= alpha * cc[i]
            lam_new += alpha
            _remove(lf, df, nw, jblock, wset, sgn, lam, inw)
            nw -= 1
        if status == 2:
            break
        df[nw] = piv
        wset[nw] = kadd
        sgn[nw] = sadd
        inw[kadd] = nw
        lam[nw] = lam_new
        nw += 1
    iw[_IW_NW] = nw if status == 0 else 0
    return status, it
