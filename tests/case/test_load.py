"""Case files: the shipped models load, overrides work and bad input gives one-line errors."""

import copy
from pathlib import Path

import pytest

from aeroctrl import CaseError, load_case

MODELS = Path(__file__).resolve().parents[2] / "models"

BASE = {
    "name": "t",
    "flight": {"velocity": 30.0, "density": 1.2},
    "aero": {"chordwise_panels": 8, "spanwise_panels": 10},
    "surfaces": [{"name": "wing", "span": 5.0, "chord": 1.0,
                  "control_surfaces": [{"name": "flap", "hinge": 0.75, "span_start": 0.6,
                                        "span_end": 0.9}]}],
}


def with_change(path, value):
    d = copy.deepcopy(BASE)
    node = d
    for p in path[:-1]:
        node = node[p]
    if value is KeyError:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return d


@pytest.mark.parametrize("name", sorted(p.stem for p in MODELS.glob("*.toml")))
def test_shipped_models_load(name):
    case = load_case(MODELS / f"{name}.toml")
    assert case.name


def test_override_contract_keys_exist():
    case = load_case(MODELS / "goland.toml", ["aero.chordwise_panels=10", "aero.spanwise_panels=8",
                                              "aero.wake_chords=5", "flight.velocity=100",
                                              "flight.density=1.1", "flight.alpha_deg=2",
                                              "flight.gravity=true", "aero.wake=free"])
    assert case.aero.chordwise_panels == 10 and case.surfaces[0].spanwise_panels == 8
    assert case.flight.velocity == 100.0 and case.flight.gravity is True
    assert case.aero.wake == "free"
    # default time step: wake rings as long as surface rings, dt = c / (M V)
    assert case.aero.time_step == pytest.approx(1.8288 / (10 * 100.0))
    assert case.aero.wake_panels == 50
    assert case.nyquist_reduced_frequency == pytest.approx(3.14159265 * 10 / 2)


def test_goland_sample_time_matches_thesis_table_6_3():
    # targets.toml: sample_time 1.633e-3 s for M = 8 at 140 m/s.
    assert load_case(MODELS / "goland.toml").aero.time_step == pytest.approx(1.633e-3, rel=1e-3)


@pytest.mark.parametrize("path,value,needle", [
    (("aero", "chordwise_panel"), 8, "unknown key 'aero.chordwise_panel'; did you mean "
                                     "'chordwise_panels'?"),
    (("flight", "velocity"), KeyError, "missing key flight.velocity"),
    (("flight", "velocity"), "fast", "flight.velocity = 'fast': must be a positive number"),
    (("flight", "velocity"), -3.0, "flight.velocity = -3.0: must be a positive number"),
    (("aero", "chordwise_panels"), 0, "aero.chordwise_panels = 0: must be a positive integer"),
    (("aero", "chordwise_panels"), 2.5, "aero.chordwise_panels = 2.5: must be a positive"),
    (("aero", "wake"), "frozen", "aero.wake = 'frozen': allowed values are prescribed, free"),
    (("aero", "wake_far_field_tolerance"), 0.5,
     "aero.wake_far_field_tolerance = 0.5: must lie in (0, 0.1]"),
    (("flight", "gravity"), "on", "flight.gravity = 'on': must be true or false"),
    (("surfaces", 0, "span"), 0.0, "surfaces.0.span = 0.0: must be a positive number"),
    (("surfaces", 0, "control_surfaces", 0, "span_end"), 0.5,
     "surfaces.0.control_surfaces.0.span_end = 0.5: must exceed span_start = 0.6"),
    (("surfaces", 0, "control_surfaces", 0, "hinge"), 1.0,
     "surfaces.0.control_surfaces.0.hinge = 1.0: must lie strictly between 0"),
    (("surfaces", 0, "control_surfaces", 0, "hinge"), 1.5,
     "surfaces.0.control_surfaces.0.hinge = 1.5: must lie in [0.0, 1.0]"),
    (("surfaces", 0, "origin"), [0, 1], "surfaces.0.origin = [0, 1]: must be a list of 3"),
    (("surfaces",), [], "a case needs [[surfaces]]"),
    (("extra",), 1, "unknown key 'extra'"),
])
def test_bad_input_gives_one_line_naming_the_key(path, value, needle):
    with pytest.raises(CaseError) as err:
        load_case(with_change(path, value))
    message = str(err.value)
    assert needle in message
    assert "\n" not in message


def test_overlapping_control_surfaces_are_rejected():
    d = copy.deepcopy(BASE)
    d["surfaces"][0]["control_surfaces"].append({"name": "aileron", "hinge": 0.8,
                                                 "span_start": 0.85, "span_end": 1.0})
    with pytest.raises(CaseError, match="'flap' and 'aileron' overlap in span"):
        load_case(d)


def test_too_few_panels_for_the_control_surface_edges():
    with pytest.raises(CaseError, match="surfaces.0.spanwise_panels = 2: must be at least 3"):
        load_case(BASE, {"aero.spanwise_panels": 2})


def test_override_errors():
    with pytest.raises(CaseError, match="expected dotted.key=value"):
        load_case(BASE, ["aero.chordwise_panels"])
    with pytest.raises(CaseError, match="unknown key 'aero.panels'"):
        load_case(BASE, ["aero.panels=3"])
    with pytest.raises(CaseError, match="no element 3"):
        load_case(BASE, ["surfaces.3.span=2"])


def test_missing_and_malformed_files(tmp_path):
    with pytest.raises(CaseError, match="no such file"):
        load_case(tmp_path / "nope.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("name = \n")
    with pytest.raises(CaseError, match="not valid TOML"):
        load_case(bad)


def test_aerofoil_model_matches_the_analysis_definition():
    from aeroctrl.analysis.aerofoil import aerofoil_case

    a, b = load_case(MODELS / "aerofoil.toml"), aerofoil_case()
    assert a.surfaces[0].span == b.surfaces[0].span and a.surfaces[0].origin == b.surfaces[0].origin
    assert (a.aero.chordwise_panels, a.aero.spanwise_panels) == (16, 1)
    assert a.aero.time_step == b.aero.time_step


def test_every_schema_key_is_documented():
    from aeroctrl.case import beam as B
    from aeroctrl.case import load as L
    from aeroctrl.case import sections as C

    doc = (MODELS / "README.md").read_text()
    for fields in (L.TOP_FIELDS, C.FLIGHT_FIELDS, C.AERO_FIELDS, C.SURFACE_FIELDS,
                   C.CONTROL_SURFACE_FIELDS, C.GUST_FIELDS, B.BEAM_FIELDS,
                   B.LUMPED_MASS_FIELDS):
        for key in fields:
            assert f"| `{key}` |" in doc, key
