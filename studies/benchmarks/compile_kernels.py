"""Per-kernel Numba compile CPU of one warm-up part, compiled from an empty cache.

Run one part at a time (the machine is shared)::

    NUMBA_CACHE_DIR=$(mktemp -d) python studies/benchmarks/compile_kernels.py beam_dense \
        --label after --out studies/benchmarks/results/compile_beam_dense.json

Every ``"numba:compile"`` event is timed with the compiling thread's CPU clock; a kernel's
*inclusive* time contains the compilations it triggers (its callees), its *exclusive* time does
not (but does contain LLVM's re-optimisation of the callees' code linked into its module).
``signatures`` is the number of specialisations the kernel has after the part (``--signatures``
lists every specialisation of every kernel). The result is merged into ``--out`` under
``--label`` (the file is rewritten atomically).

``--parallel N`` instead runs the comma-separated parts as :func:`warm_up` runs them for the
demo (``N`` child processes, :data:`~aeroctrl.workflows.warmup.AFTER` respected), recording the
CPU seconds of each part's process and the whole (its per-kernel times are not visible there)::

    NUMBA_CACHE_DIR=$(mktemp -d) python studies/benchmarks/compile_kernels.py \
        beam_dense,aero,control,rotations,coupling --parallel 2 --label after --out ...
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path
from typing import Any


def measure(part: str, top: int = 10, signatures: bool = False) -> dict[str, Any]:
    """Compile ``part`` of :func:`aeroctrl.workflows.warmup.warm_up` and time each kernel.

    Parameters
    ----------
    part
        A key of :data:`aeroctrl.workflows.warmup.PARTS`.
    top
        Number of kernels to report, by exclusive compile CPU.
    signatures
        Also list every specialisation of every kernel after the part (``all_signatures``:
        ``"module.kernel"`` -> argument types), to find duplicates from inconsistent argument
        types.

    Returns
    -------
    dict
        ``process_cpu_s``, ``wall_s``, ``compile_cpu_s`` (sum of exclusive times, s),
        ``kernels`` (distinct kernels compiled) and ``top``: rows of ``kernel``,
        ``compilations``, ``signatures``, ``exclusive_cpu_s``, ``inclusive_cpu_s``.
    """
    from numba.core import event

    from aeroctrl.workflows.warmup import warm_up

    stack: list[list[float]] = []
    rows: dict[str, list[float]] = {}
    dispatchers: dict[str, Any] = {}

    class _Listener(event.Listener):
        def on_start(self, ev: Any) -> None:
            stack.append([time.thread_time(), 0.0])

        def on_end(self, ev: Any) -> None:
            t0, children = stack.pop()
            dt = time.thread_time() - t0
            if stack:
                stack[-1][1] += dt
            disp = ev.data["dispatcher"]
            func = disp.py_func
            name = f"{func.__module__}.{func.__qualname__}"
            row = rows.setdefault(name, [0, 0.0, 0.0])
            row[0] += 1
            row[1] += dt - children
            row[2] += dt
            dispatchers[name] = disp

    c0, w0 = time.process_time(), time.perf_counter()
    with event.install_listener("numba:compile", _Listener()):
        warm_up([part])
    ranked = sorted(rows.items(), key=lambda kv: -kv[1][1])
    out = {
        "part": part, "process_cpu_s": round(time.process_time() - c0, 2),
        "wall_s": round(time.perf_counter() - w0, 2),
        "compile_cpu_s": round(sum(r[1] for r in rows.values()), 2), "kernels": len(rows),
        "load_average_1min": os.getloadavg()[0],
        "top": [{"kernel": k, "compilations": int(r[0]),
                 "signatures": len(dispatchers[k].signatures),
                 "exclusive_cpu_s": round(r[1], 2), "inclusive_cpu_s": round(r[2], 2)}
                for k, r in ranked[:top]],
    }
    if signatures:
        from aeroctrl.workflows.warmup import kernel_signatures

        out["all_signatures"] = {k: [str(s) for s in d.signatures]
                                 for k, d in sorted(dispatchers.items())}
        out["all_signatures"].update({k: v for k, v in kernel_signatures().items()
                                      if k not in out["all_signatures"]})
    return out


def measure_parallel(parts: list[str], processes: int) -> dict[str, Any]:
    """Run ``parts`` in ``processes`` child processes from an empty cache.

    Parameters
    ----------
    parts
        Keys of :data:`aeroctrl.workflows.warmup.PARTS`.
    processes
        Child processes.

    Returns
    -------
    dict
        ``parts_cpu_s`` and ``parts_wall_s`` (per part, s), ``cpu_s`` and ``wall_s`` (the
        whole, this process and its children), ``processes``, ``load_average_1min`` (at the
        start and the end).
    """
    from aeroctrl.workflows.warmup import warm_up

    load0 = os.getloadavg()[0]
    cpu: dict[str, float] = {}
    times = warm_up(parts, processes=processes, cpu=cpu)
    return {"parts": parts, "processes": processes,
            "parts_cpu_s": {k: round(v, 2) for k, v in cpu.items()},
            "parts_wall_s": {k: round(v, 2) for k, v in times.items()
                             if k not in ("total", "cpu")},
            "cpu_s": round(times["cpu"], 2), "wall_s": round(times["total"], 2),
            "load_average_1min": [load0, os.getloadavg()[0]]}


def main(argv: list[str] | None = None) -> None:
    """Command line: measure one part and merge it into a JSON file under a label."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("part", help="a part, or with --parallel comma-separated parts")
    ap.add_argument("--label", required=True, help="e.g. before, after")
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--top", type=int, default=10)
    ap.add_argument("--signatures", action="store_true",
                    help="also list every specialisation of every compiled kernel")
    ap.add_argument("--parallel", type=int, default=0, metavar="N",
                    help="run the parts in N child processes (whole-part CPU only)")
    args = ap.parse_args(argv)
    from aeroctrl.io.files import write_json_atomic

    if args.parallel:
        key = f"parallel:{args.part}"
        result = measure_parallel(args.part.split(","), args.parallel)
    else:
        key = args.part
        result = measure(args.part, args.top, args.signatures)
    data = json.loads(args.out.read_text()) if args.out.exists() else {}
    data.setdefault(key, {})[args.label] = result
    write_json_atomic(args.out, data, indent=2)
    print(json.dumps(result, indent=1), file=sys.stdout)


if __name__ == "__main__":
    main()
