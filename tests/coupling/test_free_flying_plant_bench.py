"""The free-flight benchmark (aeroctrl.benchmarks.free_flight) at its smoke size, through
``aeroctrl bench free_flight --smoke --json`` as a script would run it: it keeps the benchmark
contract and computes what it reports (no timing is asserted)."""

from __future__ import annotations

import json

from aeroctrl.cli import main


def test_smoke_run_keeps_the_contract(capsys):
    """Five steps of the coarse SFW, free flying and clamped, and one linear build: every
    case has min <= median <= p99 <= max, each plant took 5 steps with at least one interface
    evaluation each, the gust moved the free-flying wing (nonzero peak pitch rate and root
    strain), the far wake was interpolated on the SFW (its root chevron a block edge) in
    every step but at most one, and the linear model has the rigid-body outputs."""
    assert main(["bench", "free_flight", "--smoke", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["benchmark"] == "free_flight" and result["size"] == "smoke"
    cases = result["cases"]
    assert len(cases) == 3
    for c in cases:
        assert c["min"] <= c["median"] <= c["p99"] <= c["max"], c["name"]
    free, clamped, build = cases
    assert free["boundary"] == "free_flying" and clamped["boundary"] == "clamped"
    for c in (free, clamped):
        assert c["steps"] == 5 and c["fsi_iterations"]["mean"] >= 1.0
        assert c["peak_outputs"]["root_bending_strain"] > 0.0
        fw = c["far_wake_interpolation"]
        assert fw["all_direct"] == 0 and fw["interpolated"] >= c["steps"] - 1, fw
        assert 0.0 <= fw["fallback_fraction"] <= 1.0 / c["steps"]
    assert free["peak_outputs"]["pitch_rate"] > 0.0
    assert "pitch_rate" in build["outputs"] and build["states"] > 0
    assert result["free_vs_clamped"]["coarse"]["median_step"] > 0.0
