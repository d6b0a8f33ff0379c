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
   rate, bank angle] (:func:`combined_design`); the unit-circle and unstable poles the inputs
   do not reach or the outputs do not see removed exactly -- the six neutral rigid-body poles
   at ``z = 1`` (a shared eigenspace, so per eigenvalue residues mean nothing there) replaced
   by their minimal part, the bank integrator (:func:`drop_hidden_neutral`), the rest by
   ``free_flight.drop_hidden`` (the undamped beam modes near Nyquist) -- none of them
   unstable, which the study checks; balanced residualisation to :data:`ORDER` keeping the
   unstable poles and the bank integrator exactly; the rate-penalised LQR and MPC of
   ``sfw_bff_control.py`` (:class:`aeroctrl.workflows.free_flight_rate.RateDesign`, both
   surfaces, |delta| <= 10 deg, 60 deg/s; the bank angle scaled by :data:`BANK_SCALE`)
   through a Kalman filter of the ROM.  Full-order linear closed loop (all 717 states,
   nothing removed) and loop-at-a-time margins at each plant input.  ``--without-bank``: the
   earlier law on the first three outputs (bank neutral), its margins and its LQR run, added
   to the result JSON as ``without_bank``.
4. Nonlinear plant from a 0.5 deg, 5-sample aileron pulse: open loop, the elevator-only law of
   ``sfw_bff_control.py`` (the symmetric law cannot reach the root), and the combined LQR and
   MPC; and the combined LQR after the elevator pulse of ``sfw_bff_control.py``.  Each run's
   bank angle (peak, final, last quarter's peak) and final heading.  The root's
   growth on the plant: the amplitude of the roll rate at the root's frequency in 0.4 s
   windows (:func:`root_amplitude`: a fit with the rigid roll as a quadratic trend) and the
   slope of its log after 0.5 s.

Writes ``studies/results/sfw_bff_aileron.json`` and ``sfw_bff_aileron.png``.  Run: ``python
studies/sfw_bff_aileron.py [--steps 600] [--order 100] [--lattices 4x8 4x10 6x8 6x10 8x8]
[--lattices-from OLD.json] [--work DIR]``, then ``--without-bank [--work DIR]`` (about 10
minutes on the loaded machine with the models cached in ``models/generated``, the finer
lattices' dense eigenproblems most of it; ``--lattices-from`` takes the lattice rows, which do
not depend on the law, from an earlier result; ``--work`` keeps the design and each flight in
a directory outside the source tree as checksummed artifacts whose names hash the arguments
they depend on (``stages.py``: no pickle; other arguments compute again), so that a run
stopped on a loaded machine goes on where it stopped).
"""

from __future__ import annotations

import argparse
import json
import time
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import scipy.linalg as sla
import sfw_bff_control as bc
from sfw_modes import classify
from stages import stage_path, staged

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
BANK_SCALE = np.radians(1.0)
"""Scale (rad) of the bank angle in the cost and the filter of the combined law (1 and 3 deg
give the same margins to 0.3 %)."""
BANK_OUTPUTS = OUTPUTS + ("attitude_x",)
"""Measured outputs of the combined law: :data:`OUTPUTS` and the bank angle (rad)."""
BANK_SCALES = SCALES + (BANK_SCALE,)
NEUTRAL_TOL = 1e-6
"""Distance ``|z - 1|`` within which a pole belongs to the neutral rigid-body cluster."""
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



def _krylov_basis(a: np.ndarray, b: np.ndarray, tol: float) -> np.ndarray:
    """Orthonormal basis ``(n, r)`` of the Krylov space of ``(a - I, b)`` (the controllable
    subspace of ``(a, b)``), rank by singular values above ``tol`` times the largest."""
    n = a.shape[0]
    blocks, x = [], b
    for _ in range(n):
        blocks.append(x)
        x = (a - np.eye(n)) @ x
    u, sv, _ = np.linalg.svd(np.hstack(blocks), full_matrices=False)
    r = int(np.sum(sv > tol * max(float(sv.max(initial=0.0)), 1e-300)))
    return u[:, :r]


def drop_hidden_neutral(model, cluster: float = NEUTRAL_TOL, rank_tol: float = 1e-8
                        ) -> ff.Hidden:
    """:func:`aeroctrl.workflows.free_flight.drop_hidden` for a model whose outputs see part
    of the neutral rigid-body cluster (e.g. the bank angle).

    The free-flying model without gravity has six poles at ``z = 1`` to 1e-13 (heading, the
    heave / flight path, the bank and three of the in-plane velocities and the yaw rate);
    their eigenvectors are any basis of a shared eigenspace, so the per-eigenvalue residue
    test of ``drop_hidden`` is meaningless among them once an output sees one of them.  Here
    an ordered real Schur form puts the poles with ``|z - 1| < cluster`` first, a Sylvester
    equation decouples them (``T_11 X - X T_22 = -T_12``), and the cluster is replaced by
    its minimal part, the controllable subspace of ``(T_11, B_1)`` and of it the observable
    quotient (Krylov bases of ``T_11 - I``, rank by ``rank_tol`` of the largest singular
    value); the rest goes through ``drop_hidden``.  The kept model is the block-diagonal
    union, with the full model's transfer function (exact up to the rank decisions).

    Parameters
    ----------
    model
        Explicit command-form model (:func:`aeroctrl.workflows.free_flight.channel_model`).
    cluster
        ``|z - 1|`` of the neutral cluster.
    rank_tol
        Relative singular-value threshold of the minimal part.

    Returns
    -------
    Hidden
        ``model`` the kept model (minimal neutral states first), ``removed`` the removed
        eigenvalues (the cluster's removed ones and ``drop_hidden``'s), ``residue`` of
        ``drop_hidden``'s removed ones; ``Q2`` is ``None`` (no state restriction: the
        cluster's minimal states are a quotient).
    """
    from dataclasses import replace

    from scipy.linalg import lapack

    b, c = np.asarray(model.B, float), np.asarray(model.C, float)
    t, q, k = sla.schur(np.asarray(model.A, float), output="real",
                        sort=lambda re, im: abs(complex(re, im) - 1.0) < cluster)
    q1, q2 = q[:, :k], q[:, k:]
    t11, t22 = t[:k, :k], t[k:, k:]
    # T11 X - X T22 = -T12 on the quasi-triangular blocks (solve_sylvester's own Schur forms
    # lose two digits of the elevator's round-off bank response here)
    x, scale, _ = lapack.dtrsyl(t11, t22, -t[:k, k:], isgn=-1)
    x = x / scale
    b1, c1 = q1.T @ b - x @ (q2.T @ b), c @ q1
    uc = _krylov_basis(t11, b1, rank_tol)
    ac, bc_, cc = uc.T @ t11 @ uc, uc.T @ b1, c1 @ uc
    vo = _krylov_basis(ac.T, cc.T, rank_tol)
    an, bn, cn = vo.T @ ac @ vo, vo.T @ bc_, cc @ vo
    rest = ff.drop_hidden(replace(model, A=t22, B=q2.T @ b, C=c @ (q1 @ x + q2), E=None))
    r, m = an.shape[0], rest.model
    ra = np.asarray(m.A)
    kept = replace(m, A=np.block([[an, np.zeros((r, ra.shape[0]))],
                                  [np.zeros((ra.shape[0], r)), ra]]),
                   B=np.vstack([bn, np.asarray(m.B)]), C=np.hstack([cn, np.asarray(m.C)]))
    gone = np.sort_complex(sla.eigvals(t11))[:k - r]
    return ff.Hidden(kept, None, np.concatenate([gone, rest.removed]), rest.residue)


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


@dataclass
class Combined:
    """The combined elevator + aileron law on one full-order model (:func:`combined_design`).

    Attributes
    ----------
    dm
        The full-order channel model [elevator, aileron] -> outputs (explicit, command form).
    hid
        The hidden poles removed and the kept model.
    rom, hsv
        The balanced ROM and its Hankel singular values.
    design
        The rate-penalised LQR / MPC through a Kalman filter of the ROM.
    outputs
        The measured outputs.
    """

    dm: Any
    hid: ff.Hidden
    rom: Any
    hsv: np.ndarray
    design: fr.RateDesign
    outputs: tuple[str, ...]


def combined_design(full, order: int = ORDER, bank: bool = True) -> Combined:
    """The combined law of this study on a full-order model (:func:`aeroctrl.workflows.
    free_flight.full_model`).

    Parameters
    ----------
    full
        The full-order free-flying model.
    order
        ROM order (the unstable poles kept exactly).
    bank
        Measure and weight the bank angle (:data:`BANK_OUTPUTS`, :data:`BANK_SCALES`; hidden
        poles by :func:`drop_hidden_neutral`, which keeps the bank integrator); ``False``: the
        earlier law on :data:`OUTPUTS` (bank neutral, removed by ``drop_hidden``).

    Returns
    -------
    Combined
    """
    from aeroctrl.rom import reduce

    outputs, scales = (BANK_OUTPUTS, BANK_SCALES) if bank else (OUTPUTS, SCALES)
    dm = ff.channel_model(full, INPUTS, outputs)
    hid = drop_hidden_neutral(dm) if bank else ff.drop_hidden(dm)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # "unstable poles kept exactly": counted by the caller
        rom, _, hsv = reduce(hid.model, order, "residualise", algorithm="dense",
                             output_scale=list(scales))
    design = fr.RateDesign.on(rom, scales, bc.FLAP_MAX, np.radians(bc.RATE_SCALE_DEG_S),
                              bc.FLAP_MAX, np.radians(bc.RATE_MAX_DEG_S))
    return Combined(dm, hid, rom, np.asarray(hsv), design, outputs)


def design_record(c: Combined, s_open: np.ndarray, gains: tuple[float, ...] = (0.8, 1.2)
                  ) -> dict:
    """JSON record of a combined design: its model, its full-order loop and its margins (and
    the full-order loop with each input's gain at ``gains``)."""
    dt = c.dm.time_step_seconds
    d = c.design
    s_rem = np.log(c.hid.removed.astype(complex)) / dt
    z_full = sla.eigvals(fr.incremental_loop_matrix(c.dm, c.rom, d.Kx, d.Ku, d.L))
    mg = {}
    for ch, name in enumerate(INPUTS):
        m_ = fr.loop_margins(*fr.input_loop(c.hid.model, c.rom, d.Kx, d.Ku, d.L, ch), dt,
                             2000)
        for g in gains:
            gv = np.ones(len(INPUTS))
            gv[ch] = g
            z = sla.eigvals(fr.incremental_loop_matrix(c.dm, c.rom, d.Kx, d.Ku, d.L, gv))
            m_[f"gain_{g:g}"] = summary(z, dt, s_open)
        mg[name] = m_
    return {"design": {"inputs": list(INPUTS), "outputs": list(c.outputs),
                       "rom_order": int(c.rom.n_states),
                       "full_order_states": int(c.dm.n_states),
                       "kept_states": int(c.hid.model.n_states),
                       "removed": {"count": int(c.hid.removed.size),
                                   "max_real_1_per_s": float(s_rem.real.max()),
                                   "unstable_count": int(np.sum(np.abs(c.hid.removed)
                                                                > 1 + 1e-9))},
                       "rom_unstable_kept": int(np.sum(np.abs(sla.eigvals(np.asarray(
                           c.rom.A))) >= 1 - 1e-8)),
                       "hsv_leading": c.hsv[:c.rom.n_states + 5].tolist(),
                       "weights": d.weights},
            "closed_loop_linear": {"full_order": summary(z_full, dt, s_open)},
            "margins_at_plant_input": mg, "z_full": z_full}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--velocity", type=float, default=45.0)
    ap.add_argument("--order", type=int, default=ORDER)
    ap.add_argument("--steps", type=int, default=600)
    ap.add_argument("--lattices", nargs="*", default=list(LATTICES))
    ap.add_argument("--lattices-from", type=Path, default=None,
                    help="take the lattice rows from this earlier result JSON (they do not "
                    "depend on the law) instead of computing them")
    ap.add_argument("--without-bank", action="store_true",
                    help="only the earlier law without the bank angle (its design, margins "
                    "and aileron-pulse LQR run), added to the existing result JSON under "
                    "'without_bank'")
    ap.add_argument("--work", type=Path, default=None,
                    help="work directory (outside the source tree) keeping the design and "
                    "each flight once computed: rerun the same command to go on")
    a = ap.parse_args()
    t0 = time.perf_counter()
    work = a.work
    if a.without_bank:
        without_bank(a)
        return
    if a.lattices_from is None:
        lattices = [lattice_row(parse_lattice(x), a.velocity) for x in a.lattices]
    else:
        prev = json.loads(a.lattices_from.read_text())
        if prev.get("velocity") != a.velocity:
            ap.error(f"--lattices-from = {a.lattices_from}: velocity {prev.get('velocity')} "
                     f"is not --velocity {a.velocity}")
        lattices = prev["lattices"]
    shape = staged(work, "mode_shape", [a.velocity], lambda: mode_shape(a.velocity))
    case = bc.case_at(a.velocity)
    full = ff.full_model(case)

    def design_stage():
        comb = combined_design(full, a.order, bank=True)
        s_open = ff.continuous_roots(np.asarray(comb.dm.A), comb.dm.time_step_seconds)
        return comb.rom, s_open, design_record(comb, s_open), comb.dm.time_step_seconds

    rom, s_open, rec, dt = staged(work, "design", [a.velocity, a.order], design_stage)
    z_full = rec.pop("z_full")
    print(f"design {time.perf_counter() - t0:.0f} s", flush=True)
    rate = np.radians(bc.RATE_MAX_DEG_S)
    design = fr.RateDesign.on(rom, BANK_SCALES, bc.FLAP_MAX, np.radians(bc.RATE_SCALE_DEG_S),
                              bc.FLAP_MAX, rate)
    # the elevator-only law of sfw_bff_control on the same plant
    from aeroctrl.rom import reduce

    def elevator_rom():
        hid_e = ff.drop_hidden(ff.design_model(full))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return reduce(hid_e.model, 60, "residualise", algorithm="dense",
                          output_scale=[ff.Q_SCALE, ff.STRAIN_SCALE])[0]

    rom_e = staged(work, "elevator_rom", [a.velocity], elevator_rom)
    elev = fr.RateDesign.on(rom_e, bc.OUTPUT_SCALES, bc.FLAP_MAX,
                            np.radians(bc.RATE_SCALE_DEG_S), bc.FLAP_MAX, rate)
    f_anti = None if shape["root"] is None else shape["root"][1]
    kw = {"inputs": INPUTS, "measured": BANK_OUTPUTS, "pulse_input": "inner"}
    plan = {"open loop": (None, {"inputs": INPUTS, "pulse_input": "inner"}),
            "elevator-only LQR": (elev.lqr, {"pulse_input": "inner"}),
            "LQR": (design.lqr, kw), "MPC": (design.mpc, kw),
            "LQR, elevator pulse": (design.lqr, {**kw, "pulse_input": "outer"})}
    runs = {}
    for k, (law, kws) in plan.items():
        runs[k] = staged(work, f"run {k}", [a.velocity, a.order, a.steps],
                         lambda law=law, kws=kws, k=k: ff.fly(case, a.steps, law, PULSE, k,
                                                              **kws))
        print(f"{k}: {time.perf_counter() - t0:.0f} s", flush=True)
    nl = {k: run_summary(r, dt, rate, f_anti) for k, r in runs.items()}
    print(f"flights {time.perf_counter() - t0:.0f} s", flush=True)
    res = {"case": bc.CASE.name, "velocity": a.velocity, "wake_chords": bc.WAKE,
           "reference": "untrimmed, undeformed, no gravity", "lattices": lattices,
           "lattices_from": None if a.lattices_from is None else a.lattices_from.name,
           "mode_shape_4x8": shape, **rec,
           "open_loop_unstable": [[float(x.real), float(x.imag / (2 * np.pi))] for x in s_open
                                  if x.real > 1e-3 and x.imag >= 0],
           "nonlinear": nl, "pulse": {"amplitude_deg": float(np.degrees(PULSE[0])),
                                      "samples": PULSE[1]},
           "time_s": time.perf_counter() - t0,
           "time_note": "this invocation's; with --work the stages already in the work "
                        "directory were loaded, not computed" if work is not None else None}
    wb_key = [a.velocity, a.order, a.steps]
    prev = None if work is None or not stage_path(work, "without_bank_run", wb_key).is_file() \
        else staged(work, "without_bank_run", wb_key, lambda: None)
    if prev is not None:
        old = json.loads((OUT / "sfw_bff_aileron.json").read_text()).get("without_bank")
        if old is not None:  # keep the earlier law's record of the same work directory
            res["without_bank"] = old
    write_json_atomic(OUT / "sfw_bff_aileron.json", res)
    plot(runs, s_open, z_full, dt, a.velocity, prev)
    print(json.dumps({"lattices": [(x["panels"], [(round(u["real_1_per_s"], 3),
                                                   round(u["frequency_hz"], 2), u["kind"])
                                                  for u in x["unstable"]])
                                   for x in lattices], "shape": shape}, indent=None))
    print_record(rec, nl)


def print_record(rec: dict, nl: dict) -> None:
    print(json.dumps(rec["design"]["removed"]), json.dumps(rec["closed_loop_linear"]))
    print(json.dumps({k: {j: v[j] for j in ("disk_gain", "disk_phase_deg", "gain_margin",
                                            "phase_margin_deg")}
                      for k, v in rec["margins_at_plant_input"].items()}))
    for k, v in nl.items():
        print(k, {j: x for j, x in v.items() if j != "roll_rate_at_root_frequency"})


def without_bank(a: argparse.Namespace) -> None:
    """``--without-bank``: the earlier combined law (outputs without the bank angle): its
    design record (margins, no gain checks) and its LQR after the aileron pulse on the
    nonlinear plant, added to the existing result JSON under ``without_bank``."""
    path = OUT / "sfw_bff_aileron.json"
    if not path.is_file():
        raise SystemExit(f"--without-bank: {path} does not exist; run the study first")
    res = json.loads(path.read_text())
    t0 = time.perf_counter()
    case = bc.case_at(a.velocity)
    full = ff.full_model(case)

    def design_stage():
        c = combined_design(full, a.order, bank=False)
        s_open = ff.continuous_roots(np.asarray(c.dm.A), c.dm.time_step_seconds)
        return c.rom, design_record(c, s_open, gains=()), c.dm.time_step_seconds

    rom, rec, dt = staged(a.work, "without_bank_design", [a.velocity, a.order], design_stage)
    rec.pop("z_full")
    law = fr.RateDesign.on(rom, SCALES, bc.FLAP_MAX, np.radians(bc.RATE_SCALE_DEG_S),
                           bc.FLAP_MAX, np.radians(bc.RATE_MAX_DEG_S)).lqr
    f_anti = (res.get("mode_shape_4x8") or {}).get("root")
    f_anti = None if f_anti is None else f_anti[1]
    r = staged(a.work, "without_bank_run", [a.velocity, a.order, a.steps], lambda: ff.fly(
        case, a.steps, law, PULSE, "LQR without bank", inputs=INPUTS, measured=OUTPUTS,
        pulse_input="inner"))
    nl = {"LQR": run_summary(r, dt, np.radians(bc.RATE_MAX_DEG_S), f_anti)}
    res["without_bank"] = {"note": "the earlier combined law: outputs without the bank angle "
                                   "(bank neutral, not regulated), aileron pulse",
                           **rec, "nonlinear": nl, "time_s": time.perf_counter() - t0}
    write_json_atomic(path, res)
    print_record(rec, nl)


def run_summary(r: ff.FlightRun, dt: float, rate: float, f_anti: float | None) -> dict:
    """Peaks, final bank and heading, surface use and the root-frequency amplitude of one
    nonlinear run."""
    p = np.abs(r.output("roll_rate"))
    q = np.abs(r.output("pitch_rate"))
    bank = np.degrees(r.output("attitude_x"))
    n4 = len(p) // 4
    rec = {"peak_roll_rate": float(p.max()), "last_quarter_peak_roll_rate":
           float(p[-n4:].max()), "peak_pitch_rate": float(q.max()),
           "last_quarter_peak_pitch_rate": float(q[-n4:].max()),
           "peak_bending_strain": float(np.abs(r.output("root_bending_strain")).max()),
           "peak_bank_deg": float(np.abs(bank).max()), "final_bank_deg": float(bank[-1]),
           "last_quarter_peak_bank_deg": float(np.abs(bank[-n4:]).max()),
           "final_heading_deg": float(np.degrees(r.output("attitude_z")[-1])),
           "failure": r.failure, "duration_s": float(r.t[-1]),
           "controller_step": bc.stats(r.solve_s) if r.solve_s.size else None}
    for j, name in enumerate(r.inputs):
        u = r.flaps[:, j]
        du = np.abs(np.diff(u[PULSE[1]:]))
        rec[f"peak_{name}_after_pulse_deg"] = float(np.degrees(np.abs(u[PULSE[1] + 1:]).max()))
        rec[f"peak_{name}_rate_after_pulse_deg_s"] = float(np.degrees(du.max()) / dt)
        rec[f"{name}_on_rate_limit_fraction"] = float(np.mean(du >= rate * dt * (1 - 1e-6)))
    if f_anti is not None:
        w = root_amplitude(r.t, r.output("roll_rate"), f_anti)
        rec["roll_rate_at_root_frequency"] = {
            "window_centres_s": w[:, 0].tolist(), "amplitude": w[:, 1].tolist(),
            "growth_1_per_s": root_growth(w)}
    return rec


def plot(runs, s_open, z, dt, velocity: float, without_bank=None) -> None:
    """The study's figure; ``without_bank``: the earlier law's run, drawn in the bank panel."""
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
        ax[2, 2].plot(x[sel].real, x[sel].imag / (2 * np.pi), mk, mfc="none", label=lab)
    ax[2, 2].set(xlim=(-8, 5), ylim=(25, 45), xlabel="Re s (1/s)", ylabel="frequency (Hz)")
    ax[2, 2].axvline(0, color="k", lw=0.5)
    for i, r in enumerate(runs.values()):
        ax[1, 2].plot(r.t, np.degrees(r.output("attitude_x")), color=f"C{i}", label=r.label,
                      ls="--" if "elevator" in r.label else ("-" if r.label != "MPC" else ":"))
    if without_bank is not None:
        ax[1, 2].plot(without_bank.t, np.degrees(without_bank.output("attitude_x")), "k-.",
                      label="LQR without the bank angle (earlier law)")
    ax[1, 2].set(xlabel="t (s)", ylabel="bank angle (deg)")
    bc.finish(fig, ax, f"Swept flying wing, 4 x 8 panels, {velocity:g} m/s: elevator + aileron "
              "law (nonlinear plant after an aileron pulse)", "sfw_bff_aileron.png")


if __name__ == "__main__":
    main()
