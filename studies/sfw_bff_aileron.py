"""The antisymmetric flutter root of the free-flying swept flying wing's 4 x 8 model at 45 m/s
(``sfw_bff_control.py``): what it is, whether finer lattices have it, and an aileron law that
removes it together with the BFF in one design.

Case: ``models/swept_flying_wing.toml`` as ``sfw_bff_control.py`` (6-chord wake, 45 m/s,
untrimmed, undeformed reference without gravity, no Newmark damping), the case file's
surfaces unchanged: ``outer`` ganged symmetrically (the elevator), ``inner`` antisymmetrically
(the aileron: starboard trailing edge down, port up).

1. Lattices (:data:`LATTICES`): the full-order model's roots below 60 Hz with Re s > 1e-3 1/s
   and the least damped antisymmetric roots above 5 Hz.  A root is antisymmetric when the
   aileron reaches it and the elevator does not: residues ``|w^H b|`` (left eigenvector
   scaled to ``w^H v = 1``, ``|v| = 1``) of the two inputs more than 1e3 apart; by the
   model's mirror symmetry one of the two is zero to round-off.
2. Mode shape at 4 x 8: the root's eigenvector's beam part fitted by least squares with the
   12 in-vacuo elastic modes of the same beam (``aeroctrl.beam.rigid.free_modes``, labelled as
   ``sfw_modes.py``: s/a symmetric/antisymmetric, fb flapwise bending, T torsion, ll in-plane);
   the participations ``|q_k| / sum |q|``.
3. Combined design at 4 x 8: [elevator, aileron] -> [pitch rate, root bending strain, roll
   rate]; the unit-circle and unstable poles the inputs do not reach or the outputs do not see
   removed exactly (``free_flight.drop_hidden``: the undamped beam modes near Nyquist, the
   neutral rigid-body modes) -- none of them unstable, which the study checks; balanced
   residualisation to :data:`ORDER` keeping the unstable poles exactly; the rate-penalised
   LQR and MPC of ``sfw_bff_control.py`` (:class:`aeroctrl.workflows.free_flight_rate.
   RateDesign`, both surfaces, |delta| <= 10 deg, 60 deg/s) through a Kalman filter of the
   ROM.  Full-order linear closed loop (all 717 states, nothing removed) and loop-at-a-time
   margins at each plant input.
4. Nonlinear plant from a 0.5 deg, 5-sample aileron pulse: open loop, the elevator-only law of
   ``sfw_bff_control.py`` (the symmetric law cannot reach the root), and the combined LQR and
   MPC; and the combined LQR after the elevator pulse of ``sfw_bff_control.py``.  The root's
   growth on the plant: the amplitude of the roll rate at the root's frequency in 0.4 s
   windows (:func:`root_amplitude`: a fit with the rigid roll as a quadratic trend) and the
   slope of its log after 0.5 s.

Writes ``studies/results/sfw_bff_aileron.json`` and ``sfw_bff_aileron.png``.  Run: ``python
studies/sfw_bff_aileron.py [--steps 600] [--order 100] [--lattices 4x8 4x10 6x8 6x10 8x8]``
(about 10 minutes on the loaded machine with the models cached in ``models/generated``, the
finer lattices' dense eigenproblems most of it).
"""

from __future__ import annotations

import argparse
import json
import time
import warnings

import numpy as np
import scipy.linalg as sla
import sfw_bff_control as bc
from sfw_modes import classify

from aeroctrl.beam.rigid import free_modes
from aeroctrl.io import write_json_atomic
from aeroctrl.workflows import free_flight as ff
from aeroctrl.workflows import free_flight_rate as fr
from aeroctrl.workflows.reports import beam_model

OUT = bc.OUT
LATTICES = ("4x8", "4x10", "6x8", "6x10", "8x8")
INPUTS = ("outer", "inner")
"""Elevator (symmetric) and aileron (antisymmetric) of the case file."""
OUTPUTS = ("pitch_rate", "root_bending_strain", "roll_rate")
SCALES = (3 * ff.Q_SCALE, 3 * ff.STRAIN_SCALE, 3 * ff.Q_SCALE)
"""Output scales of the cost and the filter (rad/s, strain, rad/s): ``sfw_bff_control``'s, the
roll rate as the pitch rate."""
ORDER = 100
"""ROM order: at 70 the Hankel singular values are still ~5 (of the scaled outputs) and the
loop on the full-order model keeps an unstable 0.70 Hz root (+0.45 1/s); at 100 they are 0.03."""
PULSE = bc.PULSE
ANTI_BAND_HZ = (25.0, 50.0)
WINDOW_S = 0.4
"""Window (s) of the root-frequency amplitude of the nonlinear runs (14 periods at 35 Hz)."""


def parse_lattice(text: str) -> tuple[int, int]:
    """``"MxN"`` -> ``(M, N)`` chordwise and spanwise panels per side."""
    try:
        m, n = (int(x) for x in text.lower().split("x"))
    except ValueError:
        raise ValueError(f"lattice = {text!r}: allowed values are MxN, e.g. 4x8") from None
    return m, n


def residues(dm) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Continuous roots (1/s), input residues ``|w^H b|`` ``(n, m)`` and unit right
    eigenvectors of an explicit model."""
    dt = dm.time_step_seconds
    a, b = np.asarray(dm.A), np.asarray(dm.B)
    z, wl, vr = sla.eig(a, left=True, right=True)
    vr = vr / np.linalg.norm(vr, axis=0)
    wl = wl / np.einsum("ij,ij->j", wl.conj(), vr).conj()
    s = np.full(z.shape, -np.inf + 0j)
    ok = np.abs(z) > 1e-12
    s[ok] = np.log(z[ok].astype(complex)) / dt
    return s, np.abs(wl.conj().T @ b), vr


def lattice_row(panels: tuple[int, int], velocity: float) -> dict:
    """Unstable roots and the least damped antisymmetric roots of one lattice."""
    t0 = time.perf_counter()
    full = ff.full_model(bc.case_at(velocity, panels))
    dm = ff.channel_model(full, INPUTS, ("roll_rate", "pitch_rate"))
    s, res, _ = residues(dm)
    up = (s.imag >= 0) & (s.imag < 2 * np.pi * 60) & np.isfinite(s.real)

    def kind(i: int) -> str:
        e, a = res[i]
        return "antisymmetric" if a > 1e3 * e else ("symmetric" if e > 1e3 * a else "mixed")

    rows = [{"real_1_per_s": float(s[i].real), "frequency_hz": float(s[i].imag / (2 * np.pi)),
             "kind": kind(i), "residue_elevator": float(res[i, 0]),
             "residue_aileron": float(res[i, 1])}
            for i in np.nonzero(up)[0]]
    anti = sorted((r for r in rows if r["kind"] == "antisymmetric" and r["frequency_hz"] > 5),
                  key=lambda r: -r["real_1_per_s"])
    band = [r for r in anti if ANTI_BAND_HZ[0] <= r["frequency_hz"] <= ANTI_BAND_HZ[1]]
    return {"panels": list(panels), "states": int(dm.n_states),
            "dt_s": float(dm.time_step_seconds),
            "unstable": [r for r in rows if r["real_1_per_s"] > 1e-3],
            "least_damped_antisymmetric": anti[:4],
            "least_damped_antisymmetric_25_50hz": band[0] if band else None,
            "seconds": time.perf_counter() - t0}


def mode_shape(velocity: float) -> dict:
    """The 4 x 8 antisymmetric unstable root's beam motion in the in-vacuo modes."""
    case = bc.case_at(velocity)
    full = ff.full_model(case)
    dm = ff.channel_model(full, INPUTS, ("roll_rate", "pitch_rate"))
    s, res, vr = residues(dm)
    cand = np.nonzero((s.real > 1e-3) & (s.imag > 0) & (res[:, 1] > 1e3 * res[:, 0]))[0]
    if cand.size == 0:
        return {"root": None}
    i = int(cand[np.argmax(s[cand].real)])
    e0, e1 = full.blocks["eta"]
    eta = vr[e0:e1, i]
    model = beam_model(case)
    _, freqs, shapes = free_modes(model, 12)
    phi = shapes[:model.n_dof]
    q, *_ = np.linalg.lstsq(phi, eta, rcond=None)
    fit = float(np.linalg.norm(phi @ q - eta) / np.linalg.norm(eta))
    labels = classify(model, shapes)
    share = np.abs(q) / np.abs(q).sum()
    order = np.argsort(-share)
    nodal = model.nodal_array(eta)
    star, port = model.member_nodes[0], model.member_nodes[1]
    w_s, w_p = nodal[star, 2], nodal[port, 2]
    return {"root": [float(s[i].real), float(s[i].imag / (2 * np.pi))],
            "residue_elevator": float(res[i, 0]), "residue_aileron": float(res[i, 1]),
            "modal_fit_relative_residual": fit,
            "participation": [{"mode": int(k), "label": labels[k], "hz": float(freqs[k]),
                               "share": float(share[k])} for k in order[:5]],
            "heave_antisymmetry": float(np.linalg.norm(w_s + w_p)
                                        / max(np.linalg.norm(w_s - w_p), 1e-300))}


def root_amplitude(t: np.ndarray, x: np.ndarray, f_hz: float, window: float = WINDOW_S
                   ) -> np.ndarray:
    """Amplitude of the ``f_hz`` component of ``x`` in consecutive windows from 0.1 s:
    least-squares fit of ``cos``, ``sin`` at ``f_hz`` and a quadratic trend (the rigid roll) in
    each; rows ``[window centre (s), amplitude]``."""
    out, t0 = [], 0.1
    while t0 + window <= t[-1] + 1e-9:
        m = (t >= t0) & (t < t0 + window)
        tt = t[m] - t0
        a = np.column_stack([np.cos(2 * np.pi * f_hz * tt), np.sin(2 * np.pi * f_hz * tt),
                             np.ones_like(tt), tt, tt ** 2])
        c, *_ = np.linalg.lstsq(a, x[m], rcond=None)
        out.append([t0 + window / 2, float(np.hypot(c[0], c[1]))])
        t0 += window
    return np.array(out)


def root_growth(w: np.ndarray, t_start: float = 0.5) -> float | None:
    """Least-squares slope (1/s) of the log amplitudes of :func:`root_amplitude`'s windows
    centred after ``t_start`` (the pulse's transient before); ``None`` with fewer than 3."""
    k = w[:, 0] > t_start
    if k.sum() < 3:
        return None
    return float(np.polyfit(w[k, 0], np.log(w[k, 1]), 1)[0])


def summary(z: np.ndarray, dt: float, s_open: np.ndarray) -> dict:
    s = np.log(z[np.abs(z) > 1e-12].astype(complex)) / dt
    return {**bc.root_summary(z, dt), "max_real_all": float(s.real.max()),
            "unstable_count": int(np.sum(np.abs(z) > 1 + 1e-9)),
            "moved_least_damped": bc.moved_roots(s, s_open)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--velocity", type=float, default=45.0)
    ap.add_argument("--order", type=int, default=ORDER)
    ap.add_argument("--steps", type=int, default=600)
    ap.add_argument("--lattices", nargs="*", default=list(LATTICES))
    a = ap.parse_args()
    t0 = time.perf_counter()
    lattices = [lattice_row(parse_lattice(x), a.velocity) for x in a.lattices]
    shape = mode_shape(a.velocity)
    case = bc.case_at(a.velocity)
    full = ff.full_model(case)
    dm = ff.channel_model(full, INPUTS, OUTPUTS)
    dt = dm.time_step_seconds
    s_open = ff.continuous_roots(np.asarray(dm.A), dt)
    hid = ff.drop_hidden(dm)
    s_rem = np.log(hid.removed.astype(complex)) / dt
    from aeroctrl.rom import reduce

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # "unstable poles kept exactly": counted below
        rom, _, hsv = reduce(hid.model, a.order, "residualise", algorithm="dense",
                             output_scale=list(SCALES))
    rate = np.radians(bc.RATE_MAX_DEG_S)
    design = fr.RateDesign.on(rom, SCALES, bc.FLAP_MAX, np.radians(bc.RATE_SCALE_DEG_S),
                              bc.FLAP_MAX, rate)
    z_full = sla.eigvals(fr.incremental_loop_matrix(dm, rom, design.Kx, design.Ku, design.L))
    lin = {"full_order": summary(z_full, dt, s_open)}
    mg = {}
    for ch, name in enumerate(INPUTS):
        m_ = fr.loop_margins(*fr.input_loop(hid.model, rom, design.Kx, design.Ku, design.L,
                                            ch), dt, 2000)
        for g in (0.8, 1.2):
            gains = np.ones(len(INPUTS))
            gains[ch] = g
            z = sla.eigvals(fr.incremental_loop_matrix(dm, rom, design.Kx, design.Ku, design.L,
                                                       gains))
            m_[f"gain_{g:g}"] = summary(z, dt, s_open)
        mg[name] = m_
    # the elevator-only law of sfw_bff_control on the same plant
    dm_e = ff.design_model(full)
    hid_e = ff.drop_hidden(dm_e)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        rom_e, _, _ = reduce(hid_e.model, 60, "residualise", algorithm="dense",
                             output_scale=[ff.Q_SCALE, ff.STRAIN_SCALE])
    elev = fr.RateDesign.on(rom_e, bc.OUTPUT_SCALES, bc.FLAP_MAX,
                            np.radians(bc.RATE_SCALE_DEG_S), bc.FLAP_MAX, rate)
    f_anti = None if shape["root"] is None else shape["root"][1]
    kw = {"inputs": INPUTS, "measured": OUTPUTS, "pulse_input": "inner"}
    runs = {"open loop": ff.fly(case, a.steps, None, PULSE, "open loop", inputs=INPUTS,
                                pulse_input="inner"),
            "elevator-only LQR": ff.fly(case, a.steps, elev.lqr, PULSE, "elevator-only LQR",
                                        pulse_input="inner"),
            "LQR": ff.fly(case, a.steps, design.lqr, PULSE, "LQR", **kw),
            "MPC": ff.fly(case, a.steps, design.mpc, PULSE, "MPC", **kw),
            "LQR, elevator pulse": ff.fly(case, a.steps, design.lqr, PULSE,
                                          "LQR, elevator pulse", inputs=INPUTS,
                                          measured=OUTPUTS, pulse_input="outer")}
    nl = {}
    for k, r in runs.items():
        p = np.abs(r.output("roll_rate"))
        q = np.abs(r.output("pitch_rate"))
        n4 = len(p) // 4
        rec = {"peak_roll_rate": float(p.max()), "last_quarter_peak_roll_rate":
               float(p[-n4:].max()), "peak_pitch_rate": float(q.max()),
               "last_quarter_peak_pitch_rate": float(q[-n4:].max()),
               "peak_bending_strain": float(np.abs(r.output("root_bending_strain")).max()),
               "final_bank_deg": float(np.degrees(r.output("attitude_x")[-1])),
               "failure": r.failure, "duration_s": float(r.t[-1]),
               "controller_step": bc.stats(r.solve_s) if r.solve_s.size else None}
        for j, name in enumerate(r.inputs):
            u = r.flaps[:, j]
            du = np.abs(np.diff(u[PULSE[1]:]))
            rec[f"peak_{name}_after_pulse_deg"] = float(np.degrees(np.abs(u[PULSE[1] + 1:])
                                                                    .max()))
            rec[f"peak_{name}_rate_after_pulse_deg_s"] = float(np.degrees(du.max()) / dt)
            rec[f"{name}_on_rate_limit_fraction"] = float(np.mean(du >= rate * dt
                                                                  * (1 - 1e-6)))
        if f_anti is not None:
            w = root_amplitude(r.t, r.output("roll_rate"), f_anti)
            rec["roll_rate_at_root_frequency"] = {
                "window_centres_s": w[:, 0].tolist(), "amplitude": w[:, 1].tolist(),
                "growth_1_per_s": root_growth(w)}
        nl[k] = rec
    res = {"case": bc.CASE.name, "velocity": a.velocity, "wake_chords": bc.WAKE,
           "reference": "untrimmed, undeformed, no gravity", "lattices": lattices,
           "mode_shape_4x8": shape,
           "design": {"inputs": list(INPUTS), "outputs": list(OUTPUTS), "rom_order": a.order,
                      "full_order_states": int(dm.n_states), "kept_states":
                      int(hid.model.n_states),
                      "removed": {"count": int(hid.removed.size),
                                  "max_real_1_per_s": float(s_rem.real.max()),
                                  "unstable_count": int(np.sum(np.abs(hid.removed)
                                                               > 1 + 1e-9))},
                      "rom_unstable_kept": int(np.sum(np.abs(sla.eigvals(np.asarray(rom.A)))
                                                      >= 1 - 1e-8)),
                      "hsv_leading": np.asarray(hsv)[:a.order + 5].tolist(),
                      "weights": design.weights},
           "open_loop_unstable": [[float(x.real), float(x.imag / (2 * np.pi))] for x in s_open
                                  if x.real > 1e-3 and x.imag >= 0],
           "closed_loop_linear": lin, "margins_at_plant_input": mg,
           "nonlinear": nl, "pulse": {"amplitude_deg": float(np.degrees(PULSE[0])),
                                      "samples": PULSE[1]},
           "time_s": time.perf_counter() - t0}
    write_json_atomic(OUT / "sfw_bff_aileron.json", res)
    plot(runs, s_open, z_full, dt, a.velocity)
    print(json.dumps({"lattices": [(x["panels"], [(round(u["real_1_per_s"], 3),
                                                   round(u["frequency_hz"], 2), u["kind"])
                                                  for u in x["unstable"]])
                                   for x in lattices], "shape": shape}, indent=None))
    print(json.dumps(res["design"]["removed"]), json.dumps(lin))
    print(json.dumps({k: {j: v[j] for j in ("disk_gain", "disk_phase_deg", "gain_margin",
                                            "phase_margin_deg")} for k, v in mg.items()}))
    for k, v in nl.items():
        print(k, v)


def plot(runs, s_open, z, dt, velocity: float) -> None:
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(3, 3, figsize=(14, 10))
    for i, r in enumerate(runs.values()):
        st = {"ls": "--" if "elevator" in r.label else ("-" if r.label != "MPC" else ":"),
              "color": f"C{i}", "label": r.label}
        ax[0, 0].plot(r.t, r.output("roll_rate"), **st)
        ax[0, 1].plot(r.t, r.output("pitch_rate"), **st)
        ax[0, 2].plot(r.t, r.output("root_bending_strain") * 1e6, **st)
        for j, name in enumerate(r.inputs):
            u = np.degrees(r.flaps[:, j])
            row = 1 if name == "inner" else 2
            ax[row, 0].plot(r.t, u, **st)
            ax[row, 1].plot(r.t[1:], np.diff(u) / dt, **st)
    ax[0, 0].set(xlabel="t (s)", ylabel="roll rate (rad/s)")
    ax[0, 1].set(xlabel="t (s)", ylabel="pitch rate (rad/s)")
    ax[0, 2].set(xlabel="t (s)", ylabel="root bending strain (1e-6)")
    ax[1, 0].set(xlabel="t (s)", ylabel="aileron (inner, antisymmetric) (deg)")
    ax[1, 1].set(xlabel="t (s)", ylabel="aileron rate (deg/s)")
    ax[2, 0].set(xlabel="t (s)", ylabel="elevator (outer, symmetric) (deg)")
    ax[2, 1].set(xlabel="t (s)", ylabel="elevator rate (deg/s)")
    s = np.log(z[np.abs(z) > 1e-12].astype(complex)) / dt
    for x, mk, lab in ((s_open, "x", "open loop"), (s, "o", "combined LQR (unconstrained)")):
        sel = (x.imag >= 0) & (x.imag < 2 * np.pi * 60) & (x.real > -30)
        for a_ in (ax[1, 2], ax[2, 2]):
            a_.plot(x[sel].real, x[sel].imag / (2 * np.pi), mk, mfc="none", label=lab)
    ax[2, 2].set(xlim=(-8, 5), ylim=(25, 45))
    for a_ in (ax[1, 2], ax[2, 2]):
        a_.axvline(0, color="k", lw=0.5)
        a_.set(xlabel="Re s (1/s)", ylabel="frequency (Hz)")
    bc.finish(fig, ax, f"Swept flying wing, 4 x 8 panels, {velocity:g} m/s: elevator + aileron "
              "law (nonlinear plant after an aileron pulse)", "sfw_bff_aileron.png")


if __name__ == "__main__":
    main()
