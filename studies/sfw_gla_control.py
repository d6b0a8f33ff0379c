"""Gust-load alleviation of the free-flying swept flying wing (thesis 5.4.2) about its trimmed
level flight with gravity: LQR and MPC on a balanced ROM of the trimmed free-flying linear model,
flown through a '1 - cos' gust on the nonlinear free-flying plant started at the trim and on
the linear full-order model.

Case: ``models/swept_flying_wing.toml`` at 4 x 8 panels per side, 2-chord wake (1015 states; with
``--wake 6``, 2359 states, the peaks and reliefs move by 0.1-3.6 %, the trim thrust by 19 %:
``results/sfw_gla_control_wake6.json``, some 9 minutes of eigen- and Schur decompositions on the
loaded 2-core machine), gravity, 30 m/s (below the open-loop BFF speed, 38.96 m/s at 4 x 8
untrimmed, ``studies/sfw_bff_control.py``), trimmed with thrust (elevator = the outer pair),
its inner pair ganged symmetrically here
(:data:`aeroctrl.workflows.free_flight_gla.GLA_OVERRIDES`; the case gangs it as an aileron), no
Newmark damping.  Chain (:mod:`aeroctrl.workflows.free_flight_gla`): the full-order model about
the trim (wake-vertex states) -> [inner, outer, gust w/V] -> [pitch rate, root bending strain,
n_z, pitch attitude] in command form; hidden unit-circle modes removed exactly and the undamped
beam modes near Nyquist with residue < 1e-5 above 30 Hz removed (``design_reduction_input``);
balanced residualisation keeping the poles with ``|z| >= 1 - 1e-4`` (the phugoid) exactly; LQR
and MPC (``fast``, H = 20, gust preview) with |flap| <= 5 deg, both through a Kalman filter of
the ROM on the four measured outputs that is given the measured gust.  Runs: open loop, LQR,
MPC with the 5 deg limit, and the same design bounded at ``--tight`` deg (the limit active), on
the nonlinear plant and on the linear full-order model.

Gust: 10 m '1 - cos', ``w/V`` = 1e-2 (0.30 m/s at 30 m/s; linear and nonlinear open loop agree
within 2.1 % of peak, ``studies/sfw_trim_flight.py``), its front at the gust reference line 0.1
s after the start.

``--velocity 45`` flies the same chain above the BFF speed (the BFF pair is unstable and kept
exactly by the ROM): the open loop diverges, the 5 deg closed loops stay bounded.

``--rate R`` (deg/s) adds the same design with both flaps rate-limited, ``|u_k - u_(k-1)| <= R
dt`` in the LQR's saturation and the MPC's constraints (:mod:`aeroctrl.control.law`), at the
5 deg bound and at the ``--tight`` one: runs "LQR, R deg/s", "MPC, R deg/s", "LQR, 0.5 deg, R
deg/s" and "MPC, 0.5 deg, R deg/s", written to ``..._rate<R>.json``.  Every run records its
largest flap rate and, rate-limited, the fraction of steps on the rate limit.

``--identify-roots W [W ...]`` only identifies the open loop's least damped 1-12 Hz roots at
those wake lengths (:func:`band_roots`: shift-invert near the unit circle, eigenvector shares
per state block, beam modes, rigid-body components, the wake's own roots) and adds them to
the existing JSON of ``--velocity`` / ``--wake`` / ``--rate`` as
``open_loop_roots_1_12hz_by_wake`` (no design, no flights; 1-4 minutes per length on the
loaded machine, 2 to 8 chords).

Writes ``studies/results/sfw_gla_control[_<V>ms][_wake<W>][_rate<R>].json`` and ``.png``.  Run:
``python studies/sfw_gla_control.py [--velocity 30] [--wake 2] [--order 60] [--steps 400]
[--rate 60]``
(2-3 minutes each on the loaded 2-core machine).
"""

from __future__ import annotations

import argparse
import time
import warnings
from pathlib import Path

import numpy as np
from sfw_modes import classify

from aeroctrl.aero.gusts import one_minus_cos
from aeroctrl.beam.rigid import free_modes
from aeroctrl.coupling import build_aeroelastic
from aeroctrl.coupling.trim import solve_trim
from aeroctrl.io import write_json_atomic
from aeroctrl.plotting import save_figure
from aeroctrl.workflows import free_flight as ff
from aeroctrl.workflows import free_flight_gla as fg
from aeroctrl.workflows.reports import beam_model

OUT = Path(__file__).resolve().parent / "results"
PANELS = (4, 8)
FLAP_MAX = np.radians(5.0)  # rad
GUST_LENGTH = 10.0  # m
GUST_WV = 1e-2  # w/V
GUST_DELAY = 0.1  # s
NAMES = ("root_bending_strain", "load_factor", "attitude_y", "pitch_rate")


def stats(x: np.ndarray) -> dict[str, float] | None:
    if x.size == 0:
        return None
    x = np.asarray(x) * 1e3
    return {"min_ms": float(x.min()), "median_ms": float(np.median(x)),
            "p99_ms": float(np.percentile(x, 99)), "max_ms": float(x.max()), "n": int(x.size)}


def flap_rates(run: fg.GustFlight, rate: float | None) -> dict:
    """Largest flap rate of each control (deg/s) and, for a rate bound ``rate`` (rad/s), the
    fraction of steps with a flap on it."""
    if len(run.t) < 2:
        return {"peak_deg_s": None, "on_rate_limit_fraction": None}
    du = np.abs(np.diff(run.flaps, axis=0))
    dt = float(run.t[1] - run.t[0])
    on = None if rate is None else float(np.mean(np.any(du >= rate * dt * (1 - 1e-6), axis=1)))
    return {"peak_deg_s": dict(zip(fg.CONTROLS, np.degrees(du.max(axis=0) / dt).tolist(),
                                   strict=True)),
            "on_rate_limit_fraction": on}


def summary(run: fg.GustFlight, open_loop: fg.GustFlight, rate: float | None = None) -> dict:
    p, p0 = fg.peaks(run, NAMES), fg.peaks(open_loop, NAMES)
    n = min(len(run.t), len(open_loop.t))
    signed = {k: [float(run.output(k).min()), float(run.output(k).max())]
              for k in ("root_bending_strain", "load_factor", "attitude_y")}
    return {"peaks": p, "min_max": signed,
            "relief_percent": {k: 100.0 * (1.0 - p[k] / p0[k]) for k in NAMES},
            "flap_peak_deg": {c: float(np.degrees(p[f"flap_{c}"])) for c in fg.CONTROLS},
            "saturated_fraction": run.saturated, "flap_rate": flap_rates(run, rate),
            "controller_step": stats(run.solve_s),
            "failure": run.failure, "samples": int(len(run.t)), "compared_samples": n}


def agreement(nl: fg.GustFlight, lin: fg.GustFlight) -> dict[str, float]:
    n = len(nl.t)
    return {o: float(np.abs(nl.output(o) - lin.output(o)[:n]).max()
                     / np.abs(lin.output(o)[:n]).max()) for o in NAMES}


def poles(z: np.ndarray, dt: float) -> list[list[float]]:
    s = np.log(z.astype(complex)) / dt
    return [[float(x.real), float(x.imag / (2 * np.pi))] for x in s]


RIGID_NAMES = ("body_velocity_x", "body_velocity_y", "body_velocity_z", "roll_rate",
               "pitch_rate", "yaw_rate", "attitude_x", "attitude_y", "attitude_z")
"""The full model's rigid-body and attitude states, in its order (m/s, rad/s, rad)."""
SHIFTS_HZ = (1.0, 2.0, 3.0, 4.5, 6.0, 7.5, 9.0, 10.5, 12.0)
"""Shifts of :func:`band_roots`: ``z = exp((-2 + 2 pi i f) dt)`` at these frequencies."""


def _eigs_near(a: np.ndarray, shifts: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """Eigenvalues and unit right eigenvectors of ``a`` nearest each shift (shift-invert
    Arnoldi, ``k`` per shift), duplicates merged (``|dz| < 1e-9``)."""
    from scipy.sparse.linalg import eigs

    zs, vs = [], []
    for sig in shifts:
        z, v = eigs(a, k=k, sigma=sig, which="LM", tol=1e-12)
        for j in range(z.size):
            if not zs or np.min(np.abs(np.array(zs) - z[j])) > 1e-9:
                zs.append(z[j])
                vs.append(v[:, j] / np.linalg.norm(v[:, j]))
    return np.array(zs), np.array(vs).T


def band_roots(full, case, band_hz: tuple[float, float] = (1.0, 12.0), n: int = 4,
               k: int = 8) -> dict:
    """The least damped open-loop roots of the design model in ``band_hz`` and what they are.

    The roots near the shifts :data:`SHIFTS_HZ` by shift-invert Arnoldi (no dense
    eigendecomposition: 2359 states at 6 chords); for the ``n`` least damped of the upper
    half plane in the band: the share of ``|v|^2`` of each state block (``v`` the unit right
    eigenvector in the model's scaled states), the beam part fitted by least squares with the
    12 in-vacuo elastic modes (labelled as ``sfw_modes.py``, the participations ``|q_k| /
    sum |q|``), and the rigid-body and attitude components relative to their largest.  The
    wake's own roots: the same shift-invert on the aerodynamic blocks alone (circulation, gust
    and wake-vertex states; structure and rigid body frozen), the one nearest each reported
    root and the least damped found.

    Parameters
    ----------
    full
        :func:`aeroctrl.workflows.free_flight_gla.full_model` of ``case``.
    case
        The case (its beam for the in-vacuo modes).
    band_hz
        Frequency band (Hz).
    n, k
        Roots reported; Arnoldi eigenvalues per shift.

    Returns
    -------
    dict
        JSON-ready: ``roots`` rows (``real_1_per_s``, ``frequency_hz``, ``damping_ratio``,
        ``block_share``, ``beam_modes``, ``beam_fit_residual``, ``rigid``,
        ``nearest_wake_root``), ``wake_roots_least_damped`` (of the aerodynamic blocks'
        roots found near the shifts, any frequency).
    """
    dm = fg.design_model(full)
    a = np.asarray(dm.A, float)
    dt = dm.time_step_seconds
    blocks = {kk: v for kk, v in full.blocks.items() if kk != "history"}
    shifts = np.exp((-2.0 + 2j * np.pi * np.asarray(SHIFTS_HZ)) * dt)
    z, v = _eigs_near(a, shifts, k)
    s = np.log(z) / dt
    f = s.imag / (2 * np.pi)
    sel = np.nonzero((f > band_hz[0]) & (f < band_hz[1]))[0]
    sel = sel[np.argsort(-s[sel].real)][:n]
    aero = [kk for kk in blocks if kk not in ("eta", "eta_dot", "rigid_body", "attitude")]
    ia = np.concatenate([np.arange(*blocks[kk]) for kk in aero])
    za, _ = _eigs_near(a[np.ix_(ia, ia)], shifts, k)
    sa = np.log(za) / dt
    fa = sa.imag / (2 * np.pi)
    sa_up = sa[fa >= 0]
    model = beam_model(case)
    _, freqs, shapes = free_modes(model, 12)
    labels = classify(model, shapes)
    phi = shapes[:model.n_dof]
    r0, r1 = blocks["rigid_body"]
    a0, a1 = blocks["attitude"]
    rows = []
    for i in sel:
        vi = v[:, i]
        e0, e1 = blocks["eta"]
        q, *_ = np.linalg.lstsq(phi, vi[e0:e1], rcond=None)
        share = np.abs(q) / np.abs(q).sum()
        rb = np.abs(np.concatenate([vi[r0:r1], vi[a0:a1]]))
        j = int(np.argmin(np.abs(za - z[i])))
        rows.append({
            "real_1_per_s": float(s[i].real), "frequency_hz": float(f[i]),
            "damping_ratio": float(-s[i].real / abs(s[i])),
            "block_share": {kk: float(np.linalg.norm(vi[b0:b1]) ** 2)
                            for kk, (b0, b1) in blocks.items()},
            "beam_modes": [{"label": labels[m], "hz": float(freqs[m]),
                            "share": float(share[m])} for m in np.argsort(-share)[:3]],
            "beam_fit_residual": float(np.linalg.norm(phi @ q - vi[e0:e1])
                                       / max(np.linalg.norm(vi[e0:e1]), 1e-300)),
            "rigid": dict(zip(RIGID_NAMES, (rb / max(rb.max(), 1e-300)).tolist(),
                              strict=True)),
            "nearest_wake_root": [float(sa[j].real), float(sa[j].imag / (2 * np.pi))]})
    top = sa_up[np.argsort(-sa_up.real)][:3]
    return {"wake_chords": float(case.aero.wake_chords),
            "states": int(dm.n_states), "dt_s": float(dt), "roots": rows,
            "wake_roots_least_damped": [[float(x.real), float(x.imag / (2 * np.pi))]
                                        for x in top]}


def result_tag(velocity: float, wake: float, rate: float | None) -> str:
    """Suffix of the result files: ``[_<V>ms][_wake<W>][_rate<R>]``."""
    return (("" if velocity == 30.0 else f"_{velocity:g}ms")
            + ("" if wake == 2.0 else f"_wake{wake:g}")
            + ("" if rate is None else f"_rate{rate:g}"))


def identify(a: argparse.Namespace) -> None:
    """``--identify-roots``: :func:`band_roots` at each wake length, written into the
    existing result JSON of ``a``'s velocity, wake and rate (atomically; rows of other wake
    lengths already there are kept)."""
    import json

    path = OUT / f"sfw_gla_control{result_tag(a.velocity, a.wake, a.rate)}.json"
    if not path.is_file():
        raise SystemExit(f"--identify-roots: {path} does not exist; run the study first")
    res = json.loads(path.read_text())
    rows = []
    for w in a.identify_roots:
        t1 = time.perf_counter()
        case = fg.gla_case(a.velocity, PANELS, w)
        row = band_roots(fg.full_model(case), case)
        row["seconds"] = time.perf_counter() - t1
        rows.append(row)
        print(w, [(round(r["real_1_per_s"], 4), round(r["frequency_hz"], 4),
                   r["beam_modes"][0]["label"], round(r["block_share"]["eta_dot"], 3))
                  for r in row["roots"]], row["wake_roots_least_damped"],
              f"{row['seconds']:.0f} s", flush=True)
    keep = [r for r in res.get("open_loop_roots_1_12hz_by_wake", [])
            if r["wake_chords"] not in a.identify_roots]
    res["open_loop_roots_1_12hz_by_wake"] = sorted(keep + rows, key=lambda r: r["wake_chords"])
    write_json_atomic(path, res)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--velocity", type=float, default=30.0)
    ap.add_argument("--wake", type=float, default=2.0, help="wake length (chords)")
    ap.add_argument("--order", type=int, default=60)
    ap.add_argument("--steps", type=int, default=400)
    ap.add_argument("--horizon", type=int, default=20)
    ap.add_argument("--tight", type=float, default=0.5, help="flap bound of the limited runs "
                    "(deg)")
    ap.add_argument("--rate", type=float, default=None, help="flap-rate bound (deg/s) of four "
                    "extra runs, at the 5 deg and the --tight bounds")
    ap.add_argument("--identify-roots", type=float, nargs="+", default=None, metavar="WAKE",
                    help="only the open-loop 1-12 Hz roots' identity (band_roots) at these "
                    "wake lengths (chords), added to the existing result JSON of --velocity / "
                    "--wake / --rate under 'open_loop_roots_1_12hz_by_wake' (other lengths' "
                    "rows kept); no design, no flights")
    a = ap.parse_args()
    if a.identify_roots is not None:
        identify(a)
        return
    if a.rate is not None and not (np.isfinite(a.rate) and a.rate > 0):
        ap.error(f"--rate = {a.rate!r}: must be a positive flap rate (deg/s)")
    rate = None if a.rate is None else np.radians(a.rate)
    t0 = time.perf_counter()
    v = a.velocity
    case = fg.gla_case(v, PANELS, a.wake)
    full = fg.full_model(case)
    dm = fg.design_model(full)
    t_model = time.perf_counter() - t0
    dt = dm.time_step_seconds
    t1 = time.perf_counter()
    hid = fg.design_reduction_input(dm)
    t_hidden = time.perf_counter() - t1
    t1 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the ROM's "unstable poles kept exactly" notice
        design = fg.GlaDesign.of(hid.model, a.order, FLAP_MAX, horizon=a.horizon)
    t_design = time.perf_counter() - t1
    tight = design.with_limit(np.radians(a.tight))
    t1 = time.perf_counter()
    z_full = fg.design_poles(hid)  # the full model's poles from the Schur forms, no eigvals
    rigid_full = fg.rigid_poles(None, dt, poles=z_full)
    rigid_rom = fg.rigid_poles(design.rom.A, dt)
    kept = [x for x in rigid_full if np.min(np.abs(rigid_rom - x)) < 1e-6] if rigid_rom.size \
        else []
    rigid_err = (float(max(np.min(np.abs(rigid_full - x)) for x in rigid_rom))
                 if rigid_rom.size else None)
    roots = fg.closed_loop_roots(dm, hid, design)
    t_roots = time.perf_counter() - t1
    rest = roots["rest"]
    low = np.abs(rest.imag) < 2 * np.pi * 30
    s_op = np.log(z_full[np.abs(z_full) > 1e-12]) / dt
    bff_open = ff.bff_root(s_op, (1.0, 12.0))
    bff_cl = ff.bff_root(rest, (1.0, 12.0))

    x_ref = float(full.gust_reference)
    gust = one_minus_cos(GUST_WV * v, GUST_LENGTH, front=x_ref, delay=GUST_DELAY, speed=v)
    g = fg.gust_history(case, gust, a.steps, x_ref)
    trim = solve_trim(build_aeroelastic(case, gravity=True))
    laws = {"open loop": (None, None), "LQR": (design.lqr, FLAP_MAX),
            "MPC": (design.mpc, FLAP_MAX),
            f"LQR, {a.tight:g} deg": (tight.lqr, np.radians(a.tight)),
            f"MPC, {a.tight:g} deg": (tight.mpc, np.radians(a.tight))}
    rates = {}
    if rate is not None:
        for lim, name in ((FLAP_MAX, ""), (np.radians(a.tight), f"{a.tight:g} deg, ")):
            limited = design.with_limit(lim, rate)
            for law in ("LQR", "MPC"):
                k = f"{law}, {name}{a.rate:g} deg/s"
                laws[k] = (getattr(limited, law.lower()), lim)
                rates[k] = rate
    nl, lin = {}, {}
    t_fly0 = time.perf_counter()
    for k, (law, lim) in laws.items():
        lin[k] = fg.fly_linear(dm, g, a.steps, law, k, lim)
        t1 = time.perf_counter()
        nl[k] = fg.fly_gust(case, trim, gust, a.steps, x_ref, law, k, lim)
        print(f"{k}: {time.perf_counter() - t1:.1f} s, failure {nl[k].failure}", flush=True)
    t_fly = time.perf_counter() - t_fly0
    rom_open = fg.fly_linear(design.rom, g, a.steps)

    res = {
        "case": "models/swept_flying_wing.toml", "panels": list(PANELS), "wake_chords": a.wake,
        "velocity": v, "dt_s": dt, "overrides": fg.GLA_OVERRIDES,
        "reference": "level-flight trim with gravity and thrust",
        "controls": list(fg.CONTROLS), "controls_note":
            "inner and outer trailing-edge pairs, both symmetric (the inner pair ganged "
            "symmetrically by override); flap deviations from the trim",
        "trim": {"alpha_deg": float(np.degrees(trim.alpha)),
                 "elevator_deg": float(np.degrees(trim.elevator)), "thrust_N": trim.thrust,
                 "weight_N": trim.weight},
        "gust": {"shape": "1-cos", "length_m": GUST_LENGTH, "w_over_V": GUST_WV,
                 "amplitude_m_s": GUST_WV * v, "front_delay_s": GUST_DELAY,
                 "reference_x_m": x_ref,
                 "handling": "measured disturbance of both Kalman filters; previewed over "
                             "the horizon by the MPC; the LQR is feedback only"},
        "full_order_states": int(dm.n_states),
        "removed": {"count": int(hid.removed.size),
                    "unstable_or_neutral_below_1hz": poles(
                        hid.removed[(np.abs(hid.removed) >= 1 - 1e-9)
                                    & (np.abs(np.angle(hid.removed)) / dt < 2 * np.pi)], dt)},
        "kept_states": int(hid.model.n_states), "rom_order": a.order,
        "rom_exact_poles": design.rom_kept,
        "rigid_poles_full": poles(rigid_full, dt), "rigid_poles_rom": poles(rigid_rom, dt),
        "rigid_poles_rom_minus_full_max_abs_z": rigid_err, "rigid_poles_kept": len(kept),
        "hsv_leading": design.hsv[:a.order + 5].tolist(), "weights": design.weights,
        "rom_open_loop_fit": {o: float(np.abs(rom_open.output(o) - lin["open loop"].output(o))
                                       .max() / np.abs(lin["open loop"].output(o)).max())
                              for o in fg.OUTPUTS},
        "closed_loop_linear_full_order": {
            "note": "unsaturated LQR loop; roots of the removed poles (not moved by the flaps) "
                    "apart",
            "removed_max_real": float(roots["removed"].real.max()),
            "rest_max_real_below_30hz": float(rest[low].real.max()),
            "rest_max_real_above_30hz": float(rest[~low].real.max()),
            "open_loop_max_real_below_30hz": float(
                s_op[np.abs(s_op.imag) < 2 * np.pi * 30].real.max()),
            "least_damped_1_12hz_open": [bff_open.real, bff_open.imag / (2 * np.pi)],
            "least_damped_1_12hz_closed": [bff_cl.real, bff_cl.imag / (2 * np.pi)]},
        "flap_rate_limit_deg_s": a.rate,
        "nonlinear": {k: summary(r, nl["open loop"], rates.get(k)) for k, r in nl.items()},
        "linear_full_order": {k: summary(r, lin["open loop"], rates.get(k))
                              for k, r in lin.items()},
        "nonlinear_minus_linear_of_linear_peak": {k: agreement(nl[k], lin[k]) for k in nl},
        "time_s": {"model": t_model, "drop_hidden": t_hidden, "design": t_design,
                   "poles_and_closed_loop_roots": t_roots, "flights": t_fly,
                   "total": time.perf_counter() - t0},
    }
    OUT.mkdir(exist_ok=True)
    tag = result_tag(v, a.wake, a.rate)
    write_json_atomic(OUT / f"sfw_gla_control{tag}.json", res)
    plot(nl, lin, OUT / f"sfw_gla_control{tag}.png", v, a.tight, a.wake)
    for k in nl:
        r = res["nonlinear"][k]
        print(k, {n: f"{x:.3g}" for n, x in r["peaks"].items()},
              {n: f"{x:.1f} %" for n, x in r["relief_percent"].items()},
              "sat", f"{r['saturated_fraction']:.2f}", r["flap_rate"], r["controller_step"])
    print(res["nonlinear_minus_linear_of_linear_peak"])
    print(res["closed_loop_linear_full_order"], res["rigid_poles_full"], rigid_err)


def plot(nl: dict, lin: dict, path: Path, v: float, tight: float, wake: float) -> None:
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11, 7.5))
    ax = fig.subplots(2, 2)
    scale = {"root_bending_strain": (1e6, "root bending strain (1e-6)"),
             "load_factor": (1.0, "load factor n_z - 1"),
             "attitude_y": (np.degrees(1.0), "pitch attitude (deg, from trim)")}
    for i, (name, (f, lab)) in enumerate(scale.items()):
        a = ax.flat[i]
        for k, r in nl.items():
            ls = "--" if "deg" in k else "-"
            line, = a.plot(r.t, f * r.output(name), ls, label=f"{k} (nonlinear)")
            a.plot(lin[k].t, f * lin[k].output(name), ":", color=line.get_color(), lw=1)
        a.set(xlabel="t (s)", ylabel=lab)
        a.grid(alpha=0.3)
    a = ax[1, 1]
    for k, r in nl.items():
        if r.solve_s.size == 0:
            continue
        line, = a.plot(r.t, np.degrees(r.flaps[:, 0]), "-" if "deg" not in k else "--",
                       label=f"{k}: inner")
        a.plot(r.t, np.degrees(r.flaps[:, 1]), "-." if "deg" not in k else ":",
               color=line.get_color(), label=f"{k}: outer")
    a.set(xlabel="t (s)", ylabel="flap from trim (deg)")
    a.grid(alpha=0.3)
    a.legend(fontsize=6)
    ax[0, 0].legend(fontsize=6)
    fig.suptitle(f"Swept flying wing, 4 x 8, {wake:g}-chord wake, trimmed at {v:g} m/s with "
                 "gravity: 10 m 1-cos gust "
                 f"w/V = {GUST_WV:g}, open loop / LQR / MPC (5 and {tight:g} deg limits); "
                 "nonlinear plant (lines), linear full order (dotted)", fontsize=8)
    fig.tight_layout()
    save_figure(fig, path)


if __name__ == "__main__":
    main()
