"""The demonstrations of ``aeroctrl demo``: results and figures (the text is the CLI's).

* :func:`run_gla_demo` -- the main job: gust-load alleviation of the Goland wing (thesis 6.3):
  the full-order model and its balanced ROM, open loop, LQR and MPC against the nonlinear plant;
* :func:`run_aerofoil_demo` -- the UVLM against analytical aerodynamics: the unsteady induced
  drag of a plunging and a pitching aerofoil against Garrick (thesis fig 5.3, eq 5.5 errors),
  the lift of a pitching aerofoil against Theodorsen, the lift build-up after an impulsive
  start against Wagner, and the steady lift slope and span efficiency of a wing against
  Helmbold and lifting line.

Both write their figures and ``demo.json`` to the output directory and return the results.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np

from ..aero import theory as T
from ..analysis import aerofoil as A
from ..analysis.steady import planar_wing_case, steady_loads
from ..io import SOURCE_ROOT, write_json_atomic

GLA_DEMO_FILES = ("gla_demo.png", "demo.json")
"""The files :func:`run_gla_demo` writes in its output directory."""
AEROFOIL_DEMO_FILES = ("garrick_drag.png", "wagner.png", "demo.json")
"""The files :func:`run_aerofoil_demo` writes in its output directory."""


def check_demo_output(out: str | Path, files: tuple[str, ...], overwrite: bool = False) -> Path:
    """Check a demo's output directory before the demo runs: not a file, and none of the
    demo's ``files`` in it unless ``overwrite``.

    Parameters
    ----------
    out
        The directory (created by the demo if missing).
    files
        :data:`GLA_DEMO_FILES` or :data:`AEROFOIL_DEMO_FILES`.
    overwrite
        Allow replacing them (``aeroctrl demo --overwrite``).

    Returns
    -------
    Path
        ``out``.

    Raises
    ------
    aeroctrl.errors.SetupError
        One line naming the path.
    """
    from ..errors import SetupError
    from ..io import check_output

    out = Path(out)
    if out.exists() and not out.is_dir():
        raise SetupError(f"--out {out}: not a directory")
    for name in files:
        check_output(out / name, overwrite=overwrite, what="demo output")
    return out


QUICK = {"aero.chordwise_panels": 6, "aero.spanwise_panels": 8, "aero.wake_chords": 5.0}
"""The case overrides of ``aeroctrl demo --quick``."""
GLA_WARM_UP_PARTS = ("beam_dense", "beam_band", "aero", "control", "coupling")
"""The parts of :func:`aeroctrl.workflows.warmup.warm_up` whose kernels the GLA demo uses: a
clamped, gravity-free wing of 10 elements with a prescribed wake -- dense beam storage for its
linear model (the serial element driver), band storage for the nonlinear plant's static and
dynamic steps (the band system kernel, ``beam_band``). A cold demo run in one process compiles
exactly the specialisations these parts compile or load, nothing else
(``tests/workflows/test_demo_warm_up.py``); ``aero_free`` (the free wake's far field),
``rotations`` (the public rotation kernels with a user's argument types) and the moving-frame
and lumped-mass beam parts are left out. Whatever the parts miss is compiled on use and counted
in the demo's ``compile.in_process``."""


def precompile(parts: tuple[str, ...] = GLA_WARM_UP_PARTS, processes: int | None = None
               ) -> dict[str, Any]:
    """Compile the kernels of ``parts`` in parallel child processes, unless the warm-up stamp
    says they are already in the cache.

    Parameters
    ----------
    parts
        Names of :data:`aeroctrl.workflows.warmup.PARTS`.
    processes
        Child processes (default the number of CPUs; 1 compiles in this process).

    Returns
    -------
    dict
        ``ran`` (bool: whether it compiled), ``wall_s``, ``cpu_s`` (this process and its
        children), ``parts`` and ``parts_cpu_s`` (wall and CPU seconds per part); zeros when
        the cache was warm.
    """
    import os

    from .warmup import is_warm, warm_up

    if is_warm(parts):
        return {"ran": False, "wall_s": 0.0, "cpu_s": 0.0, "parts": {}}
    n = processes if processes is not None else max(1, os.cpu_count() or 1)
    cpu: dict[str, float] = {}
    times = warm_up(parts, processes=n, cpu=cpu)
    return {"ran": True, "wall_s": times.pop("total"), "cpu_s": times.pop("cpu"),
            "processes": n, "parts": times, "parts_cpu_s": cpu}


def compile_share(elapsed_s: float, cpu_s: float, pre: dict[str, Any],
                  meter: dict[str, Any]) -> dict[str, Any]:
    """The JIT compilation's share of a demo run.

    Parameters
    ----------
    elapsed_s, cpu_s
        Wall and CPU time of the whole run (s; CPU of this process and its children).
    pre
        The result of :func:`precompile` (compilation in child processes).
    meter
        :meth:`aeroctrl.workflows.warmup.CompileMeter.summary` of the run in this process.

    Returns
    -------
    dict
        ``wall_s``, ``cpu_s`` (compiling: the child processes' warm-up plus this process's
        own compilations), ``compute_wall_s``, ``compute_cpu_s`` (the rest),
        ``share_wall``, ``share_cpu`` (fractions of the run), ``precompile`` (``pre``) and
        ``in_process`` (``meter`` without its per-kernel table: ``kernels``,
        ``specialisations``, ``wall_s``, ``cpu_s``).
    """
    wall = pre["wall_s"] + meter["wall_s"]
    cpu = pre["cpu_s"] + meter["cpu_s"]
    return {"wall_s": wall, "cpu_s": cpu, "compute_wall_s": elapsed_s - wall,
            "compute_cpu_s": cpu_s - cpu, "share_wall": wall / elapsed_s if elapsed_s else 0.0,
            "share_cpu": cpu / cpu_s if cpu_s else 0.0, "precompile": pre,
            "in_process": {k: v for k, v in meter.items() if k != "by_kernel"}}


def compile_text(result: dict[str, Any]) -> str:
    """The demo's line on compilation: ``JIT compile: ... s of ... s wall (..%), ...``.

    Parameters
    ----------
    result
        A demo result with ``compile`` (:func:`compile_share`), ``elapsed_s`` and ``cpu_s``.

    Returns
    -------
    str
        One line.
    """
    c = result["compile"]
    where = ("parallel warm-up of the kernels, then cache loads" if c["precompile"]["ran"]
             else "kernels loaded from the cache" if c["wall_s"] == 0 else "compiled on use")
    return (f"JIT compile: {c['wall_s']:.1f} s of {result['elapsed_s']:.1f} s wall "
            f"({100 * c['share_wall']:.0f} %), {c['cpu_s']:.1f} s of {result['cpu_s']:.1f} s "
            f"CPU ({100 * c['share_cpu']:.0f} %); {where}; computing {c['compute_wall_s']:.1f} s "
            "wall")


def run_gla_demo(out: Path, quick: bool = False, progress: bool = False,
                 root: str | Path | None = None, processes: int | None = None
                 ) -> dict[str, Any]:
    """The gust-load alleviation demo (``aeroctrl demo``).

    Parameters
    ----------
    out
        Directory of the figure and ``demo.json``.
    quick
        Coarse discretisation and 0.5 s instead of 0.9 s.
    progress
        Print stage timings as they happen.
    root
        Root of the model cache (default the current directory, ``models/generated``).
    processes
        Child processes that compile the demo's kernels first when the cache lacks them
        (:func:`precompile`; default the number of CPUs).

    Returns
    -------
    dict
        ``runs`` (open loop, LQR, MPC: peaks, changes from the open loop, flap use, controller
        time), the grid, model sizes, stage times, ``figures``, ``results``, ``elapsed_s``,
        ``cpu_s`` and ``compile`` (:func:`compile_share`: JIT compilation against computing).
    """
    from .warmup import CompileMeter, cpu_seconds

    out = Path(out)
    t0, c0 = time.perf_counter(), cpu_seconds()
    with CompileMeter() as meter:
        t = time.perf_counter()
        pre = precompile(processes=processes)
        stages = {"JIT warm-up (parallel)": time.perf_counter() - t} if pre["ran"] else {}
        if progress and pre["ran"]:
            print(f"  JIT warm-up (parallel): {stages['JIT warm-up (parallel)']:.1f} s",
                  flush=True)
        results = _gla_demo(out, quick, progress, root, stages)
    results["elapsed_s"] = time.perf_counter() - t0
    results["cpu_s"] = cpu_seconds() - c0
    results["compile"] = compile_share(results["elapsed_s"], results["cpu_s"], pre,
                                       meter.summary())
    results["compile"]["in_process"]["by_kernel"] = meter.by_kernel
    write_json_atomic(out / "demo.json", results, indent=2)
    return results


def _gla_demo(out: Path, quick: bool, progress: bool, root: str | Path | None,
              stages: dict[str, float]) -> dict[str, Any]:
    """The computation of :func:`run_gla_demo` (its results without the times of the whole)."""
    from ..control.spec import load_controller_spec
    from ..plotting import time_histories
    from . import gla

    def stage(name: str, since: float) -> float:
        now = time.perf_counter()
        stages[name] = now - since
        if progress:
            print(f"  {name}: {now - since:.1f} s", flush=True)
        return now

    case = gla.gust_case(SOURCE_ROOT / "models" / "goland_gla.toml", gla.CRITICAL_LENGTH,
                         overrides=QUICK if quick else None)
    settings = gla.GlaSettings(duration=0.5 if quick else gla.DURATION)
    t = time.perf_counter()
    full = gla.full_order_model(case, settings, root=root)
    t = stage("full-order model" + (" (loaded)" if full.build_time_s == 0 else ""), t)
    # low-rank balancing for the large model: the frequency-limited Gramians from impulse
    # responses (aeroctrl.rom.frequency_lowrank) instead of the Schur form and the matrix
    # logarithm; at 2172 states the ROM's in-band response agrees with the dense one's to 1e-6,
    # the runs' peaks to 5e-7 and their changes from the open loop to 4e-6 relative (MPC's peak
    # bending +12.7918 % against +12.7919 %), at 20-33 s of CPU instead of 50-230 s
    # (studies/results/gla_rom_lowrank.json)
    algorithm = "lowrank" if full.n_states > 1000 else "dense"
    rom = gla.reduced_models(full, [8], settings.rom_method, algorithm=algorithm, root=root)[0]
    t = stage("balanced ROM", t)
    su = gla.setup(case, "nonlinear", 8, settings=settings, full=full, rom=rom)
    t = stage("nonlinear plant (static reference)", t)
    specs = {"LQR": load_controller_spec(SOURCE_ROOT / "controllers" / "goland_gla_lqr.toml"),
             "MPC": load_controller_spec(SOURCE_ROOT / "controllers" / "goland_gla_mpc.toml")}
    runs = {"open loop": su.open_loop()}
    t = stage("open loop", t)
    for name, spec in specs.items():
        runs[name] = su.closed_loop(spec, label=name)
        t = stage(name, t)
    ol = runs["open loop"]
    table = {"open loop": gla.run_summary(ol)}
    table.update({k: gla.run_summary(v, ol) for k, v in runs.items() if k != "open loop"})
    out = Path(out)
    fig = time_histories({k: {"time": r.time, "outputs": r.outputs, "flap": r.flap}
                          for k, r in runs.items()}, out / "gla_demo.png",
                         f"Goland wing, 140 m/s, 20 m '1-cos' gust of {gla.U_DESIGN} m/s, "
                         f"nonlinear plant; {rom.order}-state ROM of {full.n_states} states "
                         f"(M = {case.aero.chordwise_panels}, N = {case.aero.spanwise_panels})")
    results: dict[str, Any] = {
        "demo": "gla", "case": case.name, "quick": quick,
        "grid": {"M": case.aero.chordwise_panels, "N": case.aero.spanwise_panels,
                 "dt": case.aero.time_step, "steps": su.steps},
        "full_order_states": full.n_states, "rom_order": rom.order, "rom_method": rom.method,
        "runs": table, "figures": [str(fig)], "stages_s": stages,
        "thesis": "unit state weights: peak torsion -25 %, peak bending +13 %, LQR saturates, "
                  "MPC does not (figs 6.10-6.11)"}
    results["results"] = str(out / "demo.json")
    return results


def run_aerofoil_demo(out: Path, quick: bool = False, progress: bool = False
                      ) -> dict[str, Any]:
    """The UVLM against analytical aerodynamics (``aeroctrl demo --aerofoil``).

    Parameters
    ----------
    out
        Directory of the figures and ``demo.json``.
    quick
        M = 8 chordwise panels instead of 16, a coarser wing.
    progress
        Progress bars.

    Returns
    -------
    dict
        ``garrick`` (per case: motion, reduced frequency, amplitude, force method, RMS error,
        mean Cd and Garrick's), ``theodorsen`` (per k: CL/alpha amplitude and phase against
        Theodorsen's), ``wagner_max_error``, ``elliptic_wing``, ``figures``, ``results``,
        ``elapsed_s``.
    """
    from ..plotting import plot_garrick_drag, plot_wagner

    t0 = time.perf_counter()
    m = 8 if quick else 16
    results: dict[str, Any] = {"demo": "aerofoil", "chordwise_panels": m}
    garrick_cases = [("plunge", 0.1, 0.2), ("plunge", 1.0, 0.02), ("pitch", 0.1, 1.0),
                     ("pitch", 1.0, 1.0)]
    runs: dict[str, Any] = {}
    garrick = []
    for motion, k, amp in garrick_cases:
        for method in ("joukowski", "katz_plotkin"):
            wake = 100.0 if k < 0.5 else 30.0
            r = A.garrick(motion, k, amp, m, method, wake_chords=wake, periods=3,
                          progress=progress)
            runs[f"{motion}_k{k:g}_{method}"] = r
            garrick.append({"motion": motion, "reduced_frequency": k, "amplitude": amp,
                            "amplitude_unit": "h/b" if motion == "plunge" else "deg",
                            "method": method, "rms_error": r.error,
                            "mean_cd": r.extra["mean_cd"],
                            "mean_cd_garrick": r.extra["mean_cd_garrick"]})
    results["garrick"] = garrick
    results["garrick_rms_error"] = {k: v.error for k, v in runs.items()}
    results["theodorsen"] = {}
    for k in (0.1, 0.5):
        r = A.theodorsen_pitch(k, m, periods=3, progress=progress)
        h, h_ref = r.extra["cl_alpha"], r.extra["cl_alpha_theodorsen"]
        results["theodorsen"][f"k{k:g}"] = {
            "reduced_frequency": k, "amplitude_error": r.error,
            "phase_error_deg": r.extra["phase_error_deg"], "cl_alpha_amplitude": abs(h),
            "theodorsen_amplitude": abs(h_ref), "phase_deg": float(np.degrees(np.angle(h))),
            "theodorsen_phase_deg": float(np.degrees(np.angle(h_ref)))}
    w = A.wagner(m, chords=20.0, progress=progress)
    results["wagner_max_error"] = w.error
    ar = 8.0
    wing = steady_loads(planar_wing_case(ar, 4 if quick else 8, 16 if quick else 32,
                                         planform="elliptic", stations=129))
    results["elliptic_wing"] = {"aspect_ratio": ar, "lift_slope": wing.lift_slope,
                                "helmbold": float(T.helmbold(ar)),
                                "span_efficiency": wing.span_efficiency}
    out = Path(out)
    panels = {}
    for motion, k, amp in garrick_cases:
        j = runs[f"{motion}_k{k:g}_joukowski"]
        kp = runs[f"{motion}_k{k:g}_katz_plotkin"]
        alpha = (np.degrees(np.arctan(k * amp * np.sin(k * j.s))) if motion == "plunge"
                 else amp * np.sin(k * j.s))
        panels[(motion, k)] = (alpha, j.cd, kp.cd, j.reference)
    figures = [plot_garrick_drag(panels, out / "garrick_drag.png"),
               plot_wagner(w.s, w.cl, w.reference, out / "wagner.png")]
    results["figures"] = [str(f) for f in figures]
    results["elapsed_s"] = time.perf_counter() - t0
    results["results"] = str(out / "demo.json")
    write_json_atomic(out / "demo.json", results, indent=2)
    return results
