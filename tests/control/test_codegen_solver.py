"""The exported C solver's incremental quantities against a from-scratch solve.

The generated C keeps the forward-solved right-hand side of the working set, the factor of its
Gram matrix and the multipliers up to date row by row, computes the primal residual only on
the rows outside the working set and adds the rows that a warm start's solution violates in one
block. Each of these is exact up to round-off, so the C plan must equal the ``fast`` backend's
plan (the unique solution of the strictly convex QP, which the KKT certificate of either
solver decides) whatever path either takes. Checked on random states from tiny (few rows
active) to large (every input row at a bound), each step warm-started from an unrelated
previous solve or, every fourth step, cold after ``init``. Tolerance 1e-9 rad on every entry of
the plan: the plan is at most 0.09 rad (5 deg) and both solvers stop on a primal tolerance of
1e-9 on constraint values of that size; 2.3e-12 (H = 12) and 4.0e-11 (H = 30) are measured.
"""

from __future__ import annotations

import numpy as np
import pytest

from aeroctrl.control.codegen import NativeController, compile_shared, export_c, find_compiler
from aeroctrl.control.mpc import MPC
from aeroctrl.sim.synthetic import modal_model

pytestmark = pytest.mark.skipif(find_compiler() is None,
                                reason="no C compiler (cc/gcc/clang or $CC) on this machine")


@pytest.mark.parametrize("horizon", [12, 30])
def test_plan_equals_the_fast_backend_on_random_states(tmp_path, horizon):
    mpc = MPC(modal_model(4, seed=3), Q=1.0, R=1.0, H=horizon, u_max=np.radians(5.0),
              rate_max=np.radians(60.0), disturbance_inputs=[1])
    exp = export_c(mpc, tmp_path, name="ctl")
    ctl = NativeController(exp, compile_shared(exp))
    rng = np.random.default_rng(7)
    active, worst = [], 0.0
    for t in range(80):
        if t % 4 == 0:
            mpc.reset()
            ctl.init()
        x = rng.normal(size=mpc.model.n) * rng.choice([0.003, 0.01, 0.03, 0.1, 1.0])
        w = rng.normal(size=(1, 1))
        mpc.step(x, w)
        ctl.step(x, w)
        assert ctl.status == 0  # solved, not a fallback
        worst = max(worst, float(np.abs(ctl.plan - mpc.backend.x).max()))
        active.append(ctl.active)
    assert worst <= 1e-9
    active = np.array(active)
    nv = exp.sizes["nv"]
    # the set exercises every regime: few rows, partial and full working sets
    assert active.min() <= nv // 3 and np.any((active > nv // 3) & (active < nv))
    assert active.max() == nv
