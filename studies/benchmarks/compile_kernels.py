"""Per-kernel Numba compile CPU of one warm-up part, compiled from an empty cache.

Run one part at a time (the machine is shared)::

    NUMBA_CACHE_DIR=$(mktemp -d) python studies/benchmarks/compile_kernels.py beam_dense \
        --label after --out studies/benchmarks/results/compile_beam_dense.json

Every ``"numba:compile"`` event is timed with the compiling thread's CPU clock; a kernel's
*inclusive* time contains the compilations it triggers (its callees), its *exclusive* time does
not (but does contain LLVM's re-optimisation of the callees' code linked into its module).
``signatures`` is the number of specialisations the kernel has after the part. The result is
merged into ``--out`` under ``--label`` (the file is rewritten atomically).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path
from typing import Any


def measure(part: str, top: int = 10) -> dict[str, Any]:
    """Compile ``part`` of :func:`aeroctrl.workflows.warmup.warm_up` and time each kernel.

    Parameters
    ----------
    part
        A key of :data:`aeroctrl.workflows.warmup.PARTS`.
    top
        Number of kernels to report, by exclusive compile CPU.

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
    return {
        "part": part, "process_cpu_s": round(time.process_time() - c0, 2),
        "wall_s": round(time.perf_counter() - w0, 2),
        "compile_cpu_s": round(sum(r[1] for r in rows.values()), 2), "kernels": len(rows),
        "load_average_1min": os.getloadavg()[0],
        "top": [{"kernel": k, "compilations": int(r[0]),
                 "signatures": len(dispatchers[k].signatures),
                 "exclusive_cpu_s": round(r[1], 2), "inclusive_cpu_s": round(r[2], 2)}
                for k, r in ranked[:top]],
    }


def main(argv: list[str] | None = None) -> None:
    """Command line: measure one part and merge it into a JSON file under a label."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("part")
    ap.add_argument("--label", required=True, help="e.g. before, after")
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--top", type=int, default=10)
    args = ap.parse_args(argv)
    from aeroctrl.io.files import write_json_atomic

    result = measure(args.part, args.top)
    data = json.loads(args.out.read_text()) if args.out.exists() else {}
    data.setdefault(args.part, {})[args.label] = result
    write_json_atomic(args.out, data, indent=2)
    print(json.dumps(result, indent=1), file=sys.stdout)


if __name__ == "__main__":
    main()
