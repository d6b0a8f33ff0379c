"""The trimmed swept flying wing's antisymmetric small signal: does the nonlinear plant's
response to an aileron doublet tend to the linear model's as the input tends to zero?

Case and plant as :mod:`studies.sfw_small_signal` (``models/swept_flying_wing.toml``, 4 x 8
panels per side, 6-chord wake, 30 m/s, gravity, trimmed with thrust; the plant started at the
trim, the linear model route (b) about the same trim with its wake-vertex states and the
flap's two first-order terms, no Newmark damping, no gust states).  The plant is tightened as
there: beam Newton ``tolerance`` 1e-10, FSI ``fsi_tolerance`` 1e-8 (both relative to the step's
deviation from the reference), every wake row re-evaluated in double precision on every
sub-iteration, and the unforced plant's trim drift subtracted (``y(a) - y(0)``).

Input: the case file's ``inner`` pair, ganged antisymmetrically (the aileron: starboard
trailing edge down, port up; the linear model's first input), a doublet of ``a`` rad, 10
samples up and 10 down, ``a`` = 1e-3, 1e-4, 1e-5, 1e-6; 100 samples (0.96 s).

Channels (:data:`CHANNELS`): roll rate, yaw rate, bank angle (``attitude_x``), lateral body
velocity ``v_A,y`` (the sideslip ``v / V``), the antisymmetric root bending strain and tip
displacement (starboard minus port: ``kappa_2`` at each member's root in its own material
frame, each member's tip-node elastic displacement along the reference attitude's ``z``, the
definitions of the plant's starboard outputs), and the symmetric channels that a mirror-
symmetric aircraft's antisymmetric input must leave at round-off: pitch rate, load factor and
the symmetric root bending and tip (starboard plus port).  For each antisymmetric channel the
largest plant-minus-linear difference as a fraction of the linear peak, against ``a``
(proportional to ``a``: first-order agreement; a floor: a first-order inconsistency); for the
symmetric ones the plant's and the linear model's peaks as fractions of the roll rate's and of
the antisymmetric root bending's linear peaks; the trim's distance from its mirror image.

The doublets run twice (:data:`CUTOFFS`): with the case's Biot-Savart cut-off
(``aero.vortex_cutoff`` = 1e-6 of the chord: a target that close to a segment's line gets zero
velocity) and with 1e-10, below the offsets that the smallest doublet's flap rotation gives
the lattice columns' collinear chordwise segments (the floor the case's cut-off leaves at 1e-5
and 1e-6 rad; tests/coupling/linear/test_antisymmetric_small_signal.py).

The symmetric channels' response is the same in both models and falls with the beam's full
stiffness quadrature (:func:`quadrature_check`, linear model only).  Then
:func:`growth_at_45`: the 45 m/s antisymmetric root of ``sfw_bff_aileron.py`` measured
on the plant and on the linear model in the same way.

Writes ``studies/results/sfw_small_signal_anti.json``.  Run: ``python
studies/sfw_small_signal_anti.py [--cutoffs 1e-10] [--no-growth]`` (about six minutes on the
loaded 2-core machine; the 45 m/s model from the cache of ``sfw_bff_aileron.py``, else a
minute more).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
from sfw_small_signal import TIGHT, relative_difference, scaling_order
from sfw_trim_flight import CASE, DOUBLET, OVERRIDES, STEPS

from aeroctrl import load_case
from aeroctrl.beam.rotations import quat2rot
from aeroctrl.beam.strains import BENDING, element_node_strains, root_strain_matrix
from aeroctrl.coupling import LinearSettings, NonlinearPlant, PlantSettings, build_linear
from aeroctrl.coupling.linear.coupled import physical_state_slices
from aeroctrl.io import write_json_atomic

OUT = Path(__file__).resolve().parent / "results"
AMPLITUDES = (1e-3, 1e-4, 1e-5, 1e-6)
WINDOW_S = 0.4  # s: the window of sfw_bff_aileron.py's root amplitude
LONG_WINDOW_S = 0.8
"""Window (s) of the fit with the other antisymmetric roots: 0.8 s resolves the 35.26 and
38.14 Hz roots (2.9 Hz apart) that a 0.4 s window (2.5 Hz resolution) mixes."""
CUTOFFS = (None, 1e-10)
"""``aero.vortex_cutoff`` (fraction of the reference chord): the case's (1e-6) and one far
below the smallest doublet's flap-induced offsets of the lattice's collinear segments."""
AILERON = 0  # the "inner" (antisymmetric) surfaces: inputs (inner, outer)
FLIGHT = ("roll_rate", "yaw_rate", "attitude_x", "body_velocity_y", "pitch_rate",
          "load_factor")
"""Plant flight outputs read directly; the linear model's have the same names but
``load_factor_z`` for ``load_factor``."""
ANTI = ("roll_rate", "yaw_rate", "attitude_x", "body_velocity_y", "root_bending_anti",
        "tip_z_anti")
SYM = ("pitch_rate", "load_factor", "root_bending_sym", "tip_z_sym")
CHANNELS = ANTI + SYM
MIRROR = np.array([1.0, -1.0, 1.0])  # y -> -y


def _members_beam(model) -> dict:
    """Each member's first element and the root node's index in it; each member's tip."""
    out = []
    for k in range(len(model.member_nodes)):
        e = int(np.nonzero(model.element_member == k)[0][0])
        out.append((e, list(model.connectivity[e]).index(model.root_node(k)),
                    model.tip_node(k)))
    return out


def beam_channels(model, beam, ref, q_ref: np.ndarray) -> np.ndarray:
    """``[bending_s - bending_p, tip_s - tip_p, bending_s + bending_p, tip_s + tip_p]`` (1/m,
    m) of a plant beam state: root ``kappa_2`` (material frame of each member) and tip-node
    elastic displacement along the reference attitude's ``z``, deviations from ``ref``."""
    c_ref = quat2rot(np.ascontiguousarray(q_ref))[2]
    vals = []
    for st in (beam, ref):
        eps = element_node_strains(model, st)
        b, t = [], []
        for e, k, tip in _members_beam(model):
            b.append(eps[e, k, BENDING])
            t.append(c_ref @ np.asarray(st.positions[tip]))
        vals.append(np.array([b[0] - b[1], t[0] - t[1], b[0] + b[1], t[0] + t[1]]))
    return vals[0] - vals[1]


def linear_beam_rows(lin, model_lti) -> np.ndarray:
    """``(4, n_states)`` rows of :func:`beam_channels` on the linear model's state."""
    model, ref = lin.system.model, lin.state
    sl = physical_state_slices(lin.lm, model, lin.gust)["eta"]
    nd = model.n_dof
    c_ref = quat2rot(np.ascontiguousarray(ref.quaternion))[2]
    bend, tip = [], []
    for k in range(len(model.member_nodes)):
        bend.append(root_strain_matrix(model, ref, member=k)[0, :nd])
        row = np.zeros(nd)
        d = model.node_dof[model.tip_node(k)]
        row[d:d + 3] = c_ref
        tip.append(row)
    rows = np.zeros((4, model_lti.n_states))
    rows[:, sl] = np.vstack([bend[0] - bend[1], tip[0] - tip[1], bend[0] + bend[1],
                             tip[0] + tip[1]])
    return rows


def trim_mirror_asymmetry(lin) -> dict:
    """How far the trim is from its own mirror image: the beam nodes' positions (m, member 1
    mirrored onto member 0), the lattice vertices (m) and the bound circulation (relative to
    its largest) of the trimmed reference."""
    m, st = lin.system.model, lin.trim.beam
    s0, s1 = m.member_nodes
    pos = np.asarray(st.positions)
    sf = lin.system.lattice.surfaces[0]
    ref = lin.trim.reference_aero(lin.system)
    grid = np.asarray(ref.zeta)[:sf.vertices].reshape(sf.m + 1, sf.n + 1, 3)
    gam = np.asarray(ref.gamma)[:sf.m * sf.n].reshape(sf.m, sf.n)
    return {"beam_positions_m": float(np.abs(pos[s1] * MIRROR - pos[s0]).max()),
            "elastic_tip_deflection_m": float(np.abs(pos[s0[-1]] - np.asarray(
                m.positions)[s0[-1]]).max()),
            "lattice_m": float(np.abs(grid[:, ::-1] * MIRROR - grid).max()),
            "circulation_relative": float(np.abs(gam[:, ::-1] - gam).max()
                                          / np.abs(gam).max())}


def run_plant(plant: NonlinearPlant, u: np.ndarray, q_ref: np.ndarray) -> tuple:
    """Step the plant under ``u`` ``(steps, 2)``; its outputs and :func:`beam_channels`
    ``(steps + 1, 6 + 4)``, and the FSI iterations per step."""
    model, ref = plant.system.model, plant.state.beam
    rows = [np.concatenate([plant.output(), beam_channels(model, ref, ref, q_ref)])]
    its = []
    for n in range(u.shape[0]):
        y = plant.step(u[n])
        rows.append(np.concatenate([y, beam_channels(model, plant.state.beam, ref, q_ref)]))
        its.append(plant.state.fsi.iterations)
    return np.array(rows), np.array(its)


def _order(y: np.ndarray) -> np.ndarray:
    """Columns of [flight outputs, beam channels] in :data:`CHANNELS` order."""
    names = FLIGHT + ("root_bending_anti", "tip_z_anti", "root_bending_sym", "tip_z_sym")
    return y[:, [names.index(c) for c in CHANNELS]]


def doublets(amplitudes=AMPLITUDES, steps: int = STEPS, cutoff: float | None = None) -> dict:
    """The aileron doublets at ``amplitudes`` against the linear model, with the case's
    ``aero.vortex_cutoff`` (fraction of the reference chord) or ``cutoff``."""
    overrides = OVERRIDES if cutoff is None else {**OVERRIDES, "aero.vortex_cutoff": cutoff}
    case = load_case(CASE, overrides)
    t0 = time.perf_counter()
    lin = build_linear(case, LinearSettings(n_modes=4, gust=False))
    sysd = lin.physical(newmark_damping=0.0, sparse=False)
    t_lin = time.perf_counter() - t0
    names = list(sysd.output_names)
    cols = [names.index("load_factor_z" if o == "load_factor" else o) for o in FLIGHT]
    rows = linear_beam_rows(lin, sysd)
    trim, system = lin.trim, lin.system
    q_ref = np.asarray(trim.beam.quaternion, float)
    settings = PlantSettings(outputs=FLIGHT, **TIGHT)
    hold, _ = run_plant(NonlinearPlant(system, settings, reference=trim),
                        np.zeros((steps, 2)), q_ref)
    hold = _order(hold)
    print("unforced drift:", np.abs(hold).max(axis=0), flush=True)
    n_anti = len(ANTI)
    runs = []
    for a in amplitudes:
        u = np.zeros((steps, 2))
        u[:DOUBLET, AILERON], u[DOUBLET:2 * DOUBLET, AILERON] = a, -a
        w = np.zeros((steps + 1, sysd.n_inputs))
        w[1:, :2] = u  # the command at sample n is the linear model's input w[n+1]
        y_l, x_l = sysd.simulate(w)
        y_lin = _order(np.hstack([y_l[:, cols], x_l @ rows.T]))
        t1 = time.perf_counter()
        y, its = run_plant(NonlinearPlant(system, settings, reference=trim), u, q_ref)
        t_run = time.perf_counter() - t1
        y = _order(y) - hold
        diff = relative_difference(y[:, :n_anti], y_lin[:, :n_anti])
        ref_peak = np.abs(y_lin[:, [0, ANTI.index("root_bending_anti")]]).max(axis=0)
        scale = np.array([ref_peak[0], ref_peak[0], ref_peak[1], ref_peak[1]])
        row = {"amplitude_rad": a,
               "difference_of_linear_peak": dict(zip(ANTI, diff.tolist(), strict=True)),
               "difference_absolute": dict(zip(ANTI, np.abs(y - y_lin)[:, :n_anti].max(axis=0)
                                              .tolist(), strict=True)),
               "linear_peak_per_rad": dict(zip(ANTI, (np.abs(y_lin[:, :n_anti]).max(axis=0)
                                                      / a).tolist(), strict=True)),
               "symmetric_peak_of_antisymmetric_peak": {
                   "plant": dict(zip(SYM, (np.abs(y[:, n_anti:]).max(axis=0) / scale)
                                     .tolist(), strict=True)),
                   "linear": dict(zip(SYM, (np.abs(y_lin[:, n_anti:]).max(axis=0) / scale)
                                      .tolist(), strict=True)),
                   "of": "roll rate (pitch rate, load factor), antisymmetric root bending "
                         "(symmetric bending and tip)"},
               "fsi_iterations_mean": float(its.mean()), "run_s": t_run}
        runs.append(row)
        print(f"{a:g}", " ".join(f"{100 * x:.5f}" for x in diff), "% |",
              " ".join(f"{x:.1e}" for x in row["symmetric_peak_of_antisymmetric_peak"]
                       ["plant"].values()), f"{its.mean():.1f} it {t_run:.0f} s", flush=True)
    amps = np.array([r["amplitude_rad"] for r in runs])
    diffs = np.array([list(r["difference_of_linear_peak"].values()) for r in runs])
    return {"overrides": overrides, "vortex_cutoff_m": case.aero.vortex_cutoff
            * case.aero.reference_chord, "trim_mirror_asymmetry": trim_mirror_asymmetry(lin),
            "unforced_drift": dict(zip(CHANNELS, np.abs(hold).max(axis=0).tolist(),
                                       strict=True)),
            "scaling_order_two_smallest": (dict(zip(ANTI, scaling_order(amps, diffs).tolist(),
                                                    strict=True)) if len(runs) > 1 else None),
            "runs": runs, "linear_build_s": t_lin}


def growth_at_45(steps: int = 600, velocity: float = 45.0) -> dict:
    """The 4 x 8 antisymmetric 35 Hz root of ``sfw_bff_aileron.py`` at ``velocity``: its
    eigenvalue, and its growth measured as that study does (roll rate after the 0.5 deg,
    5-sample aileron pulse; its amplitude in 0.4 s windows, the log slope after
    0.5 s, :func:`aeroctrl.workflows.free_flight.window_amplitudes`) on the linear model's
    response and on the nonlinear plant's (the study's open loop,
    default plant settings), fitting the root's frequency alone (the study's measure) and
    together with the other lightly damped antisymmetric roots of 25-50 Hz (``Re s > -5``
    1/s; the 38.14 Hz root, -1.88 1/s, has 5.6 times the unstable root's aileron residue) in
    :data:`LONG_WINDOW_S` windows; the slope of the log of the plant's over the linear
    model's amplitude (the difference of the two growth rates, the fit's bias common to
    both); and the largest plant-minus-linear roll-rate difference over the run."""
    import sfw_bff_aileron as ba
    import sfw_bff_control as bc

    from aeroctrl.workflows import free_flight as ff

    case = bc.case_at(velocity)
    dm = ff.channel_model(ff.full_model(case), ("outer", "inner"), ("roll_rate",))
    dt = dm.time_step_seconds
    s, res, _ = ba.residues(dm)
    band = (s.imag > 2 * np.pi * 25) & (s.imag < 2 * np.pi * 50) & (s.real > -5.0)
    anti = np.nonzero(band & (res[:, 1] > 1e3 * res[:, 0]))[0]
    anti = anti[np.argsort(-s[anti].real)]
    roots = [{"real_1_per_s": float(s[i].real), "frequency_hz": float(s[i].imag / (2 * np.pi)),
              "residue_aileron": float(res[i, 1])} for i in anti]
    freqs = [r["frequency_hz"] for r in roots]
    u = np.zeros((steps + 1, 2))
    u[:bc.PULSE[1], 1] = bc.PULSE[0]  # command form: the command of sample n acts at n
    t = np.arange(steps + 1) * dt
    y_lin = dm.simulate(u)[0][:, 0]
    run = ff.fly(case, steps, None, bc.PULSE, "open loop", inputs=("outer", "inner"),
                 pulse_input="inner")
    y_pl = run.output("roll_rate")
    out = {"roots_25_50_hz": roots, "pulse_deg": float(np.degrees(bc.PULSE[0])),
           "pulse_samples": bc.PULSE[1], "steps": steps}
    for fit, fz, win in (("root_frequency_alone", freqs[:1], WINDOW_S),
                         ("with_other_roots", freqs, LONG_WINDOW_S)):
        w = {name: ff.window_amplitudes(t, y, fz, win) for name, y in (("linear", y_lin),
                                                                        ("plant", y_pl))}
        for name, wn in w.items():
            out[f"{name}_{fit}"] = {"growth_1_per_s": ff.window_growth(wn), "window_s": win,
                                    "window_centres_s": wn[:, 0].tolist(),
                                    "amplitude": wn[:, 1].tolist()}
        # the same measure on both: the log slope of the plant's over the linear model's
        # amplitude is the difference of the growth rates, the leakage common to both
        ratio = np.column_stack([w["plant"][:, 0], w["plant"][:, 1] / w["linear"][:, 1]])
        out[f"plant_minus_linear_{fit}_1_per_s"] = ff.window_growth(ratio)
    out["roll_rate_difference_of_linear_peak"] = float(np.abs(y_pl - y_lin).max()
                                                       / np.abs(y_lin).max())
    return out


def quadrature_check(steps: int = STEPS) -> dict:
    """The linear model's symmetric response to the aileron doublet (pitch rate and load factor
    peaks over the roll rate's) and the trim's mirror asymmetry with the beam's stiffness
    integrated by the case's reduced quadrature and by the full one
    (``beam.stiffness_quadrature``): the static solutions of the reduced one are mirror images
    to ~1e-6 of the deflection only (a symmetric tip load on this beam: 8.3e-8 m, full 7e-11)."""
    out = {}
    for quad in ("reduced", "full"):
        case = load_case(CASE, {**OVERRIDES, "beam.stiffness_quadrature": quad})
        lin = build_linear(case, LinearSettings(n_modes=4, gust=False))
        sysd = lin.physical(newmark_damping=0.0, sparse=False)
        names = list(sysd.output_names)
        w = np.zeros((steps + 1, sysd.n_inputs))
        w[1:1 + DOUBLET, AILERON], w[1 + DOUBLET:1 + 2 * DOUBLET, AILERON] = 1.0, -1.0
        y = np.abs(sysd.simulate(w)[0])
        roll = y[:, names.index("roll_rate")].max()
        out[quad] = {"pitch_rate_of_roll_rate": float(y[:, names.index("pitch_rate")].max()
                                                      / roll),
                     "load_factor_of_roll_rate": float(y[:, names.index("load_factor_z")].max()
                                                       / roll),
                     "trim_mirror_asymmetry": trim_mirror_asymmetry(lin)}
    return out


def main(amplitudes=AMPLITUDES, steps: int = STEPS, out: Path | None = OUT,
         cutoffs=CUTOFFS, growth: bool = True) -> dict:
    """The doublets at each of ``cutoffs`` (None: the case's) and the 45 m/s growth rates;
    write the JSON (unless ``out`` is None)."""
    res = {"case": "models/swept_flying_wing.toml",
           "plant_settings": TIGHT, "steps": steps, "doublet_samples": DOUBLET,
           "input": "inner (antisymmetric ganging), rad", "channels": list(CHANNELS),
           "channel_definitions": {
               "root_bending_anti": "kappa_2 starboard root minus port root (1/m; each in its "
                                    "member's material frame)",
               "tip_z_anti": "starboard minus port tip-node elastic displacement along the "
                             "reference attitude's z (m)",
               "root_bending_sym": "starboard plus port", "tip_z_sym": "starboard plus port",
               "body_velocity_y": "v_A,y (m/s); sideslip v/V"}}
    for c in cutoffs:
        res["case_cutoff" if c is None else f"vortex_cutoff_{c:g}"] = doublets(
            amplitudes, steps, c)
    res["linear_symmetric_response_by_quadrature"] = quadrature_check(steps)
    if growth:
        res["antisymmetric_root_growth_45ms"] = g = growth_at_45()
        print("45 m/s:", {k: v["growth_1_per_s"] for k, v in g.items()
                          if isinstance(v, dict)}, flush=True)
    if out is not None:  # the results directory exists in the repository
        write_json_atomic(out / "sfw_small_signal_anti.json", res)
    return res


if __name__ == "__main__":
    cli = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    cli.add_argument("--cutoffs", type=float, nargs="*", default=[1e-10],
                     help="vortex cut-offs besides the case's (fraction of the chord)")
    cli.add_argument("--amplitudes", type=float, nargs="+", default=AMPLITUDES)
    cli.add_argument("--no-growth", action="store_true", help="skip the 45 m/s growth rates")
    cli.add_argument("--steps", type=int, default=STEPS)
    cli.add_argument("--no-write", action="store_true")
    a = cli.parse_args()
    main(tuple(a.amplitudes), a.steps, None if a.no_write else OUT, (None, *a.cutoffs),
         not a.no_growth)
