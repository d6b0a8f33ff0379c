"""The lattice extrapolation of ``studies/sfw_bff_convergence.py`` (:func:`observed_order`,
:func:`extrapolate_antisymmetric`) on synthetic run records whose crossing speeds follow a
closed form ``V(M) = V_inf + C M^-p`` in the chordwise panels, so that the observed order, the
limit, the spanwise corrections and the combined estimate are known exactly; and the reasons
given where no extrapolation is made (a lattice without a crossing, a non-monotone sequence).
No models are built: runs in well under a second."""

from __future__ import annotations

import numpy as np
import pytest

from studies.sfw_bff_convergence import (
    chordwise_sizes,
    extrapolate,
    extrapolate_antisymmetric,
    observed_order,
    uniform_chordwise,
)

V_INF, C, P = 140.0, -700.0, 1.5  # m/s, m/s, order: 4 x 10 -> 52.5 m/s, rising with M
F_INF, CF, PF = 14.0, 30.0, 2.0  # Hz, Hz, order


def speed(m: int) -> float:
    """Closed-form crossing speed (m/s) at ``m`` chordwise panels."""
    return V_INF + C * m ** -P


def freq(m: int) -> float:
    """Closed-form crossing frequency (Hz) at ``m`` chordwise panels."""
    return F_INF + CF * m ** -PF


def record(m: int, n: int, f: float, v: float | None, fr: float | None,
           wake: float = 8.0, real0: float = -1.0) -> dict:
    """A run record as ``run`` writes it (only the keys the extrapolation reads): a branch from
    30 m/s whose real part is ``real0`` (1/s) there and which crosses at ``v`` (or not)."""
    stops = {"up": f"unstable at {v:g} m/s" if v else "end of speeds", "down": "end of speeds"}
    return {"panels": [m, n], "span_fraction": f, "wake_chords": wake, "bff_speed": 40.0,
            "antisymmetric": {"instability_speed": v, "instability_frequency_hz": fr,
                              "stops": stops, "speeds": [30.0, 200.0], "real": [real0, -0.5],
                              "frequency_hz": [14.71, 15.0]}}


def test_observed_order_recovers_the_closed_form():
    """Three sizes 1/M (M = 4, 8, 10: unequal ratios) of V_inf + C M^-p: the order and limit
    to 1e-8 (brentq's 1e-10 tolerance on p, amplified by C h^p ln h < 10 m/s per unit p), and
    the GCI is Roache's formula of the finest pair."""
    ms = np.array([4.0, 8.0, 10.0])
    o = observed_order(1.0 / ms, np.array([speed(int(m)) for m in ms]))
    assert o["order"] == pytest.approx(P, abs=1e-8)
    assert o["extrapolated"] == pytest.approx(V_INF, abs=1e-8)
    r, d2 = 10.0 / 8.0, speed(8) - speed(10)
    assert o["gci_fine"] == pytest.approx(1.25 * abs(d2) / (r ** P - 1) / speed(10), rel=1e-8)


def test_observed_order_refuses_a_non_monotone_sequence():
    """Differences of opposite sign: no order, the reason says why."""
    o = observed_order(1.0 / np.array([4.0, 8.0, 10.0]), np.array([54.6, 107.3, 100.0]))
    assert o["order"] is None and "not monotone" in o["reason"]


def test_antisymmetric_extrapolation_and_combined_estimate():
    """20 %: N = 10 at M = 4, 8, 10 from the closed forms, N = 20 at M = 8 a fixed 6 m/s lower:
    chordwise order and limits of speed and frequency recovered, spanwise difference -6 m/s at
    M = 8 with its order-1 / order-2 limits, combined = limit + 2 d (order 1), + 4 d / 3
    (order 2).  Records of another wake and the 10 % position (no thesis value) are ignored."""
    runs = [record(m, 10, 0.2, speed(m), freq(m)) for m in (4, 8, 10)]
    runs += [record(8, 20, 0.2, speed(8) - 6.0, freq(8) - 0.5),
             record(6, 10, 0.2, 1.0, 1.0, wake=16.0), record(4, 10, 0.1, 90.0, 20.0)]
    e = extrapolate_antisymmetric(runs)["0.2"]
    assert e["thesis"] == {"speed": 150.0, "frequency_hz": 14.3}
    assert sorted(e["lattices"]) == ["10x10", "4x10", "8x10", "8x20"]
    c = e["chordwise"]["10"]
    assert c["M"] == [4, 8, 10]
    assert c["speed"]["order"] == pytest.approx(P, abs=1e-8)
    assert c["speed"]["extrapolated"] == pytest.approx(V_INF, abs=1e-8)
    assert c["frequency_hz"]["order"] == pytest.approx(PF, abs=1e-8)
    assert c["frequency_hz"]["extrapolated"] == pytest.approx(F_INF, abs=1e-8)
    assert list(c["triples"]) == ["4,8,10"]
    assert c["triples"]["4,8,10"]["order"] == pytest.approx(P, abs=1e-8)
    assert "20" not in e["chordwise"]  # one M only at N = 20
    s = e["spanwise"]["8"]["speed"]
    assert s["difference"] == pytest.approx(-6.0, abs=1e-12)
    assert s["extrapolated_order_1"] == pytest.approx(speed(8) - 12.0, abs=1e-12)
    assert s["extrapolated_order_2"] == pytest.approx(speed(8) - 8.0, abs=1e-12)
    cb = e["combined"]
    assert cb["spanwise_difference_at_M"] == 8
    assert cb["order_1"] == pytest.approx(V_INF - 12.0, abs=1e-8)
    assert cb["order_2"] == pytest.approx(V_INF - 8.0, abs=1e-8)


def test_lattice_without_a_crossing_breaks_its_sequence():
    """30 %: no upward crossing at 4 x 10, the root unstable already at the lowest speed: the
    N = 10 sequence is not extrapolated, the reason names the lattice and why, no combined
    estimate; the spanwise pair at M = 8 (both crossing) is still reported.  A root stable to
    the last speed is told apart from it."""
    runs = [record(4, 10, 0.3, None, None, real0=0.036), record(8, 10, 0.3, 88.0, 14.6),
            record(10, 10, 0.3, 95.0, 14.0), record(8, 20, 0.3, 80.5, 13.3),
            record(8, 20, 0.2, None, None)]
    ext = extrapolate_antisymmetric(runs)
    e = ext["0.3"]
    c = e["chordwise"]["10"]
    assert c["M"] == [4, 8, 10] and "speed" not in c
    assert c["triples"] == {"4,8,10": {"order": None, "reason": "a lattice without a crossing"}}
    assert c["reason"] == ("no upward crossing at 4 x 10 (unstable already at 30 m/s, the lowest"
                           " speed followed (+0.036 1/s at 14.71 Hz)): not extrapolated")
    assert e["combined"] is None and e["combined_reason"].endswith(c["reason"])
    assert e["spanwise"]["8"]["speed"]["difference"] == pytest.approx(-7.5, abs=1e-12)
    assert e["lattices"]["4x10"]["speed"] is None
    assert ext["0.2"]["lattices"]["8x20"]["no_crossing"] == "no crossing: end of speeds"
    assert ext["0.2"]["combined_reason"].endswith("fewer than three M")


def test_non_monotone_sequence_gives_no_combined_estimate():
    """20 %: a sequence that rises then falls with M: no order, and the combined estimate is
    withheld with the chordwise reason."""
    runs = [record(4, 10, 0.2, 54.6, 17.8), record(8, 10, 0.2, 107.3, 16.9),
            record(10, 10, 0.2, 100.0, 16.0), record(8, 20, 0.2, 101.2, 15.8)]
    e = extrapolate_antisymmetric(runs)["0.2"]
    assert e["chordwise"]["10"]["speed"]["order"] is None
    assert e["chordwise"]["10"]["triples"]["4,8,10"]["order"] is None
    assert e["combined"] is None
    assert "not monotone" in e["combined_reason"]


def test_uniform_lattices_are_the_primary_sequence():
    """The SFW's hinge line at 75 % chord is a lattice station: M panels are equally spaced
    exactly when 0.75 M is an integer.  With M = 4, 6, 8, 10, 12 at N = 10 the primary
    sequence is the uniform 4, 8, 12 (its closed-form order and limit recovered to 1e-8), the
    non-uniform 6 and 10 (values off the closed form) only in the triples."""
    assert [m for m in range(4, 17) if uniform_chordwise(m)] == [4, 8, 12, 16]
    runs = [record(m, 10, 0.2, speed(m) + (0.0 if m % 4 == 0 else 9.0), freq(m))
            for m in (4, 6, 8, 10, 12)]
    c = extrapolate_antisymmetric(runs)["0.2"]["chordwise"]["10"]
    assert c["M"] == [4, 8, 12] and c["uniform_lattices"] == [4, 8, 12]
    assert c["speed"]["order"] == pytest.approx(P, abs=1e-8)
    assert c["speed"]["extrapolated"] == pytest.approx(V_INF, abs=1e-8)
    assert len(c["triples"]) == 10
    assert c["triples"]["4,8,12"]["extrapolated"] == pytest.approx(V_INF, abs=1e-8)
    assert c["triples"]["6,8,10"]["order"] is None  # 9 m/s off at 6 and 10: not monotone


def test_bff_chordwise_sequence_on_uniform_lattices():
    """The BFF's chordwise extrapolation takes the same sizes: at N = 10 with M = 4 ... 12 the
    uniform 4, 8, 12 (closed-form order and limit to 1e-8), at N = 20 with M = 4, 6, 8 (two
    uniform) the three finest."""
    assert chordwise_sizes([4, 6, 8, 10, 12]) == [4, 8, 12]
    assert chordwise_sizes([4, 6, 8]) == [4, 6, 8]
    runs = [{**record(m, n, 0.2, None, None), "bff_speed": speed(m)}
            for m, n in ((4, 10), (6, 10), (8, 10), (10, 10), (12, 10), (4, 20), (6, 20),
                         (8, 20))]
    e = extrapolate(runs)["0.2"]
    assert e["chordwise"]["10"]["M"] == [4, 8, 12]
    assert e["chordwise"]["10"]["order"] == pytest.approx(P, abs=1e-8)
    assert e["chordwise"]["10"]["extrapolated"] == pytest.approx(V_INF, abs=1e-8)
    assert e["chordwise"]["20"]["M"] == [4, 6, 8]
    assert e["chordwise"]["20"]["extrapolated"] == pytest.approx(V_INF, abs=1e-8)


@pytest.mark.parametrize("low", ["25", "40", "0"])
def test_anti_from_refuses_speeds_off_the_grid(low, capsys):
    """``--anti-from`` must be 30 m/s (the identification speed) or 10 or 20 below it: one
    error line naming the option and the allowed values, before any model or file is used."""
    from studies.sfw_bff_convergence import main

    with pytest.raises(SystemExit) as exc:
        main(["--lattice", "4", "10", "--anti-from", low])
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert err.endswith(f"error: --anti-from: {float(low):g}; allowed 30 m/s or below it in "
                        "10 m/s steps, above 0")
