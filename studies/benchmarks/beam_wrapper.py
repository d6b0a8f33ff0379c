"""The Python wrapper of the compiled beam Newton step (``band_step._newton_step_band``) against
the code before (main's ``aeroctrl.beam.dynamic._newton_step_band``), per call, in one run.

Case: models/goland_gla.toml (8 x 20 lattice, 5-chord wake, 10 three-noded elements = 120
DOFs, clamped, dt = 1.633 ms, 0.5 % Newmark damping, the strong fast coupling with the shared
beam matrix, 1 thread).  The plant is stepped ``--warm`` steps, then the arguments of the
wrapper's calls of the next ``--steps`` steps are recorded (two per step: the second FSI
sub-iteration starts from the first one's factors).  Both implementations then replay them,
alternating block by block (``--rounds``), each pair of calls of a step with a fresh
:class:`~aeroctrl.beam.dynamic.SharedTangent`:

* ``python``: ``newton_band`` replaced in both by a stub returning the recorded call's results,
  so the time is the Python around the compiled call (the stub's own call is in both);
* ``call``: the real ``newton_band``, the whole wrapper per call;
* ``boundary``: a compiled function with ``newton_band``'s argument list that only allocates
  and returns results of the same types and shapes (the cost of crossing into Numba and back,
  the same in both: what the model's constant arguments packed once do not change).

The code before is main's ``aeroctrl/beam/dynamic.py`` (``git show REV:...``, ``--before``)
imported under another name, on this checkout's kernels.  Every replayed call's residual
history and state must equal between the two (bit for bit).  Writes ``--output`` (default
``results/beam_wrapper.json``).  Run::

    python studies/benchmarks/beam_wrapper.py [--before main] [--rounds 5]
"""

from __future__ import annotations

import argparse
import importlib.util
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]


def _stats(x: list[float]) -> dict:
    a = np.asarray(x, dtype=float)
    return {"min": float(a.min()), "median": float(np.median(a)),
            "p99": float(np.percentile(a, 99)), "max": float(a.max()), "unit": "us",
            "n": int(a.size)}


def _before(rev: str):
    """Main's dynamic.py as module ``aeroctrl.beam._dynamic_before`` (this checkout's kernels)."""
    src = subprocess.run(["git", "-C", str(ROOT), "show", f"{rev}:aeroctrl/beam/dynamic.py"],
                         check=True, capture_output=True, text=True).stdout
    spec = importlib.util.spec_from_loader("aeroctrl.beam._dynamic_before", loader=None)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # (its dataclasses look their module up)
    exec(compile(src, f"{rev}:aeroctrl/beam/dynamic.py", "exec"), module.__dict__)
    return module


def record(steps: int, warm: int) -> list[tuple]:
    """The arguments of the wrapper's calls of ``steps`` plant steps after ``warm``."""
    from aeroctrl import load_case
    from aeroctrl.beam import dynamic
    from aeroctrl.coupling import NonlinearPlant, PlantSettings

    case = load_case(ROOT / "models" / "goland_gla.toml", {"aero.wake_chords": 5.0})
    plant = NonlinearPlant.from_case(case, PlantSettings(
        newmark_damping=0.005, threads=1, coupling="strong"))
    for _ in range(warm):
        plant.step()
    real = dynamic._newton_step_band
    calls: list[tuple] = []

    def spy(*args):
        calls.append(args)
        return real(*args)

    dynamic._newton_step_band = spy
    try:
        for _ in range(steps):
            plant.step()
    finally:
        dynamic._newton_step_band = real
    return calls


def _pairs(calls: list[tuple]) -> list[list[tuple]]:
    """The calls grouped by step (those from one state share its tangent)."""
    out: list[list[tuple]] = []
    for c in calls:
        if out and out[-1][0][1] is c[1]:
            out[-1].append(c)
        else:
            out.append([c])
    return out


def _run(fn, groups, new: bool, samples: list[float] | None):
    """Each group's calls with a fresh tangent; per-call times appended to ``samples``."""
    from aeroctrl.beam.band_step import SharedTangent

    results = []
    for group in groups:
        tan = SharedTangent()
        for c in group:
            args = list(c)
            args[14] = tan if c[14] is not None else None
            if not new:
                args = args[:16]  # the code before takes no model constants
            t0 = time.perf_counter()
            res = fn(*args)
            dt = time.perf_counter() - t0
            if samples is not None:
                samples.append(dt * 1e6)
            results.append(res)
    return results


def _stub(results: list):
    """A stand-in for ``newton_band`` returning ``results`` in turn."""
    it = iter(results)
    return lambda *args: next(it)


def boundary(call: tuple, reps: int) -> dict:
    """Per call (us): a compiled function with ``newton_band``'s arguments and result types."""
    from numba import njit

    from aeroctrl.beam import band_newton

    @njit
    def same_io(conn, node_dof, ndof, kl, ku, pos0, crv0, vel0, crvr0, acc0, crva0, g, nk,
                dnk, wk, stiff, gamma0, kappa0, nm, wm, mass, cg, inertia, lumped_node,
                lumped_mass, lumped_cg, lumped_inertia, dead, follower, inertia_mode, dt, h2,
                ck, cc, c_vel, c_pos, offset, use_offset, tolerance, abs_tolerance, floor,
                max_iterations, shared_lu, shared_piv, use_shared):
        nn = pos0.shape[0]
        return (0, 3, np.zeros(max_iterations + 1), 0, np.empty((nn, 3)), np.empty((nn, 3)),
                np.empty((nn, 3)), np.empty((nn, 3)), acc0.copy(), crva0.copy(),
                np.zeros((ndof, 2 * kl + ku + 1)), np.zeros(ndof, dtype=np.int32), True)

    captured = []
    real = band_newton.newton_band

    def spy(*args):
        captured.append(args)
        return real(*args)

    from aeroctrl.beam import band_step
    band_step.newton_band = spy
    try:
        band_step._newton_step_band(*call[:14], None, *call[15:])
    finally:
        band_step.newton_band = real
    args = captured[0]
    same_io(*args)
    t = []
    for _ in range(reps):
        t0 = time.perf_counter()
        same_io(*args)
        t.append((time.perf_counter() - t0) * 1e6)
    return _stats(t)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--before", default="main")
    p.add_argument("--warm", type=int, default=30)
    p.add_argument("--steps", type=int, default=50)
    p.add_argument("--rounds", type=int, default=5)
    p.add_argument("--replays", type=int, default=20)
    p.add_argument("--output", type=Path, default=HERE / "results" / "beam_wrapper.json")
    a = p.parse_args()
    from aeroctrl.beam import band_step
    from aeroctrl.coupling.threads import limited_threads
    from aeroctrl.io import write_json_atomic

    old = _before(a.before)
    with limited_threads(1):
        calls = record(a.steps, a.warm)
        groups = _pairs(calls)
        impls = {"before": (old._newton_step_band, False),
                 "this": (band_step._newton_step_band, True)}
        ref = {k: _run(fn, groups, new, None) for k, (fn, new) in impls.items()}  # warm-up
        same = all(x[1] == y[1] and x[0].time == y[0].time and all(
            np.array_equal(getattr(x[0], f), getattr(y[0], f))
            for f in ("positions", "crv", "velocities", "crv_rates", "accelerations",
                      "crv_accelerations")) for x, y in zip(ref["before"], ref["this"],
                                                            strict=True))
        real = band_step.newton_band
        samples = {k: {"python": [], "call": []} for k in impls}
        for r in range(a.rounds):
            order = list(impls) if r % 2 == 0 else list(impls)[::-1]
            for k in order:
                fn, new = impls[k]
                for _ in range(a.replays):
                    _run(fn, groups, new, samples[k]["call"])
            # the stub: each call's recorded results (from a real replay of this round)
            for k in order:
                fn, new = impls[k]
                rec: list = []

                def keep(*args, _rec=rec):
                    res = real(*args)
                    _rec.append(res)
                    return res

                module = old if k == "before" else band_step
                module.newton_band = keep
                try:
                    _run(fn, groups, new, None)
                finally:
                    module.newton_band = real
                for _ in range(a.replays):
                    module.newton_band = _stub(rec)
                    try:
                        _run(fn, groups, new, samples[k]["python"])
                    finally:
                        module.newton_band = real
        bnd = boundary(calls[0], 20000)
    out = {"calls": len(calls), "steps": a.steps, "rounds": a.rounds, "replays": a.replays,
           "bit_identical": bool(same), "boundary": bnd,
           **{k: {m: _stats(v) for m, v in s.items()} for k, s in samples.items()}}
    out["median_ratio"] = {m: out["before"][m]["median"] / out["this"][m]["median"]
                           for m in ("python", "call")}
    write_json_atomic(a.output, out)
    for k in impls:
        for m in ("python", "call"):
            s = out[k][m]
            print(f"{k:6s} {m:6s} {s['min']:8.2f} {s['median']:8.2f} {s['p99']:8.2f} "
                  f"{s['max']:8.2f} us")
    print("boundary", {k: round(v, 2) for k, v in bnd.items() if k != "unit"})
    print("median ratio before/this", out["median_ratio"], "bit-identical", same)


if __name__ == "__main__":
    main()
