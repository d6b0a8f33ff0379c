"""Bad input to the gust-load alleviation pipeline (``aeroctrl gust``, ``export-controller``,
:func:`aeroctrl.workflows.gla.gust_run`): one-line CaseErrors naming the key and the allowed
values, raised before the expensive stage they guard (checked with spies on that stage), on the
coarse Goland model of conftest.py (442 states)."""

from __future__ import annotations

import tomllib
from pathlib import Path
from types import SimpleNamespace

import pytest

from aeroctrl import CaseError
from aeroctrl.cli import main
from aeroctrl.control.spec import load_controller_spec
from aeroctrl.workflows import gla
from aeroctrl.workflows.gla import models, runs

from .conftest import COARSE

LQR_SPEC = Path("controllers/goland_gla_lqr.toml")
MPC_SPEC = Path("controllers/goland_gla_mpc.toml")


def spec_dict(path: Path, **model) -> dict:
    d = tomllib.loads(path.read_text())
    d["model"].update(model)
    return d


def spec_file(tmp_path: Path, path: Path, rom_order: int) -> Path:
    out = tmp_path / path.name
    text = path.read_text().replace("rom_order = 8", f"rom_order = {rom_order}")
    assert f"rom_order = {rom_order}" in text
    out.write_text(text)
    return out


def no_reduction(*args, **kwargs):
    raise AssertionError("the reduction ran although the order was known to be bad")


def test_rom_order_above_the_real_states_is_refused_before_the_reduction(gla_case, gla_full,
                                                                         monkeypatch):
    assert gla_full.n_states == 442
    spec = load_controller_spec(spec_dict(LQR_SPEC, rom_order=450))
    gla.check_spec(gla_case, spec)  # the size estimate (an upper bound) lets 450 through
    monkeypatch.setattr(models, "reduced_model", no_reduction)
    for order in (450, 442):
        spec = load_controller_spec(spec_dict(LQR_SPEC, rom_order=order))
        with pytest.raises(CaseError) as err:
            gla.gust_run(gla_case, spec, "rom", full=gla_full)
        assert str(err.value) == (f"<dict>: model.rom_order = {order}: must be 0 (no "
                                  "reduction: the full-order model) or lie between 1 and 441 "
                                  "(the full-order model has 442 states)")


def test_rom_order_above_what_the_reduction_gives_names_the_key():
    full, rom = SimpleNamespace(n_states=442), SimpleNamespace(order=18)
    gla.check_rom_order(18, full, "s.toml: model.rom_order", rom)  # what it gives: accepted
    with pytest.raises(CaseError) as err:
        gla.check_rom_order(300, full, "s.toml: model.rom_order", rom)
    assert str(err.value) == ("s.toml: model.rom_order = 300: the balanced reduction of the "
                              "442-state model gives only 18 states (its other Hankel singular "
                              "values are at round-off); allowed 1 to 18, or 0 (no reduction)")


def test_setup_names_the_order_it_was_given(gla_case, gla_full, monkeypatch):
    monkeypatch.setattr(models, "reduced_model", no_reduction)
    with pytest.raises(CaseError, match=r"^rom_order = -1: must be 0 \(no reduction: the "
                       r"full-order model\) or a ROM order >= 1$"):
        gla.setup(gla_case, "rom", -1, full=gla_full)
    with pytest.raises(CaseError, match=r"^rom_order = 500: must be 0 .* or lie between 1 and "
                       r"441 "):
        gla.setup(gla_case, "rom", 500, full=gla_full)


@pytest.mark.parametrize("command", ["gust", "export-controller"])
def test_cli_rom_order_above_the_real_states(command, tmp_path, gla_full, gla_root, capsys,
                                             monkeypatch):
    monkeypatch.setenv("AEROCTRL_CACHE", str(gla_root / "models" / "generated"))
    monkeypatch.setattr(models, "reduced_model", no_reduction)
    spec = spec_file(tmp_path, LQR_SPEC if command == "gust" else MPC_SPEC, 450)
    args = [command, "models/goland_gla.toml", "--controller", str(spec)]
    args += ["--plant", "rom"] if command == "gust" else ["--c", str(tmp_path / "c")]
    for k, v in COARSE.items():
        args += ["--set", f"{k}={v}"]
    assert main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"aeroctrl: error: {spec}: model.rom_order = 450: must be 0 (no reduction: "
                   "the full-order model) or lie between 1 and 441 (the full-order model has 442 "
                   "states)"]


@pytest.mark.parametrize("progress", [True, False])
def test_gust_run_passes_progress_to_the_setup_and_every_run(progress, gla_case, gla_full,
                                                              gla_rom, monkeypatch):
    seen = []
    real_setup, real_run_one = runs.setup, runs.run_one

    def setup_spy(*args, **kwargs):
        seen.append(("setup", kwargs["progress"]))
        return real_setup(*args, **kwargs)

    def run_spy(plant, law, steps, measure, label, preview=None, progress=False):
        seen.append((label, progress))
        return real_run_one(plant, law, steps, measure, label, preview, progress)

    monkeypatch.setattr(runs, "setup", setup_spy)
    monkeypatch.setattr(runs, "run_one", run_spy)
    spec = load_controller_spec(MPC_SPEC)
    r = gla.gust_run(gla_case, spec, "rom", full=gla_full, rom=gla_rom, with_lqr=True,
                     settings=gla.GlaSettings(duration=0.05), progress=progress)
    assert seen == [("setup", progress), ("open loop", progress), (spec.name, progress),
                    ("LQR", progress)]
    assert r["steps"] == round(0.05 / gla_case.aero.time_step) + 1


def test_cli_gust_shows_progress_as_the_other_commands(monkeypatch):
    import aeroctrl.cli.gust as cli_gust

    seen = {}

    def gust_run_spy(case, spec, plant, **kwargs):
        seen.update(kwargs)
        return {}

    monkeypatch.setattr(gla, "gust_run", gust_run_spy)
    monkeypatch.setattr(cli_gust, "emit", lambda *args: None)
    for shown in (True, False):
        monkeypatch.setattr(cli_gust, "show_progress", lambda args, shown=shown: shown)
        assert main(["gust", "models/goland_gla.toml", "--controller", str(LQR_SPEC),
                     "--plant", "rom", *[a for k, v in COARSE.items()
                                         for a in ("--set", f"{k}={v}")]]) == 0
        assert seen["progress"] is shown


def test_rom_order_zero_designs_on_the_full_order_model(gla_case, gla_full, monkeypatch):
    """``model.rom_order = 0``: no reduction; the controller is designed on the full-order
    design model (442 states), which as the "rom" plant flies the gust as the full-order
    linear plant does."""
    monkeypatch.setattr(models, "reduced_model", no_reduction)
    spec = load_controller_spec(spec_dict(LQR_SPEC, rom_order=0))
    settings = gla.GlaSettings(duration=0.1)
    r = gla.gust_run(gla_case, spec, "rom", full=gla_full, settings=settings)
    assert (r["rom_order"], r["full_order_states"], r["rom_method"]) == (442, 442, "full_order")
    from aeroctrl.cli.text import gust_text

    assert gust_text(r).splitlines()[0].endswith(
        "controller goland_gla_lqr (lqr) on the full-order model (442 states, no reduction)")
    lin = gla.setup(gla_case, "linear", 0, full=gla_full, settings=settings).open_loop()
    for key in ("peak_root_bending_strain", "peak_root_torsion_strain"):
        # the same model, explicit against descriptor form: equal to round-off (1e-9 relative)
        assert r["open_loop"][key] == pytest.approx(lin.peaks()[key], rel=1e-9)
    # the LQR on the full state acts: the flap moves and the bending peak changes
    assert r["peak_flap_deg"] > 0.01
    assert r["closed_loop"]["change_vs_open_loop"]["peak_root_bending_strain"] != 0.0


def test_build_controller_checks_a_nonzero_rom_order_against_the_model():
    import warnings

    from aeroctrl.control import LQR
    from aeroctrl.control.model import ControlWarning
    from aeroctrl.control.spec import build_controller
    from aeroctrl.sim.synthetic import modal_model

    model = modal_model(3, seed=1)  # 6 states, inputs [u, w]
    assert model.n_states == 6
    base = {"name": "t", "kind": "lqr", "model": {"disturbance_inputs": [1]},
            "weights": {"states": 1.0}}
    # a spec that does not give rom_order has the default 8: built on the model given, warned
    for model_table in ({"rom_order": 8, "disturbance_inputs": [1]}, {"disturbance_inputs": [1]}):
        with pytest.warns(ControlWarning) as rec:
            law = build_controller(load_controller_spec({**base, "model": model_table}), model)
        assert isinstance(law, LQR)
        assert str(rec[0].message) == (
            "<dict>: model.rom_order = 8 but the model has 6 states: the controller is built on "
            "the model given (model.rom_order = 0 means any model)")
    for order in (0, 6):
        spec = load_controller_spec({**base, "model": {"rom_order": order,
                                                       "disturbance_inputs": [1]}})
        with warnings.catch_warnings():
            warnings.simplefilter("error", ControlWarning)
            assert isinstance(build_controller(spec, model), LQR)


@pytest.mark.parametrize("duration", [0.0, -1.0, float("nan"), float("inf")])
def test_turbulence_duration_is_positive_and_finite(duration):
    case = gla.gust_case("models/goland_gla.toml", 20.0, overrides=COARSE)
    with pytest.raises(CaseError) as err:
        gla.turbulence(case, duration)
    assert str(err.value) == (f"turbulence: duration = {duration}: must be a finite number of "
                              "seconds > 0 (or None for the gust runs' default)")
