"""The root tracker of ``studies/sfw_bff_linear.py`` (:func:`follow`, :func:`refine_crossing`,
:func:`lost`) on a synthetic two-mode family with a closed-form crossing: a low-frequency
"short period" rising in frequency and a "bending" root falling towards it, coupled in
proportion to the speed, so that one of them crosses into the right half plane between 50 and
54 m/s.  Runs in well under a second."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import brentq

from studies.sfw_bff_linear import BRANCHES, follow, lost, refine_crossing

SPEEDS = np.arange(30.0, 70.0 + 1e-9, 4.0)


def family(v: float, f0: float = 0.5) -> np.ndarray:
    """2 x 2 complex matrix whose eigenvalues (1/s) are the two roots at speed ``v`` (m/s):
    uncoupled roots -1.5 + 2 pi i (f0 + 0.04 (v - 30)) and -2.5 + 2 pi i (5.0 - 0.02 v) (4.4 Hz
    at 30 m/s, as the SFW's bending), coupling 0.15 v 1/s."""
    a1 = -1.5 + 2j * np.pi * (f0 + 0.04 * (v - 30.0))
    a2 = -2.5 + 2j * np.pi * (5.0 - 0.02 * v)
    g = 0.15 * v
    return np.array([[a1, g], [g, a2]])


def closed_form(v: float, f0: float = 0.5) -> np.ndarray:
    """The two eigenvalues of :func:`family` from the quadratic's formula."""
    (a1, g), (_, a2) = family(v, f0)
    mean, half = (a1 + a2) / 2, (a1 - a2) / 2
    r = np.sqrt(half * half + g * g)
    return np.array([mean + r, mean - r])


def candidates_for(band: tuple[float, float], f0: float = 0.5):
    """``follow``'s candidates: the eigenvalues (numpy's solver) inside ``band`` (Hz)."""
    def candidates(v: float, near: complex):
        s = np.linalg.eigvals(family(v, f0))
        f = s.imag / (2 * np.pi)
        return s[(f > band[0]) & (f < band[1])], 1e3
    return candidates


def test_crossing_matches_the_closed_form():
    """Followed from 30 m/s (1/s guess near the low root) the unstable root's crossing, refined
    to a 1e-7 m/s bracket, is the closed form's (root of max Re by brentq to 1e-12) within
    1e-5 m/s and 1e-5 Hz (bracket plus the final linear interpolation across it)."""
    cand = candidates_for((0.2, 10.0))
    branch, stops = follow(cand, SPEEDS, 30.0, -1.5 + 2j * np.pi * 0.5)
    assert stops == {"up": "end of speeds", "down": "end of speeds"}
    assert lost(stops) is None
    # the followed branch is the closed form's continuous root at every speed
    for v, s in branch.items():
        assert np.min(np.abs(closed_form(v) - s)) < 1e-9
    v_ref = brentq(lambda v: max(closed_form(v).real), 30.0, 70.0, xtol=1e-12)
    s_ref = closed_form(v_ref)[np.argmax(closed_form(v_ref).real)]
    assert 50.0 < v_ref < 54.0
    vc, fc = refine_crossing(cand, branch, iters=60, tol=1e-7)
    assert vc == pytest.approx(v_ref, abs=1e-5)
    assert fc == pytest.approx(s_ref.imag / (2 * np.pi), abs=1e-5)
    # two Illinois steps (the study's default) already land within 0.5 m/s
    v2, _ = refine_crossing(cand, branch, iters=2)
    assert abs(v2 - v_ref) < 0.5


def test_until_unstable_stops_after_the_bracket():
    """With ``until_unstable`` the branch ends at the first unstable speed, which still
    brackets the same crossing (within 1e-5 m/s of the full branch's)."""
    cand = candidates_for((0.2, 10.0))
    full, _ = follow(cand, SPEEDS, 30.0, -1.5 + 2j * np.pi * 0.5)
    short, stops = follow(cand, SPEEDS, 30.0, -1.5 + 2j * np.pi * 0.5, until_unstable=True)
    first = min(v for v, s in full.items() if s.real > 0)
    assert max(short) == first
    assert stops["up"] == f"unstable at {first:g} m/s"
    assert lost(stops) is None
    a = refine_crossing(cand, full, iters=60, tol=1e-7)[0]
    b = refine_crossing(cand, short, iters=60, tol=1e-7)[0]
    assert a == pytest.approx(b, abs=1e-5)


def test_low_starting_root_is_identified_not_silently_lost():
    """A short period at 0.43 Hz at 30 m/s (as with the masses at 30 % span on the 4 x 20
    lattice, 0.51 Hz): the study's band (from 0.2 Hz) identifies it and follows it to the end;
    the old 0.8 Hz floor does not identify it, and says so."""
    f0 = 0.3  # uncoupled low root at 0.30 Hz at 30 m/s
    s30 = np.linalg.eigvals(family(30.0, f0))
    low = s30[np.argmin(s30.imag)]
    assert 0.2 < low.imag / (2 * np.pi) < 0.8
    guess, band, _ = BRANCHES["short period"]
    fine = np.arange(30.0, 70.0 + 1e-9, 2.0)
    branch, stops = follow(candidates_for(band, f0), fine, 30.0, guess)
    assert branch[30.0] == low
    assert max(branch) == fine[-1] and lost(stops) is None
    # in 4 m/s steps this fast-rising low root moves by more than 35 % of its |s| (0.43 to
    # 0.64 Hz): the branch stops there and says so
    coarse, coarse_stops = follow(candidates_for(band, f0), SPEEDS, 30.0, guess)
    assert list(coarse) == [30.0]
    assert coarse_stops["up"].startswith("jump of") and lost(coarse_stops)
    old, old_stops = follow(candidates_for((0.8, 3.8), f0), SPEEDS, 30.0, guess)
    assert old == {}
    assert lost(old_stops) == old_stops["identified"]
    assert old_stops["identified"].startswith("no qualifying root")


def test_branch_leaving_its_band_is_reported():
    """A band ending at 2.0 Hz: the low root leaves it on the way up and the branch says where
    (the next speed, where neither closed-form root is inside the band), so that a missing
    crossing is not mistaken for a stable branch."""
    cand = candidates_for((0.2, 2.0))
    branch, stops = follow(cand, SPEEDS, 30.0, -1.5 + 2j * np.pi * 0.5)
    assert max(branch) < SPEEDS[-1]
    nxt = float(SPEEDS[SPEEDS > max(branch)][0])
    f = closed_form(nxt).imag / (2 * np.pi)
    assert not np.any((f > 0.2) & (f < 2.0))
    assert stops["up"] == f"no qualifying root at {nxt:g} m/s"
    assert lost(stops) == stops["up"]
