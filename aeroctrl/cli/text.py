"""The text of every command: plain functions from a result dict to lines for a terminal.

The library returns results; only the command line turns them into text. Each function takes
the JSON-ready dict a command prints with ``--json``.
"""

from __future__ import annotations

from typing import Any


def info_text(r: dict[str, Any]) -> str:
    """``aeroctrl info``.

    Parameters
    ----------
    r
        The result of :func:`aeroctrl.workflows.reports.info_report`.
    """
    lines = [f"case {r['case']} ({r['source']})"]
    if r["panels"]:
        lines += [
            "  surfaces: " + ", ".join(f"{s['name']} ({s['spanwise_panels']} spanwise"
                                         + (f", controls {', '.join(s['control_surfaces'])}"
                                            if s["control_surfaces"] else "") + ")"
                                         for s in r["surfaces"]),
            f"  panels K = {r['panels']} ({r['chordwise_panels']} chordwise), wake rings "
            f"Kw = {r['wake_panels']} ({r['wake_rows']} rows, {r['wake']} wake)",
            f"  linear aerodynamics: {r['aero_states']} states (2K + Kw), {r['aero_inputs']} "
            f"inputs, {r['aero_outputs']} outputs",
            f"  sample time {r['sample_time']:.6g} s (reduced {r['reduced_time_step']:.6g}), "
            f"Nyquist reduced frequency {r['nyquist_reduced_frequency']:.4g}",
            f"  V = {r['velocity']:.6g} m/s, q = {r['dynamic_pressure']:.6g} Pa, "
            f"c_ref = {r['reference_chord']:.6g} m, S_ref = {r['reference_area']:.6g} m^2, "
            f"forces: {r['force_method']}",
        ]
    lines.append(f"  structural degrees of freedom {r['structural_dofs']}")
    return "\n".join(lines)


def modes_text(r: dict[str, Any]) -> str:
    """``aeroctrl modes``.

    Parameters
    ----------
    r
        The result of :func:`aeroctrl.workflows.reports.modes_report`.
    """
    lines = [f"natural frequencies of {r['case']} ({r['boundary']}, {r['structural_dofs']} DOFs):"]
    body = r.get("rigid_body")
    if r.get("rigid_body_modes") and body:
        lines.append(f"  rigid-body modes: {r['rigid_body_modes']} at zero frequency (mass "
                     f"{body['mass']:.4g} kg, centre of mass "
                     + ", ".join(f"{c:+.4g}" for c in body["centre_of_mass"])
                     + " m, principal inertias "
                     + ", ".join(f"{j:.4g}" for j in body["principal_inertias"]) + " kg m^2)")
        lines.append("  elastic modes:")
    lines += [f"  mode {i + 1:2d}: {f:10.4f} Hz" for i, f in enumerate(r["frequencies_hz"])]
    return "\n".join(lines)


def static_text(r: dict[str, Any]) -> str:
    """``aeroctrl static``.

    Parameters
    ----------
    r
        The result of :func:`aeroctrl.workflows.reports.static_report`.
    """
    lines = [f"static aeroelastic equilibrium of {r.get('case', '')}:"]
    for key in ("tip_position", "tip_displacement"):
        if key in r:
            lines.append(f"  {key.replace('_', ' ')} [m]: "
                         + ", ".join(f"{v:+.4f}" for v in r[key]))
    if "tip_twist_deg" in r:
        lines.append(f"  tip twist: {r['tip_twist_deg']:+.3f} deg")
    loads = r.get("root_loads", {})
    for key, unit in (("force", "N"), ("moment", "N m")):
        if key in loads:
            lines.append(f"  root {key} [{unit}, {loads.get('frame', '')}]: "
                         + ", ".join(f"{v:+.4g}" for v in loads[key]))
    shown = ("case", "tip_position", "tip_displacement", "tip_twist_deg", "root_loads")
    for key, value in r.items():
        if key in shown:
            continue
        if isinstance(value, list) and len(value) > 6:
            value = f"({len(value)} values; see --json)"
        lines.append(f"  {key.replace('_', ' ')}: {value}")
    return "\n".join(lines)


def gust_text(r: dict[str, Any]) -> str:
    """``aeroctrl gust``: the table of a gust run.

    Parameters
    ----------
    r
        The result of :func:`aeroctrl.workflows.gla.gust_run`.
    """
    model = (f"the full-order model ({r['full_order_states']} states, no reduction)"
             if r["rom_method"] == "full_order" else
             f"a {r['rom_order']}-state {r['rom_method']}d ROM of {r['full_order_states']} "
             "states")
    lines = [f"{r['case']}: {r['gust']['length']:g} m '1 - cos' gust of "
             f"{r['gust']['amplitude']:g} m/s, {r['plant']} plant, {r['steps']} steps; "
             f"controller {r['controller']} ({r['kind']}) on {model}",
             f"  {'run':<12} {'torsion 1/m':>12} {'bending 1/m':>12} {'tip m':>9} "
             f"{'flap deg':>9} {'rate deg/s':>11}"]
    for name in ("open_loop", "closed_loop", "lqr"):
        if name not in r:
            continue
        s = r[name]
        tip = s["peak_tip_displacement"]
        lines.append(f"  {name:<12} {s['peak_root_torsion_strain']:12.5f} "
                     f"{s['peak_root_bending_strain']:12.5f} "
                     f"{(tip if tip is not None else float('nan')):9.4f} "
                     f"{s['peak_flap_deg']:9.3f} {s['peak_flap_rate_deg_s']:11.1f}")
    t = r["controller_time_us"]
    lines.append(f"  controller time per step (us): min {t['min']:.1f}, median "
                 f"{t['median']:.1f}, p99 {t['p99']:.1f}, max {t['max']:.1f}")
    if r.get("coupling"):
        f = r.get("fsi_iterations") or {}
        lines.append(f"  plant: {r['coupling']}ly coupled, interface evaluations per step mean "
                     f"{f.get('mean', 1.0):.2f}, max {f.get('max', 1)}")
    return "\n".join(lines)


def build_text(r: dict[str, Any]) -> str:
    """``aeroctrl build``.

    Parameters
    ----------
    r
        The result of :func:`aeroctrl.workflows.models.build_report`.
    """
    how = "loaded from the cache" if r["loaded"] else "built"
    return "\n".join([
        f"{r['case']}: {r['route']} linear aeroelastic model, {r['states']} states, {how} in "
        f"{r['build_time_s']:.2f} s (sample time {r['sample_time']:.6g} s)",
        f"  inputs:  {', '.join(r['inputs'])}",
        f"  outputs: {', '.join(r['outputs'])}",
        f"  artifact: {r['artifact']}"])


def flutter_text(r: dict[str, Any]) -> str:
    """``aeroctrl flutter``.

    Parameters
    ----------
    r
        The result of :func:`aeroctrl.workflows.flutter.flutter_report`.
    """
    lines = [f"{r['case']}: flutter sweep {r['speeds'][0]:g}-{r['speeds'][-1]:g} m/s "
             f"({len(r['speeds'])} speeds, {r.get('inserted_speeds', 0)} inserted) at rho = "
             f"{r['density']:g} kg/m^3, {r['states']} states, {r['method']} eigen-solves "
             f"({r.get('solves', 0)}), {r['sweep_time_s']:.1f} s"
             + (", symmetric and antisymmetric halves" if r.get("symmetry") == "split" else "")]
    if r.get("rom_order") is not None:
        lines.append(f"  balanced ROM of the modal aerodynamics: {r['rom_states']} states "
                     f"(full order {r['full_aero_states']})")
    if r["flutter_speed"] is None:
        lines.append("  no flutter in this range" + (" (a mode is unstable at the first "
                                                      "speed)" if r["unstable_at_start"] else ""))
    else:
        lines.append(f"  flutter speed {r['flutter_speed']:.2f} m/s, frequency "
                     f"{r['flutter_frequency_hz']:.3f} Hz (mode {r['flutter_mode']})")
    d = r.get("divergence") or {}
    if r.get("divergence_speed") is not None:
        lines.append(f"  divergence speed {r['divergence_speed']:.2f} m/s, dynamic pressure "
                     f"{r['divergence_dynamic_pressure']:.1f} Pa")
    elif d.get("speed") is not None:
        lines.append(f"  no divergence in this range (divergence at {d['speed']:.1f} m/s, "
                     f"{d['dynamic_pressure']:.1f} Pa)")
    else:
        lines.append("  no divergence")
    for c in r.get("crossings", []):
        if c["kind"] != "flutter" or c["speed"] != r["flutter_speed"]:
            lines.append(f"  {c['kind']} of mode {c['mode']} at {c['speed']:.2f} m/s, "
                         f"{c['frequency_hz']:.3f} Hz")
    if r.get("undamped_modes"):
        lines.append("  undamped (neutral within a damping ratio of 1e-6 at every speed, never "
                     f"flutter): modes {', '.join(str(m) for m in r['undamped_modes'])}")
    lines.append("  speed (m/s)  least damping ratio  (mode)")
    for v, z, m in zip(r["speeds"], r["critical_damping"], r["critical_mode"], strict=True):
        lines.append(f"  {v:10.2f}  {z:+.5f}  ({m})")
    conv = r.get("convergence")
    if conv:
        fv = conv["flutter_speed"]
        ch = conv["flutter_speed_change"]
        lines.append(f"  convergence: on {conv['chordwise_panels']} x {conv['spanwise_panels']} "
                     "panels flutter " + ("none" if fv is None else f"{fv:.2f} m/s")
                     + ("" if ch is None else f" ({100 * ch:+.2f} %)")
                     + ("" if conv.get("richardson_flutter_speed") is None else
                        f", first-order extrapolation {conv['richardson_flutter_speed']:.2f} m/s"))
    sc = r.get("divergence_static_check")
    if sc:
        pq = sc["projected_dynamic_pressure"]
        proj = "failed" if pq is None else f"{pq:.1f} Pa ({100 * sc['projection_error']:+.1f} %)"
        above = ("no convergence" if not sc["converged_above"] else
                 "a small-deflection equilibrium (!)" if sc["small_deflection_above"] else
                 "no small-deflection equilibrium (a large-deflection one)")
        lines.append(f"  static solver: divergence-index projection {proj}; {above} at "
                     f"{sc['above']['q']:.1f} Pa")
    for n in r.get("notes", []):
        lines.append(f"  note: {n}")
    if "figure" in r:
        lines.append(f"  figure: {r['figure']}")
    return "\n".join(lines)


def reduce_text(r: dict[str, Any]) -> str:
    """``aeroctrl reduce``.

    Parameters
    ----------
    r
        The result of :func:`aeroctrl.workflows.reduction.reduce_report`.
    """
    hsv = r["hankel_singular_values"]
    lines = [f"{r['case']}: {r['model']}, {r['states']} states -> order {r['order']} "
             f"({r['method']}, {r['algorithm']}, {r['reduce_time_s']:.2f} s)"]
    lines += [f"  note: {n}" for n in r["notes"]]
    lines.append(f"  Hankel singular values (sigma_j/sigma_1, first {min(len(hsv), 20)}):")
    if hsv:
        lines += [f"    {j + 1:3d}: {s:.6e}  {s / hsv[0]:.3e}" for j, s in enumerate(hsv[:20])]
    lines.append(f"  artifact: {r['artifact']}")
    if "figure" in r:
        lines.append(f"  figure: {r['figure']}")
    return "\n".join(lines)


def gla_demo_text(r: dict[str, Any]) -> str:
    """``aeroctrl demo``: the gust-load alleviation table.

    Parameters
    ----------
    r
        The result of :func:`aeroctrl.workflows.demos.run_gla_demo`.
    """
    g = r["grid"]
    lines = [f"aeroctrl demo: gust-load alleviation of the Goland wing (thesis 6.3), M = {g['M']}, "
             f"N = {g['N']}, dt = {1e3 * g['dt']:.3f} ms, {g['steps']} steps; nonlinear plant, "
             f"controllers on a {r['rom_order']}-state balanced ROM of {r['full_order_states']} "
             "states, |flap| <= 10 deg", "",
             f"  {'run':<10} {'torsion 1/m':>12} {'change':>8} {'bending 1/m':>12} {'change':>8} "
             f"{'tip m':>7} {'flap deg':>9} {'deg/s':>7} {'on limit':>9} {'us/step':>8}"]
    for name, s in r["runs"].items():
        ch = s.get("change_vs_open_loop", {})
        ct = s.get("controller_time_us", {})
        lim = s.get("counters", {}).get("saturated", 0)
        lines.append(
            f"  {name:<10} {s['peak_root_torsion_strain']:12.5f} "
            f"{_pct(ch.get('peak_root_torsion_strain')):>8} {s['peak_root_bending_strain']:12.5f} "
            f"{_pct(ch.get('peak_root_bending_strain')):>8} {s['peak_tip_displacement']:7.4f} "
            f"{s['peak_flap_deg']:9.2f} {s['peak_flap_rate_deg_s']:7.0f} {lim:9d} "
            f"{ct.get('median', 0.0):8.1f}")
    lines += ["", "  thesis: " + r["thesis"],
              "  'on limit': commands at +-10 deg (the LQR is clipped there; the MPC plans "
              "within it)",
              f"  figure: {r['figures'][0]}", f"  results: {r['results']} "
              f"({r['elapsed_s']:.1f} s)"]
    return "\n".join(lines)


def _pct(x: float | None) -> str:
    return "" if x is None else f"{100 * x:+.1f} %"


def aerofoil_demo_text(r: dict[str, Any]) -> str:
    """``aeroctrl demo --aerofoil``.

    Parameters
    ----------
    r
        The result of :func:`aeroctrl.workflows.demos.run_aerofoil_demo`.
    """
    m = r["chordwise_panels"]
    lines = [f"aeroctrl demo: nonlinear UVLM against analytical aerodynamics (M = {m}, "
             f"dt V/c = 1/{m})", "",
             "Unsteady induced drag of a flat-plate aerofoil, RMS error against Garrick "
             "(thesis eq 5.5):"]
    for g in r["garrick"]:
        lines.append(f"  {g['motion']:6s} k = {g['reduced_frequency']:<4g} "
                     f"({g['amplitude_unit']} = {g['amplitude']:<4g}) {g['method']:12s} "
                     f"error {100 * g['rms_error']:6.2f} %   mean Cd {g['mean_cd']:+.3e} "
                     f"(Garrick {g['mean_cd_garrick']:+.3e})")
    lines += ["", "Lift of an aerofoil pitching about its quarter chord against Theodorsen:"]
    for t in r["theodorsen"].values():
        lines.append(f"  k = {t['reduced_frequency']:<4g} |CL/alpha| = "
                     f"{t['cl_alpha_amplitude']:.4f} (Theodorsen {t['theodorsen_amplitude']:.4f}, "
                     f"{100 * t['amplitude_error']:+.2f} %), phase {t['phase_deg']:+.2f} deg "
                     f"(Theodorsen {t['theodorsen_phase_deg']:+.2f} deg)")
    lines += ["", "Impulsive start against Wagner's function: largest difference after two "
              f"chords {100 * r['wagner_max_error']:.2f} % of the steady lift"]
    w = r["elliptic_wing"]
    lines += ["", f"Steady elliptic wing, AR {w['aspect_ratio']:g}: CL_alpha = "
              f"{w['lift_slope']:.4f} /rad (Helmbold {w['helmbold']:.4f}), span efficiency "
              f"{w['span_efficiency']:.3f} (lifting line 1)"]
    lines += ["", f"figures: {', '.join(r['figures'])}",
              f"results: {r['results']} ({r['elapsed_s']:.1f} s)"]
    return "\n".join(lines)


def sweep_table(rows: list[dict[str, Any]]) -> str:
    """A gust-length sweep as a table.

    Parameters
    ----------
    rows
        The rows of :func:`aeroctrl.workflows.sweeps.gust_length_sweep`, one per gust length.
    """
    head = (f"{'L m':>6} {'OL torsion':>11} {'OL bending':>11} {'CL torsion':>11} "
            f"{'CL bending':>11} {'flap deg':>9} {'deg/s':>7}")
    lines = [head]
    for r in rows:
        lines.append(f"{r['gust_length']:6g} {r['open_loop_peak_root_torsion_strain']:11.5f} "
                     f"{r['open_loop_peak_root_bending_strain']:11.5f} "
                     f"{r['closed_loop_peak_root_torsion_strain']:11.5f} "
                     f"{r['closed_loop_peak_root_bending_strain']:11.5f} "
                     f"{r['peak_flap_deg']:9.3f} {r['peak_flap_rate_deg_s']:7.1f}")
    return "\n".join(lines)


def flutter_sweep_table(res: dict[str, Any]) -> str:
    """A flutter-speed sweep as a table.

    Parameters
    ----------
    res
        The result of :func:`aeroctrl.workflows.sweeps.flutter_speed_sweep` (its ``rows`` and
        flutter point).
    """
    lines = [f"{'V m/s':>7} {'crit zeta':>10} {'mode':>4}"]
    for r in res["rows"]:
        lines.append(f"{r['speed']:7.2f} {r['critical_damping']:10.5f} {r['critical_mode']:4d}")
    lines.append("flutter: none in this range" if res["flutter_speed"] is None else
                 f"flutter {res['flutter_speed']:.2f} m/s, {res['flutter_frequency_hz']:.3f} Hz "
                 f"(mode {res['flutter_mode']})")
    return "\n".join(lines)
