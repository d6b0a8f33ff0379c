"""``aeroctrl demo --aerofoil``: the UVLM against analytical aerodynamics (the first demo; plain
``aeroctrl demo`` is now the gust-load alleviation demo of :mod:`aeroctrl.gla_demo`).

Runs the nonlinear UVLM on the thesis's verification cases and prints its loads against the
analytical references: the unsteady induced drag of a plunging and a pitching aerofoil against
Garrick (thesis fig 5.3, eq 5.5 errors), the lift of a pitching aerofoil against Theodorsen,
the lift build-up after an impulsive start against Wagner, and the steady lift slope and span
efficiency of a wing against Helmbold and lifting line. Figures and a results JSON are written
to the output directory.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np

from .aero import theory as T
from .analysis import aerofoil as A
from .analysis.steady import planar_wing_case, steady_loads
from .io import write_json_atomic


def run_demo(out: Path, quick: bool = False, progress: bool = False) -> dict[str, Any]:
    """Run the demonstration; returns the results (with a ``_text`` report)."""
    t0 = time.perf_counter()
    m = 8 if quick else 16
    lines = [f"aeroctrl demo: nonlinear UVLM against analytical aerodynamics (M = {m}, "
             f"dt V/c = 1/{m})", ""]
    results: dict[str, Any] = {"chordwise_panels": m}

    lines.append("Unsteady induced drag of a flat-plate aerofoil, RMS error against Garrick "
                 "(thesis eq 5.5):")
    garrick_cases = [("plunge", 0.1, 0.2), ("plunge", 1.0, 0.02), ("pitch", 0.1, 1.0),
                     ("pitch", 1.0, 1.0)]
    runs: dict[str, Any] = {}
    for motion, k, amp in garrick_cases:
        for method in ("joukowski", "katz_plotkin"):
            wake = 100.0 if k < 0.5 else 30.0
            r = A.garrick(motion, k, amp, m, method, wake_chords=wake, periods=3,
                          progress=progress)
            key = f"{motion}_k{k:g}_{method}"
            runs[key] = r
            unit = "h/b" if motion == "plunge" else "deg"
            lines.append(f"  {motion:6s} k = {k:<4g} ({unit} = {amp:<4g}) {method:12s} "
                         f"error {100 * r.error:6.2f} %   mean Cd {r.extra['mean_cd']:+.3e} "
                         f"(Garrick {r.extra['mean_cd_garrick']:+.3e})")
    results["garrick_rms_error"] = {k: v.error for k, v in runs.items()}

    lines += ["", "Lift of an aerofoil pitching about its quarter chord against Theodorsen:"]
    results["theodorsen"] = {}
    for k in (0.1, 0.5):
        r = A.theodorsen_pitch(k, m, periods=3, progress=progress)
        h, h_ref = r.extra["cl_alpha"], r.extra["cl_alpha_theodorsen"]
        lines.append(f"  k = {k:<4g} |CL/alpha| = {abs(h):.4f} (Theodorsen {abs(h_ref):.4f}, "
                     f"{100 * r.error:+.2f} %), phase {np.degrees(np.angle(h)):+.2f} deg "
                     f"(Theodorsen {np.degrees(np.angle(h_ref)):+.2f} deg)")
        results["theodorsen"][f"k{k:g}"] = {"amplitude_error": r.error,
                                            "phase_error_deg": r.extra["phase_error_deg"]}

    w = A.wagner(m, chords=20.0, progress=progress)
    lines += ["", f"Impulsive start against Wagner's function: largest difference after two "
              f"chords {100 * w.error:.2f} % of the steady lift"]
    results["wagner_max_error"] = w.error

    ar = 8.0
    wing = steady_loads(planar_wing_case(ar, 4 if quick else 8, 16 if quick else 32,
                                         planform="elliptic", stations=129))
    lines += ["", f"Steady elliptic wing, AR {ar:g}: CL_alpha = {wing.lift_slope:.4f} /rad "
              f"(Helmbold {float(T.helmbold(ar)):.4f}), span efficiency "
              f"{wing.span_efficiency:.3f} (lifting line 1)"]
    results["elliptic_wing"] = {"aspect_ratio": ar, "lift_slope": wing.lift_slope,
                                "helmbold": float(T.helmbold(ar)),
                                "span_efficiency": wing.span_efficiency}

    out = Path(out)
    figures = _figures(out, runs, w)
    results["figures"] = [str(f) for f in figures]
    results["elapsed_s"] = time.perf_counter() - t0
    write_json_atomic(out / "demo.json", {k: v for k, v in results.items()}, indent=2)
    lines += ["", f"figures: {', '.join(str(f) for f in figures)}",
              f"results: {out / 'demo.json'} ({results['elapsed_s']:.1f} s)"]
    results["_text"] = "\n".join(lines)
    return results


def _figures(out: Path, runs: dict[str, Any], wagner: A.Periodic) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(2, 2, figsize=(9, 7), constrained_layout=True)
    panels = [("plunge", 0.1, 0.2), ("plunge", 1.0, 0.02), ("pitch", 0.1, 1.0),
              ("pitch", 1.0, 1.0)]
    for ax, (motion, k, amp) in zip(axes.ravel(), panels, strict=True):
        j = runs[f"{motion}_k{k:g}_joukowski"]
        kp = runs[f"{motion}_k{k:g}_katz_plotkin"]
        if motion == "plunge":
            x = np.degrees(np.arctan(k * amp * np.sin(k * j.s)))
            label = r"$\alpha_{eff}$ [deg]"
        else:
            x = amp * np.sin(k * j.s)
            label = r"$\alpha$ [deg]"
        ax.plot(x, kp.cd, "b--", label="Katz & Plotkin method")
        ax.plot(x, j.cd, "r-", label="Joukowski method")
        ax.plot(x, j.reference, "k:", lw=2, label="Garrick")
        ax.set_xlabel(label)
        ax.set_ylabel(r"$C_d$")
        ax.set_title(f"{motion}, k = {k:g}")
        ax.ticklabel_format(axis="y", style="sci", scilimits=(0, 0))
    axes[0, 0].legend(fontsize=8)
    f1 = out / "garrick_drag.png"
    fig.savefig(f1, dpi=120)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(6, 4), constrained_layout=True)
    ax.plot(wagner.s[1:], wagner.cl[1:], "r-", label="UVLM (Joukowski)")
    ax.plot(wagner.s, wagner.reference, "k:", lw=2, label="Wagner")
    ax.set_xlabel("s = V t / b")
    ax.set_ylabel(r"$C_l / C_{l,\infty}$")
    ax.set_ylim(0.4, 1.05)
    ax.legend()
    ax.set_title("Impulsive start of a flat plate")
    f2 = out / "wagner.png"
    fig.savefig(f2, dpi=120)
    plt.close(fig)
    return [f1, f2]
