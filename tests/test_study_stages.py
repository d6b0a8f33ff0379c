"""The studies' work-directory stages (studies/stages.py): values round-trip bit for bit
through checksummed artifacts (no pickle), the file name hashes the stage's arguments (other
arguments compute again, the same ones load), and what a stage cannot hold is refused."""

from __future__ import annotations

import re
import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sp

from aeroctrl.errors import ArtifactError
from aeroctrl.lti import DiscreteLTI
from aeroctrl.scaling import Scaling

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "studies"))
try:
    import stages
finally:
    sys.path.pop(0)


def _tree():
    from aeroctrl.workflows.free_flight import FlightRun

    rng = np.random.default_rng(0)
    frozen = rng.normal(size=(3, 2))
    frozen.flags.writeable = False
    lti = DiscreteLTI(sp.csr_matrix(np.diag([0.5, 0.2])), rng.normal(size=(2, 1)),
                      rng.normal(size=(1, 2)), np.zeros((1, 1)), 0.25, E=np.eye(2) * 2.0,
                      scaling=Scaling(1.8, 140.0, 1.02), input_names=("flap",),
                      output_names=("y",))
    run = FlightRun("LQR", np.arange(3.0), rng.normal(size=(3, 2)), ("a", "b"), np.zeros(3),
                    np.array([1e-6, 2e-6]), None, rng.normal(size=(3, 2)), ("inner", "outer"))
    return {"roots": rng.normal(size=4) + 1j * rng.normal(size=4), "frozen": frozen,
            "scalars": [np.float64(0.1), np.int64(3), np.bool_(True), 2.5, 7, True, None,
                        1 + 2j, float("nan")],
            "nested": ({"k": [np.float32(1.5), "s"]}, ()), "model": lti, "run": run}


def _equal(x, y) -> bool:
    if type(x) is not type(y):
        return False
    if isinstance(x, np.ndarray):
        return (x.dtype == y.dtype and x.flags.writeable == y.flags.writeable
                and np.array_equal(x, y, equal_nan=True))
    if isinstance(x, dict):
        return x.keys() == y.keys() and all(_equal(x[k], y[k]) for k in x)
    if isinstance(x, list | tuple):
        return len(x) == len(y) and all(_equal(a, b) for a, b in zip(x, y, strict=True))
    if isinstance(x, DiscreteLTI):
        return all(_equal(getattr(x, k).toarray() if sp.issparse(getattr(x, k)) else
                          getattr(x, k), getattr(y, k).toarray() if sp.issparse(getattr(y, k))
                          else getattr(y, k)) for k in ("A", "B", "C", "D", "E")) \
            and (x.dt, x.scaling, x.input_names, x.output_names) == \
            (y.dt, y.scaling, y.input_names, y.output_names)
    if hasattr(x, "__dataclass_fields__"):
        return all(_equal(getattr(x, k), getattr(y, k)) for k in x.__dataclass_fields__)
    return x == y or (x != x and y != y)  # NaN


def test_values_round_trip_bit_for_bit(tmp_path):
    value = _tree()
    arrays, tree = stages.to_artifact(value)
    assert _equal(stages.from_artifact(arrays, tree), value)
    # through the file: computed once, then loaded (the counter does not move)
    calls = []

    def compute():
        calls.append(1)
        return _tree()

    first = stages.staged(tmp_path, "design", [45.0, 100], compute)
    again = stages.staged(tmp_path, "design", [45.0, 100], compute)
    assert len(calls) == 1 and _equal(again, first)
    assert sp.issparse(again["model"].A)
    # other arguments: another file, computed again
    stages.staged(tmp_path, "design", [45.0, 60], compute)
    assert len(calls) == 2
    assert stages.stage_path(tmp_path, "design", [45.0, 100]) != \
        stages.stage_path(tmp_path, "design", [45.0, 60])
    assert not list(tmp_path.glob("*.pkl")) and len(list(tmp_path.glob("design_*.npz"))) == 2
    # without a work directory nothing is stored
    assert stages.staged(None, "x", [], lambda: 5) == 5


def test_a_tampered_stage_is_refused_and_foreign_values_are_not_stored(tmp_path):
    path = stages.stage_path(tmp_path, "run LQR", [1])
    stages.staged(tmp_path, "run LQR", [1], lambda: {"x": np.ones(1000)})
    raw = bytearray(path.read_bytes())
    raw[len(raw) // 2] ^= 0xFF
    path.write_bytes(bytes(raw))
    with pytest.raises(ArtifactError, match=re.escape(str(path))):
        stages.staged(tmp_path, "run LQR", [1], lambda: None)
    with pytest.raises(TypeError, match="a stage cannot hold a set"):
        stages.to_artifact({"s": {1, 2}})
    with pytest.raises(TypeError, match="dict keys must be strings"):
        stages.to_artifact({1: 2})
