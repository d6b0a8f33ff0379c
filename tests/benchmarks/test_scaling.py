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


def test_smoke_laws_keep_the_contract_and_fit_their_points(tmp_path, capsys):
    """``aeroctrl bench scaling --smoke``: the beam's laws measured at 8, 16 and 24 elements
    and the MPC horizons read from the committed mpc.json. Every law's fit is the fit of its
    points' medians; the committed fast-backend medians come back unchanged (same unit); the
    figures are written; a second run with other benchmarks keeps these laws (merge)."""
    import json

    from aeroctrl.benchmarks import scaling
    from aeroctrl.cli import main

    assert main(["bench", "scaling", "--smoke", "--json"]) == 0
    result = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert result["benchmark"] == "scaling" and result["size"] == "smoke"
    laws = {(lw["benchmark"], lw["name"]): lw for lw in result["laws"]}
    beam = laws[("beam", "HALE static solve vs elements")]
    assert [p["size"] for p in beam["points"]] == [8.0, 16.0, 24.0]
    assert all(p["source"] == "measured" and p["metric"] == "cpu" for p in beam["points"])
    for lw in result["laws"]:
        fit = common.fit_power_law([p["size"] for p in lw["points"]],
                                   [p["median"] for p in lw["points"]])
        assert lw["fit"]["exponent"] == pytest.approx(fit["exponent"], rel=1e-12)
        big = lw["predicted_2x"]
        assert big["size"] == 2 * lw["points"][-1]["size"]
        assert big["median"] == pytest.approx(common.predict_power_law(fit, big["size"]),
                                              rel=1e-12)
    committed = json.loads(common.results_path("mpc").read_text())["cases"]
    fast = {c["horizon"]: c["median"] for c in committed if c["name"].startswith(
        "aeroctrl fast (H = ")}
    law = laws[("mpc", "aeroctrl fast vs horizon")]
    assert {p["size"]: p["median"] for p in law["points"]} == {float(h): m
                                                               for h, m in fast.items()}
    for c in result["cases"]:
        assert {"name", "min", "median", "p99", "max", "unit", "peer"} <= set(c)
        assert 0.0 <= c["min"] <= c["median"] <= c["p99"] <= c["max"], c["name"]
    figures = scaling.plot(result, tmp_path)
    assert sorted(f.name for f in figures) == ["scaling_beam.png", "scaling_mpc.png"]
    assert all(f.stat().st_size > 0 for f in figures)
    other = {**result, "laws": [{**beam, "benchmark": "uvlm"}], "cases": [],
             "elapsed_s": {"uvlm": 1.0}}
    merged = scaling.merge_committed(other, result)
    assert {lw["benchmark"] for lw in merged["laws"]} == {"uvlm", "beam", "mpc"}
    assert merged["elapsed_s"]["uvlm"] == 1.0 and "beam" in merged["elapsed_s"]
    assert "| beam | HALE static solve vs elements | 8, 16, 24 | " in scaling.markdown_table(
        result)


def test_unknown_benchmark_is_refused_in_one_line():
    from aeroctrl.benchmarks import scaling

    with pytest.raises(ValueError, match="unknown benchmark.*allowed: uvlm, plant"):
        scaling.run(only=["uvlmm"])
