"""Benchmark: balanced reduction of the Goland aerodynamics.

Model: the Goland modal aerodynamics of eq 5.7 (8 inputs ``[q'; q]`` of 4 in-vacuo modes, 4
generalised forces; :func:`aeroctrl.workflows.reduction.modal_aero_motion_model`, as in
``studies/rom_flutter.py``) at M x N x Mw = 10 x 20 x 100, 15 x 30 x 150 and 20 x 40 x 200
(2400, 5400 and 9600 states), 0 deg, and a 40 000-state case with a 48-chord wake
(20 x 40 x 960). Timed: ``aeroctrl.rom.reduce(model, 12)`` -- balanced residualisation to
r = 12 -- from the assembled descriptor model to the ROM and its projection (the model's
assembly is reported separately; ``bench linear`` times it).

* aeroctrl low-rank, wake recurrence (``iteration="wake"``, the default with the UVLM's
  solves: the impulse responses by the trailing-edge recurrences of
  :mod:`aeroctrl.rom.wake_snapshots`, the Hankel SVD's products by FFT), every size. Goal:
  9600 states in at most 15 s wall, 40 000 states within 4 GB peak RSS.
* aeroctrl low-rank, operator path (``iteration="operator"``: the previous algorithm, the
  standard-form operator with the UVLM's descriptor solves and the formed Hankel matrix) at
  2400-9600 states, in the same run: the baseline of the speed-up.
* aeroctrl dense (Schur + Hammarling, Slycot ``sb03od`` ``dico='D'``), the largest sizes it
  can do here in reasonable time: O(n^3), measured 84 s CPU at 2400 states and 884 s at 5400
  on one core (2.9 GB peak); 9600 would take about 1.4 h (memory would still fit).
  ``--no-dense`` leaves it and the peer out.
* peer reference: Slycot ``ab09nd`` (``dico='D'``, balancing-free square-root SPA) on the
  dense standard form, the routine python-control would need for this (its ``balred`` and
  ``hankel_singular_values`` call continuous-time routines and are wrong for discrete time,
  so they are not timed). Slycot returns no projection; its time includes forming
  ``E^-1 F`` densely, as ours does.

Times: wall clock (``perf_counter``) and CPU time of the process (``process_time``). The
machine is shared by several engineers (load averages at start and end are recorded); with one
BLAS thread the CPU time is what the wall time would be on an idle core, so the goal is judged
on both.

Each case runs in a fresh subprocess (its own peak RSS, ``ru_maxrss``), with
``OPENBLAS_NUM_THREADS=1`` by default: on this shared 2-core machine two BLAS threads are up to
10x slower than one when the other core is busy (``--threads N`` to change). Reported per
case: wall time of the reduction (min/median/p99/max over the repeats), peak RSS (and the
peak when the model was built), RSS before the reduction, the model build time, the ROM's
flutter speed coupled to the modal beam (studies/rom_flutter.py's sweep; not for the
40 000-state case), the low-rank step count and HSV error estimate, and for
the sizes where two methods run the agreement of the leading 20 HSVs and of the ROMs' FRFs
(wake recurrence against the operator path, dense and Slycot). Sizes: ``quick`` is both
low-rank paths at 10 x 20 once and dense and Slycot at 6 x 12, ``smoke`` all at 4 x 8.

Run:

    python -m aeroctrl.benchmarks.rom [--quick | --smoke] [--no-peers] [--no-dense]
                                      [--threads N]
    aeroctrl bench rom [--quick | --smoke] [--no-peers] [--json]
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from aeroctrl.io import SOURCE_ROOT

from . import common

CASE = SOURCE_ROOT / "models" / "goland.toml"
ORDER = 12
K = np.linspace(0.0, 2.0, 21)
FLUTTER_SPEEDS = np.arange(120.0, 200.1, 5.0)  # m/s, as studies/rom_flutter.py
SLYCOT = "Slycot ab09nd (dico='D')"
PEERS = {SLYCOT: "slycot"}
"""The peers: ``{name in results["peers"]: the package it imports}``."""
PEER_NOTE = ("Slycot ab09nd (dico='D') as the dense reference; python-control's "
             "balred/hankel_singular_values not timed (continuous-time routines, wrong for "
             "discrete time)")
MODEL = "modal aerodynamics (eq 5.7), 4 in-vacuo modes"


WAKE_CHORDS = 10.0
LARGE = (20, 40, 48.0)
"""The 40 000-state case: M x N and wake chords (960 wake rows: 2 x 800 + 960 x 40 states)."""
LABELS = {("lowrank", "wake"): "aeroctrl low-rank (wake recurrence)",
          ("lowrank", "operator"): "aeroctrl low-rank (operator path, previous)",
          ("dense", "auto"): "aeroctrl dense", ("slycot", "auto"): SLYCOT}


class Case(NamedTuple):
    """One planned case."""

    m: int
    n: int
    algorithm: str
    repeats: int
    threads: int
    iteration: str = "auto"
    wake_chords: float = WAKE_CHORDS

    @property
    def key(self) -> tuple[str, str]:
        return (self.algorithm, self.iteration)

    @property
    def rows(self) -> int:
        return int(round(self.wake_chords * self.m))


def _model(m: int, n: int, wake_chords: float = WAKE_CHORDS) -> tuple[Any, Any, Any, str]:
    """The Goland modal aerodynamics ``[q'; q] -> Q`` at ``m x n`` with a wake of
    ``wake_chords`` chords (eq 5.7, 4 in-vacuo modes), the linear UVLM whose structured
    solves the low-rank method uses and the modal aerodynamics (their basis couples a ROM to
    the beam)."""
    from aeroctrl import load_case
    from aeroctrl.workflows.reduction import modal_aero_motion_model

    case = load_case(CASE, {"aero.chordwise_panels": m, "aero.spanwise_panels": n,
                            "aero.wake_chords": wake_chords, "flight.alpha_deg": 0.0})
    lin, ma, model = modal_aero_motion_model(case, 4)
    return lin.lm, ma, model, MODEL


def _rom_flutter(rom: Any, ma: Any) -> dict[str, Any]:
    """Flutter speed and frequency of the ROM coupled to the modal beam (as
    studies/rom_flutter.py: 120-200 m/s sweep, regula falsi; ``None`` without a crossing)."""
    from aeroctrl.analysis.flutter import modal_flutter

    fr = modal_flutter(rom, FLUTTER_SPEEDS, basis=ma.basis, refine=True)
    return {"rom_flutter_speed_m_s": fr.flutter_speed,
            "rom_flutter_frequency_hz": fr.flutter_frequency_hz}


def _worker(m: int, n: int, algorithm: str, repeats: int, iteration: str = "auto",
            wake_chords: float = WAKE_CHORDS) -> dict[str, Any]:
    """One case in this process: build the model, then time the reductions."""
    import resource
    import warnings

    from aeroctrl.rom import reduce, slycot_reduce

    t0 = time.perf_counter()
    lm, ma, model, kind = _model(m, n, wake_chords)
    build = time.perf_counter() - t0
    before = common.rss_mb()
    build_peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    times, cpu, out = [], [], {}
    for _ in range(repeats):
        c0 = time.process_time()
        t0 = time.perf_counter()
        if algorithm == "slycot":
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                rom, hsv = slycot_reduce(model, ORDER)
            info = {}
        else:
            rom, proj, hsv = reduce(model, ORDER, algorithm=algorithm, solves=lm,
                                    iteration=iteration)
            info = proj.info
        times.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    h = rom.frequency_response(K)
    out.update(model=kind, times_s=times, cpu_times_s=cpu, build_s=build,
               rss_before_reduction_mb=before, peak_rss_after_build_mb=build_peak,
               peak_rss_mb=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
               states=model.n_states, inputs=model.n_inputs, outputs=model.n_outputs,
               order=rom.n_states, hsv=[float(s) for s in hsv[:20]],
               frf=[[z.real, z.imag] for z in h.ravel()])
    for key in ("steps", "hsv_error_estimate_relative", "snapshot_time_s", "svd_time_s",
                "iteration"):
        if key in info:
            out[key] = info[key]
    if wake_chords == WAKE_CHORDS:
        out.update(_rom_flutter(rom, ma))
    return out


def _run_worker(c: Case) -> dict[str, Any]:
    return common.run_worker("aeroctrl.benchmarks.rom",
                             {"m": c.m, "n": c.n, "algorithm": c.algorithm,
                              "repeats": c.repeats, "iteration": c.iteration,
                              "wake_chords": c.wake_chords},
                             {"OPENBLAS_NUM_THREADS": str(c.threads),
                              "OMP_NUM_THREADS": str(c.threads)})


def _plan(size: str, peers: bool, threads: int, dense: bool = True) -> list[Case]:
    """The cases, in the order they run."""
    def lowrank(m: int, n: int, repeats_wake: int, repeats_operator: int) -> list[Case]:
        return [Case(m, n, "lowrank", repeats_wake, threads, "wake"),
                Case(m, n, "lowrank", repeats_operator, threads, "operator")]

    def reference(m: int, n: int) -> list[Case]:
        out = [Case(m, n, "dense", 1, threads)] if dense else []
        return out + ([Case(m, n, "slycot", 1, threads)] if peers and dense else [])

    if size == "smoke":
        return lowrank(4, 8, 1, 1) + reference(4, 8)
    if size == "quick":
        return lowrank(10, 20, 1, 1) + reference(6, 12)
    plan = (lowrank(10, 20, 5, 3) + lowrank(15, 30, 3, 3) + lowrank(20, 40, 3, 3)
            + [Case(LARGE[0], LARGE[1], "lowrank", 1, threads, "wake", LARGE[2])]
            + reference(10, 20))
    return plan + ([Case(15, 30, "dense", 1, threads)] if dense else [])  # the longest last


def run(quick: bool = False, peers: bool = True, progress: bool = False,
        smoke: bool = False, threads: int = 1, checkpoint: Path | None = None,
        dense: bool = True) -> dict[str, Any]:
    """Run the benchmark (each case in a fresh subprocess).

    Parameters
    ----------
    quick
        Both low-rank paths at 10 x 20 once, dense and Slycot at 6 x 12.
    peers
        Run Slycot's ``ab09nd`` on the same model.
    progress
        Show a progress bar.
    smoke
        All cases at 4 x 8 (the tests' size; overrides ``quick``).
    threads
        BLAS threads of the workers.
    checkpoint
        Also write the result so far here after every case, so that an interrupted long run
        keeps the cases it finished.
    dense
        Run the dense method and the peer (``False``: the low-rank paths only).

    Returns
    -------
    dict
        The JSON-ready result of DESIGN.md's ``bench`` contract (:mod:`.common`), times in s,
        memory in MB, plus ``agreement`` of the methods where two ran on one size and
        ``speedup`` of the wake recurrence over the operator path.
    """
    size = common.size_name(quick, smoke)
    plan = _plan(size, peers, threads, dense)
    load_start = common.load_average()
    it: Any = plan
    if progress:
        from .._progress import bar

        it = bar(plan, True, desc="bench rom", unit="case")
    cases, raw = [], {}
    status = common.peer_table(PEERS, peers and dense)
    for c in it:
        try:
            r = _run_worker(c)
        except RuntimeError as exc:
            if c.algorithm != "slycot":
                raise
            common.record_peer(status, SLYCOT, common.failed(exc))
            continue
        if c.algorithm == "slycot":
            common.record_peer(status, SLYCOT, common.RAN)
        raw[(c.m, c.n, c.rows, c.key)] = r
        cases.append({"name": f"{LABELS[c.key]} residualisation to r = {ORDER}, Goland "
                              f"{c.m}x{c.n}x{c.rows}",
                      **common.stats(r["times_s"], "s"), "peer": c.algorithm == "slycot",
                      "algorithm": c.algorithm, "chordwise": c.m, "spanwise": c.n,
                      "wake_rows": c.rows, "repeats": c.repeats, "blas_threads": c.threads,
                      "cpu_s": common.stats(r["cpu_times_s"], "s"),
                      **{k: v for k, v in r.items() if k not in ("times_s", "frf", "hsv",
                                                                 "cpu_times_s")},
                      "times_s": r["times_s"], "cpu_times_s": r["cpu_times_s"]})
        if checkpoint is not None:
            common.write_results(_result(size, cases, raw, status, threads, load_start),
                                 checkpoint)
    return _result(size, cases, raw, status, threads, load_start)


def _result(size: str, cases: list[dict[str, Any]],
            raw: dict[tuple[int, int, int, tuple[str, str]], dict[str, Any]],
            peers: dict[str, str], threads: int, load_start: list[float] | None
            ) -> dict[str, Any]:
    # agreement where another method ran on the size of a wake-recurrence case
    agreement, speedup = [], []
    new = ("lowrank", "wake")
    for (m, n, rows, key), b in raw.items():
        a = raw.get((m, n, rows, new))
        if key == new or a is None:
            continue
        ha, hb = np.asarray(a["hsv"]), np.asarray(b["hsv"])
        fa = np.asarray(a["frf"]) @ np.array([1.0, 1j])
        fb = np.asarray(b["frf"]) @ np.array([1.0, 1j])
        against = "lowrank operator" if key == ("lowrank", "operator") else key[0]
        agreement.append({"size": f"{m}x{n}x{rows}", "against": against,
                          "leading_12_hsv_max_relative_difference":
                              float((np.abs(ha[:12] - hb[:12]) / hb[:12]).max()),
                          "leading_20_hsv_max_relative_difference":
                              float((np.abs(ha - hb) / hb).max()),
                          "rom_frf_max_difference_relative":
                              float(np.abs(fa - fb).max() / np.abs(fb).max()),
                          "rom_flutter_speeds_m_s": [a.get("rom_flutter_speed_m_s"),
                                                     b.get("rom_flutter_speed_m_s")]})
        if against == "lowrank operator":
            speedup.append({"size": f"{m}x{n}x{rows}", "states": a["states"],
                            "wall_median_ratio": float(np.median(b["times_s"])
                                                       / np.median(a["times_s"])),
                            "cpu_median_ratio": float(np.median(b["cpu_times_s"])
                                                      / np.median(a["cpu_times_s"])),
                            "steps": [a.get("steps"), b.get("steps")]})
    header = common.result_header("rom", size, peers, packages=PEERS.values(),
                                  blas_threads=threads, load_average_start=load_start,
                                  load_average_end=common.load_average())
    return {**header, "case_file": "models/goland.toml",
            "model": f"Goland {cases[0]['model'] if cases else MODEL}: 8 inputs [q'; q], 4 "
                     "generalised forces, alpha = 0, wake 10 chords (the 40 000-state case 48)",
            "cases": cases, "agreement": agreement, "speedup": speedup,
            "goal": {"states": 9600, "order": ORDER, "reduce_s": 15.0, "peak_memory_gb": 4.0,
                     "large_states": 40000},
            "peer_note": PEER_NOTE}


def _speeds(pair: list[float | None]) -> str:
    return " vs ".join("none" if v is None else f"{v:.4f}" for v in pair)


def format_table(result: dict[str, Any]) -> str:
    """The text of a result: the cases (states, CPU time, peak RSS), the agreement of the
    methods, the speed-up and the goal.

    Parameters
    ----------
    result
        The result of :func:`run`.

    Returns
    -------
    str
        The lines.
    """
    rows = [common.format_cases(result["cases"], ("states", "peak_rss_mb", "blas_threads"))]
    rows += [f"{c['name']}: CPU median {c['cpu_s']['median']:.2f} s" for c in result["cases"]]
    for a in result["agreement"]:
        rows.append(f"{a['size']}: wake recurrence vs {a['against']}: leading 12 HSVs "
                    f"{a['leading_12_hsv_max_relative_difference']:.1e} relative, 20 "
                    f"{a['leading_20_hsv_max_relative_difference']:.1e}, ROM FRFs "
                    f"{a['rom_frf_max_difference_relative']:.1e}, ROM flutter speeds "
                    f"{_speeds(a['rom_flutter_speeds_m_s'])} m/s")
    for sp in result.get("speedup", []):
        rows.append(f"{sp['size']} ({sp['states']} states): operator path / wake recurrence "
                    f"{sp['wall_median_ratio']:.1f}x wall, {sp['cpu_median_ratio']:.1f}x CPU "
                    f"(medians; steps: wake {sp['steps'][0]}, operator {sp['steps'][1]})")
    new = [c for c in result["cases"] if c.get("iteration") == "wake"]
    for c in new:
        if c["states"] == 9600:
            rows.append(f"goal 9600 states -> r = 12 in <= 15 s: median {c['median']:.1f} s "
                        f"wall (max {c['max']:.1f}), {c['cpu_s']['median']:.1f} s CPU")
        if c["states"] >= 40000:
            rows.append(f"goal {c['states']} states within 4 GB: "
                        f"{c['peak_rss_mb'] / 1024:.2f} GB peak RSS (model included), "
                        f"{c['median']:.1f} s wall")
    rows.append(common.format_peers(result))
    rows.append(result["peer_note"])
    return "\n".join(rows)


def main(argv: Sequence[str] | None = None) -> None:
    """``python -m aeroctrl.benchmarks.rom [--quick | --smoke] [--no-peers] [--no-dense]
    [--threads N] [--output PATH]`` (and ``--worker PARAMS``, one case in this process,
    for :func:`run`).

    Parameters
    ----------
    argv
        Arguments (default ``sys.argv[1:]``).
    """
    if common.worker_main(_worker, argv):
        return
    common.bench_main(
        "rom", run, format_table, argv,
        add_arguments=_arguments,
        run_options=lambda args, path: {"threads": args.threads, "checkpoint": path,
                                        "dense": not args.no_dense})


def _arguments(parser: Any) -> None:
    parser.add_argument("--threads", type=int, default=1, help="BLAS threads of the workers")
    parser.add_argument("--no-dense", action="store_true",
                        help="low-rank paths only (no dense method, no peer)")


if __name__ == "__main__":
    main()
