"""Benchmark: the nonlinear aeroelastic plant (UVLM-beam time stepping, strongly coupled by
default), and the strongly coupled step against the staggered one.

Cases:

* Goland GLA gust run, strong vs staggered coupling in the same run (the required
  benchmark), and the strong coupling's exact path -- the original algorithm:
  ``PlantSettings.fsi_near_wake_rows = None`` (every wake row on every FSI sub-iteration, in
  double precision), ``fsi_predictor = "previous"`` (each step's first loads those of the
  step before) and ``fsi_beam_tangent = "own"`` (each beam solve its own Newton matrix) -- as
  the reference of its fast default (near/far wake split at 2 rows, far wake in single
  precision and beyond 8 rows interpolated on the lattice, its node count adaptive from one
  spanwise level below the a-priori one, extrapolated loads, shared beam
  matrix; ``exact_vs_fast``: ratios of the median and total step
  times, largest output difference relative to peak): models/goland_gla.toml as it is -- M =
  8, N = 20, 10-chord prescribed wake (80 rows), dt = 1.633 ms, its 20 m '1 - cos' design
  gust of 17.07 m/s, 0.9 s = 551 steps, 10 three-noded elements, 0.5 % Newmark damping, 1
  Numba/BLAS thread.  The plants step alternately (each sample: one strong step, one exact
  step, one staggered step), so that the machine's load
  falls on both alike; reported per coupling: FSI interface evaluations per step (mean, max;
  1 for the staggered scheme), wall time per step (min/median/p99/max, ms), the time split
  (beam, interface maps, UVLM and inside it the Biot-Savart kernels, the AIC LU and the rest,
  and the Python of the step and its FSI loop), and the ratios strong / staggered of the
  median and of the total step time.  Goal: the converged plant within 3x of the staggered
  step.  JIT compilation (or cache loading) is excluded from the step times and reported
  separately (``jit_warmup_s`` for the kernels, ``warm_s`` for each plant's first step);
* Goland wing gust run (models/goland.toml with 10 elements): the same discretisation, the
  default (strong) coupling; the goal is the whole run under 30 s on this 2-core machine (timed
  with 1 and, over its first 100 steps, 2 Numba/BLAS threads);
* extended Goland wing (table 6.4): the same discretisation at V = 28 m/s, dt = 8.164 ms, 5 s
  = 612 steps (large deflections: the beam's Newton needs more iterations), default coupling.

Reported for the single-plant cases: wall time per step (min/median/p99/max, ms, after JIT
warm-up), the total run time, and where the time goes: beam step (Newmark-Newton, band LAPACK),
interface maps (Numba) and UVLM step, and inside the UVLM the Biot-Savart kernels
(wake-induced velocities, AIC) and the AIC factorisation.

Peer: SHARPy (thesis's code) would be the natural one; its PyPI wheel (ic-sharpy 2.4) pins
numpy < 2 and scipy < 1.14, incompatible with this environment, so no peer runs here.

Sizes: full (551 / 551 / 612 steps), quick (60 steps), smoke (the GLA comparison only, at
M = 4, N = 8 with a 5-chord wake, 10 steps; the tests' size).

Run:  python -m aeroctrl.benchmarks.plant [--quick | --smoke]   (the full run writes
      studies/benchmarks/results/plant.json), or aeroctrl bench plant [--quick | --smoke] [--json]
"""

from __future__ import annotations

import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from aeroctrl.io import SOURCE_ROOT

from . import common

RESULTS = common.results_path("plant")
GOLAND = SOURCE_ROOT / "models" / "goland.toml"
GOLAND_GLA = SOURCE_ROOT / "models" / "goland_gla.toml"
GLA_STEPS = 551
"""0.9 s of the GLA gust run (thesis figs 6.6-6.12) at dt = 1.633 ms."""
OUTPUTS = ("root_bending_strain", "root_torsion_strain", "tip_displacement_z")
PEERS: dict[str, str] = {}
NO_PEER = ("SHARPy's PyPI wheel (ic-sharpy 2.4) pins numpy < 2 and scipy < 1.14, incompatible "
           "with this environment")
SMOKE = {"aero.chordwise_panels": 4, "aero.spanwise_panels": 8, "aero.wake_chords": 5.0}
"""Case overrides of the smoke size."""
CASES = {
    "goland": {"overrides": {"beam.elements": 10}, "steps": 551},
    "extended_goland": {"overrides": {"beam.elements": 10, "surfaces.0.span": 30.48,
                                      "beam.centre_of_mass": 0.23, "flight.velocity": 28.0},
                        "steps": 612},
}


def _plant(name: str, threads: int):
    from aeroctrl import load_case
    from aeroctrl.aero.gusts import one_minus_cos
    from aeroctrl.coupling import NonlinearPlant, PlantSettings
    from aeroctrl.coupling.model import build_aeroelastic

    case = load_case(GOLAND, CASES[name]["overrides"])
    lattice = build_aeroelastic(case).lattice
    settings = PlantSettings(newmark_damping=0.005, threads=threads,
                             outputs=("root_bending_strain", "root_torsion_strain",
                                      "tip_displacement_z"))
    # (the default coupling: strong)
    t0 = time.perf_counter()
    plant = NonlinearPlant.from_case(case, settings,
                                     gust=one_minus_cos(17.07, 20.0, lattice=lattice))
    return case, plant, time.perf_counter() - t0


def run_case(name: str, threads: int, quick: bool, progress: bool,
             max_steps: int | None = None) -> dict[str, Any]:
    """One single-plant gust run (module docstring).

    Parameters
    ----------
    name
        ``"goland"`` or ``"extended_goland"`` (:data:`CASES`).
    threads
        Numba and BLAS threads of the plant's step.
    quick
        60 steps.
    progress
        Progress bar.
    max_steps
        At most this many steps.
    """
    case, plant, setup = _plant(name, threads)
    steps = 60 if quick else CASES[name]["steps"]
    if max_steps is not None:
        steps = min(steps, max_steps)
    warm = plant.warm_up()
    times, peaks = [], np.zeros(3)
    it = range(steps)
    if progress:
        from .._progress import bar

        it = bar(it, True, desc=f"plant {name}", unit="step")
    with common.KernelMeter() as meter:
        t_run = time.perf_counter()
        for _ in it:
            t0 = time.perf_counter()
            y = plant.step()
            times.append(time.perf_counter() - t0)
            peaks = np.maximum(peaks, np.abs(y))
        total = time.perf_counter() - t_run
    tm = plant.timing
    a = case.aero
    return {
        "step_times_s": times, "total_s": total, "setup_s": setup, "warm_s": warm,
        "steps": steps, "panels": case.panels, "wake_rings": case.wake_rings,
        "wake_rows": a.wake_panels, "beam_dofs": plant.system.model.n_dof,
        "dt": a.time_step, "velocity": case.flight.velocity,
        "breakdown_s": {"beam_step": tm["structure"], "interface": tm["interface"],
                        "uvlm_step": tm["aerodynamics"],
                        "uvlm_biot_savart_kernels": meter.kernel_s,
                        "uvlm_lu": meter.lu_s,
                        "uvlm_other_numpy": tm["aerodynamics"] - meter.kernel_s - meter.lu_s},
        "interactions_per_step": meter.interactions / steps,
        "peak_outputs": peaks.tolist(),
        "coupling": plant.settings.coupling,
        "fsi_iterations": _iterations(plant),
    }


def _iterations(plant: Any) -> dict[str, float]:
    it = np.array([r.iterations for r in plant.fsi_history], dtype=float)
    return {"mean": float(it.mean()), "max": int(it.max())}


def run_coupling(quick: bool, progress: bool, smoke: bool = False
                 ) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """The Goland GLA gust run, strongly coupled and staggered, stepped alternately (module
    docstring).

    Parameters
    ----------
    quick
        60 steps.
    progress
        Progress bar.
    smoke
        :data:`SMOKE` discretisation, 10 steps.

    Returns
    -------
    cases, comparison
        The two cases and the strong / staggered comparison.
    """
    from aeroctrl import load_case
    from aeroctrl.coupling import NonlinearPlant, PlantSettings

    case = load_case(GOLAND_GLA, SMOKE if smoke else {})
    steps = 10 if smoke else 60 if quick else GLA_STEPS
    plants, setup, warm = {}, {}, {}
    # "strong": the default (fast) path; "strong_exact": the original algorithm -- every wake
    # row on every FSI sub-iteration in double precision (PlantSettings.fsi_near_wake_rows =
    # None), the loads of step n as the first interface loads (fsi_predictor = "previous"),
    # each beam solve with its own Newton matrix (fsi_beam_tangent = "own") --, the reference
    # of the fast path
    variants = {"strong": ("strong", {}),
                "strong_exact": ("strong", {"fsi_near_wake_rows": None,
                                            "fsi_predictor": "previous",
                                            "fsi_beam_tangent": "own"}),
                "staggered": ("staggered", {"fsi_near_wake_rows": None})}
    for key, (coupling, extra) in variants.items():
        t0 = time.perf_counter()
        plants[key] = NonlinearPlant.from_case(case, PlantSettings(
            newmark_damping=0.005, threads=1, outputs=OUTPUTS, coupling=coupling, **extra))
        setup[key] = time.perf_counter() - t0
        warm[key] = plants[key].warm_up()
    times: dict[str, list[float]] = {c: [] for c in plants}
    peaks = {c: np.zeros(len(OUTPUTS)) for c in plants}
    ys: dict[str, list[np.ndarray]] = {c: [] for c in plants}
    meters = {c: common.KernelMeter() for c in plants}
    it = range(steps)
    if progress:
        from .._progress import bar

        it = bar(it, True, desc="plant strong vs staggered", unit="step")
    for _ in it:
        for key, plant in plants.items():
            with meters[key]:
                t0 = time.perf_counter()
                y = plant.step()
                times[key].append(time.perf_counter() - t0)
            ys[key].append(y)
            peaks[key] = np.maximum(peaks[key], np.abs(y))
    cases = []
    for key, plant in plants.items():
        coupling = variants[key][0]
        tm = plant.timing
        total = float(np.sum(times[key]))
        res = np.array([r.residual for r in plant.fsi_history])
        m = meters[key]
        label = {"strong": "strong coupling", "strong_exact": "strong coupling, exact path "
                 "(every wake row on every sub-iteration)",
                 "staggered": "staggered coupling"}[key]
        cases.append({
            "name": f"aeroctrl plant step, goland gla gust, {label} (1 thread)",
            **common.stats(times[key], "ms"), "peer": False, "wing": "goland_gla",
            "threads": 1, "coupling": coupling, "variant": key,
            "fsi_near_wake_rows": plant.settings.fsi_near_wake_rows,
            # the settings in effect: the far wake's precision only with a near/far split, the
            # predictor only where the step iterates
            "fsi_far_wake_precision": (plant.settings.fsi_far_wake_precision
                                       if coupling == "strong"
                                       and plant.settings.fsi_near_wake_rows is not None
                                       else None),
            "fsi_far_wake_interpolation": (plant.settings.fsi_far_wake_interpolation
                                           if coupling == "strong"
                                           and plant.settings.fsi_near_wake_rows is not None
                                           else None),
            "fsi_far_wake_interpolation_rows": (
                plant.settings.fsi_far_wake_interpolation_rows
                if coupling == "strong" and plant.settings.fsi_near_wake_rows is not None
                and plant.settings.fsi_far_wake_interpolation is not None else None),
            "fsi_far_wake_coarsening": (
                plant.settings.fsi_far_wake_coarsening
                if coupling == "strong" and plant.settings.fsi_near_wake_rows is not None
                and plant.settings.fsi_far_wake_interpolation is not None else None),
            "fsi_predictor": plant.settings.fsi_predictor if coupling == "strong" else None,
            "fsi_beam_tangent": (plant.settings.fsi_beam_tangent if coupling == "strong"
                                 else None),
            "steps": steps,
            "total_s": total, "setup_s": setup[key], "warm_s": warm[key],
            "panels": case.panels, "wake_rings": case.wake_rings,
            "wake_rows": case.aero.wake_panels, "beam_dofs": plant.system.model.n_dof,
            "dt": case.aero.time_step, "velocity": case.flight.velocity,
            "fsi_iterations": _iterations(plant),
            "fsi_tolerance": plant.settings.fsi_tolerance if coupling == "strong" else None,
            "fsi_residual_max": float(res.max()),
            "peak_outputs": dict(zip(OUTPUTS, peaks[key].tolist(), strict=True)),
            "breakdown_s": {"beam_step": tm["structure"], "interface": tm["interface"],
                            "uvlm_step": tm["aerodynamics"],
                            "uvlm_biot_savart_kernels": m.kernel_s,
                            "uvlm_biot_savart_single": m.single_s, "uvlm_lu": m.lu_s,
                            "uvlm_other_numpy": tm["aerodynamics"] - m.kernel_s - m.lu_s,
                            "python_and_fsi": total - tm["structure"] - tm["interface"]
                            - tm["aerodynamics"]},
            "interactions_per_step": m.interactions / steps,
            "interface_evaluations": tm["evaluations"],
            "far_wake_interpolation": plant.far_plans.counts().as_dict()})
    s, x, g = cases
    y_fast, y_exact = np.array(ys["strong"]), np.array(ys["strong_exact"])
    peak_exact = np.abs(y_exact).max(axis=0)
    fast_vs_exact = {
        "ratio_median_step": x["median"] / s["median"],
        "ratio_total": x["total_s"] / s["total_s"],
        "max_output_difference_of_peak": dict(zip(OUTPUTS, (
            np.abs(y_fast - y_exact).max(axis=0) / np.where(peak_exact > 0, peak_exact, 1.0)
        ).tolist(), strict=True)),
        "goal": ("none here: the exact path is this checkout's original strongly coupled "
                 "algorithm; the 4x speed goal is against the round-one plant in the same run "
                 "(studies/benchmarks/plant_round_one.py)"),
    }
    comparison = {
        "ratio_median_step": s["median"] / g["median"],
        "ratio_total": s["total_s"] / g["total_s"],
        "ratio_min_step": s["min"] / g["min"],
        "evaluations_per_step": s["fsi_iterations"]["mean"],
        "goal": "strongly coupled step within 3x of the staggered step",
        "goal_met": bool(s["total_s"] / g["total_s"] <= 3.0),
        "staggered_peak_change": {k: g["peak_outputs"][k] / s["peak_outputs"][k] - 1.0
                                  for k in OUTPUTS},
        "exact_vs_fast": fast_vs_exact,
    }
    return cases, comparison


def run(quick: bool = False, peers: bool = True, progress: bool = False,
        smoke: bool = False) -> dict[str, Any]:
    """Run the benchmark.

    Parameters
    ----------
    quick
        60 steps per case.
    peers
        Accepted for the interface of ``aeroctrl bench``; there is no peer.
    progress
        Progress bars.
    smoke
        Only the strong vs staggered comparison at :data:`SMOKE`, 10 steps.

    Returns
    -------
    dict
        The JSON-ready result of DESIGN.md's ``bench`` contract (:mod:`.common`), times in ms.
    """
    import numba

    from aeroctrl.aero.kernels import warm_up as warm_uvlm
    from aeroctrl.coupling.kernels import warm_up as warm_coupling

    t0 = time.perf_counter()
    warm_uvlm()
    warm_coupling()
    jit = time.perf_counter() - t0
    size = common.size_name(quick, smoke)
    cases, comparison = run_coupling(quick, progress, smoke)
    for c in cases:
        print(f"  {c['name']}: {c['total_s']:.2f} s for {c['steps']} steps (median "
              f"{c['median']:.2f} ms/step, {c['fsi_iterations']['mean']:.2f} evaluations/step)",
              file=sys.stderr, flush=True)
    runs = [] if smoke else [("goland", 1), ("goland", 2), ("extended_goland", 1)]
    if numba.config.NUMBA_NUM_THREADS < 2:
        runs = [r for r in runs if r[1] == 1]
    for name, threads in runs:
        # two threads only for 100 steps: on a loaded machine they are slow (see the JSON)
        r = run_case(name, threads, quick, progress, None if threads == 1 else 100)
        b = r.pop("breakdown_s")
        fractions = {k: v / r["total_s"] for k, v in b.items()}
        cases.append({"name": f"aeroctrl plant step, {name.replace('_', ' ')} gust "
                              f"({threads} thread{'s' if threads > 1 else ''})",
                      **common.stats(r.pop("step_times_s"), "ms"), "peer": False,
                      "wing": name, "threads": threads, **r, "breakdown_s": b,
                      "breakdown_fraction": fractions})
        c = cases[-1]
        print(f"  {c['name']}: {c['total_s']:.2f} s for {c['steps']} steps "
              f"(median {c['median']:.2f} ms/step)", file=sys.stderr, flush=True)
    return {**common.result_header("plant", size, PEERS, NO_PEER), "cases": cases,
            "coupling_comparison": comparison, "jit_warmup_s": jit,
            "goal": "Goland gust run (551 steps) under 30 s; strongly coupled step within 3x "
                    "of the staggered step (Goland GLA gust run)"}


def write_json(result: dict[str, Any], path: Path = RESULTS) -> None:
    """Write the results atomically (temporary file, then rename).

    Parameters
    ----------
    result
        The result of :func:`run`.
    path
        The JSON file (default the committed ``studies/benchmarks/results/plant.json``).
    """
    common.write_results(result, path)


def format_table(result: dict[str, Any]) -> str:
    """The text of a result: the cases, the time split and the strong / staggered ratios.

    Parameters
    ----------
    result
        The result of :func:`run`.
    """
    rows = [f"{'case':68s} {'min':>8s} {'median':>8s} {'p99':>8s} {'max':>8s}  unit  total"]
    for c in result["cases"]:
        rows.append(f"{c['name']:68s} {c['min']:8.2f} {c['median']:8.2f} {c['p99']:8.2f} "
                    f"{c['max']:8.2f}  {c['unit']:4s}  {c['total_s']:.2f} s / {c['steps']} "
                    f"steps, {c['fsi_iterations']['mean']:.2f} (max "
                    f"{c['fsi_iterations']['max']}) evaluations/step")
    for c in result["cases"]:
        if "breakdown_fraction" not in c:
            continue
        f = c["breakdown_fraction"]
        rows.append(f"{c['name']}: beam {100 * f['beam_step']:.0f} %, interface "
                    f"{100 * f['interface']:.0f} %, UVLM {100 * f['uvlm_step']:.0f} % (Biot-Savart "
                    f"{100 * f['uvlm_biot_savart_kernels']:.0f} %, LU {100 * f['uvlm_lu']:.0f} %, "
                    f"other {100 * f['uvlm_other_numpy']:.0f} %); "
                    f"{c['interactions_per_step'] / 1e6:.2f} M Biot-Savart interactions/step")
    cmp_ = result["coupling_comparison"]
    rows.append(f"strong / staggered (Goland GLA): median step {cmp_['ratio_median_step']:.2f}x, "
                f"total {cmp_['ratio_total']:.2f}x, {cmp_['evaluations_per_step']:.2f} "
                f"evaluations/step (goal <= 3x: {'met' if cmp_['goal_met'] else 'NOT met'})")
    fx = cmp_.get("exact_vs_fast")
    if fx:
        worst = max(fx["max_output_difference_of_peak"].values())
        rows.append(f"exact path / fast path (Goland GLA, strong): median step "
                    f"{fx['ratio_median_step']:.2f}x, total {fx['ratio_total']:.2f}x; largest "
                    f"output difference {worst:.2e} of peak")
    rows.append(f"JIT warm-up (compile or cache load): {result['jit_warmup_s']:.2f} s")
    rows.append(common.format_peers(result))
    return "\n".join(rows)


def main(argv: Sequence[str] | None = None) -> None:
    """``python -m aeroctrl.benchmarks.plant [--quick | --smoke] [--output PATH]``.

    Parameters
    ----------
    argv
        Arguments (default ``sys.argv[1:]``).
    """
    common.bench_main("plant", run, format_table, argv)


if __name__ == "__main__":
    main()
