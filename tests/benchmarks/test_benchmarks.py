"""The timing benchmarks (:mod:`aeroctrl.benchmarks`): DESIGN.md's ``bench`` JSON contract at
the smoke size, through ``aeroctrl bench NAME --smoke --json`` as a script would run it; the
peers run whenever their packages are installed; the shared helper; and no module of the
package loads files by path or edits ``sys.path``.

Timing values are never asserted, only their order (min <= median <= p99 <= max) and the
non-timing values the benchmarks record (agreement with the peers, model sizes).
"""

from __future__ import annotations

import ast
import importlib
import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest

from aeroctrl.benchmarks import common
from aeroctrl.cli import main

PACKAGE = Path(__file__).resolve().parents[2] / "aeroctrl"
SMOKE = ("uvlm", "linear", "beam", "flutter", "rom", "mpc", "plant")
CONTRACT = {"name", "min", "median", "p99", "max", "unit", "peer"}


def _bench(name: str, capsys: pytest.CaptureFixture[str]) -> dict:
    assert main(["bench", name, "--smoke", "--json"]) == 0
    return json.loads(capsys.readouterr().out.strip().splitlines()[-1])


def _values(name: str, result: dict) -> None:
    """What each smoke run must compute besides timings."""
    cases = {c["name"]: c for c in result["cases"]}
    if name == "linear":  # 4 x 8 rings, 40 x 8 wake rings, Gamma' of the rings
        assert [c["states"] for c in cases.values()] == [32 + 320 + 32]
    elif name == "flutter":
        assert all(c["states"] == 384 + 8 for c in cases.values())  # + 4 modes (q, q')
    elif name == "beam":
        static = cases["beam_static_hale"]
        assert static["tip_deflection_m"] > 0 and static["newton_iterations"] > 0
    elif name == "rom":
        assert all(c["order"] == 12 for c in cases.values())
        against = {a["against"] for a in result["agreement"]}
        assert "dense" in against
        if common.RAN in result["peers"].values():
            assert "slycot" in against
        for a in result["agreement"]:
            assert a["leading_20_hsv_max_relative_difference"] < 1e-8
            assert a["rom_frf_max_difference_relative"] < 1e-8
    elif name == "mpc":
        fast = [c for n, c in cases.items() if n.startswith("aeroctrl fast")]
        assert fast and all(c["first_move_error_max_rad"] < 1e-9 for c in fast)
        rate = [c for c in fast if c["rate_limited"]]  # the rate bound binds along the loop
        assert rate and all(c["rate_limited_steps"] > 0 for c in rate)
        assert all(c["solver_failures"] == 0 for c in cases.values() if "solver_failures" in c)
    elif name == "plant":  # the strong scheme iterates, the staggered one evaluates once
        by = {c["variant"]: c for c in cases.values()}
        for key in ("strong", "strong_exact"):
            strong = by[key]
            assert strong["fsi_iterations"]["mean"] >= 1.0 and strong["fsi_residual_max"] < 1e-6
        assert by["staggered"]["fsi_iterations"] == {"mean": 1.0, "max": 1}
        assert result["coupling_comparison"]["evaluations_per_step"] >= 1.0
        diff = result["coupling_comparison"]["exact_vs_fast"]["max_output_difference_of_peak"]
        assert max(diff.values()) < 1e-3  # the fast path against the exact one (0.1 % of peak)
    elif name == "uvlm":
        ours = [c for c in cases.values() if not c["peer"]]
        assert all(c["panels"] == 16 and 0 < c["kernel_fraction"] <= 1 for c in ours)


@pytest.mark.parametrize("name", SMOKE)
def test_smoke_run_keeps_the_contract_and_runs_the_peers(name, capsys):
    module = importlib.import_module(f"aeroctrl.benchmarks.{name}")
    result = _bench(name, capsys)
    assert result["benchmark"] == name and result["size"] == "smoke"
    assert result["cases"]
    for c in result["cases"]:
        assert CONTRACT <= set(c), c["name"]
        assert isinstance(c["name"], str) and isinstance(c["peer"], bool)
        assert c["unit"] in ("s", "ms", "us")
        assert 0.0 <= c["min"] <= c["median"] <= c["p99"] <= c["max"] < np.inf, c["name"]
    names = [c["name"] for c in result["cases"]]
    assert len(set(names)) == len(names)
    assert {"python", "platform", "cpus", "load_average", "packages"} <= set(result["machine"])
    table = module.format_table(result)
    assert all(n in table for n in names)
    _values(name, result)

    assert set(result["peers"]) == set(module.PEERS)
    if not module.PEERS:
        assert result["peer_status"].startswith("none: ")
        assert not any(c["peer"] for c in result["cases"])
        return
    missing = [pkg for pkg in module.PEERS.values() if importlib.util.find_spec(pkg) is None]
    for peer, pkg in module.PEERS.items():
        if pkg in missing:
            assert result["peers"][peer].startswith("not installed: ")
            continue
        assert result["peers"][peer] == common.RAN, f"{peer}: {result['peers'][peer]}"
        assert any(c["peer"] and c["name"].startswith(peer) for c in result["cases"]), peer
    for pkg in missing:
        pytest.importorskip(pkg, reason=f"peer package {pkg!r} is not installed: it comes with "
                                        "the 'bench' extra (pip install -e '.[bench]')")
    assert result["peer_status"] == common.RAN


def test_stats_orders_and_converts_units():
    s = common.stats([3e-3, 1e-3, 2e-3], "ms", mean=True)
    assert s["unit"] == "ms"
    assert (s["min"], s["median"], s["max"]) == pytest.approx((1.0, 2.0, 3.0))
    assert s["p99"] == pytest.approx(2.98) and s["mean"] == pytest.approx(2.0)
    assert common.stats([2.5e-6], "us") == pytest.approx(
        {"min": 2.5, "median": 2.5, "p99": 2.5, "max": 2.5, "unit": "us"})
    with pytest.raises(ValueError, match="unit"):
        common.stats([1.0], "minutes")
    with pytest.raises(ValueError, match="no timing samples"):
        common.stats([], "s")


def test_peer_status_convention():
    peers = common.peer_table(["A", "B"], enabled=False)
    assert peers == {"A": common.SKIPPED, "B": common.SKIPPED}
    assert common.overall_status(peers) == "skipped (--no-peers)"
    peers = common.peer_table(["A", "B"], enabled=True)
    common.record_peer(peers, "A", common.RAN)
    common.record_peer(peers, "B", common.RAN)
    assert common.overall_status(peers) == "ran"
    common.record_peer(peers, "B", common.failed(RuntimeError("diverged")))
    common.record_peer(peers, "B", common.RAN)  # a failure is not overwritten by a later run
    assert peers["B"] == "failed: RuntimeError: diverged"
    assert common.overall_status(peers) == "B: failed: RuntimeError: diverged"
    assert common.not_installed(ImportError("No module named 'x'")).startswith(
        "not installed: No module named 'x'; install the 'bench' extra")
    assert common.overall_status({}, "SHARPy pins numpy < 2") == "none: SHARPy pins numpy < 2"


def test_format_cases_lists_every_column():
    cases = [{"name": "ours", "min": 1.0, "median": 2.0, "p99": 3.0, "max": 4.0, "unit": "ms",
              "peer": False, "horizon": 10},
             {"name": "theirs", "min": 1234.5, "median": 0.01234, "p99": 5.0, "max": 6.0,
              "unit": "ms", "peer": True}]
    lines = common.format_cases(cases, ("horizon",)).splitlines()
    assert lines[0].split() == ["case", "min", "median", "p99", "max", "unit", "peer",
                                "parameters"]
    assert lines[1].split() == ["ours", "1.000", "2.000", "3.000", "4.000", "ms", "no",
                                "horizon=10"]
    assert lines[2].split() == ["theirs", "1234", "0.01234", "5.000", "6.000", "ms", "yes"]


def _fake_run(quick: bool = False, peers: bool = True, progress: bool = False,
              smoke: bool = False) -> dict:
    size = common.size_name(quick, smoke)
    return {**common.result_header("fake", size, {}, "none here"),
            "cases": [{"name": "x", **common.stats([1.0, 2.0], "s"), "peer": False}]}


def test_only_full_runs_replace_the_committed_results(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(common, "RESULTS_DIR", tmp_path / "results")
    for argv in (["--quick"], ["--smoke"], ["--smoke", "--no-peers"]):
        result, path = common.bench_main("fake", _fake_run, str, argv)
        assert path is None and result["size"] == argv[0][2:]
    assert not (tmp_path / "results").exists()
    out = tmp_path / "quick.json"
    _, path = common.bench_main("fake", _fake_run, str, ["--quick", "--output", str(out)])
    assert path == out and json.loads(out.read_text())["size"] == "quick"
    _, path = common.bench_main("fake", _fake_run, str, [])
    assert path == tmp_path / "results" / "fake.json"
    assert json.loads(path.read_text())["size"] == "full"
    capsys.readouterr()


def test_cli_bench_writes_only_to_output(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(common, "RESULTS_DIR", tmp_path / "results")
    out = tmp_path / "beam.json"
    assert main(["bench", "beam", "--smoke", "--output", str(out)]) == 0
    text = capsys.readouterr().out
    assert "beam_static_hale" in text and "peers: none: " in text
    assert json.loads(out.read_text())["size"] == "smoke"
    assert not (tmp_path / "results").exists()


def test_cli_bench_output_must_be_json(tmp_path, capsys):
    """The results are JSON: another suffix is refused in one line before anything runs."""
    out = tmp_path / "beam.png"
    assert main(["bench", "beam", "--smoke", "--output", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"aeroctrl: error: --output {out}: the results are JSON: give a path ending "
                   "in .json"]
    assert not out.exists()


def _top_level_functions(path: Path) -> dict[str, ast.FunctionDef]:
    tree = ast.parse(path.read_text())
    return {n.name: n for n in tree.body if isinstance(n, ast.FunctionDef)}


def test_every_benchmark_module_with_a_main_is_an_aeroctrl_bench_choice():
    """``aeroctrl bench NAME`` accepts exactly the modules of ``aeroctrl/benchmarks`` whose
    ``main`` takes ``argv`` (a helper such as ``ptera_peer.main()`` takes none), and each has
    the ``run`` and ``format_table`` that the command calls; read from the source, not by
    importing the modules."""
    from aeroctrl.cli import bench, build_parser

    with_main = set()
    for path in sorted((PACKAGE / "benchmarks").glob("*.py")):
        funcs = _top_level_functions(path)
        main_ = funcs.get("main")
        if main_ is not None and [a.arg for a in main_.args.args][:1] == ["argv"]:
            with_main.add(path.stem)
            assert {"run", "format_table"} <= set(funcs), path.stem
    assert {"beam_step", "mpc_c", "rom_band", "scaling"} <= with_main  # the scan finds them
    assert set(bench.BENCHMARKS) == with_main
    parser = build_parser()
    for name in sorted(with_main):
        assert parser.parse_args(["bench", name]).name == name


# --- nothing loads files by path or edits sys.path ---------------------------------------------
_PATH_LOADERS = {"spec_from_file_location", "SourceFileLoader", "run_path", "load_source"}
_MUTATORS = {"insert", "append", "extend", "remove", "pop", "clear"}


def _is_sys_path(node: ast.AST) -> bool:
    return (isinstance(node, ast.Attribute) and node.attr == "path"
            and isinstance(node.value, ast.Name) and node.value.id == "sys")


def path_hacks(source: str) -> list[str]:
    """``line: what`` for each file loaded by path or change of ``sys.path`` in ``source``."""
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Call):
            f = node.func
            name = f.attr if isinstance(f, ast.Attribute) else getattr(f, "id", "")
            if name in _PATH_LOADERS:
                found.append(f"{node.lineno}: {name}")
            if isinstance(f, ast.Attribute) and _is_sys_path(f.value) and f.attr in _MUTATORS:
                found.append(f"{node.lineno}: sys.path.{f.attr}")
        elif isinstance(node, ast.Assign | ast.AugAssign | ast.AnnAssign):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            for t in targets:
                if _is_sys_path(t) or (isinstance(t, ast.Subscript) and _is_sys_path(t.value)):
                    found.append(f"{node.lineno}: assigns sys.path")
        elif isinstance(node, ast.ImportFrom) and node.module == "importlib.util":
            found += [f"{node.lineno}: {a.name}" for a in node.names if a.name in _PATH_LOADERS]
    return sorted(found, key=lambda x: int(x.split(":")[0]))


def test_the_scan_finds_path_loading():
    source = ("import sys, importlib.util, runpy\n"
              "spec = importlib.util.spec_from_file_location('m', 'm.py')\n"
              "sys.path.insert(0, 'x')\n"
              "sys.path += ['y']\n"
              "sys.path[:0] = ['z']\n"
              "runpy.run_path('s.py')\n"
              "from importlib.util import spec_from_file_location\n")
    assert [x.split(": ")[0] for x in path_hacks(source)] == ["2", "3", "4", "5", "6", "7"]
    assert path_hacks("import sys\nprint(sys.path[0])\nimportlib.import_module('a.b')\n") == []


def test_no_module_loads_files_by_path_or_edits_sys_path():
    problems = [f"{p.relative_to(PACKAGE.parent)}:{hit}"
                for p in sorted(PACKAGE.rglob("*.py")) for hit in path_hacks(p.read_text())]
    assert problems == []


def test_uvlm_ten_chord_rerun_keeps_the_other_rows(tmp_path):
    """A ``--part ten_chord --wake free`` rerun replaces only the free-wake rows (ours and the
    peer's) and their lift histories; the prescribed rows and the ``long_wake`` section stay."""
    from aeroctrl.benchmarks import uvlm

    def row(name, wake, peer, median):
        return {"name": name, **common.stats([median * 1e-3], "ms"), "peer": peer,
                "wake": wake}

    old = {**common.result_header("uvlm", "full", {"PteraSoftware": common.RAN}),
           "cases": [row("ours p", "prescribed", False, 1.0), row("ours f", "free", False, 2.0),
                     row("theirs p", "prescribed", True, 10.0),
                     row("theirs f", "free", True, 20.0)],
           "cl_history": {"aeroctrl prescribed": [1.0], "aeroctrl free": [2.0]},
           "long_wake": {"cases": [row("long", "prescribed", False, 5.0)]}}
    path = tmp_path / "uvlm.json"
    common.write_results(old, path)
    new = {**common.result_header("uvlm", "full", {"PteraSoftware": common.RAN}),
           "cases": [row("ours f", "free", False, 3.0), row("theirs f", "free", True, 30.0)],
           "cl_history": {"aeroctrl free": [3.0]}}
    merged = uvlm._merge_ten_chord(str(path), new, ("free",))
    assert [(c["name"], c["median"]) for c in merged["cases"]] == [
        ("ours p", 1.0), ("ours f", 3.0), ("theirs p", 10.0), ("theirs f", 30.0)]
    assert merged["cl_history"] == {"aeroctrl prescribed": [1.0], "aeroctrl free": [3.0]}
    assert merged["long_wake"] == old["long_wake"]
    with pytest.raises(ValueError, match="wakes = \\['frozen'\\]: allowed values are "
                                         "prescribed, free"):
        uvlm.run(smoke=True, part="ten_chord", wakes=("frozen",))


def test_kernel_meter_counts_interactions_and_restores_the_names():
    """The shared meter of the UVLM's kernels (``common.KernelMeter``, used by the ``uvlm`` and
    ``plant`` benchmarks): an exact kernel call through the UVLM module's name counts targets
    x segments and returns the kernel's own result; every wrapped name is the original again
    on exit, a second entry accumulates, and entering it while active is refused (it would
    wrap the wrapped kernels and count them twice)."""
    import aeroctrl.aero.step_kernels as glue
    import aeroctrl.aero.uvlm as uv

    names = ("induced_velocity", "influence_matrix_soa", "induced_velocity_single",
             "vertex_velocity", "vertex_influence", "sla")
    before = [getattr(uv, n) for n in names] + [uv.UVLM._wake_velocity,
                                                uv.UVLM._near_velocity, glue.sla]
    rng = np.random.default_rng(0)
    targets = rng.standard_normal((5, 3))
    p1, p2 = rng.standard_normal((7, 3)), rng.standard_normal((7, 3))
    gamma = rng.standard_normal(7)
    expected = uv.induced_velocity(targets, p1, p2, gamma, 1e-6)
    runs = uv.VertexRuns(np.arange(7), np.arange(1, 8))  # a run of 7 segments on 8 vertices
    vertices = rng.standard_normal((8, 3))
    expected_v = uv.vertex_velocity(targets, runs, vertices, gamma, 1e-6)
    meter = common.KernelMeter()
    for n in (1, 2):
        with meter:
            assert uv.induced_velocity is not before[0]
            out = uv.induced_velocity(targets, p1, p2, gamma, 1e-6)
            out_v = uv.vertex_velocity(targets, runs, vertices, gamma, 1e-6)
            assert uv.sla.lu_factor is not None and uv.sla.norm is before[5].norm
            with pytest.raises(RuntimeError, match="already active"), meter:
                pass
        assert meter.interactions == 70 * n
        np.testing.assert_array_equal(out, expected)
        np.testing.assert_array_equal(out_v, expected_v)
        after = [getattr(uv, n) for n in names] + [uv.UVLM._wake_velocity,
                                                   uv.UVLM._near_velocity, glue.sla]
        assert all(a is b for a, b in zip(after, before, strict=True))
    assert meter.lu_s == 0.0 and meter.single_s == 0.0
