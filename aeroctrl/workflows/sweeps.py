"""Gust-length, horizon, weighting and flutter-speed sweeps, serial or through Dask.

::

    rows = gust_length_sweep("models/goland_gla.toml", "controllers/goland_gla_mpc.toml",
                             [10, 20, 40, 60, 80])                      # serial (default)
    rows = horizon_sweep("models/goland_gla.toml", "controllers/goland_gla_mpc.toml",
                         [20, 50, 100], prediction_enhancement=True)        # serial
    rows = weighting_sweep(..., [1.0, 0.1], kind="input", scheduler="local")  # dask local
    res = flutter_speed_sweep("models/goland.toml", np.arange(150, 181, 2.5), chunks=4,
                              scheduler="tcp://10.0.0.5:8786")              # a real cluster
    rows = flutter_boundary_sweep("models/goland.toml", np.arange(100, 201, 5),
                                  densities=[0.6, 1.02], scales=[0.8, 1.0, 1.25])
    rows = gust_controller_horizon_sweep("models/goland_gla.toml",
                                         ["controllers/goland_gla_mpc.toml",
                                          "controllers/goland_gla_lqr.toml"],
                                         [10, 40, 80], horizons=[20, 60])

Every task is self-contained: plain arguments (the case file's text, the controller
specification's parsed mapping, the swept parameter, case overrides, the cache root) in, one
row out; no arrays travel (a task's arguments are a few kilobytes). The gust sweeps build (or
load) their models once in the calling process; the flutter-boundary tasks build the modal
aerodynamics of their structural scale themselves. Either way a model is an artifact of the
cache (:func:`aeroctrl.io.cached`: atomic writes, and a build lock so that two workers asking
for the same missing key build it once, the other waiting and loading the file). A worker
needs the installed package and the cache directory, seen at the same path (a shared file
system, and the same ``AEROCTRL_CACHE`` if it is set); not the case files. All sweeps run through
:func:`run_tasks`; serial (the default) and Dask execute the same task
function and give the same table. Controller wall times differ between runs and are kept out
of the tables.

The flutter sweep splits the speeds into chunks; each chunk is a task that loads the modal
aerodynamics artifact, finds the structural modes at its first speed by density continuation
from vacuum (:func:`aeroctrl.analysis.tracking.start_modes`) and tracks them through its speeds
(:func:`aeroctrl.analysis.tracking.track_modes`, with the adaptive steps of ``aeroctrl
flutter``). The gathering step joins the chunks (the columns are the in-vacuo modes in every
chunk) and finds the first flutter crossing on the requested speeds by linear interpolation
(:func:`aeroctrl.analysis.flutter.first_crossing`: the neutral band of damping ratio ``1e-6``,
so undamped modes never count), also across chunk boundaries. Serial and Dask give the same
numbers. Against the one-piece ``aeroctrl flutter`` sweep (sequential tracking, one start):
with the dense eigensolver the eigenvalues at the requested speeds and their interpolated
crossing are identical whenever both track the same modes (tested at a coarse size); with
shift-and-invert they agree to the eigensolver's tolerance (different shifts and start
vectors). The distributed sweep does not split a mirrored wing into its symmetric and
antisymmetric halves, nor refine crossings or search damping minima between the requested
speeds: it is the per-speed critical damping and the interpolated crossing (the refined
crossing and the branches' loci are those of ``aeroctrl flutter``).
"""

from __future__ import annotations

import copy
import tomllib
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import CaseError
from .models import modal_aero_model

COLUMNS = ("gust_length", "open_loop_peak_root_torsion_strain",
           "open_loop_peak_root_bending_strain", "open_loop_peak_tip_displacement",
           "closed_loop_peak_root_torsion_strain", "closed_loop_peak_root_bending_strain",
           "closed_loop_peak_tip_displacement", "peak_flap_deg", "peak_flap_rate_deg_s")
"""The columns of a sweep table (SI units, absolute peaks)."""

HORIZON_COLUMNS = ("horizon", "prediction_enhancement") + COLUMNS
"""The columns of a horizon sweep table."""

WEIGHTING_COLUMNS = ("weight_kind", "weight") + COLUMNS
"""The columns of a weighting sweep table (``weight``: R, or the output-weight scaling)."""

WEIGHT_KINDS = ("input", "outputs")


def _prewarm_rom(full: Any, spec: Any, root: str, progress: bool) -> None:
    """Check a spec's ``model.rom_order`` against the full-order model and build the ROM its
    tasks load, once, before the workers start (nothing to build for 0: the tasks design on the
    full-order model)."""
    from .gla.models import check_rom_order, reduced_model

    check_rom_order(spec.rom_order, full, f"{spec.source}: model.rom_order")
    if spec.rom_order:
        reduced_model(full, spec.rom_order, root=root, progress=progress)


# --- gust length -----------------------------------------------------------------------------

def sweep_task(case: str, spec: str | Mapping[str, Any], length: float, plant: str,
               overrides: dict[str, Any], duration: float, root: str) -> dict[str, Any]:
    """One row (:data:`COLUMNS`): open and closed loop on the gust of ``length`` (m).
    Self-contained: the case text and the spec mapping come with the task; the model
    artifacts are loaded from the cache under ``root`` (or built there, once per key).

    Parameters
    ----------
    case
        The case file's text (:func:`case_text`, with a ``[gust]``).
    spec
        Controller specification: its parsed mapping (a file path works too).
    length
        Gust length (m).
    plant
        ``"nonlinear"``, ``"linear"`` or ``"rom"``.
    overrides
        Case overrides (dotted keys).
    duration
        Simulated time (s).
    root
        Root of the model cache (an absolute path, shared with the workers).
    """
    from ..control.spec import load_controller_spec
    from .gla import GlaSettings, gust_case, gust_run

    c = gust_case(_case_raw(case), float(length), overrides=overrides or None)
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
                      duration: float = 0.9, scheduler: Any = None,
                      root: str | Path | None = None,
                      progress: bool = False) -> list[dict[str, Any]]:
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
    progress
        Progress bars of the model building and of the tasks (``tqdm.auto``).
    """
    from ..control.spec import load_controller_spec
    from .gla import full_order_model, gust_case

    root = str(Path(root or ".").resolve())
    s = load_controller_spec(spec)
    c = gust_case(case, float(lengths[0]), overrides=overrides or None)
    full = full_order_model(c, root=root, progress=progress)  # built once; tasks load it
    _prewarm_rom(full, s, root, progress)
    text, d = case_text(case), _spec_dict(spec)
    args = [(text, d, float(L), plant, dict(overrides or {}), float(duration), root)
            for L in lengths]
    return run_tasks(sweep_task, args, scheduler, progress)


def run_tasks(fn: Callable[..., Any], args: Sequence[tuple], scheduler: Any = None,
              progress: bool = False) -> list[Any]:
    """``[fn(*a) for a in args]``, serially or through ``dask.distributed``. Results come back
    in the order of ``args``. Every sweep of this module runs through here.

    Parameters
    ----------
    fn
        A self-contained task function (picklable for Dask).
    args
        One argument tuple per task.
    scheduler
        ``None`` (serial, the default), ``"local"`` (a one-worker, one-thread local cluster in
        this process for the call), a scheduler address (``"tcp://host:8786"``, e.g. of a
        ``LocalCluster(processes=True)`` or of ``dask scheduler``) or a
        ``distributed.Client`` (used as it is, left open).
    progress
        A bar over the tasks as they finish (``tqdm.auto``: in a notebook too).
    """
    from .._progress import bar

    args = [tuple(a) for a in args]
    name = getattr(fn, "__name__", "tasks").replace("_task", "")
    if scheduler is None:
        return [fn(*a) for a in bar(args, progress, desc=f"{name} sweep", unit="task")]
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError:
        raise CaseError("scheduler: dask.distributed is not installed; pip install -e "
                        "'.[dist]' or run the serial sweep (scheduler=None)") from None
    if not isinstance(scheduler, str):  # a Client
        return _gather(scheduler, fn, args, progress, name)
    if scheduler == "local":
        with LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                          dashboard_address=None) as cluster, Client(cluster) as client:
            return _gather(client, fn, args, progress, name)
    with Client(scheduler) as client:
        return _gather(client, fn, args, progress, name)


def _gather(client: Any, fn: Callable[..., Any], args: list[tuple], progress: bool = False,
            name: str = "tasks") -> list[Any]:
    futures = [client.submit(fn, *a, pure=False) for a in args]
    if progress:
        from dask.distributed import as_completed

        from .._progress import bar

        for _ in bar(as_completed(futures), True, total=len(futures), desc=f"{name} sweep",
                     unit="task"):
            pass
    return client.gather(futures)


def _spec_dict(spec: str | Path | Mapping[str, Any]) -> dict[str, Any]:
    """The parsed controller specification (a copy when given a mapping)."""
    if isinstance(spec, Mapping):
        return copy.deepcopy(dict(spec))
    from ..case.load import read_toml

    return read_toml(spec, "controller specification")


def case_text(case: str | Path) -> str:
    """The text of a case file, as the tasks receive it (size-checked, UTF-8).

    Parameters
    ----------
    case
        Case file path.
    """
    from ..io import read_text_file

    return read_text_file(case, "case file")


def _case_raw(text: str) -> dict[str, Any]:
    """The parsed case of a task's case text."""
    return tomllib.loads(text)


def horizon_task(case: str, spec: Mapping[str, Any], horizon: int, enhancement: bool,
                 length: float,
                 plant: str, overrides: dict[str, Any], duration: float,
                 root: str) -> dict[str, Any]:
    """One row of a horizon sweep: the spec with ``mpc.horizon = horizon`` (and
    ``estimator.kind = "prediction_enhancement"`` with ``enhancement``) on the gust of
    ``length``. Self-contained, as :func:`sweep_task`.

    Parameters
    ----------
    case, spec
        The case text and the controller specification's mapping (as :func:`sweep_task`).
    horizon
        MPC horizon (steps).
    enhancement
        Switch the estimator to prediction enhancement.
    length, plant, overrides, duration, root
        As :func:`sweep_task`.
    """
    d = _spec_dict(spec)
    d["mpc"] = {**d.get("mpc", {}), "horizon": int(horizon)}
    if enhancement:
        d["estimator"] = {**d.get("estimator", {}), "kind": "prediction_enhancement"}
    return {"horizon": int(horizon), "prediction_enhancement": bool(enhancement),
            **sweep_task(case, d, length, plant, overrides, duration, root)}


def weighting_task(case: str, spec: Mapping[str, Any], kind: str, weight: float, length: float,
                   plant: str, overrides: dict[str, Any], duration: float,
                   root: str) -> dict[str, Any]:
    """One row of a weighting sweep: ``kind = "input"`` sets ``weights.input = [weight]`` (R),
    ``"outputs"`` multiplies the spec's ``weights.outputs`` by ``weight``.

    Parameters
    ----------
    case, spec
        The case text and the controller specification's mapping (as :func:`sweep_task`).
    kind
        ``"input"`` or ``"outputs"``.
    weight
        The input weight R, or the factor on the output weights (``weights.outputs`` or
        ``weights.output_weights``).
    length, plant, overrides, duration, root
        As :func:`sweep_task`.
    """
    d = _spec_dict(spec)
    w = dict(d.get("weights", {}))
    if kind == "input":
        w["input"] = [float(weight)]
    elif kind == "outputs":
        named = w.get("output_weights")
        base = w.get("outputs")
        if named:
            w["output_weights"] = {k: float(weight) * float(v) for k, v in named.items()}
        elif base is None or base == []:
            raise CaseError(f"{d.get('name', 'spec')}: weights.outputs is not set; an "
                            "output-weight sweep scales it (use kind='input' or a spec with "
                            "output weights)")
        else:
            base = [base] if isinstance(base, (int, float)) else list(base)
            w["outputs"] = [float(weight) * float(b) for b in base]
    else:
        raise CaseError(f"kind = {kind!r}: allowed values are {', '.join(WEIGHT_KINDS)}")
    d["weights"] = w
    return {"weight_kind": kind, "weight": float(weight),
            **sweep_task(case, d, length, plant, overrides, duration, root)}


def _prepare(case: str | Path, spec: str | Path, length: float, overrides: dict | None,
             root: str | Path | None, progress: bool = False) -> str:
    """Build (or load) the full-order model and the spec's ROM once, in the caller."""
    from ..control.spec import load_controller_spec
    from .gla import full_order_model, gust_case

    root = str(Path(root or ".").resolve())
    full = full_order_model(gust_case(str(case), float(length), overrides=overrides or None),
                            root=root, progress=progress)
    _prewarm_rom(full, load_controller_spec(spec), root, progress)
    return root


def horizon_sweep(case: str | Path, spec: str | Path, horizons: Sequence[int], *,
                  prediction_enhancement: bool | Sequence[bool] = False,
                  gust_length: float = 20.0, plant: str = "nonlinear",
                  overrides: dict[str, Any] | None = None, duration: float = 0.9,
                  scheduler: Any = None,
                  root: str | Path | None = None,
                  progress: bool = False) -> list[dict[str, Any]]:
    """The table of an MPC horizon sweep (one row per horizon and enhancement flag,
    :data:`HORIZON_COLUMNS`).

    Parameters
    ----------
    case, spec
        Case file (with a ``[gust]``) and controller specification (an MPC).
    horizons
        MPC horizons (steps).
    prediction_enhancement
        A flag, or several (e.g. ``(False, True)``: both variants at every horizon).
    gust_length
        Gust length (m).
    plant, overrides, duration, scheduler, root, progress
        As :func:`gust_length_sweep`.
    """
    flags = ([bool(prediction_enhancement)] if isinstance(prediction_enhancement, bool)
             else [bool(f) for f in prediction_enhancement])
    root = _prepare(case, spec, gust_length, overrides, root, progress)
    text, d = case_text(case), _spec_dict(spec)
    args = [(text, d, int(h), f, float(gust_length), plant, dict(overrides or {}),
             float(duration), root) for f in flags for h in horizons]
    return run_tasks(horizon_task, args, scheduler, progress)


def weighting_sweep(case: str | Path, spec: str | Path, weights: Sequence[float], *,
                    kind: str = "input", gust_length: float = 20.0, plant: str = "nonlinear",
                    overrides: dict[str, Any] | None = None, duration: float = 0.9,
                    scheduler: Any = None,
                    root: str | Path | None = None,
                    progress: bool = False) -> list[dict[str, Any]]:
    """The table of a weighting sweep (:data:`WEIGHTING_COLUMNS`): input weights R
    (``kind="input"``) or scalings of the output weights (``kind="outputs"``).

    Parameters
    ----------
    case, spec
        Case file (with a ``[gust]``) and controller specification.
    weights
        The swept values (R, or factors on the spec's output weights).
    kind
        ``"input"`` or ``"outputs"``.
    gust_length
        Gust length (m).
    plant, overrides, duration, scheduler, root, progress
        As :func:`gust_length_sweep`.
    """
    if kind not in WEIGHT_KINDS:
        raise CaseError(f"kind = {kind!r}: allowed values are {', '.join(WEIGHT_KINDS)}")
    root = _prepare(case, spec, gust_length, overrides, root, progress)
    text, d = case_text(case), _spec_dict(spec)
    args = [(text, d, kind, float(w), float(gust_length), plant,
             dict(overrides or {}), float(duration), root) for w in weights]
    return run_tasks(weighting_task, args, scheduler, progress)


GRID_COLUMNS = ("controller", "horizon") + COLUMNS
"""The columns of a gust-length x controller x horizon table (``horizon`` ``None`` for an
LQR)."""


def grid_task(case: str, spec: Mapping[str, Any], controller: str, horizon: int | None,
              length: float, plant: str, overrides: dict[str, Any], duration: float,
              root: str) -> dict[str, Any]:
    """One row of a gust-length x controller x horizon sweep (:data:`GRID_COLUMNS`).

    Parameters
    ----------
    case, spec
        The case text and the controller specification's mapping (as :func:`sweep_task`).
    controller
        The controller's name (for the row).
    horizon
        MPC horizon (steps) set in the spec; ``None`` keeps the spec (an LQR).
    length, plant, overrides, duration, root
        As :func:`sweep_task`.
    """
    d = _spec_dict(spec)
    if horizon is not None:
        d["mpc"] = {**d.get("mpc", {}), "horizon": int(horizon)}
    return {"controller": controller, "horizon": None if horizon is None else int(horizon),
            **sweep_task(case, d, length, plant, overrides, duration, root)}


def gust_controller_horizon_sweep(case: str | Path, specs: Sequence[str | Path],
                                  lengths: Sequence[float], horizons: Sequence[int] = (), *,
                                  plant: str = "nonlinear",
                                  overrides: dict[str, Any] | None = None,
                                  duration: float = 0.9, scheduler: Any = None,
                                  root: str | Path | None = None,
                                  progress: bool = False) -> list[dict[str, Any]]:
    """The table of a gust-length x controller x horizon sweep (:data:`GRID_COLUMNS`).

    The full-order model and each spec's ROM are built (or loaded) once here; the tasks ship
    the case text and the spec mappings and load the models from the cache.

    Parameters
    ----------
    case
        Case file (with a ``[gust]``).
    specs
        Controller specification files.
    lengths
        Gust lengths (m).
    horizons
        MPC horizons (steps) tried with every MPC spec; empty: each spec's own horizon. An
        LQR spec gives one row per length (``horizon`` ``None``).
    plant, overrides, duration, scheduler, root, progress
        As :func:`gust_length_sweep`.

    Returns
    -------
    list of dict
        Rows ordered controller, then horizon, then gust length.
    """
    from ..control.spec import load_controller_spec
    from .gla import full_order_model, gust_case

    if not lengths:
        raise CaseError("lengths: give at least one gust length (m)")
    root = str(Path(root or ".").resolve())
    full = full_order_model(gust_case(str(case), float(lengths[0]), overrides=overrides or None),
                            root=root, progress=progress)
    text, args = case_text(case), []
    for spec in specs:
        s = load_controller_spec(spec)
        _prewarm_rom(full, s, root, progress)
        hs: list[int | None] = ([None] if s.kind == "lqr" or not horizons
                                else [int(h) for h in horizons])
        args += [(text, _spec_dict(spec), s.name, h, float(L), plant, dict(overrides or {}),
                  float(duration), root) for h in hs for L in lengths]
    return run_tasks(grid_task, args, scheduler, progress)


# --- flutter --------------------------------------------------------------------------------


def flutter_task(case: str, overrides: dict[str, Any], n_modes: int, speeds: Sequence[float],
                 method: str, k: int, root: str,
                 density: float | None = None) -> dict[str, Any]:
    """One chunk of a flutter sweep: the tracked eigenvalues (rad/s) of the structural modes at
    ``speeds``, started by density continuation at the first speed. Self-contained: the case
    text comes with the task; the modal aerodynamics artifact is loaded from the cache under
    ``root`` by its content hash (or built there, once per key).

    Parameters
    ----------
    case
        The case file's text (:func:`case_text`).
    overrides
        Case overrides (dotted keys).
    n_modes
        In-vacuo modes of the modal aerodynamics.
    speeds
        This chunk's increasing speeds (m/s).
    method
        ``"auto"``, ``"sparse"`` or ``"dense"`` eigen-solves.
    k
        Eigenvalues per shift-and-invert solve.
    root
        Root of the model cache.
    density
        Air density (kg/m^3); default the case's ``flight.density``. The modal aerodynamics
        are nondimensional: one artifact serves every speed and density.
    """
    from ..analysis.pencils import ModalPencil, blas_threads
    from ..analysis.tracking import TrackingOptions, track_modes
    from ..case.load import load_case

    c = load_case(_case_raw(case), overrides or {})
    ma, _ = modal_aero_model(c, n_modes, root=root)
    rho = float(c.flight.density if density is None else density)

    def pencil_at(v: float, r: float) -> Any:
        return ModalPencil(ma, v, r, "zoh")

    if method == "auto":
        method = "dense" if ma.n_aero_states + 2 * ma.n_modes < 600 else "sparse"
    with blas_threads(1):
        points, _ = track_modes(pencil_at, [float(v) for v in speeds], rho,
                                1j * 2.0 * np.pi * ma.basis.frequencies_hz, method,
                                TrackingOptions(k=int(k)), keep_spectra=False)
    lam = np.array([p.track.values for p in points if p.target])
    return {"speeds": [float(v) for v in speeds], "real": lam.real.tolist(),
            "imag": lam.imag.tolist(), "method": method, "density": rho}


STIFFNESS_KEYS = ("EA", "GA", "GA2", "GA3", "GJ", "EI", "EI2", "EI3")
"""The ``[beam]`` stiffnesses that the structural scale factor multiplies."""

BOUNDARY_COLUMNS = ("density", "stiffness_scale", "flutter_speed", "flutter_frequency_hz",
                    "flutter_mode", "unstable_at_start", "min_critical_damping")
"""The columns of a flutter-boundary table (SI units; ``flutter_mode`` 1-based)."""


def stiffness_overrides(beam: Mapping[str, Any], scale: float) -> dict[str, Any]:
    """Overrides that multiply every stiffness of a ``[beam]`` table by ``scale``.

    Every natural frequency scales by ``sqrt(scale)``, the mode shapes and the masses stay:
    at a fixed density the flutter speed and frequency scale by ``sqrt(scale)`` too.

    Parameters
    ----------
    beam
        The case's ``[beam]`` table (after the caller's overrides).
    scale
        The structural scale factor (> 0).
    """
    if not scale > 0:
        raise CaseError(f"stiffness scale {scale}: must be positive")
    out: dict[str, Any] = {}
    for key in STIFFNESS_KEYS:
        v = beam.get(key)
        if v is not None:
            out[f"beam.{key}"] = ([float(scale) * float(x) for x in v] if isinstance(v, list)
                                  else float(scale) * float(v))
    return out


def flutter_boundary_task(case: str, overrides: dict[str, Any], scale: float, density: float,
                          n_modes: int, speeds: Sequence[float], method: str, k: int,
                          root: str) -> dict[str, Any]:
    """One row of a flutter boundary (:data:`BOUNDARY_COLUMNS`): the speeds tracked at one
    density and one structural scale factor, and their first flutter crossing.

    Parameters
    ----------
    case
        The case file's text (:func:`case_text`).
    overrides
        Case overrides (dotted keys), the scaled stiffnesses included
        (:func:`stiffness_overrides`): the task builds or loads that case's modal
        aerodynamics (one build per key in a shared cache).
    scale
        The structural scale factor (for the row).
    density
        Air density (kg/m^3).
    n_modes, speeds, method, k, root
        As :func:`flutter_task`.
    """
    from ..analysis.crossings import DAMPING_TOLERANCE
    from ..analysis.flutter import first_crossing

    out = flutter_task(case, overrides, n_modes, speeds, method, k, root, density=density)
    lam = np.asarray(out["real"]) + 1j * np.asarray(out["imag"])
    _, j, v, f = first_crossing(np.asarray(speeds, float), lam)
    zeta = -lam.real / np.maximum(np.abs(lam), 1e-300)
    damped = np.flatnonzero(np.any(np.abs(zeta) > DAMPING_TOLERANCE, axis=0))
    damped = damped if damped.size else np.arange(lam.shape[1])
    return {"density": float(density), "stiffness_scale": float(scale), "flutter_speed": v,
            "flutter_frequency_hz": f, "flutter_mode": None if j is None else j + 1,
            "unstable_at_start": bool(np.any(zeta[0, damped] < -DAMPING_TOLERANCE)),
            "min_critical_damping": float(zeta[:, damped].min())}


def flutter_boundary_sweep(case: str | Path, speeds: Sequence[float],
                           densities: Sequence[float], scales: Sequence[float] = (1.0,), *,
                           n_modes: int = 4, overrides: dict[str, Any] | None = None,
                           method: str = "auto", k: int = 1, scheduler: Any = None,
                           root: str | Path | None = None,
                           progress: bool = False) -> list[dict[str, Any]]:
    """The flutter boundary over density x structural scale factor (velocity swept in each).

    One task per (density, scale): it tracks the modes through ``speeds`` at that density on
    the case with every ``[beam]`` stiffness times the scale (:func:`stiffness_overrides`) and
    returns the first crossing (:func:`aeroctrl.analysis.flutter.first_crossing`, linear
    interpolation between the requested speeds). The tasks build the modal aerodynamics of
    their scale themselves: with a cache shared by the workers each scale is built once
    (:func:`aeroctrl.io.cached` holds a build lock), and the tasks of the other densities load
    it.

    Parameters
    ----------
    case
        Case file with ``[[surfaces]]`` and ``[beam]``.
    speeds
        At least two increasing positive speeds (m/s).
    densities
        Air densities (kg/m^3, > 0).
    scales
        Structural scale factors (> 0) on the stiffnesses.
    n_modes, overrides, method, k, scheduler, root, progress
        As :func:`flutter_speed_sweep`.

    Returns
    -------
    list of dict
        One row per (scale, density), scales outer, :data:`BOUNDARY_COLUMNS`
        (``flutter_speed`` ``None`` where no mode crosses within ``speeds``).
    """
    from ..case.load import load_case

    sp_ = np.asarray(speeds, float)
    if sp_.size < 2 or np.any(np.diff(sp_) <= 0) or sp_[0] <= 0:
        raise CaseError(f"speeds {sp_.tolist()}: need at least two increasing positive speeds")
    if not all(r > 0 for r in densities):
        raise CaseError(f"densities {list(densities)}: must be positive (kg/m^3)")
    root = str(Path(root or ".").resolve())
    c = load_case(str(case), overrides or {})
    if c.aero is None or c.beam is None:
        raise CaseError(f"{c.source}: a flutter sweep needs [[surfaces]] and [beam]")
    text = case_text(case)
    args = [(text, {**(overrides or {}), **stiffness_overrides(c.raw["beam"], s)}, float(s),
             float(r), int(n_modes), sp_.tolist(), method, int(k), root)
            for s in scales for r in densities]
    return run_tasks(flutter_boundary_task, args, scheduler, progress)


def flutter_speed_sweep(case: str | Path, speeds: Sequence[float], *, chunks: int = 4,
                        n_modes: int = 4, overrides: dict[str, Any] | None = None,
                        method: str = "auto", k: int = 1, scheduler: Any = None,
                        root: str | Path | None = None,
                        progress: bool = False) -> dict[str, Any]:
    """A flutter sweep split into ``chunks`` independent tasks (serial by default).

    Parameters
    ----------
    case
        Case file with ``[[surfaces]]`` and ``[beam]``.
    speeds
        At least two increasing positive speeds (m/s), at the case's density.
    chunks
        Number of tasks (contiguous groups of speeds).
    n_modes
        In-vacuo modes of the modal aerodynamics.
    overrides
        Case overrides (dotted keys).
    method, k
        As :func:`flutter_task`.
    scheduler
        As :func:`run_tasks`.
    root
        Root of the model cache (default the current directory).
    progress
        A bar over the chunks (``tqdm.auto``).

    Returns
    -------
    dict
        ``rows`` (one per speed: ``speed``, ``critical_damping``, ``critical_mode`` (1-based),
        ``damping_<j>`` and ``frequency_hz_<j>`` per mode; modes neutral at every speed, within
        the damping-ratio band ``1e-6``, are not critical), ``eigenvalues`` ``(ns, nm)``
        complex, ``flutter_speed`` and ``flutter_frequency_hz`` (first crossing by linear
        interpolation, ``None`` if none), ``flutter_mode`` (1-based), ``unstable_at_start``,
        ``method``, ``density``, ``chunks``.
    """
    from ..analysis.crossings import DAMPING_TOLERANCE
    from ..analysis.flutter import first_crossing
    from ..case.load import load_case

    sp_ = np.asarray(speeds, float)
    if sp_.size < 2 or np.any(np.diff(sp_) <= 0) or sp_[0] <= 0:
        raise CaseError(f"speeds {sp_.tolist()}: need at least two increasing positive speeds")
    if chunks < 1:
        raise CaseError(f"chunks = {chunks}: must be a positive integer")
    root = str(Path(root or ".").resolve())
    c = load_case(str(case), overrides or {})
    if c.aero is None or c.beam is None:
        raise CaseError(f"{c.source}: a flutter sweep needs [[surfaces]] and [beam]")
    modal_aero_model(c, n_modes, root=root)  # built once here; tasks load it by hash
    parts = [p for p in np.array_split(sp_, min(chunks, sp_.size)) if p.size]
    text = case_text(case)
    args = [(text, dict(overrides or {}), int(n_modes), p.tolist(), method, int(k), root)
            for p in parts]
    out = run_tasks(flutter_task, args, scheduler, progress)
    lam = np.vstack([np.asarray(o["real"]) + 1j * np.asarray(o["imag"]) for o in out])
    _, j, v, f = first_crossing(sp_, lam)
    zeta = -lam.real / np.maximum(np.abs(lam), 1e-300)
    # undamped modes (neutral within the band at every speed) do not count as critical
    damped = np.flatnonzero(np.any(np.abs(zeta) > DAMPING_TOLERANCE, axis=0))
    damped = damped if damped.size else np.arange(lam.shape[1])
    rows = []
    for i, s in enumerate(sp_):
        crit = damped[int(zeta[i, damped].argmin())]
        row: dict[str, Any] = {"speed": float(s), "critical_damping": float(zeta[i, crit]),
                               "critical_mode": int(crit) + 1}
        for m in range(lam.shape[1]):
            row[f"damping_{m + 1}"] = float(zeta[i, m])
            row[f"frequency_hz_{m + 1}"] = float(lam[i, m].imag / (2 * np.pi))
        rows.append(row)
    return {"rows": rows, "eigenvalues": lam, "flutter_speed": v, "flutter_frequency_hz": f,
            "flutter_mode": None if j is None else j + 1,
            "unstable_at_start": bool(np.any(zeta[0, damped] < -DAMPING_TOLERANCE)),
            "method": out[0]["method"],
            "density": out[0]["density"], "chunks": len(parts)}
