"""Bad command-line input: one line on stderr naming the option (or key) and the allowed values,
exit status 2, before any model is built (the flutter sweep's speeds, the gust options); and
``python -m aeroctrl``."""

from __future__ import annotations

import pytest

from aeroctrl.cli import main


@pytest.fixture(autouse=True)
def _cache(tmp_path, monkeypatch):
    monkeypatch.setenv("AEROCTRL_CACHE", str(tmp_path / "cache"))


def _no_sweep(*args, **kwargs):
    raise AssertionError("the sweep ran although a speed was out of range")


@pytest.mark.parametrize("speeds,first", [
    ("1e-200,1", "1e-200"),         # was an OverflowError traceback
    ("1e-30,1", "1e-30"),           # was LAPACK's geev ValueError
    ("1e7:2e7:5e6", "1e+07"),       # ran, at speeds no case may fly
    ("0.0005:1:0.1", "0.0005"),
    ("100,200000", "200000"),
])
def test_flutter_speeds_outside_the_flight_velocity_range(speeds, first, capsys, monkeypatch):
    import aeroctrl.workflows.flutter as wf

    monkeypatch.setattr(wf, "flutter_report", _no_sweep)
    assert main(["flutter", "models/goland.toml", "--speeds", speeds, "--no-plot"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"aeroctrl: error: --speeds {speeds!r}: speed {first} m/s: every speed must "
                   "lie in [0.001, 100000] m/s (the range of flight.velocity)"]


def test_flutter_speeds_at_the_range_ends_reach_the_sweep(capsys, monkeypatch):
    import aeroctrl.workflows.flutter as wf

    seen = {}

    def spy(case, speeds, *args, **kwargs):
        seen["speeds"] = list(speeds)
        return {}

    monkeypatch.setattr(wf, "flutter_report", spy)
    monkeypatch.setattr("aeroctrl.cli.flutter.emit", lambda *a: None)
    assert main(["flutter", "models/goland.toml", "--speeds", "0.001,100000", "--no-plot"]) == 0
    assert seen["speeds"] == [0.001, 100000.0]


def test_gust_u_design_bounded(capsys, monkeypatch):
    from aeroctrl.workflows import gla

    monkeypatch.setattr(gla, "gust_run", _no_sweep)
    assert main(["gust", "models/goland_gla.toml", "--controller",
                 "controllers/goland_gla_lqr.toml", "--u-design", "1e300"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["aeroctrl: error: models/goland_gla.toml: gust.amplitude = 1e+300: must lie "
                   "in [-140, 140] m/s: at most 1.0 x flight.velocity = 140 m/s (a gust incidence "
                   "of at most 45.0 deg)"]


@pytest.mark.parametrize("override,key", [
    ("aero.spanwise_panels=100000", "aero.spanwise_panels"),
    ("surfaces.0.spanwise_panels=100000", "surfaces.0.spanwise_panels"),
])
def test_derived_beam_elements_name_the_key_that_was_set(override, key, capsys):
    assert main(["info", "models/goland.toml", "--set", override]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"aeroctrl: error: models/goland.toml: {key} = 100000: the beam following "
                   "surface 'wing' would have 50000 3-noded elements; at most 10000 three-noded "
                   "or 20000 two-noded elements per member (or give beam.elements)"]


def test_explicit_beam_elements_still_named(capsys):
    assert main(["info", "models/goland.toml", "--set", "beam.elements=10001"]) == 2
    assert capsys.readouterr().err.strip().splitlines() == [
        "aeroctrl: error: models/goland.toml: beam.elements = 10001: at most 10000 three-noded "
        "or 20000 two-noded elements per member"]


@pytest.mark.parametrize("command", [
    ["build", "models/goland_gla.toml"],
    ["flutter", "models/goland.toml", "--speeds", "100,200", "--no-plot"],
    ["reduce", "models/goland.toml", "--order", "4", "--no-plot"],
])
@pytest.mark.parametrize("modes,says", [
    ("100000", "the beam has only 120 DOFs; allowed 1 to 120"),  # 20 nodes x 6, clamped
    ("0", "must be a positive integer"),
])
def test_modes_errors_name_the_option(command, modes, says, capsys):
    assert main([*command, "--modes", modes]) == 2
    assert capsys.readouterr().err.strip().splitlines() == [
        f"aeroctrl: error: --modes = {modes}: {says}"]


@pytest.mark.parametrize("duration", ["1e-9", "0.0155"])
def test_gust_duration_of_fewer_than_ten_steps_refused(duration, capsys, monkeypatch):
    from aeroctrl.workflows import gla

    monkeypatch.setattr(gla, "gust_run", _no_sweep)
    assert main(["gust", "models/goland_gla.toml", "--controller",
                 "controllers/goland_gla_lqr.toml", "--duration", duration]) == 2
    # dt = c / (M V) = 1.8288 / (8 x 140) s
    assert capsys.readouterr().err.strip().splitlines() == [
        f"aeroctrl: error: --duration = {float(duration):g}: must be at least 10 time steps of "
        "the case (10 x 0.00163286 s = 0.0163286 s)"]


def test_python_dash_m_aeroctrl_runs_the_command_line(tmp_path):
    import os
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    env = {**os.environ, "PYTHONPATH": str(root), "PYTHONDONTWRITEBYTECODE": "1"}
    out = subprocess.run([sys.executable, "-m", "aeroctrl", "--help"], capture_output=True,
                         text=True, cwd=tmp_path, env=env, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.startswith("usage: aeroctrl ")
    bad = subprocess.run([sys.executable, "-m", "aeroctrl", "flutter"], capture_output=True,
                         text=True, cwd=tmp_path, env=env, timeout=120)
    assert bad.returncode == 2 and "the following arguments are required" in bad.stderr
