"""Bad arguments of the controllers' Python API are one-line errors naming the argument and
the allowed values, before any work: backend options (checked against the controller spec's
tables), the horizon's memory, disturbance input lists and the fallback."""

from __future__ import annotations

import numpy as np
import pytest

from aeroctrl.control import MPC
from aeroctrl.control.spec import BACKEND_OPTIONS
from aeroctrl.errors import CaseError

U_MAX = np.radians(10.0)


def one_line(exc: pytest.ExceptionInfo) -> str:
    text = str(exc.value)
    assert "\n" not in text, text
    return text


@pytest.mark.parametrize(("backend", "options", "words"), [
    ("osqp", {"eps_abs": -1.0}, ("backend_options.eps_abs = -1.0", "positive")),
    ("osqp", {"eps_abs": float("nan")}, ("backend_options.eps_abs = nan", "finite")),
    ("osqp", {"max_iter": 0}, ("backend_options.max_iter = 0", "positive integer")),
    ("osqp", {"eps_abs": "abc"}, ("backend_options.eps_abs = 'abc'", "number")),
    ("osqp", {"bogus": 1}, ("unknown key 'backend_options.bogus'", "eps_abs")),
    ("osqp_sparse", {"max_iter": 2.5}, ("backend_options.max_iter = 2.5", "integer")),
    ("fast", {"max_iterations": -1}, ("backend_options.max_iterations = -1",
                                      "non-negative integer")),
    ("fast", {"primal_tol": float("nan")}, ("backend_options.primal_tol = nan", "finite")),
    ("fast", {"eps_abs": 1e-6}, ("unknown key 'backend_options.eps_abs'", "max_iterations")),
    ("fast", {"warm_start": 1}, ("backend_options.warm_start = 1", "true or false")),
    ("fast", [("primal_tol", 1e-9)], ("backend_options", "mapping")),
])
def test_bad_backend_options_are_one_line_errors(modal, backend, options, words):
    with pytest.raises(CaseError) as exc:
        MPC(modal, Q=1.0, H=5, u_max=U_MAX, disturbance_inputs=[1], backend=backend,
            backend_options=options)
    text = one_line(exc)
    for w in words:
        assert w in text, text


def test_the_api_checks_every_key_a_spec_file_may_give(modal):
    # every [mpc.options] key of the spec's tables is known to the API's check (a key the
    # file accepts and the API refused, or the other way round, would fail here)
    from aeroctrl.control.spec import check_backend_options

    for backend, fields in BACKEND_OPTIONS.items():
        given = {k: f.default for k, f in fields.items()}
        out = check_backend_options(backend, given)
        assert set(out) <= set(given)


def test_good_backend_options_reach_the_backend(modal):
    kw = {"Q": 1.0, "H": 5, "u_max": U_MAX, "disturbance_inputs": [1]}
    osqp = MPC(modal, backend="osqp", backend_options={"eps_abs": np.float64(1e-5), "rho": 0.2},
               **kw)
    assert osqp.backend.settings["eps_abs"] == 1e-5  # NumPy scalar taken as a float
    assert osqp.backend.settings["rho"] == 0.2       # any other OSQP setting passes by name
    # max_iterations = 0 is the spec's "default 4 (nv + nc)": the same backend as no option
    nv, nc = osqp.qp.n_variables, osqp.qp.n_constraints
    fast = MPC(modal, backend="fast", backend_options={"max_iterations": 0, "dual_tol": 1e-11},
               **kw)
    assert fast.backend_options == {"dual_tol": 1e-11}
    assert fast.backend.max_iterations == 4 * (nv + nc)
    # None, the backend's own documented default, likewise
    assert MPC(modal, backend="fast", backend_options={"max_iterations": None},
               **kw).backend.max_iterations == 4 * (nv + nc)


def test_casadi_takes_any_conic_plugin_of_the_installed_casadi(modal):
    """A spec file lists the plugins it was tested with; from Python any plugin CasADi has is
    passed on, and a name it lacks is refused in one line naming the tested ones."""
    import casadi

    from aeroctrl.control.backend_options import check_backend_options

    extra = next((n for n in ("ipqp", "highs", "superscs", "fatrop") if casadi.has_conic(n)),
                 None)
    if extra is not None:
        assert check_backend_options("casadi", {"solver": extra}) == {"solver": extra}
    with pytest.raises(CaseError) as err:
        check_backend_options("casadi", {"solver": "no_such_plugin"})
    assert str(err.value) == ("MPC: backend_options.solver = 'no_such_plugin': allowed values "
                              "are qpoases, daqp, osqp, proxqp, piqp, qrqp, hpipm")


def test_osqp_settings_it_refuses_are_one_line_errors(modal):
    with pytest.raises(ValueError) as exc:
        MPC(modal, Q=1.0, H=5, u_max=U_MAX, disturbance_inputs=[1], backend="osqp",
            backend_options={"rho": -1.0})
    text = one_line(exc)
    assert "'rho': -1.0" in text and "OSQP refused" in text, text


def test_a_horizon_too_large_for_memory_is_refused_before_allocating(modal, monkeypatch):
    from aeroctrl.control.qp import condensed_bytes
    from aeroctrl.errors import TooLargeError

    monkeypatch.setenv("AEROCTRL_MEMORY", "1G")
    with pytest.raises(TooLargeError) as exc:
        MPC(modal, Q=1.0, R=1.0, H=100000, u_max=U_MAX, disturbance_inputs=[1])
    text = one_line(exc)
    assert text.startswith("H = 100000: the condensed QP needs at least ")
    assert "8 states, 1 commanded and 1 disturbance inputs" in text
    assert "AEROCTRL_MEMORY is 1 GiB" in text
    # the longest horizon named is the last one whose estimate fits in the budget
    longest = int(text.split("allowed: H <= ")[1].split()[0])
    # (Q = 1: the 8 states are the cost outputs)
    assert condensed_bytes(8, 1, 1, longest, 8) <= 2.0 ** 30 \
        < condensed_bytes(8, 1, 1, longest + 1, 8)
    # the closed form at H = 100000: (H+1) n H (m + nw) + 3 (H (nz + m) + n) H m + 2 (H m)^2
    # floats of 8 bytes
    h = 100000
    assert condensed_bytes(8, 1, 1, h, 8) == \
        8.0 * ((h + 1) * 8 * h * 2 + 3 * (h * 9 + 8) * h + 2 * h * h)


def test_the_memory_estimate_is_a_lower_bound_of_condense(modal):
    import tracemalloc

    from aeroctrl.control.qp import condense, condensed_bytes

    # numpy reports its allocations to tracemalloc: the measured peak of condense must reach
    # the estimate (a lower bound) -- with and without rate bounds and a preview
    for kw in ({}, {"rate_max": np.radians(60.0), "preview": True}):
        mpc = MPC(modal, Q=1.0, R=1.0, H=40, u_max=U_MAX, disturbance_inputs=[1], **kw)
        tracemalloc.start()
        try:
            condense(mpc.problem)
            peak = tracemalloc.get_traced_memory()[1]
        finally:
            tracemalloc.stop()
        estimate = condensed_bytes(8, 1, 1, 40, 8)  # Q = 1: 8 cost outputs
        assert estimate <= peak, (estimate, peak)
        assert estimate >= 0.2 * peak, (estimate, peak)  # and not a vacuous one


def test_disturbance_inputs_take_one_or_a_list_of_indices_or_names(modal):
    from aeroctrl.control.model import ControlModel
    from aeroctrl.lti import DiscreteLTI

    named = DiscreteLTI(modal.A, modal.B, modal.C, modal.D, modal.dt,
                        input_names=("flap", "gust"))
    # a bare name or index is one input, not a sequence of characters
    for given in ("gust", ["gust"], 1, [1], (np.int64(1),), [1.0], np.array([1])):
        cm = ControlModel.of(named, given)
        assert cm.disturbances == (1,) and cm.inputs == (0,), given
    for given, words in (([True], "True is not an input"),
                         (True, "True is not an input"),
                         ([1.5], "1.5 is not an input"),
                         ([np.nan], "nan is not an input"),
                         ([None], "None is not an input"),
                         (object(), "disturbance_inputs = <object"),
                         ("g", "no input named 'g'"),
                         ([2], "input 2 out of range")):
        with pytest.raises(ValueError) as exc:
            ControlModel.of(named, given)
        text = one_line(exc)
        assert words in text, (given, text)
        if "is not an input" in words:
            assert "allowed values are input indices 0..1 or names ['flap', 'gust']" in text


def test_an_unknown_fallback_names_the_allowed_values(modal):
    with pytest.raises(ValueError) as exc:
        MPC(modal, Q=1.0, H=5, disturbance_inputs=[1], fallback="bogus")
    assert "fallback = 'bogus': allowed values are 'shifted_plan', 'lqr'" in one_line(exc)


def _spec(**over):
    d = {"name": "t", "kind": "mpc", "model": {"disturbance_inputs": [1]},
         "weights": {"states": 1.0}, "limits": {"input_max_deg": 10.0}, "mpc": {"horizon": 5}}
    d.update(over)
    return d


def test_spec_input_limits_are_degrees_up_to_90_and_never_warned_as_radians(modal):
    import warnings

    from aeroctrl.control.spec import build_controller, load_controller_spec

    with pytest.raises(CaseError) as exc:
        load_controller_spec(_spec(limits={"input_max_deg": 1000.0}))
    assert "limits.input_max_deg = 1000.0: must lie in (0, 90]" in one_line(exc)
    # 80 deg = 1.4 rad is beyond the API's "degrees passed as radians?" threshold (1 rad),
    # which would be wrong advice for a file in degrees: no warning, the bound in radians
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        law = build_controller(load_controller_spec(_spec(limits={
            "input_max_deg": 80.0, "rate_max_deg_s": 720.0})), modal)
    np.testing.assert_allclose(law.u_max, np.radians(80.0), rtol=1e-15)
    np.testing.assert_allclose(law.rate_max, np.radians(720.0), rtol=1e-15)


def test_spec_errors_name_the_source_once_and_a_directory_is_no_spec(modal, tmp_path):
    from aeroctrl.control.spec import build_controller, load_controller_spec

    spec = load_controller_spec(_spec(estimator={"kind": "kalman",
                                                 "measurement_std": [1.0, 2.0, 3.0]}))
    with pytest.raises(CaseError) as exc:
        build_controller(spec, modal)
    text = one_line(exc)
    assert text.startswith("<dict>: estimator.measurement_std = [1.0, 2.0, 3.0]: must be one "
                           "number or 2 numbers"), text
    with pytest.raises(CaseError) as exc:
        load_controller_spec(tmp_path)
    assert f"{tmp_path}: is a directory, expected a controller specification" in one_line(exc)
    with pytest.raises(CaseError, match="no such controller specification"):
        load_controller_spec(tmp_path / "none.toml")


def test_no_c_compiler_is_a_setup_error_not_a_traceback(monkeypatch):
    """Without a compiler the C export's host build says so in one line (the command line then
    exits with status 2, like every setup problem), before it looks at the export."""
    from aeroctrl.control.codegen import native
    from aeroctrl.errors import SetupError

    monkeypatch.setattr(native, "find_compiler", lambda: None)
    with pytest.raises(SetupError) as err:
        native.compile_shared(None)  # type: ignore[arg-type]
    assert str(err.value) == "no C compiler found (set CC, or install cc/gcc/clang)"
