"""The trimmed swept flying wing's small-signal limit: does the nonlinear plant's response tend
to the linear model's as the input tends to zero?

Case and runs as :mod:`studies.sfw_trim_flight` (``models/swept_flying_wing.toml``, 4 x 8
panels per side, 6-chord wake, 30 m/s, gravity, trimmed with thrust; the plant started at the
trim, the linear model route (b) about the same trim with its wake-vertex states, no Newmark
damping), at input amplitudes ``a`` = 1e-3, 1e-4, 1e-5, 1e-6 (an elevator doublet of ``a`` rad,
10 samples up and 10 down; a 10 m '1 - cos' gust of ``w/V = a``).  The plant is tightened so its
own convergence error is far below the response: beam Newton ``tolerance`` 1e-10, FSI
``fsi_tolerance`` 1e-8 (both relative to the step's deviation from the reference), every wake
row re-evaluated in double precision on every sub-iteration (``fsi_near_wake_rows = None``,
``fsi_far_wake_precision = "double"``), and the unforced plant's trim drift (the trim balances
to 2e-9) subtracted: the plant response is ``y(a) - y(0)``.

For each channel (pitch rate, load factor, pitch attitude, root bending strain, elastic tip
displacement, heave velocity): the largest plant-minus-linear difference as a fraction of the
linear peak, against ``a``.  Proportional to ``a`` means the two systems agree at first order
(the difference is the plant's nonlinearity); a floor means a first-order inconsistency.
Also a 40 m gust (``long_gust``): the linear delay line interpolates the gust input linearly
between samples, an error of at most ``(V dt)^2 (2 pi / L)^2 / 16`` of the amplitude (0.20 %
at 10 m), which falls as ``1 / L^2``; tests/coupling/linear/test_small_signal.py has the
findings.  Each plant run is compared with the linear model of each gust interpolation of
``--gust-interpolations`` (``LinearSettings.gust_interpolation``; default both: ``linear``,
eq 5.6, the top-level keys of a run, and ``cubic``, 4-point Lagrange, whose bound is
``theta^4 |prod (x - x_i)| / 24`` of a sinusoid, ``theta = 2 pi V dt / L``), each run's
``interpolation_bound_of_amplitude`` the largest over the lattice's vertices of the 1-cos
gust's (half the sinusoid's).  The linear model has the flap's two first-order terms about the
trim (:func:`aeroctrl.coupling.linear.coupled.physical_model`: the wake shed from the deflected
flap's trailing edge, the trim's forces at the moved flap vertices), without which the doublet
had a 0.04-0.06 % floor (the study's former diagnostic, now the library's model).  Writes
``studies/results/sfw_small_signal.json``.  Run: ``python studies/sfw_small_signal.py``
(about five minutes on the loaded 2-core machine).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
from sfw_trim_flight import (  # the trimmed-flight study's case, outputs and inputs
    CASE,
    DOUBLET,
    LINEAR_OUTS,
    OVERRIDES,
    PLANT_OUTS,
    STEPS,
    elevator_doublet,
)

from aeroctrl import load_case
from aeroctrl.aero.gusts import gust_input, one_minus_cos
from aeroctrl.aero.linear_maps import GUST_INTERPOLATIONS, delay_error_bound
from aeroctrl.coupling import LinearSettings, NonlinearPlant, PlantSettings, build_linear
from aeroctrl.io import write_json_atomic

OUT = Path(__file__).resolve().parent / "results"
AMPLITUDES = (1e-3, 1e-4, 1e-5, 1e-6)
GUST_LENGTH = 10.0  # m (--gust-length)
LONG_GUST = 40.0  # m: the delay line's interpolation error falls as 1/length^2
INTERPOLATIONS = GUST_INTERPOLATIONS  # linear (eq 5.6, the top-level keys), then cubic
TIGHT = {"tolerance": 1e-10, "fsi_tolerance": 1e-8, "fsi_near_wake_rows": None,
         "fsi_far_wake_precision": "double", "fsi_max_iterations": 60,
         "fsi_nonconvergence": "warn"}


def relative_difference(y: np.ndarray, y_lin: np.ndarray) -> np.ndarray:
    """Largest ``|y - y_lin|`` per channel over the run as a fraction of ``max |y_lin|``.

    Parameters
    ----------
    y, y_lin
        ``(n_samples, n_channels)`` plant and linear responses (any units, the same per column).

    Returns
    -------
    numpy.ndarray
        ``(n_channels,)`` relative differences (-).
    """
    return np.abs(y - y_lin).max(axis=0) / np.abs(y_lin).max(axis=0)


def scaling_order(amps: np.ndarray, diffs: np.ndarray) -> np.ndarray:
    """Log-log slope of the relative difference against the amplitude, per channel, between
    the two smallest amplitudes (1: nonlinearity only; 0: a floor).

    Parameters
    ----------
    amps
        ``(n,)`` amplitudes (descending or not).
    diffs
        ``(n, n_channels)`` relative differences at them.

    Returns
    -------
    numpy.ndarray
        ``(n_channels,)`` slopes (-).
    """
    i = np.argsort(amps)[:2]
    return np.log(diffs[i[1]] / diffs[i[0]]) / np.log(amps[i[1]] / amps[i[0]])


def _comparison(y: np.ndarray, hold: np.ndarray, y_lin: np.ndarray, a: float) -> dict:
    """The differences of one plant run against one linear model's response (see
    :func:`relative_difference`), with and without the drift subtraction, and the linear
    peaks per unit input."""
    return {"difference_of_linear_peak": dict(zip(PLANT_OUTS, relative_difference(
                y - hold, y_lin).tolist(), strict=True)),
            "without_drift_subtraction": dict(zip(PLANT_OUTS, relative_difference(
                y, y_lin).tolist(), strict=True)),
            "linear_peak_per_unit": dict(zip(PLANT_OUTS, (np.abs(y_lin).max(axis=0) / a)
                                             .tolist(), strict=True))}


def main(amplitudes=AMPLITUDES, steps: int = STEPS, out: Path | None = OUT,
         kinds=("doublet", "gust", "long_gust"), gust_length: float = GUST_LENGTH,
         interpolations=INTERPOLATIONS) -> dict:
    """Run the doublets and gusts at ``amplitudes``; write the JSON (unless ``out`` is None).

    The first of ``interpolations`` gives a run's top-level differences, every other one its
    ``gust_interpolation_<name>`` entry."""
    case = load_case(CASE, OVERRIDES)
    lins = {k: build_linear(case, LinearSettings(n_modes=4, gust=True, gust_interpolation=k))
            for k in interpolations}
    models = {k: lin.physical(newmark_damping=0.0, sparse=False) for k, lin in lins.items()}
    lin, sysd = lins[interpolations[0]], models[interpolations[0]]
    cols = [list(sysd.output_names).index(o) for o in LINEAR_OUTS]
    trim, system = lin.trim, lin.system
    v, dt = case.flight.velocity, lin.sample_time
    x_ref = float(lin.gust.x_ref)
    settings = PlantSettings(outputs=PLANT_OUTS, **TIGHT)
    hold = NonlinearPlant(system, settings, reference=trim).run(steps)["y"]
    print("unforced drift:", np.abs(hold).max(axis=0), flush=True)
    runs = []
    for kind in kinds:
        for a in amplitudes:
            w = np.zeros((steps + 1, sysd.n_inputs))
            length = None
            if kind == "doublet":
                u, w = elevator_doublet(a, steps, sysd.n_inputs)
                plant = NonlinearPlant(system, settings, reference=trim)
            else:
                u = None
                length = LONG_GUST if kind == "long_gust" else gust_length
                gust = one_minus_cos(a * v, length, front=x_ref)
                w[:, 2] = gust_input(case, steps, x_ref, gust)
                plant = NonlinearPlant.from_case(case, settings, gust=gust, reference=trim)
            t1 = time.perf_counter()
            run = plant.run(steps, u)
            t_run = time.perf_counter() - t1
            row = {"input": kind, "amplitude": a,
                   "gust_length_m": None if kind == "doublet" else length}
            for i, (name, m) in enumerate(models.items()):
                cmp = _comparison(run["y"], hold, m.simulate(w)[0][:, cols], a)
                if length is not None:  # the 1-cos gust's half-amplitude sinusoid
                    theta = 2 * np.pi * v * dt / length
                    cmp["interpolation_bound_of_amplitude"] = 0.5 * float(
                        delay_error_bound(theta, lins[name].gust.delays, name).max())
                if i == 0:
                    row.update(cmp)
                else:
                    row[f"gust_interpolation_{name}"] = cmp
                d = cmp["difference_of_linear_peak"].values()
                print(kind, name, f"{a:g}", " ".join(f"{100 * x:.4f}" for x in d), "%",
                      flush=True)
            row.update(fsi_iterations_mean=float(run["fsi_iterations"].mean()), run_s=t_run)
            runs.append(row)
            print(f"  {row['fsi_iterations_mean']:.1f} it {t_run:.0f} s", flush=True)
    res = {"case": "models/swept_flying_wing.toml", "overrides": OVERRIDES,
           "plant_settings": TIGHT, "steps": steps, "doublet_samples": DOUBLET,
           "gust_length_m": gust_length, "outputs": list(PLANT_OUTS),
           "gust_interpolations": list(interpolations),
           "gust_states": {k: lin_k.gust.n_states for k, lin_k in lins.items()},
           "unforced_drift": dict(zip(PLANT_OUTS, np.abs(hold).max(axis=0).tolist(),
                                      strict=True)),
           "runs": runs}
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        write_json_atomic(out / "sfw_small_signal.json", res)
    return res


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--amplitudes", type=float, nargs="+", default=AMPLITUDES)
    p.add_argument("--steps", type=int, default=STEPS)
    p.add_argument("--no-write", action="store_true")
    p.add_argument("--kinds", nargs="+", default=("doublet", "gust", "long_gust"))
    p.add_argument("--gust-length", type=float, default=GUST_LENGTH)
    p.add_argument("--gust-interpolations", nargs="+", default=INTERPOLATIONS,
                   choices=GUST_INTERPOLATIONS)
    args = p.parse_args()
    main(tuple(args.amplitudes), args.steps, None if args.no_write else OUT, tuple(args.kinds),
         args.gust_length, tuple(args.gust_interpolations))
