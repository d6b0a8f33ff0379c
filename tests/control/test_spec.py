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
    with pytest.raises(CaseError, match="invalid TOML"):
        load_controller_spec(bad)


def test_readme_documents_every_key():
    text = (ROOT / "controllers" / "README.md").read_text()
    table = describe_spec()
    for line in table.splitlines():
        if line.startswith("| `"):
            key = line.split("`")[1]
            assert f"`{key}`" in text, key
