"""Unconstrained natural modes and rigid-body properties of the swept flying wing (thesis 5.4.2).

``models/swept_flying_wing.toml`` (geometry reconstructed by ``studies/sfw_geometry.py`` from
the published mass and inertias) with the lumped masses at 10 % (baseline), 20 % and 30 % of the
span: the six rigid-body modes separated (:func:`aeroctrl.beam.rigid.free_modes`), the first
elastic modes classified (symmetric/antisymmetric; flapwise bending, in-plane, torsion) and
compared with table 5.10, with the convergence in beam elements (10 and 20 three-noded
elements per side; a node at every 5 % and 2.5 % of the span), and the sensitivity of the
frequencies to the (fitted) sweep.  The case's lumped masses carry SHARPy's 5 kg m^2 rotary
inertias (``studies/sfw_geometry.py``).

Mode identification (:func:`match`): the thesis's eight modes are paired with ours by symmetry
and kind, in frequency order within each group: its symmetric out-of-plane modes (1sfb, 2sfb,
1sT) with our symmetric flapwise/torsion modes, its antisymmetric ones (1asfb, 2asfb/1asT,
3asfb/2asT, 3asT/3asfb) with our antisymmetric flapwise/torsion modes, 1sllb with our first
symmetric in-plane mode.  Our labels name the dominant motion only; the thesis's coupled
descriptions ("2asfb/1asT") are matched by their position in the group, not their name.

Writes ``studies/results/sfw_modes.json`` and ``studies/results/sfw_modes.png`` (frequencies
per configuration against table 5.10).  Run: ``python studies/sfw_modes.py`` (a few minutes).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from aeroctrl import load_case
from aeroctrl.beam.rigid import free_modes, mass_properties
from aeroctrl.beam.rotations import crv2tan
from aeroctrl.io import write_json_atomic
from aeroctrl.plotting import save_figure
from aeroctrl.workflows.reports import beam_model

OUT = Path(__file__).resolve().parent / "results"
CASE = Path(__file__).resolve().parents[1] / "models" / "swept_flying_wing.toml"
#: table 5.10 (Hz): mode descriptions and frequencies at 10 / 20 / 30 % span
THESIS_MODES = ["1sfb", "1asfb", "2sfb", "2asfb/1asT", "1sllb", "3asfb/2asT", "1sT",
                "3asT/3asfb"]
THESIS_HZ = {0.1: [5.15, 8.31, 15.8, 20.3, 22.2, 23.7, 34.2, 35.4],
             0.2: [5.00, 7.05, 16.8, 17.3, 21.7, 22.9, 35.7, 37.7],
             0.3: [5.02, 6.77, 13.9, 16.9, 23.4, 24.9, 30.3, 41.1]}
THESIS_RIGID = {0.1: (153.1, 255.4, 28.18, 271.0), 0.2: (153.1, 293.8, 24.35, 305.6),
                0.3: (153.1, 357.8, 22.42, 367.6)}
ELEMENTS = (10, 20)
N_MODES = 12
#: the case file's fitted sweep (deg, studies/sfw_geometry.py)
FITTED_SWEEP = 20.327068


def configuration(span_fraction: float, elements: int = 10, **extra: float) -> dict:
    """Case overrides: lumped masses at ``span_fraction``, ``elements`` per side."""
    o = {"beam.elements": elements, "aero.spanwise_panels": 2 * elements}
    for k in range(2):
        o[f"beam.lumped_masses.{k}.span_fraction"] = span_fraction
    o.update(extra)
    return o


def classify(model, shapes: np.ndarray) -> list[str]:
    """Label each mode: ``s``/``a`` (symmetric/antisymmetric about x-z) and its dominant motion.

    Motion: ``fb`` (flapwise bending: z translation), ``ll`` (in-plane, lead-lag), ``T``
    (torsion: rotation about the local beam axis times the local half chord ~0.45 m
    dominating); symmetry from the z (or y) translations of mirror nodes.
    """
    star, port = model.member_nodes[0], model.member_nodes[1]
    labels = []
    for k in range(shapes.shape[1]):
        a = model.nodal_array(shapes[:, k])
        rot = np.zeros(model.n_nodes)
        for n in range(model.n_nodes):
            psi = np.ascontiguousarray(model.crv[n])
            theta_b = crv2tan(psi) @ a[n, 3:]  # rotation in the node frame
            lam = model.node_offset[n]
            rot[n] = (lam @ theta_b)[0]  # about the material x_B (beam axis): xi_B = lam xi_N
        z, xy = np.linalg.norm(a[:, 2]), np.linalg.norm(a[:, :2])
        tor = 0.45 * np.linalg.norm(rot)
        if xy > max(z, tor):
            kind = "ll"
            sym = np.linalg.norm(a[star, 1] + a[port, 1]) < np.linalg.norm(a[star, 1] - a[port, 1])
        else:
            kind = "T" if tor > z else "fb"
            sym = np.linalg.norm(a[star, 2] - a[port, 2]) < np.linalg.norm(a[star, 2] + a[port, 2])
        labels.append(("s" if sym else "a") + kind)
    return labels


#: thesis modes by group: (symmetric?, in-plane?) -> thesis indices in frequency order
GROUPS = {(True, False): [0, 2, 6], (False, False): [1, 3, 5, 7], (True, True): [4]}


def match(labels: list[str], freqs: list[float], thesis_hz: list[float]) -> list[dict]:
    """Pair each thesis mode with one of ours (module docstring): index, label, frequency (Hz)
    and relative difference, in the thesis's order; ``None`` where we have too few modes."""
    out: list[dict] = [{}] * len(THESIS_MODES)
    for (sym, inplane), idx in GROUPS.items():
        ours = [k for k, lab in enumerate(labels)
                if (lab[0] == "s") == sym and (lab[1:] == "ll") == inplane]
        for j, t in enumerate(idx):
            k = ours[j] if j < len(ours) else None
            out[t] = {"thesis": THESIS_MODES[t], "thesis_hz": thesis_hz[t],
                      "mode": k, "label": None if k is None else labels[k],
                      "hz": None if k is None else freqs[k],
                      "relative": None if k is None else freqs[k] / thesis_hz[t] - 1.0}
    return out


def solve(span_fraction: float, elements: int, **extra: float) -> dict:
    """Modes and rigid-body properties of one configuration."""
    case = load_case(CASE, configuration(span_fraction, elements, **extra))
    model = beam_model(case)
    _, freqs, shapes = free_modes(model, N_MODES)
    body = mass_properties(model)
    j = body.inertia_cg
    return {"frequencies_hz": [float(f) for f in freqs], "labels": classify(model, shapes),
            "mass": float(body.mass), "cog_pct": float(100 * body.centre_of_mass[0] / 1.15),
            "Iroll": float(j[0, 0]), "Ipitch": float(j[1, 1]), "Iyaw": float(j[2, 2])}


def figure(results: dict) -> None:
    """Frequencies of each configuration against table 5.10."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(13, 4.2), sharey=True)
    for ax, (key, r) in zip(axes, results["configurations"].items(), strict=True):
        fine = r["elements"][str(ELEMENTS[-1])]
        th = THESIS_HZ[r["span_fraction"]]
        ax.plot(range(1, 9), th, "ks", mfc="none", label="thesis table 5.10")
        for i, m in enumerate(fine["matched"]):
            if m["mode"] is not None:
                ax.plot([i + 1, m["mode"] + 1], [m["thesis_hz"], m["hz"]], "-", color="0.7",
                        lw=0.8, label="identification" if i == 0 else None)
        ax.plot(range(1, len(fine["frequencies_hz"]) + 1), fine["frequencies_hz"], "o",
                label=f"aeroctrl ({ELEMENTS[-1]} elements per side)")
        for i, (f, lab) in enumerate(zip(fine["frequencies_hz"], fine["labels"], strict=True)):
            ax.annotate(lab, (i + 1, f), textcoords="offset points", xytext=(5, -3), fontsize=7)
        for i, lab in enumerate(THESIS_MODES):
            ax.annotate(lab, (i + 1, th[i]), textcoords="offset points", xytext=(-28, 4),
                        fontsize=6, color="0.4")
        ax.set_title(f"lumped masses at {key}")
        ax.set_xlabel("elastic mode")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("frequency [Hz]")
    axes[0].legend(fontsize=8, loc="upper left")
    fig.suptitle("SFW unconstrained elastic modes (fitted geometry) vs thesis table 5.10")
    fig.tight_layout()
    save_figure(fig, OUT / "sfw_modes.png")
    plt.close(fig)


def run() -> dict:
    configs = {}
    for frac in (0.1, 0.2, 0.3):
        key = f"{round(100 * frac)}% span"
        per = {}
        for e in ELEMENTS:
            r = solve(frac, e)
            per[str(e)] = r
            print(f"{key}, {e:2d} elements: " + " ".join(
                f"{f:.2f}{lab}" for f, lab in zip(r["frequencies_hz"], r["labels"], strict=True)),
                flush=True)
        th = THESIS_RIGID[frac]
        r = per[str(ELEMENTS[-1])]
        r["matched"] = match(r["labels"], r["frequencies_hz"], THESIS_HZ[frac])
        print("   vs table 5.10: " + ", ".join(
            f"{m['thesis']} {m['hz']:.2f}/{m['thesis_hz']} ({100 * m['relative']:+.1f} %)"
            for m in r["matched"]), flush=True)
        print(f"   mass {r['mass']:.2f}/{th[0]}, Iroll {r['Iroll']:.2f}/{th[1]}, Ipitch "
              f"{r['Ipitch']:.2f}/{th[2]}, Iyaw {r['Iyaw']:.2f}/{th[3]}, CoG {r['cog_pct']:.2f} %",
              flush=True)
        configs[key] = {"span_fraction": frac, "elements": per, "thesis_hz": THESIS_HZ[frac],
                        "thesis_rigid": dict(zip(("mass", "Iroll", "Ipitch", "Iyaw"), th,
                                                 strict=True))}
    # sensitivity to the fitted sweep (beam length kept at 4.30 m), baseline, 10 elements
    sens = {}
    for sweep in (0.0, 10.0, FITTED_SWEEP, 30.0):
        span = 4.3 * np.cos(np.radians(sweep))
        r = solve(0.1, 10, **{"surfaces.0.sweep_deg": sweep, "surfaces.0.span": float(span)})
        sens[f"{sweep:g}"] = {"frequencies_hz": r["frequencies_hz"][:8], "labels": r["labels"][:8],
                              "Ipitch": r["Ipitch"], "Iroll": r["Iroll"]}
        print(f"sweep {sweep:7.4f} deg: " + " ".join(
            f"{f:.2f}{lab}" for f, lab in zip(r["frequencies_hz"][:8], r["labels"][:8],
                                              strict=True)), flush=True)
    results = {"case": str(CASE.name), "thesis_modes": THESIS_MODES, "configurations": configs,
               "sweep_sensitivity_baseline": sens}
    write_json_atomic(OUT / "sfw_modes.json", results)
    figure(results)
    return results


if __name__ == "__main__":
    run()
