"""No silent misuse of the controllers (what a first-time notebook user hit): each mistake is a
one-line error naming the argument and the expected value, or a warning where it may be
intended; the counters say which limit a command sat on; design data round-trip through
artifacts."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from aeroctrl.control import LQR, MPC, ControlWarning, DisturbanceObserver, KalmanFilter
from aeroctrl.control.model import ControlModel
from aeroctrl.control.persist import load_controller
from aeroctrl.errors import ArtifactError
from aeroctrl.lti import DiscreteLTI

U_MAX = np.radians(10.0)


@pytest.fixture(scope="module")
def named(modal):
    """The modal model with the GLA ROM's input names: [flap, gust w/V]."""
    return DiscreteLTI(modal.A, modal.B, modal.C, modal.D, modal.dt,
                       input_names=("flap", "gust w/V"),
                       output_names=("root_bending_strain", "root_torsion_strain"))


def one_line(exc: pytest.ExceptionInfo) -> str:
    text = str(exc.value)
    assert "\n" not in text, text
    return text


def test_a_forgotten_gust_input_is_an_error_naming_the_fix(named):
    for make in (lambda: MPC(named, Q=1.0), lambda: LQR(named, Q=1.0),
                 lambda: KalmanFilter(named)):
        with pytest.raises(ValueError) as exc:
            make()
        text = one_line(exc)
        assert "disturbance_inputs=[1]" in text and "'gust w/V'" in text, text
    # by name, and () to command every input on purpose
    assert MPC(named, Q=1.0, disturbance_inputs=["gust w/V"]).model.disturbances == (1,)
    assert LQR(named, Q=1.0, disturbance_inputs=()).model.m == 2
    with pytest.raises(ValueError, match="no input named 'gust'"):
        ControlModel.of(named, ["gust"])


def test_degrees_passed_as_radians_warn(named):
    with pytest.warns(ControlWarning, match=r"u_max = 10 rad for input 'flap' .*np.radians"):
        LQR(named, Q=1.0, u_max=10, disturbance_inputs=[1])
    with pytest.warns(ControlWarning, match="rate_max = 60 rad/s"):
        MPC(named, Q=1.0, u_max=U_MAX, rate_max=60, disturbance_inputs=[1])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        MPC(named, Q=1.0, u_max=U_MAX, rate_max=np.radians(60), disturbance_inputs=[1])


def test_inconsistent_bounds_are_errors(named):
    with pytest.raises(ValueError) as exc:
        MPC(named, Q=1.0, x_min=0.1, x_max=-0.1, disturbance_inputs=[1])
    assert "x_min = 0.1 exceeds x_max = -0.1" in one_line(exc)
    with pytest.raises(ValueError, match="y_min = 1 exceeds y_max = 0"):
        MPC(named, Q=1.0, y_min=[0.0, 1.0], y_max=[1.0, 0.0], disturbance_inputs=[1])
    with pytest.raises(ValueError, match="u_min"):
        LQR(named, Q=1.0, u_min=0.1, u_max=0.05, disturbance_inputs=[1])


def test_a_preview_of_the_wrong_shape_is_an_error(named):
    mpc = MPC(named, Q=1.0, H=5, preview=True, disturbance_inputs=[1])
    with pytest.raises(ValueError) as exc:
        mpc.step(np.zeros(8), preview=np.zeros((4, 5)))
    assert "preview: shape (4, 5), expected (k, 1)" in one_line(exc)
    mpc.step(np.zeros(8), preview=np.zeros(4))      # (k,) for one disturbance input is fine
    lqr = LQR(named, Q=1.0, disturbance_inputs=[1])
    with pytest.raises(ValueError, match="preview: shape"):
        lqr.step(np.zeros(8), preview=np.zeros((3, 2)))


def test_a_singular_measurement_noise_is_an_error(named):
    with pytest.raises(ValueError) as exc:
        KalmanFilter(named, 1e-6, 0.0, disturbance_inputs=[1])
    assert one_line(exc).startswith("measurement_noise = 0.0: must be positive definite")
    with pytest.raises(ValueError, match="measurement_noise"):
        DisturbanceObserver(named, measurement_noise=np.zeros((2, 2)), disturbance_inputs=[1])


def test_wrong_measurements_say_what_was_expected_and_what_to_pass(named):
    mpc = MPC(named, Q=1.0, H=10, u_max=U_MAX, disturbance_inputs=[1])
    with pytest.raises(ValueError) as exc:
        mpc.step(np.zeros(3))
    text = one_line(exc)
    assert "shape (3,), expected (8,)" in text and "measure='state'" in text
    kf = KalmanFilter(named, 1e-6, 1e-6, disturbance_inputs=[1],
                      outputs=["root_torsion_strain"])
    lqr = LQR(named, Q=1.0, disturbance_inputs=[1], estimator=kf)
    assert lqr.measurement_names == ("root_torsion_strain",)
    lqr.step(np.zeros(1))
    lqr.step(np.zeros(2))       # all outputs: the measured one is picked
    with pytest.raises(ValueError) as exc:
        lqr.step(np.zeros(3))
    assert "['root_torsion_strain']" in one_line(exc) and "measure=" in str(exc.value)


def test_counters_say_which_limit_a_command_sat_on(named):
    """``saturated`` is the union of ``on_input_limit`` (magnitude) and ``on_rate_limit``."""
    rate = np.radians(20.0)
    rng = np.random.default_rng(0)
    xs = rng.standard_normal((40, 8)) * 0.3
    for law in (MPC(named, Q=1.0, H=10, u_max=U_MAX, rate_max=rate, disturbance_inputs=[1]),
                LQR(named, Q=1.0, u_max=U_MAX, rate_max=rate, disturbance_inputs=[1])):
        u_prev, on_mag, on_rate, either = 0.0, 0, 0, 0
        for x in xs:
            u = float(law.step(x)[0])
            m = abs(abs(u) - U_MAX) <= 1e-9 * (1 + abs(u))
            r = abs(abs(u - u_prev) - rate * named.dt) <= 1e-9 * (1 + abs(u))
            on_mag, on_rate, either = on_mag + m, on_rate + r, either + (m or r)
            u_prev = u
        c = law.counters
        assert (c.on_input_limit, c.on_rate_limit, c.saturated) == (on_mag, on_rate, either)
        assert c.on_rate_limit > 0, type(law).__name__


def _kernel_signatures() -> dict[str, int]:
    """Compiled specialisations of every Numba kernel the controllers call."""
    from numba.core.registry import CPUDispatcher

    from aeroctrl.control import lqr
    from aeroctrl.control.backends import fast, ldl

    return {f"{m.__name__}.{k}": len(v.signatures) for m in (lqr, fast, ldl)
            for k, v in vars(m).items() if isinstance(v, CPUDispatcher)}


def test_controllers_compile_at_construction(named):
    """Construction compiles (or loads) the kernels with the argument types of ``step``, so the
    steps add no specialisation: the first step is timed like the others."""
    from aeroctrl.control.backends.fast import fast_qp_solve, fast_qp_step
    from aeroctrl.control.lqr import _saturated_gain

    lqr = LQR(named, Q=1.0, u_max=U_MAX, disturbance_inputs=[1])
    assert _saturated_gain.signatures
    kf = KalmanFilter(named, 1e-6, 1e-6, disturbance_inputs=[1])
    mpc = MPC(named, Q=1.0, H=10, u_max=U_MAX, disturbance_inputs=[1], estimator=kf)
    assert fast_qp_step.signatures and fast_qp_solve.signatures  # lean and general paths
    before = _kernel_signatures()
    rng = np.random.default_rng(2)
    for _ in range(5):
        lqr.step(rng.standard_normal(8))
        mpc.step(rng.standard_normal(2) * 1e-2)
    assert lqr.counters.on_input_limit > 0          # the limits were active
    assert _kernel_signatures() == before


def test_design_data_round_trip(named, tmp_path):
    """Saved MPC (with a Kalman filter, rate limit, soft bounds) and LQR (with prediction
    enhancement) rebuild controllers that command the same to round-off."""
    kf = KalmanFilter(named, 1e-5, np.diag([1e-4, 2e-4]) ** 2, disturbance_inputs=[1])
    mpc = MPC(named, Q=1.0, R=0.5, H=15, u_max=U_MAX, rate_max=np.radians(60),
              y_max=[0.01, 0.02], disturbance_inputs=[1], estimator=kf, preview=True)
    lqr = LQR(named, Q=1.0, R=2.0, u_max=U_MAX, disturbance_inputs=[1],
              prediction_enhancement=True)
    rng = np.random.default_rng(1)
    for law, meas in ((mpc, 2), (lqr, 8)):
        back = load_controller(law.save(tmp_path / f"{type(law).__name__}.npz", {"case": "x"}))
        assert type(back) is type(law) and repr(back) == repr(law)
        np.testing.assert_allclose(back.K, law.K, rtol=1e-12)
        for _ in range(20):
            m, w = rng.standard_normal(meas) * 0.01, rng.standard_normal((15, 1)) * 0.01
            np.testing.assert_allclose(back.step(m, preview=w), law.step(m, preview=w),
                                       rtol=1e-10, atol=1e-13)
    with pytest.raises(ArtifactError, match="holds a MPC design"):
        LQR.load(tmp_path / "MPC.npz")


def test_reprs_are_short(named):
    kf = KalmanFilter(named, 1e-6, 1e-6, disturbance_inputs=[1])
    for obj in (MPC(named, Q=1.0, H=100, u_max=U_MAX, disturbance_inputs=[1]),
                LQR(named, Q=1.0, u_max=U_MAX, disturbance_inputs=[1]), kf, kf.model):
        text = repr(obj)
        assert len(text) < 300 and "'root_" in repr(kf) and "ms" in text, text
        assert "'flap'" in text or obj is kf, text


def test_lean_mpc_step_takes_any_array_like_state_alike(named):
    """The fast MPC's lean step passes a native float64 vector to the kernel as it is and
    converts anything else (a list, float32, big-endian float64, a strided view, an int
    array) first: every form of the same state gives the same command, bit for bit (same
    kernel, same floats after the exact conversion; the float32 state is the float32-rounded
    one in both); a wrong shape is the one-line error either way."""
    rng = np.random.default_rng(4)
    xs = [rng.standard_normal(8) * 3e-2 for _ in range(6)]
    forms = {"float64": lambda x: x.copy(), "list": lambda x: x.tolist(),
             "big-endian": lambda x: x.astype(">f8"),
             "strided": lambda x: np.repeat(x, 2)[::2],
             "float32": lambda x: x.astype(np.float32),
             "int": lambda x: np.round(1e2 * x).astype(np.int64)}
    ref = {"float32": lambda x: x.astype(np.float32).astype(float),
           "int": lambda x: np.round(1e2 * x).astype(float)}
    for name, form in forms.items():
        a = MPC(named, Q=1.0, H=10, u_max=U_MAX, disturbance_inputs=[1])
        b = MPC(named, Q=1.0, H=10, u_max=U_MAX, disturbance_inputs=[1])
        assert a._lean
        for x in xs:
            u = a.step(form(x))
            assert u.dtype == np.float64 and u.shape == (1,)
            np.testing.assert_array_equal(u, b.step(ref.get(name, lambda v: v.copy())(x)),
                                          err_msg=name)
        assert a.counters.on_input_limit > 0  # the bound was active: a non-trivial command
    with pytest.raises(ValueError) as exc:
        a.step(np.zeros(7))
    assert "measurement has shape (7,), expected (8,)" in one_line(exc)
    with pytest.raises(ValueError) as exc:
        a.step(np.zeros((8, 1)))
    assert "measurement has shape (8, 1)" in one_line(exc)


def test_lean_mpc_commands_are_independent_arrays(named):
    """The lean step writes each command into a row of a block made beforehand (no allocation
    per step): every returned command is its own writable ``(1,)`` float64 array that later
    steps -- past the block's end too -- leave alone, equal to what the general path (the
    same QP through ``fast_qp_solve``, here forced by an all-zero ``u_ref``) returns."""
    from aeroctrl.control import mpc as mpc_module

    a = MPC(named, Q=1.0, H=10, u_max=U_MAX, disturbance_inputs=[1])
    b = MPC(named, Q=1.0, H=10, u_max=U_MAX, disturbance_inputs=[1])
    rng = np.random.default_rng(5)
    steps = mpc_module._OUTPUT_BLOCK + 40
    us, kept = [], []
    for _ in range(steps):
        x = rng.standard_normal(8) * 3e-2
        u = a.step(x)
        us.append(u)
        kept.append(u.copy())
        np.testing.assert_array_equal(u, b.step(x, u_ref=np.zeros(1)))
        assert u.shape == (1,) and u.dtype == np.float64 and u.flags.writeable
    assert a.counters.on_input_limit > 0
    np.testing.assert_array_equal(np.concatenate(us), np.concatenate(kept))
    us[0][0] = 123.0  # writing into one command changes no other
    assert all(u[0] != 123.0 for u in us[1:])
    assert len({u.__array_interface__["data"][0] for u in us}) == steps
