"""The fast backend's plan check against the hard input and rate bounds, and its factor updates.

The kernel accepts a plan only if every entry ``u`` of every input channel meets ``u_min - tol
<= u <= u_max + tol`` and ``|u - u_prev| <= du_max + tol`` about the same channel's previous
entry (the parameter ``u_prev`` for the first step), ``tol = PLAN_TOLERANCE (1 + |u|)``;
otherwise it reports ``Status.INACCURATE`` (5). The check walks each channel along the plan.
Here a two-input MPC's QP is given no constraint rows at all (every row's bounds infinite), so
the backend's plan is the unconstrained minimiser ``-P^-1 (q0 + Q theta)`` and the bound
check alone decides the status: it must be 5 exactly when the closed-form plan breaks a bound
by more than the tolerance, and the plan must equal the closed form to round-off otherwise.

The primal check of a structured warm start updates the Cholesky factor of its reduced Hessian
between attempts (a row and column deleted when a tree is pinned, inserted when one is freed):
checked against NumPy's factor of the changed matrix.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from aeroctrl.control import MPC
from aeroctrl.control.backends.base import Status
from aeroctrl.control.backends.fast import PLAN_TOLERANCE, FastBackend
from aeroctrl.sim.synthetic import modal_model

U_MAX = 0.1
DU = 0.03


def _violates(plan: np.ndarray, u_prev: np.ndarray) -> tuple[bool, float]:
    """Whether an ``(H, m)`` plan breaks a bound by more than the tolerance, and the smallest
    distance of any entry from its threshold (relative to the tolerance's scale)."""
    prev = np.vstack([u_prev[None, :], plan[:-1]])
    tol = PLAN_TOLERANCE * (1.0 + np.abs(plan))
    margins = np.concatenate([(U_MAX + tol - plan).ravel(), (plan + U_MAX + tol).ravel(),
                              (DU + tol - np.abs(plan - prev)).ravel()])
    return bool(np.any(margins < 0)), float(np.abs(margins).min())


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_plan_check_flags_exactly_the_plans_that_break_a_channel_bound(seed):
    """Random states and previous commands at scales from well inside to well outside the
    bounds: status 5 exactly when the closed-form plan breaks a magnitude or rate bound of
    either channel (each case checked to sit farther than 1e-9 from every threshold, so round-
    off cannot decide it); solved plans equal the closed form to 1e-12 relative (round-off of
    the precomputed P^-1 maps against a direct solve)."""
    model = modal_model(2, seed=0)  # inputs [u, gust], both controlled here: m = 2
    mpc = MPC(model, Q=1.0, R=1.0, H=5, u_max=U_MAX, rate_max=DU / model.dt)
    assert mpc.model.m == 2
    qp = mpc.qp
    free = dataclasses.replace(qp, l0=np.full(qp.l0.shape, -np.inf), L=np.zeros(qp.L.shape),
                               u0=np.full(qp.u0.shape, np.inf), U=np.zeros(qp.U.shape))
    b = FastBackend(free, mpc.problem, warm_start=False)
    rng = np.random.default_rng(seed)
    seen = {True: 0, False: 0}
    for scale in (1e-4, 1e-3, 1e-2, 3e-2, 1e-1, 1.0):
        for _ in range(8):
            x = rng.standard_normal(model.n_states) * scale
            u_prev = rng.uniform(-1.0, 1.0, 2) * min(0.05, scale)
            th = mpc.theta(x, u_prev=u_prev)
            v = -np.linalg.solve(qp.P, qp.q0 + qp.Q @ th)
            plan = v[:qp.n_plan].reshape(5, 2)
            bad, margin = _violates(plan, u_prev)
            if margin < 1e-9:
                continue
            b.reset()
            st = b.solve(th.copy(), False)
            assert st == (Status.INACCURATE if bad else Status.SOLVED), (scale, plan)
            if not bad:
                np.testing.assert_allclose(b.x, v, rtol=1e-12, atol=1e-12 * np.abs(v).max())
            seen[bad] += 1
    assert seen[True] >= 5 and seen[False] >= 5  # both outcomes exercised


@pytest.mark.parametrize("n", [1, 2, 7, 26])
def test_cholesky_row_updates_match_a_fresh_factor(n):
    """The primal check's factor updates between attempts: deleting row and column ``a`` of a
    factored SPD matrix (a tree pinned) and inserting one at ``a`` (a tree freed), at every
    position, give the Cholesky factor of the changed matrix to 1e-12 relative (round-off of
    ``O(n)`` rotations on a matrix of condition number about 1e2)."""
    from aeroctrl.control.backends.fast_primal import _cholesky_delete, _cholesky_insert

    rng = np.random.default_rng(n)
    g = rng.standard_normal((n + 1, n + 1))
    big = g @ g.T + (n + 1) * np.eye(n + 1)
    for a in range(n + 1):
        keep = [i for i in range(n + 1) if i != a]
        # delete: factor of big (n + 1), then without row/column a
        lf = np.zeros((n + 2) ** 2)
        lf[:(n + 1) ** 2] = np.linalg.cholesky(big).ravel()
        _cholesky_delete(lf, n + 1, a)
        ref = np.linalg.cholesky(big[np.ix_(keep, keep)])
        got = np.tril(lf[:n * n].reshape(n, n))
        np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12 * np.abs(ref).max())
        # insert: factor of the small matrix, then row/column a of big inserted
        lf = np.zeros((n + 1) ** 2 + 2 * (n + 1))
        lf[:n * n] = np.linalg.cholesky(big[np.ix_(keep, keep)]).ravel()
        assert _cholesky_insert(lf, n, a, big[a].copy())
        ref = np.linalg.cholesky(big)
        got = np.tril(lf[:(n + 1) ** 2].reshape(n + 1, n + 1))
        np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12 * np.abs(ref).max())
    # an inserted row that makes the matrix indefinite is refused
    lf = np.zeros((n + 1) ** 2 + 2 * (n + 1))
    lf[:n * n] = np.linalg.cholesky(big[:n, :n]).ravel()
    bad = big[n].copy()
    bad[n] = -1.0
    assert not _cholesky_insert(lf, n, n, bad)
