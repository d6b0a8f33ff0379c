"""Benchmark: the beam's Newmark-Newton step in the nonlinear plant, the compiled loop of
:mod:`aeroctrl.beam.band_newton` against the Python loop it replaced, in one run.

Case: the Goland GLA gust run of the ``plant`` benchmark (models/goland_gla.toml: M = 8,
N = 20, 80 wake rows, dt = 1.633 ms, 10 three-noded elements = 120 DOFs, clamped, 0.5 %
Newmark damping, the strong fast coupling with the shared beam matrix, 1 Numba/BLAS thread).
Two parts:

* ``plant``: two plants of that case stepped alternately (each sample: one step of each, the
  order swapped every step so that the machine's load falls on both alike), one with
  ``aeroctrl.beam.dynamic.COMPILED_NEWTON = True`` and one with ``False``: the beam's time per
  plant step (the plant's ``timing["structure"]``: the ~2 beam solves of a step's FSI
  sub-iterations) and the whole step's wall time (min/median/p99/max, ms), the outputs'
  largest difference relative to their peak and the FSI iterations of both;
* ``replay``: the beam solves of the compiled plant's run (model, state, loads and the shared
  matrix of each step, captured around ``aeroctrl.beam.dynamic.step``), replayed ``rounds``
  times with both loops alternating solve by solve (order swapped every round): time per solve
  and per plant step (its solves summed), the iteration counts of both (equal on every solve)
  and the states' largest difference.

JIT compilation is excluded (both paths warmed first).  Sizes: full (551 steps, 5 replay
rounds), quick (60 steps, 3 rounds), smoke (10 steps at M = 4, N = 8 with a 5-chord wake,
2 rounds).  No peer (SHARPy's wheel pins numpy < 2).

Run:  python -m aeroctrl.benchmarks.beam_step [--quick | --smoke]   (the full run writes
      studies/benchmarks/results/beam_step.json)
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from . import common
from .plant import GLA_STEPS, GOLAND_GLA, OUTPUTS, SMOKE

PEERS: dict[str, str] = {}
NO_PEER = ("SHARPy's PyPI wheel (ic-sharpy 2.4) pins numpy < 2 and scipy < 1.14, incompatible "
           "with this environment")
SIZES = {"full": (GLA_STEPS, 5), "quick": (60, 3), "smoke": (10, 2)}
"""``(plant steps, replay rounds)`` of each size."""
FIELDS = ("positions", "crv", "velocities", "crv_rates", "accelerations", "crv_accelerations")


def _plants(smoke: bool) -> tuple[Any, Any]:
    from aeroctrl import load_case
    from aeroctrl.coupling import NonlinearPlant, PlantSettings

    case = load_case(GOLAND_GLA, SMOKE if smoke else {})
    out = []
    for _ in range(2):
        out.append(NonlinearPlant.from_case(case, PlantSettings(
            newmark_damping=0.005, threads=1, outputs=OUTPUTS, coupling="strong")))
    return out[0], out[1]


def _relative_difference(a: Any, b: Any) -> float:
    return max(float(np.abs(getattr(a, f) - getattr(b, f)).max()
                     / max(float(np.abs(getattr(b, f)).max()), 1e-300)) for f in FIELDS)


def run(quick: bool = False, peers: bool = True, progress: bool = False,
        smoke: bool = False) -> dict[str, Any]:
    """Time the two parts (module docstring).

    Parameters
    ----------
    quick
        60 plant steps, 3 replay rounds.
    peers
        Accepted for the interface of the benchmarks; there is no peer.
    progress
        Accepted for the interface of the benchmarks (no progress bar).
    smoke
        The smoke size (overrides ``quick``).

    Returns
    -------
    dict
        The JSON-ready result (DESIGN.md's ``bench`` contract), times in ms.
    """
    import aeroctrl.coupling.plant_eval as plant_mod  # the interface evaluation's beam_step
    from aeroctrl.beam import dynamic as dyn

    size = common.size_name(quick, smoke)
    n_steps, rounds = SIZES[size]
    compiled, python = _plants(smoke)
    plants = {True: compiled, False: python}
    for flag, p in plants.items():
        dyn.COMPILED_NEWTON = flag
        p.warm_up()
    calls: list[tuple] = []
    step_of_call: list[int] = []
    real_step = plant_mod.beam_step
    current = [0]

    def spy(model: Any, state: Any, dt: float, loads: Any, **kw: Any) -> Any:
        if dyn.COMPILED_NEWTON:  # the compiled plant's solves, for the replay
            calls.append((model, state, dt, loads, kw))
            step_of_call.append(current[0])
        return real_step(model, state, dt, loads, **kw)

    times: dict[bool, list[float]] = {True: [], False: []}
    beam: dict[bool, list[float]] = {True: [], False: []}
    peaks = np.zeros(len(OUTPUTS))
    out_diff = np.zeros(len(OUTPUTS))
    load = [common.load_average()]
    plant_mod.beam_step = spy
    try:
        for k in range(n_steps):
            current[0] = k
            ys = {}
            for flag in ((True, False) if k % 2 == 0 else (False, True)):
                dyn.COMPILED_NEWTON = flag
                p = plants[flag]
                s0 = p.timing["structure"]
                t0 = time.perf_counter()
                ys[flag] = p.step()
                times[flag].append(time.perf_counter() - t0)
                beam[flag].append(p.timing["structure"] - s0)
            peaks = np.maximum(peaks, np.abs(ys[False]))
            out_diff = np.maximum(out_diff, np.abs(ys[True] - ys[False]))
    finally:
        plant_mod.beam_step = real_step
        dyn.COMPILED_NEWTON = True
    load.append(common.load_average())
    fsi = {flag: [r.iterations for r in p.fsi_history] for flag, p in plants.items()}

    # replay: the same solves by both loops, alternating solve by solve
    solve_t: dict[bool, list[list[float]]] = {True: [], False: []}
    iterations: dict[bool, list[tuple[int, ...]]] = {True: [], False: []}
    states: dict[bool, list[Any]] = {True: [], False: []}
    for r in range(rounds + 1):  # round 0: warm-up and the results compared
        order = (True, False) if r % 2 == 0 else (False, True)
        tangents: dict[bool, Any] = {}
        samples: dict[bool, list[float]] = {True: [], False: []}
        last = None
        for model, state, dt, loads, kw in calls:
            tan = kw.get("tangent")
            if tan is not last:  # a new plant step: fresh shared matrices for both loops
                last = tan
                tangents = {f: (None if tan is None else dyn.SharedTangent()) for f in order}
            for flag in order:
                dyn.COMPILED_NEWTON = flag
                args = dict(kw, tangent=tangents[flag])
                t0 = time.perf_counter()
                new, rep = dyn.step_with_report(model, state, dt, loads, **args)
                samples[flag].append(time.perf_counter() - t0)
                if r == 0:
                    iterations[flag].append(rep.iterations)
                    states[flag].append(new)
        dyn.COMPILED_NEWTON = True
        if r > 0:
            for flag in order:
                solve_t[flag].append(samples[flag])
    load.append(common.load_average())
    n_calls = len(calls)
    per_solve = {f: np.array(solve_t[f]).min(axis=0) for f in (True, False)}  # best round
    steps_idx = np.array(step_of_call)
    per_step = {f: np.bincount(steps_idx, weights=per_solve[f]) for f in (True, False)}
    per_step = {f: v[v > 0] for f, v in per_step.items()}
    all_solves = {f: np.concatenate(solve_t[f]) for f in (True, False)}
    diff = max((_relative_difference(a, b) for a, b in zip(states[True], states[False],
                                                           strict=True)), default=0.0)
    its = [sum(i) for i in iterations[True]]
    shared = {"peer": False, "case": "models/goland_gla.toml" + (" (smoke size)" if smoke else ""),
              "dofs": compiled.system.model.n_dof, "dt_s": compiled.dt}

    def med(a: Sequence[float]) -> float:
        return float(np.median(a))

    cases = [
        {"name": "plant_beam_per_step_compiled", **common.stats(beam[True], "ms"), **shared,
         "steps": n_steps},
        {"name": "plant_beam_per_step_python", **common.stats(beam[False], "ms"), **shared,
         "steps": n_steps},
        {"name": "plant_step_compiled", **common.stats(times[True], "ms"), **shared,
         "steps": n_steps},
        {"name": "plant_step_python", **common.stats(times[False], "ms"), **shared,
         "steps": n_steps},
        {"name": "replay_solve_compiled", **common.stats(all_solves[True], "ms"), **shared,
         "solves": n_calls, "rounds": rounds},
        {"name": "replay_solve_python", **common.stats(all_solves[False], "ms"), **shared,
         "solves": n_calls, "rounds": rounds},
        {"name": "replay_per_plant_step_compiled", **common.stats(per_step[True], "ms"),
         **shared, "steps": int(per_step[True].size), "note": "best round of each solve"},
        {"name": "replay_per_plant_step_python", **common.stats(per_step[False], "ms"),
         **shared, "steps": int(per_step[False].size), "note": "best round of each solve"},
    ]
    comparison = {
        "plant_beam_median_ratio": med(beam[False]) / med(beam[True]),
        "plant_beam_total_ratio": float(np.sum(beam[False]) / np.sum(beam[True])),
        "plant_step_median_ratio": med(times[False]) / med(times[True]),
        "replay_solve_median_ratio": med(all_solves[False]) / med(all_solves[True]),
        "replay_per_step_median_ratio": med(per_step[False]) / med(per_step[True]),
        "plant_outputs_max_difference_rel_peak": float((out_diff / np.maximum(peaks, 1e-300))
                                                       .max()),
        "plant_fsi_iterations": {"compiled": int(np.sum(fsi[True])),
                                 "python": int(np.sum(fsi[False]))},
        "replay_iterations_equal": iterations[True] == iterations[False],
        "replay_newton_iterations": {"mean": float(np.mean(its)), "max": int(np.max(its)),
                                     "histogram": np.bincount(its).tolist()},
        "replay_states_max_difference_rel": diff,
        "solves_per_plant_step": n_calls / max(n_steps, 1),
        "load_average_start_mid_end": load,
        "target_ms_per_plant_step": 0.4,
    }
    return {**common.result_header("beam_step", size, PEERS, NO_PEER), "cases": cases,
            "comparison": comparison}


def format_table(result: dict[str, Any]) -> str:
    """The text of a result: the cases and the comparison.

    Parameters
    ----------
    result
        The result of :func:`run`.

    Returns
    -------
    str
        The lines.
    """
    c = result["comparison"]
    lines = [common.format_cases(result["cases"], ("steps", "solves")),
             f"python / compiled medians: plant beam {c['plant_beam_median_ratio']:.2f}x, "
             f"plant step {c['plant_step_median_ratio']:.2f}x, replay solve "
             f"{c['replay_solve_median_ratio']:.2f}x, replay per step "
             f"{c['replay_per_step_median_ratio']:.2f}x",
             f"iterations equal: {c['replay_iterations_equal']}; states within "
             f"{c['replay_states_max_difference_rel']:.1e}; outputs within "
             f"{c['plant_outputs_max_difference_rel_peak']:.1e} of peak; FSI iterations "
             f"{c['plant_fsi_iterations']}",
             common.format_peers(result)]
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> None:
    """``python -m aeroctrl.benchmarks.beam_step [--quick | --smoke] [--output PATH]``.

    Parameters
    ----------
    argv
        Arguments (default ``sys.argv[1:]``).
    """
    common.bench_main("beam_step", run, format_table, argv)


if __name__ == "__main__":
    main()
