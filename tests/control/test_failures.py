"""Infeasibility and failure: soft constraints keep the QP feasible, failed solves fall back
to the shifted plan or the saturated LQR, counted, never a NaN command."""

from __future__ import annotations

import numpy as np
import pytest

from aeroctrl.control import MPC, Fallback, Status
from aeroctrl.control.backends.base import Backend

U_MAX = np.radians(10.0)


def test_soft_output_bounds_keep_the_qp_feasible(modal):
    for backend in ("fast", "osqp"):
        mpc = MPC(modal, Q=1.0, R=1.0, H=20, u_max=U_MAX, y_max=1e-4, y_min=-1e-4,
                  disturbance_inputs=[1], backend=backend)
        x = np.random.default_rng(0).standard_normal(8)  # far outside the soft bounds
        u = mpc.step(x)
        assert mpc.info.status == Status.SOLVED and np.all(np.isfinite(u))
        plan = mpc.plan
        assert mpc.problem.slacks(plan, mpc.theta(x, u_prev=np.zeros(1))).max() > 0


def test_infeasible_terminal_set_falls_back(modal):
    f = np.vstack([np.eye(8), -np.eye(8)]) / 1e-3  # |x_H| <= 1e-3
    mpc = MPC(modal, Q=1.0, R=1.0, H=5, u_max=U_MAX, terminal_set=f, disturbance_inputs=[1])
    small = np.zeros(8)
    u0 = mpc.step(small)  # feasible: a plan exists
    assert mpc.info.fallback is None and np.all(u0 == 0)
    big = np.ones(8)
    u1 = mpc.step(big)  # infeasible: the shifted previous plan
    assert mpc.info.status == Status.INFEASIBLE and mpc.info.fallback is Fallback.SHIFTED_PLAN
    assert mpc.counters.fallback_shifted_plan == 1 and np.all(np.isfinite(u1))
    for _ in range(6):  # the plan runs out: the saturated LQR
        u = mpc.step(big)
    assert mpc.counters.fallback_lqr >= 1 and np.all(np.abs(u) <= U_MAX)
    lqr_mpc = MPC(modal, Q=1.0, R=1.0, H=5, u_max=U_MAX, terminal_set=f,
                  disturbance_inputs=[1], fallback=Fallback.LQR)
    u = lqr_mpc.step(big)
    assert lqr_mpc.info.fallback is Fallback.LQR
    np.testing.assert_allclose(u, np.clip(-lqr_mpc.K @ big, -U_MAX, U_MAX))


def test_iteration_limit_is_a_counted_failure(modal):
    mpc = MPC(modal, Q=1.0, R=1.0, H=30, u_max=U_MAX, rate_max=np.radians(50),
              disturbance_inputs=[1], backend_options={"max_iterations": 1})
    u = mpc.step(np.random.default_rng(1).standard_normal(8))
    assert mpc.info.status == Status.MAX_ITERATIONS
    assert mpc.counters.solver_failures == 1 and mpc.counters.fallback_lqr == 1
    assert np.all(np.isfinite(u)) and np.all(np.abs(u) <= np.radians(50) * modal.dt + 1e-15)


class _Broken(Backend):
    name = "broken"

    def solve(self, theta, advance=True):
        self.x[:] = np.nan
        return int(Status.NUMERICAL)


def test_a_failing_backend_never_commands_nan(modal):
    mpc = MPC(modal, Q=1.0, R=1.0, H=10, u_max=U_MAX, disturbance_inputs=[1], backend=_Broken)
    rng = np.random.default_rng(3)
    for _ in range(5):
        u = mpc.step(rng.standard_normal(8))
        assert np.all(np.isfinite(u)) and np.all(np.abs(u) <= U_MAX)
    assert mpc.counters.solver_failures == 5 and mpc.counters.fallback_lqr == 5


def test_nonfinite_measurement_holds_the_previous_command(modal):
    mpc = MPC(modal, Q=1.0, R=1.0, H=10, u_max=U_MAX, disturbance_inputs=[1])
    u0 = mpc.step(np.full(8, 0.01))
    x = np.full(8, 0.01)
    x[2] = np.nan
    u1 = mpc.step(x)
    np.testing.assert_array_equal(u0, u1)
    assert mpc.counters.nonfinite_measurements == 1


def test_reset_clears_the_state(modal):
    mpc = MPC(modal, Q=1.0, R=1.0, H=10, u_max=U_MAX, disturbance_inputs=[1])
    a = [mpc.step(np.full(8, 0.05)) for _ in range(3)]
    mpc.reset()
    assert np.all(mpc.u_prev == 0) and mpc.counters.steps == 0
    b = [mpc.step(np.full(8, 0.05)) for _ in range(3)]
    np.testing.assert_allclose(a, b, rtol=0, atol=0)


def test_bad_arguments_are_clear_errors(modal):
    with pytest.raises(ValueError, match="backend"):
        MPC(modal, Q=1.0, backend="gurobi", disturbance_inputs=[1])
    with pytest.raises(ValueError, match="horizon"):
        MPC(modal, Q=1.0, H=0, disturbance_inputs=[1])
    with pytest.raises(ValueError, match="Q: shape"):
        MPC(modal, Q=np.eye(3), disturbance_inputs=[1])
    with pytest.raises(ValueError, match="preview"):
        MPC(modal, Q=1.0, preview=True)
