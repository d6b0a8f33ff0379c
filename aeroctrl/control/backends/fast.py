"""The project's own MPC backend: a Numba dual active-set solver of the condensed QP.

The condensed QP ``min 1/2 v'Hv + q'v, l <= Av <= u`` (box, rate, soft and terminal rows) is
turned, once, into a least-distance problem (as DAQP does, Arnstroem, Bemporad & Axehill 2022):
with ``H = L L'`` and ``v = v_unc + L^-T w``, ``v_unc = -H^-1 q``,

    min 1/2 |w|^2   s.t.   l - A v_unc <= M w <= u - A v_unc,      M = A L^-T.

Everything that does not depend on the step is precomputed at construction: ``H^-1`` applied
to the parameter maps (``v_unc`` and ``A v_unc`` are affine in ``theta``), the Gram matrix
``G = M M' = A H^-1 A'`` and ``A H^-1``. A solve then touches only vectors:

1. ``v_unc`` and the shifted bounds, one pass over the non-zero parameters;
2. the dual active-set iteration (Goldfarb-Idnani in range space): the multipliers of the
   working set solve ``G_WW lambda = -b_W`` through an LDL' factor updated by one row when a
   constraint is added and by a rank-one update when one is removed; the primal slack of every
   constraint is ``G[:, W] lambda``; linearly dependent additions take the dual step along the
   null direction (and report infeasibility if it is unbounded);
   (skipped when the unconstrained minimiser ``v_unc`` already meets every row: the
   solution, with the empty working set);
3. termination when the multipliers are non-negative and every constraint holds to
   ``primal_tol``: this is the KKT certificate of the exact solution (the exactness check);
   the plan is ``v = v_unc - (A H^-1)_W' lambda``.

Warm start (explicit state of :class:`FastBackend`): the previous working set, shifted one step
along the horizon (box and rate row ``i+1`` becomes row ``i``), starting from ``lambda = 0``;
when the gust keeps the flap saturated the shifted set is usually optimal at once. Building the
dual factor of a large working set costs ``O(|W|^3)``, so a shifted set of *structured* rows
only -- simple bounds ``v_i`` (the input limits, the slacks' non-negativity, the first rate row
about ``u_prev``) and pairs ``v_i - v_j`` (the other rate rows) -- that leaves fewer degrees of
freedom than it has rows is first solved in the primal
(:func:`~aeroctrl.control.backends.fast_primal._primal_check`): the active rows
form a forest on the variables whose pinned trees are fixed by propagation along the rate rows,
the free trees' values take one Cholesky factor of the reduced Hessian, ``O(f^3)`` for ``f``
free trees, and the multipliers a back substitution along each tree; up to a few primal-dual
active-set corrections follow (add the most violated row, drop the most negative multiplier),
and the set is accepted only with the full KKT certificate. Otherwise (a soft or terminal row
in the set, a dependent set) the dual iteration runs from that set. A warm start that runs out
of iterations is retried from the empty set before failing.

The packed layout's slots are in :mod:`~aeroctrl.control.backends.fast_layout`, the dual
iteration (step 2) in :mod:`~aeroctrl.control.backends.fast_dual`, the primal check of a
structured warm start in :mod:`~aeroctrl.control.backends.fast_primal`.

Inner loops index row views from zero so that LLVM can drop Numba's negative-index checks and
vectorise the dot products.

All arrays -- constants, work space and the parameter vector -- are packed in one buffer (the
integers first, read through its int64 view, then the floats), and the MPC calls the compiled
entry point :func:`fast_qp_step` directly with that buffer, the state and the command's
array: each array argument is unboxed on every call from Python, so the fewer the cheaper.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla
from numba import njit

from ..._kernel_cache import activate as _keyed_kernel_cache
from ..qp import MPCProblem, ParametricQP
from .base import Backend, Status
from .fast_dual import _dual_active_set
from .fast_layout import (
    _F_AM,
    _F_BC,
    _F_C0,
    _F_CTH,
    _F_H,
    _F_KT,
    _F_L0,
    _F_LIM,
    _F_LV,
    _F_THETA,
    _F_TOL,
    _F_U0,
    _F_UTH,
    _F_UU0,
    _F_UV,
    _F_WORK,
    _HEADER,
    _I_BVAR,
    _I_BVAR2,
    _I_FWD,
    _I_LIDX,
    _I_LPTR,
    _I_UIDX,
    _I_UPTR,
    _I_VPTR,
    _I_VROWS,
    _I_WORK,
    _IW_ADV,
    _IW_FIN,
    _IW_IT,
    _IW_NW,
    _IW_PRIMAL,
    _IW_SAT,
    _IW_ST,
    _IW_W,
    _IW_WARM,
    _M,
    _MAXIT,
    _NC,
    _NPLAN,
    _NT,
    _NV,
    _NX,
    _UNIT_ROWS,
    _UPREV,
    _W_BL,
    _W_BU,
    _W_C,
    _W_D,
    _W_HFF,
    _W_LAM,
    _W_MW,
    _W_SC,
    _W_UOUT,
    _W_V,
    _W_VUN,
    _X0,
    PLAN_TOLERANCE,
)

_keyed_kernel_cache()  # Numba imported: its keyed cache locator installed (even past import hooks)


@njit(cache=True)
def fast_qp_solve(F, I):  # noqa: E741, N803
    """Solve the packed LDP; ``F`` holds the float constants, work and ``theta``, ``I`` (the
    same buffer's int64 view) the header, integer constants and integer work. The plan is
    written to the ``v`` work slot (only on success, so that it keeps the last optimal plan
    otherwise).

    Flags in ``iw``: ``warm`` (start from the previous working set), ``advance`` (shift it one
    step), ``finish`` (also limit the first move to the input bounds and to the rate bound about
    ``theta[u_prev]``, write it to the ``u_out`` slot, set ``iw[at_limit]`` (1 when it lies on a
    magnitude limit, plus 2 when on a rate limit), and store it back into ``theta[u_prev]`` for
    the next step).

    Returns ``status + 16 on_magnitude_limit + 32 on_rate_limit + 64 iterations`` (status 0
    solved, 1 out of iterations,
    2 infeasible, 3 non-finite parameter or plan, 5 a plan breaking a hard input or rate bound
    by more than :data:`PLAN_TOLERANCE` relative, i.e. inaccurate).

    Parameters
    ----------
    F : (NF,) float64
        Packed float constants, float work space and, last, ``theta`` (as built by
        :class:`FastBackend`: one buffer whose first entries hold the integers).
    I : (NF,) int64
        The same buffer viewed as int64: the header (sizes and offsets, float offsets counted
        from the buffer's start), integer constants and integer work with the flags.
    """
    fd, idd = F, I
    fw = F[I[_F_WORK]:]
    iw = I[I[_I_WORK]:]
    theta = F[I[_F_THETA]:I[_F_THETA] + I[_NT]]
    warm = iw[_IW_WARM] != 0
    advance = iw[_IW_ADV] != 0
    finish = iw[_IW_FIN] != 0
    nv, nc, nt, maxit = idd[_NV], idd[_NC], idd[_NT], idd[_MAXIT]
    uu0 = fd[idd[_F_UU0]:idd[_F_UU0] + nv]
    uth = fd[idd[_F_UTH]:idd[_F_UTH] + nt * nv]
    c0 = fd[idd[_F_C0]:idd[_F_C0] + nc]
    cth = fd[idd[_F_CTH]:idd[_F_CTH] + nt * nc]
    l0 = fd[idd[_F_L0]:idd[_F_L0] + nc]
    u0 = fd[idd[_F_U0]:idd[_F_U0] + nc]
    lptr = idd[idd[_I_LPTR]:idd[_I_LPTR] + nt + 1]
    lidx = idd[idd[_I_LIDX]:]
    lval = fd[idd[_F_LV]:]
    uptr = idd[idd[_I_UPTR]:idd[_I_UPTR] + nt + 1]
    uidx = idd[idd[_I_UIDX]:]
    uval = fd[idd[_F_UV]:]
    kt = fd[idd[_F_KT]:idd[_F_KT] + nc * nv]
    mw = fw[idd[_W_MW]:idd[_W_MW] + nc]
    bl = fw[idd[_W_BL]:idd[_W_BL] + nc]
    bu = fw[idd[_W_BU]:idd[_W_BU] + nc]
    vun = fw[idd[_W_VUN]:idd[_W_VUN] + nv]
    v = fw[idd[_W_V]:idd[_W_V] + nv]
    lam = fw[idd[_W_LAM]:idd[_W_LAM] + nv + 1]
    wset = iw[_IW_W:_IW_W + nv + 1]
    sgn = iw[_IW_W + nv + 1:_IW_W + 2 * (nv + 1)]

    # 1. unconstrained solution, constraint values there, bounds (skipping zero parameters);
    # when every row is a unit simple bound (box rows) its value is that variable's, gathered
    # from v_unc after the loop: bit for bit the same sums, read once instead of twice
    unit = idd[_UNIT_ROWS] != 0
    for i in range(nv):
        vun[i] = uu0[i]
    for k in range(nc):
        mw[k] = c0[k]
        bl[k] = l0[k]
        bu[k] = u0[k]
    for j in range(nt):
        t = theta[j]
        if t == 0.0:
            continue
        if not np.isfinite(t):  # a NaN or infinite parameter: no solve (status numerical)
            iw[_IW_IT] = 0
            iw[_IW_ST] = 3
            iw[_IW_SAT] = 0
            return 3
        urow = uth[j * nv:j * nv + nv]
        for i in range(nv):
            vun[i] += t * urow[i]
        if not unit:
            crow = cth[j * nc:j * nc + nc]
            for k in range(nc):
                mw[k] += t * crow[k]
        for p in range(lptr[j], lptr[j + 1]):
            bl[lidx[p]] += t * lval[p]
        for p in range(uptr[j], uptr[j + 1]):
            bu[uidx[p]] += t * uval[p]
    if unit:
        bvar = idd[idd[_I_BVAR]:idd[_I_BVAR] + nc]
        for k in range(nc):
            mw[k] = vun[bvar[k]]
    worst = -np.inf  # the largest violation of the unconstrained minimiser
    for k in range(nc):
        bl[k] -= mw[k]
        bu[k] -= mw[k]
        worst = max(worst, max(bl[k], -bu[k]))

    # 2. dual active set (warm, then cold if the warm start runs out of iterations); when
    # the unconstrained minimiser meets every row to primal_tol it is the solution (empty
    # working set): what the dual iteration's first check finds, without entering it
    if worst <= fd[idd[_F_TOL]] and maxit > 0:
        iw[_IW_NW] = 0
        iw[_IW_PRIMAL] = 0
        status, total = 0, 1
    else:
        status, it = _dual_active_set(fd, idd, fw, iw, nv, nc, maxit, warm, advance)
        total = it
        if status == 1 and warm:
            status, it = _dual_active_set(fd, idd, fw, iw, nv, nc, maxit, False, False)
            total += it
    iw[_IW_IT] = total
    iw[_IW_ST] = status
    iw[_IW_SAT] = 0
    if status != 0:
        return status + 64 * total

    # 3. the plan v = v_unc - (A H^-1)_W' S lambda (first move checked before writing); a
    # warm start certified in the primal has it already: v = v_unc + d, d (in the same slot)
    # the step the certificate was checked on, so the nw rows of (A H^-1)' are not read
    nw = iw[_IW_NW]
    m = idd[_M]
    vt = fw[idd[_W_D]:idd[_W_D] + nv]  # the plan, accepted into v once checked
    if iw[_IW_PRIMAL] != 0:
        for i in range(nv):
            vt[i] += vun[i]
        for c in range(m):
            if not np.isfinite(vt[c]):
                iw[_IW_ST] = 3
                iw[_IW_NW] = 0
                return 3 + 64 * total
    else:
        for c in range(m):
            u = vun[c]
            for i in range(nw):
                u -= sgn[i] * lam[i] * kt[wset[i] * nv + c]
            if not np.isfinite(u):
                iw[_IW_ST] = 3
                iw[_IW_NW] = 0
                return 3 + 64 * total
        for i in range(nv):
            vt[i] = vun[i]
        for i in range(nw):
            f = -sgn[i] * lam[i]
            krow = kt[wset[i] * nv:wset[i] * nv + nv]
            for c in range(nv):
                vt[c] += f * krow[c]
    # 4. honesty at extreme scales: the plan meets the hard input and rate bounds
    lim = fd[idd[_F_LIM]:idd[_F_LIM] + 3 * m]
    up = idd[_UPREV]
    ptol = fd[idd[_F_TOL] + 3]
    nplan = idd[_NPLAN]
    bad = False
    for c in range(m):  # channel by channel along the plan (no integer division per entry)
        lo = lim[c]
        hi = lim[m + c]
        du = lim[2 * m + c]
        prev = theta[up + c]
        for i in range(c, nplan, m):
            u = vt[i]
            tol = ptol * (1.0 + abs(u))
            bad |= not (u <= hi + tol and u >= lo - tol and abs(u - prev) <= du + tol)
            prev = u
    if bad:
        iw[_IW_ST] = 5
        iw[_IW_NW] = 0
        return 5 + 64 * total
    for i in range(nv):
        v[i] = vt[i]
    if finish:
        uout = fw[idd[_W_UOUT]:idd[_W_UOUT] + m]
        sat = 0
        for c in range(m):
            lo = lim[c]
            hi = lim[m + c]
            du = lim[2 * m + c]
            prev = theta[up + c]
            # the rate bound about the previous command, then the magnitude bounds (which
            # win should the two conflict)
            u = min(max(v[c], prev - du), prev + du)
            u = min(max(u, lo), hi)
            # the limited command on a magnitude limit (1) or a rate limit (2)
            tol = 1e-9 * (1.0 + abs(u))
            if u >= hi - tol or u <= lo + tol:
                sat |= 1
            if u >= prev + du - tol or u <= prev - du + tol:
                sat |= 2
            uout[c] = u
            theta[up + c] = u
        iw[_IW_SAT] = sat
        return 16 * sat + 64 * total
    return 64 * total


@njit(cache=True)
def fast_qp_step(F, x, out):  # noqa: N803
    """One closed-loop step of the lean path: copy the state ``x`` into ``theta``'s state
    block, then :func:`fast_qp_solve` (with the flags of :meth:`FastBackend.step`), and, when
    it solved, write the limited command to ``out`` as well (so that the caller returns it
    without allocating).

    Three arguments, the fewest a step needs: each array argument costs its unboxing on every
    call from Python (about 0.12 us here), so the integers are read through an int64 view of
    the one packed buffer.

    Parameters
    ----------
    F : (NF,) float64
        The backend's packed buffer (:class:`FastBackend`: integers first, then floats); its
        int64 view is ``I`` of :func:`fast_qp_solve`.
    x : (n,) float64
        The state (any stride; its size is checked by the caller).
    out : (m,) float64
        Where the command goes (any stride; ``m`` entries, the caller's to guarantee).

    Returns
    -------
    int
        As :func:`fast_qp_solve`.
    """
    I = F.view(np.int64)  # noqa: E741, N806
    th = F[I[_F_THETA] + I[_X0]:I[_F_THETA] + I[_X0] + I[_NX]]
    for i in range(th.size):
        th[i] = x[i]
    code = fast_qp_solve(F, I)
    if code & 15 == 0:
        uout = F[I[_F_WORK] + I[_W_UOUT]:I[_F_WORK] + I[_W_UOUT] + I[_M]]
        for c in range(uout.size):
            out[c] = uout[c]
    return code


def _structured_rows(a: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                               np.ndarray, np.ndarray]:
    """The rows of ``a`` with one or two non-zeros (simple bounds ``c v_i``, pairs such as the
    rate rows ``v_i - v_j``), for :func:`_primal_check`.

    Returns
    -------
    var1, var2 : (nc,) int64
        The first and second variable of each row; ``var1 = -1`` for a general row (three or
        more non-zeros), ``var2 = -1`` for a simple bound.
    coef : (2 nc,) float64
        The coefficients of ``var1`` (first ``nc``) and ``var2``.
    vptr, vrows : int64
        The structured rows that touch each variable (column-compressed: the rows of variable
        ``i`` are ``vrows[vptr[i]:vptr[i + 1]]``).
    """
    nc, nv = a.shape
    var1 = np.full(nc, -1, np.int64)
    var2 = np.full(nc, -1, np.int64)
    coef = np.zeros(2 * nc)
    touch: list[list[int]] = [[] for _ in range(nv)]
    for k, row in enumerate(a):
        nz = np.nonzero(row)[0]
        if nz.size in (1, 2):
            var1[k] = nz[0]
            coef[k] = row[nz[0]]
            touch[nz[0]].append(k)
            if nz.size == 2:
                var2[k] = nz[1]
                coef[nc + k] = row[nz[1]]
                touch[nz[1]].append(k)
    vptr = np.cumsum([0] + [len(t) for t in touch]).astype(np.int64)
    vrows = np.asarray([k for t in touch for k in t], np.int64)
    return var1, var2, coef, vptr, vrows


def _unit_rows(var1: np.ndarray, var2: np.ndarray, coef: np.ndarray, uu0: np.ndarray,
               uth: np.ndarray, c0: np.ndarray, cth: np.ndarray) -> int:
    """1 when every row is a unit simple bound ``v_i`` whose constant and parameter map equal
    those of ``v_unc``'s entry ``i`` bit for bit (``c0[k] = uu0[i]``, ``cth[k] = uth[i]``, as
    a product with a unit row gives in IEEE arithmetic), else 0: the kernel then gathers ``A
    v_unc`` from ``v_unc`` (the same sums in the same order) instead of summing it again.

    Parameters
    ----------
    var1, var2, coef
        The structured rows (:func:`_structured_rows`).
    uu0 : (nv,)
        ``v_unc``'s constant; ``uth`` (nv, nt) its parameter map.
    c0 : (nc,)
        ``A v_unc``'s constant; ``cth`` (nc, nt) its parameter map.
    """
    nc = var1.size
    if nc == 0 or np.any(var1 < 0) or np.any(var2 >= 0) or np.any(coef[:nc] != 1.0):
        return 0
    same = (np.array_equal(c0, uu0[var1])
            and np.array_equal(cth, uth[var1]))
    return int(same)


def _csc_by_column(m: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Column-compressed structure of a dense matrix (rows, values per column)."""
    ptr, idx, val = [0], [], []
    for j in range(m.shape[1]):
        nz = np.nonzero(m[:, j])[0]
        idx.extend(nz.tolist())
        val.extend(m[nz, j].tolist())
        ptr.append(len(idx))
    return (np.asarray(ptr, np.int64), np.asarray(idx, np.int64),
            np.asarray(val, np.float64))


class FastBackend(Backend):
    """The Numba dual active-set solver of the condensed QP (exact; warm-started).

    Parameters
    ----------
    qp
        The condensed QP (dense positive definite Hessian).
    problem
        The MPC problem (unused beyond sizes).
    max_iterations
        Active-set iterations per attempt (default ``4 (nv + nc)``).
    primal_tol
        Constraint violation accepted at the solution (units of the constraint, rad for a
        flap bound).
    dual_tol
        Relative tolerance on negative multipliers.
    warm_start
        Start from the shifted previous working set.
    structured_rows
        Certify warm starts of simple bounds *and* pair rows (the rate rows) in the primal
        (:func:`_primal_check`); ``False`` treats pair rows as general, as before rate-limited
        warm starts were certified (every rate-limited warm start then rebuilds the dual
        factor; kept as the benchmark's baseline).

    Attributes
    ----------
    working_set
        The active constraints of the last solution (row indices of ``qp.A``), part of the
        warm start.
    max_iterations
        The active-set iteration limit per attempt in use.
    """

    name = "fast"
    formulation = "condensed"

    def __init__(self, qp: ParametricQP, problem: MPCProblem | None,
                 max_iterations: int | None = None, primal_tol: float = 1e-9,
                 dual_tol: float = 1e-12, warm_start: bool = True,
                 structured_rows: bool = True) -> None:
        super().__init__(qp, problem)
        if qp.n_variables == 0:
            raise ValueError("FastBackend: the QP has no variables")
        if max_iterations is not None and (
                isinstance(max_iterations, bool)
                or not isinstance(max_iterations, int | np.integer) or max_iterations < 1):
            raise ValueError(f"FastBackend: max_iterations = {max_iterations!r}: allowed values "
                             "are None (4 (nv + nc)) or an integer >= 1")
        for key, tol in (("primal_tol", primal_tol), ("dual_tol", dual_tol)):
            if isinstance(tol, bool) or not isinstance(tol, int | float | np.number) \
                    or not 0 < tol < np.inf:
                raise ValueError(f"FastBackend: {key} = {tol!r}: allowed values are finite "
                                 "numbers > 0")
        h = np.asarray(qp.P, float)
        a = np.asarray(qp.A, float)
        nv, nc, nt = h.shape[0], a.shape[0], qp.Q.shape[1]
        if not (np.all(np.isfinite(h)) and np.all(np.isfinite(a))):
            raise ValueError("FastBackend: the condensed QP is not finite (weights or model "
                             "too large for double precision)")
        try:
            chol = sla.cho_factor(h, lower=True, check_finite=False)
        except np.linalg.LinAlgError:
            raise ValueError("FastBackend: the condensed Hessian is not numerically positive "
                             "definite: the weights Q, Qy, R are too far apart (allowed: R "
                             "large enough against Q, e.g. scale them together)") from None
        hinv_q0 = sla.cho_solve(chol, qp.q0, check_finite=False)
        hinv_q = sla.cho_solve(chol, np.asarray(qp.Q, float), check_finite=False)
        hinv_at = sla.cho_solve(chol, a.T, check_finite=False)  # (nv, nc)
        uu0 = -hinv_q0
        uth = -hinv_q  # (nv, nt)
        c0 = a @ uu0
        cth = a @ uth  # (nc, nt)
        gram = a @ hinv_at
        gram = 0.5 * (gram + gram.T)
        lp, li, lv = _csc_by_column(np.asarray(qp.L, float))
        up, ui, uv = _csc_by_column(np.asarray(qp.U, float))
        bwd = np.asarray(qp.con_shift, np.int64)  # new row <- old row one step earlier
        maxit = 4 * (nv + nc) if max_iterations is None else int(max_iterations)
        self.max_iterations = maxit
        floats = [("uu0", uu0), ("uth", uth.T), ("c0", c0), ("cth", cth.T),
                  ("l0", qp.l0), ("u0", qp.u0), ("lv", lv), ("uv", uv), ("g", gram),
                  ("kt", hinv_at.T),
                  ("tol", np.array([primal_tol, dual_tol, 1e-10, PLAN_TOLERANCE]))]
        ints = [("lptr", lp), ("lidx", li), ("uptr", up), ("uidx", ui), ("bwd", bwd)]
        work = [("lam", nv + 1), ("lst", nv + 1), ("mw", nc), ("bl", nc), ("bu", nc),
                ("vun", nv), ("v", nv), ("lf", (nv + 1) ** 2), ("df", nv + 1), ("z", nv + 1),
                ("c", nv + 1), ("uout", max(qp.n_plan, 1))]
        fd, off = [], 0
        header = np.zeros(_HEADER, np.int64)
        header[[_NV, _NC, _NT, _MAXIT]] = nv, nc, nt, maxit
        for slot, (_, arr) in zip(range(_F_UU0, _F_TOL + 1), floats, strict=True):
            flat = np.ascontiguousarray(arr, float).ravel()
            header[slot] = off
            fd.append(flat)
            off += flat.size
        # limits of the first move (finish step): u_min, u_max, du per step
        m = problem.m if problem is not None else 1
        lim = np.concatenate([np.full(m, -np.inf), np.full(m, np.inf), np.full(m, np.inf)])
        if problem is not None:
            if problem.u_min is not None:
                lim[:m] = problem.u_min
            if problem.u_max is not None:
                lim[m:2 * m] = problem.u_max
            if problem.du_max is not None:
                lim[2 * m:] = problem.du_max
            header[_UPREV] = problem.layout.u_prev.start
            header[_X0] = problem.layout.x.start
            header[_NX] = problem.layout.x.stop - problem.layout.x.start
        header[_M] = m
        header[_NPLAN] = qp.n_plan if problem is not None else 0
        header[_F_LIM] = off
        fd.append(lim)
        off += lim.size
        fd.append(np.zeros(1))
        off += 1
        # the Hessian, the constraint matrix and the structured rows' coefficients (primal
        # check of working sets of simple bounds and pairs)
        var1, var2, coef, vptr, vrows = _structured_rows(a)
        if not structured_rows:  # pair rows as general rows
            var1[var2 >= 0] = -1
            var2[:] = -1
        for slot, arr in ((_F_H, h), (_F_AM, a), (_F_BC, coef)):
            flat = np.ascontiguousarray(arr, float).ravel()
            header[slot] = off
            fd.append(flat)
            off += flat.size
        ints += [("bvar", var1), ("bvar2", var2), ("vptr", vptr), ("vrows", vrows)]
        header[_UNIT_ROWS] = _unit_rows(var1, var2, coef, uu0, uth, c0, cth)
        ioff = _HEADER
        iparts = []
        for slot, (_, arr) in zip(list(range(_I_LPTR, _I_FWD + 1))
                                  + [_I_BVAR, _I_BVAR2, _I_VPTR, _I_VROWS], ints, strict=True):
            header[slot] = ioff
            iparts.append(np.asarray(arr, np.int64))
            ioff += arr.size
        work += [("hff", nv * nv), ("d", nv), ("sc", nv)]
        woff = 0
        for slot, (_, size) in zip(list(range(_W_LAM, _W_C + 1)) + [_W_UOUT, _W_HFF, _W_D,
                                                                    _W_SC],
                                   work, strict=True):
            header[slot] = woff
            woff += size
        header[_F_WORK] = off
        header[_F_THETA] = off + woff
        header[_I_WORK] = ioff + 1
        n_iw = _IW_W + 4 * (nv + 1) + nc + 4 * nv + 1
        # one buffer: the integers first (read through an int64 view of the whole buffer),
        # then the floats, so every float offset of the header is shifted by their count
        ni = ioff + 1 + n_iw
        header[list(range(_F_UU0, _F_TOL + 1)) + [_F_LIM, _F_WORK, _F_THETA, _F_H, _F_AM,
                                                  _F_BC]] += ni
        self._F = np.zeros(ni + off + woff + nt)
        self._I = self._F.view(np.int64)
        self._I[:ni] = np.concatenate([header] + iparts + [np.zeros(1 + n_iw, np.int64)])
        self._F[ni:ni + off] = np.concatenate(fd)
        off += ni
        self._fw = self._F[off:off + woff]
        self._iw = self._I[ioff + 1:ni]
        self.theta = self._F[off + woff:off + woff + nt]
        self.x = self._fw[header[_W_V]:header[_W_V] + nv]
        self.u_out = self._fw[header[_W_UOUT]:header[_W_UOUT] + m]
        self.warm_start = bool(warm_start)

    def _call(self, theta: np.ndarray) -> int:
        if theta is self.theta:
            return fast_qp_solve(self._F, self._I)
        saved = self.theta.copy()
        self.theta[:] = theta
        try:
            return fast_qp_solve(self._F, self._I)
        finally:
            theta[:] = self.theta  # the finish step updates u_prev in theta
            self.theta[:] = saved

    def solve(self, theta: np.ndarray, advance: bool = True) -> int:
        """Solve at ``theta`` (the plan in :attr:`x`); returns the :class:`Status` as an int.

        Parameters
        ----------
        theta
            ``(ntheta,)`` parameters; copied into the backend's own vector for the call.
        advance
            Shift the previous working set one step (else reuse it as it is).
        """
        iw = self._iw
        iw[_IW_WARM], iw[_IW_ADV], iw[_IW_FIN] = self.warm_start, advance, 0
        code = self._call(theta)
        iw[_IW_ADV], iw[_IW_FIN] = 1, 1  # the flags the lean entry point expects
        st = code & 15
        self.iterations = code >> 6
        self.status = Status(st)
        return st

    def step(self, theta: np.ndarray) -> int:
        """Solve one closed-loop step and limit the first move (see :func:`fast_qp_solve`):
        the command is in :attr:`u_out`, ``theta[u_prev]`` is updated. Returns the packed code
        ``status + 16 on_magnitude_limit + 32 on_rate_limit + 64 iterations``.

        Parameters
        ----------
        theta
            ``(ntheta,)`` parameters, updated in place (its ``u_prev`` block takes the
            command); pass :attr:`theta` itself to avoid a copy.
        """
        iw = self._iw
        iw[_IW_WARM], iw[_IW_ADV], iw[_IW_FIN] = self.warm_start, 1, 1
        return self._call(theta)

    def entry_point(self):
        """The compiled ``fast_qp_solve`` for exactly the types of this backend's ``(F, I)``,
        bypassing Numba's type dispatch (about a microsecond per call), with the flags of
        :meth:`step` set: ``function(*args)`` solves at :attr:`theta` (the backend's own
        parameter vector, which the caller fills in place)."""
        return self._typed(fast_qp_solve, ())

    def step_entry_point(self):
        """The compiled :func:`fast_qp_step` for this backend's packed buffer, a 1-D float64
        state and a 1-D float64 command of any stride, bypassing Numba's type dispatch, with
        the flags of :meth:`step` set: ``function(F, x, out)`` with ``(F,)`` the returned
        arguments sets the state block of :attr:`theta` to ``x``, solves and writes the
        command to ``out`` (also to :attr:`u_out`). The caller must pass float64 ``(n,)`` and
        ``(m,)`` arrays (the entry point does not check types)."""
        from numba import types

        vec = types.Array(types.float64, 1, "A")
        return self._typed(fast_qp_step, (vec, vec), (self._F,))

    def _typed(self, kernel, extra: tuple, args: tuple | None = None):
        from numba import typeof

        self._iw[_IW_WARM], self._iw[_IW_ADV], self._iw[_IW_FIN] = self.warm_start, 1, 1
        args = (self._F, self._I) if args is None else args
        sig = tuple(typeof(a) for a in args) + extra
        try:
            kernel.compile(sig)
            fn = kernel.overloads[sig].entry_point
        except Exception:  # pragma: no cover - fall back to the dispatcher
            fn = kernel
        return fn, args

    @property
    def at_limit(self) -> bool:
        return bool(self._iw[_IW_SAT])

    @property
    def solved_in_primal(self) -> bool:
        """Whether the last solve was certified from the warm start in the primal (a
        simple-bound working set, see :func:`_primal_check`) rather than by the dual
        iteration."""
        return bool(self._iw[_IW_PRIMAL])

    @property
    def last_iterations(self) -> int:
        return int(self._iw[_IW_IT])

    def reset(self) -> None:
        self._iw[_IW_NW] = 0

    @property
    def working_set(self) -> np.ndarray:
        nv = self.qp.n_variables
        nw = int(self._iw[_IW_NW])
        return self._iw[_IW_W:_IW_W + nw].copy() if nv else np.zeros(0, np.int64)


def warm_up() -> None:
    """Compile (or load from the cache) the kernels once, on a tiny problem."""
    h = np.array([[2.0, 0.5], [0.5, 1.0]])
    a = np.vstack([np.eye(2), np.array([[1.0, -1.0]])])
    qp = ParametricQP(P=h, q0=np.zeros(2), Q=np.eye(2), A=a, l0=-np.ones(3) * 0.1,
                      L=np.zeros((3, 2)), u0=np.ones(3) * 0.1, U=np.zeros((3, 2)), n_plan=2,
                      var_shift=np.arange(2), con_shift=np.array([-1, 0, 2]),
                      box_rows=np.arange(2))
    b = FastBackend(qp, None)
    for t in ([1.0, -2.0], [0.3, 0.1], [5.0, 5.0]):
        th = np.asarray(t, float)
        b.solve(th, True)
        b.step(th)
        fn, args = b.entry_point()
        fn(*args)
        fs, fargs = b.step_entry_point()
        fs(*fargs, th[:0], np.empty(1))
