"""What the keyed Numba kernel cache (``aeroctrl._kernel_cache``) costs a process.

A few seconds, one process (nothing is compiled; the kernel cache directory goes into a
temporary ``NUMBA_CACHE_DIR``)::

    python studies/benchmarks/kernel_cache_key.py \
        --out studies/benchmarks/results/kernel_cache_key.json

Measured, each repeated and reported as min / median / p99 / max (ms):

* ``module_exec``: running the module's code object (what ``import aeroctrl`` adds when the
  ``.pyc`` exists), and ``module_compile``: compiling its source (without ``.pyc`` files);
* ``source_key``: reading and hashing the kernel sources (the files stay in the OS page cache
  after the first read, as in any process after the first);
* ``cache_dir_first``: the first call in a fresh interpreter (key, creation check, used-mark),
  once per process, from five fresh interpreters;
* ``locate_keyed`` against ``locate_numba_in_tree``: one kernel's locator, the keyed one (its
  directory checked once per process) against Numba's default for a package file (which
  creates a temporary file in the directory at each kernel definition);
* ``stamp_fingerprint``: for comparison, the warm-up stamp's hash of every package source.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np


def _stats(seconds: list[float]) -> dict[str, float]:
    ms = np.array(seconds) * 1e3
    return {"min_ms": float(ms.min()), "median_ms": float(np.median(ms)),
            "p99_ms": float(np.percentile(ms, 99)), "max_ms": float(ms.max()), "n": len(ms)}


def _time(fn: Any, n: int) -> dict[str, float]:
    out = []
    for _ in range(n):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return _stats(out)


FIRST = ("import time, sys; from aeroctrl import _kernel_cache as K; import numba; "
         "t = time.perf_counter(); K.cache_dir(); print(time.perf_counter() - t)")


def measure(n: int = 200) -> dict[str, Any]:
    """Run the measurements (see the module's description).

    Parameters
    ----------
    n
        Repetitions of each in-process measurement.

    Returns
    -------
    dict
        Statistics per measurement (ms), the files and bytes hashed, the load average.
    """
    import numba
    from numba.core import caching

    import aeroctrl
    from aeroctrl import _kernel_cache as K
    from aeroctrl.beam import linalg3
    from aeroctrl.workflows import warmup

    src_path = Path(K.__file__)
    source = src_path.read_text()
    code = compile(source, str(src_path), "exec")
    tree = K._TREES[K.NAME]
    out: dict[str, Any] = {
        "files_hashed": len(tree.sources),
        "bytes_hashed": sum(Path(tree.root, r).stat().st_size for r in tree.sources),
        "numba": numba.__version__, "python": sys.version.split()[0],
        "load_before": os.getloadavg(),
    }
    out["module_exec"] = _time(lambda: exec(code, {"__name__": "kc", "__file__": str(src_path)}),
                               n)
    out["module_compile"] = _time(lambda: compile(source, str(src_path), "exec"), max(n // 10, 5))
    out["source_key"] = _time(K.source_key, n)
    firsts = []
    env = {**os.environ, "PYTHONPATH": str(Path(aeroctrl.__file__).parents[1])}
    for _ in range(5):
        r = subprocess.run([sys.executable, "-c", FIRST], capture_output=True, text=True,
                           env=env, check=True)
        firsts.append(float(r.stdout.split()[-1]))
    out["cache_dir_first"] = _stats(firsts)
    keyed = next(c for c in caching.CacheImpl._locator_classes
                 if c.__name__ == "KeyedCacheLocator")
    func = linalg3.cross.py_func
    path = func.__code__.co_filename
    assert keyed.from_function(func, path) is not None
    out["locate_keyed"] = _time(lambda: keyed.from_function(func, path), n)
    out["locate_numba_in_tree"] = _time(
        lambda: caching.InTreeCacheLocator.from_function(func, path), n)
    out["stamp_fingerprint"] = _time(warmup._fingerprint, max(n // 10, 5))
    out["load_after"] = os.getloadavg()
    return out


def main(argv: list[str] | None = None) -> int:
    """Measure, print and (``--out``) write the results atomically.

    Parameters
    ----------
    argv
        The arguments (default ``sys.argv[1:]``).

    Returns
    -------
    int
        The exit status (0).
    """
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-n", type=int, default=200, help="repetitions (default 200)")
    ap.add_argument("--out", type=Path, default=None, help="JSON file to write")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        os.environ["NUMBA_CACHE_DIR"] = tmp  # before Numba is imported (and for the children)
        result = measure(args.n)
    print(json.dumps(result, indent=1))
    if args.out is not None:
        from aeroctrl.io import write_json_atomic

        write_json_atomic(args.out, result)
    return 0


if __name__ == "__main__":
    sys.exit(main())
