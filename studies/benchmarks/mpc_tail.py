"""The fast MPC's closed-loop tail: why a step costs more in the closed loop than in a replay.

The benchmark (:mod:`aeroctrl.benchmarks.mpc`) times ``u = mpc.step(x)`` in a closed loop
where, between two controller steps, the loop also solves the same QP from scratch (the
exactness check, another backend's 200 kB of arrays), clips the command and steps the linear
plant; the replay of :mod:`mpc_lean_ab` calls ``mpc.step`` on the recorded states back to back.
One process, H = 60, box bound only (the benchmark's case), the same recorded states and
therefore the same working sets in every variant; the variants are interleaved round by
round so that all see the same machine load (garbage collector off in the timed loops):

* ``replay``: ``mpc.step(x_k)`` back to back;
* ``replay + plant``: the same with the loop's clip of the command and the plant's step (a
  second plant, driven by the same commands: the same states) between steps;
* ``replay + plant + exact``: and the exact solve of step k (the benchmark's loop);
* ``replay + exact``: the exact solve alone between steps;
* ``replay + compiled plant``: the plant's update ``x' = A x + B [u, w]`` as one compiled call
  instead of :class:`~aeroctrl.sim.LinearPlant`'s NumPy step (a diagnostic: the same
  arithmetic without NumPy's ufunc and matmul machinery between steps; its state is not used,
  the replay's states are the recorded ones), with ``mpc.step`` and with the compiled call;
* ``replay + flush N kB``: ``buf += 1`` on an N kB array between steps (memory traffic of a
  known size, in one tight loop: it evicts the controller's arrays from L1 / L2 / L3 but
  runs little other code);
* ``replay + 1024 pages touched``: one cache line written in each of 1024 pages (4 MB):
  the address translations evicted, hardly any data;
* the first three again with the compiled call alone timed (``[compiled call only]``; ``fn(F,
  x, out)``, earlier implementations ``fn(F, I, x[, out])``): what of the difference is the
  kernel's and what the Python wrapper's;
* ``closed loop``: :func:`aeroctrl.benchmarks.mpc.closed_loop` itself.

Per step (from an untimed pass) it records the solver's iterations, whether the warm start was
certified in the primal, the working-set size and its changes against the shifted previous
set, so that the time can be split by the work the step did. ``pieces`` times the parts of the
lean Python call in tight loops (``timeit``, per call): the compiled call alone, the
conversion and shape check of ``x``, the counters, the copy of the command, the clock.

With ``--before DIR`` (a checkout of the previous implementation, e.g. ``git archive REV
aeroctrl | tar -x -C DIR``; its own Numba cache) each round runs in two child processes, the
previous implementation's then this checkout's, alternating, so that both see the same load.
Writes ``results/mpc_tail.json`` (``--output`` to write elsewhere). Run::

    python studies/benchmarks/mpc_tail.py [--rounds 5] [--steps 551] [--before DIR]
"""

from __future__ import annotations

import argparse
import gc
import os
import time
import timeit
from pathlib import Path

import numpy as np
from numba import njit

HERE = Path(__file__).resolve().parent
FLUSH_KB = (64, 512, 2048, 16384)
"""Sizes of the flushed buffers (kB): L1 (32 kB) and L2 (512 kB) per core, L3 16 MB here."""
TLB_PAGES = 1024
"""Pages touched (one line each) between steps by the TLB variant."""


@njit(cache=True)
def _plant_update(a, b, x, u, w, out):
    """``out = a x + b [u, w]`` (the diagnostic compiled plant: ``a`` (n, n), ``b`` (n, 2),
    ``x`` and ``out`` (n,))."""
    n = x.size
    for i in range(n):
        s = b[i, 0] * u + b[i, 1] * w
        for j in range(n):
            s += a[i, j] * x[j]
        out[i] = s


def _stats(t_us: np.ndarray) -> dict[str, float]:
    return {"min": float(t_us.min()), "median": float(np.median(t_us)),
            "p99": float(np.percentile(t_us, 99)), "max": float(t_us.max()),
            "mean": float(t_us.mean())}


def _setup(horizon: int, steps: int, rate: float | None):
    from aeroctrl.benchmarks import mpc as bench

    model = bench.case_model()
    gust = bench._gust(model, steps)
    mpc = bench._mpc(model, horizon, rate=rate is not None)
    exact = bench._exact_solver(model, horizon, rate=rate is not None)
    u_max = float(np.radians(10.0))
    run = bench.closed_loop(mpc.step, model, gust, exact, u_max, mpc.reset)
    # the states and the applied commands of the loop, and per step the work the solver did
    from aeroctrl.sim import LinearPlant

    plant = LinearPlant(model, disturbance=gust[:, None], disturbance_inputs=[1])
    plant.reset()
    mpc.reset()
    shift = np.asarray(mpc.qp.con_shift)
    xs, ups, work = [], [], {"iterations": [], "primal": [], "size": [], "changes": []}
    prev: set[int] = set()
    u_prev = 0.0
    applied = []
    for _ in range(steps):
        x = plant.state.copy()
        xs.append(x)
        ups.append(u_prev)
        u = np.clip(mpc.step(x), -u_max, u_max)
        w = {int(k) for k in mpc.backend.working_set}
        shifted = {k for k in range(len(shift)) if (shift[k] if shift[k] >= 0 else k) in prev}
        work["iterations"].append(int(mpc.info.iterations))
        work["primal"].append(bool(mpc.backend.solved_in_primal))
        work["size"].append(len(w))
        work["changes"].append(len(w ^ shifted))
        prev = w
        u_prev = float(u[0])
        applied.append(u_prev)
        plant.step(u)
    # the untimed pass is the benchmark's loop: same commands, bit for bit
    assert np.array_equal(np.asarray(applied), run["inputs"]), "replay differs from the loop"
    return bench, model, gust, mpc, exact, u_max, xs, ups, work


def _variants(bench, model, gust, mpc, exact, u_max, xs, ups):
    """``{name: run() -> per-step times (s)}``: the replay with each kind of work between
    steps, driven by ``mpc.step`` or by the compiled call alone (module docstring)."""
    from aeroctrl.sim import LinearPlant

    pc = time.perf_counter
    steps = len(xs)
    fn, f_arr, i_arr = mpc._kernel, mpc._kF, getattr(mpc, "_kI", None)
    u_out = mpc.backend.u_out
    cmd = np.zeros(u_out.size) if hasattr(mpc, "_outs") else None  # the kernel writes u too
    plant = LinearPlant(model, disturbance=gust[:, None], disturbance_inputs=[1])

    def replay(driver: str, between=None):
        def go() -> np.ndarray:
            mpc.reset()
            plant.reset()
            ts = np.empty(steps)
            for k in range(steps):
                x = xs[k]
                if driver == "step":
                    t0 = pc()
                    u = mpc.step(x)
                    ts[k] = pc() - t0
                elif cmd is None:  # the previous implementation: fn(F, I, x)
                    t0 = pc()
                    fn(f_arr, i_arr, x)
                    ts[k] = pc() - t0
                    u = u_out.copy()
                elif i_arr is not None:  # fn(F, I, x, out)
                    t0 = pc()
                    fn(f_arr, i_arr, x, cmd)
                    ts[k] = pc() - t0
                    u = u_out.copy()
                else:  # fn(F, x, out): one packed buffer
                    t0 = pc()
                    fn(f_arr, x, cmd)
                    ts[k] = pc() - t0
                    u = u_out.copy()
                if between is not None:
                    between(k, u)
            return ts
        return go

    def loop_work(k, u, with_exact=False):  # what the benchmark's loop does between steps
        u = np.clip(np.asarray(u, float).reshape(-1), -u_max, u_max)
        if with_exact:
            exact(xs[k], ups[k])
        plant.step(u)

    out = {}
    for driver in ("step", "kernel"):
        tag = "" if driver == "step" else " [compiled call only]"
        out[f"replay{tag}"] = replay(driver)
        out[f"replay + plant{tag}"] = replay(driver, loop_work)
        out[f"replay + plant + exact{tag}"] = replay(
            driver, lambda k, u: loop_work(k, u, True))
    out["replay + exact"] = replay("step", lambda k, u: exact(xs[k], ups[k]))
    a = np.ascontiguousarray(model.A, float)
    b = np.ascontiguousarray(model.B, float)
    x_next = np.zeros(a.shape[0])

    def compiled_plant(k, u):
        _plant_update(a, b, xs[k], float(u[0]), float(gust[k]), x_next)
    out["replay + compiled plant"] = replay("step", compiled_plant)
    out["replay + compiled plant [compiled call only]"] = replay("kernel", compiled_plant)
    for kb in FLUSH_KB:
        buf = np.zeros(kb * 1024 // 8)

        def flush(k, u, buf=buf):
            buf += 1.0
        out[f"replay + flush {kb} kB"] = replay("step", flush)
    pages = np.zeros(TLB_PAGES * 512)  # one float written in each 4 kB page: the TLB, not data
    hit = np.arange(0, pages.size, 512)

    def tlb(k, u):
        pages[hit] += 1.0
    out[f"replay + {TLB_PAGES} pages touched"] = replay("step", tlb)
    out["closed loop (the benchmark's function)"] = lambda: bench.closed_loop(
        mpc.step, model, gust, exact, u_max, mpc.reset)["times"]
    return out


def pieces(mpc, x: np.ndarray, number: int = 20000) -> dict[str, float]:
    """Per-call cost (us, best of 5 loops of ``number``) of the Python parts of the lean step
    (the solve itself is timed in the replays: repeated at one state it would shift the
    working set every call)."""
    fn, f_arr, i_arr = mpc._kernel, mpc._kF, getattr(mpc, "_kI", None)
    u_out = mpc.backend.u_out
    rows = list(np.zeros((6 * number, u_out.size)))  # enough for every pop below
    env = {"mpc": mpc, "x": x, "fn": fn, "F": f_arr, "I": i_arr, "np": np, "u_out": u_out,
           "rows": rows,
           "pc": time.perf_counter, "shape": (x.size,), "c": mpc.counters, "info": mpc.info}
    stmts = {
        "np.asarray(x, dtype=float)": "np.asarray(x, dtype=float)",
        "shape check": "x.shape != shape",
        "two perf_counter calls": "pc(); pc()",
        "u_out.copy()": "u_out.copy()",
        "rows.pop() (a row of a block made beforehand)": "rows.pop()",
        "counters and info (6 attribute writes)": (
            "c.steps += 1; mpc.saturated = False; info.status = 0; info.iterations = 1; "
            "info.fallback = None; mpc._plan_age = 0"),
        "attribute reads of the lean path (12)": (
            "mpc.preview; mpc._lean; mpc._xshape; mpc._has_w; mpc._kernel; mpc._kF; mpc._kF; "
            "mpc.counters; mpc.info; mpc._plan_age; mpc._has_w; mpc._w_zero"),
    }
    out = {}
    for name, stmt in stmts.items():
        best = min(timeit.repeat(stmt, globals=env, number=number, repeat=5))
        out[name] = 1e6 * best / number
    mpc.reset()
    return out


def measure(rounds: int, steps: int, horizon: int) -> dict:
    """The variants round-robin in this process (raw per-step times, us) and the pieces.

    Parameters
    ----------
    rounds
        Runs of each variant (interleaved).
    steps
        Closed-loop steps of the benchmark's gust run.
    horizon
        MPC horizon.
    """
    import aeroctrl

    bench, model, gust, mpc, exact, u_max, xs, ups, work = _setup(horizon, steps, None)
    variants = _variants(bench, model, gust, mpc, exact, u_max, xs, ups)
    for go in variants.values():  # warm-up
        go()
    times = {name: [] for name in variants}
    gc.disable()
    try:
        for _ in range(rounds):
            for name, go in variants.items():
                times[name].append((1e6 * np.asarray(go())).tolist())
    finally:
        gc.enable()
    return {"package": aeroctrl.__file__, "times": times, "work": work,
            "pieces_us": pieces(mpc, xs[len(xs) // 2].copy())}


def _child(tree: str, rounds: int, steps: int, horizon: int) -> dict:
    """:func:`measure` in a child process running the checkout ``tree``."""
    import json
    import subprocess
    import sys
    import tempfile

    env = dict(os.environ, PYTHONPATH=tree, NUMBA_NUM_THREADS="1")
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "child.json"
        subprocess.run([sys.executable, str(Path(__file__).resolve()), "--child", str(out),
                        "--rounds", str(rounds), "--steps", str(steps), "--horizon",
                        str(horizon)], env=env, check=True, cwd=tree)
        return json.loads(out.read_text())


def _summary(times: dict[str, list[list[float]]], work: dict) -> dict:
    """Statistics per variant, and the medians by the work the steps did."""
    it = np.asarray(work["iterations"])
    ch = np.asarray(work["changes"])
    size = np.asarray(work["size"])
    primal = np.asarray(work["primal"])
    groups = {"empty working set": size == 0,
              "certified in the primal, no change": (ch == 0) & primal & (size > 0),
              "certified in the primal, 1-2 changes": (ch >= 1) & (ch <= 2) & primal,
              "certified in the primal, 3+ changes": (ch >= 3) & primal,
              "dual iteration": ~primal & (size > 0)}
    out = {"variants": {}, "by_work": {},
           "by_work_steps": {g: int(sel.sum()) for g, sel in groups.items()},
           "by_work_iterations_median": {g: float(np.median(it[sel])) if sel.any() else None
                                         for g, sel in groups.items()}}
    for name, rs in times.items():
        t = np.asarray(rs)  # (rounds, steps)
        out["variants"][name] = _stats(t.ravel())
        # each step at its fastest round: its work without preemption
        out["variants"][name]["fastest_round_p99"] = float(np.percentile(t.min(0), 99))
        out["by_work"][name] = {g: float(np.median(t[:, sel])) for g, sel in groups.items()
                                if sel.any()}
    fastest = np.asarray(times["closed loop (the benchmark's function)"]).min(0)
    out["closed_loop_slowest_at_fastest_round"] = [
        {"step": int(k), "us": float(fastest[k]), "iterations": int(it[k]),
         "primal": bool(primal[k]), "working_set": int(size[k]), "changes": int(ch[k])}
        for k in np.argsort(fastest)[::-1][:10]]
    return out


def main() -> None:
    """Run the variants (here, or alternating two checkouts) and write the JSON."""
    p = argparse.ArgumentParser()
    p.add_argument("--rounds", type=int, default=5)
    p.add_argument("--steps", type=int, default=551)
    p.add_argument("--horizon", type=int, default=60)
    p.add_argument("--before", default=None,
                   help="checkout of the previous implementation: alternate child processes")
    p.add_argument("--after", default=str(HERE.parent.parent))
    p.add_argument("--child", default=None, help=argparse.SUPPRESS)
    p.add_argument("--output", default=str(HERE / "results" / "mpc_tail.json"))
    args = p.parse_args()
    from aeroctrl.io import write_json_atomic

    if args.child:
        write_json_atomic(args.child, measure(args.rounds, args.steps, args.horizon))
        return
    load0 = os.getloadavg()
    if args.before is None:
        runs = {"current": [measure(args.rounds, args.steps, args.horizon)]}
    else:  # one round per child, alternating, so that both see the same load
        runs = {"before": [], "after": []}
        for _ in range(args.rounds):
            for which, tree in (("before", args.before), ("after", args.after)):
                runs[which].append(_child(tree, 1, args.steps, args.horizon))
    result = {"benchmark": "mpc_tail", "horizon": args.horizon, "steps": args.steps,
              "rounds": args.rounds, "load_average": {"start": load0, "end": os.getloadavg()}}
    for which, rs in runs.items():
        times = {name: [r for run in rs for r in run["times"][name]] for name in rs[0]["times"]}
        assert all(run["work"] == rs[0]["work"] for run in rs)
        result[which] = {"package": rs[0]["package"], **_summary(times, rs[0]["work"]),
                         "pieces_us": {k: float(np.median([run["pieces_us"][k] for run in rs]))
                                       for k in rs[0]["pieces_us"]}}
        result[which]["work"] = rs[0]["work"]
    write_json_atomic(args.output, result)
    print(f"load {result['load_average']}")
    for which in runs:
        r = result[which]
        print(which, r["package"])
        for name, s in r["variants"].items():
            print(f"  {name:45s} min {s['min']:6.2f} median {s['median']:6.2f} p99 "
                  f"{s['p99']:7.2f} max {s['max']:9.1f} us; fastest-round p99 "
                  f"{s['fastest_round_p99']:6.2f}")
        print("  steps by work:", r["by_work_steps"])
        print("  slowest closed-loop steps at their fastest round:",
              r["closed_loop_slowest_at_fastest_round"][:5])
        for name, g in r["by_work"].items():
            print(f"  {name}: " + ", ".join(f"{k} {v:.2f}" for k, v in g.items()))
        for name, v in r["pieces_us"].items():
            print(f"  piece {name:44s} {v:6.3f} us")
    print("wrote", args.output)


if __name__ == "__main__":
    main()
