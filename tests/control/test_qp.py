"""The condensed and sparse QPs against a direct evaluation of the MPC cost (eq 6.5)."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from aeroctrl.control import MPC
from aeroctrl.control.qp import condense, sparse_qp

U_MAX = np.radians(10.0)


def _mpc(modal, **kw):
    return MPC(modal, Q=1.0, R=0.5, H=12, Qy=[2.0, 1.0], u_max=U_MAX, rate_max=np.radians(300),
               y_max=0.05, y_min=-0.04, disturbance_inputs=[1], preview=True, **kw)


def test_condensed_objective_matches_the_simulated_cost_up_to_a_constant(modal):
    mpc = _mpc(modal)
    pr, qp = mpc.problem, mpc.qp
    rng = np.random.default_rng(0)
    th = mpc.theta(rng.standard_normal(8) * 1e-2, offset=rng.standard_normal(8) * 1e-4,
                   x_ref=rng.standard_normal(8) * 1e-3, u_ref=[0.01], y_ref=[1e-3, -2e-3],
                   preview=rng.standard_normal((12, 1)))
    diffs = []
    for _ in range(4):
        plan = rng.standard_normal((12, 1)) * 0.05
        s = pr.slacks(plan, th)
        v = np.concatenate([plan.ravel(), s])
        diffs.append(pr.cost(plan, th, s) - qp.objective(v, th))
    np.testing.assert_allclose(diffs, diffs[0], rtol=1e-9, atol=1e-12)


def test_sparse_qp_has_the_same_objective_and_constraints(modal):
    mpc = _mpc(modal)
    pr = mpc.problem
    dense, sparse = condense(pr), sparse_qp(pr)
    rng = np.random.default_rng(1)
    th = mpc.theta(rng.standard_normal(8) * 1e-2, preview=rng.standard_normal((12, 1)),
                   u_prev=[0.01])
    plan = rng.standard_normal((12, 1)) * 0.05
    x, _ = pr.simulate(plan, th)
    s = pr.slacks(plan, th)
    v_dense = np.concatenate([plan.ravel(), s])
    v_sparse = np.concatenate([plan.ravel(), x[1:].ravel(), s])
    # objectives differ by the same constant for any plan
    plan2 = plan * -0.5
    x2, _ = pr.simulate(plan2, th)
    s2 = pr.slacks(plan2, th)
    d1 = sparse.objective(v_sparse, th) - dense.objective(v_dense, th)
    d2 = (sparse.objective(np.concatenate([plan2.ravel(), x2[1:].ravel(), s2]), th)
          - dense.objective(np.concatenate([plan2.ravel(), s2]), th))
    assert abs(d1 - d2) < 1e-9 * max(1.0, abs(d1))
    # the dynamics rows hold with equality, the others agree on feasibility
    q, lo, hi = sparse.vectors(th)
    av = sp.csr_matrix(sparse.A) @ v_sparse
    n_dyn = 12 * 8
    np.testing.assert_allclose(av[:n_dyn], lo[:n_dyn], atol=1e-12)
    qd, lod, hid = dense.vectors(th)
    avd = dense.A @ v_dense
    feas_d = np.all((avd >= lod - 1e-12) & (avd <= hid + 1e-12))
    feas_s = np.all((av >= lo - 1e-12) & (av <= hi + 1e-12))
    assert feas_d == feas_s


def test_shift_maps_point_one_step_ahead(modal):
    mpc = _mpc(modal)
    qp = mpc.qp
    m, h = 1, 12
    # the input plan: new u_i takes old u_{i+1}, the last repeats
    np.testing.assert_array_equal(qp.var_shift[:h], np.r_[np.arange(1, h), h - 1])
    # box rows: new row i takes old row i + 1, the last has no source
    box = qp.box_rows
    np.testing.assert_array_equal(qp.con_shift[box[:-1]], box[1:])
    assert qp.con_shift[box[-1]] == -1
    assert m == 1
