"""The modified-Newton Newmark step of a clamped structure as one compiled loop (Numba).

:func:`aeroctrl.beam.dynamic.step` on a model without rigid-body DOFs, banded
(:func:`aeroctrl.beam.assembly.use_band`), on an A frame at rest, with ``newton = "modified"``:
the predictor, the residual and band Newton matrix of
:func:`aeroctrl.beam.scatter.system_band`, the band LU factorisation and solves, the Newmark
corrections and the convergence tests of :mod:`aeroctrl.beam.dynamic` (the same criteria and
tolerances, in the same order) run in :func:`newton_band`; Python only packs the arguments,
turns a failure into the :class:`~aeroctrl.errors.ConvergenceError` of the Python loop (the
same message and residual history) and wraps the arrays in a
:class:`~aeroctrl.beam.data.BeamState`.

The band LU (:func:`band_lu`, :func:`band_lu_solve`) is LAPACK's unblocked ``dgbtf2`` /
``dgbtrs`` (partial pivoting by rows within the band, multipliers scaled by the pivot's
reciprocal, rank-1 updates) with the 0-based pivots of scipy's wrappers, on the transpose of
LAPACK's ``gbsv`` storage (``A[i, j] = ab[kl + ku + i - j, j] = abt[j, kl + ku + i - j]``: each
column contiguous, the inner loops over unit-stride slices): the same operations in the same
order, so its factors transposed are ``scipy.linalg.lapack.dgbtrf``'s (``dgbtrf`` itself calls
``dgbtf2`` when ``kl`` is below its block size, 32: the beams' ``kl = 6 npe - 1``).  The loop
assembles the matrix through ``abt.T`` (the ``gbsv`` storage as a Fortran-ordered view), the
residual and the element scratch are allocated once per call
(:func:`aeroctrl.beam.scatter.system_band_into`).  Free-flying models, full Newton and the
prescribed-frame-motion path keep the Python loop of :mod:`aeroctrl.beam.dynamic`.

Compilation: the kernels it calls (``system_band_into`` and, through it, the element and point
kernels) are compiled into it; the package's keyed kernel cache (:mod:`aeroctrl._kernel_cache`)
recompiles it when any of their sources changes.  The loop holds the scatter, element, point
and LU kernels without reference counting (:data:`aeroctrl.beam.points.NO_REFCOUNT`), which
allocate nothing: an array created in a callee of theirs would never be freed.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .._kernel_cache import activate as _keyed_kernel_cache
from .points import NO_REFCOUNT
from .scatter import new_band_work, newmark_correct, system_band_into

_keyed_kernel_cache()  # Numba imported: its keyed cache locator installed (even past import hooks)

CONVERGED, NOT_CONVERGED, SINGULAR = 0, 1, 2
"""Status codes of :func:`newton_band`."""


@njit(**NO_REFCOUNT)  # allocation-free: no reference counting
def band_lu(abt, kl, ku, piv):
    """LU factorisation with partial pivoting of a band matrix in place (LAPACK ``dgbtf2``).

    The storage is the transpose of LAPACK's ``gbsv`` storage ``ab`` (``abt = ab.T``, C order:
    each column of ``ab`` contiguous), so that the column scaling, the row interchanges'
    partners and the rank-1 updates of ``dgbtf2`` run over contiguous memory; the operations
    and their order are ``dgbtf2``'s, and ``abt.T`` is what ``dgbtrf`` returns.

    Parameters
    ----------
    abt : (n, 2 kl + ku + 1) float64
        The matrix, ``A[i, j] = abt[j, kl + ku + i - j]`` (the first ``kl`` entries of each
        row free for the fill-in); overwritten by ``U`` (entries ``0 .. kl + ku`` of each row)
        and the multipliers of ``L`` (entries ``kl + ku + 1 ..``), as ``dgbtrf``'s ``ab``.
    kl, ku : int
        Lower and upper bandwidth.
    piv : (n,) int32
        Output: row ``j`` was interchanged with row ``piv[j]`` (0-based, as scipy's
        ``dgbtrf``).

    Returns
    -------
    int
        0, or ``j + 1`` for the first column ``j`` whose pivot is exactly zero (LAPACK's
        ``info``; the factorisation stops there).
    """
    n = abt.shape[0]
    kv = ku + kl
    for j in range(ku + 1, min(kv, n)):  # fill-in of the first columns
        for i in range(kv - j, kl):
            abt[j, i] = 0.0
    ju = 0
    for j in range(n):
        if j + kv < n:
            for i in range(kl):
                abt[j + kv, i] = 0.0
        km = min(kl, n - 1 - j)
        cj = abt[j]  # column j of A's band
        jp = 0
        big = abs(cj[kv])
        for i in range(1, km + 1):
            v = abs(cj[kv + i])
            if v > big:
                big = v
                jp = i
        piv[j] = jp + j
        if cj[kv + jp] == 0.0:
            return j + 1
        ju = max(ju, min(j + ku + jp, n - 1))
        if jp != 0:  # rows j and j + jp over columns j .. ju
            for k in range(ju - j + 1):
                ck = abt[j + k]
                t = ck[kv + jp - k]
                ck[kv + jp - k] = ck[kv - k]
                ck[kv - k] = t
        if km > 0:
            rp = 1.0 / cj[kv]
            m = cj[kv + 1:kv + 1 + km]  # the multipliers (slices: unit-stride loops from 0)
            for i in range(km):
                m[i] *= rp
            for q in range(1, ju - j + 1):  # trailing update within the band
                cq = abt[j + q]
                t = -cq[kv - q]
                if t != 0.0:
                    d = cq[kv - q + 1:kv - q + 1 + km]
                    for p in range(km):
                        d[p] += m[p] * t
    return 0


@njit(**NO_REFCOUNT)  # allocation-free: no reference counting
def band_lu_solve(lut, kl, ku, piv, b):
    """Solve ``A x = b`` in place with the factors of :func:`band_lu` (LAPACK ``dgbtrs``).

    The same operations as ``dgbtrs`` on ``lut.T``: each entry of ``b`` receives the same
    updates in the same order (the back substitution's inner loop runs upwards in memory
    instead of downwards; its updates are to distinct entries).

    Parameters
    ----------
    lut : (n, 2 kl + ku + 1) float64
        Factors of :func:`band_lu` (the transpose of ``dgbtrf``'s).
    kl, ku : int
        Lower and upper bandwidth.
    piv : (n,) int32
        0-based pivots.
    b : (n,) float64
        Right-hand side, overwritten by the solution.
    """
    n = lut.shape[0]
    kv = kl + ku
    if kl > 0:  # L: interchanges and eliminations column by column
        for j in range(n - 1):
            lm = min(kl, n - 1 - j)
            p = piv[j]
            if p != j:
                t = b[p]
                b[p] = b[j]
                b[j] = t
            t = -b[j]
            if t != 0.0:
                m = lut[j, kv + 1:kv + 1 + lm]
                bj = b[j + 1:j + 1 + lm]
                for i in range(lm):
                    bj[i] += m[i] * t
    for j in range(n - 1, -1, -1):  # U: upper band of width kl + ku
        if b[j] != 0.0:
            b[j] /= lut[j, kv]
            t = b[j]
            i0 = max(0, j - kv)
            u = lut[j, kv + i0 - j:kv]
            bu = b[i0:j]
            for i in range(j - i0):
                bu[i] -= t * u[i]


@njit(cache=True)
def newton_band(conn, node_dof, ndof, kl, ku, pos0, crv0, vel0, crvr0, acc0, crva0, g,
                nk, dnk, wk, stiff, gamma0, kappa0, nm, wm, mass, cg, inertia,
                lumped_node, lumped_mass, lumped_cg, lumped_inertia, dead, follower,
                inertia_mode, dt, h2, ck, cc, c_vel, c_pos, offset, use_offset, tolerance,
                abs_tolerance, floor, max_iterations, shared_lu, shared_piv, use_shared):
    """One modified-Newton Newmark step of a clamped band structure (the loop of
    :func:`aeroctrl.beam.dynamic.step`).

    Predictor: accelerations kept, ``x_dot+ = x_dot + dt x_ddot``,
    ``x+ = x + dt x_dot + h2 x_ddot``.  Iteration ``k``: the residual ``r_k`` (plus
    ``offset``); stop when ``||r_k||_inf <= max(tolerance r_0, abs_tolerance, floor)``, or
    when ``k >= 2``, ``||r_k|| > ||r_{k-1}|| / 2`` and ``||r_k|| < 1e-7 r_0`` (round-off); fail
    at ``k = max_iterations`` or a non-finite residual.  The Newton matrix
    ``ck K + cc C + M`` is built at the predictor (unless ``use_shared``) and rebuilt at an
    iterate whose residual fell less than 4-fold; the correction ``da`` solves it against
    ``-r_k`` and moves the accelerations by ``da``, rates by ``c_vel da``, positions/CRVs by
    ``c_pos da``.

    Parameters
    ----------
    conn, node_dof, ndof, kl, ku
        As :func:`aeroctrl.beam.scatter.system_band`.
    pos0, crv0, vel0, crvr0, acc0, crva0 : (nn, 3) float64
        The state at ``t`` (m, rad and their rates and accelerations); not modified.
    g, nk, dnk, wk, stiff, gamma0, kappa0, nm, wm, mass, cg, inertia, lumped_node,
    lumped_mass, lumped_cg, lumped_inertia, dead, follower, inertia_mode
        As :func:`aeroctrl.beam.scatter.system_band`.
    dt, h2 : float
        Time step (s) and ``dt^2 / 2`` (s^2).
    ck, cc : float
        ``theta2 dt^2`` (s^2) and ``theta1 dt`` (s): the weights of ``K`` and ``C``.
    c_vel, c_pos : float
        Newmark factors of the corrections, ``theta1 dt`` and ``theta2 dt^2``.
    offset : (ndof,) float64
        Added to every residual when ``use_offset`` (N, N m).
    use_offset : bool
        Whether ``offset`` is added.
    tolerance, abs_tolerance, floor : float
        eps2, the absolute floor and the round-off floor of the elastic forces (N, N m).
    max_iterations : int
        Newton iterations allowed.
    shared_lu, shared_piv
        Factors of the predictor's matrix from an earlier solve, used when ``use_shared``:
        ``shared_lu`` (ndof, 2 kl + ku + 1) in :func:`band_lu`'s storage (as ``lu0``).
    use_shared : bool
        Whether the predictor's matrix is taken from ``shared_lu`` / ``shared_piv`` instead of
        being built.

    Returns
    -------
    status : int
        :data:`CONVERGED`, :data:`NOT_CONVERGED` or :data:`SINGULAR`.
    n_history : int
        Residual norms recorded (iterations + 1).
    history : (max_iterations + 1,) float64
        ``||r_k||_inf``, the first ``n_history`` entries.
    info : int
        :func:`band_lu`'s info of a singular matrix (else 0).
    pos, crv, vel, crvr, acc, crva : (nn, 3) float64
        The state at ``t + dt``.
    lu0, piv0, built0
        The factors of the matrix built at the predictor, ``lu0`` (ndof, 2 kl + ku + 1) in
        :func:`band_lu`'s storage (``lu0.T`` is what ``dgbtrf`` returns), and whether it was
        built there (not shared): what a
        :class:`~aeroctrl.beam.dynamic.SharedTangent` keeps.
    """
    nn = pos0.shape[0]
    acc = acc0.copy()
    crva = crva0.copy()
    vel = np.empty((nn, 3))
    crvr = np.empty((nn, 3))
    pos = np.empty((nn, 3))
    crv = np.empty((nn, 3))
    for n in range(nn):
        for i in range(3):
            vel[n, i] = vel0[n, i] + dt * acc[n, i]
            crvr[n, i] = crvr0[n, i] + dt * crva[n, i]
            pos[n, i] = pos0[n, i] + dt * vel0[n, i] + h2 * acc[n, i]
            crv[n, i] = crv0[n, i] + dt * crvr0[n, i] + h2 * crva[n, i]
    history = np.zeros(max_iterations + 1)
    lu0 = np.zeros((1, 1))
    piv0 = np.zeros(1, dtype=np.int32)
    built0 = False
    lu, piv = shared_lu, shared_piv
    have = use_shared
    da = np.empty(ndof)
    # the residual and the element scratch allocated once for all iterations; a matrix in a
    # new array each time it is built (the first one's factors are returned).  The band is
    # held transposed, abt[j, kl + ku + i - j] = A[i, j], as band_lu wants it, and assembled
    # through its transpose abt.T, the gbsv storage as a Fortran-ordered view
    r = np.empty(ndof)
    bw = new_band_work(conn.shape[1])
    nab = 2 * kl + ku + 1
    abt = np.zeros((1, 1))
    # "with the matrix" as a plain bool, not a literal: the argument types of
    # system_band_into's other call, one specialisation (a literal True would compile it and
    # its callees again, ~35 s of CPU)
    with_matrix = np.bool_(True)
    r0 = 0.0
    status = NOT_CONVERGED
    n_hist = 0
    info = 0
    for it in range(max_iterations + 1):
        build = not have
        if build:
            abt = np.zeros((ndof, nab))
        system_band_into(r, abt.T, bw, conn, node_dof, kl, ku, pos, crv, vel, crvr, acc, crva, g,
                         nk, dnk, wk, stiff, gamma0, kappa0, nm, wm, mass, cg, inertia,
                         lumped_node, lumped_mass, lumped_cg, lumped_inertia, dead, follower,
                         inertia_mode, ck, cc, 1.0, build)
        if use_offset:
            for i in range(ndof):
                r[i] = r[i] + offset[i]
        res = 0.0
        for i in range(ndof):  # max |r_i|, NaN if any is NaN (as numpy's max)
            v = abs(r[i])
            if v > res or v != v:
                res = v
        finite = np.isfinite(res)
        history[it] = res
        n_hist = it + 1
        if it == 0:
            r0 = res
        bound = max(max(tolerance * r0, abs_tolerance), floor)
        if res <= bound:
            status = CONVERGED
            break
        if it >= 2 and res > 0.5 * history[it - 1] and res < 1e-7 * r0:
            status = CONVERGED
            break
        if it == max_iterations or not finite:
            break
        if it > 0 and have and res > 0.25 * history[it - 1]:
            have = False  # rebuild the iteration matrix at this iterate
            abt = np.zeros((ndof, nab))
            system_band_into(r, abt.T, bw, conn, node_dof, kl, ku, pos, crv, vel, crvr, acc,
                             crva, g, nk, dnk, wk, stiff, gamma0, kappa0, nm, wm, mass, cg,
                             inertia, lumped_node, lumped_mass, lumped_cg, lumped_inertia,
                             dead, follower, inertia_mode, ck, cc, 1.0, with_matrix)
            if use_offset:
                for i in range(ndof):
                    r[i] = r[i] + offset[i]
        if not have:
            lu, piv = abt, np.zeros(ndof, dtype=np.int32)  # factorised in place
            if it == 0:
                lu0, piv0 = lu, piv
            info = band_lu(lu, kl, ku, piv)
            if info != 0:
                status = SINGULAR
                break
            have = True
            built0 = built0 or it == 0
        for i in range(ndof):
            da[i] = -r[i]
        band_lu_solve(lu, kl, ku, piv, da)
        newmark_correct(acc, crva, vel, crvr, pos, crv, node_dof, da, c_vel, c_pos)
    return (status, n_hist, history, info, pos, crv, vel, crvr, acc, crva, lu0, piv0,
            built0)
