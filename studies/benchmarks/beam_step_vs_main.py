"""The plant's beam time per step on this checkout against a previous implementation, in one run.

Case: the Goland GLA gust run of ``aeroctrl.benchmarks.plant`` / ``beam_step``
(models/goland_gla.toml, M = 8, N = 20, 80 wake rows, dt = 1.633 ms, 10 three-noded elements,
clamped, 0.5 % Newmark damping, the strong fast coupling, 1 thread), ``--steps`` steps (551:
the 0.9 s gust run).  Each round runs one child process per implementation, alternating which
goes first, so that both see the machine's load alike; a child builds the plant, warms it,
steps it (beam time per step: the plant's ``timing["structure"]``; wall time per step), then
replays its own beam solves (``aeroctrl.beam.dynamic.step`` with the captured states, loads
and shared matrices) ``--replays`` times and keeps each solve's fastest replay (the beam time
per plant step without the rest of the step's cache traffic).  ``--before DIR`` is a checkout
of the previous implementation with its own Numba cache (e.g. ``git archive main aeroctrl
models | tar -x -C DIR``).  Writes ``results/beam_step_vs_main.json``.  Run::

    python studies/benchmarks/beam_step_vs_main.py --before DIR [--rounds 3] [--steps 551]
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
ROOT = HERE.parents[1]


def _stats(a_ms: list[float]) -> dict[str, float]:
    a = np.asarray(a_ms, dtype=float)
    return {"min": float(a.min()), "median": float(np.median(a)),
            "p99": float(np.percentile(a, 99)), "max": float(a.max()), "unit": "ms"}


def worker(steps: int, replays: int) -> dict:
    """One implementation's run (the child process): plant steps, then the replayed solves."""
    try:  # the module whose beam_step the interface evaluation calls (older checkouts: plant)
        import aeroctrl.coupling.plant_eval as plant_mod
    except ImportError:
        import aeroctrl.coupling.plant as plant_mod
    from aeroctrl import load_case
    from aeroctrl.beam import dynamic as dyn
    from aeroctrl.coupling import NonlinearPlant, PlantSettings

    case = load_case(Path.cwd() / "models" / "goland_gla.toml")  # the child runs in its checkout
    plant = NonlinearPlant.from_case(case, PlantSettings(
        newmark_damping=0.005, threads=1, coupling="strong",
        outputs=("root_bending_strain", "root_torsion_strain", "tip_displacement_z")))
    plant.warm_up()
    calls, owner = [], []
    real = plant_mod.beam_step
    k_now = [0]

    def spy(model, state, dt, loads, **kw):
        calls.append((model, state, dt, loads, kw))
        owner.append(k_now[0])
        return real(model, state, dt, loads, **kw)

    beam, wall, outputs = [], [], []
    plant_mod.beam_step = spy
    try:
        for k in range(steps):
            k_now[0] = k
            s0 = plant.timing["structure"]
            t0 = time.perf_counter()
            y = plant.step()
            wall.append(1e3 * (time.perf_counter() - t0))
            beam.append(1e3 * (plant.timing["structure"] - s0))
            outputs.append(np.asarray(y).tolist())
    finally:
        plant_mod.beam_step = real
    best = np.full(len(calls), np.inf)
    for _ in range(replays + 1):  # the first pass warms the caches (not kept)
        last, tan = None, None
        times = []
        for model, state, dt, loads, kw in calls:
            if kw.get("tangent") is not last:
                last = kw.get("tangent")
                tan = None if last is None else dyn.SharedTangent()
            t0 = time.perf_counter()
            dyn.step(model, state, dt, loads, **dict(kw, tangent=tan))
            times.append(1e3 * (time.perf_counter() - t0))
        if _ > 0:
            best = np.minimum(best, times)
    per_step = np.bincount(np.asarray(owner), weights=best)
    return {"beam_ms": beam, "wall_ms": wall, "outputs": outputs,
            "replay_per_step_ms": per_step.tolist(), "replay_solve_ms": best.tolist(),
            "solves": len(calls), "load": list(os.getloadavg())}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--before", required=True, help="checkout of the previous implementation")
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--steps", type=int, default=551)
    p.add_argument("--replays", type=int, default=3)
    p.add_argument("--output", default=str(HERE / "results" / "beam_step_vs_main.json"))
    p.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    a = p.parse_args()
    if a.worker:
        print(json.dumps(worker(a.steps, a.replays)))
        return
    roots = {"before": Path(a.before).resolve(), "after": ROOT}
    runs: dict[str, list[dict]] = {"before": [], "after": []}
    for r in range(a.rounds):
        for name in (("before", "after") if r % 2 == 0 else ("after", "before")):
            env = dict(os.environ, PYTHONPATH=str(roots[name]), NUMBA_NUM_THREADS="1",
                       OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
            script = roots["after"] / "studies" / "benchmarks" / "beam_step_vs_main.py"
            out = subprocess.run([sys.executable, str(script), "--before", str(roots["before"]),
                                  "--worker", "--steps", str(a.steps), "--replays",
                                  str(a.replays)], capture_output=True, text=True, check=True,
                                 env=env, cwd=str(roots[name]))
            runs[name].append(json.loads(out.stdout.strip().splitlines()[-1]))
            print(f"round {r} {name}: beam median "
                  f"{np.median(runs[name][-1]['beam_ms']):.3f} ms/step, plant step median "
                  f"{np.median(runs[name][-1]['wall_ms']):.3f} ms", flush=True)
    result: dict = {"case": "models/goland_gla.toml", "steps": a.steps, "rounds": a.rounds,
                    "replays": a.replays, "before": str(roots["before"])}
    for name, rs in runs.items():
        beam = [x for r in rs for x in r["beam_ms"]]
        wall = [x for r in rs for x in r["wall_ms"]]
        rep = np.min([r["replay_per_step_ms"] for r in rs], axis=0)
        result[name] = {"beam_per_step": _stats(beam), "plant_step": _stats(wall),
                        "replay_per_step_best": _stats(rep.tolist()),
                        "solves_per_step": rs[0]["solves"] / a.steps,
                        "load": [r["load"] for r in rs]}
    b, f = result["before"], result["after"]
    ya = np.array(runs["after"][0]["outputs"])
    yb = np.array(runs["before"][0]["outputs"])
    result["ratios_before_over_after"] = {
        "beam_per_step_median": b["beam_per_step"]["median"] / f["beam_per_step"]["median"],
        "replay_per_step_median": (b["replay_per_step_best"]["median"]
                                   / f["replay_per_step_best"]["median"]),
        "plant_step_median": b["plant_step"]["median"] / f["plant_step"]["median"]}
    result["outputs_max_difference_rel_peak"] = float(
        (np.abs(ya - yb).max(axis=0) / np.abs(yb).max(axis=0)).max())
    sys.path.insert(0, str(ROOT))
    from aeroctrl.io import write_json_atomic

    write_json_atomic(a.output, result)
    print(json.dumps({k: result[k] for k in ("ratios_before_over_after",
                                             "outputs_max_difference_rel_peak")}))
    print(f"wrote {a.output}")


if __name__ == "__main__":
    main()
