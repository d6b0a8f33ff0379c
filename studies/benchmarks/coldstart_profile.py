"""The cold start's compile profile: per warm-up part and per kernel, from an empty cache.

Four measurements, each in fresh processes sharing one ``NUMBA_CACHE_DIR`` (make it empty)::

    NUMBA_CACHE_DIR=$(mktemp -d) python studies/benchmarks/coldstart_profile.py parts \
        beam_dense,aero,control,rotations,coupling --label before --out profile.json
    NUMBA_CACHE_DIR=<the same> AEROCTRL_CACHE=$(mktemp -d) \
        python studies/benchmarks/coldstart_profile.py demo --label before --out profile.json
    NUMBA_CACHE_DIR=$(mktemp -d) python studies/benchmarks/coldstart_profile.py serial \
        --label before --out profile.json
    NUMBA_CACHE_DIR=$(mktemp -d) python studies/benchmarks/coldstart_profile.py parallel \
        [parts] -j 2 --label before --out profile.json

``parts`` runs the parts one after another, each in its own process, in the given order (the
order must respect :data:`aeroctrl.workflows.warmup.AFTER`, so that a part loads what an earlier
one compiled, as in the parallel warm-up), and records per part the process CPU, the compile
CPU, and per kernel (``module.qualname`` and argument types) the compilations and their
exclusive / inclusive thread CPU; ``entry_points`` lists every specialisation of every
dispatcher the part's process holds afterwards (compiled or loaded), from which the kernels a
part compiles that the demo never calls are found. ``demo`` then runs the GLA demo's
computation in one process on that cache (an empty model cache, so that the models are built)
and records what it compiles there (nothing, if the warm-up is complete) and the entry points it
uses. ``serial`` compiles a ``parallel=False`` twin of every ``prange`` kernel that the given
parts (default ``aero``) compile, for the argument types they gave it, and the original again,
each afresh (no cache), to price parfor lowering. ``parallel`` runs the parts as the warm-up
does (child processes, ``AFTER``), each child recording its compilations, and lists what two
parts both compiled.

Times are the compiling thread's CPU (:func:`time.thread_time`); a kernel's inclusive time
contains the compilations it triggers, its exclusive time does not.
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Any


class _Recorder:
    """Listener of ``numba:compile`` events: exclusive / inclusive CPU per specialisation."""

    def __init__(self) -> None:
        self.stack: list[list[float]] = []
        self.rows: dict[str, dict[str, Any]] = {}
        self.top: list[dict[str, Any]] = []

    def listener(self) -> Any:
        from numba.core import event

        rec = self

        class _Listener(event.Listener):
            def on_start(self, ev: Any) -> None:
                rec.stack.append([time.thread_time(), 0.0])

            def on_end(self, ev: Any) -> None:
                t0, children = rec.stack.pop()
                dt = time.thread_time() - t0
                if rec.stack:
                    rec.stack[-1][1] += dt
                func = ev.data["dispatcher"].py_func
                key = f"{func.__module__}.{func.__qualname__}{tuple(ev.data['args'])}"
                row = rec.rows.setdefault(key, {"compilations": 0, "exclusive_cpu_s": 0.0,
                                                "inclusive_cpu_s": 0.0})
                row["compilations"] += 1
                row["exclusive_cpu_s"] += dt - children
                row["inclusive_cpu_s"] += dt
                if not rec.stack:
                    rec.top.append({"kernel": key, "inclusive_cpu_s": round(dt, 3)})

        return _Listener()

    def summary(self) -> dict[str, Any]:
        ranked = sorted(self.rows.items(), key=lambda kv: -kv[1]["exclusive_cpu_s"])
        return {"compile_cpu_s": round(sum(r["exclusive_cpu_s"] for r in self.rows.values()), 3),
                "specialisations": len(self.rows),
                "kernels": {k: {kk: round(v, 3) if isinstance(v, float) else v
                                for kk, v in r.items()} for k, r in ranked},
                "top_level": self.top}


def entry_points() -> dict[str, list[str]]:
    """Every specialisation of every aeroctrl dispatcher alive in this process.

    Returns
    -------
    dict
        ``"module.qualname"`` -> argument types (strings), compiled or loaded from the cache.
    """
    from numba.core.registry import CPUDispatcher

    out: dict[str, list[str]] = {}
    for obj in gc.get_objects():
        if isinstance(obj, CPUDispatcher) and obj.signatures:
            f = obj.py_func
            if f.__module__.startswith("aeroctrl"):
                out.setdefault(f"{f.__module__}.{f.__qualname__}", []).extend(
                    str(s) for s in obj.signatures)
    return {k: sorted(v) for k, v in sorted(out.items())}


def cache_loads() -> dict[str, list[str]]:
    """Every specialisation this process loaded from Numba's on-disk cache (cache hits).

    Returns
    -------
    dict
        ``"module.qualname"`` -> argument types (strings) of each hit: a kernel another part
        compiled, which this part would compile itself if it ran while that part did.
    """
    from numba.core.registry import CPUDispatcher

    out: dict[str, list[str]] = {}
    for obj in gc.get_objects():
        if isinstance(obj, CPUDispatcher) and obj._cache_hits:
            f = obj.py_func
            out.setdefault(f"{f.__module__}.{f.__qualname__}", []).extend(
                str(s) for s in obj._cache_hits)
    return {k: sorted(v) for k, v in sorted(out.items())}


def profile_part(part: str) -> dict[str, Any]:
    """Run one warm-up part in this process, recording every compilation.

    Parameters
    ----------
    part
        A key of :data:`aeroctrl.workflows.warmup.PARTS`.

    Returns
    -------
    dict
        ``process_cpu_s``, ``wall_s`` (s), :meth:`_Recorder.summary`, ``entry_points``.
    """
    from numba.core import event

    from aeroctrl.workflows.warmup import PARTS

    rec = _Recorder()
    c0, w0 = time.process_time(), time.perf_counter()
    with event.install_listener("numba:compile", rec.listener()):
        PARTS[part]()
    out = {"part": part, "process_cpu_s": round(time.process_time() - c0, 3),
           "wall_s": round(time.perf_counter() - w0, 3), "load_average_1min": os.getloadavg()[0]}
    out.update(rec.summary())
    out["entry_points"] = entry_points()
    out["cache_loads"] = cache_loads()
    return out


def profile_demo(quick: bool = False) -> dict[str, Any]:
    """Run the GLA demo's computation in this process on the cache as it is.

    Parameters
    ----------
    quick
        ``aeroctrl demo --quick``'s discretisation.

    Returns
    -------
    dict
        ``process_cpu_s``, ``wall_s``, ``stages_s``, what it compiled
        (:meth:`_Recorder.summary`) and ``entry_points``.
    """
    import tempfile

    from numba.core import event

    from aeroctrl.workflows import demos

    rec = _Recorder()
    stages: dict[str, float] = {}
    c0, w0 = time.process_time(), time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp, \
            event.install_listener("numba:compile", rec.listener()):
        demos._gla_demo(Path(tmp), quick, False, None, stages)
    out = {"process_cpu_s": round(time.process_time() - c0, 3),
           "wall_s": round(time.perf_counter() - w0, 3), "quick": quick,
           "stages_s": {k: round(v, 3) for k, v in stages.items()},
           "load_average_1min": os.getloadavg()[0]}
    out.update(rec.summary())
    out["entry_points"] = entry_points()
    return out


def profile_serial_twins(parts: list[str]) -> dict[str, Any]:
    """Compile every ``prange`` kernel and a ``parallel=False`` twin of it, no cache.

    The argument types are those the warm-up ``parts`` give the kernel (they run first, loading
    from or filling the cache); each kernel and its twin are then compiled afresh from their
    Python source, the twin first, with the same options otherwise.

    Parameters
    ----------
    parts
        Keys of :data:`aeroctrl.workflows.warmup.PARTS`.

    Returns
    -------
    dict
        Per kernel: ``signatures`` and the inclusive compile CPU (s) of ``parallel`` and
        ``serial``.
    """
    import importlib

    import numba
    from numba.core.registry import CPUDispatcher

    from aeroctrl.workflows.warmup import KERNEL_MODULES, warm_up

    warm_up(parts)
    out: dict[str, Any] = {}
    for mod_name in KERNEL_MODULES:
        mod = importlib.import_module(mod_name)
        for attr, disp in sorted(vars(mod).items()):
            if not (isinstance(disp, CPUDispatcher) and disp.py_func.__module__ == mod_name
                    and disp.targetoptions.get("parallel") and disp.signatures):
                continue
            row: dict[str, Any] = {"signatures": [str(s) for s in disp.signatures]}
            for label, parallel in (("serial", False), ("parallel", True)):
                opts = {k: v for k, v in disp.targetoptions.items()
                        if k not in ("parallel", "cache", "nopython", "boundscheck")}
                twin = numba.njit(parallel=parallel, cache=False, **opts)(disp.py_func)
                t0 = time.thread_time()
                for sig in disp.signatures:
                    twin.compile(sig)
                row[f"{label}_cpu_s"] = round(time.thread_time() - t0, 3)
            out[f"{mod_name}.{attr}"] = row
    return {"kernels": out, "load_average_1min": os.getloadavg()[0],
            "parallel_cpu_s": round(sum(r["parallel_cpu_s"] for r in out.values()), 3),
            "serial_cpu_s": round(sum(r["serial_cpu_s"] for r in out.values()), 3)}


def _child(mode: str, arg: str) -> dict[str, Any]:
    """Run a measurement in a fresh interpreter (same environment) and return its JSON."""
    cmd = [sys.executable, __file__, "--child", mode, arg]
    res = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if res.returncode != 0:
        raise RuntimeError(f"{mode} {arg}: exit {res.returncode}\n{res.stderr[-3000:]}")
    return json.loads(res.stdout.strip().splitlines()[-1])


def profile_parallel(parts: list[str], processes: int) -> dict[str, Any]:
    """Run ``parts`` as :func:`aeroctrl.workflows.warmup.warm_up` does with ``processes``
    children (the same policy: in the order of ``PARTS``, a part starts when a process is free
    and the parts of ``AFTER`` it needs have finished), each child recording its compilations.

    Parameters
    ----------
    parts
        Keys of :data:`aeroctrl.workflows.warmup.PARTS`.
    processes
        Child processes at a time.

    Returns
    -------
    dict
        ``wall_s``, ``parts`` (per part: ``start_s``, ``end_s``, ``process_cpu_s``,
        ``compile_cpu_s``), ``duplicates`` (specialisations compiled in more than one part:
        the parts and the exclusive CPU of each compilation) and ``duplicate_cpu_s`` (the CPU
        of all but the first compilation of each).
    """
    from aeroctrl.workflows.warmup import AFTER, PARTS

    names = [p for p in PARTS if p in set(parts)]
    pending, running, done = list(names), {}, {}
    t0 = time.perf_counter()
    load0 = os.getloadavg()[0]
    while pending or running:
        for name in list(pending):
            if len(running) >= processes:
                break
            if all(d in done or d not in names for d in AFTER.get(name, ())):
                pending.remove(name)
                cmd = [sys.executable, __file__, "--child", "part", name]
                running[name] = (subprocess.Popen(cmd, stdout=subprocess.PIPE,
                                                  stderr=subprocess.PIPE, text=True),
                                 time.perf_counter() - t0)
        time.sleep(0.05)
        for name, (proc, start) in list(running.items()):
            if proc.poll() is None:
                continue
            stdout, stderr = proc.communicate()
            if proc.returncode != 0:
                raise RuntimeError(f"{name}: exit {proc.returncode}\n{stderr[-3000:]}")
            del running[name]
            done[name] = json.loads(stdout.strip().splitlines()[-1])
            done[name].update(start_s=round(start, 2),
                              end_s=round(time.perf_counter() - t0, 2))
    compiled: dict[str, list[tuple[str, float]]] = {}
    for name, r in done.items():
        for key, row in r["kernels"].items():
            compiled.setdefault(key, []).append((name, row["exclusive_cpu_s"]))
    # closures of one factory (the beam's element kernels) share a name but are distinct
    # functions (different closure constants): not counted as compiled twice
    dup = {k: v for k, v in compiled.items() if len(v) > 1 and "<locals>" not in k}
    return {"processes": processes, "wall_s": round(time.perf_counter() - t0, 2),
            "load_average_1min": [load0, os.getloadavg()[0]],
            "total_process_cpu_s": round(sum(r["process_cpu_s"] for r in done.values()), 2),
            "parts": {n: {k: done[n][k] for k in ("start_s", "end_s", "process_cpu_s",
                                                  "compile_cpu_s", "specialisations")}
                      for n in names},
            "duplicates": dict(sorted(dup.items(), key=lambda kv: -sum(c for _, c in kv[1]))),
            "duplicate_cpu_s": round(sum(sum(c for _, c in v) - max(c for _, c in v)
                                         for v in dup.values()), 2),
            "part_details": done}


def main(argv: list[str] | None = None) -> None:
    """Command line: ``parts``, ``demo`` or ``serial``, merged into ``--out`` under
    ``--label``."""
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["--child"]:
        mode, arg = argv[1], argv[2]
        result = (profile_part(arg) if mode == "part" else
                  profile_demo(arg == "quick") if mode == "demo" else
                  profile_serial_twins(arg.split(",")))
        print(json.dumps(result))
        return
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("mode", choices=("parts", "parallel", "demo", "serial"))
    ap.add_argument("-j", "--processes", type=int, default=2, help="parallel: processes")
    ap.add_argument("parts", nargs="?", default="",
                    help="parts: comma-separated, in an order respecting AFTER")
    ap.add_argument("--quick", action="store_true", help="demo: the --quick discretisation")
    ap.add_argument("--label", required=True)
    ap.add_argument("--out", type=Path, required=True)
    args = ap.parse_args(argv)
    from aeroctrl.io.files import write_json_atomic

    if args.mode == "parts":
        result: dict[str, Any] = {}
        for part in args.parts.split(","):
            result[part] = _child("part", part)
            r = result[part]
            print(f"{part}: process {r['process_cpu_s']:.1f} s CPU, compile "
                  f"{r['compile_cpu_s']:.1f} s, {r['specialisations']} specialisations",
                  flush=True)
        result["total_process_cpu_s"] = round(sum(r["process_cpu_s"] for r in result.values()),
                                              3)
    elif args.mode == "parallel":
        from aeroctrl.workflows.warmup import PARTS

        result = profile_parallel(args.parts.split(",") if args.parts else list(PARTS),
                                  args.processes)
        for name, r in result["parts"].items():
            print(f"{name}: {r['start_s']:.0f}-{r['end_s']:.0f} s, process {r['process_cpu_s']:.1f}"
                  f" s CPU, compile {r['compile_cpu_s']:.1f} s", flush=True)
        print(f"wall {result['wall_s']:.0f} s, CPU {result['total_process_cpu_s']:.1f} s, "
              f"compiled twice: {len(result['duplicates'])} specialisations, "
              f"{result['duplicate_cpu_s']:.1f} s CPU")
    elif args.mode == "demo":
        result = _child("demo", "quick" if args.quick else "full")
        print(f"demo: {result['process_cpu_s']:.1f} s CPU, compiled "
              f"{result['specialisations']} specialisations ({result['compile_cpu_s']:.1f} s)")
    else:
        result = _child("serial", args.parts or "aero")
        print(f"prange kernels: parallel {result['parallel_cpu_s']:.1f} s, serial twins "
              f"{result['serial_cpu_s']:.1f} s compile CPU")
    data = json.loads(args.out.read_text()) if args.out.exists() else {}
    data.setdefault(args.mode, {})[args.label] = result
    write_json_atomic(args.out, data, indent=1)


if __name__ == "__main__":
    main()
