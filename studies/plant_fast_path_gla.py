"""The nonlinear plant's fast path against its exact path in the GLA closed loops at full size.

The Goland gust-load-alleviation case as the GLA studies fly it (models/goland_gla.toml: M = 8,
N = 20, 80 wake rows, the 20 m design gust, 0.9 s = 552 samples; the 8-state ROM and the
demo's controllers ``controllers/goland_gla_lqr.toml`` (saturated LQR) and
``controllers/goland_gla_mpc.toml`` (MPC, H = 100), aeroctrl.workflows.gla), open loop, LQR and
MPC, each on two plants stepping the same runs: the **fast path** (the plant's defaults: two
near wake rows re-evaluated per FSI sub-iteration, rows 3-8 once per step, the rest
interpolated on the lattice at tolerance 1e-3, far wake in single precision, extrapolated
first loads, shared beam matrix) and the **exact path** (``fsi_near_wake_rows = None``,
``fsi_predictor = "previous"``, ``fsi_beam_tangent = "own"``: every wake row on every
sub-iteration in double precision).  Reported per run: each output's largest difference over
the run relative to the exact path's peak, the flap's relative to its peak, the peaks and their
change from the open loop on both paths, the FSI evaluations per step and the wall time of the
run (one process, the runs one after the other on a shared machine: the times are indicative,
the benchmark ``aeroctrl.benchmarks.plant`` is the measure; a controller's first closed loop
includes its kernels' compilation when Numba's cache is cold).  Goal: every closed-loop result
within 0.1 % of peak of the exact path's.

Run: ``python studies/plant_fast_path_gla.py`` (writes studies/results/plant_fast_path_gla.json;
a few minutes with the models cached).
"""

from __future__ import annotations

import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from aeroctrl import load_case
from aeroctrl.control.spec import load_controller_spec
from aeroctrl.coupling import NonlinearPlant
from aeroctrl.io import write_json_atomic
from aeroctrl.workflows import gla

HERE = Path(__file__).resolve().parent
OUT = HERE / "results" / "plant_fast_path_gla.json"
CASE = HERE.parent / "models" / "goland_gla.toml"
CONTROLLERS = {"lqr": HERE.parent / "controllers" / "goland_gla_lqr.toml",
               "mpc": HERE.parent / "controllers" / "goland_gla_mpc.toml"}
EXACT = {"fsi_near_wake_rows": None, "fsi_predictor": "previous", "fsi_beam_tangent": "own"}
"""The exact path's plant settings (the fast path is the defaults)."""
GOAL = 1e-3


def _run(su: Any, name: str) -> tuple[Any, float]:
    t0 = time.perf_counter()
    run = su.open_loop() if name == "open_loop" else su.closed_loop(
        load_controller_spec(CONTROLLERS[name]))
    return run, time.perf_counter() - t0


def _iterations(run: Any) -> dict[str, float]:
    it = np.asarray(run.fsi_iterations, dtype=float)
    return {"mean": float(it.mean()), "max": int(it.max())}


def main() -> dict[str, Any]:
    """Run the comparison and write the JSON (module docstring)."""
    case = load_case(CASE)
    fast = gla.setup(case, "nonlinear")
    exact = replace(fast, plant=NonlinearPlant(fast.plant.system,
                                               replace(fast.plant.settings, **EXACT)))
    result: dict[str, Any] = {"case": "models/goland_gla.toml", "steps": fast.steps,
                              "exact_settings": EXACT, "goal_of_peak": GOAL, "runs": {}}
    opens = {}
    for name in ("open_loop", "lqr", "mpc"):
        (rf, tf), (re_, te) = _run(fast, name), _run(exact, name)
        yf, ye = np.asarray(rf.outputs), np.asarray(re_.outputs)
        peak = np.abs(ye).max(axis=0)
        fe, ff = np.asarray(re_.flap), np.asarray(rf.flap)
        flap_peak = float(np.abs(fe).max())
        entry = {
            "outputs": list(gla.PLANT_OUTPUTS),
            "max_difference_of_peak": (np.abs(yf - ye).max(axis=0) / peak).tolist(),
            "flap_difference_of_peak": (float(np.abs(ff - fe).max()) / flap_peak
                                        if flap_peak > 0 else 0.0),
            "peaks_exact": peak.tolist(), "peaks_fast": np.abs(yf).max(axis=0).tolist(),
            "flap_peak_rad": flap_peak,
            "fsi_iterations": {"fast": _iterations(rf), "exact": _iterations(re_)},
            "wall_s": {"fast": tf, "exact": te, "ratio": te / tf}}
        if name == "open_loop":
            opens = {"fast": np.abs(yf).max(axis=0), "exact": peak}
        else:
            entry["peak_change_vs_open_loop"] = {
                "fast": (np.abs(yf).max(axis=0) / opens["fast"] - 1.0).tolist(),
                "exact": (peak / opens["exact"] - 1.0).tolist()}
        entry["within_goal"] = bool(max(entry["max_difference_of_peak"]) <= GOAL
                                    and entry["flap_difference_of_peak"] <= GOAL)
        result["runs"][name] = entry
        print(f"{name}: largest difference {max(entry['max_difference_of_peak']):.2e} of peak, "
              f"flap {entry['flap_difference_of_peak']:.2e}; wall {tf:.1f} s fast, {te:.1f} s "
              "exact", flush=True)
    write_json_atomic(OUT, result)
    return result


if __name__ == "__main__":
    main()
