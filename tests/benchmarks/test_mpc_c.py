"""The exported-C benchmark's smoke run: every case, the export's agreement with the ``fast``
backend and the iteration bound of each horizon present."""

from __future__ import annotations

import numpy as np
import pytest

from aeroctrl.control.codegen import find_compiler


@pytest.mark.skipif(find_compiler() is None, reason="no C compiler on this machine")
def test_mpc_c_smoke():
    from aeroctrl.benchmarks import mpc_c

    r = mpc_c.run(smoke=True, peers=False)
    names = {c["name"] for c in r["cases"]}
    assert {"c_from_c", "c_ctypes", "fast"} <= names
    assert r["export"]["first_move_vs_fast_max_abs_rad"] <= 1e-9
    b = r["iteration_bound"]
    assert b["cap"] >= 1 and [x["horizon"] for x in b["by_horizon"]] == r["horizons"]
    for x in b["by_horizon"]:
        assert x["cap"] >= x["worst_design"] and x["unsolved_uncapped"] == 0
        assert x["steps_at_cap"] == 0 and x["max_abs_command_difference"] == 0.0
    c = next(c for c in r["cases"] if c["name"] == "c_from_c")
    assert (c["code_bytes"] is None or c["code_bytes"] > 0) and c["ram_bytes"] > 0
    assert c["tail"]["replays"] == mpc_c.TAIL_REPLAYS["smoke"]
    assert c["tail"]["iterations_max"] == c["max_iterations_in_run"]


def test_tail_study_separates_preemption_from_work():
    # Three steps replayed four times (times in s). Step 2 is slow by its work (40 us at its
    # fastest, 9 iterations); one replay of step 0 is preempted (5 ms against 1 us). Every
    # number below follows from these samples exactly.
    from aeroctrl.benchmarks import mpc_c

    us = np.array([[1.0, 2.0, 40.0],
                   [5000.0, 2.0, 41.0],
                   [1.0, 3.0, 40.0],
                   [1.5, 2.0, 42.0]])
    t = mpc_c.tail_study(us.ravel() * 1e-6, np.array([1, 2, 9]), 4, None, goal_us=30.0,
                         slowest=2)
    assert t["samples"] == 12 and t["max"] == pytest.approx(5000.0)
    assert t["p50"] == pytest.approx(np.percentile(us, 50))
    assert t["p99_9"] == pytest.approx(np.percentile(us, 99.9))
    assert t["work_max"] == pytest.approx(40.0) and t["work_p50"] == pytest.approx(2.0)
    assert t["samples_over_goal"] == 5 and t["over_goal_preempted"] == 1
    assert t["steps_over_goal_at_fastest"] == 1
    assert t["steps_over_goal_at_fastest_min_iterations"] == 9
    assert t["iterations_max"] == 9 and t["goal_met"] is False
    assert [(r["step"], r["iterations"]) for r in t["slowest"]] == [(0, 1), (2, 9)]
    assert t["slowest"][0]["step_fastest_us"] == pytest.approx(1.0)
    assert t["work_us_per_iteration_median"] == pytest.approx(np.median([2.0 / 2, 40.0 / 9]))
