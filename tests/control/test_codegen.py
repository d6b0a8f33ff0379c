"""The exported C controller (aeroctrl.control.codegen) against the Python MPC.

The generated pair is compiled with the system C compiler (strict C99; -Werror only in the
test that the generated code compiles warning-free, so that a new compiler warning fails that
one test and the others show it as a CompilerWarning) and called
through ctypes along closed loops on a seeded 8-state modal ROM; each loop is driven by the
Python controller's commands so that both see the same states. Stated tolerances: first move
within 1e-9 rad in float64; in float32 1e-4 rad on the one-flap model (about 1e-6 measured) and,
on a two-flap model, within a per-row tolerance measured on design loops with a 10x margin
(bound.float32_tolerance) and checked on held-out loops; the hard input and rate bounds hold to
round-off in every case, also when the iteration cap forces the fallback.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from aeroctrl.control.codegen import (
    CompilerWarning,
    NativeController,
    compile_shared,
    export_c,
    find_compiler,
)
from aeroctrl.control.codegen.bound import (
    closed_loop,
    float32_tolerance,
    on_hard_bound,
    one_minus_cos,
)
from aeroctrl.control.estimation import DisturbanceObserver, KalmanFilter
from aeroctrl.control.mpc import MPC
from aeroctrl.lti import DiscreteLTI
from aeroctrl.sim.synthetic import modal_model

pytestmark = pytest.mark.skipif(find_compiler() is None,
                                reason="no C compiler (cc/gcc/clang or $CC) on this machine")
U_MAX = np.radians(5.0)
RATE = np.radians(60.0)


@pytest.fixture(scope="module")
def model():
    return modal_model(4, seed=3)


def _mpc(model, **kw):
    base = dict(Q=1.0, R=1.0, H=30, u_max=U_MAX, rate_max=RATE, disturbance_inputs=[1],
                y_min=-0.5, y_max=0.5)
    base.update(kw)
    return MPC(model, **base)


def _native(mpc, tmp_path, precision="double", **kw):
    exp = export_c(mpc, tmp_path, name=f"ctl_{precision}", precision=precision, **kw)
    return NativeController(exp, compile_shared(exp))


def _loop(mpc, ctl, model, steps=200, measure="state", preview=False, seed=0):
    """Closed loop on the model driven by the Python MPC; the largest first-move difference,
    the C commands and statuses."""
    cm = mpc.model
    rng = np.random.default_rng(seed)
    x = rng.normal(size=cm.n) * 2.0
    w = 6.0 * np.sin(0.05 * np.arange(steps + mpc.horizon))
    err, cmds = 0.0, []
    u_prev = np.zeros(cm.m)
    for k in range(steps):
        w_prev = w[k - 1:k] if k else np.zeros(1)
        meas = x if measure == "state" else cm.C @ x + cm.D @ u_prev + cm.Dw @ w_prev
        pv = w[k:k + mpc.horizon, None] if preview else w[k:k + 1, None]
        u_py = mpc.step(meas, pv)
        u_c = ctl.step(meas, pv)
        err = max(err, float(np.abs(u_py - u_c).max()))
        cmds.append(u_c)
        x = cm.A @ x + cm.B @ u_py + cm.Bw @ w[k:k + 1]
        u_prev = u_py
    return err, np.array(cmds)


def _check_bounds(cmds, dt, tol=1e-12):
    assert np.all(np.abs(cmds) <= U_MAX + tol)
    rates = np.abs(np.diff(np.vstack([np.zeros((1, cmds.shape[1])), cmds]), axis=0))
    assert np.all(rates <= RATE * dt + tol)


@pytest.mark.parametrize("precision", ["double", "float"])
@pytest.mark.parametrize("variant", ["plain", "prediction_enhancement", "kalman_preview",
                                     "observer"])
def test_generated_code_compiles_warning_free(model, tmp_path, precision, variant):
    """Every template variant (state feedback, prediction enhancement, Kalman filter with
    preview, disturbance observer; double and float) compiles under strict C99 ``-Wall
    -Wextra -pedantic -Werror`` (the only build with -Werror) without a word on stderr."""
    kw = {"prediction_enhancement": {"prediction_enhancement": True},
          "kalman_preview": {"estimator": KalmanFilter(model, 1e-4, 1e-4,
                                                       disturbance_inputs=[1]),
                             "preview": True},
          "observer": {"estimator": DisturbanceObserver(model, disturbance_inputs=[1])}}
    exp = export_c(_mpc(model, **kw.get(variant, {})), tmp_path, name=f"ctl_{variant}",
                   precision=precision)
    with warnings.catch_warnings():
        warnings.simplefilter("error", CompilerWarning)
        lib = compile_shared(exp, warnings_as_errors=True)
    assert lib.is_file()


def test_a_compiler_warning_is_shown_not_fatal(model, tmp_path):
    """A source that draws a warning (an unused variable, -Wall) builds with the warning
    issued as a CompilerWarning carrying the compiler's message, and fails with
    ``warnings_as_errors``."""
    exp = export_c(_mpc(model), tmp_path, name="ctl_warn")
    extra = tmp_path / "extra.c"
    extra.write_text("int aeroctrl_extra(int x);\nint aeroctrl_extra(int x) { int unused; "
                     "return x; }\n")
    with pytest.warns(CompilerWarning, match="unused"):
        lib = compile_shared(exp, extra_sources=[extra])
    assert lib.is_file()
    with pytest.raises(RuntimeError, match="unused"):
        compile_shared(exp, tmp_path / "strict.so", extra_sources=[extra],
                       warnings_as_errors=True)
    assert not (tmp_path / "strict.so").exists()


def test_float64_matches_fast_along_a_closed_loop(model, tmp_path):
    mpc = _mpc(model)
    ctl = _native(mpc, tmp_path)
    err, cmds = _loop(mpc, ctl, model)
    assert err <= 1e-9
    _check_bounds(cmds, mpc.model.dt)
    rates = np.abs(np.diff(cmds[:, 0], prepend=0.0))
    assert rates.max() >= RATE * mpc.model.dt * (1 - 1e-9)  # constraints active in the loop


def test_float32_within_its_budget_on_the_one_flap_model(model, tmp_path):
    mpc = _mpc(model)
    ctl = _native(mpc, tmp_path, "float")
    err, cmds = _loop(mpc, ctl, model)
    assert err <= 1e-4  # the documented budget of this model (about 1e-6 measured)
    _check_bounds(cmds, mpc.model.dt, tol=1e-6)


def _two_flap_model():
    """The modal model with a second command column (another seeded model's input influence,
    scaled), so that the float32 tolerance has two rows to tell apart."""
    base, other = modal_model(4, seed=3), modal_model(4, seed=4)
    b = np.column_stack([base.B[:, 0], 0.7 * other.B[:, 0], base.B[:, 1]])
    return DiscreteLTI(base.A, b, base.C, np.zeros((base.C.shape[0], 3)), base.dt,
                       input_names=("u1", "u2", "w"))


def test_float32_within_its_per_row_tolerance_on_held_out_loops(tmp_path):
    # Per command row, the tolerance is 10 x the largest float32-vs-float64 first-move
    # difference over four design gusts (floor: 4 float32 spacings of the row's largest
    # command), as bound.float32_tolerance states; three other gusts must stay within it.
    # The hard bounds hold to 1e-6 rad (the float32 rounding of 5 deg is 1e-8 rad).
    mdl = _two_flap_model()
    mpc = MPC(mdl, Q=1.0, R=1.0, H=30, u_max=U_MAX, rate_max=RATE, disturbance_inputs=[2],
              y_min=-0.5, y_max=0.5)
    c64, c32 = _native(mpc, tmp_path), _native(mpc, tmp_path, "float")
    design = [one_minus_cos(200, ln, a, start=2) for ln in (20, 60) for a in (4.0, 8.0)]
    held = [one_minus_cos(200, ln, a, start=2) for ln, a in ((30, 6.0), (45, 7.0), (90, 5.0))]
    r = float32_tolerance(c64, c32, mpc.model, design, held)
    tol = np.array(r["tolerance"])
    assert tol.shape == (2,)
    assert r["within"], r
    assert np.all(np.array(r["held_out_max"]) <= tol)
    rec = closed_loop(c64, mpc.model, held[0], shadow=c32)
    _check_bounds(rec.shadow, mpc.model.dt, tol=1e-6)
    assert np.any(on_hard_bound(c64, rec.commands))  # the constraints are active in the loop


@pytest.mark.parametrize("kind", ["prediction_enhancement", "kalman", "observer"])
def test_estimators_and_preview_match_the_python_controller(model, tmp_path, kind):
    kw, measure = {}, "output"
    if kind == "prediction_enhancement":
        kw, measure = {"prediction_enhancement": True}, "state"
    elif kind == "kalman":
        kw = {"estimator": KalmanFilter(model, 1e-4, 1e-4, disturbance_inputs=[1]),
              "preview": True}
    else:
        kw = {"estimator": DisturbanceObserver(model, disturbance_inputs=[1])}
    mpc = _mpc(model, **kw)
    ctl = _native(mpc, tmp_path)
    err, cmds = _loop(mpc, ctl, model, steps=120, measure=measure,
                      preview=kind == "kalman")
    assert err <= 1e-9
    _check_bounds(cmds, mpc.model.dt)


def test_an_iteration_cap_falls_back_within_the_hard_bounds(model, tmp_path):
    mpc = _mpc(model)
    ctl = _native(mpc, tmp_path, max_iterations=2)
    _, cmds = _loop(mpc, ctl, model, steps=100)
    _check_bounds(cmds, mpc.model.dt)
    ctl.init()
    ctl.step(np.full(mpc.model.n, 3.0))
    assert ctl.status == 1 and ctl.fallback == 2  # out of iterations, no plan yet: the LQR


def test_a_nonfinite_measurement_holds_the_previous_command(model, tmp_path):
    mpc = _mpc(model)
    ctl = _native(mpc, tmp_path)
    u = ctl.step(np.ones(mpc.model.n))
    held = ctl.step(np.full(mpc.model.n, np.nan))
    assert ctl.status == 5 and np.array_equal(u, held)


def test_bad_export_arguments_are_one_line_errors(model, tmp_path):
    mpc = _mpc(model, H=5)
    for kw, match in (({"precision": "half"}, "precision"), ({"name": "1x"}, "C identifier"),
                      ({"max_iterations": 0}, "positive")):
        with pytest.raises(ValueError, match=match) as exc:
            export_c(mpc, tmp_path, **kw)
        assert "\n" not in str(exc.value)


def test_cli_refuses_an_lqr_spec(capsys, tmp_path):
    from aeroctrl.cli import main

    code = main(["export-controller", "models/goland_gla.toml", "--controller",
                 "controllers/goland_lqr.toml", "--c", str(tmp_path)])
    assert code == 2
    err = capsys.readouterr().err.strip()
    assert "LQR spec" in err and len(err.splitlines()) == 1


def test_bounds_excluding_zero_with_a_rate_limit_hold_from_the_first_step(model, tmp_path):
    lo, hi = np.radians(5.0), np.radians(10.0)
    with pytest.warns(Warning):
        mpc = _mpc(model, u_min=lo, u_max=hi, rate_max=np.radians(1.0), H=10)
    ctl = _native(mpc, tmp_path)
    err, cmds = _loop(mpc, ctl, model, steps=40)
    assert err <= 1e-9
    assert np.all(cmds >= lo - 1e-12) and np.all(cmds <= hi + 1e-12)
