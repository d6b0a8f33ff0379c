"""The fast MPC's lean path, before and after, in one run: where a closed-loop step's time goes.

Runs :func:`profile` in child processes that alternate between two checkouts (``--before DIR``,
e.g. a worktree of the previous commit, with its own Numba cache; ``--after DIR``, default
this checkout), ``--rounds`` times each, so both see the same machine load. Per case (H = 10,
60, 100; box only and with ``|du| <= 100 deg/s dt``) and over the benchmark's closed loop
(states recorded once, replayed; 551 steps, GC off) it times:

* ``step``: the Python call ``u = mpc.step(x)`` (what a user pays);
* ``kernel``: the compiled call(s) alone as ``mpc.step`` makes them (before: the state copied
  into ``theta`` by NumPy, then the typed entry point; after: one typed entry point that copies
  the state itself);
* ``call``: the typed entry point of a trivial Numba function with the same argument types
  (the fixed price of one compiled call from Python: unboxing the arrays);
* ``timer``: two ``perf_counter`` calls (the measurement's own cost).

``step - kernel`` is the Python wrapper's overhead, ``kernel - call`` the kernel's arithmetic.
Writes ``results/mpc_lean.json``. Run::

    git archive REV aeroctrl | tar -x -C /tmp/before   # the previous implementation
    python studies/benchmarks/mpc_lean_ab.py --before /tmp/before [--rounds 3]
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
CASES = ((10, None), (10, 100.0), (60, None), (60, 100.0), (100, None), (100, 100.0))
KINDS = ("step", "kernel", "call", "timer")


def profile(steps: int = 551, repeats: int = 3) -> dict:
    """Per-step times (us) of the current ``aeroctrl`` on :data:`CASES` (see the module).

    Parameters
    ----------
    steps
        Closed-loop steps of the benchmark's gust run.
    repeats
        Replays of the recorded states per kind.

    Returns
    -------
    dict
        ``{case: {kind: [times in us]}}``.
    """
    import gc

    from numba import njit, typeof

    from aeroctrl.benchmarks import mpc as bench
    from aeroctrl.control import MPC
    from aeroctrl.sim import LinearPlant

    @njit
    def trivial2(f, i):
        return i[0]

    @njit
    def trivial3(f, i, x):
        return i[0]

    @njit
    def trivial4(f, i, x, out):
        return i[0]

    @njit
    def trivial3p(f, x, out):
        return f.size

    model = bench.case_model()
    gust = bench._gust(model, steps)
    out = {}
    pc = time.perf_counter
    for h, rate in CASES:
        mpc = MPC(model, Q=1.0, R=1.0, H=h, u_max=np.radians(10.0), disturbance_inputs=[1],
                  rate_max=None if rate is None else np.radians(rate))
        plant = LinearPlant(model, disturbance=gust[:, None], disturbance_inputs=[1])
        plant.reset()
        xs = []
        for _ in range(steps):
            x = plant.state.copy()
            xs.append(x)
            plant.step(mpc.step(x))
        one_call = hasattr(mpc, "_kF")  # after: fast_qp_step(F, I, x)
        four = hasattr(mpc, "_outs")  # later: fast_qp_step(F, I, x, out), out the command
        packed = one_call and not hasattr(mpc, "_kI")  # latest: fast_qp_step(F, x, out)
        tail = (np.zeros(mpc.model.m),) if four else ()
        fn = mpc._kernel
        args = ((mpc._kF,) if packed else (mpc._kF, mpc._kI)) if one_call else mpc._kernel_args
        th, sx = mpc.backend.theta, mpc._lay.x
        extra = (xs[0],) if one_call else ()
        sig = tuple(typeof(a) for a in args + extra)
        if one_call:  # as step_entry_point types it: a 1-D float64 state of any stride
            from numba import types

            sig = sig[:len(args)] + (types.Array(types.float64, 1, "A"),) * (2 if four else 1)
        trivial = (trivial3p if packed else trivial4 if four else trivial3 if one_call
                   else trivial2)
        trivial.compile(sig)
        triv = trivial.overloads[sig].entry_point
        res = {k: [] for k in KINDS}
        gc.disable()
        try:
            for _ in range(repeats):
                for kind in KINDS:
                    mpc.reset()
                    ts = np.empty(steps)
                    for k in range(steps):
                        x = xs[k]
                        if kind == "step":
                            t0 = pc()
                            mpc.step(x)
                        elif kind == "kernel" and packed:
                            t0 = pc()
                            fn(args[0], x, *tail)
                        elif kind == "kernel" and one_call:
                            t0 = pc()
                            fn(args[0], args[1], x, *tail)
                        elif kind == "kernel":
                            t0 = pc()
                            th[sx] = x
                            fn(*args)
                        elif kind == "call":
                            t0 = pc()
                            triv(*args, *((x,) if one_call else ()), *tail)
                        else:
                            t0 = pc()
                        ts[k] = pc() - t0
                    res[kind].extend((ts * 1e6).tolist())
        finally:
            gc.enable()
        out[f"H = {h}, {'box' if rate is None else f'rate {rate:g} deg/s'}"] = res
    return out


def _child(tree: str, cache: str | None) -> dict:
    env = dict(os.environ, PYTHONPATH=tree, NUMBA_NUM_THREADS="1")
    if cache:
        env["NUMBA_CACHE_DIR"] = cache
    code = (f"import json, sys; sys.path.insert(0, {str(HERE)!r}); import aeroctrl; "
            "from mpc_lean_ab import profile; "
            "print('RESULT' + json.dumps({'tree': aeroctrl.__file__, **profile()}))")
    # run in the checkout (``-c`` puts the working directory first on sys.path)
    text = subprocess.run([sys.executable, "-c", code], env=env, check=True, text=True,
                          capture_output=True, cwd=tree).stdout
    return json.loads(text.split("RESULT", 1)[1])


def main() -> None:
    """Alternate the two checkouts and write ``results/mpc_lean.json``."""
    p = argparse.ArgumentParser()
    p.add_argument("--before", required=True, help="checkout of the previous implementation")
    p.add_argument("--before-cache", default=None, help="NUMBA_CACHE_DIR for it")
    p.add_argument("--after", default=str(HERE.parent.parent))
    p.add_argument("--rounds", type=int, default=3)
    args = p.parse_args()
    load0 = os.getloadavg()
    _child(args.before, args.before_cache)  # compile / load the caches first
    _child(args.after, None)
    runs: dict[str, list[dict]] = {"before": [], "after": []}
    for _ in range(args.rounds):
        runs["before"].append(_child(args.before, args.before_cache))
        runs["after"].append(_child(args.after, None))
    result = {"benchmark": "mpc_lean", "rounds": args.rounds,
              "load_average": {"start": load0, "end": os.getloadavg()}, "cases": {}}
    for which, rs in runs.items():
        result[f"{which}_package"] = rs[0].pop("tree")
        for r in rs[1:]:
            r.pop("tree")
    for case in runs["after"][0]:
        row = {}
        for which, rs in runs.items():
            for kind in KINDS:
                t = np.concatenate([r[case][kind] for r in rs])
                row[f"{which} {kind}"] = {"min": float(t.min()), "median": float(np.median(t)),
                                          "p99": float(np.percentile(t, 99)),
                                          "max": float(t.max())}
        result["cases"][case] = row
    path = HERE / "results" / "mpc_lean.json"
    path.write_text(json.dumps(result, indent=1))
    for case, row in result["cases"].items():
        print(case)
        for which in runs:
            print(f"  {which:6s} " + "  ".join(
                f"{k} {row[f'{which} {k}']['median']:.2f}/{row[f'{which} {k}']['p99']:.1f}"
                for k in KINDS))
    print("load", result["load_average"], "wrote", path)


if __name__ == "__main__":
    main()
