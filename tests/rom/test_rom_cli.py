"""``aeroctrl reduce``: the ROM artifact round trip, the JSON contract and bad input.

The aerofoil case at M = 8 with a 10-chord wake (96 states) runs in about a second. The ROM
read back from the artifact must be the one just computed (1e-12: the arrays are stored
exactly) and, residualised, keep the full model's steady gain (1e-10: round-off).
"""

import json

import numpy as np
import pytest

from aeroctrl.cli import main
from aeroctrl.io import load_artifact
from aeroctrl.rom.artifact import result_from_arrays

from .conftest import ROOT, dc_gain, rel

CASE = str(ROOT / "models" / "aerofoil.toml")
COARSE = ["--set", "aero.chordwise_panels=8", "--set", "aero.wake_chords=10"]


def _run(capsys, *argv):
    code = main(list(argv))
    out = capsys.readouterr()
    return code, out.out, out.err


def test_reduce_writes_a_verified_artifact(tmp_path, monkeypatch, capsys, aerofoil):
    monkeypatch.setenv("AEROCTRL_CACHE", str(tmp_path))
    code, out, _ = _run(capsys, "reduce", CASE, "--order", "6", "--json", *COARSE)
    assert code == 0
    r = json.loads(out.strip().splitlines()[-1])
    assert r["order"] == 6 and r["states"] == 96 and r["method"] == "residualise"
    assert len(r["hankel_singular_values"]) == 96
    assert np.all(np.diff(r["hankel_singular_values"]) <= 0)
    arrays, meta = load_artifact(r["artifact"])
    assert meta["case"] == "aerofoil" and meta["order"] == 6
    rom, proj, hsv = result_from_arrays(arrays, meta)
    assert np.allclose(hsv, r["hankel_singular_values"], rtol=1e-12, atol=0)
    assert proj.V.shape == (96, 6) and np.abs(proj.W.T @ proj.V - np.eye(6)).max() < 1e-9
    # the fixture is the same model (pitch about the quarter chord, CL/CM) with a flap; its
    # first three inputs are the CLI's [alpha, alpha', h'/c]
    full = aerofoil.with_input_map(np.eye(5)[:, :3], aerofoil.input_names[:3])
    assert rom.input_names == full.input_names
    assert rel(dc_gain(rom), dc_gain(full)) < 1e-10
    assert (tmp_path / (meta_path := r["artifact"].rsplit("/", 1)[1])).is_file()
    assert r["figure"].endswith(meta_path.replace(".npz", ".png"))
    # truncation with the same settings: another artifact key
    code, out, _ = _run(capsys, "reduce", CASE, "--order", "6", "--method", "truncate",
                        "--json", "--no-plot", *COARSE)
    r2 = json.loads(out.strip().splitlines()[-1])
    assert code == 0 and r2["artifact"] != r["artifact"] and "figure" not in r2


@pytest.mark.parametrize("argv, needle", [
    (["--order", "97"], "order = 97"),
    (["--order", "-1"], "--order = -1"),
    (["--order", "3", "--model", "aeroelastic"], "--model aeroelastic"),
])
def test_bad_input_is_one_line_with_exit_2(tmp_path, monkeypatch, capsys, argv, needle):
    monkeypatch.setenv("AEROCTRL_CACHE", str(tmp_path))
    code, _, err = _run(capsys, "reduce", CASE, *argv, *COARSE)
    assert code == 2
    assert needle in err and len(err.strip().splitlines()) == 1


def test_bad_method_is_rejected_by_the_parser(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["reduce", CASE, "--order", "3", "--method", "balance"])
    assert exc.value.code == 2
    assert "residualise" in capsys.readouterr().err
