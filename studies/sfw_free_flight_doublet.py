"""Where the free-flying nonlinear plant leaves the free-flying linear model: the swept flying
wing's response to symmetric elevon doublets of growing amplitude.

Case: ``models/swept_flying_wing.toml`` (thesis 5.4.2, 30 m/s, no gravity) at 4 x 8 panels per
side with a 6-chord wake (dt = 9.58 ms), with a test-only elevon (25 % chord, outer half span,
both sides together: the case file has no control surface), about the untrimmed, undeformed
reference at zero incidence (the reference of the free-flying linear model,
:mod:`aeroctrl.coupling.plant_flight`).  Input: a doublet, ``+a`` for 10 samples then ``-a``
for 10, 100 samples (0.96 s); amplitudes 0.1, 1, 3 and 6 deg, each with Newmark algorithmic
damping ``alpha`` = 0 (the plant's default), 0.005 (the thesis's gust runs) and 0.02, the
linear model built with the same ``alpha``.  For each: the strongly coupled
nonlinear plant (:class:`aeroctrl.coupling.NonlinearPlant`) and the linear model (route (b),
:meth:`aeroctrl.coupling.linear.build.LinearAeroelastic.physical`, scaled by ``a``), the largest
difference of root bending strain, elastic tip displacement, heave velocity, pitch rate and
pitch attitude as a fraction of the linear peak, the plant's forward velocity (zero in the
linear model: induced drag, second order), its peak local incidence and its FSI evaluations per
step -- or, where the free-flying beam's Newton iterations fail
(:class:`~aeroctrl.errors.ConvergenceError`), the step at which they did.  Without algorithmic
damping the 3 and 6 deg doublets once failed there (steps 29 and 68): the constant-acceleration
predictor of the beam step lands where its Newton matrix is nearly singular and the full
Newton correction overshoots; the step's line search (:func:`aeroctrl.beam.dynamic.step`) now
converges them at the plant's dt (``tests/beam/test_free_newton.py``), the sub-stepping
fallback taking over where it stalls.  The beam's Newton tolerance is :data:`BEAM_TOLERANCE`.

Writes ``studies/results/sfw_free_flight_doublet.json`` and ``sfw_free_flight_doublet.png``
(pitch rate and root bending strain per unit amplitude at ``alpha = 0``, plant against
linear).  Run: ``python studies/sfw_free_flight_doublet.py`` (about a minute).
"""

from __future__ import annotations

import time
import tomllib
from pathlib import Path

import numpy as np

from aeroctrl import load_case
from aeroctrl.coupling import LinearSettings, NonlinearPlant, PlantSettings, build_linear
from aeroctrl.errors import ConvergenceError
from aeroctrl.io import write_json_atomic
from aeroctrl.plotting import save_figure

OUT = Path(__file__).resolve().parent / "results"
CASE = Path(__file__).resolve().parents[1] / "models" / "swept_flying_wing.toml"
LATTICE = {"chordwise_panels": 4, "spanwise_panels": 8, "wake_chords": 6.0}
OUTS = ("root_bending_strain", "tip_displacement_z", "body_velocity_z", "pitch_rate",
        "attitude_y")
AMPLITUDES_DEG = (0.1, 1.0, 3.0, 6.0)
DAMPINGS = (0.0, 0.005, 0.02)
FIGURE_DAMPING = 0.0
STEPS, DOUBLET = 100, 10
BEAM_TOLERANCE = 1e-8
"""eps2 of the beam's Newton iterations (the plant's default is 1e-5): relative to the step's
first residual, which at 6 deg reaches 2.7e6 N, 1e-5 leaves ~30 N, enough to stall the
interface-load iteration (fsi_tolerance 1e-6) at a relative residual of 2e-4 (step 72, Newmark
damping 0, measured); 1e-8 keeps the beam's error below the interface tolerance."""


def elevon_case():
    """The SFW case at the study's lattice with the test-only elevon."""
    raw = tomllib.loads(CASE.read_text())
    raw["aero"].update(LATTICE)
    raw["surfaces"][0]["control_surfaces"] = [
        {"name": "elevon", "hinge": 0.75, "span_start": 0.5, "span_end": 1.0}]
    return load_case(raw)


def _doublet(case, alpha: float, a_deg: float, unit: np.ndarray, y_unit: np.ndarray) -> dict:
    """One doublet of ``a_deg`` through the plant with Newmark damping ``alpha``, against the
    linear model's unit response ``y_unit`` (per rad)."""
    a = np.radians(a_deg)
    plant = NonlinearPlant.from_case(case, PlantSettings(
        outputs=OUTS + ("body_velocity_x",), newmark_damping=alpha, tolerance=BEAM_TOLERANCE))
    row = {"newmark_damping": alpha, "amplitude_deg": a_deg, "failed_at_step": None}
    t0 = time.perf_counter()
    try:
        run = plant.run(STEPS, a * unit)
    except ConvergenceError as exc:
        row["failed_at_step"] = len(plant.fsi_history) + 1
        row["failure"] = str(exc).split(" (history")[0]
        return row
    y_lin = a * y_unit
    peak = np.abs(y_lin).max(axis=0)
    err = np.abs(run["y"][:, :len(OUTS)] - y_lin).max(axis=0) / peak
    row.update({"difference_of_linear_peak": dict(zip(OUTS, err.tolist(), strict=True)),
                "linear_peak": dict(zip(OUTS, peak.tolist(), strict=True)),
                "forward_velocity_peak": float(np.abs(run["y"][:, -1]).max()),
                "incidence_peak_deg": float(run["incidence_deg"].max()),
                "fsi_iterations_mean": float(run["fsi_iterations"].mean()),
                "fsi_iterations_max": int(run["fsi_iterations"].max()),
                "run_s": time.perf_counter() - t0, "curve": run["y"][:, :len(OUTS)] / a})
    return row


def main() -> None:
    """Run the doublets, write the JSON and the figure."""
    case = elevon_case()
    lin = build_linear(case, LinearSettings(n_modes=4, gust=False, flap_rate="difference"))
    unit = np.zeros((STEPS, 1))
    unit[:DOUBLET], unit[DOUBLET:2 * DOUBLET] = 1.0, -1.0
    w = np.zeros((STEPS + 1, 1))
    w[1:] = unit  # the command at sample n is the linear model's input w[n+1]
    rows, curves, y_fig = [], {}, None
    for alpha in DAMPINGS:
        model = lin.physical(newmark_damping=alpha, sparse=False)
        cols = [list(model.output_names).index(o) for o in OUTS]
        y_unit = model.simulate(w)[0][:, cols]  # per radian
        if alpha == FIGURE_DAMPING:
            y_fig = y_unit
        for a_deg in AMPLITUDES_DEG:
            row = _doublet(case, alpha, a_deg, unit, y_unit)
            rows.append(row)
            if alpha == FIGURE_DAMPING and "curve" in row:
                curves[a_deg] = row["curve"]
            row.pop("curve", None)
            what = (f"largest difference {100 * max(row['difference_of_linear_peak'].values()):.3f}"
                    f" % of peak, {row['fsi_iterations_mean']:.2f} FSI evaluations/step"
                    if row["failed_at_step"] is None else
                    f"failed at step {row['failed_at_step']}: {row['failure']}")
            print(f"alpha {alpha:g}, {a_deg:4.1f} deg: {what}", flush=True)
    t = np.arange(STEPS + 1) * lin.sample_time
    OUT.mkdir(parents=True, exist_ok=True)
    write_json_atomic(OUT / "sfw_free_flight_doublet.json", {
        "case": "models/swept_flying_wing.toml + test-only elevon (hinge 0.75, span 0.5-1)",
        "lattice": LATTICE, "dt_s": lin.sample_time, "steps": STEPS,
        "doublet_samples": DOUBLET, "beam_tolerance": BEAM_TOLERANCE,
        "reference": "undeformed, at rest in the moving air, zero incidence, no gravity",
        "outputs": list(OUTS), "runs": rows})
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    fig = Figure(figsize=(9, 3.6))
    axes = fig.subplots(1, 2)
    for ax, name in zip(axes, ("pitch_rate", "root_bending_strain"), strict=True):
        k = OUTS.index(name)
        ax.plot(t, y_fig[:, k], "k-", lw=2, label="linear model")
        for a_deg, y in curves.items():
            ax.plot(t, y[:, k], "--", label=f"plant, {a_deg:g} deg")
        ax.set_xlabel("t (s)")
        ax.set_ylabel(f"{name} per rad of elevon")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.suptitle("SFW, elevon doublet: free-flying nonlinear plant against the linear model "
                 f"(Newmark damping {FIGURE_DAMPING:g})", fontsize=9)
    fig.tight_layout()
    save_figure(fig, OUT / "sfw_free_flight_doublet.png")


if __name__ == "__main__":
    main()
