"""The nonlinear plant against the round-one plant in the same run: the speed-up target's baseline.

The speed target of the nonlinear plant is a per-step time "at least 4x lower than the round-one
plant's 16.6 ms" (studies/benchmarks/results/plant.json of commit 98b81e6, measured on a loaded
machine).  A number from another day's run is not a baseline: this script times the round-one
plant itself (a source tree of that commit, its own Numba cache) in a child process, stepping in
lock-step with this checkout's plants, so that every sample of each sees the same machine load:

* ``round one``: the round-one plant (loosely coupled: one UVLM and one beam solve per step, the
  staggered scheme; every wake row in double precision), Goland wing, models/goland.toml with
  10 three-noded elements, M = 8, N = 20, 10-chord prescribed wake (80 rows), dt = 1.633 ms, the
  20 m '1 - cos' gust of 17.07 m/s, 0.5 % Newmark damping, 1 Numba / BLAS thread, 551 steps;
* ``this checkout, goland gust``: the same case with this checkout's default plant (strongly
  coupled to the FSI tolerance 1e-6: ~2 evaluations per step; the fast path);
* ``this checkout, goland gla``: the target's case, models/goland_gla.toml (the same wing and
  lattice without gravity, with the GLA outputs), default plant;
* ``this checkout, staggered``: the goland gust case with ``coupling = "staggered"`` and the exact
  wake (``fsi_near_wake_rows = None``): the round-one algorithm in this checkout's code.

Each sample: one step of each, the order rotated every step; the child times its own step
(``perf_counter`` around ``plant.step()``), the parent its own, so the pipe is outside every
timed region.  Reported: min / median / p99 / max per plant (ms), the totals, the ratios of the
round-one plant's median and total to each of this checkout's, and the peak outputs (the
staggered scheme's lag moves them: the two couplings are different discretisations, see
docs/plant-speed.md).  Writes ``results/plant_round_one.json`` (``--output`` elsewhere).  Run::

    git -C /path/to/aeroctrl archive 98b81e6 | tar -x -C /tmp/round_one
    python studies/benchmarks/plant_round_one.py --round-one /tmp/round_one [--steps 551]

The round-one tree compiles its kernels on its first run (~25 s, cached in its own
``__pycache__`` afterwards).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "results" / "plant_round_one.json"
ROUND_ONE = "98b81e6"
"""The last commit of round one (the plant's 16.6 ms)."""
STEPS = 551

# The child runs the round-one tree's own benchmark helper (studies/benchmarks/bench_plant.py
# of that commit: ``_plant(name, threads)`` builds its Goland gust plant).  It answers each line
# "step" with the step's wall time (s) and outputs as JSON, "quit" ends it.
CHILD = r"""
import json, sys, time
sys.path.insert(0, {bench!r})
import bench_plant as B
from aeroctrl.aero.kernels import warm_up as warm_uvlm
from aeroctrl.coupling.kernels import warm_up as warm_coupling
t0 = time.perf_counter(); warm_uvlm(); warm_coupling(); jit = time.perf_counter() - t0
case, plant, setup = B._plant("goland", 1)
warm = plant.warm_up()
print(json.dumps({{"jit_s": jit, "setup_s": setup, "warm_s": warm,
                  "panels": case.panels, "wake_rings": case.wake_rings}}), flush=True)
for line in sys.stdin:
    if line.strip() != "step":
        break
    t0 = time.perf_counter()
    y = plant.step()
    dt = time.perf_counter() - t0
    print(json.dumps({{"t": dt, "y": [float(v) for v in y]}}), flush=True)
"""


def _current_plants() -> dict:
    """This checkout's plants (names as in the module docstring)."""
    from aeroctrl import load_case
    from aeroctrl.aero.gusts import one_minus_cos
    from aeroctrl.benchmarks.plant import CASES, GOLAND, GOLAND_GLA, OUTPUTS
    from aeroctrl.coupling import NonlinearPlant, PlantSettings
    from aeroctrl.coupling.model import build_aeroelastic

    case = load_case(GOLAND, CASES["goland"]["overrides"])
    # the round-one benchmark's gust (goland.toml has no [gust]; goland_gla.toml's is the same)
    gust = one_minus_cos(17.07, 20.0, lattice=build_aeroelastic(case).lattice)
    base = {"newmark_damping": 0.005, "threads": 1, "outputs": OUTPUTS}
    return {
        "goland gust": NonlinearPlant.from_case(case, PlantSettings(**base), gust=gust),
        "goland gla": NonlinearPlant.from_case(load_case(GOLAND_GLA, {}), PlantSettings(**base)),
        "staggered": NonlinearPlant.from_case(case, PlantSettings(
            **base, coupling="staggered", fsi_near_wake_rows=None), gust=gust),
    }


def measure(tree: Path, steps: int) -> dict:
    """Step the round-one plant (child process on ``tree``) and this checkout's in lock-step.

    Parameters
    ----------
    tree
        Source tree of the round-one commit.
    steps
        Steps of each plant.

    Returns
    -------
    dict
        The JSON-ready result (module docstring).
    """
    bench = tree / "studies" / "benchmarks"
    if not (bench / "bench_plant.py").is_file():
        raise SystemExit(f"plant_round_one: --round-one {tree}: no studies/benchmarks/"
                         f"bench_plant.py there; allowed: a tree of commit {ROUND_ONE} "
                         f"(git archive {ROUND_ONE} | tar -x -C DIR)")
    env = dict(os.environ, PYTHONPATH=str(tree), NUMBA_NUM_THREADS="2", OMP_NUM_THREADS="1",
               OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1")
    env.pop("NUMBA_CACHE_DIR", None)  # the round-one tree's own __pycache__
    child = subprocess.Popen([sys.executable, "-c", CHILD.format(bench=str(bench))],
                             cwd=tree, env=env, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                             text=True, bufsize=1)
    try:
        head = json.loads(child.stdout.readline())
        plants = _current_plants()
        warm = {k: p.warm_up() for k, p in plants.items()}
        names = ["round one", *plants]
        times: dict[str, list[float]] = {k: [] for k in names}
        ys: dict[str, list[list[float]]] = {k: [] for k in names}
        load = [os.getloadavg()[0]]
        for i in range(steps):
            order = names[i % len(names):] + names[:i % len(names)]
            for k in order:
                if k == "round one":
                    child.stdin.write("step\n")
                    r = json.loads(child.stdout.readline())
                    times[k].append(r["t"])
                    ys[k].append(r["y"])
                else:
                    t0 = time.perf_counter()
                    y = plants[k].step()
                    times[k].append(time.perf_counter() - t0)
                    ys[k].append([float(v) for v in y])
        load.append(os.getloadavg()[0])
        child.stdin.write("quit\n")
        child.stdin.flush()
    finally:
        child.stdin.close()
        child.wait(timeout=60)
    from aeroctrl.benchmarks import common

    cases = {k: {**common.stats(times[k], "ms"), "total_s": float(np.sum(times[k])),
                 "peak_outputs": np.abs(np.array(ys[k])).max(axis=0).tolist()} for k in names}
    for k in plants:
        cases[k]["fsi_evaluations_per_step"] = float(np.mean(
            [r.iterations for r in plants[k].fsi_history]))
        cases[k]["warm_s"] = warm[k]
    r1 = cases["round one"]
    ratios = {k: {"median": r1["median"] / cases[k]["median"],
                  "total": r1["total_s"] / cases[k]["total_s"]} for k in plants}
    return {"benchmark": "plant_round_one", "round_one_commit": ROUND_ONE, "steps": steps,
            "unit": "ms", "round_one_child": head, "cases": cases,
            "round_one_over_this": ratios,
            "goal": "per-step wall time at least 4x lower than the round-one plant's "
                    "(ratio round one / this checkout >= 4 in the same run)",
            "goal_met": {k: bool(v["median"] >= 4.0) for k, v in ratios.items()
                         if k != "staggered"},
            "load_average_1min_start_end": load,
            "machine": common.machine()}


def format_table(result: dict) -> str:
    """Text table of :func:`measure`'s result.

    Parameters
    ----------
    result
        As returned by :func:`measure`.
    """
    lines = [f"{'plant':<14} {'min':>7} {'median':>7} {'p99':>7} {'max':>7}  ms   total s  "
             "round one / this (median, total)"]
    for k, c in result["cases"].items():
        r = result["round_one_over_this"].get(k)
        tail = f"{r['median']:.2f}x, {r['total']:.2f}x" if r else ""
        lines.append(f"{k:<14} {c['min']:7.2f} {c['median']:7.2f} {c['p99']:7.2f} "
                     f"{c['max']:7.2f}      {c['total_s']:7.2f}  {tail}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    """Command line (module docstring).

    Parameters
    ----------
    argv
        Arguments; default ``sys.argv[1:]``.
    """
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--round-one", type=Path, required=True,
                    help=f"source tree of commit {ROUND_ONE}")
    ap.add_argument("--steps", type=int, default=STEPS)
    ap.add_argument("--output", type=Path, default=RESULTS)
    a = ap.parse_args(argv)
    if a.steps < 1:
        ap.error(f"--steps {a.steps}: allowed values are integers >= 1")
    result = measure(a.round_one.resolve(), a.steps)
    print(format_table(result))
    from aeroctrl.io import write_json_atomic

    write_json_atomic(a.output, result)
    print(f"wrote {a.output}")


if __name__ == "__main__":
    main()
