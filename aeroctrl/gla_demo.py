"""``aeroctrl demo``: gust-load alleviation of the Goland wing end to end (thesis 6.3).

Builds (or loads from ``models/generated``) the full-order coupled model of
``models/goland_gla.toml`` and its 8-state balanced ROM, synthesises the saturated LQR and the
MPC (H = 100, |flap| <= 10 deg) of ``controllers/goland_gla_lqr.toml`` and
``controllers/goland_gla_mpc.toml``, flies the nonlinear plant through the critical 20 m
'1 - cos' gust open loop and with each controller, prints a table of peak root strains and
flap use, and writes one figure and a results JSON. ``--quick`` uses M = 6, N = 8 and a 5-chord
wake (seconds); the full size takes a few minutes from a cold cache (the low-rank balanced
reduction of the 2172-state model dominates) and under a minute from a warm one.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from . import gla
from .io import write_json_atomic

ROOT = Path(__file__).resolve().parents[1]
QUICK = {"aero.chordwise_panels": 6, "aero.spanwise_panels": 8, "aero.wake_chords": 5.0}


def run_gla_demo(out: Path, quick: bool = False, progress: bool = False,
                 root: str | Path | None = None) -> dict[str, Any]:
    """Run the demonstration; returns the results (with a ``_text`` report).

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
    """
    from .control.spec import load_controller_spec
    from .gla_plots import time_histories

    t0 = time.perf_counter()
    stages: dict[str, float] = {}

    def stage(name: str, since: float) -> float:
        now = time.perf_counter()
        stages[name] = now - since
        if progress:
            print(f"  {name}: {now - since:.1f} s", flush=True)
        return now

    case = gla.gust_case(ROOT / "models" / "goland_gla.toml", gla.CRITICAL_LENGTH,
                         overrides=QUICK if quick else None)
    settings = gla.GlaSettings(duration=0.5 if quick else gla.DURATION)
    t = time.perf_counter()
    full = gla.full_order_model(case, settings, root=root)
    t = stage("full-order model" + (" (loaded)" if full.build_time_s == 0 else ""), t)
    # low-rank balancing for the large model (same ROM to 1e-9, about 3 times faster cold)
    algorithm = "lowrank" if full.n_states > 1000 else "dense"
    rom = gla.reduced_models(full, [8], settings.rom_method, algorithm=algorithm, root=root)[0]
    t = stage("balanced ROM", t)
    su = gla.setup(case, "nonlinear", 8, settings=settings, full=full, rom=rom)
    t = stage("nonlinear plant (static reference)", t)
    specs = {"LQR": load_controller_spec(ROOT / "controllers" / "goland_gla_lqr.toml"),
             "MPC": load_controller_spec(ROOT / "controllers" / "goland_gla_mpc.toml")}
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
    results["elapsed_s"] = time.perf_counter() - t0
    write_json_atomic(out / "demo.json", results, indent=2)
    results["_text"] = _text(results, out)
    return results


def _text(r: dict[str, Any], out: Path) -> str:
    g = r["grid"]
    lines = [f"aeroctrl demo: gust-load alleviation of the Goland wing (thesis 6.3), M = {g['M']}, "
             f"N = {g['N']}, dt = {1e3 * g['dt']:.3f} ms, {g['steps']} steps; nonlinear plant, "
             f"controllers on a {r['rom_order']}-state balanced ROM of {r['full_order_states']} "
             "states, |flap| <= 10 deg", "",
             f"  {'run':<10} {'torsion 1/m':>12} {'change':>8} {'bending 1/m':>12} {'change':>8} "
             f"{'tip m':>7} {'flap deg':>9} {'deg/s':>7} {'on limit':>9} {'us/step':>8}"]
    for name, s in r["runs"].items():
        ch = s.get("change_vs_open_loop", {})
        ct = s.get("controller_time_us", {})
        lim = s.get("counters", {}).get("saturated", 0)
        lines.append(
            f"  {name:<10} {s['peak_root_torsion_strain']:12.5f} "
            f"{_pct(ch.get('peak_root_torsion_strain')):>8} {s['peak_root_bending_strain']:12.5f} "
            f"{_pct(ch.get('peak_root_bending_strain')):>8} {s['peak_tip_displacement']:7.4f} "
            f"{s['peak_flap_deg']:9.2f} {s['peak_flap_rate_deg_s']:7.0f} {lim:9d} "
            f"{ct.get('median', 0.0):8.1f}")
    lines += ["", "  thesis: " + r["thesis"],
              "  'on limit': commands at +-10 deg (the LQR is clipped there; the MPC plans "
              "within it)",
              f"  figure: {r['figures'][0]}", f"  results: {out / 'demo.json'} "
              f"({r['elapsed_s']:.1f} s)"]
    return "\n".join(lines)


def _pct(x: float | None) -> str:
    return "" if x is None else f"{100 * x:+.1f} %"
