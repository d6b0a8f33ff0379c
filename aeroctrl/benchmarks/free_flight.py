"""Benchmark: the nonlinear plant flying freely (free-flying UVLM-beam time stepping, strongly
coupled) and the build of its free-flying linear model.

Case: the swept flying wing (models/swept_flying_wing.toml, thesis 5.4.2, 30 m/s, no gravity,
zero incidence: the untrimmed reference of :mod:`aeroctrl.coupling.plant_flight`) with a small
'1 - cos' gust (1 m/s, 10 m) to move it:

* ``coarse``: 4 x 8 panels per side, 6-chord prescribed wake (24 rows), dt = 9.583 ms, one
  second of flight (105 steps) -- the lattice of the tests;
* ``case``: the case file's own lattice (8 x 20 per side, 10-chord wake, 80 rows), dt = 4.79
  ms, one second of flight (209 steps).

Each free-flying plant steps alternately with the same wing clamped at its root
(``beam.boundary = "clamped"``, same lattice, gust and settings), so that the machine's load
falls on both alike: the ratio free / clamped of the median step is the cost of the body
freedoms (the beam's full Newton with the rigid-body rows, the moving lattice).  Reported per
plant: wall time per step (min/median/p99/max, ms, after a warm-up step), strong-coupling
interface evaluations per step (mean, max), the time split (beam, interface, UVLM), and the
peak pitch rate and root bending strain (what moved).  The linear model: ``build_linear`` +
``physical()`` (route (b), sparse) with an elevon (a test-only surface, 25 % chord, outer half
span), min/median/p99/max (s) of 3 builds at the coarse lattice and of one at the case's.

No peer: SHARPy (the thesis's code, which flies such models) is not installable here (its
wheel pins numpy < 2 and scipy < 1.14).  Sizes: full (as above), quick (20 steps, coarse
only, one linear build), smoke (5 steps, coarse only, one linear build).

Run:  python -m aeroctrl.benchmarks.free_flight [--quick | --smoke]   (the full run writes
      studies/benchmarks/results/free_flight.json), or aeroctrl bench free_flight
"""

from __future__ import annotations

import sys
import time
import tomllib
from collections.abc import Sequence
from typing import Any

import numpy as np

from aeroctrl.io import SOURCE_ROOT

from . import common

SFW = SOURCE_ROOT / "models" / "swept_flying_wing.toml"
LATTICES = {"coarse": {"chordwise_panels": 4, "spanwise_panels": 8, "wake_chords": 6.0},
            "case": {}}
"""``[aero]`` overrides of the two lattices (``case``: the file's own)."""
STEPS = {"coarse": 105, "case": 209}
"""One second of flight at each lattice."""
GUST = (1.0, 10.0)
"""'1 - cos' gust amplitude (m/s) and length (m)."""
OUTPUTS = ("root_bending_strain", "pitch_rate")
NO_PEER = ("SHARPy's PyPI wheel (ic-sharpy 2.4) pins numpy < 2 and scipy < 1.14, incompatible "
           "with this environment")
BUILDS = 3
"""Repeats of the linear model's build (full size)."""


def _case(lattice: str, boundary: str = "free_flying", elevon: bool = False):
    from aeroctrl import load_case

    raw = tomllib.loads(SFW.read_text())
    raw["aero"].update(LATTICES[lattice])
    raw["beam"]["boundary"] = boundary
    if elevon:
        raw["surfaces"][0]["control_surfaces"] = [
            {"name": "elevon", "hinge": 0.75, "span_start": 0.5, "span_end": 1.0}]
    return load_case(raw)


def run_plants(lattice: str, steps: int, progress: bool = False) -> list[dict[str, Any]]:
    """The free-flying plant and the clamped one, stepped alternately (module docstring).

    Parameters
    ----------
    lattice
        ``"coarse"`` or ``"case"`` (:data:`LATTICES`).
    steps
        Samples of each plant.
    progress
        Progress bar.

    Returns
    -------
    list
        One record per plant (free flying first).
    """
    from aeroctrl.aero.gusts import one_minus_cos
    from aeroctrl.coupling import NonlinearPlant, PlantSettings
    from aeroctrl.coupling.model import build_aeroelastic

    plants, setup, warm = {}, {}, {}
    for boundary in ("free_flying", "clamped"):
        case = _case(lattice, boundary)
        gust = one_minus_cos(*GUST, lattice=build_aeroelastic(case).lattice)
        outs = OUTPUTS if boundary == "free_flying" else OUTPUTS[:1]
        t0 = time.perf_counter()
        plants[boundary] = NonlinearPlant.from_case(case, PlantSettings(outputs=outs),
                                                    gust=gust)
        setup[boundary] = time.perf_counter() - t0
        warm[boundary] = plants[boundary].warm_up()
    times: dict[str, list[float]] = {b: [] for b in plants}
    peaks = {b: np.zeros(plants[b].n_outputs) for b in plants}
    it = range(steps)
    if progress:
        from .._progress import bar

        it = bar(it, True, desc=f"free-flying plant ({lattice})", unit="step")
    for _ in it:
        for b, plant in plants.items():
            t0 = time.perf_counter()
            y = plant.step()
            times[b].append(time.perf_counter() - t0)
            peaks[b] = np.maximum(peaks[b], np.abs(y))
    out = []
    for b, plant in plants.items():
        tm = plant.timing
        iters = np.array([r.iterations for r in plant.fsi_history], dtype=float)
        case = plant.system.case
        out.append({
            "name": f"aeroctrl plant step, swept flying wing {lattice} lattice, "
                    f"{b.replace('_', ' ')} (1 thread)",
            **common.stats(times[b], "ms"), "peer": False, "lattice": lattice,
            "boundary": b, "steps": steps, "flight_time_s": steps * plant.dt,
            "total_s": float(np.sum(times[b])), "setup_s": setup[b], "warm_s": warm[b],
            "panels": case.panels, "wake_rings": case.wake_rings,
            "wake_rows": case.aero.wake_panels, "beam_dofs": plant.system.model.n_dof,
            "dt": plant.dt, "velocity": case.flight.velocity,
            "fsi_iterations": {"mean": float(iters.mean()), "max": int(iters.max())},
            "fsi_residual_max": float(max(r.residual for r in plant.fsi_history)),
            "breakdown_s": {"beam_step": tm["structure"], "interface": tm["interface"],
                            "uvlm_step": tm["aerodynamics"]},
            "peak_outputs": dict(zip(plant.output_names, peaks[b].tolist(), strict=True)),
            "far_wake_interpolation": _far_wake_counts(plant, steps)})
    return out


def _far_wake_counts(plant, steps: int) -> dict[str, Any]:
    """How the plant's far-wake interpolation went (:class:`~aeroctrl.aero.far_wake_interp.
    FarWakeCounts`, over the ``steps`` and the plant's first step), and the fraction of its far
    wakes evaluated at every target instead of interpolated (a failed check, the shortcut or
    after failed checks)."""
    c = plant.far_plans.counts()
    direct = c.fallbacks + c.all_direct + c.skipped
    calls = c.evaluations + c.all_direct + c.skipped
    return {**c.as_dict(), "fallback_fraction": direct / calls if calls else 0.0}


def run_linear_build(lattice: str, repeats: int) -> dict[str, Any]:
    """Build the free-flying linear model ``repeats`` times (module docstring).

    Parameters
    ----------
    lattice
        ``"coarse"`` or ``"case"`` (:data:`LATTICES`).
    repeats
        Builds timed.
    """
    from aeroctrl.coupling import LinearSettings, build_linear

    case = _case(lattice, elevon=True)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        lin = build_linear(case, LinearSettings(n_modes=4, gust=False, flap_rate="difference"))
        sys_ = lin.physical()
        times.append(time.perf_counter() - t0)
    return {"name": "aeroctrl free-flying linear model build (build_linear + physical), swept "
                    f"flying wing {lattice} lattice",
            **common.stats(times, "s"), "peer": False, "lattice": lattice, "repeats": repeats,
            "states": int(sys_.A.shape[0]), "panels": case.panels,
            "outputs": list(sys_.output_names)}


def run(quick: bool = False, peers: bool = True, progress: bool = False,
        smoke: bool = False) -> dict[str, Any]:
    """Run the benchmark.

    Parameters
    ----------
    quick
        20 steps, coarse lattice only, one linear build.
    peers
        Accepted for the interface of ``aeroctrl bench``; there is no peer.
    progress
        Progress bars.
    smoke
        5 steps, coarse lattice only, one linear build.

    Returns
    -------
    dict
        The JSON-ready result of DESIGN.md's ``bench`` contract (:mod:`.common`).
    """
    size = common.size_name(quick, smoke)
    steps = 5 if smoke else 20 if quick else None
    cases: list[dict[str, Any]] = []
    ratios = {}
    for lattice in (("coarse",) if steps else ("coarse", "case")):
        free, clamped = run_plants(lattice, steps or STEPS[lattice], progress)
        cases += [free, clamped]
        ratios[lattice] = {"median_step": free["median"] / clamped["median"],
                           "total": free["total_s"] / clamped["total_s"]}
        print(f"  {free['name']}: median {free['median']:.2f} ms/step, "
              f"{free['fsi_iterations']['mean']:.2f} evaluations/step; clamped "
              f"{clamped['median']:.2f} ms/step", file=sys.stderr, flush=True)
    cases.append(run_linear_build("coarse", 1 if steps else BUILDS))
    if not steps:
        cases.append(run_linear_build("case", 1))
    return {**common.result_header("free_flight", size, {}, NO_PEER), "cases": cases,
            "free_vs_clamped": ratios,
            "goal": "one second of free flight of the coarse SFW in seconds; the strong "
                    "coupling converges with the body freedoms"}


def format_table(result: dict[str, Any]) -> str:
    """The text of a result: the cases, iterations and the free / clamped ratios.

    Parameters
    ----------
    result
        The result of :func:`run`.
    """
    rows = [f"{'case':84s} {'min':>8s} {'median':>8s} {'p99':>8s} {'max':>8s}  unit"]
    for c in result["cases"]:
        extra = ""
        if "fsi_iterations" in c:
            extra = (f"  {c['total_s']:.2f} s / {c['steps']} steps, "
                     f"{c['fsi_iterations']['mean']:.2f} (max {c['fsi_iterations']['max']}) "
                     "evaluations/step")
            fw = c.get("far_wake_interpolation")
            if fw is not None:
                extra += (f", far wake interpolated {fw['interpolated']}, direct "
                          f"{fw['fallback_fraction']:.0%} of steps")
        rows.append(f"{c['name']:84s} {c['min']:8.2f} {c['median']:8.2f} {c['p99']:8.2f} "
                    f"{c['max']:8.2f}  {c['unit']:4s}{extra}")
    for lattice, r in result["free_vs_clamped"].items():
        rows.append(f"free flying / clamped ({lattice} lattice): median step "
                    f"{r['median_step']:.2f}x, total {r['total']:.2f}x")
    rows.append(common.format_peers(result))
    return "\n".join(rows)


def main(argv: Sequence[str] | None = None) -> None:
    """``python -m aeroctrl.benchmarks.free_flight [--quick | --smoke] [--output PATH]``.

    Parameters
    ----------
    argv
        Arguments (default ``sys.argv[1:]``).
    """
    common.bench_main("free_flight", run, format_table, argv)


if __name__ == "__main__":
    main()
