"""The primal check of a structured warm start of the ``fast`` backend.

A shifted working set of *structured* rows only -- simple bounds ``v_i`` and pairs
``v_i - v_j`` -- that leaves fewer degrees of freedom than it has rows is solved in the primal
(see :mod:`aeroctrl.control.backends.fast`, "Warm start"): the active rows form a forest on the
variables whose pinned trees are fixed by propagation along the rate rows, the free trees'
values take one Cholesky factor of the reduced Hessian, and the multipliers a back
substitution along each tree; a few primal-dual active-set corrections follow, and the set is
accepted only with the full KKT certificate. A correction that pins a free tree (a simple bound
added) or frees a pinned one (its pin dropped) changes the reduced Hessian by one row and
column: the next attempt updates the factor (:func:`_cholesky_delete`,
:func:`_cholesky_insert`, ``O(f^2)``) instead of factoring again (``O(f^3)``).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..._kernel_cache import activate as _keyed_kernel_cache
from .fast_layout import (
    _F_AM,
    _F_BC,
    _F_H,
    _I_BVAR,
    _I_BVAR2,
    _I_VPTR,
    _I_VROWS,
    _IW_W,
    _PRIMAL_TRIES,
    _W_BL,
    _W_BU,
    _W_D,
    _W_HFF,
    _W_LAM,
    _W_LST,
    _W_SC,
    _W_Z,
)
from .ldl import _FM

_keyed_kernel_cache()  # Numba imported: its keyed cache locator installed (even past import hooks)


@njit(cache=True, fastmath=_FM)
def _cholesky_delete(lf, n, a):
    """Turn the lower Cholesky factor ``L`` (row-major, ``n x n``, stride ``n``, in ``lf``) of
    ``M`` into that of ``M`` without row and column ``a`` (stride ``n - 1``, in place).

    Rows above ``a`` are unchanged; the trailing block ``L22`` takes the rank-one update
    ``L22 L22' + l l'`` with ``l`` the deleted column below the diagonal (``O((n - a)^2)``
    rotations), then the rows and columns are packed to the smaller stride (every element
    moves to a lower address, so a forward copy is safe). ``lf`` needs ``n (n + 1)`` entries
    (the column ``l`` is kept past the factor)."""
    m = n - a - 1
    x = lf[n * n:n * n + m]
    for t in range(m):
        x[t] = lf[(a + 1 + t) * n + a]
    base = (a + 1) * n + a + 1  # L22[k, l] = lf[base + k n + l]
    for k in range(m):
        lkk = lf[base + k * n + k]
        r = np.sqrt(lkk * lkk + x[k] * x[k])
        c = r / lkk
        s = x[k] / lkk
        lf[base + k * n + k] = r
        for i in range(k + 1, m):
            lik = (lf[base + i * n + k] + s * x[i]) / c
            lf[base + i * n + k] = lik
            x[i] = c * x[i] - s * lik
    for i in range(n - 1):  # pack: new (i, j) <- old (i + (i >= a), j + (j >= a))
        io = i + 1 if i >= a else i
        for j in range(i + 1):
            jo = j + 1 if j >= a else j
            lf[i * (n - 1) + j] = lf[io * n + jo]


@njit(cache=True, fastmath=_FM)
def _cholesky_insert(lf, n, a, b):
    """Turn the lower Cholesky factor ``L`` (row-major, ``n x n``, stride ``n``, in ``lf``) of
    ``M`` into that of ``M'``, ``M`` with a row and column inserted at ``a`` (``b``, ``n + 1``
    entries, is that column of ``M'``; stride ``n + 1``, in place). Returns ``False`` if the new
    pivot or a downdated one is not positive (``M'`` not numerically positive definite).

    The rows and columns move to their new places (every element to a higher address, so a
    backward copy is safe); rows above ``a`` are unchanged; the new row is a forward
    substitution ``L11 l = b_1``, its pivot ``sqrt(b_a - l'l)``, the new column below it
    ``(b_2 - L21 l) / pivot``, and the trailing block ``L22`` takes the rank-one downdate
    ``L22 L22' - c c'`` with ``c`` that column: ``O(n^2)``. ``lf`` needs ``(n + 1)^2 + n``
    entries (the column ``c`` is kept past the factor)."""
    m = n + 1
    for i in range(n - 1, -1, -1):  # unpack: new (i + (i >= a), j + (j >= a)) <- old (i, j)
        inew = i + 1 if i >= a else i
        for j in range(i, -1, -1):
            jnew = j + 1 if j >= a else j
            lf[inew * m + jnew] = lf[i * n + j]
    ra = lf[a * m:a * m + m]
    piv = b[a]
    for j in range(a):
        rj = lf[j * m:j * m + m]
        v = b[j]
        for e in range(j):
            v -= ra[e] * rj[e]
        v /= rj[j]
        ra[j] = v
        piv -= v * v
    if piv <= 0.0:
        return False
    piv = np.sqrt(piv)
    ra[a] = piv
    t = m - a - 1
    x = lf[m * m:m * m + t]
    for q in range(t):
        i = a + 1 + q
        ri = lf[i * m:i * m + m]
        v = b[i]
        for e in range(a):
            v -= ri[e] * ra[e]
        v /= piv
        ri[a] = v
        x[q] = v
    base = (a + 1) * m + a + 1  # L22[k, l] = lf[base + k m + l]
    for k in range(t):
        lkk = lf[base + k * m + k]
        r2 = lkk * lkk - x[k] * x[k]
        if r2 <= 0.0:
            return False
        r = np.sqrt(r2)
        c = r / lkk
        s = x[k] / lkk
        lf[base + k * m + k] = r
        for i in range(k + 1, t):
            lik = (lf[base + i * m + k] - s * x[i]) / c
            lf[base + i * m + k] = lik
            x[i] = c * x[i] - s * lik
    return True


@njit(cache=True, fastmath=_FM)
def _cholesky_factor(lf, n):
    """Lower Cholesky factor, in place, of the symmetric ``n x n`` matrix whose lower triangle
    is in ``lf`` (row-major, stride ``n``); the upper triangle is neither read nor written.
    Returns ``False`` at a pivot that is not positive (the matrix not numerically positive
    definite).

    Right-looking (outer-product) order: after pivot ``k`` the column below it is copied to
    ``lf[n n:n n + n - k - 1]`` (``lf`` needs ``n (n + 1)`` entries) and every later row ``i``
    takes ``L[i, k+1:i+1] -= L[i, k] L[k+1:i+1, k]``, an update of contiguous entries with no
    dependency between them. The left-looking order (one dot product per entry, ``O(n^3 / 6)``
    multiply-adds in dependent chains of average length ``n / 3``) is latency-bound on short
    rows: 1.3-1.6x slower here for ``n = 20-99`` (same operation count, the same factor to
    round-off)."""
    x = lf[n * n:n * n + n]
    for k in range(n):
        piv = lf[k * n + k]
        if not piv > 0.0:
            return False
        piv = np.sqrt(piv)
        lf[k * n + k] = piv
        m = n - k - 1
        for q in range(m):
            i = k + 1 + q
            lik = lf[i * n + k] / piv
            lf[i * n + k] = lik
            x[q] = lik
        for q in range(m):
            i = k + 1 + q
            ri = lf[i * n + k + 1:i * n + i + 1]
            f = x[q]
            for p in range(q + 1):
                ri[p] -= f * x[p]
    return True


@njit(cache=True, fastmath=_FM)
def _primal_check(fd, idd, fw, iw, nv, nc, ncand, primal_tol, dual_tol):
    """Solve from the warm-start working set (``oldW``/``oldS``, ``ncand`` rows) in the primal
    when every row of it is *structured* -- a simple bound ``c v_i`` or a pair ``c v_i + c'
    v_j`` (the input bounds and the input-rate bounds ``u_i - u_(i-1)``; the first rate row,
    about the parameter ``u_prev``, is a simple bound) -- and it leaves fewer degrees of freedom
    than it has rows.

    The active rows form a graph on the variables: a pair row is an edge, a simple bound a
    pin. A working set whose graph is a forest with at most one pin per tree is linearly
    independent, and fixes ``d = v - v_unc`` of a pinned tree completely (propagated from the
    pin along the edges, breadth first) and of a free tree up to one value (``d_i = s_i r +
    o_i``): the KKT point is one Cholesky factor of the reduced Hessian ``N' H N`` of the free
    trees (``O(f^3)``, ``f`` trees; ``N`` the +-1 pattern of the trees), where the dual factor
    would cost ``O(|W|^3)``. The multipliers ``A_W' S lambda = -H d`` are then a back
    substitution from the leaves of each tree towards its pin. If a row outside the set is
    violated it is added, if a multiplier is negative the most negative is dropped, and the
    set is solved again (a primal-dual active-set step), at most ``_PRIMAL_TRIES`` times. A set
    is accepted only with the full KKT certificate -- every constraint within ``primal_tol``,
    every multiplier non-negative -- so the result is the exact solution: it is written as the
    solution's working set with its multipliers and its size returned (with the candidate
    count). Otherwise (a general row, a cycle, two pins on a tree, a non-positive pivot) -1,
    and the dual iteration proceeds from the candidate list as modified here."""
    hm = fd[idd[_F_H]:idd[_F_H] + nv * nv]
    am = fd[idd[_F_AM]:idd[_F_AM] + nc * nv]
    bvar = idd[idd[_I_BVAR]:idd[_I_BVAR] + nc]
    bvar2 = idd[idd[_I_BVAR2]:idd[_I_BVAR2] + nc]
    bc1 = fd[idd[_F_BC]:idd[_F_BC] + nc]
    bc2 = fd[idd[_F_BC] + nc:idd[_F_BC] + 2 * nc]
    vptr = idd[idd[_I_VPTR]:idd[_I_VPTR] + nv + 1]
    vrows = idd[idd[_I_VROWS]:]
    bl = fw[idd[_W_BL]:idd[_W_BL] + nc]
    bu = fw[idd[_W_BU]:idd[_W_BU] + nc]
    lam = fw[idd[_W_LAM]:idd[_W_LAM] + nv + 1]
    bnd = fw[idd[_W_LST]:idd[_W_LST] + nv + 1]
    hff = fw[idd[_W_HFF]:idd[_W_HFF] + nv * nv]
    d = fw[idd[_W_D]:idd[_W_D] + nv]
    sc = fw[idd[_W_SC]:idd[_W_SC] + nv]
    z = fw[idd[_W_Z]:idd[_W_Z] + nv + 1]
    wset = iw[_IW_W:_IW_W + nv + 1]
    sgn = iw[_IW_W + nv + 1:_IW_W + 2 * (nv + 1)]
    pos = iw[_IW_W + 2 * (nv + 1):_IW_W + 2 * (nv + 1) + nc]  # the dual's inW, free here
    base = _IW_W + 2 * (nv + 1) + nc
    oldw = iw[base:base + nv + 1]
    olds = iw[base + nv + 1:base + 2 * (nv + 1)]
    base += 2 * (nv + 1)
    comp = iw[base:base + nv]
    par = iw[base + nv:base + 2 * nv]
    order = iw[base + 2 * nv:base + 3 * nv]
    fst = iw[base + 3 * nv:base + 4 * nv + 1]
    # the previous attempt's change to the free trees, when its factor can be updated: a
    # simple bound added on a free tree (mode 1, that tree pinned: ``drop`` its index) or a
    # pin dropped (mode 2, its tree freed: ``freed`` a variable of it)
    mode = 0
    drop = -1
    freed = -1
    nf_prev = -1
    for _attempt in range(_PRIMAL_TRIES):
        for k in range(nc):
            pos[k] = -1
        nset = 0
        for t in range(ncand):
            k = oldw[t]
            if bvar[k] < 0:
                return -1, ncand
            b = bu[k] if olds[t] > 0 else bl[k]
            if not np.isfinite(b):
                continue
            pos[k] = t
            bnd[t] = b
            nset += 1
        for i in range(nv):
            comp[i] = -1
        # trees with a pin first, grown from the pin; then the free trees
        nord = 0
        ncomp = 0
        nfree = 0
        for sweep in range(2):
            nroot = ncand if sweep == 0 else nv
            for q in range(nroot):
                if sweep == 0:
                    k = oldw[q]
                    if pos[k] != q or bvar2[k] >= 0:
                        continue
                    root = bvar[k]
                    if comp[root] >= 0:
                        return -1, ncand  # a second pin on a tree
                    d[root] = bnd[q] / bc1[k]
                    sc[root] = 0.0
                    par[root] = k
                else:
                    root = q
                    if comp[root] >= 0:
                        continue
                    fst[nfree] = nord
                    nfree += 1
                    d[root] = 0.0
                    sc[root] = 1.0
                    par[root] = -1
                comp[root] = ncomp
                head = nord
                order[nord] = root
                nord += 1
                while head < nord:
                    j = order[head]
                    head += 1
                    for p in range(vptr[j], vptr[j + 1]):
                        k = vrows[p]
                        t = pos[k]
                        if t < 0 or k == par[j]:
                            continue
                        if bvar2[k] < 0:
                            return -1, ncand  # a second pin on a tree
                        o = bvar[k]
                        cj, co = bc2[k], bc1[k]
                        if o == j:
                            o = bvar2[k]
                            cj, co = bc1[k], bc2[k]
                        if comp[o] >= 0:
                            return -1, ncand  # a cycle
                        comp[o] = ncomp
                        par[o] = k
                        d[o] = (bnd[t] - cj * d[j]) / co
                        sc[o] = -cj * sc[j] / co
                        order[nord] = o
                        nord += 1
                ncomp += 1
        fst[nfree] = nord
        if nset == 0:
            return -1, ncand
        # after a simple bound added on a free tree (the previous attempt), the free trees are
        # the previous ones without that tree, in the same order with the same patterns: the
        # reduced Hessian is the previous one without its row and column, whose factor is
        # the previous factor's, updated (O(f^2)) instead of factored again (O(f^3))
        # (mode 2) the freed tree's place among the free trees, numbered after the pinned ones
        ins = comp[freed] - (ncomp - nfree) if mode == 2 else -1
        update = ((mode == 1 and nfree == nf_prev - 1)
                  or (mode == 2 and nfree == nf_prev + 1 and 0 <= ins < nfree))
        # a set leaving as many degrees of freedom as it has rows goes to the dual (whose
        # factor is then the smaller) unless this attempt's factor is an update of the
        # previous attempt's (O(f^2), cheaper than the dual's factor of the whole set)
        if nfree >= nset and not update:
            return -1, ncand
        col = hff[(nfree + 1) * nfree:(nfree + 1) * nfree + nfree]  # (mode 2) its column
        # reduced system (N'HN) r = -N'H d0 of the free trees: rows of H only at free
        # variables (row views from zero let LLVM vectorise the dots)
        for a in range(nfree):
            ra = hff[a * nfree:a * nfree + nfree]
            if not update:
                for c in range(a + 1):
                    ra[c] = 0.0
            r = 0.0
            gather = not update or (mode == 2 and a == ins)
            if gather and update:  # the freed tree's row of N'HN, in the column vector
                for c in range(nfree):
                    col[c] = 0.0
            for p in range(fst[a], fst[a + 1]):
                i = order[p]
                si = sc[i]
                hrow = hm[i * nv:i * nv + nv]
                s = 0.0
                for j in range(nv):
                    s += hrow[j] * d[j]
                r -= si * s
                if not gather:
                    continue
                if update:
                    for c in range(nfree):
                        s = 0.0
                        for pp in range(fst[c], fst[c + 1]):
                            jj = order[pp]
                            s += hrow[jj] * sc[jj]
                        col[c] += si * s
                    continue
                for c in range(a + 1):
                    s = 0.0
                    for pp in range(fst[c], fst[c + 1]):
                        jj = order[pp]
                        s += hrow[jj] * sc[jj]
                    ra[c] += si * s
            z[a] = r
        if update and mode == 1:
            _cholesky_delete(hff, nf_prev, drop)
        elif update and not _cholesky_insert(hff, nf_prev, ins, col):
            return -1, ncand  # not positive definite to round-off: the dual decides
        if not update and not _cholesky_factor(hff, nfree):
            return -1, ncand
        for a in range(nfree):
            ra = hff[a * nfree:a * nfree + nfree]
            r = z[a]
            for e in range(a):
                r -= ra[e] * z[e]
            z[a] = r / ra[a]
        for a in range(nfree - 1, -1, -1):
            z[a] /= hff[a * nfree + a]
            za = z[a]
            ra = hff[a * nfree:a * nfree + nfree]
            for e in range(a):
                z[e] -= ra[e] * za
        for a in range(nfree):
            za = z[a]
            for p in range(fst[a], fst[a + 1]):
                i = order[p]
                d[i] += sc[i] * za
        # primal feasibility of every row outside the set (bounds are relative to A v_unc)
        worst = primal_tol
        kadd = -1
        sadd = 0
        for k in range(nc):
            if pos[k] >= 0:
                continue
            var = bvar[k]
            if var >= 0:
                val = bc1[k] * d[var]
                if bvar2[k] >= 0:
                    val += bc2[k] * d[bvar2[k]]
            else:
                arow = am[k * nv:k * nv + nv]
                val = 0.0
                for j in range(nv):
                    val += arow[j] * d[j]
            if val - bu[k] > worst:
                worst = val - bu[k]
                kadd = k
                sadd = 1
            if bl[k] - val > worst:
                worst = bl[k] - val
                kadd = k
                sadd = -1
        if kadd >= 0:
            if bvar[kadd] < 0 or ncand >= nv:
                return -1, ncand
            oldw[ncand] = kadd
            olds[ncand] = sadd
            ncand += 1
            # a simple bound on a variable of a free tree pins that tree (free trees are
            # numbered after the pinned ones): the next attempt updates this factor
            mode = 0
            if bvar2[kadd] < 0 and comp[bvar[kadd]] >= ncomp - nfree:
                mode = 1
                drop = comp[bvar[kadd]] - (ncomp - nfree)
                nf_prev = nfree
            continue
        # multipliers: A_W' mu = -H d (mu = S lambda), leaves first (reverse breadth-first
        # order), the residual of a free tree's root is zero by construction
        for q in range(nord):
            i = order[q]
            if par[i] < 0:
                z[i] = 0.0  # a free root: its residual is zero, never read
                continue
            hrow = hm[i * nv:i * nv + nv]
            g = 0.0
            for j in range(nv):
                g += hrow[j] * d[j]
            z[i] = -g
        big = 1.0
        for q in range(nord - 1, -1, -1):
            i = order[q]
            k = par[i]
            if k < 0:
                continue
            if bvar2[k] < 0:
                mu = z[i] / bc1[k]
            elif bvar[k] == i:
                mu = z[i] / bc1[k]
                z[bvar2[k]] -= bc2[k] * mu
            else:
                mu = z[i] / bc2[k]
                z[bvar[k]] -= bc1[k] * mu
            t = pos[k]
            lam[t] = olds[t] * mu
            if abs(mu) > big:
                big = abs(mu)
        tdrop = -1
        most = -dual_tol * big
        for t in range(ncand):
            if pos[oldw[t]] == t and lam[t] < most:
                most = lam[t]
                tdrop = t
        if tdrop >= 0:
            # a dropped pin frees its tree whole (the next attempt updates this factor); a
            # dropped pair row splits a tree (factor again)
            kd = oldw[tdrop]
            mode = 0
            if bvar2[kd] < 0:
                mode = 2
                freed = bvar[kd]
                nf_prev = nfree
            for t in range(tdrop, ncand - 1):
                oldw[t] = oldw[t + 1]
                olds[t] = olds[t + 1]
            ncand -= 1
            continue
        nw = 0
        for t in range(ncand):
            if pos[oldw[t]] == t:
                wset[nw] = oldw[t]
                sgn[nw] = olds[t]
                lam[nw] = lam[t]
                nw += 1
        return nw, ncand
    return -1, ncand
