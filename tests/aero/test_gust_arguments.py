"""Bad arguments of the gust helpers (aeroctrl.aero.gusts) are one-line errors naming the
argument and the allowed values, instead of histories of zeros or NaN: sample counts, sample
times, speeds, amplitudes, lengths and fronts."""

from __future__ import annotations

import numpy as np
import pytest

from aeroctrl.aero import gusts as G

DT, V = 0.001633, 140.0


def one_line(exc: pytest.ExceptionInfo) -> str:
    text = str(exc.value)
    assert "\n" not in text, text
    return text


@pytest.mark.parametrize("gust", [G.one_minus_cos(17.07, 20.0, front=-2.8),
                                  G.gust_series(np.ones(20), DT, V)])
@pytest.mark.parametrize(("args", "words"), [
    ((200, DT, np.nan), "speed = nan: allowed values are finite numbers > 0"),
    ((200, DT, -140.0), "speed = -140.0: allowed values are finite numbers > 0"),
    ((200, -DT, V), f"dt = {-DT!r}: allowed values are finite numbers > 0"),
    ((200, np.inf, V), "dt = inf: allowed values are finite numbers > 0"),
    ((200, "0.01", V), "dt = '0.01'"),
    ((-1, DT, V), "steps = -1: allowed values are integers >= 1"),
    ((0, DT, V), "steps = 0: allowed values are integers >= 1"),
    ((2.5, DT, V), "steps = 2.5: allowed values are integers >= 1"),
    ((True, DT, V), "steps = True"),
])
def test_bad_history_arguments_are_refused(gust, args, words):
    with pytest.raises(ValueError) as exc:
        gust.samples(*args)
    text = one_line(exc)
    assert words in text and ".samples" in text, text


def test_bad_gusts_are_refused():
    for make, words in (
            (lambda: G.one_minus_cos(np.nan, 20.0), "u_design = nan: allowed values are finite"),
            (lambda: G.one_minus_cos(17.07, np.inf), "length = inf: allowed values are finite "
                                                     "numbers > 0"),
            (lambda: G.one_minus_cos(17.07, 0.0), "length = 0.0"),
            (lambda: G.one_minus_cos(17.07, 20.0, front=np.nan), "front = nan"),
            (lambda: G.one_minus_cos(17.07, 20.0, delay=0.1, speed=-V), "speed = -140.0"),
            (lambda: G.VerticalGust("one_minus_cos", 1.0, np.nan), "gust length = nan"),
            (lambda: G.VerticalGust("uniform", np.inf), "gust amplitude = inf"),
            (lambda: G.gust_series(np.ones(5), DT, np.inf), "speed = inf"),
            (lambda: G.SampledGust(np.ones(5), np.inf), "spacing = inf")):
        with pytest.raises(ValueError) as exc:
            make()
        assert words in one_line(exc), words


def test_good_arguments_keep_their_history():
    # the 1 - cos gust felt at x = 0 with the front at 0: w(t) = U/2 (1 - cos(2 pi V t / L))
    # for V t <= L, to round-off (numpy integers and floats taken alike)
    g = G.one_minus_cos(17.07, 20.0, front=0.0)
    w = g.samples(np.int64(120), np.float64(DT), V)
    t = np.arange(120) * DT
    expect = np.where(V * t <= 20.0, 0.5 * 17.07 * (1.0 - np.cos(2 * np.pi * V * t / 20.0)), 0)
    np.testing.assert_allclose(w, expect, rtol=0, atol=1e-12)
    assert G.one_minus_cos(17.07, 20.0).samples(1, DT, V).shape == (1,)
