"""Scaling laws of the timing benchmarks: each benchmark's cost at three or more sizes, the
power law ``t = c n**p`` fitted through them (:func:`.common.fit_power_law`) and a log-log
figure, so that the cost of a bigger case can be predicted.

Laws (``size variable``: the sizes; what is timed):

* ``uvlm`` -- prescribed-wake step vs panels (``M x N`` = 4 x 12, 8 x 25, 12 x 38, 16 x 50,
  12 steps from rest: the wake grows to 12 rows) and prescribed- and free-wake step vs wake
  rows (8 x 20 wing, one 80-step run each, the wake capped at 10 chords = 80 rows; the cost
  at ``w`` rows is the median of the steps whose wake had ``w (1 +- 0.1)`` rows, at least
  three); the case and motion of :func:`.uvlm.run_aeroctrl`, one Numba thread;
* ``plant`` -- the nonlinear Goland GLA plant's strongly coupled step (the plant benchmark's
  case and settings) vs panels (``M x N`` = 4 x 8, 6 x 12, 8 x 20, 12 x 30 with the case's
  10-chord wake) and vs wake length (8 x 20 with 2.5, 5 and 10 chords: 20, 40, 80 rows),
  20 steps each after the plant's warm-up, one thread;
* ``linear`` -- assembly of the linearised UVLM (``LinearUVLM(uvlm, reference, scaling)``
  about the loaded 5-deg steady solution of models/goland.toml, the linear benchmark's case)
  vs states: 4 x 8, 6 x 12, 10 x 20, 15 x 30, 20 x 40, in this process, 3 repeats;
* ``rom`` -- low-rank balanced residualisation to r = 12 vs states: 4 x 8, 6 x 12, 8 x 16 and
  10 x 20 measured here (the rom benchmark's worker, one BLAS thread), 15 x 30 and 20 x 40
  from the committed ``rom.json`` (its one-thread CPU times);
* ``flutter`` -- the full 21-speed sparse flutter sweep vs states, one eigenvalue per solve
  (the default of ``modal_flutter``): 4 x 8, 6 x 12, 8 x 16 and 10 x 20 measured here, 20 x 40
  from the committed ``flutter.json``; two per solve (the flutter benchmark's headline case):
  4 x 8, 6 x 12 and 8 x 16 here, 10 x 20 and 20 x 40 committed (wall clock);
* ``mpc`` -- controller time per closed-loop step vs horizon (H = 10 ... 100), every backend
  and peer, from the committed ``mpc.json`` (551 steps x 3 repeats per horizon; not rerun:
  the full run takes minutes);
* ``beam`` -- HALE wing static solve and one dynamic step vs elements (10, 20, 30, 40), the
  beam benchmark's load and time step (at 60 elements the dynamic step's Newton iteration
  stops at 30 iterations with a residual of 3.9e-5 against its tolerance of 2.2e-5, so 40 is
  the largest size).

Measured points are CPU times (:func:`time.process_time`) with one Numba and one BLAS
thread -- on a shared machine the fair measure, what an idle core would take -- with the
wall-clock statistics beside them (``wall``); committed points are CPU times where their run
recorded them per sample, else wall clock (``metric``). Every point records where it comes
from (``source``: ``measured`` or ``committed <file>: <case>``) and, when measured, the load
average. The fit is of the medians; ``predicted_2x`` is the law's cost at twice the largest
size (by the fit, and by the slope of the two largest sizes).

Run::

    python -m aeroctrl.benchmarks.scaling [--quick | --smoke] [--only NAME ...]
    aeroctrl bench scaling [--quick | --smoke] [--json]

The full run writes ``studies/benchmarks/results/scaling.json`` and ``scaling_<name>.png``;
``--quick`` measures fewer sizes (not the largest), ``--smoke`` runs ``beam`` at 8, 16 and
24 elements and reads ``mpc`` (seconds; the tests' size).
"""

from __future__ import annotations

import argparse
import json
import time
from collections.abc import Callable, Iterable, Sequence
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from aeroctrl.io import SOURCE_ROOT

from . import common

NAMES = ("uvlm", "plant", "linear", "rom", "flutter", "mpc", "beam")
"""The benchmarks that have scaling laws (:data:`RUNNERS`)."""
GOLAND_GLA = SOURCE_ROOT / "models" / "goland_gla.toml"
HALE = SOURCE_ROOT / "models" / "hale_wing.toml"


# --- one law ----------------------------------------------------------------------------------
def point(size: float, cpu_s: Sequence[float], wall_s: Sequence[float], unit: str,
          source: str = "measured", **extra: Any) -> dict[str, Any]:
    """One ``(size, cost)`` point of a law from timing samples: the statistics of the CPU time
    (the fair measure on a shared machine: one Numba and one BLAS thread, so that it is the
    wall time of an idle core), the wall-clock ones under ``wall``.

    Parameters
    ----------
    size
        The size (the law's variable).
    cpu_s, wall_s
        CPU-time and wall-clock samples (s), the same calls.
    unit
        Unit of the statistics (``"s"``, ``"ms"``, ``"us"``).
    source
        ``"measured"`` or ``"committed <file>: <case>"``.
    **extra
        Case parameters (grid, load average, ...).

    Returns
    -------
    dict
        ``size``, ``min``, ``median``, ``p99``, ``max`` (CPU), ``unit``, ``metric``
        (``"cpu"``), ``wall`` (its statistics), ``samples``, ``source`` and ``extra``.
    """
    return {"size": float(size), **common.stats(cpu_s, unit), "metric": "cpu",
            "wall": common.stats(wall_s, unit), "samples": len(cpu_s), "source": source,
            **extra}


def committed_point(size: float, case: dict[str, Any], file: str, **extra: Any
                    ) -> dict[str, Any]:
    """A point from a committed benchmark case: the statistics of its CPU times where it has
    them (``cpu_times_s``), else its wall-clock statistics as they are.

    Parameters
    ----------
    size
        The size (the law's variable).
    case
        The case of the committed results (``min``, ``median``, ``p99``, ``max``, ``unit``;
        optionally ``cpu_times_s``, s).
    file
        The results file's name, e.g. ``"rom.json"``.
    **extra
        Case parameters.

    Returns
    -------
    dict
        As :func:`point`, ``metric`` ``"cpu"`` or ``"wall"``, ``source`` ``"committed
        <file>: <case name>"``.
    """
    wall = {k: case[k] for k in ("min", "median", "p99", "max", "unit")}
    head = {"size": float(size), "samples": case.get("repeats"),
            "source": f"committed {file}: {case['name']}"}
    if case.get("cpu_times_s"):
        return {**head, **common.stats(case["cpu_times_s"], case["unit"]), "metric": "cpu",
                "wall": wall, **extra}
    return {**head, **wall, "metric": "wall", **extra}


def law(benchmark: str, name: str, variable: str, what: str,
        points: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """A scaling law: its points (sorted by size, one unit), the power-law fit of the medians
    and the prediction at twice the largest size.

    Parameters
    ----------
    benchmark
        The benchmark's name (:data:`NAMES`).
    name
        The law's name, e.g. ``"prescribed-wake step vs panels"``.
    variable
        The size variable, e.g. ``"panels"``.
    what
        What is timed.
    points
        Points of :func:`point` / :func:`committed_point`, at least two distinct sizes.

    Returns
    -------
    dict
        ``benchmark``, ``name``, ``variable``, ``what``, ``unit``, ``metric`` (``"cpu"``,
        ``"wall"`` or ``"cpu and wall"``), ``points``, ``fit``
        (:func:`.common.fit_power_law`), ``last_pair_exponent`` (the slope between the two
        largest sizes: the local law, where the cost is not one power law), ``predicted_2x``
        (``size``; ``median`` in ``unit`` by the fit, ``median_last_pair`` by the local
        slope).
    """
    unit = points[0]["unit"]
    pts = []
    for p in sorted(points, key=lambda p: p["size"]):
        f = common.UNITS[unit] / common.UNITS[p["unit"]]
        q = {**p, **{k: p[k] * f for k in ("min", "median", "p99", "max")}, "unit": unit}
        if "wall" in p:
            q["wall"] = {**p["wall"], **{k: p["wall"][k] * f
                                         for k in ("min", "median", "p99", "max")},
                         "unit": unit}
        pts.append(q)
    fit = common.fit_power_law([p["size"] for p in pts], [p["median"] for p in pts])
    last = common.fit_power_law([p["size"] for p in pts[-2:]], [p["median"] for p in pts[-2:]])
    big = 2.0 * pts[-1]["size"]
    metrics = sorted({p["metric"] for p in pts})
    return {"benchmark": benchmark, "name": name, "variable": variable, "what": what,
            "unit": unit, "metric": " and ".join(metrics), "points": pts, "fit": fit,
            "last_pair_exponent": last["exponent"],
            "predicted_2x": {"size": big, "median": common.predict_power_law(fit, big),
                             "median_last_pair": pts[-1]["median"] * 2.0 ** last["exponent"]}}


def _committed(name: str) -> dict[str, Any]:
    return json.loads(common.results_path(name).read_text())


def _threads(n: int) -> Any:
    """Numba and BLAS threads for a block: ``with _threads(1): ...``."""
    import contextlib

    import numba
    from threadpoolctl import threadpool_limits

    @contextlib.contextmanager
    def block():
        before = numba.get_num_threads()
        numba.set_num_threads(min(n, numba.config.NUMBA_NUM_THREADS))
        try:
            with threadpool_limits(n):
                yield
        finally:
            numba.set_num_threads(before)

    return block()


def _timed(call: Callable[[], Any], repeats: int) -> tuple[list[float], list[float]]:
    """CPU and wall seconds of ``repeats`` calls of ``call()``."""
    cpu, wall = [], []
    for _ in range(repeats):
        c0, t0 = time.process_time(), time.perf_counter()
        call()
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    return cpu, wall


def _load() -> dict[str, Any]:
    return {"load_average": common.load_average()}


# --- the benchmarks -----------------------------------------------------------------------------
def _uvlm_steps(free: bool, m: int, n: int, steps: int) -> tuple[list[float], list[float]]:
    """The UVLM benchmark's pitching wing (:func:`.uvlm.run_aeroctrl`'s case and motion):
    CPU and wall seconds of each step from rest."""
    from aeroctrl.aero import kinematics as K
    from aeroctrl.aero.uvlm import uvlm_from_case

    from . import uvlm

    uv, _ = uvlm_from_case(uvlm._case(free, m, n, 4.0, 1.0, 10.0))
    kin = K.PitchPlungeFlap(uv.lattice, np.array([0.25, 0.0, 0.0]),
                            pitch=K.harmonic(np.radians(5.0), 2.0 * 10.0))
    gen = uv.run(kin, steps)
    cpu, wall = _timed(lambda: next(gen), steps)
    return cpu, wall


def _uvlm(size: str, progress: bool) -> list[dict[str, Any]]:
    from . import uvlm

    grids = {"full": ((4, 12), (8, 25), (12, 38), (16, 50)), "quick": ((4, 12), (8, 25),
                                                                      (12, 38))}[size]
    uvlm.warm_up()
    pts = []
    with _threads(1):
        for m, n in grids:
            cpu, wall = _uvlm_steps(False, m, n, 12)
            pts.append(point(m * n, cpu, wall, "ms", chordwise=m, spanwise=n, steps=12,
                             **_load()))
        laws = [law("uvlm", "prescribed-wake step vs panels", "panels",
                    "one UVLM step, 12 steps from rest, 1 thread", pts)]
        rows = (10, 20, 40, 80) if size == "full" else (10, 20, 40)
        for free in (False, True):
            cpu, wall = _uvlm_steps(free, 8, 20, max(rows))
            wake = np.minimum(np.arange(1, len(cpu) + 1), 80)  # rows after each step
            pts = []
            for w in rows:
                sel = np.abs(wake - w) <= max(1, round(0.1 * w))
                pts.append(point(w, np.asarray(cpu)[sel], np.asarray(wall)[sel], "ms",
                                 chordwise=8, spanwise=20, **_load()))
            kind = "free" if free else "prescribed"
            laws.append(law("uvlm", f"{kind}-wake step vs wake rows", "wake rows",
                            f"one {kind}-wake UVLM step of an 8 x 20 wing, 1 thread", pts))
    return laws


def _plant_run(overrides: dict[str, Any], steps: int) -> tuple[list[float], list[float], Any]:
    """The plant benchmark's Goland GLA gust run (its settings, strong coupling, 1 thread):
    CPU and wall seconds of ``steps`` steps after the plant's warm-up."""
    from aeroctrl import load_case
    from aeroctrl.aero.gusts import one_minus_cos
    from aeroctrl.coupling import NonlinearPlant, PlantSettings
    from aeroctrl.coupling.model import build_aeroelastic

    from . import plant as bench_plant

    case = load_case(GOLAND_GLA, overrides)
    lattice = build_aeroelastic(case).lattice
    settings = PlantSettings(newmark_damping=0.005, threads=1, outputs=bench_plant.OUTPUTS)
    p = NonlinearPlant.from_case(case, settings,
                                 gust=one_minus_cos(17.07, 20.0, lattice=lattice))
    p.warm_up()
    cpu, wall = _timed(p.step, steps)
    return cpu, wall, case


def _plant(size: str, progress: bool) -> list[dict[str, Any]]:
    grids = ((4, 8), (6, 12), (8, 20), (12, 30)) if size == "full" else ((4, 8), (6, 12),
                                                                          (8, 20))
    pts = []
    with _threads(1):
        for m, n in grids:
            cpu, wall, case = _plant_run({"aero.chordwise_panels": m,
                                          "aero.spanwise_panels": n}, 20)
            pts.append(point(m * n, cpu, wall, "ms", chordwise=m, spanwise=n,
                             wake_rows=case.aero.wake_panels, steps=20, **_load()))
        laws = [law("plant", "strongly coupled step vs panels", "panels",
                    "one Goland GLA plant step (10-chord wake), 1 thread", pts)]
        pts = []
        for c in (2.5, 5.0, 10.0) if size == "full" else (2.5, 5.0):
            cpu, wall, case = _plant_run({"aero.wake_chords": c}, 20)
            pts.append(point(case.aero.wake_panels, cpu, wall, "ms", chordwise=8, spanwise=20,
                             wake_chords=c, steps=20, **_load()))
    laws.append(law("plant", "strongly coupled step vs wake rows", "wake rows",
                    "one Goland GLA plant step, 8 x 20, 1 thread", pts))
    return laws


def _assemble(box: list[Any], uv: Any, ref: Any, scaling: Any) -> None:
    """One ``LinearUVLM`` assembly, kept in ``box`` (the previous one freed first)."""
    from aeroctrl.aero.linear import LinearUVLM

    box.clear()
    box.append(LinearUVLM(uv, ref, scaling))


def _linear(size: str, progress: bool) -> list[dict[str, Any]]:
    """The linear benchmark's assembly (``LinearUVLM(uvlm, reference, scaling)`` about the
    loaded 5-deg steady solution of models/goland.toml) in this process."""
    from aeroctrl import load_case
    from aeroctrl.aero.linear import LinearUVLM
    from aeroctrl.aero.uvlm import uvlm_from_case

    from . import linear

    grids = ((4, 8), (6, 12), (10, 20), (15, 30), (20, 40))
    grids = grids if size == "full" else grids[:3]
    pts = []
    with _threads(1):
        LinearUVLM.from_case(load_case(linear.CASE, {
            "aero.chordwise_panels": 2, "aero.spanwise_panels": 4, "aero.wake_chords": 1.0,
            "flight.alpha_deg": 5.0}))  # warm-up
        for m, n in grids:
            case = load_case(linear.CASE, {"aero.chordwise_panels": m,
                                           "aero.spanwise_panels": n, "flight.alpha_deg": 5.0})
            uv, _ = uvlm_from_case(case)
            ref = uv.steady()
            box: list[Any] = []
            cpu, wall = _timed(partial(_assemble, box, uv, ref, case.scaling), 3)
            pts.append(point(box.pop().n_states, cpu, wall, "s", chordwise=m, spanwise=n,
                             **_load()))
    return [law("linear", "assembly vs states", "states",
                "LinearUVLM assembly of the Goland wing (loaded, 5 deg), 1 thread", pts)]


def _rom(size: str, progress: bool) -> list[dict[str, Any]]:
    from . import rom

    grids = ((4, 8), (6, 12), (8, 16), (10, 20)) if size == "full" else ((4, 8), (6, 12))
    committed = _committed("rom")["cases"]
    laws = []
    for iteration, label in (("wake", "wake recurrence"), ("operator", "operator path")):
        pts = []
        for m, n in grids:
            r = rom._run_worker(rom.Case(m, n, "lowrank", 3, 1, iteration))
            pts.append(point(r["states"], r["cpu_times_s"], r["times_s"], "s", chordwise=m,
                             spanwise=n, blas_threads=1, **_load()))
        measured = {p["size"] for p in pts}
        for c in committed:
            if c.get("algorithm") == "lowrank" and c.get("iteration") == iteration \
                    and c.get("blas_threads") == 1 and float(c["states"]) not in measured:
                pts.append(committed_point(c["states"], c, "rom.json", chordwise=c["chordwise"],
                                           spanwise=c["spanwise"], blas_threads=1))
        laws.append(law("rom", f"low-rank reduction ({label}) vs states", "states",
                        f"balanced residualisation to r = 12 (low-rank, {label}), 1 BLAS thread",
                        pts))
    return laws


def _flutter(size: str, progress: bool) -> list[dict[str, Any]]:
    from . import flutter

    committed = _committed("flutter")["cases"]
    laws = []
    for k, grids, suffix in ((1, ((4, 8), (6, 12), (8, 16), (10, 20)), "_k1"),
                             (2, ((4, 8), (6, 12), (8, 16)), "")):
        grids = grids if size == "full" else grids[:2]
        pts = []
        with _threads(1):
            for m, n in grids:
                ma = flutter._modal_aero(m, n)
                wall, cpu, _ = flutter._sweep(ma, flutter.SPEEDS, 1, progress, k)
                pts.append(point(ma.n_aero_states + 2 * ma.n_modes, cpu, wall, "s",
                                 chordwise=m, spanwise=n, speeds=len(flutter.SPEEDS),
                                 **_load()))
        for c in committed:
            if c["name"].startswith("flutter_sweep_") and c["name"].endswith(suffix) \
                    and (suffix or not c["name"].endswith("_k1")) \
                    and (c["M"], c["N"]) not in grids:
                pts.append(committed_point(c["states"], c, "flutter.json"))
        laws.append(law("flutter", f"21-speed sweep vs states, {k} eigenvalue(s) per solve",
                        "states", f"sparse flutter sweep 80-180 m/s, k = {k}", pts))
    return laws


def _mpc(size: str, progress: bool) -> list[dict[str, Any]]:
    cases = _committed("mpc")["cases"]
    groups: dict[str, list[dict[str, Any]]] = {}
    for c in cases:
        key = c["name"].rsplit(" (H = ", 1)[0]
        groups.setdefault(key, []).append(committed_point(c["horizon"], c, "mpc.json"))
    return [law("mpc", f"{key} vs horizon", "horizon",
                "controller time per closed-loop step, 8 states (committed run)", pts)
            for key, pts in groups.items() if len({p["size"] for p in pts}) >= 3]


def _beam(size: str, progress: bool) -> list[dict[str, Any]]:
    from aeroctrl import load_case
    from aeroctrl.beam import Loads, build_beam, solve_static, step

    from . import beam as bench_beam

    elements = {"full": (10, 20, 30, 40), "quick": (10, 20, 30), "smoke": (8, 16, 24)}[size]
    repeats = {"full": (5, 20), "quick": (3, 10), "smoke": (1, 3)}[size]
    static, dynamic = [], []
    with _threads(1):
        for e in elements:
            case = load_case(HALE, ["beam.mirror=false", f"beam.elements={e}"])
            model = build_beam(case.beam)
            loads = Loads.distributed(model, (0.0, 0.0, bench_beam.LOAD_N_PER_M), follower=True)
            eq = solve_static(model, loads)  # warm-up and the reference
            gust = loads.scaled(1.1)
            dt = case.aero.time_step
            step(model, eq, dt, gust)
            cpu, wall = _timed(partial(solve_static, model, loads), repeats[0])
            static.append(point(e, cpu, wall, "ms", **_load()))
            cpu, wall = _timed(partial(step, model, eq, dt, gust), repeats[1])
            dynamic.append(point(e, cpu, wall, "ms", **_load()))
    return [law("beam", "HALE static solve vs elements", "elements",
                "nonlinear static solution, 25 load steps, 1 thread", static),
            law("beam", "HALE dynamic step vs elements", "elements",
                "one Newmark step after a 10 % load increase, 1 thread", dynamic)]


RUNNERS: dict[str, Callable[[str, bool], list[dict[str, Any]]]] = {
    "uvlm": _uvlm, "plant": _plant, "linear": _linear, "rom": _rom, "flutter": _flutter,
    "mpc": _mpc, "beam": _beam}
"""``name -> runner(size, progress) -> laws``."""
SMOKE = ("beam", "mpc")
"""The benchmarks of the smoke size."""


def run(quick: bool = False, peers: bool = True, progress: bool = False, smoke: bool = False,
        only: Iterable[str] | None = None) -> dict[str, Any]:
    """Run the scaling laws (module docstring).

    Parameters
    ----------
    quick
        Fewer measured sizes (not the largest).
    peers
        Accepted for the interface of ``aeroctrl bench`` (the MPC law has the committed
        peers' horizons; nothing else has a peer).
    progress
        Progress bars where the benchmarks have them.
    smoke
        Only ``beam`` (8, 16, 24 elements) and ``mpc`` (committed; overrides ``quick``).
    only
        Names of :data:`NAMES` to run (default all, or :data:`SMOKE` for ``smoke``).

    Returns
    -------
    dict
        ``benchmark`` (``"scaling"``), ``size``, ``machine``, ``laws`` (:func:`law`), ``cases``
        (the points of every law in the ``bench`` contract, ``peer`` true for the MPC peers),
        ``elapsed_s`` per benchmark.
    """
    size = common.size_name(quick, smoke)
    names = list(only) if only is not None else list(SMOKE if smoke else NAMES)
    unknown = sorted(set(names) - set(NAMES))
    if unknown:
        raise ValueError(f"scaling: unknown benchmark(s) {unknown}; allowed: {', '.join(NAMES)}")
    if smoke and set(names) - set(SMOKE):
        raise ValueError(f"scaling --smoke: only {', '.join(SMOKE)}")
    laws, elapsed = [], {}
    for name in names:
        t0 = time.perf_counter()
        laws.extend(RUNNERS[name](size, progress))
        elapsed[name] = time.perf_counter() - t0
    cases = [{"name": f"{lw['benchmark']} {lw['name']}: {lw['variable']} = {p['size']:g}",
              **{k: p[k] for k in ("min", "median", "p99", "max", "unit")},
              "peer": lw["benchmark"] == "mpc" and not lw["name"].startswith("aeroctrl"),
              "size": p["size"], "source": p["source"]}
             for lw in laws for p in lw["points"]]
    header = common.result_header("scaling", size, {}, "the MPC peers' horizons are read from "
                                  "the committed mpc.json, not rerun", numba_threads_measured=1)
    return {**header, "laws": laws, "cases": cases, "elapsed_s": elapsed}


# --- text, table, figures -----------------------------------------------------------------------
def _ci(fit: dict[str, Any]) -> str:
    lo, hi = fit["exponent_ci"]
    return "n/a" if not np.isfinite(lo) else f"[{lo:.2f}, {hi:.2f}]"


def format_table(result: dict[str, Any]) -> str:
    """The text of a result: one line per law (exponent, interval, residual, prediction).

    Parameters
    ----------
    result
        The result of :func:`run`.

    Returns
    -------
    str
        The lines.
    """
    rows = []
    for lw in result["laws"]:
        f, pts = lw["fit"], lw["points"]
        sizes = ", ".join(f"{p['size']:g}" for p in pts)
        rows.append(f"{lw['benchmark']}: {lw['name']} ({lw['variable']} {sizes}): exponent "
                    f"{f['exponent']:.2f}, 95 % CI {_ci(f)}, log residual "
                    f"{f['residual_rms_log']:.3f}; at {lw['predicted_2x']['size']:g}: "
                    f"{lw['predicted_2x']['median']:.4g} {lw['unit']}")
    return "\n".join(rows)


def markdown_table(result: dict[str, Any]) -> str:
    """The Markdown table of studies/benchmarks/README.md: benchmark, law, sizes (committed
    ones marked ``*``), exponent with its interval, residual, largest median and the
    predicted cost at twice the largest size.

    Parameters
    ----------
    result
        The result of :func:`run`.

    Returns
    -------
    str
        The table (header and one row per law).
    """
    rows = ["| benchmark | law (size variable) | sizes (* committed) | exponent [95 % CI] | "
            "log residual | last-pair exponent | largest: median | predicted at 2x (fit; "
            "last pair) |",
            "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for lw in result["laws"]:
        f, pts, u, big = lw["fit"], lw["points"], lw["unit"], lw["predicted_2x"]
        sizes = ", ".join(f"{p['size']:g}" + ("*" if p["source"] != "measured" else "")
                          for p in pts)
        rows.append(f"| {lw['benchmark']} | {lw['name']} | {sizes} | {f['exponent']:.2f} "
                    f"{_ci(f)} | {f['residual_rms_log']:.3f} | {lw['last_pair_exponent']:.2f} "
                    f"| {pts[-1]['median']:.4g} {u} | {big['median']:.4g}; "
                    f"{big['median_last_pair']:.4g} {u} at {big['size']:g} |")
    return "\n".join(rows)


def plot(result: dict[str, Any], directory: str | Path = common.RESULTS_DIR) -> list[Path]:
    """One log-log figure per benchmark (``scaling_<name>.png``): each law's medians with
    min-max bars (committed points hollow) and its fitted line out to twice the largest size.

    Parameters
    ----------
    result
        The result of :func:`run`.
    directory
        Where the figures go.

    Returns
    -------
    list of Path
        The figures written.
    """
    from matplotlib.figure import Figure

    from aeroctrl.plotting import save_figure

    out = []
    for name in dict.fromkeys(lw["benchmark"] for lw in result["laws"]):
        laws = [lw for lw in result["laws"] if lw["benchmark"] == name]
        variables = list(dict.fromkeys(lw["variable"] for lw in laws))
        wide = any(sum(lw["variable"] == v for lw in laws) > 4 for v in variables)
        fig = Figure(figsize=(6.0 * len(variables) + (4.0 if wide else 0.0), 4.6),
                     layout="constrained")
        axes = np.atleast_1d(fig.subplots(1, len(variables)))
        for ax, var in zip(axes, variables, strict=True):
            for i, lw in enumerate(lw for lw in laws if lw["variable"] == var):
                color = f"C{i % 10}"
                pts, f = lw["points"], lw["fit"]
                n = np.array([p["size"] for p in pts])
                med = np.array([p["median"] for p in pts])
                err = np.array([[p["median"] - p["min"] for p in pts],
                                [p["max"] - p["median"] for p in pts]])
                measured = np.array([p["source"] == "measured" for p in pts])
                ax.errorbar(n, med, yerr=err, fmt="none", ecolor=color, alpha=0.6)
                ax.plot(n[measured], med[measured], "o", color=color)
                ax.plot(n[~measured], med[~measured], "o", mfc="none", color=color)
                x = np.geomspace(n.min(), 2.0 * n.max(), 50)
                ax.plot(x, f["prefactor"] * x ** f["exponent"], "-" if i < 10 else "--",
                        color=color, lw=1, label=f"{lw['name']}: p = {f['exponent']:.2f}")
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.set_xlabel(var)
            metric = {"cpu": "CPU time", "wall": "wall time"}.get(laws[0]["metric"],
                                                                 "CPU or wall time")
            ax.set_ylabel(f"median {metric} ({laws[0]['unit']})")
            ax.grid(True, which="both", alpha=0.3)
            many = sum(lw["variable"] == var for lw in laws) > 4
            ax.legend(fontsize=6 if many else 7, loc="upper left",
                      bbox_to_anchor=(1.02, 1.0) if many else None)
        fig.suptitle(f"bench {name}: cost vs size, fit t = c n^p (filled: measured, hollow: "
                     "committed run)", fontsize=9)
        out.append(save_figure(fig, Path(directory) / f"scaling_{name}.png"))
    return out


def main(argv: Sequence[str] | None = None) -> None:
    """``python -m aeroctrl.benchmarks.scaling [--quick | --smoke] [--only NAME ...]
    [--output PATH]``: the full run writes ``results/scaling.json`` and the figures.

    Parameters
    ----------
    argv
        Arguments (default ``sys.argv[1:]``).
    """
    def add(p: argparse.ArgumentParser) -> None:
        p.add_argument("--only", nargs="+", choices=NAMES, help="these benchmarks only")

    def options(args: argparse.Namespace, path: Path | None) -> dict[str, Any]:
        return {"only": args.only}

    committed = common.results_path("scaling")
    old = json.loads(committed.read_text()) if committed.exists() else None
    result, path = common.bench_main("scaling", run, format_table, argv, add, options)
    if path is not None:
        merged = merge_committed(result, old) if path == committed else result
        if merged is not result:
            common.write_results(merged, path)
            print(f"kept the other benchmarks' laws of the earlier {path.name}")
        for fig in plot(result, path.parent):
            print(f"wrote {fig}")
        print(markdown_table(merged))


def merge_committed(result: dict[str, Any], old: dict[str, Any] | None) -> dict[str, Any]:
    """``result`` with the laws of the benchmarks it did not run taken from an earlier result
    (a run with ``--only`` updates its benchmarks' laws and keeps the others').

    Parameters
    ----------
    result
        The result of :func:`run`.
    old
        The earlier result (the committed ``scaling.json`` before this run; ``None``: none).

    Returns
    -------
    dict
        ``result`` itself when there is nothing to keep, else a new result whose ``laws``,
        ``cases`` and ``elapsed_s`` hold the earlier run's entries of the other benchmarks
        (their laws fitted again from their points, which keep their own load averages;
        ``machine`` is this run's).
    """
    if not old:
        return result
    ran = {lw["benchmark"] for lw in result["laws"]}
    keep = [law(lw["benchmark"], lw["name"], lw["variable"], lw["what"], lw["points"])
            for lw in old.get("laws", []) if lw["benchmark"] not in ran]  # refitted
    if not keep:
        return result
    kept = {lw["benchmark"] for lw in keep}
    order = {name: i for i, name in enumerate(NAMES)}
    laws = sorted(keep + result["laws"], key=lambda lw: order.get(lw["benchmark"], len(order)))
    cases = [c for c in old.get("cases", []) if c["name"].split(" ", 1)[0] in kept]
    elapsed = {k: v for k, v in old.get("elapsed_s", {}).items() if k in kept}
    return {**result, "laws": laws, "cases": cases + result["cases"],
            "elapsed_s": {**elapsed, **result["elapsed_s"]}}


if __name__ == "__main__":
    main()
