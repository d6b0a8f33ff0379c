"""No silent misuse in closed loops: plant/controller sample times, disturbance shapes and
inputs, measurements by name, end-of-run warnings that count fallbacks and missing previews,
consistent limit metrics, and progress bars that show without a terminal."""

from __future__ import annotations

import sys
import warnings

import numpy as np
import pytest

from aeroctrl.control import LQR, MPC, KalmanFilter
from aeroctrl.lti import DiscreteLTI
from aeroctrl.sim import (
    ClosedLoopWarning,
    LinearPlant,
    ZeroInput,
    run_closed_loop,
    saturation_fraction,
)
from aeroctrl.sim.synthetic import modal_model

U_MAX = np.radians(10.0)


@pytest.fixture(scope="module")
def model():
    m = modal_model(3, seed=1)
    return DiscreteLTI(m.A, m.B, m.C, m.D, m.dt, input_names=("flap", "gust w/V"),
                       output_names=("root_bending_strain", "root_torsion_strain"))


@pytest.fixture(scope="module")
def gust(model):
    t = np.arange(200) * model.dt
    return np.where(t < 0.1, 0.5 * (1 - np.cos(2 * np.pi * t / 0.1)), 0.0) * 0.1


def test_sample_times_that_differ_are_an_error(model, gust):
    other = DiscreteLTI(model.A, model.B, model.C, model.D, 2.54e-3,
                        input_names=model.input_names)
    lqr = LQR(other, Q=1.0, u_max=U_MAX, disturbance_inputs=[1])
    plant = LinearPlant(model, disturbance_inputs=[1])
    with pytest.raises(ValueError, match=r"plant's sample time is 1.633 ms, the controller's "
                                         r"model's 2.54 ms"):
        run_closed_loop(plant, lqr, gust, measure="state")
    with pytest.raises(ValueError, match="dt's 2 ms"):
        run_closed_loop(plant, ZeroInput(1), gust, dt=2e-3)


def test_disturbance_misuse_is_an_error(model, gust):
    with pytest.raises(ValueError, match=r"disturbance_inputs=\[1\]"):
        LinearPlant(model, disturbance=gust)                  # the gust input forgotten
    with pytest.raises(ValueError, match=r"disturbance has shape \(200, 3\), expected \(N, 1\)"):
        LinearPlant(model, disturbance=np.zeros((200, 3)), disturbance_inputs=[1])
    bare = DiscreteLTI(model.A, model.B, model.C, model.D, model.dt)
    with pytest.raises(ValueError, match="disturbance_inputs is empty"):
        LinearPlant(bare, disturbance=gust)
    plant = LinearPlant(bare, disturbance_inputs=())
    with pytest.raises(ValueError, match="u has 1 entries, the plant has 2 commanded inputs"):
        plant.step([0.0])


def test_estimator_outputs_by_name_and_measure_options(model, gust):
    """The reported 'operands could not be broadcast (3,) (2,)': a plant with three outputs and
    a Kalman filter on two of them works with the default measurement (by name), and with the
    names or a function given explicitly, all alike."""
    wide = DiscreteLTI(model.A, model.B, np.vstack([model.C, model.C[:1]]),
                       np.vstack([model.D, model.D[:1]]), model.dt, input_names=model.input_names,
                       output_names=("tip", "root_bending_strain", "root_torsion_strain"))
    wide = wide.with_output_map(np.eye(3)[[2, 0, 1]],
                                ("tip", "root_bending_strain", "root_torsion_strain"))
    plant = LinearPlant(wide, disturbance_inputs=[1])
    kf = KalmanFilter(model, 1e-6, 1e-6, disturbance_inputs=[1])
    mpc = MPC(model, Q=1.0, H=20, u_max=U_MAX, disturbance_inputs=[1], estimator=kf)
    runs = [run_closed_loop(plant, mpc, gust, measure=m)
            for m in (None, ["root_bending_strain", "root_torsion_strain"],
                      lambda pl, y: y[1:])]
    for r in runs[1:]:
        np.testing.assert_array_equal(r.inputs, runs[0].inputs)
    assert np.abs(runs[0].inputs).max() > 0
    with pytest.raises(ValueError, match="no plant output named"):
        run_closed_loop(plant, mpc, gust, measure=["root_strain"])
    with pytest.raises(ValueError, match="measure='state'"):
        run_closed_loop(plant, LQR(model, Q=1.0, disturbance_inputs=[1]), gust)  # outputs


def test_a_preview_mpc_without_a_gust_warns_with_the_count(model, gust):
    mpc = MPC(model, Q=1.0, H=20, u_max=U_MAX, disturbance_inputs=[1], preview=True)
    plant = LinearPlant(model, disturbance_inputs=[1])
    with pytest.warns(ClosedLoopWarning, match="50 of 50 steps had no preview"):
        run_closed_loop(plant, mpc, 50, measure="state")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        res = run_closed_loop(plant, mpc, gust, measure="state")   # the gust: previewed
    assert res.counters["missing_preview"] == 0
    with pytest.raises(ValueError, match=r"preview has shape \(200, 2\)"):
        run_closed_loop(plant, mpc, gust, measure="state", preview=np.zeros((200, 2)))


def test_fallbacks_end_with_a_warning_that_counts_them(model, gust):
    f = np.vstack([np.eye(6), -np.eye(6)]) / 1e-6    # an infeasible terminal set
    mpc = MPC(model, Q=1.0, H=5, u_max=U_MAX, terminal_set=f, disturbance_inputs=[1])
    plant = LinearPlant(model, disturbance_inputs=[1])
    with pytest.warns(ClosedLoopWarning, match=r"of 200 solves failed and fell back "
                                               r"\(\d+ to the shifted plan, \d+ to the saturated "
                                               r"LQR\); see result.counters") as rec:
        res = run_closed_loop(plant, mpc, gust, measure="state", label="terminal")
    assert str(res.counters["solver_failures"]) in str(rec[0].message)
    assert res.counters["solver_failures"] > 100


def test_limit_metrics_match_the_counters(model, gust):
    rate = np.radians(30.0)
    lqr = LQR(model, Q=10.0, R=0.01, u_max=np.radians(2.0), rate_max=rate,
              disturbance_inputs=[1])
    plant = LinearPlant(model, disturbance_inputs=[1])
    res = run_closed_loop(plant, lqr, gust * 100, measure="state")
    c, m = res.counters, res.metrics()
    assert c["on_input_limit"] > 0 and c["on_rate_limit"] > 0
    assert m["input_limit_fraction"] == pytest.approx(c["on_input_limit"] / res.steps)
    assert m["rate_limit_fraction"] == pytest.approx(c["on_rate_limit"] / res.steps)
    assert m["saturation_fraction"] == pytest.approx(c["saturated"] / res.steps)
    assert saturation_fraction(res, kind="input") == m["input_limit_fraction"]


def test_progress_bars_show_without_a_terminal(model, gust, capsys):
    assert not sys.stderr.isatty()
    run_closed_loop(LinearPlant(model, disturbance_inputs=[1]), ZeroInput(1), gust,
                    progress=True, label="bar test")
    assert "bar test" in capsys.readouterr().err


def test_first_compilation_is_announced(capsys, monkeypatch):
    from numba import njit

    from aeroctrl._progress import compile_notice

    monkeypatch.setenv("AEROCTRL_COMPILE_NOTICE", "1")

    @njit  # not cached: compiles here
    def twice(x):
        return 2.0 * x

    with compile_notice("test kernels"):
        assert twice(1.5) == 3.0
    err = capsys.readouterr().err
    assert "compiled 1 Numba kernels in" in err and "(test kernels)" in err
    with compile_notice("again"):   # already compiled: silent
        twice(2.5)
    assert "compiled" not in capsys.readouterr().err


def test_result_repr_and_output_by_name(model, gust):
    res = run_closed_loop(LinearPlant(model, disturbance_inputs=[1]), ZeroInput(1), gust,
                          label="open loop")
    text = repr(res)
    assert len(text) < 300 and "200 steps" in text and "root_bending_strain" in text
    np.testing.assert_array_equal(res.output("root_torsion_strain"), res.outputs[:, 1])
    with pytest.raises(KeyError, match="allowed"):
        res.output("lift")


def test_a_linear_plant_refuses_nonfinite_commands_and_disturbances(model, gust):
    plant = LinearPlant(model, disturbance=gust, disturbance_inputs=[1])
    for bad in (None, [np.nan], np.inf, "up", [0.1, 0.2]):
        with pytest.raises(ValueError, match="LinearPlant.step: u") as exc:
            plant.step(bad)
        assert "\n" not in str(exc.value)
    assert plant.k == 0
    bad_gust = gust.copy()
    bad_gust[7] = np.nan
    with pytest.raises(ValueError, match="disturbance sample 7 is not finite"):
        plant.set_disturbance(bad_gust)


def test_the_result_lists_what_did_not_run_as_designed(model, gust):
    """Controller events reach ``result.warnings`` as well as the ClosedLoopWarning."""
    plant = LinearPlant(model, disturbance=gust, disturbance_inputs=[1])
    mpc = MPC(model, Q=1.0, H=10, u_max=U_MAX, preview=True, disturbance_inputs=[1])
    with pytest.warns(ClosedLoopWarning, match="no preview"):
        res = run_closed_loop(plant, mpc, gust, measure="state", preview=False)
    assert len(res.warnings) == 1 and "no preview" in res.warnings[0]
    assert res.to_dict(histories=False)["warnings"] == list(res.warnings)


def test_a_number_that_is_not_a_step_count_is_a_one_line_error(model):
    law = LQR(model, Q=1.0, R=1.0, disturbance_inputs=[1])
    plant = LinearPlant(model, disturbance_inputs=[1])
    for args, kw, words in (((2.5,), {}, "gust = 2.5: allowed values are (N,) or (N, nw)"),
                            ((np.float64(3.0),), {}, "gust = np.float64(3.0)"),
                            ((None,), {"steps": 2.5}, "steps = 2.5: allowed values are "
                                                      "integers >= 1"),
                            ((None,), {"steps": True}, "steps = True"),
                            ((np.ones((2, 2, 2)),), {}, "gust = array(")):
        with pytest.raises(ValueError) as exc:
            run_closed_loop(plant, law, *args, **kw)
        text = str(exc.value)
        assert "\n" not in text and words in text, text
    # an integer (and a whole-number float given as steps) is the step count
    assert len(run_closed_loop(plant, law, 5, measure="state").time) == 5
    assert len(run_closed_loop(plant, law, None, steps=5.0, measure="state").time) == 5
    for bad in (-1, 0, 1.5, True):
        with pytest.raises(ValueError, match=r"ZeroInput: n_inputs = .*: allowed values are "
                                             r"integers >= 1"):
            ZeroInput(bad)
