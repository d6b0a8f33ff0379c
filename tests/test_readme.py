"""Every Python example of the README runs (documented examples are tests)."""

import re
from pathlib import Path

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")

ROOT = Path(__file__).resolve().parents[1]
BLOCKS = re.findall(r"```python\n(.*?)```", (ROOT / "README.md").read_text(), re.S)


def test_readme_has_python_examples():
    assert len(BLOCKS) >= 2


@pytest.mark.parametrize("index", range(len(BLOCKS)))
def test_readme_example_runs(index, monkeypatch):
    monkeypatch.chdir(ROOT)
    namespace: dict = {}
    exec(compile(BLOCKS[index], f"README.md python block {index}", "exec"), namespace)
    if "ys" in namespace:  # the plant example: finite root strains that respond to the flap
        ys = np.array(namespace["ys"])
        assert np.all(np.isfinite(ys)) and np.any(ys[-1] != 0)
    if "runs" in namespace:  # output-weighted MPC lowers each output's 2-norm vs open loop
        ol, _, mpc = namespace["runs"]
        assert np.all(np.linalg.norm(mpc.outputs, axis=0) < np.linalg.norm(ol.outputs, axis=0))
