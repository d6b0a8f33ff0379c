"""Gust-length sweeps of the gust-load alleviation pipeline, serial or through Dask.

::

    rows = gust_length_sweep("models/goland_gla.toml", "controllers/goland_gla_mpc.toml",
                             [10, 20, 40, 60, 80])                      # serial (default)
    rows = gust_length_sweep(..., scheduler="local")                    # dask.distributed
    rows = gust_length_sweep(..., scheduler="tcp://10.0.0.5:8786")      # a real cluster

The models are built (or loaded) once in the calling process and cached as artifacts
(:func:`aeroctrl.gla.full_order_model`, :func:`aeroctrl.gla.reduced_model`); every task is
self-contained -- plain arguments (file paths, numbers, the cache root) in, one table row out
-- and loads the artifacts by their content hash from the shared cache, so a worker needs the
source tree and the cache directory, nothing else. Serial and distributed runs execute the same
task function and give the same numbers; only the controller times (wall clock) differ, and
they are kept out of the table.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from .errors import CaseError

COLUMNS = ("gust_length", "open_loop_peak_root_torsion_strain",
           "open_loop_peak_root_bending_strain", "open_loop_peak_tip_displacement",
           "closed_loop_peak_root_torsion_strain", "closed_loop_peak_root_bending_strain",
           "closed_loop_peak_tip_displacement", "peak_flap_deg", "peak_flap_rate_deg_s")
"""The columns of a sweep table (SI units, absolute peaks)."""


def sweep_task(case: str, spec: str, length: float, plant: str, overrides: dict[str, Any],
               duration: float, root: str) -> dict[str, Any]:
    """One row: open and closed loop on the gust of ``length`` (m). Self-contained: reads the
    case and spec files and the cached model artifacts under ``root``."""
    from .control.spec import load_controller_spec
    from .gla import GlaSettings, gust_case, gust_run

    c = gust_case(case, float(length), overrides=overrides or None)
    r = gust_run(c, load_controller_spec(spec), plant, settings=GlaSettings(duration=duration),
                 root=root)
    ol, cl = r["open_loop"], r["closed_loop"]
    row = {"gust_length": float(length)}
    for name, s in (("open_loop", ol), ("closed_loop", cl)):
        for key in ("peak_root_torsion_strain", "peak_root_bending_strain",
                    "peak_tip_displacement"):
            row[f"{name}_{key}"] = s[key]
    row["peak_flap_deg"] = cl["peak_flap_deg"]
    row["peak_flap_rate_deg_s"] = cl["peak_flap_rate_deg_s"]
    return row


def gust_length_sweep(case: str | Path, spec: str | Path, lengths: Sequence[float], *,
                      plant: str = "nonlinear", overrides: dict[str, Any] | None = None,
                      duration: float = 0.9, scheduler: str | None = None,
                      root: str | Path | None = None) -> list[dict[str, Any]]:
    """The table of a gust-length sweep (one row per length, :data:`COLUMNS`).

    Parameters
    ----------
    case, spec
        Case file (with a ``[gust]``) and controller specification.
    lengths
        Gust lengths (m).
    plant
        ``"nonlinear"``, ``"linear"`` or ``"rom"``.
    overrides
        Case overrides (dotted keys).
    duration
        Simulated time per run (s).
    scheduler
        ``None`` (serial, the default), ``"local"`` (a ``dask.distributed`` local cluster for
        the call) or a scheduler address (``"tcp://host:8786"``).
    root
        Root of the model cache (default the current directory).
    """
    from .control.spec import load_controller_spec
    from .gla import full_order_model, gust_case, reduced_model

    root = str(Path(root or ".").resolve())
    case, spec = str(case), str(spec)
    s = load_controller_spec(spec)
    c = gust_case(case, float(lengths[0]), overrides=overrides or None)
    full = full_order_model(c, root=root)  # built once here; tasks load it by hash
    reduced_model(full, s.rom_order, root=root)
    args = [(case, spec, float(L), plant, dict(overrides or {}), float(duration), root)
            for L in lengths]
    return run_tasks(sweep_task, args, scheduler)


def run_tasks(fn: Callable[..., Any], args: Sequence[tuple], scheduler: str | None = None
              ) -> list[Any]:
    """``[fn(*a) for a in args]``, serially (``scheduler=None``, the default) or through
    ``dask.distributed``: ``"local"`` (a local cluster for the call) or a scheduler address
    (``"tcp://host:8786"``). Results come back in the order of ``args``. Every sweep of
    :mod:`aeroctrl.gla_sweep` and :mod:`aeroctrl.sweeps` runs through here."""
    args = [tuple(a) for a in args]
    if scheduler is None:
        return [fn(*a) for a in args]
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError:
        raise CaseError("scheduler: dask.distributed is not installed; pip install -e "
                        "'.[dist]' or run the serial sweep (scheduler=None)") from None
    if scheduler == "local":
        with LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                          dashboard_address=None) as cluster, Client(cluster) as client:
            return _gather(client, fn, args)
    with Client(scheduler) as client:
        return _gather(client, fn, args)


def _gather(client: Any, fn: Callable[..., Any], args: list[tuple]) -> list[Any]:
    futures = [client.submit(fn, *a, pure=False) for a in args]
    return client.gather(futures)


def format_table(rows: list[dict[str, Any]]) -> str:
    """A text table of a sweep."""
    head = (f"{'L m':>6} {'OL torsion':>11} {'OL bending':>11} {'CL torsion':>11} "
            f"{'CL bending':>11} {'flap deg':>9} {'deg/s':>7}")
    lines = [head]
    for r in rows:
        lines.append(f"{r['gust_length']:6g} {r['open_loop_peak_root_torsion_strain']:11.5f} "
                     f"{r['open_loop_peak_root_bending_strain']:11.5f} "
                     f"{r['closed_loop_peak_root_torsion_strain']:11.5f} "
                     f"{r['closed_loop_peak_root_bending_strain']:11.5f} "
                     f"{r['peak_flap_deg']:9.3f} {r['peak_flap_rate_deg_s']:7.1f}")
    return "\n".join(lines)
