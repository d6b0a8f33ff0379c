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


def test_numpy_numbers_are_numbers():
    import numpy as np

    plain = load_case(MODELS / "goland.toml", {"aero.chordwise_panels": 4,
                                               "flight.velocity": 120.0})
    np_case = load_case(MODELS / "goland.toml", {"aero.chordwise_panels": np.int64(4),
                                                 "flight.velocity": np.float32(120.0)})
    assert np_case.aero.chordwise_panels == 4 and type(np_case.aero.chordwise_panels) is int
    assert np_case.flight.velocity == 120.0  # exact in float32
    assert np_case.digest() == plain.digest()  # one artifact key for one case
    d = copy.deepcopy(WING)
    d["surfaces"][0]["chord"] = np.array([2.0, 1.0])
    assert load_case(d).surfaces[0].chord == (2.0, 1.0)


@pytest.mark.parametrize("value,needle", [
    (True, "must be a positive integer"),
    (4.0, "must be a positive integer"),
    ("4", "must be a positive integer"),
])
def test_integers_still_refuse_bools_floats_and_strings(value, needle):
    with pytest.raises(CaseError, match=f"aero.chordwise_panels = .*: {needle}$"):
        load_case(MODELS / "goland.toml", {"aero.chordwise_panels": value})


def test_schema_numbers_accept_numbers_integral_and_real():
    import fractions

    import numpy as np

    assert convert(np.int64(3), Field("int", positive=True), "k", "<dict>") == 3
    assert convert(np.uint8(3), Field("int"), "k", "<dict>") == 3
    assert convert(fractions.Fraction(1, 2), Field("float"), "k", "<dict>") == 0.5
    assert convert(np.float32(0.5), Field("float"), "k", "<dict>") == 0.5
    for bad in (np.float64(3.0), np.bool_(True), True):
        with pytest.raises(CaseError, match="must be an integer$"):
            convert(bad, Field("int"), "k", "<dict>")


def test_spec_output_weights_accept_numpy_numbers():
    import tomllib

    import numpy as np

    from aeroctrl.control.spec import load_controller_spec

    d = tomllib.loads((CONTROLLERS / "goland_gla_mpc_bending.toml").read_text())
    d["mpc"]["horizon"] = np.int64(40)
    d["weights"]["output_weights"] = {"root_bending_strain": np.float32(2.0)}
    spec = load_controller_spec(d)
    assert spec.mpc["horizon"] == 40 and spec.weights["output_weights"] == {
        "root_bending_strain": 2.0}
    d["weights"]["output_weights"] = {"root_bending_strain": True}
    with pytest.raises(CaseError, match="weights.output_weights.root_bending_strain = True: "
                       "must be a non-negative number"):
        load_controller_spec(d)


def test_gust_amplitude_bounded_by_the_flight_speed():
    from aeroctrl.case.sections import GUST_MAX_RATIO

    gla = MODELS / "goland_gla.toml"  # 140 m/s: |amplitude| <= 140 m/s
    assert GUST_MAX_RATIO == 1.0
    for ok in (140.0, -140.0, 17.07):
        assert load_case(gla, {"gust.amplitude": ok}).gust.amplitude == ok
    for bad in (140.001, -140.001, 1e300):
        with pytest.raises(CaseError) as err:
            load_case(gla, {"gust.amplitude": bad})
        assert str(err.value) == (f"{gla}: gust.amplitude = {bad}: must lie in [-140, 140] m/s: "
                                  "at most 1.0 x flight.velocity = 140 m/s (a gust incidence of "
                                  "at most 45.0 deg)")
    # the thesis's extended Goland gust (17.07 m/s at 28 m/s, section 6.3.4) is accepted
    ext = load_case(MODELS / "goland_extended.toml", {
        "gust.shape": "one_minus_cos", "gust.amplitude": 17.07, "gust.length": 20.0})
    assert ext.gust.amplitude == 17.07 and ext.flight.velocity == 28.0
    # the bound is documented in the [gust] table of models/README.md
    row = next(line for line in (MODELS / "README.md").read_text().splitlines()
               if line.startswith("| `amplitude` |"))
    assert f"<= {GUST_MAX_RATIO} flight.velocity" in row
