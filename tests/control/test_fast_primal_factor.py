"""The fast backend's primal check of a structured warm start: its Cholesky factor and its
corrections past the first attempt.

* The reduced Hessian's factor is computed in right-looking (outer-product) order
  (:func:`~aeroctrl.control.backends.fast_primal._cholesky_factor`): checked against NumPy's
  factor of the same matrix, and refused at a matrix that is not positive definite.
* A warm start offered with more rows than degrees of freedom is corrected in the primal even
  when a dropped pin leaves as many degrees of freedom as rows, the factor then being an
  update of the previous attempt's (it used to go to the dual iteration there): on random
  box-constrained QPs whose solution pins exactly half of the variables, started from that
  set plus one wrong pin, the plan must be the exact solution, found by enumerating every
  active set (closed form: the KKT system of each sign pattern).
* When every row is a unit simple bound (box rows only) the kernel gathers the rows' values
  at the unconstrained minimiser from it instead of summing them again: flagged only then,
  and the commands along a closed loop equal those with the flag cleared bit for bit (the
  same sums in the same order).
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from aeroctrl.control.backends.base import Status
from aeroctrl.control.backends.fast import FastBackend
from aeroctrl.control.backends.fast_layout import _IW_NW, _IW_W, _UNIT_ROWS
from aeroctrl.control.backends.fast_primal import _cholesky_factor
from aeroctrl.control.qp import ParametricQP


@pytest.mark.parametrize("n", [1, 2, 7, 20, 33])
def test_right_looking_factor_matches_numpy(n):
    """Well-conditioned random SPD matrices (``M M' + n I``): the factor equals NumPy's to
    1e-13 of its largest entry (both backward stable; cond <= ~10 here, so the two orders of
    summation differ by a few ulps)."""
    rng = np.random.default_rng(n)
    m = rng.standard_normal((n, n))
    s = m @ m.T + n * np.eye(n)
    lf = np.zeros(n * (n + 1))
    lf[:n * n] = np.tril(s).ravel() + np.triu(np.full((n, n), np.nan), 1).ravel()
    assert _cholesky_factor(lf, n)
    got = np.tril(lf[:n * n].reshape(n, n))
    ref = np.linalg.cholesky(s)
    assert np.abs(got - ref).max() <= 1e-13 * np.abs(ref).max()


def test_right_looking_factor_refuses_an_indefinite_matrix():
    """``diag(1, -1)`` has a negative second pivot; a NaN pivot is refused too."""
    lf = np.array([1.0, 0.0, 0.0, -1.0, 0.0, 0.0])
    assert not _cholesky_factor(lf, 2)
    lf = np.array([np.nan, 0.0])
    assert not _cholesky_factor(lf, 1)


def _box_qp(h: np.ndarray, bound: float) -> ParametricQP:
    """``min 1/2 v'Hv + theta'v, |v_i| <= bound``: box rows only, theta the linear term."""
    n = h.shape[0]
    return ParametricQP(P=h, q0=np.zeros(n), Q=np.eye(n), A=np.eye(n),
                        l0=-bound * np.ones(n), L=np.zeros((n, n)), u0=bound * np.ones(n),
                        U=np.zeros((n, n)), n_plan=n, var_shift=np.arange(n),
                        con_shift=np.arange(n), box_rows=np.arange(n))


def _enumerated(h: np.ndarray, q: np.ndarray, bound: float) -> tuple[np.ndarray, np.ndarray]:
    """The exact solution by enumeration: each variable free, at ``-bound`` or ``+bound``;
    the pattern whose KKT point is feasible with non-negative multipliers (unique: H is
    positive definite). Returns the plan and the pattern (-1, 0, +1 per variable)."""
    n = h.shape[0]
    for pattern in itertools.product((0, -1, 1), repeat=n):
        s = np.asarray(pattern)
        fixed = s != 0
        v = np.where(fixed, s * bound, 0.0)
        free = ~fixed
        if free.any():
            v[free] = np.linalg.solve(h[np.ix_(free, free)],
                                      -(q[free] + h[np.ix_(free, fixed)] @ v[fixed]))
        g = h @ v + q  # the gradient; at a pin s_i g_i <= 0 (multiplier -s_i g_i >= 0)
        if (np.all(np.abs(v[free]) <= bound * (1 + 1e-12))
                and np.all(-s[fixed] * g[fixed] >= -1e-12)):
            return v, s
    raise AssertionError("no KKT point")


@pytest.mark.parametrize("seed", range(6))
def test_correction_past_half_pinned_is_the_exact_solution(seed):
    """Six variables, a random positive definite Hessian and a linear term scaled until the
    solution pins exactly three: the warm start is those three pins plus a wrong pin on a
    free variable (four rows, two degrees of freedom). The primal check drops the wrong pin
    (three rows, three degrees of freedom: past its first attempt, so it continues) and must
    certify the exact solution: plan within 1e-12 of the enumerated one (a 6 x 6 well-
    conditioned system solved twice: round-off ~1e-15), the same working set, and solved in
    the primal (the path this test is about; the dual iteration would give the same plan)."""
    rng = np.random.default_rng(40 + seed)
    n, bound = 6, 1.0
    found = None
    for _ in range(200):
        m = rng.standard_normal((n, n))
        h = m @ m.T + n * np.eye(n)
        q = rng.standard_normal(n) * rng.uniform(5.0, 40.0)
        v, s = _enumerated(h, q, bound)
        if np.count_nonzero(s) == n // 2:
            found = h, q, v, s
            break
    assert found is not None
    h, q, v, s = found
    b = FastBackend(_box_qp(h, bound), None)
    pins = np.nonzero(s)[0]
    wrong = int(np.nonzero(s == 0)[0][0])
    rows = np.sort(np.append(pins, wrong))
    # the wrong pin on the side the unconstrained direction does not push it to
    signs = np.array([s[r] if r != wrong else -np.sign(v[wrong]) or 1 for r in rows])
    nv = n
    iw = b._iw
    iw[_IW_NW] = rows.size
    iw[_IW_W:_IW_W + rows.size] = rows
    iw[_IW_W + nv + 1:_IW_W + nv + 1 + rows.size] = signs
    st = b.solve(q, advance=False)
    assert st == Status.SOLVED
    assert np.abs(b.x - v).max() <= 1e-12
    assert sorted(b.working_set.tolist()) == pins.tolist()
    assert b.solved_in_primal


def test_unit_row_gather_is_flagged_for_box_rows_and_exact():
    """A box-only MPC (H = 20, |u| <= 2 deg) is flagged, the same with a rate bound (pair rows)
    and with an output bound (soft, general rows) are not; along 200 closed-loop
    steps of a gust (saturating) the box-only commands with the flag set and cleared (the
    header entry, read on every call) are equal bit for bit."""
    from aeroctrl.aero.gusts import one_minus_cos
    from aeroctrl.control import MPC
    from aeroctrl.sim import LinearPlant
    from aeroctrl.sim.synthetic import modal_model

    m = modal_model(3, seed=3)
    u_max = np.radians(2.0)
    kw = dict(Q=1.0, R=1.0, H=20, u_max=u_max, disturbance_inputs=[1])
    box = MPC(m, **kw)
    assert box.backend._I[_UNIT_ROWS] == 1
    assert MPC(m, rate_max=np.radians(60.0), **kw).backend._I[_UNIT_ROWS] == 0
    assert MPC(m, y_max=0.01, **kw).backend._I[_UNIT_ROWS] == 0
    steps = 200
    g = one_minus_cos(20.0, 20.0, front=-4.0).samples(steps, m.dt, 140.0)
    runs = []
    for flag in (1, 0):
        box.reset()
        box.backend._I[_UNIT_ROWS] = flag
        plant = LinearPlant(m, disturbance=g[:, None], disturbance_inputs=[1])
        plant.reset()
        us = []
        for _ in range(steps):
            u = box.step(plant.state)
            us.append(float(u[0]))
            plant.step(u)
        runs.append(np.asarray(us))
    assert np.sum(np.abs(runs[0]) >= u_max * (1 - 1e-9)) >= 10  # the bound binds
    assert np.array_equal(runs[0], runs[1])
