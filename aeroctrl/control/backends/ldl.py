"""LDL' kernels of the fast backend's dual active-set solver (Numba).

The working-set matrix ``G~_WW = S G_WW S`` (``S`` the constraint signs) is held as a unit lower
triangular ``L`` (row-major, leading ``nw`` block of ``lf``) and a diagonal ``D`` (``df``):
appending a constraint adds one row (a forward substitution), removing one is a rank-one update
of the trailing factor followed by a shift.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..._kernel_cache import activate as _keyed_kernel_cache

_keyed_kernel_cache()  # Numba imported: its keyed cache locator installed (even past import hooks)

# Reassociation lets LLVM vectorise the dot products of the LDL' updates; no 'nnan'/'ninf':
# infinite bounds and the finiteness check must keep their IEEE meaning.
_FM = {"reassoc", "contract", "nsz", "arcp"}


@njit(cache=True, fastmath=_FM)
def _append(lf, df, nw, g, wset, sgn, k, sk, z, ld):
    """Try to append constraint ``k`` (sign ``sk``) to the LDL' factor of ``G~_WW``.

    Writes ``z = L^-1 g~`` and returns the new pivot (the caller decides whether it is
    singular). On success the row ``nw`` of ``lf`` and ``df[nw]`` hold the new factor row."""
    for i in range(nw):
        r = sgn[i] * sk * g[wset[i] * ld + k]
        for j in range(i):
            r -= lf[i, j] * z[j]
        z[i] = r
    piv = g[k * ld + k]
    for i in range(nw):
        li = z[i] / df[i]
        lf[nw, i] = li
        piv -= li * z[i]
    return piv


@njit(cache=True, fastmath=_FM)
def _remove(lf, df, nw, j, wset, sgn, lam, inw):
    """Remove position ``j`` of the working set: rank-one update of the trailing factor, then
    shift the rows and columns up."""
    a = df[j]
    nt = nw - j - 1
    zz = np.empty(nt)
    for t in range(nt):
        zz[t] = lf[j + 1 + t, j]
    for t in range(nt):
        idx = j + 1 + t
        p = zz[t]
        dnew = df[idx] + a * p * p
        beta = p * a / dnew
        a = df[idx] * a / dnew
        df[idx] = dnew
        for r in range(idx + 1, nw):
            zz[r - j - 1] -= p * lf[r, idx]
            lf[r, idx] += beta * zz[r - j - 1]
    inw[wset[j]] = -1
    for i in range(j, nw - 1):
        for c in range(j):
            lf[i, c] = lf[i + 1, c]
        for c in range(j, i):
            lf[i, c] = lf[i + 1, c + 1]
        df[i] = df[i + 1]
        wset[i] = wset[i + 1]
        sgn[i] = sgn[i + 1]
        lam[i] = lam[i + 1]
        inw[wset[i]] = i


@njit(cache=True, fastmath=_FM)
def _solve_ldl(lf, df, nw, rhs, out):
    """``out = (L D L')^-1 rhs`` for the leading ``nw`` block."""
    for i in range(nw):
        r = rhs[i]
        for j in range(i):
            r -= lf[i, j] * out[j]
        out[i] = r
    for i in range(nw):
        out[i] /= df[i]
    for i in range(nw - 1, -1, -1):
        r = out[i]
        for j in range(i + 1, nw):
            r -= lf[j, i] * out[j]
        out[i] = r


@njit(cache=True, fastmath=_FM)
def _solve_ldl_back(lf, df, nw, z):
    """Given ``z = L^-1 r``, overwrite it with ``(L D L')^-1 r``."""
    for i in range(nw):
        z[i] /= df[i]
    for i in range(nw - 1, -1, -1):
        r = z[i]
        for j in range(i + 1, nw):
            r -= lf[j, i] * z[j]
        z[i] = r
