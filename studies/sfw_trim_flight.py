"""The swept flying wing in trimmed level flight: the free-flying nonlinear plant started at the
trim (gravity, thrust, elevator) against the linear model about the same trim.

Case: ``models/swept_flying_wing.toml`` (thesis 5.4.2, 30 m/s, gravity on) at 4 x 8 panels per
side with a 6-chord wake (dt = 9.58 ms), trimmed with thrust
(:func:`aeroctrl.coupling.trim.solve_trim`; elevator = the "outer" surfaces).  The plant
(:class:`aeroctrl.coupling.NonlinearPlant`, ``reference = trim``: thrust as a constant body
load, the trim's flaps as the flap reference, its converged steady wake) and the linear model
(route (b), :meth:`aeroctrl.coupling.linear.build.LinearAeroelastic.physical`, no Newmark
damping, the same trim; its gust delay line interpolated by the cubic, ``gust_interpolation =
"cubic"``, which removes the linear interpolation's 0.2 % small-signal floor of this gust,
``sfw_small_signal.py``) see

* no input for 100 samples (the trim holding level flight: the drift of every flight output);
* an elevator doublet, ``+a`` for 10 samples then ``-a`` for 10, ``a`` = 1e-3 and 1e-2 rad;
* a '1 - cos' vertical gust of 10 m, ``U`` = 0.03 and 0.3 m/s (``w/V`` = 1e-3 and 1e-2), its
  front at the trimmed lattice's leading edge at t = 0 (the linear model's gust reference
  line; input ``w/V`` there at ``t = k dt``).

For each: the largest plant-minus-linear difference of pitch rate, load factor, pitch
attitude, root bending strain, elastic tip displacement and heave velocity as a fraction of
the linear peak.  Writes ``studies/results/sfw_trim_flight.json`` and ``sfw_trim_flight.png``
(pitch rate and load factor per unit input, plant against linear).  Run:
``python studies/sfw_trim_flight.py`` (about three minutes on a loaded 2-core machine).
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from aeroctrl import load_case
from aeroctrl.aero.gusts import gust_input, one_minus_cos
from aeroctrl.coupling import LinearSettings, NonlinearPlant, PlantSettings, build_linear
from aeroctrl.coupling.channels import FLIGHT_OUTPUTS
from aeroctrl.io import write_json_atomic
from aeroctrl.plotting import save_figure

OUT = Path(__file__).resolve().parent / "results"
CASE = Path(__file__).resolve().parents[1] / "models" / "swept_flying_wing.toml"
OVERRIDES = {"aero.chordwise_panels": 4, "aero.spanwise_panels": 8, "aero.wake_chords": 6.0,
             "flight.gravity": True}
PLANT_OUTS = ("pitch_rate", "load_factor", "attitude_y", "root_bending_strain",
              "tip_displacement_z", "body_velocity_z")
LINEAR_OUTS = ("pitch_rate", "load_factor_z", "attitude_y", "root_bending_strain",
               "tip_displacement_z", "body_velocity_z")
STEPS, DOUBLET, ELEVATOR = 100, 10, 1  # inputs (inner, outer, gust w/V)
DOUBLETS_RAD = (1e-3, 1e-2)
GUST_LENGTH = 10.0  # m
GUSTS_WV = (1e-3, 1e-2)
GUST_INTERPOLATION = "cubic"  # the linear model's gust delay line (sfw_small_signal.py)


def _compare(y: np.ndarray, y_lin: np.ndarray) -> dict:
    peak = np.abs(y_lin).max(axis=0)
    err = np.abs(y - y_lin).max(axis=0) / peak
    return {"difference_of_linear_peak": dict(zip(PLANT_OUTS, err.tolist(), strict=True)),
            "linear_peak": dict(zip(PLANT_OUTS, peak.tolist(), strict=True))}


def elevator_doublet(amplitude: float, steps: int, n_inputs: int
                     ) -> tuple[np.ndarray, np.ndarray]:
    """The elevator doublet (rad) of ``DOUBLET`` + ``DOUBLET`` samples: the plant's commands
    ``(steps, 2)`` (inner, outer) and the linear model's inputs ``(steps + 1, n_inputs)`` (the
    command at sample n is the linear model's input w[n+1])."""
    u = np.zeros((steps, 2))
    u[:DOUBLET, ELEVATOR], u[DOUBLET:2 * DOUBLET, ELEVATOR] = amplitude, -amplitude
    w = np.zeros((steps + 1, n_inputs))
    w[1:, :2] = u
    return u, w


def main() -> None:
    """Run the trim, the doublets and the gusts; write the JSON and the figure."""
    case = load_case(CASE, OVERRIDES)
    t0 = time.perf_counter()
    lin = build_linear(case, LinearSettings(n_modes=4, gust=True,
                                            gust_interpolation=GUST_INTERPOLATION))
    t_lin = time.perf_counter() - t0
    sysd = lin.physical(newmark_damping=0.0, sparse=False)
    cols = [list(sysd.output_names).index(o) for o in LINEAR_OUTS]
    trim, system = lin.trim, lin.system
    v, dt = case.flight.velocity, lin.sample_time
    x_ref = float(lin.gust.x_ref)
    settings = PlantSettings(outputs=PLANT_OUTS)

    hold = NonlinearPlant(system, PlantSettings(outputs=FLIGHT_OUTPUTS), reference=trim)
    drift = dict(zip(FLIGHT_OUTPUTS, np.abs(hold.run(STEPS)["y"]).max(axis=0).tolist(),
                     strict=True))
    print("level flight, largest drift:", {k: f"{x:.2g}" for k, x in drift.items()}, flush=True)

    runs, curves = [], {}
    for kind, amps in (("doublet", DOUBLETS_RAD), ("gust", GUSTS_WV)):
        for a in amps:
            w = np.zeros((STEPS + 1, sysd.n_inputs))
            if kind == "doublet":
                u, w = elevator_doublet(a, STEPS, sysd.n_inputs)
                plant = NonlinearPlant(system, settings, reference=trim)
            else:
                u = None
                gust = one_minus_cos(a * v, GUST_LENGTH, front=x_ref)
                w[:, 2] = gust_input(case, STEPS, x_ref, gust)
                plant = NonlinearPlant.from_case(case, settings, gust=gust, reference=trim)
            t1 = time.perf_counter()
            run = plant.run(STEPS, u)
            y_lin = sysd.simulate(w)[0][:, cols]
            row = {"input": kind, "amplitude": a,
                   "unit": "rad" if kind == "doublet" else "w/V",
                   **_compare(run["y"], y_lin),
                   "fsi_iterations_mean": float(run["fsi_iterations"].mean()),
                   "run_s": time.perf_counter() - t1}
            runs.append(row)
            curves[(kind, a)] = (run["y"] / a, y_lin / a)
            worst = max(row["difference_of_linear_peak"].values())
            print(f"{kind} {a:g}: largest difference {100 * worst:.2f} % of peak", flush=True)

    OUT.mkdir(parents=True, exist_ok=True)
    write_json_atomic(OUT / "sfw_trim_flight.json", {
        "case": "models/swept_flying_wing.toml", "overrides": OVERRIDES, "dt_s": dt,
        "steps": STEPS, "doublet_samples": DOUBLET, "gust_length_m": GUST_LENGTH,
        "gust_reference_x_m": x_ref, "gust_interpolation": GUST_INTERPOLATION,
        "trim": {"alpha_deg": float(np.degrees(trim.alpha)),
                 "elevator_deg": float(np.degrees(trim.elevator)), "thrust_N": trim.thrust,
                 "weight_N": trim.weight, "iterations": trim.iterations,
                 "final_measure": float(trim.history[-1])},
        "level_flight_drift": drift, "outputs": list(PLANT_OUTS), "runs": runs,
        "linear_build_s": t_lin})

    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    t = np.arange(STEPS + 1) * dt
    fig = Figure(figsize=(9, 6))
    axes = fig.subplots(2, 2)
    for i, (kind, amps) in enumerate((("doublet", DOUBLETS_RAD), ("gust", GUSTS_WV))):
        for j, name in enumerate(("pitch_rate", "load_factor")):
            ax = axes[i, j]
            k = PLANT_OUTS.index(name)
            ax.plot(t, curves[(kind, amps[0])][1][:, k], "k-", lw=2, label="linear model")
            for a in amps:
                ax.plot(t, curves[(kind, a)][0][:, k], "--", label=f"plant, {a:g}")
            ax.set_xlabel("t (s)")
            per = "rad of elevator" if kind == "doublet" else "unit w/V"
            ax.set_ylabel(f"{name} per {per}", fontsize=8)
            ax.grid(alpha=0.3)
        axes[i, 0].legend(fontsize=7)
    fig.suptitle("SFW trimmed at 30 m/s (gravity, thrust): elevator doublet and 1-cos gust, "
                 "nonlinear plant against the linear model about the trim", fontsize=9)
    fig.tight_layout()
    save_figure(fig, OUT / "sfw_trim_flight.png")


if __name__ == "__main__":
    main()
