"""Controller specifications: the documented examples load, bad keys are one-line errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from aeroctrl.control import LQR, MPC
from aeroctrl.control.spec import build_controller, describe_spec, load_controller_spec
from aeroctrl.errors import CaseError

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = sorted((ROOT / "controllers").glob("*.toml"))


def _base(**over):
    d = {"name": "t", "kind": "mpc", "model": {"disturbance_inputs": [1]},
         "weights": {"states": 1.0}, "limits": {"input_max_deg": 10.0},
         "mpc": {"horizon": 20}}
    for k, v in over.items():
        d[k] = v
    return d


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.name)
def test_examples_load_and_build(path, modal):
    # the example specs are written for the gust-alleviation ROM: its output channels
    from dataclasses import replace

    modal = replace(modal, output_names=("root_bending_strain", "root_torsion_strain"))
    spec = load_controller_spec(path)
    ctrl = build_controller(spec, modal)
    assert isinstance(ctrl, LQR if spec.kind == "lqr" else MPC)
    if isinstance(ctrl, MPC):
        assert ctrl.horizon == spec.horizon
    np.testing.assert_allclose(ctrl.u_max, np.radians(10.0))
    lqr = build_controller(spec, modal, lqr=True)
    assert isinstance(lqr, LQR)
    assert spec.as_dict()["name"] == spec.name


def test_examples_cover_the_goland_case():
    names = {load_controller_spec(p).name: load_controller_spec(p) for p in EXAMPLES}
    s = names["goland_mpc_h100"]
    assert (s.horizon, s.rom_order, s.limits["input_max_deg"]) == (100, 8, (10.0,))


@pytest.mark.parametrize("data, match", [
    (_base(mpc={"horizn": 20}), r"unknown key 'mpc.horizn'; did you mean 'horizon'"),
    (_base(mpc={"backend": "gurobi"}), r"mpc.backend = 'gurobi': allowed values are fast"),
    (_base(mpc={"horizon": "long"}), r"mpc.horizon = 'long': must be a"),
    (_base(mpc={"horizon": 0}), r"mpc.horizon = 0: must lie in"),
    (_base(weights={"input": 1.0}), r"weights.states"),
    (_base(kind="pid"), r"kind = 'pid': allowed values are mpc, lqr"),
    (_base(model={"disturbance_inputs": [1.5]}), r"model.disturbance_inputs"),
    (_base(mpc={"backend": "casadi", "options": {"solver": "cplex"}}),
     r"mpc.options.solver = 'cplex'"),
    (_base(mpc={"options": {"eps_abs": 1e-3}}), r"unknown key 'mpc.options.eps_abs'"),
    (_base(estimator={"kind": "luenberger"}), r"estimator.kind = 'luenberger'"),
    ({"kind": "mpc"}, r"missing key name"),
])
def test_bad_specs_are_one_line_errors(data, match):
    with pytest.raises(CaseError, match=match) as exc:
        load_controller_spec(data)
    assert "\n" not in str(exc.value)


def test_size_mismatch_with_the_model_is_a_clear_error(modal):
    spec = load_controller_spec(_base(weights={"states": [1.0, 2.0, 3.0]}))
    with pytest.raises(CaseError, match=r"weights.states .*one per channel"):
        build_controller(spec, modal)
    spec = load_controller_spec(_base(model={"disturbance_inputs": [5]}))
    with pytest.raises(CaseError, match="out of range"):
        build_controller(spec, modal)


def test_missing_file_and_bad_toml(tmp_path):
    with pytest.raises(CaseError, match="no such controller"):
        load_controller_spec(tmp_path / "nope.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("name = \n")
    with pytest.raises(CaseError, match="not valid TOML"):
        load_controller_spec(bad)


def test_readme_documents_every_key():
    text = (ROOT / "controllers" / "README.md").read_text()
    table = describe_spec()
    for line in table.splitlines():
        if line.startswith("| `"):
            key = line.split("`")[1]
            assert f"`{key}`" in text, key


def test_output_weights_by_name(modal):
    """``weights.output_weights`` names channels (per squared output unit); unnamed channels
    weigh zero; unknown names and both forms at once are one-line errors."""
    from dataclasses import replace

    named = replace(modal, output_names=("root_bending_strain", "root_torsion_strain"))
    spec = load_controller_spec(_base(weights={"output_weights": {"root_torsion_strain": 2.0}},
                                      ))
    ctrl = build_controller(spec, named)
    by_index = build_controller(load_controller_spec(_base(weights={"outputs": [0.0, 2.0]})),
                                named)
    np.testing.assert_allclose(ctrl.problem.Qy, by_index.problem.Qy)
    with pytest.raises(CaseError, match="unknown output names"):
        build_controller(spec, modal)
    with pytest.raises(CaseError, match="not both"):
        load_controller_spec(_base(weights={"outputs": [1.0, 0.0],
                                            "output_weights": {"root_bending_strain": 1.0}}))
    with pytest.raises(CaseError, match="non-negative number"):
        load_controller_spec(_base(weights={"output_weights": {"root_bending_strain": -1.0}}))


def test_kalman_noise_model_from_the_disturbance_and_sensor_std(modal):
    """The documented rule: Q = Bw diag(std^2) Bw^T + process_noise I, R = diag(std^2)."""
    from aeroctrl.control.estimation import KalmanFilter
    from aeroctrl.control.model import ControlModel

    est = {"kind": "kalman", "disturbance_std": [0.1], "measurement_std": [1e-3, 2e-3],
           "process_noise": 1e-12}
    spec = load_controller_spec(_base(estimator=est))
    ctrl = build_controller(spec, modal)
    cm = ControlModel.of(modal, [1])
    ref = KalmanFilter(cm, cm.Bw @ cm.Bw.T * 0.01 + 1e-12 * np.eye(cm.n),
                       np.diag([1e-6, 4e-6]))
    # the same covariances up to round-off, which the Riccati solution amplifies to ~1e-10
    np.testing.assert_allclose(ctrl.estimator.gain, ref.gain, rtol=1e-7)
