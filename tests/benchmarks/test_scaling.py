"""The scaling laws of the benchmarks: the power-law fit of ``aeroctrl.benchmarks.common``
against synthetic laws with known exponents, residuals and intervals."""

from __future__ import annotations

import numpy as np
import pytest

from aeroctrl.benchmarks import common


def test_fit_recovers_an_exact_power_law():
    """t = 3e-4 n^2.5 sampled at four sizes: the line through the logarithms is exact, so
    the exponent and prefactor come back to rounding (1e-10 relative: a handful of ulps of
    log and exp) and the residual is zero."""
    n = np.array([10.0, 20.0, 40.0, 80.0])
    fit = common.fit_power_law(n, 3e-4 * n ** 2.5)
    assert fit["exponent"] == pytest.approx(2.5, rel=1e-10)
    assert fit["prefactor"] == pytest.approx(3e-4, rel=1e-10)
    assert fit["residual_rms_log"] < 1e-10
    assert fit["exponent_ci"][0] == pytest.approx(2.5, rel=1e-8)
    assert fit["exponent_ci"][1] == pytest.approx(2.5, rel=1e-8)
    assert common.predict_power_law(fit, 160.0) == pytest.approx(3e-4 * 160.0 ** 2.5,
                                                                 rel=1e-9)


def test_fit_stderr_and_interval_match_the_closed_form():
    """Three points at log n = -1, 0, 1 with residuals (d, -2d, d) about log t = 0.7 + 1.8
    log n: the residuals are orthogonal to the line, so the slope is exactly 1.8 and the
    intercept 0.7; RSS = 6 d^2 on one degree of freedom and sum (x - mean)^2 = 2, so the
    slope's standard error is sqrt(3) d and the 95 % half-width t(0.975, 1) sqrt(3) d, with
    t(0.975, 1) = tan(pi * 0.475) = 12.7062 (Student t with one degree of freedom is
    Cauchy). Tolerance 1e-9 relative: closed forms evaluated in double precision."""
    d = 0.05
    x = np.array([-1.0, 0.0, 1.0])
    y = 0.7 + 1.8 * x + np.array([d, -2 * d, d])
    fit = common.fit_power_law(np.exp(x), np.exp(y))
    assert fit["exponent"] == pytest.approx(1.8, rel=1e-9)
    assert fit["prefactor"] == pytest.approx(np.exp(0.7), rel=1e-9)
    assert fit["exponent_stderr"] == pytest.approx(np.sqrt(3.0) * d, rel=1e-9)
    half = np.tan(np.pi * 0.475) * np.sqrt(3.0) * d
    assert fit["exponent_ci"] == pytest.approx([1.8 - half, 1.8 + half], rel=1e-9)
    assert fit["residual_rms_log"] == pytest.approx(np.sqrt(6.0 * d * d / 3.0), rel=1e-9)
    assert fit["points"] == 3


def test_two_points_give_the_line_without_an_interval():
    fit = common.fit_power_law([2.0, 8.0], [1.0, 4.0])
    assert fit["exponent"] == pytest.approx(1.0, rel=1e-12)
    assert np.isnan(fit["exponent_stderr"]) and all(np.isnan(fit["exponent_ci"]))


@pytest.mark.parametrize("sizes, times, match", [
    ([1.0], [1.0], "at least two"),
    ([1.0, 2.0], [1.0], "sizes but"),
    ([1.0, -2.0], [1.0, 2.0], "positive"),
    ([1.0, 2.0], [1.0, float("nan")], "positive"),
    ([3.0, 3.0], [1.0, 2.0], "not all be equal"),
])
def test_bad_points_are_refused_in_one_line(sizes, times, match):
    with pytest.raises(ValueError, match=match):
        common.fit_power_law(sizes, times)
