"""Impulse responses of the linearised UVLM by its wake recurrence (no ``n``-sized products).

The low-rank Smith factors of :mod:`aeroctrl.rom.lowrank` are the impulse responses
``x_k = A^k B`` and ``y_k = (A^T)^k C^T`` of the standard form ``A = E^-1 F``. For the
descriptor model of :mod:`aeroctrl.aero.linear` (states ``[Gamma (K); Gamma_w (Kw);
Gamma' (K)]``, ``E = [[A0, Aw0, 0], [0, I, 0], [-I, 0, dt I]]``, ``F = [[0, 0, 0], [CG, CGw,
0], [-I, 0, 0]]``) one step costs two products with the dense ``K x Kw`` wake AIC ``Aw0``
(forward and adjoint), which read 51 MB each at 9600 states: 87 % of the step's time (profile
in studies/benchmarks/README.md). The wake is a shift register, so both responses reduce to
recurrences on the ``Ns`` trailing-edge strips:

* forward, ``k >= 1``: ``Gamma_k = -Q Gamma_w,k`` with ``Q = A0^-1 Aw0``, the wake row ``i``
  of step ``k`` is the trailing-edge circulation ``h_(k-1-i)`` and
  ``h_k = -sum_i Q_i h_(k-1-i)``, with ``Q_i`` the ``(Ns, Ns)`` block of ``Q`` on the
  trailing-edge rings and wake row ``i``: a ``(Ns, Kw) x (Kw, m)`` product per step
  (``Ns x Kw`` is 40 x 8000 at 9600 states, 2.6 MB), computed in blocks of ``BLOCK`` steps
  (one product with ``BLOCK m`` columns for the entries older than the block, then the
  block's own entries step by step);
* adjoint, ``k >= 2``: ``y_k = [S u_k; v_k; 0]`` (``S`` puts ``u`` on the trailing-edge
  rings), ``v_(k+1)`` is ``v_k - Q_te^T u_k`` shifted up one row, ``u_(k+1)`` its row 0: one
  ``(Kw, Ns) x (Ns, p)`` product per step.

The first snapshots (``x_0``, ``x_1``, ``x_2``, ``y_0``, ``y_1``, ``y_2``) come from the
operator itself, and the structure (``E`` and ``F`` of the model against the UVLM's blocks) is
checked on a random vector before it is used. The Markov parameters are the same inner
products ``y_k^T x_k``, ``y_k^T x_(k+1)`` as in :func:`~aeroctrl.rom.lowrank.impulse_snapshots`
(on the trailing-edge and wake entries, where ``y_k`` is non-zero). The bases
``L_c Z`` and ``L_o U`` are formed at the end: the wake part of ``L_c Z`` by correlating the
trailing-edge history with the coefficients, its circulation and rate parts by two products
with ``Q``; ``L_o U`` likewise from the adjoint's trailing-edge history
(``O(Mw^2 Ns^2 r)``). Memory: the histories, ``8 (N + Mw) Ns (m + p)`` bytes, instead of
``8 n (m + p) N``.

Stopping. The adjoint snapshot norms are exact (``||u_k||`` and ``||v_k||``); the forward
stop test measures each snapshot on its trailing-edge and wake entries ``[h_k; Gamma_w,k]``,
which determine every later snapshot (an exact norm would need the ``K x Kw`` product this
module avoids). The step count therefore differs from the operator path's
(``iteration="operator"``; 912 against 773 at 9600 states); the Gramians are truncated where
the responses have decayed by ``tol`` either way, and the HSVs agree to the truncation error
(tests/rom/test_rom_wake.py; 2e-13 relative at 9600 states,
studies/benchmarks/results/rom.json).
``hsv_error_estimate`` is formed from these norms by the same formula.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import scipy.linalg as sla

from .core import ReductionError
from .snapshots import MAX_STEPS, Snapshots, decayed, tail_estimates

BLOCK = 64
"""Forward steps per block: the contribution of the entries older than the block is one
``(Ns, Kw) x (Kw, BLOCK m)`` product, the block's own entries are added step by step."""


class WakeStructureError(ReductionError):
    """The model is not the linear UVLM's descriptor form that ``solves`` describes."""


def _blocks(solves: Any) -> tuple[np.ndarray, np.ndarray, float, np.ndarray, np.ndarray]:
    """``(A0, Aw0, dt, table, strip_te)`` of a :class:`~aeroctrl.aero.linear.LinearUVLM`, else
    ``WakeStructureError``."""
    try:
        a0, aw0, dt = solves.A0, solves.Aw0, float(solves.dt)
        table, te = solves.wake.table, solves.wake.strip_te
    except AttributeError as exc:
        raise WakeStructureError(f"solves ({type(solves).__name__}) has no UVLM wake blocks "
                                 "(A0, Aw0, dt, wake table)") from exc
    return (np.asarray(a0, float), np.asarray(aw0, float), dt, np.asarray(table, np.int64),
            np.asarray(te, np.int64))


class WakeRecurrence:
    """The trailing-edge recurrences of a linear UVLM's standard form (module notes).

    Parameters
    ----------
    op
        The standard form of the model (:class:`~aeroctrl.rom.lowrank.StandardOperator`).
    solves
        The :class:`~aeroctrl.aero.linear.LinearUVLM` whose blocks the model is made of (the
        same object the model's solves come from).
    check_tol
        Relative tolerance of the check of ``E`` and ``F`` against the blocks (on one random
        vector; the matrices are equal when the model was assembled from them, so the
        difference is round-off).

    Raises
    ------
    WakeStructureError
        The model's states or matrices are not those of the blocks (e.g. gust states).
    """

    def __init__(self, op: Any, solves: Any, check_tol: float = 1e-12) -> None:
        a0, aw0, dt, table, te = _blocks(solves)
        k, kw = a0.shape[0], aw0.shape[1]
        mw, ns = table.shape
        n = op.n
        if n != 2 * k + kw or mw * ns != kw or np.unique(te).size != ns:
            raise WakeStructureError(f"model has {n} states, the UVLM blocks 2 K + Kw = "
                                f"{2 * k + kw} (K = {k}, Kw = {kw}, wake {mw} x {ns})")
        self.op, self.k, self.kw, self.mw, self.ns, self.dt = op, k, kw, mw, ns, dt
        self.table, self.te, self.aw0 = table, te, aw0
        self._check(a0, check_tol)
        self.lu = sla.lu_factor(a0, check_finite=False)
        sel = np.zeros((k, ns))
        sel[te, np.arange(ns)] = 1.0
        q_te = sla.lu_solve(self.lu, sel, trans=1, check_finite=False).T @ aw0  # (Ns, Kw)
        q3 = q_te[:, table]  # (Ns out, Mw, Ns in): Q_i = q3[:, i, :]
        # forward window: position p holds wake row Mw-1-p (oldest first)
        self.q_forward = np.ascontiguousarray(q3[:, ::-1, :].reshape(ns, kw))
        # adjoint: block row i is Q_i^T
        self.q_adjoint = np.ascontiguousarray(q3.transpose(1, 2, 0).reshape(kw, ns))

    def _check(self, a0: np.ndarray, tol: float) -> None:
        """``E v`` and ``F v`` of the model against the blocks, on a seeded random vector."""
        m = self.op.model
        k, kw = self.k, self.kw
        v = np.random.default_rng(0).normal(size=self.op.n)
        g, w, r = v[:k], v[k:k + kw], v[k + kw:]
        e = np.concatenate([a0 @ g + self.aw0 @ w, w, self.dt * r - g])
        shifted = np.zeros(kw)
        shifted[self.table[0]] = g[self.te]
        shifted[self.table[1:]] = w[self.table[:-1]]
        f = np.concatenate([np.zeros(k), shifted, -g])
        for name, mat, ref in (("E", m.E, e), ("F", m.A, f)):
            got = v if mat is None else np.asarray(mat @ v).ravel()
            if np.abs(got - ref).max() > tol * max(np.abs(ref).max(), 1.0):
                raise WakeStructureError(f"the model's {name} is not the UVLM's descriptor "
                                    f"{name} (states [Gamma; Gamma_w; Gamma'])")

    # --- layout -------------------------------------------------------------------------------
    def wake_rows(self, x: np.ndarray) -> np.ndarray:
        """``(Mw, Ns, c)`` wake part of full states, row 0 at the trailing edge.

        Parameters
        ----------
        x
            ``(n, c)`` states ``[Gamma; Gamma_w; Gamma']``.
        """
        return x[self.k + self.table]

    def full_adjoint(self, u: np.ndarray, rows: np.ndarray) -> np.ndarray:
        """``[S u; v; 0]`` ``(n, c)``.

        Parameters
        ----------
        u
            ``(Ns, c)`` values on the trailing-edge rings.
        rows
            ``(Mw, Ns, c)`` wake part ``v``, row 0 at the trailing edge.
        """
        out = np.zeros((self.op.n, u.shape[1]))
        out[self.te] = u
        out[self.k + self.table] = rows
        return out

    def solve_q(self, w: np.ndarray) -> np.ndarray:
        """``Q w = A0^-1 Aw0 w`` ``(K, c)``.

        Parameters
        ----------
        w
            ``(Kw, c)`` wake circulations.
        """
        return sla.lu_solve(self.lu, self.aw0 @ w, check_finite=False)


def _grow(buf: np.ndarray, need: int) -> np.ndarray:
    if need <= buf.shape[0]:
        return buf
    out = np.zeros((max(need, 2 * buf.shape[0]),) + buf.shape[1:])
    out[:buf.shape[0]] = buf
    return out


class WakeSnapshots(Snapshots):
    """:class:`~aeroctrl.rom.lowrank.Snapshots` kept as trailing-edge histories.

    Parameters
    ----------
    markov, info
        As for :class:`~aeroctrl.rom.lowrank.Snapshots`.
    rec
        The recurrence that produced them.
    x, y
        The first forward ``[x_0, x_1]`` and adjoint ``[y_0, y_1, y_2]`` snapshots ``(n, m)``,
        ``(n, p)``.
    hist
        ``(N + Mw + 1, Ns, m)`` forward history: entries ``0 .. Mw-1`` the wake rows of
        ``x_1`` (oldest first), entry ``Mw - 1 + k`` the trailing-edge circulation ``h_k``.
    u_hist
        ``(N - 2, Ns, p)`` adjoint trailing-edge history ``u_2 .. u_(N-1)`` (``y_k = [S u_k;
        v_k; 0]``).
    """

    def __init__(self, markov: np.ndarray, info: dict[str, Any], rec: WakeRecurrence,
                 x: list[np.ndarray], y: list[np.ndarray], hist: np.ndarray,
                 u_hist: np.ndarray) -> None:
        super().__init__([], [], markov, info, rec.op)
        self.rec, self.first_x, self.first_y, self.hist = rec, x, y, hist
        self.u_hist = u_hist

    def combine(self, coef_x: np.ndarray, coef_y: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray]:
        """``(L_c coef_x, L_o coef_y)``, each ``(n, r)`` (module notes).

        Parameters
        ----------
        coef_x
            ``(m N, r)`` coefficients of the controllability factor's columns.
        coef_y
            ``(p N, r)`` coefficients of the observability factor's columns.
        """
        steps = self.steps
        _, p, m = self.markov.shape
        cx = coef_x.reshape(steps, m, -1)
        cy = coef_y.reshape(steps, p, -1)
        out_x = sum(self.first_x[j] @ cx[j] for j in range(min(steps, 2)))
        out_y = sum(self.first_y[j] @ cy[j] for j in range(min(steps, 2)))
        if steps > 2:
            out_x = out_x + self._forward(cx)
            out_y = out_y + self._adjoint(cy)
        return np.asarray(out_x, float), np.asarray(out_y, float)

    def _forward(self, cx: np.ndarray) -> np.ndarray:
        """``sum_(k>=2) x_k cx_k``: wake rows by correlation with the history, then
        ``Gamma = -Q w`` and ``Gamma' = (Gamma_k - Gamma_(k-1)) / dt``."""
        rec, steps = self.rec, self.steps
        mw, ns, m = rec.mw, rec.ns, cx.shape[1]
        r = cx.shape[2]
        ht = np.ascontiguousarray(self.hist.transpose(1, 0, 2))  # (Ns, T, m)
        c = cx[2:].reshape(-1, r)  # rows (k, a), k = 2 .. N-1
        span = (steps - 2) * m
        # window of x_k: history entries k-1 .. k+Mw-2; of x_(k-1): k-2 .. k+Mw-3
        s1 = np.empty((mw, ns, r))
        s0 = np.empty((mw, ns, r))
        for pos in range(mw):
            s1[pos] = ht[:, pos + 1:pos + steps - 1].reshape(ns, span) @ c
            s0[pos] = ht[:, pos:pos + steps - 2].reshape(ns, span) @ c
        w1 = np.zeros((rec.kw, r))
        w0 = np.zeros((rec.kw, r))
        w1[rec.table[::-1]] = s1
        w0[rec.table[::-1]] = s0
        g1, g0 = rec.solve_q(w1), rec.solve_q(w0)
        return np.concatenate([-g1, w1, (g0 - g1) / rec.dt])

    def _adjoint(self, cy: np.ndarray) -> np.ndarray:
        """``sum_(k>=2) y_k cy_k`` from the trailing-edge history ``u_k``: with ``v_k`` row
        ``i`` ``= z_(i+k-2) - sum_(j>=1) Q_(i+j)^T u_(k-j)`` (``z`` the wake of ``y_2``), the sum
        is ``[S T_0; A - sum_j Q_(i+j)^T T_j; 0]``, ``T_j = sum_t u_t cy_(t+j)``,
        ``A_i = sum_t z_(i+t) cy_(t+2)``."""
        rec = self.rec
        mw, ns, r = rec.mw, rec.ns, cy.shape[2]
        c = cy[2:]  # (N-2, p, r): coefficients of y_2 ..
        n_c, p = c.shape[0], c.shape[1]
        ut = np.ascontiguousarray(self.u_hist[:n_c].transpose(1, 0, 2))  # (Ns, N-2, p)
        zt = np.ascontiguousarray(rec.wake_rows(self.first_y[2]).transpose(1, 0, 2))
        rows = np.zeros((mw * ns, r))
        t0 = None
        for j in range(min(mw, n_c)):
            span = n_c - j
            t_j = ut[:, :span].reshape(ns, span * p) @ c[j:].reshape(span * p, r)
            if j == 0:
                t0 = t_j
            else:
                rows[:(mw - j) * ns] -= rec.q_adjoint[j * ns:] @ t_j
        for i in range(mw):
            span = min(n_c, mw - i)
            rows[i * ns:(i + 1) * ns] += zt[:, i:i + span].reshape(ns, span * p) \
                @ c[:span].reshape(span * p, r)
        return rec.full_adjoint(t0, rows.reshape(mw, ns, r))


def wake_snapshots(rec: WakeRecurrence, tol: float = 1e-10, max_steps: int | None = None,
                   progress: bool = False) -> WakeSnapshots:
    """The impulse responses of :func:`~aeroctrl.rom.lowrank.impulse_snapshots` by the
    trailing-edge recurrences, with the same stopping and growth tests (module notes).

    Parameters
    ----------
    rec
        The recurrence of the model.
    tol
        Stop when both responses have decayed by ``tol`` relative to their largest snapshot.
    max_steps
        Upper bound on ``N`` (default ``MAX_STEPS``).
    progress
        Show a tqdm progress bar.

    Raises
    ------
    UnstableResponseError
        The responses grow (unstable model) or do not decay.
    ReductionError
        They decay too slowly to reach ``tol`` within ``max_steps``.
    """
    op = rec.op
    mw, ns, kw = rec.mw, rec.ns, rec.kw
    max_steps = MAX_STEPS if max_steps is None else int(max_steps)
    xs = [op.b.copy()]
    xs.append(op.apply(xs[0]))
    x2 = op.apply(xs[1])
    ys = [op.c.T.copy()]
    ys.append(op.apply_transpose(ys[0]))
    ys.append(op.apply_transpose(ys[1]))
    m, p = xs[0].shape[1], ys[0].shape[1]
    qf, qa = rec.q_forward, rec.q_adjoint
    size = mw + 512
    hist = np.zeros((size, ns, m))  # forward: x_1's wake (oldest first), then h_1, h_2, ...
    hist[:mw] = rec.wake_rows(xs[1])[::-1]
    adj = np.zeros((size, ns, p))  # adjoint: row i of y_k's wake at entry k + i
    adj[2:2 + mw] = rec.wake_rows(ys[2])
    u = ys[2][rec.te].copy()
    wsq = np.einsum("tsa,tsa->t", hist[:mw], hist[:mw]).tolist()  # squares of the entries

    done = 0  # h_1 .. h_done are in the history

    def forward(j: int) -> None:  # h_1 .. h_j into entries Mw .. Mw - 1 + j
        nonlocal hist, done
        while done < j:  # a block of BLOCK steps: the part of the older entries in one GEMM
            j0, b = done + 1, BLOCK
            hist = _grow(hist, mw + j0 + b)
            flat = hist.reshape(-1)
            step = ns * m
            wins = np.lib.stride_tricks.as_strided(
                flat[(j0 - 1) * step:], shape=(kw, b, m),
                strides=(m * flat.itemsize, step * flat.itemsize, flat.itemsize))
            far = -(qf @ wins.reshape(kw, b * m)).reshape(ns, b, m)  # new entries still 0
            base = mw - 1 + j0
            for t in range(b):
                h = far[:, t]
                nt = min(t, mw)  # the block's own entries: the last nt window positions
                if nt:
                    h = h - qf[:, kw - nt * ns:] @ hist[base + t - nt:base + t].reshape(
                        nt * ns, m)
                hist[base + t] = h
                wsq.append(float(np.vdot(h, h)))
            done += b

    forward(1)
    forward(2)
    first_norm = [float(np.sqrt(np.square(xs[0][rec.te]).sum()
                                + np.square(xs[0][rec.k:rec.k + kw]).sum()))]
    mk, nx, ny, us = [], [], [], []
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(desc="low-rank Smith (wake)", unit="step", leave=False)
    t0 = time.perf_counter()
    k = 0
    try:
        while True:
            # forward norm on [h_k; wake_k]: entries k-1 .. k+Mw-1 (k >= 1)
            nx.append(first_norm[0] if k == 0 else float(np.sqrt(sum(wsq[k - 1:k + mw]))))
            if k < 2:
                ny.append(float(np.linalg.norm(ys[k])))
                x_next = xs[1] if k == 0 else x2
                mk.append(ys[k].T @ xs[k])
                mk.append(ys[k].T @ x_next)
            else:
                adj = _grow(adj, k + mw + 2)
                win_y = adj[k:k + mw].reshape(kw, p)
                ny.append(float(np.sqrt(np.vdot(u, u) + np.vdot(win_y, win_y))))
                us.append(u)
                forward(k + 1)
                # wake rows of x_(k+1) (from entry 0) and of x_k (from entry 1), row 0 first
                rows = hist[k - 1:k + mw][::-1].copy()
                mk.append(u.T @ hist[mw - 1 + k] + win_y.T @ rows[1:].reshape(kw, m))
                mk.append(u.T @ hist[mw + k] + win_y.T @ rows[:mw].reshape(kw, m))
            if bar is not None:
                bar.update()
            if decayed(nx, ny, tol, max_steps, "raise max_steps, loosen tol, or use "
                       "algorithm='dense'"):
                break
            if k >= 2:  # advance the adjoint: y_(k+1)
                win_y -= qa @ u
                u = adj[k].copy()
            k += 1
    finally:
        if bar is not None:
            bar.close()
    elapsed = time.perf_counter() - t0
    steps = len(nx)
    # tails: the next snapshots' norms (h_N is already known), continued geometrically at the
    # late decay rate
    x_last_next = float(np.sqrt(sum(wsq[steps - 1:steps + mw])))
    if steps <= 2:
        y_next = float(np.linalg.norm(ys[steps]))
    else:  # y_N: y_(N-1)'s wake less Q_te^T u, shifted up (its row 0 becomes u_N)
        win = adj[steps - 1:steps - 1 + mw].reshape(kw, p) - qa @ u
        y_next = float(np.linalg.norm(win))
    info: dict[str, Any] = {"steps": steps, "tol": tol, "snapshot_time_s": elapsed,
                            "stored": False, "snapshot_memory_gb": 0.0, "iteration": "wake",
                            "history_memory_gb": (hist.nbytes + adj.nbytes) / 2**30}
    info.update(tail_estimates(nx, ny, x_last_next, y_next))
    u_hist = np.array(us) if us else np.zeros((0, ns, p))
    return WakeSnapshots(np.array(mk), info, rec, xs, ys, hist[:mw + steps + 1], u_hist)


__all__ = ["WakeRecurrence", "WakeSnapshots", "WakeStructureError", "wake_snapshots"]
