"""Suite-wide hooks: compile the Numba kernels once, in the pytest-xdist controller, before the
workers start (:mod:`aeroctrl.workflows.warmup`).

Without this, each worker compiles every kernel it meets at the first test that calls it, and
on a fresh clone the two workers compile many of the same kernels side by side. The controller
instead runs the warm-up in as many processes as there are workers (parts that share no large
kernel), writes the kernels to Numba's on-disk cache and a stamp, and the workers load them:
the cache directory is keyed on the kernel sources (:mod:`aeroctrl._kernel_cache`), which the
workers hash alike. With the stamp current (sources and versions unchanged) the warm-up is
skipped. It runs only
under xdist (``-n 0`` runs compile lazily, only what they use); ``AEROCTRL_NO_WARMUP=1``
switches it off. The time it took is printed in the terminal summary.

The user's environment is isolated at import, before any fixture, worker or subprocess
(which inherit ``os.environ``):

* ``AEROCTRL_COMPILE_NOTICE=0`` -- the first Numba compilation in a process would print a
  notice on stderr (:mod:`aeroctrl._progress`, read at each compilation), which breaks the
  tests that assert a CLI's exact stderr on a cold kernel cache; the test of the notice sets
  it back to 1 itself;
* ``AEROCTRL_CACHE`` removed -- when set, :func:`aeroctrl.io.cache.cache_dir` ignores the
  ``root`` through which the tests isolate their artifact caches; tests that want it set it
  with ``monkeypatch``;
* Hypothesis's storage (its ``constants`` cache of the local modules' literals) in a
  temporary directory removed at exit, not ``.hypothesis`` in the current directory (the
  source tree).
"""

from __future__ import annotations

import atexit
import os
import shutil
import tempfile
import time
from pathlib import Path

import pytest

os.environ["AEROCTRL_COMPILE_NOTICE"] = "0"
os.environ.pop("AEROCTRL_CACHE", None)
_HYPOTHESIS_HOME = tempfile.mkdtemp(prefix="aeroctrl-hypothesis-")
atexit.register(shutil.rmtree, _HYPOTHESIS_HOME, True)
os.environ["HYPOTHESIS_STORAGE_DIRECTORY"] = _HYPOTHESIS_HOME  # read at the first storage use
try:
    from hypothesis.configuration import set_hypothesis_home_dir
except ImportError:  # pragma: no cover - a test dependency
    pass
else:  # the plugin has imported hypothesis already; set it there too
    set_hypothesis_home_dir(_HYPOTHESIS_HOME)

_TESTS = Path(__file__).resolve().parent
# the warm-up parts a test directory needs (a missing part only means a worker compiles it);
# every other argument -- the whole suite, the integration directories -- needs them all
_PARTS_OF = {
    "aero": ("aero", "aero_free"),
    "beam": ("beam_band", "beam_dense", "beam_free", "beam_parallel", "beam_band_gravity",
             "rotations"),
    "control": ("control", "aero"),  # the aerofoil model of the control tests is a UVLM
}
_REPORT: dict[str, object] = {}


def _parts(args: list[str]) -> list[str] | None:
    """The parts the command line's test paths need (``None``: all)."""
    out: set[str] = set()
    for arg in args or [str(_TESTS)]:
        path = Path(arg.split("::")[0]).resolve()
        try:
            top = path.relative_to(_TESTS).parts[:1]
        except ValueError:
            return None
        if not top or top[0] not in _PARTS_OF:
            return None
        out.update(_PARTS_OF[top[0]])
    return sorted(out)


@pytest.hookimpl(tryfirst=True)
def pytest_sessionstart(session: pytest.Session) -> None:
    """In the xdist controller, before it starts the workers (xdist's own hook runs last)."""
    config = session.config
    workers = getattr(config.option, "numprocesses", None) or 0
    if hasattr(config, "workerinput") or not workers or os.environ.get("AEROCTRL_NO_WARMUP"):
        return
    from aeroctrl.workflows import warmup as _warmup

    t0 = time.perf_counter()
    if _warmup.is_warm():
        _REPORT.update(skipped=time.perf_counter() - t0)
        return
    parts = _parts(list(config.args))
    reporter = config.pluginmanager.get_plugin("terminalreporter")
    if reporter is not None:
        reporter.write_line(f"aeroctrl: compiling the Numba kernels ({', '.join(parts or ['all'])}"
                            f" parts) in {workers} processes before the workers start ...")
    try:
        _REPORT.update(times=_warmup.warm_up(parts, processes=int(workers)))
    except RuntimeError as exc:  # the workers compile lazily; the tests show what is broken
        _REPORT.update(error=str(exc))


def pytest_terminal_summary(terminalreporter: pytest.TerminalReporter) -> None:
    if not _REPORT:
        return
    tr = terminalreporter
    if "skipped" in _REPORT:
        tr.write_line(f"aeroctrl warm-up: Numba kernels already cached (checked in "
                      f"{_REPORT['skipped']:.1f} s)")
    elif "error" in _REPORT:
        tr.write_line(f"aeroctrl warm-up FAILED (the workers compiled lazily): {_REPORT['error']}",
                      red=True)
    else:
        times = dict(_REPORT["times"])
        total, cpu = times.pop("total"), times.pop("cpu")
        parts = ", ".join(f"{k} {v:.0f} s" for k, v in sorted(times.items(), key=lambda kv: -kv[1]))
        tr.write_line(f"aeroctrl warm-up: Numba kernels compiled in {total:.0f} s ({cpu:.0f} s "
                      f"CPU) before the workers started ({parts})")
