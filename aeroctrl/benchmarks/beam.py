"""Timing benchmark of the geometrically-exact beam (``aeroctrl bench beam``).

Cases (after JIT warm-up, statistics over ``repeats`` runs):

* ``beam_static_hale``: nonlinear static solution of the HALE wing of ``models/hale_wing.toml``
  (thesis section 5.2.2: 20 three-noded elements on the semispan, 25 load steps, eps_1 = 1e-4)
  under an aerodynamic-size load: a uniform follower force of 8 N/m normal to the chord (the
  2-deg lift is ~6 N/m), which bends the tip up by about 3 m.
* ``beam_dynamic_step_hale``: one Newmark step (alpha = 0, the aerodynamic time step
  c / (M V) = 4 ms) from that equilibrium after a 10 % load increase (a gust-like input, so that
  the Newton sub-iterations do real work).

Run ``python -m aeroctrl.benchmarks.beam [--quick | --smoke]`` (or ``aeroctrl bench beam``) to
print the statistics; the full run writes ``studies/benchmarks/results/beam.json`` (format of
DESIGN.md; wall-clock min/median/p99/max in ms, plus the median CPU time ``cpu_median`` and the
machine's load average, since wall-clock times on a shared machine include waiting for a
core). Repeats: 20 static solves and 200 dynamic steps (full), 5 and 200 (quick), 2 and 10
(smoke). There is no peer beam code in the environment, so every case has ``peer: false``.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from aeroctrl.io import SOURCE_ROOT

from . import common

ROOT = SOURCE_ROOT
LOAD_N_PER_M = 8.0
PEERS: dict[str, str] = {}
NO_PEER = "no geometrically-exact beam code of another project is installed"
REPEATS = {"full": (20, 200), "quick": (5, 200), "smoke": (2, 10)}
"""``(static solves, dynamic steps)`` of each size."""


def _hale_model():
    from aeroctrl import load_case
    from aeroctrl.beam import build_beam

    case = load_case(ROOT / "models" / "hale_wing.toml", ["beam.mirror=false"])
    spec = case.beam
    return case, spec, build_beam(spec)


def run(quick: bool = False, peers: bool = True, progress: bool = False,
        smoke: bool = False, repeats: int | None = None) -> dict[str, Any]:
    """Time the cases.

    Parameters
    ----------
    quick
        5 static solves instead of 20.
    peers
        Accepted for the interface of ``aeroctrl bench``; there is no peer.
    progress
        Accepted for the interface of ``aeroctrl bench`` (no progress bar).
    smoke
        2 static solves and 10 dynamic steps (the tests' size; overrides ``quick``).
    repeats
        Static solves (and at least as many dynamic steps), overriding the size's.

    Returns
    -------
    dict
        The JSON-ready result of DESIGN.md's ``bench`` contract (:mod:`.common`), times in ms.
    """
    from aeroctrl.beam import Loads, solve_static, step
    from aeroctrl.beam import static as static_mod

    size = common.size_name(quick, smoke)
    n_static, n_dynamic = REPEATS[size]
    if repeats is not None:
        n_static, n_dynamic = repeats, max(repeats, n_dynamic)
    repeats = n_static

    case, spec, model = _hale_model()
    loads = Loads.distributed(model, (0.0, 0.0, LOAD_N_PER_M), follower=True)
    # warm-up (JIT compilation and cache loading) and the reference solution
    eq = solve_static(model, loads)
    dt = case.aero.time_step
    gust = loads.scaled(1.1)
    step(model, eq, dt, gust)

    counter = {"n": 0}
    solve = static_mod.solve

    def counting_solve(*args, **kwargs):
        counter["n"] += 1
        return solve(*args, **kwargs)

    static_mod.solve = counting_solve
    try:
        solve_static(model, loads)
    finally:
        static_mod.solve = solve
    static_iterations = counter["n"]

    t_static, c_static = [], []
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        solve_static(model, loads)
        t_static.append(time.perf_counter() - t0)
        c_static.append(time.process_time() - c0)
    t_dyn, c_dyn = [], []
    for _ in range(n_dynamic):
        t0, c0 = time.perf_counter(), time.process_time()
        step(model, eq, dt, gust)
        t_dyn.append(time.perf_counter() - t0)
        c_dyn.append(time.process_time() - c0)

    from aeroctrl.beam import dynamic as dyn_mod

    calls = {"kernel": 0, "factor": 0}
    band_system, factorize = dyn_mod.band_system, dyn_mod.factorize

    def counting_system(*args, **kwargs):
        calls["kernel"] += 1
        return band_system(*args, **kwargs)

    def counting_factor(*args, **kwargs):
        calls["factor"] += 1
        return factorize(*args, **kwargs)

    # counted on the Python loop: the compiled loop of a clamped band structure (the timed
    # path, aeroctrl.beam.band_newton) takes the same iterations and does not call these
    dyn_mod.band_system, dyn_mod.factorize = counting_system, counting_factor
    compiled, dyn_mod.COMPILED_NEWTON = dyn_mod.COMPILED_NEWTON, False
    try:
        step(model, eq, dt, gust)
    finally:
        dyn_mod.band_system, dyn_mod.factorize = band_system, factorize
        dyn_mod.COMPILED_NEWTON = compiled
    tip = model.tip_node()
    shared = {"peer": False, "elements": spec.elements, "nodes_per_element":
              spec.nodes_per_element, "dofs": model.n_dof, "case": "models/hale_wing.toml",
              "load_N_per_m": LOAD_N_PER_M}
    cases = [
        {"name": "beam_static_hale", **common.stats(t_static, "ms"), **shared,
         "load_steps": model.load_steps, "tolerance": model.tolerance,
         "newton_iterations": static_iterations,
         "tip_deflection_m": float(eq.positions[tip, 2] - model.positions[tip, 2]),
         "cpu_median": float(np.median(c_static) * 1e3), "repeats": repeats},
        {"name": "beam_dynamic_step_hale", **common.stats(t_dyn, "ms"), **shared, "dt_s": dt,
         "alpha": 0.0, "load_increase": 0.1, "newton": "modified",
         "newton_iterations": calls["kernel"] - 1, "kernel_evaluations": calls["kernel"],
         "factorisations": calls["factor"], "cpu_median": float(np.median(c_dyn) * 1e3),
         "repeats": len(t_dyn)},
    ]
    return {**common.result_header("beam", size, PEERS, NO_PEER), "cases": cases}


def format_table(result: dict[str, Any]) -> str:
    """The text of a result: the cases (with the median CPU time and Newton iterations).

    Parameters
    ----------
    result
        The result of :func:`run`.

    Returns
    -------
    str
        The lines.
    """
    return "\n".join([common.format_cases(result["cases"], ("cpu_median", "newton_iterations",
                                                          "dofs", "repeats")),
                      common.format_peers(result)])


def main(argv: Sequence[str] | None = None) -> None:
    """``python -m aeroctrl.benchmarks.beam [--quick | --smoke] [--output PATH]``.

    Parameters
    ----------
    argv
        Arguments (default ``sys.argv[1:]``).
    """
    common.bench_main("beam", run, format_table, argv)


if __name__ == "__main__":
    main()
