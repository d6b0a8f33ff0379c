"""What every timing benchmark shares: statistics, the machine record, results JSON, the text
table of the ``cases`` list, the peer-status convention, worker subprocesses, ``main()`` and
the meter of the UVLM's kernels (:class:`KernelMeter`).

The result of a benchmark's ``run`` is the JSON object of DESIGN.md's ``bench`` contract:
``cases`` is a list of ``{name, min, median, p99, max, unit, peer, <parameters>...}`` (ours
and the peers', from the same run), plus

* ``benchmark`` (its name), ``size`` (``"full"``, ``"quick"`` or ``"smoke"``) and
  ``machine`` (:func:`machine`);
* ``peers``: ``{peer name: status}`` for every peer the benchmark knows, each status one of
  :data:`RAN`, :data:`SKIPPED`, ``"not installed: <reason>"`` (:func:`not_installed`) or
  ``"failed: <reason>"`` (:func:`failed`);
* ``peer_status``: one line summing them up (:func:`overall_status`): ``"ran"`` when every
  peer ran, ``"none: <reason>"`` for a benchmark that has no peer.

Sizes: ``full`` is the committed run (``python -m aeroctrl.benchmarks.NAME`` writes
``studies/benchmarks/results/NAME.json``), ``quick`` a shorter smoke run of the same cases
(``--quick``) and ``smoke`` the smallest cases that still exercise every code path and peer
(``--smoke``, seconds; the tests run it). Quick and smoke results are never written over the
committed ones unless a path is given (``--output``).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

import numpy as np

from aeroctrl.io import SOURCE_ROOT, _json_default, write_json_atomic

RESULTS_DIR = SOURCE_ROOT / "studies" / "benchmarks" / "results"
"""Where the committed full-size results live (``NAME.json``)."""

UNITS = {"s": 1.0, "ms": 1e3, "us": 1e6}
"""Time units of the contract and their factor from seconds."""

SIZES = ("full", "quick", "smoke")

RAN = "ran"
"""Peer status: the peer ran in this run (its cases are in ``cases``)."""
SKIPPED = "skipped (--no-peers)"
"""Peer status: peers were switched off."""
BENCH_EXTRA = "install the 'bench' extra (pip install -e \".[bench]\")"

CORE_PACKAGES = ("aeroctrl", "numpy", "scipy", "numba")


def stats(samples_s: Sequence[float] | np.ndarray, unit: str = "s", *,
          mean: bool = False) -> dict[str, Any]:
    """Minimum, median, 99th percentile and maximum of timing samples.

    Parameters
    ----------
    samples_s
        The samples (s), at least one.
    unit
        ``"s"``, ``"ms"`` or ``"us"``: the unit of the returned values.
    mean
        Also return the mean (key ``"mean"``).

    Returns
    -------
    dict
        ``{"min", "median", "p99", "max", "unit"}`` (and ``"mean"``), values in ``unit``;
        ``p99`` by linear interpolation between samples (:func:`numpy.percentile`).
    """
    if unit not in UNITS:
        raise ValueError(f"unit = {unit!r}: must be one of {', '.join(UNITS)}")
    a = np.asarray(samples_s, dtype=float).ravel() * UNITS[unit]
    if a.size == 0:
        raise ValueError("no timing samples")
    out: dict[str, Any] = {"min": float(a.min()), "median": float(np.median(a)),
                           "p99": float(np.percentile(a, 99)), "max": float(a.max()),
                           "unit": unit}
    if mean:
        out["mean"] = float(a.mean())
    return out


def size_name(quick: bool = False, smoke: bool = False) -> str:
    """The size of a run from the ``quick`` and ``smoke`` flags (``smoke`` wins).

    Parameters
    ----------
    quick
        The ``--quick`` flag.
    smoke
        The ``--smoke`` flag.

    Returns
    -------
    str
        ``"smoke"``, ``"quick"`` or ``"full"``.
    """
    return "smoke" if smoke else ("quick" if quick else "full")


def results_path(name: str) -> Path:
    """The committed results file of benchmark ``name``.

    Parameters
    ----------
    name
        Benchmark name, e.g. ``"uvlm"``.

    Returns
    -------
    Path
        ``studies/benchmarks/results/<name>.json`` in the source checkout.
    """
    return RESULTS_DIR / f"{name}.json"


def package_versions(names: Iterable[str] = ()) -> dict[str, str | None]:
    """Installed versions of the core packages and of ``names`` (``None``: not installed).

    Parameters
    ----------
    names
        Distribution names besides :data:`CORE_PACKAGES`, e.g. ``("pterasoftware",)``.

    Returns
    -------
    dict
        ``{distribution: version or None}``.
    """
    out: dict[str, str | None] = {}
    for name in (*CORE_PACKAGES, *names):
        try:
            out[name] = version(name)
        except PackageNotFoundError:
            out[name] = None
    return out


def load_average() -> list[float] | None:
    """The 1, 5 and 15 minute load averages (``None`` where the OS has none).

    Returns
    -------
    list of float or None
        ``[1 min, 5 min, 15 min]``.
    """
    return list(os.getloadavg()) if hasattr(os, "getloadavg") else None


def machine(packages: Iterable[str] = (), **extra: Any) -> dict[str, Any]:
    """The record of the machine and environment a benchmark ran on.

    Parameters
    ----------
    packages
        Distributions whose versions to record besides the core ones (the peers').
    **extra
        More keys (e.g. ``blas_threads``).

    Returns
    -------
    dict
        ``python``, ``platform``, ``cpus``, ``load_average`` (1, 5, 15 min),
        ``load_average_1min``, ``packages`` (:func:`package_versions`), and ``extra``.
    """
    load = load_average()
    return {"python": sys.version.split()[0], "platform": platform.platform(),
            "cpus": os.cpu_count(), "load_average": load,
            "load_average_1min": load[0] if load else None,
            "packages": package_versions(packages), **extra}


def write_results(result: Mapping[str, Any], path: str | Path) -> Path:
    """Write a benchmark's result as JSON, atomically (temporary file, then rename).

    Parameters
    ----------
    result
        The result of a benchmark's ``run``.
    path
        Target file; its directory is created.

    Returns
    -------
    Path
        ``path``.
    """
    return write_json_atomic(path, result)


# --- peers -------------------------------------------------------------------------------------
def not_installed(exc: BaseException | str) -> str:
    """Peer status of a peer whose package cannot be imported.

    Parameters
    ----------
    exc
        The :class:`ImportError` (or its text).

    Returns
    -------
    str
        ``"not installed: <reason>; install the 'bench' extra ..."``.
    """
    return f"not installed: {exc}; {BENCH_EXTRA}"


def failed(exc: BaseException | str) -> str:
    """Peer status of a peer that was installed but raised while it was set up or timed.

    Parameters
    ----------
    exc
        The exception (or its text).

    Returns
    -------
    str
        ``"failed: <type>: <message>"``.
    """
    text = exc if isinstance(exc, str) else f"{type(exc).__name__}: {exc}"
    return f"failed: {text}"


def no_peer(reason: str) -> str:
    """``peer_status`` of a benchmark without a peer.

    Parameters
    ----------
    reason
        Why there is none, e.g. ``"SHARPy is not installable here"``.

    Returns
    -------
    str
        ``"none: <reason>"``.
    """
    return f"none: {reason}"


def peer_table(names: Iterable[str], enabled: bool) -> dict[str, str]:
    """The initial ``peers`` record: every peer pending, or :data:`SKIPPED` for all.

    Parameters
    ----------
    names
        The peers' names.
    enabled
        ``False`` under ``--no-peers``.

    Returns
    -------
    dict
        ``{name: ""}`` (to be filled by the run) or ``{name: SKIPPED}``.
    """
    return {name: "" if enabled else SKIPPED for name in names}


def record_peer(peers: dict[str, str], name: str, status: str) -> None:
    """Record one outcome of a peer; a failure is kept over a later success (a peer that
    failed at one horizon did not run the whole benchmark).

    Parameters
    ----------
    peers
        The ``peers`` record, updated in place.
    name
        The peer's name.
    status
        :data:`RAN`, :func:`not_installed` or :func:`failed` text.
    """
    if peers.get(name) in (None, "", RAN):
        peers[name] = status


def overall_status(peers: Mapping[str, str], none: str | None = None) -> str:
    """The one-line ``peer_status`` of a run.

    Parameters
    ----------
    peers
        ``{peer name: status}``.
    none
        The reason when the benchmark has no peer (``peers`` empty).

    Returns
    -------
    str
        ``"ran"`` if every peer ran, the common status if all share one (e.g.
        ``"skipped (--no-peers)"``), else ``"name: status; ..."`` of those that did not run;
        ``"none: <none>"`` without peers.
    """
    if not peers:
        return no_peer(none or "this benchmark has no peer")
    statuses = {s or "not run" for s in peers.values()}
    if len(statuses) == 1:
        return statuses.pop()
    return "; ".join(f"{n}: {s or 'not run'}" for n, s in peers.items() if s != RAN)


def result_header(name: str, size: str, peers: Mapping[str, str], none: str | None = None,
                  packages: Iterable[str] = (), **machine_extra: Any) -> dict[str, Any]:
    """The keys every result carries besides ``cases``.

    Parameters
    ----------
    name
        Benchmark name.
    size
        ``"full"``, ``"quick"`` or ``"smoke"``.
    peers
        ``{peer name: status}`` (empty without peers).
    none
        Why there is no peer (``peers`` empty).
    packages
        The peers' distributions, for the machine record.
    **machine_extra
        More keys of the machine record.

    Returns
    -------
    dict
        ``benchmark``, ``size``, ``peers``, ``peer_status``, ``machine``.
    """
    return {"benchmark": name, "size": size, "peers": dict(peers),
            "peer_status": overall_status(peers, none),
            "machine": machine(packages, **machine_extra)}


# --- the UVLM's kernels, metered ---------------------------------------------------------------
class KernelMeter:
    """Times the UVLM's Biot-Savart kernels, its wake velocity and its LU calls, and counts the
    exact target-segment interactions, by wrapping the names :mod:`aeroctrl.aero.uvlm` and its
    step glue (:mod:`aeroctrl.aero.step_kernels`) call them by (restored on exit; may be
    entered again, the totals accumulate).

    Attributes
    ----------
    kernel_s
        Seconds in the Biot-Savart kernels (the far field's treecode included when the wake
        velocity uses it).
    single_s
        Of which in the single-precision kernel (``induced_velocity_single``).
    lu_s
        Seconds in ``lu_factor`` / ``lu_solve`` (and the refinement's ``getrs``).
    wake_s
        Seconds in the wake's induced velocity (near and far rows, exact or treecode).
    interactions
        Exact target-segment interactions (targets times segments per kernel call).
    """

    def __init__(self) -> None:
        self.kernel_s = 0.0
        self.single_s = 0.0
        self.lu_s = 0.0
        self.wake_s = 0.0
        self.interactions = 0
        self._saved: tuple | None = None

    def _timed(self, kernel: Callable, source: int, single: bool = False) -> Callable:
        """``kernel(targets, *args)`` timed; ``len(args[source])`` sources per target."""
        def wrapped(targets, *args):
            t0 = time.perf_counter()
            out = kernel(targets, *args)
            dt = time.perf_counter() - t0
            self.kernel_s += dt
            if single:
                self.single_s += dt
            self.interactions += len(targets) * len(args[source])
            return out
        return wrapped

    def __enter__(self) -> KernelMeter:
        import aeroctrl.aero.step_kernels as glue
        import aeroctrl.aero.uvlm as uv

        if self._saved is not None:  # wrapping the wrapped kernels would count them twice
            raise RuntimeError("KernelMeter is already active: leave it before entering again")
        self._saved = (uv.induced_velocity, uv.influence_matrix_soa, uv.induced_velocity_single,
                       uv.vertex_velocity, uv.vertex_influence, uv.UVLM._wake_velocity,
                       uv.UVLM._near_velocity, uv.sla, glue.sla, glue._getrs)
        iv, im, single, vv, vi, wv, nv, sla, _, getrs = self._saved
        meter = self
        # the sources: gamma of (p1, p2, gamma, cutoff), the segments' second array of the
        # influence matrix's arguments, the VertexRuns (its len: segments) of the vertex
        # kernels' (runs, vertices, gamma, cutoff) and (directions, runs, vertices, cutoff)
        uv.induced_velocity = self._timed(iv, 2)
        uv.induced_velocity_single = self._timed(single, 2, single=True)
        uv.vertex_velocity = self._timed(vv, 0)
        uv.vertex_influence = self._timed(vi, 1)
        uv.influence_matrix_soa = self._timed(im, 1)

        def wake(uvlm, targets, p1, p2, gamma, cutoff, birth=None):
            t0 = time.perf_counter()
            out = wv(uvlm, targets, p1, p2, gamma, cutoff, birth)
            dt = time.perf_counter() - t0
            if uvlm.settings.wake_far_field_tolerance is not None:  # else counted by the kernel
                meter.kernel_s += dt
            meter.wake_s += dt
            return out

        def near(uvlm, targets, wake_, wake_gamma, rows, step=None):
            t0 = time.perf_counter()
            out = nv(uvlm, targets, wake_, wake_gamma, rows, step)
            if uvlm.settings.wake_far_field_tolerance is None:  # else timed by ``wake``
                meter.wake_s += time.perf_counter() - t0
            return out

        class _LU:
            def __getattr__(self, name: str) -> Any:  # the rest of scipy.linalg as it is
                return getattr(sla, name)

            def lu_factor(self, *a, **k):
                t0 = time.perf_counter()
                out = sla.lu_factor(*a, **k)
                meter.lu_s += time.perf_counter() - t0
                return out

            def lu_solve(self, *a, **k):
                t0 = time.perf_counter()
                out = sla.lu_solve(*a, **k)
                meter.lu_s += time.perf_counter() - t0
                return out

        def triangular(*a):  # the refinement's LAPACK getrs (lu_solve without its checks)
            t0 = time.perf_counter()
            out = getrs(*a)
            meter.lu_s += time.perf_counter() - t0
            return out

        uv.UVLM._wake_velocity = wake
        uv.UVLM._near_velocity = near
        uv.sla = glue.sla = _LU()
        glue._getrs = triangular
        return self

    def __exit__(self, *exc: object) -> None:
        import aeroctrl.aero.step_kernels as glue
        import aeroctrl.aero.uvlm as uv

        (uv.induced_velocity, uv.influence_matrix_soa, uv.induced_velocity_single,
         uv.vertex_velocity, uv.vertex_influence, uv.UVLM._wake_velocity,
         uv.UVLM._near_velocity, uv.sla, glue.sla, glue._getrs) = self._saved
        self._saved = None


# --- text --------------------------------------------------------------------------------------
def _number(x: float) -> str:
    """Four significant digits without an exponent (``1234``, ``12.34``, ``0.1234``)."""
    if not np.isfinite(x):
        return str(x)
    mag = abs(x)
    if mag >= 1000 or mag == 0:
        return f"{x:.0f}"
    digits = 3 - int(np.floor(np.log10(mag)))
    return f"{x:.{min(digits, 6)}f}"


def _value(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    if isinstance(v, list | tuple):
        return "[" + ",".join(_value(x) for x in v) + "]"
    return str(v)


def format_cases(cases: Sequence[Mapping[str, Any]], params: Sequence[str] = ()) -> str:
    """The text table of a ``cases`` list: name, min, median, p99, max, unit, peer and the
    case parameters ``params`` (those a case has).

    Parameters
    ----------
    cases
        The contract's ``cases`` entries.
    params
        Keys of the cases to show as ``key=value`` after the statistics.

    Returns
    -------
    str
        One header line and one line per case.
    """
    width = max([4, *(len(c["name"]) for c in cases)])
    rows = [f"{'case':{width}s} {'min':>9s} {'median':>9s} {'p99':>9s} {'max':>9s} unit peer"
            "  parameters"]
    for c in cases:
        extra = " ".join(f"{k}={_value(c[k])}" for k in params if k in c)
        rows.append(f"{c['name']:{width}s} " + " ".join(f"{_number(c[k]):>9s}" for k in
                                                        ("min", "median", "p99", "max"))
                    + f" {c['unit']:4s} {'yes' if c['peer'] else 'no':4s}  {extra}".rstrip())
    return "\n".join(rows)


def format_peers(result: Mapping[str, Any]) -> str:
    """The peers' lines of a result's text: ``peers: <peer_status>``, or one line per peer
    when their statuses differ.

    Parameters
    ----------
    result
        A benchmark result (keys ``peer_status`` and ``peers``).

    Returns
    -------
    str
        The lines.
    """
    peers = result.get("peers", {})
    if len(set(peers.values())) > 1:
        return "\n".join(["peers:", *(f"  {n}: {s or 'not run'}" for n, s in peers.items())])
    return f"peers: {result['peer_status']}"


# --- processes ---------------------------------------------------------------------------------
def rss_mb() -> float:
    """Resident memory of this process now (MB, ``nan`` without ``/proc``).

    Returns
    -------
    float
        ``VmRSS`` in MB.
    """
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return float("nan")


def run_worker(module: str, params: Mapping[str, Any],
               env: Mapping[str, str] | None = None) -> dict[str, Any]:
    """Run ``python -m <module> --worker <params JSON>`` in a fresh process (its own peak
    memory) and return the JSON object the worker prints as its last line.

    The child imports the same ``aeroctrl`` as this process (its source directory is put first
    on the child's ``PYTHONPATH``).

    Parameters
    ----------
    module
        Module name, e.g. ``"aeroctrl.benchmarks.linear"`` (its ``main`` calls
        :func:`worker_main`).
    params
        Keyword arguments of the worker function (JSON-serialisable).
    env
        Extra environment variables of the child (e.g. ``OPENBLAS_NUM_THREADS``).

    Returns
    -------
    dict
        The worker's result.
    """
    import aeroctrl

    child = dict(os.environ)
    child.update(env or {})
    source = str(Path(aeroctrl.__file__).resolve().parents[1])
    child["PYTHONPATH"] = os.pathsep.join(
        [source, *(p for p in child.get("PYTHONPATH", "").split(os.pathsep) if p)])
    proc = subprocess.run([sys.executable, "-m", module, "--worker", json.dumps(dict(params))],
                          capture_output=True, text=True, env=child, check=False)
    if proc.returncode != 0:
        raise RuntimeError(f"benchmark worker {module} {dict(params)} failed:\n"
                           f"{proc.stderr[-2000:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def worker_main(worker: Callable[..., dict[str, Any]],
                argv: Sequence[str] | None = None) -> bool:
    """Handle ``--worker <params JSON>`` in a benchmark's ``main``: call ``worker(**params)``
    and print its result as one JSON line.

    Parameters
    ----------
    worker
        The worker function.
    argv
        The command-line arguments (default ``sys.argv[1:]``).

    Returns
    -------
    bool
        ``True`` if this was a worker call (the caller then returns).
    """
    argv = sys.argv[1:] if argv is None else list(argv)
    if "--worker" not in argv:
        return False
    params = json.loads(argv[argv.index("--worker") + 1])
    print(json.dumps(worker(**params), default=_json_default))
    return True


def bench_main(name: str, run: Callable[..., dict[str, Any]],
               format_table: Callable[[dict[str, Any]], str],
               argv: Sequence[str] | None = None,
               add_arguments: Callable[[argparse.ArgumentParser], None] | None = None,
               run_options: Callable[[argparse.Namespace, Path | None], dict[str, Any]]
               | None = None) -> tuple[dict[str, Any], Path | None]:
    """``python -m aeroctrl.benchmarks.NAME [--quick | --smoke] [--no-peers] [--output PATH]``:
    run, print the table, and write the JSON -- the full run to the committed
    ``studies/benchmarks/results/NAME.json``, any run to ``--output`` if given (a quick or
    smoke run never replaces the committed results on its own).

    Parameters
    ----------
    name
        Benchmark name.
    run
        The benchmark's ``run(quick, peers, progress, smoke, ...)``.
    format_table
        The benchmark's text of a result.
    argv
        Arguments (default ``sys.argv[1:]``).
    add_arguments
        Adds the benchmark's own options to the parser.
    run_options
        Extra keyword arguments of ``run`` from the parsed options and the output path.

    Returns
    -------
    result, path
        The result and the file written (``None``: none).
    """
    p = argparse.ArgumentParser(prog=f"python -m aeroctrl.benchmarks.{name}",
                                description=f"Timing benchmark {name!r} (aeroctrl bench).")
    size = p.add_mutually_exclusive_group()
    size.add_argument("--quick", action="store_true", help="fewer steps and repeats")
    size.add_argument("--smoke", action="store_true", help="the smallest cases (seconds)")
    p.add_argument("--no-peers", action="store_true", help="skip the other projects' codes")
    p.add_argument("--output", metavar="PATH", help="write the JSON results to PATH")
    if add_arguments is not None:
        add_arguments(p)
    args = p.parse_args(sys.argv[1:] if argv is None else argv)
    path = Path(args.output) if args.output else (
        None if args.quick or args.smoke else results_path(name))
    kwargs = run_options(args, path) if run_options is not None else {}
    result = run(quick=args.quick, smoke=args.smoke, peers=not args.no_peers,
                 progress=sys.stderr.isatty(), **kwargs)
    print(format_table(result))
    if path is not None:
        write_results(result, path)
        print(f"wrote {path}")
    return result, path


# --- scaling laws ------------------------------------------------------------------------------
def fit_power_law(sizes: Sequence[float] | np.ndarray, times: Sequence[float] | np.ndarray,
                  confidence: float = 0.95) -> dict[str, Any]:
    """Least-squares power law ``t = c n**p`` through ``(n, t)`` points, fitted as the straight
    line ``log t = log c + p log n``.

    Parameters
    ----------
    sizes
        The sizes ``n`` (states, panels, horizon, ...), positive, shape ``(k,)``, ``k >= 2``,
        at least two distinct.
    times
        The costs ``t`` at those sizes (any time unit; the prefactor has the same unit),
        positive, shape ``(k,)``.
    confidence
        Two-sided confidence level of the exponent's interval (Student t with ``k - 2``
        degrees of freedom).

    Returns
    -------
    dict
        ``exponent`` ``p``; ``prefactor`` ``c`` (unit of ``times`` at ``n = 1``);
        ``exponent_stderr`` and ``exponent_ci`` (``[low, high]`` at ``confidence``; ``nan``
        with two points, where the line is exact and there is no residual to judge it by);
        ``residual_rms_log`` (RMS of the residuals of ``log t``: 0.1 is a typical factor of
        ``exp(0.1) = 1.105`` between a point and the law); ``points``; ``confidence``.

    Raises
    ------
    ValueError
        Fewer than two points, sizes and times of different lengths, a non-positive or
        non-finite value, or all sizes equal.
    """
    from scipy import stats as sps

    n = np.asarray(sizes, dtype=float).ravel()
    t = np.asarray(times, dtype=float).ravel()
    if n.shape != t.shape:
        raise ValueError(f"fit_power_law: {n.size} sizes but {t.size} times")
    if n.size < 2:
        raise ValueError("fit_power_law: at least two (size, time) points are needed")
    if not (np.all(np.isfinite(n)) and np.all(np.isfinite(t)) and np.all(n > 0)
            and np.all(t > 0)):
        raise ValueError("fit_power_law: sizes and times must be finite and positive")
    if np.ptp(n) == 0:
        raise ValueError("fit_power_law: the sizes must not all be equal")
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"fit_power_law: confidence = {confidence}, must be in (0, 1)")
    x, y = np.log(n), np.log(t)
    design = np.column_stack([np.ones_like(x), x])
    (log_c, p), *_ = np.linalg.lstsq(design, y, rcond=None)
    resid = y - (log_c + p * x)
    dof = n.size - 2
    if dof > 0:
        sigma2 = float(resid @ resid) / dof
        stderr = float(np.sqrt(sigma2 / np.sum((x - x.mean()) ** 2)))
        half = float(sps.t.ppf(0.5 + 0.5 * confidence, dof)) * stderr
        ci = [float(p - half), float(p + half)]
    else:
        stderr, ci = float("nan"), [float("nan"), float("nan")]
    return {"exponent": float(p), "prefactor": float(np.exp(log_c)),
            "exponent_stderr": stderr, "exponent_ci": ci,
            "residual_rms_log": float(np.sqrt(np.mean(resid ** 2))),
            "points": int(n.size), "confidence": float(confidence)}


def predict_power_law(fit: Mapping[str, Any], size: float) -> float:
    """The cost the power law of :func:`fit_power_law` predicts at ``size``.

    Parameters
    ----------
    fit
        The result of :func:`fit_power_law` (``prefactor``, ``exponent``).
    size
        The size ``n`` (same variable as the fit's), positive.

    Returns
    -------
    float
        ``prefactor * size**exponent``, in the unit of the fitted times.
    """
    if not size > 0:
        raise ValueError(f"predict_power_law: size = {size}, must be positive")
    return float(fit["prefactor"] * float(size) ** fit["exponent"])
