"""Bad input in case files and controller specs: one-line CaseErrors naming the key and what is
allowed (empty lists, numpy numbers), and the valid forms still accepted."""

import copy
from pathlib import Path

import pytest

from aeroctrl import CaseError, load_case
from aeroctrl.case.schema import Field, convert

MODELS = Path(__file__).resolve().parents[2] / "models"
CONTROLLERS = MODELS.parent / "controllers"

WING = {
    "name": "t",
    "flight": {"velocity": 30.0, "density": 1.2},
    "aero": {"chordwise_panels": 4, "spanwise_panels": 4},
    "surfaces": [{"name": "wing", "span": 5.0, "chord": 1.0}],
}


@pytest.mark.parametrize("key", ["surfaces.0.chord", "surfaces.0.twist_deg",
                                 "beam.twist_deg"])
def test_empty_station_list_refused(key):
    with pytest.raises(CaseError) as err:
        load_case(MODELS / "goland.toml", {key: []})
    assert str(err.value) == (f"{MODELS / 'goland.toml'}: {key} = []: must be one number or a "
                              "non-empty list")


def test_empty_list_refused_without_a_none_default_only():
    # a floats field whose default is () takes [] as "none" (e.g. limits.input_max_deg)
    assert convert([], Field("floats", ()), "k", "<dict>") == ()
    assert convert([2, 3.5], Field("floats", (0.0,)), "k", "<dict>") == (2.0, 3.5)
    with pytest.raises(CaseError, match=r"^<dict>: k = \[\]: must be one number or a non-empty "
                       r"list$"):
        convert([], Field("floats", (0.0,)), "k", "<dict>")


def test_specs_with_empty_lists_still_load():
    from aeroctrl.control.spec import load_controller_spec

    for path in sorted(CONTROLLERS.glob("*.toml")):
        spec = load_controller_spec(path)
        assert spec.name


def test_chord_stations_still_interpolate():
    d = copy.deepcopy(WING)
    d["surfaces"][0]["chord"] = [2.0, 1.0]
    s = load_case(d).surfaces[0]
    assert s.chord_at(0.5) == pytest.approx(1.5, rel=1e-15)  # linear between the stations
