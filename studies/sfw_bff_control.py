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
exactly (``drop_hidden``: among them the antisymmetric 35 Hz root of this lattice, see
``sfw_bff_aileron.py``); balanced residualisation with the unstable poles kept exactly
(:func:`aeroctrl.rom.reduce`).

The design (:class:`aeroctrl.workflows.free_flight_rate.RateDesign`): the ROM augmented with
the previous command as a state, LQR and MPC (``fast``, H = 20) on the command increment with
the cost ``(y / OUTPUT_SCALES)^2 + (u / 10 deg)^2 + (du / (RATE_SCALE_DEG_S dt))^2``, the
increment bounded at ``RATE_MAX_DEG_S`` (LQR: saturated, MPC: constrained), |delta| <= 10 deg,
both through a steady-state Kalman filter of the ROM on the two measured outputs.  The earlier
design (:class:`aeroctrl.workflows.free_flight.Design`: no rate penalty, scales 0.1 rad/s and
1e-4) is flown for comparison.  Linear checks: the full-order closed loop (the roots the loop
moved, least damped first), the loop margins at the plant input (disk, gain and phase margins,
:func:`~aeroctrl.workflows.free_flight_rate.loop_margins`, the gain margins checked by the
closed-loop eigenvalues) and the loop at +-20 % elevator gain; ``--trade`` adds the margins and
damping of the other weightings of :data:`TRADE`.  Runs on the nonlinear plant after a 0.5 deg,
5-sample elevator pulse: open loop, the earlier LQR and MPC, the new LQR and MPC, the new LQR
with the penalty alone (rate bound 360 deg/s, never reached), and the new design bounded at 2
deg after a 2 deg pulse.  The laws start after the pulse (``hold``: their first increment is
taken from the 0.5 deg applied).  Every run records its elevator's peak rate after the pulse,
with and without the first move, the rate's sign reversals and the fractions of the samples on
the rate and magnitude bounds.

Writes ``studies/results/sfw_bff_control.json`` and ``sfw_bff_control.png``.  Run:
``python studies/sfw_bff_control.py [--velocity 45] [--order 60] [--steps 146]
[--bracket 38.5 39.0] [--rate 60] [--rate-scale 10] [--trade]`` (5-10 minutes under load; the
full-order models are cached in ``models/generated``).
"""

from __future__ import annotations

import argparse
import json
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
from aeroctrl.workflows import free_flight_rate as fr

OUT = Path(__file__).resolve().parent / "results"
CASE = SOURCE_ROOT / "models" / "swept_flying_wing.toml"
PANELS = (4, 8)
WAKE = 6.0  # chords
FLAP_MAX = np.radians(10.0)  # rad
PULSE = (np.radians(0.5), 5)  # elevator pulse: rad, samples
TIGHT_LIMIT = np.radians(2.0)  # rad: the limited runs
BIG_PULSE = (np.radians(2.0), 5)  # their pulse
RATE_SCALE_DEG_S = 10.0
"""Elevator rate scale of the cost (deg/s): the increment weight is ``1 / (10 deg/s dt)^2``."""
OUTPUT_SCALES = (3 * ff.Q_SCALE, 3 * ff.STRAIN_SCALE)
"""Pitch-rate (rad/s) and root-strain scales of the cost and the Kalman filter's measurement
noise: three times the earlier design's (the outputs weighted less and trusted less), chosen
with the rate scale from the trade of :data:`TRADE` for the margins at the plant input."""
TRADE = ((30.0, 1.0), (15.0, 1.0), (30.0, 3.0), (10.0, 3.0))
"""``(rate scale deg/s, output-scale factor)`` of the designs compared by ``--trade``."""
RATE_MAX_DEG_S = 60.0
"""Elevator rate bound of the design (deg/s): the no-load rate of a conventional
electromechanical surface actuator, as ``sfw_gla_control.py``."""
UNBOUNDED_RATE = 2 * np.pi  # rad/s: the penalty alone (a bound the runs never reach)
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


def moved_roots(s_cl: np.ndarray, s_open: np.ndarray, below_hz: float = 60.0, n: int = 5
                ) -> list[list[float]]:
    """The ``n`` least damped (by damping ratio) closed-loop roots of the upper half plane
    above 0.5 Hz and below ``below_hz`` that the loop moved: farther than 1e-3 ``max(1, |s|)``
    from every open-loop root (those the elevator does not reach or the outputs do not see
    stay where they are); rows ``[Re s (1/s), Hz, damping ratio]``."""
    s_cl = s_cl[(s_cl.imag > 2 * np.pi * 0.5) & (s_cl.imag < 2 * np.pi * below_hz)]
    d = np.array([np.min(np.abs(s_open - x)) for x in s_cl])
    mv = s_cl[d > 1e-3 * np.maximum(1.0, np.abs(s_cl))]
    zeta = -mv.real / np.abs(mv)
    return [[float(mv[k].real), float(mv[k].imag / (2 * np.pi)), float(zeta[k])]
            for k in np.argsort(zeta)[:n]]


def margins(plant, design: fr.RateDesign, dt: float, s_open: np.ndarray) -> dict:
    """Loop margins at the plant input (:func:`~aeroctrl.workflows.free_flight_rate.
    loop_margins` of the full-order loop without the removed modes), the gain margins checked
    by the closed-loop eigenvalues 1 % inside and outside them, and the loop at +-20 % input
    gain."""
    out = {}
    for ch in range(design.rom.n_inputs):
        a, b, c = fr.input_loop(plant, design.rom, design.Kx, design.Ku, design.L, ch)
        mg = fr.loop_margins(a, b, c, dt)
        check = {}
        for tag, g in (("low", mg["gain_margin"][0]), ("high", mg["gain_margin"][1])):
            if 0 < g < np.inf:
                gains = np.ones(design.rom.n_inputs)
                rho = []
                for f in (1.01, 0.99) if tag == "low" else (0.99, 1.01):
                    gains[ch] = g * f
                    rho.append(float(np.abs(sla.eigvals(fr.incremental_loop_matrix(
                        plant, design.rom, design.Kx, design.Ku, design.L, gains))).max()))
                check[tag] = {"spectral_radius_inside_outside": rho}
        mg["eigenvalue_check"] = check
        for g in (0.8, 1.2):
            gains = np.ones(design.rom.n_inputs)
            gains[ch] = g
            z = sla.eigvals(fr.incremental_loop_matrix(plant, design.rom, design.Kx, design.Ku,
                                                       design.L, gains))
            sc = np.log(z[np.abs(z) > 1e-12].astype(complex)) / dt
            mg[f"gain_{g:g}"] = {**root_summary(z, dt),
                                 "moved_least_damped": moved_roots(sc, s_open)}
        out[design.rom.input_names[ch] if design.rom.input_names else str(ch)] = mg
    return out


def run_record(r: ff.FlightRun, dt: float, limit: float, rate: float | None) -> dict:
    """Peaks, last-quarter peaks, command and rate peaks, limit fractions of one run."""
    q = np.abs(r.output("pitch_rate"))
    e = np.abs(r.output("root_bending_strain"))
    n = len(q) // 4
    du = np.abs(np.diff(r.flap[PULSE[1]:]))
    rec = {
        "peak_pitch_rate": float(q.max()), "last_quarter_peak_pitch_rate": float(q[-n:].max()),
        "peak_bending_strain": float(e.max()),
        "last_quarter_peak_bending_strain": float(e[-n:].max()),
        "peak_roll_rate": float(np.abs(r.output("roll_rate")).max()),
        "peak_flap_deg": float(np.degrees(np.abs(r.flap).max())),
        "peak_flap_after_pulse_deg": float(np.degrees(np.abs(r.flap[PULSE[1] + 1:]).max())),
        "peak_flap_rate_after_pulse_deg_s": float(np.degrees(du.max()) / dt),
        "peak_flap_rate_after_first_move_deg_s": float(np.degrees(du[1:].max()) / dt),
        "sign_reversals_of_rate_after_pulse": int(np.sum(np.diff(np.sign(np.diff(
            r.flap[PULSE[1]:]))) != 0)),
        "on_rate_limit_fraction_after_pulse": None if rate is None else float(np.mean(
            du >= rate * dt * (1 - 1e-6))),
        "saturated_fraction_after_pulse": float(np.mean(
            np.abs(r.flap[PULSE[1] + 1:]) >= limit * (1 - 1e-9))),
        "final_forward_velocity": float(r.output("body_velocity_x")[-1]),
        "final_heave_velocity": float(r.output("body_velocity_z")[-1]),
        "final_pitch_attitude": float(r.output("attitude_y")[-1]),
        "controller_step": stats(r.solve_s) if r.solve_s.size else None,
        "failure": r.failure, "duration_s": float(r.t[-1])}
    if r.label != "open loop":
        try:
            rec["decay_rate"] = ff.growth_rate(r.t, r.output("pitch_rate"), 0.1)
        except ValueError:
            rec["decay_rate"] = None
    return rec


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--velocity", type=float, default=45.0)
    ap.add_argument("--bracket", type=float, nargs=2, default=(38.5, 39.0),
                    help="two speeds (m/s) around the open-loop BFF speed")
    ap.add_argument("--order", type=int, default=60)
    ap.add_argument("--steps", type=int, default=146)
    ap.add_argument("--horizon", type=int, default=20)
    ap.add_argument("--rate-scale", type=float, default=RATE_SCALE_DEG_S,
                    help="elevator rate scale of the cost (deg/s)")
    ap.add_argument("--rate", type=float, default=RATE_MAX_DEG_S,
                    help="elevator rate bound of the design (deg/s)")
    ap.add_argument("--trade", action="store_true",
                    help="also the margins and damping of the designs of TRADE")
    a = ap.parse_args()
    for k in ("rate", "rate_scale"):
        v = getattr(a, k)
        if not (np.isfinite(v) and v > 0):
            ap.error(f"--{k.replace('_', '-')} = {v!r}: must be a positive elevator rate "
                     "(deg/s)")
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
        earlier = ff.Design.of(hid.model, a.order, FLAP_MAX, horizon=a.horizon)
    rate, rate_scale = np.radians(a.rate), np.radians(a.rate_scale)
    design = fr.RateDesign.on(earlier.rom, OUTPUT_SCALES, FLAP_MAX, rate_scale, FLAP_MAX,
                              rate, horizon=a.horizon)
    penalty_only = fr.RateDesign.on(earlier.rom, OUTPUT_SCALES, FLAP_MAX, rate_scale, FLAP_MAX,
                                    UNBOUNDED_RATE, horizon=a.horizon)
    tight = fr.RateDesign.on(earlier.rom, OUTPUT_SCALES, FLAP_MAX, rate_scale, TIGHT_LIMIT,
                             rate, horizon=a.horizon, kalman_flap=FLAP_MAX)
    trade = []
    for rs, fac in TRADE if a.trade else ():
        d = fr.RateDesign.on(earlier.rom, [fac * ff.Q_SCALE, fac * ff.STRAIN_SCALE], FLAP_MAX,
                             np.radians(rs), FLAP_MAX, rate)
        m_ = fr.loop_margins(*fr.input_loop(hid.model, d.rom, d.Kx, d.Ku, d.L), dt, 1200)
        z = sla.eigvals(fr.incremental_loop_matrix(hid.model, d.rom, d.Kx, d.Ku, d.L))
        sc = np.log(z[np.abs(z) > 1e-12].astype(complex)) / dt
        trade.append({"rate_scale_deg_s": rs, "output_scale_factor": fac,
                      "moved_least_damped": moved_roots(sc, s_open, n=3),
                      **{k: m_[k] for k in ("disk_alpha", "disk_gain", "gain_margin",
                                            "phase_margin_deg")}})
    z_rem = hid.removed
    s_rem = np.log(z_rem.astype(complex)) / dt
    lin = {}
    for tag, z in (
            ("earlier_full_order", sla.eigvals(ff.closed_loop_matrix(dm, earlier.compensator))),
            ("earlier_without_removed", sla.eigvals(ff.closed_loop_matrix(
                hid.model, earlier.compensator))),
            ("full_order", sla.eigvals(fr.incremental_loop_matrix(
                dm, design.rom, design.Kx, design.Ku, design.L))),
            ("without_removed", sla.eigvals(fr.incremental_loop_matrix(
                hid.model, design.rom, design.Kx, design.Ku, design.L)))):
        sc = np.log(z[np.abs(z) > 1e-12].astype(complex)) / dt
        lin[tag] = {**root_summary(z, dt), "moved_least_damped": moved_roots(sc, s_open)}
    z_new = sla.eigvals(fr.incremental_loop_matrix(hid.model, design.rom, design.Kx,
                                                   design.Ku, design.L))
    mg = margins(hid.model, design, dt, s_open)
    # the earlier design's margins: its u = -K x_hat is the incremental law with Ku = I
    m = design.rom.n_inputs
    a_e, b_e, c_e = fr.input_loop(hid.model, earlier.rom, earlier.compensator.K, np.eye(m),
                                  earlier.compensator.L)
    mg_earlier = fr.loop_margins(a_e, b_e, c_e, dt)
    runs = {"open loop": ff.fly(case, a.steps, None, PULSE, "open loop")}
    runs["LQR, earlier design"] = ff.fly(case, a.steps, earlier.lqr, PULSE,
                                         "LQR, earlier design")
    runs["MPC, earlier design"] = ff.fly(case, a.steps, earlier.mpc, PULSE,
                                         "MPC, earlier design")
    runs["LQR"] = ff.fly(case, a.steps, design.lqr, PULSE, "LQR")
    runs["MPC"] = ff.fly(case, a.steps, design.mpc, PULSE, "MPC")
    runs["LQR, rate unbounded"] = ff.fly(case, a.steps, penalty_only.lqr, PULSE,
                                         "LQR, rate unbounded")
    runs["LQR, 2 deg limit"] = ff.fly(case, a.steps, tight.lqr, BIG_PULSE, "LQR, 2 deg limit")
    runs["MPC, 2 deg limit"] = ff.fly(case, a.steps, tight.mpc, BIG_PULSE, "MPC, 2 deg limit")
    counters = {k: law.counters for k, law in (("LQR", design.lqr), ("MPC", design.mpc),
                                               ("LQR, 2 deg limit", tight.lqr),
                                               ("MPC, 2 deg limit", tight.mpc))}
    t_fit = 0.4
    growth = ff.growth_rate(runs["open loop"].t, runs["open loop"].output("pitch_rate"), t_fit)
    res = {
        "case": CASE.name, "panels": list(PANELS), "wake_chords": WAKE,
        "velocity": a.velocity, "dt_s": dt, "reference": "untrimmed, undeformed, no gravity",
        "newmark_damping": 0.0,
        "open_loop_bff": crossing,
        "full_order_states": int(dm.n_states),
        "open_loop_bff_root": [bff.real, bff.imag / (2 * np.pi), -bff.real / abs(bff)],
        "removed_hidden": {"count": int(z_rem.size),
                           "max_real_1_per_s": float(s_rem.real.max()),
                           "unstable_above_1e-3": [[float(x.real), float(x.imag / (2 * np.pi))]
                                                   for x in s_rem if x.real > 1e-3
                                                   and x.imag >= 0]},
        "kept_states": int(hid.model.n_states), "rom_order": a.order,
        "rom_unstable_kept": earlier.rom_unstable,
        "hsv_leading": earlier.hsv[:a.order + 5].tolist(),
        "design": {"method": "LQR / MPC on the ROM augmented with the previous command "
                             "(free_flight_rate.rate_augmented): cost on the outputs, the "
                             "command and its rate; the increment bounded at the rate bound "
                             "(LQR: saturated, MPC: constrained)",
                   "weights": design.weights, "rate_scale_deg_s": a.rate_scale,
                   "rate_max_deg_s": a.rate},
        "earlier_design_weights": earlier.weights,
        "closed_loop_linear": lin,
        "margins_at_plant_input": mg, "earlier_design_margins": mg_earlier,
        "law_counters": counters, "design_trade": trade,
        "nonlinear": {},
        "open_loop_growth_nonlinear": growth,
        "open_loop_growth_linear": bff.real,
        "growth_ratio": growth / bff.real,
        "growth_fit_from_s": t_fit,
    }
    for k, r in runs.items():
        lim = TIGHT_LIMIT if "2 deg" in k else FLAP_MAX
        rb = None if ("earlier" in k or k == "open loop") else (
            UNBOUNDED_RATE if "unbounded" in k else rate)
        res["nonlinear"][k] = run_record(r, dt, lim, rb)
    res["time_s"] = time.perf_counter() - t0
    OUT.mkdir(exist_ok=True)
    write_json_atomic(OUT / "sfw_bff_control.json", res)
    plot(runs, s_open, z_new, dt, a.velocity)
    print({k: res[k] for k in ("open_loop_bff_root", "growth_ratio", "rom_order")})
    print(json.dumps(res["closed_loop_linear"], indent=None))
    print(json.dumps({k: {j: v[j] for j in ("disk_alpha", "disk_gain", "disk_phase_deg",
                                            "gain_margin", "phase_margin_deg")}
                      for k, v in mg.items()}), mg_earlier["disk_gain"])
    for k, v in res["nonlinear"].items():
        print(k, {j: v[j] for j in ("peak_flap_after_pulse_deg",
                                    "peak_flap_rate_after_pulse_deg_s",
                                    "peak_flap_rate_after_first_move_deg_s",
                                    "last_quarter_peak_pitch_rate", "failure")})


def plot(runs, s_open, z, dt, velocity: float) -> None:
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(3, 2, figsize=(11, 10))
    for r in runs.values():
        ls = "--" if "limit" in r.label else (":" if "earlier" in r.label else "-")
        ax[0, 0].plot(r.t, r.output("pitch_rate"), ls, label=r.label)
        ax[0, 1].plot(r.t, r.output("root_bending_strain") * 1e6, ls, label=r.label)
        ax[1, 0].plot(r.t, np.degrees(r.flap), ls, label=r.label)
        ax[1, 1].plot(r.t[1:], np.degrees(np.diff(r.flap)) / dt, ls, label=r.label)
        ax[2, 0].plot(r.t, r.output("roll_rate"), ls, label=r.label)
    ax[0, 0].set(xlabel="t (s)", ylabel="pitch rate (rad/s)", ylim=(-0.15, 0.15))
    ax[0, 1].set(xlabel="t (s)", ylabel="root bending strain (1e-6)", ylim=(-800, 800))
    ax[1, 0].set(xlabel="t (s)", ylabel="elevator (deg)", ylim=(-10.5, 10.5))
    ax[1, 1].set(xlabel="t (s)", ylabel="elevator rate (deg/s)", ylim=(-400, 400))
    ax[2, 0].set(xlabel="t (s)", ylabel="roll rate (rad/s)")
    s = np.log(z[np.abs(z) > 1e-12].astype(complex)) / dt
    for x, mk, lab in ((s_open, "x", "open loop"), (s, "o", "LQR / MPC (unconstrained)")):
        sel = (x.imag >= 0) & (x.imag < 2 * np.pi * 60) & (x.real > -60)
        ax[2, 1].plot(x[sel].real, x[sel].imag / (2 * np.pi), mk, mfc="none", label=lab)
    ax[2, 1].axvline(0, color="k", lw=0.5)
    ax[2, 1].set(xlabel="Re s (1/s)", ylabel="frequency (Hz)")
    finish(fig, ax, f"Swept flying wing, 4 x 8 panels, {velocity:g} m/s: BFF suppression "
           "with a rate-penalised elevator (nonlinear plant)", "sfw_bff_control.png")


def finish(fig, ax, title: str, name: str) -> None:
    """Legends, title and the atomic save of a study figure into :data:`OUT`."""
    for a_ in ax.flat:
        a_.legend(fontsize=7)
    fig.suptitle(title)
    fig.tight_layout()
    save_figure(fig, OUT / name)


if __name__ == "__main__":
    main()
