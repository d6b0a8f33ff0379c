"""Benchmark: nonlinear UVLM time stepping, aeroctrl against PteraSoftware in the same process.

Case: rectangular flat-plate wing of aspect ratio 4 (chord 1 m, span 4 m), M = 16
chordwise and N = 50 spanwise rings with uniform spacing, pitching about the quarter chord
``alpha = 5 deg sin(omega t)`` at reduced frequency k = 1, V = 10 m/s, dt = c / (M V), 200 steps
from rest with an empty wake truncated at 10 chords (160 rows); prescribed wake and free wake.

Reported per case: wall time per step (min/median/p99/max, after JIT warm-up), Biot-Savart
segment interactions per second, the share of the step spent in the Numba kernels, and the lift
coefficient history. PteraSoftware runs the same wing, panels, steps, wake length and wake type
(see :mod:`~aeroctrl.benchmarks.ptera_peer` for every mismatch). Sizes: ``quick`` runs 20
steps of the same wing, ``smoke`` 6 steps of a 4 x 4 one. Run:

    python -m aeroctrl.benchmarks.uvlm [--quick | --smoke] [--no-peers]   # full: results/uvlm.json
    python -m aeroctrl.benchmarks.uvlm --part ten_chord [--wake prescribed|free]  # merged into it
    aeroctrl bench uvlm [--quick | --smoke] [--no-peers] [--json]
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from . import common

PTERA = "PteraSoftware"
PEERS = {PTERA: "pterasoftware"}
"""The peers: ``{name in results["peers"]: the package it imports}``."""
SIZES = {"full": (16, 50, 200), "quick": (16, 50, 20), "smoke": (4, 4, 6)}
"""``(M chordwise, N spanwise, steps)`` of each size."""
PARTS = ("all", "ten_chord", "long_wake")
"""The parts of a run (:func:`run`)."""
WAKES = ("prescribed", "free")
"""The wakes of the 10-chord cases (``--wake``: one of them, or both)."""
FAR_FIELD_TOLERANCE = 2e-3
"""``UVLMSettings.wake_far_field_tolerance`` of the long-wake far-field case."""
LONG_WAKE_LENGTHS = {"full": (25, 50, 100, 200), "quick": (5, 10, 20), "smoke": (2, 4, 6)}
"""Wake lengths (rows) at which the long-wake step times are compared, per size."""
WINDOW = 9
"""Steps (ending at each wake length) whose median is the step time at that length."""
FIGURE = "uvlm_wake_scaling.png"


def _case(free_wake: bool, m: int, n: int, ar: float, chord: float, velocity: float,
          wake_chords: float = 10.0):
    from aeroctrl import load_case

    span = ar * chord
    return load_case({
        "name": "ar4_pitching",
        "flight": {"velocity": velocity, "density": 1.225},
        "aero": {"chordwise_panels": m, "spanwise_panels": n, "wake_chords": wake_chords,
                 "wake": "free" if free_wake else "prescribed"},
        "surfaces": [{"name": "wing", "span": span, "chord": chord,
                      "origin": [0.0, -0.5 * span, 0.0], "elastic_axis": 0.25}],
    })


def run_aeroctrl(free_wake: bool, steps: int = 200, m: int = 16, n: int = 50, ar: float = 4.0,
                 chord: float = 1.0, velocity: float = 10.0, pitch_deg: float = 5.0,
                 k: float = 1.0, progress: bool = False, wake_chords: float = 10.0,
                 far_field_tolerance: float | None = None) -> dict[str, Any]:
    """One timed run of aeroctrl's UVLM on the benchmark case.

    Parameters
    ----------
    free_wake
        Free wake (else prescribed, convected with the free stream).
    steps
        Time steps from rest.
    m, n
        Chordwise and spanwise rings.
    ar
        Aspect ratio (span / chord).
    chord
        Chord (m).
    velocity
        Free-stream speed (m/s).
    pitch_deg
        Pitch amplitude about the quarter chord (deg, nose up positive).
    k
        Reduced frequency ``omega c / (2 V)``.
    progress
        Show a progress bar.
    wake_chords
        Wake length before truncation (chords); ``steps / m`` or more: never truncated.
    far_field_tolerance
        ``UVLMSettings.wake_far_field_tolerance``: ``None`` exact, else the treecode's.

    Returns
    -------
    dict
        ``step_times_s`` (s, per step), ``cl`` (per step), ``setup_s``, ``run_s`` (s),
        ``run_cpu_s`` (the run's process CPU time, s),
        ``interactions`` (exact Biot-Savart segment interactions), ``kernel_s`` (s in the
        Numba kernels, the treecode included), ``wake_s`` and ``wake_times_s`` (s in the
        wake's induced velocity: in all, per step), ``wake_rows``, ``panels``.
    """
    from aeroctrl.aero import kinematics as K
    from aeroctrl.aero.uvlm import UVLM, uvlm_from_case

    case = _case(free_wake, m, n, ar, chord, velocity, wake_chords)
    t0 = time.perf_counter()
    uv, _ = uvlm_from_case(case)
    if far_field_tolerance is not None:
        uv = UVLM(uv.lattice, replace(uv.settings, wake_far_field_tolerance=far_field_tolerance),
                  uv.atmosphere)
    omega = 2.0 * k * velocity / chord
    kin = K.PitchPlungeFlap(uv.lattice, np.array([0.25 * chord, 0.0, 0.0]),
                            pitch=K.harmonic(np.radians(pitch_deg), omega))
    setup = time.perf_counter() - t0
    qs = case.flight.dynamic_pressure * case.aero.reference_area
    step_times, cl, wake_times = [], [], []
    with common.KernelMeter() as meter:
        gen = uv.run(kin, steps, progress=progress)
        t_run, cpu_run = time.perf_counter(), time.process_time()
        while True:
            t0 = time.perf_counter()
            w0 = meter.wake_s
            try:
                st = next(gen)
            except StopIteration:
                break
            step_times.append(time.perf_counter() - t0)
            wake_times.append(meter.wake_s - w0)
            cl.append(st.loads.force[2] / qs)
        run_s = time.perf_counter() - t_run
        run_cpu_s = time.process_time() - cpu_run
    return {"step_times_s": step_times, "cl": cl, "setup_s": setup, "run_s": run_s,
            "run_cpu_s": run_cpu_s,
            "interactions": meter.interactions, "kernel_s": meter.kernel_s,
            "wake_s": meter.wake_s, "wake_times_s": wake_times,
            "wake_rows": st.wake_rows, "panels": uv.lattice.n_rings}


def warm_up() -> float:
    """Compile (or load from cache) the Numba kernels with a tiny case.

    Returns
    -------
    float
        The wall time it took (s).
    """
    from aeroctrl.aero.kernels import warm_up as warm_kernels

    t0 = time.perf_counter()
    warm_kernels()
    run_aeroctrl(False, steps=3, m=2, n=2)
    run_aeroctrl(True, steps=3, m=2, n=2)
    return time.perf_counter() - t0


def _lift_difference(a: list[float], b: list[float], last: int) -> float:
    """Largest CL difference over the last ``last`` steps relative to the largest |CL|."""
    x, y = np.asarray(a[-last:]), np.asarray(b[-last:])
    return float(np.max(np.abs(x - y)) / np.max(np.abs(y)))


def run(quick: bool = False, peers: bool = True, progress: bool = False,
        smoke: bool = False, part: str = "all", merge_into: str | None = None,
        wakes: Sequence[str] = WAKES) -> dict[str, Any]:
    """Run the benchmark.

    Parameters
    ----------
    quick
        20 steps instead of 200.
    peers
        Run PteraSoftware on the same case.
    progress
        Show progress bars.
    smoke
        6 steps of a 4 x 4 wing (the tests' size; overrides ``quick``).
    part
        ``"all"``, ``"ten_chord"`` (the 10-chord wake cases) or ``"long_wake"`` (the
        untruncated wake: exact and far field against PteraSoftware, :func:`run_long_wake`).
    merge_into
        With ``part="long_wake"``: an earlier result file whose other cases are kept, its
        ``long_wake`` section replaced. With ``part="ten_chord"``: an earlier result file
        whose ``long_wake`` section and the 10-chord cases of the other wakes are kept, those
        of ``wakes`` replaced (ours and the peer's, from this run).
    wakes
        The 10-chord cases' wakes (:data:`WAKES`); one per run keeps a run short.

    Returns
    -------
    dict
        The JSON-ready result of DESIGN.md's ``bench`` contract (:mod:`.common`), plus
        ``jit_warmup_s`` (s), ``cl_history`` (lift coefficient per step of each run) and
        ``long_wake`` (:func:`run_long_wake`).
    """
    import numba

    if part not in PARTS:
        raise ValueError(f"part = {part!r}: allowed values are {', '.join(PARTS)}")
    if not wakes or any(w not in WAKES for w in wakes):
        raise ValueError(f"wakes = {list(wakes)!r}: allowed values are {', '.join(WAKES)}")
    size = common.size_name(quick, smoke)
    if part == "long_wake":
        from aeroctrl.io import read_json

        base = read_json(merge_into) if merge_into is not None and Path(merge_into).exists() \
            else {**common.result_header("uvlm", size, common.peer_table(PEERS, peers),
                                         packages=PEERS.values()), "cases": []}
        base["long_wake"] = run_long_wake(size, peers, progress)
        return base
    m, n, steps = SIZES[size]
    params = {"panels": m * n, "chordwise": m, "spanwise": n, "steps": steps,
              "wake_rows_max": 10 * m, "aspect_ratio": 4.0, "reduced_frequency": 1.0}
    warm = warm_up()
    cases, raw = [], {}
    threads = numba.get_num_threads()
    for wake in (w for w in WAKES if w in wakes):
        free = wake == "free"
        for n_threads in sorted({threads, 1}, reverse=True):
            numba.set_num_threads(n_threads)
            try:
                r = run_aeroctrl(free, steps=steps, m=m, n=n, progress=progress)
            finally:
                numba.set_num_threads(threads)
            label = "" if n_threads == threads else f", {n_threads} thread"
            if n_threads == threads:
                raw[("aeroctrl", wake)] = r
            cases.append({"name": f"aeroctrl uvlm step ({wake} wake{label})",
                          **common.stats(r["step_times_s"], "ms"), "peer": False,
                          "wake": wake, **params, "threads": n_threads,
                          "interactions_per_s": r["interactions"] / r["run_s"],
                          "kernel_fraction": r["kernel_s"] / r["run_s"], "total_s": r["run_s"]})
    status = common.peer_table(PEERS, peers)
    if peers:
        status[PTERA] = _run_peers(cases, raw, steps, m, n, params, progress, wakes)
    load = common.load_average()
    for c in cases:  # a merged file holds rows of several runs
        c["load_average"] = load
    result = {**common.result_header("uvlm", size, status, packages=PEERS.values()),
              "cases": cases, "jit_warmup_s": warm}
    result["cl_history"] = {f"{code} {wake}": r["cl"] for (code, wake), r in raw.items()}
    if part == "all":
        result["long_wake"] = run_long_wake(size, peers, progress)
    elif merge_into is not None and Path(merge_into).exists():
        result = _merge_ten_chord(merge_into, result, wakes)
    return result


def _merge_ten_chord(path: str, new: dict[str, Any], wakes: Sequence[str]) -> dict[str, Any]:
    """``new`` (10-chord cases of ``wakes``) merged into the earlier result file at ``path``:
    its ``long_wake`` section and its 10-chord cases of the other wakes kept."""
    from aeroctrl.io import read_json

    old = read_json(path)
    keep = [c for c in old.get("cases", []) if c.get("wake") not in wakes]
    history = {k: v for k, v in old.get("cl_history", {}).items()
               if k.rsplit(" ", 1)[-1] not in wakes}
    order = {w: i for i, w in enumerate(WAKES)}
    cases = sorted(keep + new["cases"], key=lambda c: (c["peer"], order[c["wake"]]))
    merged = {**old, **new, "cases": cases, "cl_history": {**history, **new["cl_history"]}}
    if "long_wake" in old:
        merged["long_wake"] = old["long_wake"]
    return merged


def _run_peers(cases: list, raw: dict, steps: int, m: int, n: int, params: dict,
               progress: bool, wakes: Sequence[str] = WAKES) -> str:
    """PteraSoftware on the same cases; returns its peer status."""
    import numba

    try:
        from . import ptera_peer
    except ImportError as exc:  # the peer is an optional extra
        return common.not_installed(exc)
    try:
        warm = ptera_peer.warm_up()
        runs = {free: ptera_peer.run_pterasoftware(chordwise_panels=m, spanwise_panels=n,
                                                   steps=steps, free_wake=free)
                for free in (w == "free" for w in WAKES if w in wakes)}
    except Exception as exc:  # recorded in the result; ours are still reported
        return common.failed(exc)
    for free, p in runs.items():
        wake = "free" if free else "prescribed"
        raw[("pterasoftware", wake)] = {"cl": list(p["cl"]), "step_times_s": p["step_times_s"]}
        ours = next(c for c in cases if c["wake"] == wake and not c["peer"]
                    and c["threads"] == numba.get_num_threads())
        single = next(c for c in cases if c["wake"] == wake and not c["peer"]
                      and c["threads"] == 1)
        peer_case = {"name": f"PteraSoftware {p['ptera_version']} step ({wake} wake)",
                     **common.stats(p["step_times_s"], "ms"), "peer": True,
                     "wake": wake, **params, "total_s": p["run_s"], "setup_s": p["setup_s"],
                     "jit_warmup_s": warm, "threads": p["numba_threads"]}
        cases.append(peer_case)
        ours["speedup_vs_pterasoftware_median"] = peer_case["median"] / ours["median"]
        ours["speedup_vs_pterasoftware_total"] = p["run_s"] / ours["total_s"]
        single["speedup_vs_pterasoftware_median"] = peer_case["median"] / single["median"]
        # Ptera's step i is at t = i dt (step 0 solved at rest), ours is at (i + 1) dt.
        period = int(round(np.pi * m))  # steps per period at k = 1, dt = c / (M V)
        last = min(period, steps - 1)
        ours["lift_difference_vs_pterasoftware"] = _lift_difference(
            raw[("aeroctrl", wake)]["cl"][:-1], p["cl"][1:], last)
    return common.RAN


def _at_lengths(times: Sequence[float], rows_of_step: Sequence[int],
                lengths: Sequence[int]) -> list[float]:
    """Median step time (s) over the :data:`WINDOW` steps ending at each wake length."""
    t, r = np.asarray(times), np.asarray(rows_of_step)
    out = []
    for length in lengths:
        sel = (r <= length) & (r > length - WINDOW)
        out.append(float(np.median(t[sel])))
    return out


def _exponent(lengths: Sequence[int], times: Sequence[float]) -> float:
    """Least-squares slope of ``log t`` against ``log L``."""
    return float(np.polyfit(np.log(lengths), np.log(times), 1)[0])


def run_long_wake(size: str = "full", peers: bool = True, progress: bool = False,
                  tolerance: float = FAR_FIELD_TOLERANCE) -> dict[str, Any]:
    """The untruncated prescribed wake: aeroctrl exact, aeroctrl far field, PteraSoftware.

    The wake grows by one row a step to ``steps`` rows (200 at full size). Each code runs
    once; its step time at wake length ``L`` is the median of the :data:`WINDOW` steps ending
    at ``L`` rows (ours: step ``i = 1, 2, ..`` sees ``i`` rows; Ptera's step ``i = 0, 1, ..``
    is solved with ``i``), for the :data:`LONG_WAKE_LENGTHS`, with the fitted exponent of
    ``t ~ L^a``. Writes the log-log figure :data:`FIGURE` next to the committed results (full size).

    Parameters
    ----------
    size
        ``"full"``, ``"quick"`` or ``"smoke"``.
    peers
        Run PteraSoftware too.
    progress
        Show progress bars.
    tolerance
        The far-field case's ``wake_far_field_tolerance``.

    Returns
    -------
    dict
        ``cases`` (per-step statistics, ms), ``scaling`` (step time per wake length, ms,
        and exponents), ``cl_max_difference`` (far field against exact, absolute),
        ``wake_fraction_at_end`` (share of the exact step spent in the wake's induced
        velocity over the last window), ``speedup`` (at the longest wake, of the median step,
        and of the whole run's process CPU time: less sensitive to other load than wall
        time, Ptera's kernels being single-threaded here), ``run_time`` (each run's wall and
        process CPU time, s).
    """
    m, n, steps = SIZES[size]
    lengths = LONG_WAKE_LENGTHS[size]
    warm_up()
    runs = {}
    import numba

    threads = numba.get_num_threads()
    for label, tol, n_threads in (("exact", None, threads), ("far field", tolerance, threads),
                                  ("far field, 1 thread", tolerance, 1)):
        numba.set_num_threads(n_threads)
        try:
            runs[label] = run_aeroctrl(False, steps=steps, m=m, n=n, progress=progress,
                                       wake_chords=steps / m, far_field_tolerance=tol)
        finally:
            numba.set_num_threads(threads)
    rows = {label: list(range(1, steps + 1)) for label in runs}
    cpu = {label: {"run_s": r["run_s"], "run_cpu_s": r["run_cpu_s"]} for label, r in runs.items()}
    times = {label: r["step_times_s"] for label, r in runs.items()}
    status = common.RAN if peers else "skipped (--no-peers)"
    if peers:
        try:
            from . import ptera_peer

            ptera_peer.warm_up()
            p = ptera_peer.run_pterasoftware(chordwise_panels=m, spanwise_panels=n,
                                             steps=steps, wake_chords=steps / m)
            times[PTERA] = p["step_times_s"]
            rows[PTERA] = list(range(steps))
            cpu[PTERA] = {"run_s": p["run_s"], "run_cpu_s": p["run_cpu_s"]}
            version = p["ptera_version"]
        except ImportError as exc:
            status = common.not_installed(exc)
        except Exception as exc:  # recorded; ours are still reported
            status = common.failed(exc)
    params = {"panels": m * n, "chordwise": m, "spanwise": n, "steps": steps,
              "wake_rows_max": steps, "wake": "prescribed"}
    cases = []
    for label, t in times.items():
        name = (f"PteraSoftware {version} step (untruncated wake)" if label == PTERA
                else f"aeroctrl uvlm step (untruncated wake, {label})")
        cases.append({"name": name, **common.stats(t, "ms"), "peer": label == PTERA, **params,
                      **({"far_field_tolerance": tolerance} if "far" in label else {}),
                      **({"threads": 1 if "1 thread" in label else threads}
                         if label != PTERA else {})})
    scaling = {"wake_rows": list(lengths), "window_steps": WINDOW}
    for label, t in times.items():
        at = _at_lengths(t, rows[label], lengths)
        scaling[label] = {"median_ms": [1e3 * x for x in at], "exponent": _exponent(lengths, at)}
        if label in runs:  # the wake's induced velocity alone
            wk = _at_lengths(runs[label]["wake_times_s"], rows[label], lengths)
            scaling[label].update(wake_median_ms=[1e3 * x for x in wk],
                                  wake_exponent=_exponent(lengths, wk))
    ex, ff = runs["exact"], runs["far field"]
    last = slice(-WINDOW, None)
    out = {"cases": cases, "scaling": scaling, "peer_status": status,
           "far_field_tolerance": tolerance, "machine_load": common.load_average(),
           "cl_max_difference": float(np.max(np.abs(np.subtract(ff["cl"], ex["cl"])))),
           "wake_fraction_at_end": {
               label: float(np.sum(r["wake_times_s"][last]) / np.sum(r["step_times_s"][last]))
               for label, r in runs.items()},
           "cl_history": {label: r["cl"] for label, r in runs.items()}, "run_time": cpu}
    longest = {label: v["median_ms"][-1] for label, v in scaling.items()
               if isinstance(v, dict)}
    out["speedup"] = {f"far field vs exact at {lengths[-1]} rows":
                      longest["exact"] / longest["far field"]}
    if PTERA in longest:
        for label in runs:
            out["speedup"][f"{label} vs {PTERA} at {lengths[-1]} rows"] = (
                longest[PTERA] / longest[label])
            out["speedup"][f"{label} vs {PTERA}, median step"] = (
                cases[-1]["median"] / next(c for c in cases if c["name"].endswith(
                    f"{label})"))["median"])
            out["speedup"][f"{label} vs {PTERA}, CPU time of the run"] = (
                cpu[PTERA]["run_cpu_s"] / cpu[label]["run_cpu_s"])
    if size == "full":
        out["figure"] = FIGURE
        _figure(scaling, common.results_path("uvlm").parent / FIGURE, times, rows)
    return out


def _figure(scaling: dict, path: Path, times: dict, rows: dict) -> None:
    """Log-log step time against wake rows: every step, the window medians and the fits."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from aeroctrl.io import atomic_write

    lengths = np.asarray(scaling["wake_rows"], float)
    fig, ax = plt.subplots(figsize=(6.0, 4.2))
    for (label, t), colour in zip(times.items(), ("C0", "C1", "C2", "C3"), strict=False):
        r = np.maximum(np.asarray(rows[label], float), 0.8)
        ax.loglog(r, 1e3 * np.asarray(t), ".", ms=2, alpha=0.35, color=colour)
        med = np.asarray(scaling[label]["median_ms"])
        a = scaling[label]["exponent"]
        fit = np.exp(np.polyval(np.polyfit(np.log(lengths), np.log(med), 1), np.log(lengths)))
        ax.loglog(lengths, med, "o", color=colour, label=f"{label}: L^{a:.2f}")
        ax.loglog(lengths, fit, "-", color=colour, lw=1)
    ax.set_xlabel("wake rows L")
    ax.set_ylabel("step time (ms)")
    ax.set_title("UVLM step, AR 4 wing 16 x 50, prescribed wake")
    ax.legend(fontsize=8)
    ax.grid(True, which="both", lw=0.3)
    fig.tight_layout()
    atomic_write(path, lambda f: fig.savefig(f, format="png", dpi=130))
    plt.close(fig)


def format_table(result: dict[str, Any]) -> str:
    """The text of a result: the cases, speed-ups against PteraSoftware and lift agreement,
    kernel throughput, JIT warm-up and the peers' status.

    Parameters
    ----------
    result
        The result of :func:`run`.

    Returns
    -------
    str
        The lines.
    """
    rows = [common.format_cases(result["cases"], ("wake", "threads", "panels", "steps"))]
    for c in result["cases"]:
        if "speedup_vs_pterasoftware_median" in c:
            text = (f"{c['name']}: {c['speedup_vs_pterasoftware_median']:.1f}x faster than "
                    "PteraSoftware (median step)")
            if "lift_difference_vs_pterasoftware" in c:
                text += (f", lift differs by {100 * c['lift_difference_vs_pterasoftware']:.2f} %"
                         " of max |CL| over the last period")
            rows.append(text)
        if not c["peer"]:
            rows.append(f"{c['name']}: {c['interactions_per_s'] / 1e9:.2f} G segment "
                        f"interactions/s, {100 * c['kernel_fraction']:.0f} % of the time in "
                        f"the Numba kernels")
    if "jit_warmup_s" in result:
        rows.append(f"JIT warm-up (compile or cache load): {result['jit_warmup_s']:.2f} s")
    rows.append(common.format_peers(result))
    lw = result.get("long_wake")
    if lw is not None:
        rows.append("untruncated wake (long_wake):")
        rows.append(common.format_cases(lw["cases"], ("panels", "steps")))
        sc = lw["scaling"]
        for label, v in sc.items():
            if isinstance(v, dict):
                pts = ", ".join(f"L={length}: {t:.1f} ms" for length, t in
                                zip(sc["wake_rows"], v["median_ms"], strict=True))
                rows.append(f"  {label}: {pts}; t ~ L^{v['exponent']:.2f}")
                if "wake_median_ms" in v:
                    pts = ", ".join(f"{t:.1f}" for t in v["wake_median_ms"])
                    rows.append(f"    its wake velocity alone: {pts} ms; "
                                f"t ~ L^{v['wake_exponent']:.2f}")
        rows.extend(f"  speed-up {k}: {v:.1f}x" for k, v in lw["speedup"].items())
        rows.append(f"  far field (tolerance {lw['far_field_tolerance']:g}): max |CL - CL_exact| "
                    f"= {lw['cl_max_difference']:.2e}; wake share of the step at the end: "
                    + ", ".join(f"{k} {100 * v:.0f} %" for k, v in
                                lw["wake_fraction_at_end"].items()))
        rows.extend(f"  {k}: run {v['run_s']:.1f} s wall, {v['run_cpu_s']:.1f} s CPU"
                    for k, v in lw.get("run_time", {}).items())
        rows.append(f"  PteraSoftware: {lw['peer_status']}")
    return "\n".join(rows)


def main(argv: Sequence[str] | None = None) -> None:
    """``python -m aeroctrl.benchmarks.uvlm [--quick | --smoke] [--no-peers] [--output PATH]
    [--part {all,ten_chord,long_wake}]``.

    Parameters
    ----------
    argv
        Arguments (default ``sys.argv[1:]``).
    """
    def add_arguments(p) -> None:
        p.add_argument("--part", choices=PARTS, default="all",
                       help="all, the 10-chord wake cases (merged into an existing result "
                            "file), or the untruncated wake (long_wake, merged likewise)")
        p.add_argument("--wake", choices=("both", *WAKES), default="both",
                       help="with --part ten_chord: the wakes rerun (the others' rows kept)")

    def run_options(args, path: Path | None) -> dict[str, Any]:
        merge = str(path) if args.part != "all" and path is not None else None
        wakes = WAKES if args.wake == "both" else (args.wake,)
        return {"part": args.part, "merge_into": merge, "wakes": wakes}

    common.bench_main("uvlm", run, format_table, argv, add_arguments, run_options)


if __name__ == "__main__":
    main()
