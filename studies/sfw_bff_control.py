"""Active body-freedom-flutter suppression of the free-flying swept flying wing (thesis 5.4.2)
above its open-loop BFF speed: LQR and MPC designed on a balanced ROM of the free-flying linear
model, flown on the nonlinear free-flying plant.

Case: ``models/swept_flying_wing.toml`` at 4 x 8 panels per side, 6-chord wake, 45 m/s, untrimmed,
undeformed reference without gravity (the default of the free-flying linear model and plant), no
Newmark damping.  The open-loop BFF speed of this model is found first: the BFF root (the least
damped root between 1 and 12 Hz, :data:`BAND_HZ`) at the two speeds of ``--bracket`` and the
linear interpolation of its real part between them (the bracket must straddle the crossing;
on the refitted geometry with the lumped inertias it is near 39 m/s, 2.9 Hz).  Chain
(:mod:`aeroctrl.workflows.free_flight`): the full-order model's elevator (outer symmetric
surfaces) -> [pitch rate, root bending strain] channel in command form; its unit-circle and
unstable eigenvalues that the elevator does not reach or the two outputs do not see removed
exactly (``drop_hidden``); balanced residualisation with the BFF pair kept exactly
(:func:`aeroctrl.rom.reduce`); an LQR and an MPC (``fast`` backend, |delta| <= 10 deg) on the
ROM, both through a steady-state Kalman filter of the ROM on the two measured outputs.  Runs
on the nonlinear plant after a 0.5 deg, 5-sample elevator pulse: open loop, LQR and MPC with
the 10 deg limit (at 45 m/s reached in single samples just after the pulse); and the same
design bounded at 2 deg after a 2 deg pulse, where the saturated LQR loses the BFF and the MPC
holds it.  ``saturated_fraction_after_pulse`` counts the samples after the pulse at the run's
bound (10 or 2 deg).  ``--rate R`` (deg/s) adds the same laws with the elevator rate-limited,
``|u_k - u_(k-1)| <= R dt`` (:func:`rate_limited`), at the 10 deg bound after the 0.5 deg pulse,
written to ``sfw_bff_control_rate<R>.json``; every run records its largest elevator rate after
the pulse (the laws start after it, from a zero previous command, so the first move after the
pulse is not bounded by them).

Writes ``studies/results/sfw_bff_control.json`` and ``sfw_bff_control.png``.  Run:
``python studies/sfw_bff_control.py [--velocity 45] [--order 60] [--steps 146]
[--bracket 38.5 39.0] [--rate 60]`` (a few minutes under load; the full-order models are cached in
``models/generated``).
"""

from __future__ import annotations

import argparse
import copy
import time
import tomllib
import warnings
from pathlib import Path

import numpy as np
import scipy.linalg as sla

from aeroctrl import load_case
from aeroctrl.io import SOURCE_ROOT, write_json_atomic
from aeroctrl.plotting import save_figure
from aeroctrl.workflows import free_flight as ff

OUT = Path(__file__).resolve().parent / "results"
CASE = SOURCE_ROOT / "models" / "swept_flying_wing.toml"
PANELS = (4, 8)
WAKE = 6.0  # chords
FLAP_MAX = np.radians(10.0)  # rad
PULSE = (np.radians(0.5), 5)  # elevator pulse: rad, samples
TIGHT_LIMIT = np.radians(2.0)  # rad: the limited runs
BIG_PULSE = (np.radians(2.0), 5)  # their pulse
BAND_HZ = (1.0, 12.0)
"""Band of the BFF root (Hz): on the refitted geometry the BFF is near 3 Hz, below the 3-12 Hz
band of :func:`aeroctrl.workflows.free_flight.bff_root`'s default (no gravity: no phugoid)."""


def case_at(v: float, panels: tuple[int, int] = PANELS, wake: float = WAKE):
    raw = tomllib.loads(CASE.read_text())
    raw["aero"].update({"chordwise_panels": panels[0], "spanwise_panels": panels[1],
                        "wake_chords": wake})
    raw["flight"]["velocity"] = float(v)
    return load_case(raw)


def stats(x: np.ndarray) -> dict[str, float]:
    x = np.asarray(x) * 1e3
    return {"min_ms": float(x.min()), "median_ms": float(np.median(x)),
            "p99_ms": float(np.percentile(x, 99)), "max_ms": float(x.max()), "n": int(x.size)}


def bff_crossing(speeds: tuple[float, float]) -> dict:
    """The open-loop BFF root at the two ``speeds`` (m/s) and the speed where its real part
    crosses zero by linear interpolation between them.

    Raises
    ------
    ValueError
        If the real parts do not change sign between the two speeds.
    """
    rows = []
    for v in speeds:
        dm = ff.design_model(ff.full_model(case_at(v)))
        b = ff.bff_root(ff.continuous_roots(np.asarray(dm.A), dm.time_step_seconds), BAND_HZ)
        rows.append({"velocity": float(v), "real_1_per_s": b.real,
                     "frequency_hz": b.imag / (2 * np.pi)})
    (v0, r0), (v1, r1) = ((r["velocity"], r["real_1_per_s"]) for r in rows)
    if not r0 * r1 < 0:
        raise ValueError(f"bracket = {list(speeds)}: the BFF root's real part does not change "
                         f"sign ({r0:+.3f}, {r1:+.3f} 1/s); choose two speeds around it")
    w = r0 / (r0 - r1)
    f = rows[0]["frequency_hz"] + w * (rows[1]["frequency_hz"] - rows[0]["frequency_hz"])
    return {"roots": rows, "speed": v0 + w * (v1 - v0), "frequency_hz": f,
            "method": "linear interpolation of Re s between the bracket's speeds"}


def rate_limited(design: ff.Design, rate: float) -> dict:
    """The design's LQR and MPC (same ROM, weights, bound and Kalman filter, the filters
    copied) with the elevator rate bounded at ``rate`` (rad/s)."""
    from aeroctrl.control import LQR, MPC

    w = design.weights
    qy = np.diag(w["Qy_diag"])
    return {
        "LQR": LQR(design.rom, Q=w["Q"], Qy=qy, R=w["R"], u_max=w["limit_rad"], rate_max=rate,
                   estimator=copy.deepcopy(design.lqr.estimator)),
        "MPC": MPC(design.rom, Q=w["Q"], Qy=qy, R=w["R"], H=w["mpc_horizon"],
                   u_max=w["limit_rad"], rate_max=rate, backend="fast",
                   estimator=copy.deepcopy(design.mpc.estimator))}


def root_summary(z: np.ndarray, dt: float, band=BAND_HZ) -> dict:
    s = np.log(z[np.abs(z) > 1e-12].astype(complex)) / dt
    f = s.imag / (2 * np.pi)
    low = np.abs(f) < 60.0  # below the undamped beam modes near Nyquist (73 Hz)
    b = ff.bff_root(s, band)
    return {"spectral_radius": float(np.abs(z).max()),
            "spectral_radius_below_60hz": float(np.exp(s[low].real.max() * dt)),
            "max_real_below_60hz": float(s[low].real.max()),
            "least_damped_1_12hz": [float(b.real), float(b.imag / (2 * np.pi)),
                                    float(-b.real / abs(b))]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--velocity", type=float, default=45.0)
    ap.add_argument("--bracket", type=float, nargs=2, default=(38.5, 39.0),
                    help="two speeds (m/s) around the open-loop BFF speed")
    ap.add_argument("--order", type=int, default=60)
    ap.add_argument("--steps", type=int, default=146)
    ap.add_argument("--horizon", type=int, default=20)
    ap.add_argument("--rate", type=float, default=None,
                    help="elevator rate bound (deg/s) of two extra runs")
    a = ap.parse_args()
    if a.rate is not None and not (np.isfinite(a.rate) and a.rate > 0):
        ap.error(f"--rate = {a.rate!r}: must be a positive elevator rate (deg/s)")
    t0 = time.perf_counter()
    crossing = bff_crossing(tuple(a.bracket))
    case = case_at(a.velocity)
    full = ff.full_model(case)
    dm = ff.design_model(full)
    dt = dm.time_step_seconds
    s_open = ff.continuous_roots(np.asarray(dm.A), dt)
    bff = ff.bff_root(s_open, BAND_HZ)
    hid = ff.drop_hidden(dm)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # "unstable poles kept exactly": reported below
        design = ff.Design.of(hid.model, a.order, FLAP_MAX, horizon=a.horizon)
    z_rem = hid.removed
    s_rem = np.log(z_rem.astype(complex)) / dt
    z_cl = sla.eigvals(ff.closed_loop_matrix(dm, design.compensator))
    z_cl_kept = sla.eigvals(ff.closed_loop_matrix(hid.model, design.compensator))
    lin = {"full_order": root_summary(z_cl, dt), "without_removed": root_summary(z_cl_kept, dt)}
    # the unconstrained MPC with the DARE terminal weight is the LQR: the same loop
    runs = {"open loop": ff.fly(case, a.steps, None, PULSE, "open loop")}
    runs["LQR"] = ff.fly(case, a.steps, design.lqr, PULSE, "LQR")
    runs["MPC"] = ff.fly(case, a.steps, design.mpc, PULSE, "MPC")
    # the limits active: the same design with a 2 deg bound, after a 2 deg pulse
    tight = design.with_limit(TIGHT_LIMIT)
    runs["LQR, 2 deg limit"] = ff.fly(case, a.steps, tight.lqr, BIG_PULSE, "LQR, 2 deg limit")
    runs["MPC, 2 deg limit"] = ff.fly(case, a.steps, tight.mpc, BIG_PULSE, "MPC, 2 deg limit")
    if a.rate is not None:
        for law, ctrl in rate_limited(design, np.radians(a.rate)).items():
            k = f"{law}, {a.rate:g} deg/s"
            runs[k] = ff.fly(case, a.steps, ctrl, PULSE, k)
    t_fit = 0.4
    growth = ff.growth_rate(runs["open loop"].t, runs["open loop"].output("pitch_rate"), t_fit)
    res = {
        "case": CASE.name, "panels": list(PANELS), "wake_chords": WAKE,
        "velocity": a.velocity, "dt_s": dt, "reference": "untrimmed, undeformed, no gravity",
        "newmark_damping": 0.0,
        "open_loop_bff": crossing, "elevator_rate_limit_deg_s": a.rate,
        "full_order_states": int(dm.n_states),
        "open_loop_bff_root": [bff.real, bff.imag / (2 * np.pi), -bff.real / abs(bff)],
        "removed_hidden": {"count": int(z_rem.size),
                           "max_real_1_per_s": float(s_rem.real.max()),
                           "unstable_above_1e-3": [[float(x.real), float(x.imag / (2 * np.pi))]
                                                   for x in s_rem if x.real > 1e-3
                                                   and x.imag >= 0]},
        "kept_states": int(hid.model.n_states), "rom_order": a.order,
        "rom_unstable_kept": design.rom_unstable,
        "hsv_leading": design.hsv[:a.order + 5].tolist(),
        "weights": design.weights,
        "closed_loop_linear": lin,
        "nonlinear": {},
        "open_loop_growth_nonlinear": growth,
        "open_loop_growth_linear": bff.real,
        "growth_ratio": growth / bff.real,
        "growth_fit_from_s": t_fit,
    }
    for k, r in runs.items():
        q = np.abs(r.output("pitch_rate"))
        e = np.abs(r.output("root_bending_strain"))
        n = len(q) // 4
        res["nonlinear"][k] = {
            "peak_pitch_rate": float(q.max()), "last_quarter_peak_pitch_rate": float(q[-n:].max()),
            "peak_bending_strain": float(e.max()),
            "last_quarter_peak_bending_strain": float(e[-n:].max()),
            "peak_flap_deg": float(np.degrees(np.abs(r.flap).max())),
            "peak_flap_after_pulse_deg": float(np.degrees(np.abs(r.flap[PULSE[1] + 1:]).max())),
            "peak_flap_rate_after_pulse_deg_s": float(np.degrees(
                np.abs(np.diff(r.flap[PULSE[1]:])).max()) / dt),
            "on_rate_limit_fraction_after_pulse": float(np.mean(
                np.abs(np.diff(r.flap[PULSE[1]:]))
                >= np.radians(a.rate) * dt * (1 - 1e-6))) if "deg/s" in k else None,
            "saturated_fraction_after_pulse": float(np.mean(
                np.abs(r.flap[PULSE[1] + 1:])
                >= (TIGHT_LIMIT if "limit" in k else FLAP_MAX) * (1 - 1e-9)))
            if k != "open loop" else 0.0,
            "final_forward_velocity": float(r.output("body_velocity_x")[-1]),
            "final_heave_velocity": float(r.output("body_velocity_z")[-1]),
            "final_pitch_attitude": float(r.output("attitude_y")[-1]),
            "controller_step": stats(r.solve_s) if r.solve_s.size else None,
            "failure": r.failure, "duration_s": float(r.t[-1])}
        if k != "open loop":
            try:
                res["nonlinear"][k]["decay_rate"] = ff.growth_rate(r.t, r.output("pitch_rate"),
                                                                   0.1)
            except ValueError:
                res["nonlinear"][k]["decay_rate"] = None
    res["time_s"] = time.perf_counter() - t0
    OUT.mkdir(exist_ok=True)
    tag = "" if a.rate is None else f"_rate{a.rate:g}"
    write_json_atomic(OUT / f"sfw_bff_control{tag}.json", res)
    plot(runs, s_open, z_cl, dt, a.velocity, tag)
    print({k: res[k] for k in ("open_loop_bff_root", "growth_ratio", "rom_order")})
    print(res["closed_loop_linear"])
    print({k: {j: v[j] for j in ("peak_flap_deg", "last_quarter_peak_pitch_rate")}
           for k, v in res["nonlinear"].items()})


def plot(runs, s_open, z, dt, velocity: float, tag: str = "") -> None:
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(2, 2, figsize=(11, 7))
    for r in runs.values():
        ls = "--" if "limit" in r.label else (":" if "deg/s" in r.label else "-")
        ax[0, 0].plot(r.t, r.output("pitch_rate"), ls, label=r.label)
        ax[0, 1].plot(r.t, r.output("root_bending_strain") * 1e6, ls, label=r.label)
        ax[1, 0].plot(r.t, np.degrees(r.flap), ls, label=r.label)
    ax[0, 0].set(xlabel="t (s)", ylabel="pitch rate (rad/s)", ylim=(-0.6, 0.6))
    ax[0, 1].set(xlabel="t (s)", ylabel="root bending strain (1e-6)", ylim=(-3000, 3000))
    ax[1, 0].set(xlabel="t (s)", ylabel="elevator (deg)")
    s = np.log(z[np.abs(z) > 1e-12].astype(complex)) / dt
    for x, mk, lab in ((s_open, "x", "open loop"), (s, "o", "LQR / MPC (unconstrained)")):
        sel = (x.imag >= 0) & (x.imag < 2 * np.pi * 60) & (x.real > -60)
        ax[1, 1].plot(x[sel].real, x[sel].imag / (2 * np.pi), mk, mfc="none", label=lab)
    ax[1, 1].axvline(0, color="k", lw=0.5)
    ax[1, 1].set(xlabel="Re s (1/s)", ylabel="frequency (Hz)")
    for a_ in ax.flat:
        a_.legend(fontsize=8)
    fig.suptitle(f"Swept flying wing, 4 x 8 panels, {velocity:g} m/s: BFF suppression "
                 "(nonlinear plant)")
    fig.tight_layout()
    save_figure(fig, OUT / f"sfw_bff_control{tag}.png")


if __name__ == "__main__":
    main()
