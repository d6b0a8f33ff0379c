"""Geometry of the swept flying wing (thesis 5.4.2) reconstructed from its rigid-body data.

The thesis gives the SFW's section properties (table 5.9), the inertial axis (10 % chord aft of
the elastic axis) and the lumped masses (40 kg, 0.1 m aft, at 10/20/30 % span per side), but not
its semispan, sweep or elastic-axis position, nor the lumped masses' rotary inertia; fig 5.16
(the plan view) is missing from the text.  Table 5.10 gives the rigid-body properties of the
three mass configurations: total mass 153.1 kg, CoG 71.90/79.02/86.17 % chord aft of the nose
apex, and the inertias about the CoG.  Those published numbers fix the geometry here (a fit,
stated as such; the natural frequencies computed on the fitted geometry are then predictions,
``studies/sfw_modes.py``):

0. **Lumped inertias** (not in the thesis text, which only speaks of "lumped masses/inertias"
   in its 5.4 overview): 5 kg m^2 about each axis of each 40 kg mass, taken from SHARPy's case
   generator for "a simplified swept flying wing, as described by Simpson" (``SweptWing``,
   N. Goizueta, 2018: 40 kg, ``diag(5, 5, 5)``, 0.1 m aft).  The published inertias support it:
   about the CoG ``Iroll + Ipitch - Iyaw = 2 int z^2 dm + sum(J1 + J2 - J3)``; the flat wing's
   sections give 2.58 kg m^2 (``I2 = I3 = I1/2``) and two isotropic 5 kg m^2 inertias 10 more,
   12.58 against the published 12.58/12.55/12.62 kg m^2 at 10/20/30 % span.
1. **Beam length** ``L`` per side, exactly from the mass: the distributed mass is linear in arc
   length, ``M = 2 L (15 + 2) / 2 + 2 x 40`` kg, so ``L = (153.1 - 80) / 17 = 4.300 m``.
2. **Sweep** ``Lambda`` of the elastic axis, by least squares on the nine published inertias
   (Iroll, Ipitch, Iyaw at the three lumped-mass positions, relative residuals), no free
   constant (``J0 = 0``).  The fit with a constant Ipitch offset ``J0`` left free (the fit the
   case file used before the lumped inertias were known: ``J0`` came out 8.8 kg m^2) is repeated
   as a check: with the inertias in, ``J0`` should come out near zero.
3. **Offset convention**: the inertial-axis and lumped-mass offsets either normal to the
   elastic axis in the chord plane (``chord_normal``, SHARPy's generator for the lumped masses)
   or streamwise; both are fitted and the one with the smaller residual is the case file's.
4. **Sectional inertia convention**: ours (``I2 = I3 = I1/2`` about y_B, z_B) against SHARPy's
   ``diag(j, j, 2j)`` (``I2 = I1``, ``I3 = 2 I1``), which makes ``J1 + J2 - J3 = 0`` per
   section: the flat-wing identity above then gives 10.0 kg m^2 instead of the published 12.6.
   Both are fitted; the data decide.
5. **Elastic axis** (chord fraction at the root) from the baseline CoG, ``x_cg = 0.7190 c_root``
   aft of the apex (the root leading edge): ``x_cg`` relative to the elastic axis is independent
   of where the axis sits in the chord, so this is a closed-form shift.

Cross-checks that the fit does not use: the CoG shifts between the configurations (7.12 and 7.15
% of the root chord), which fix ``L sin(Lambda)`` independently of any constant; and SHARPy's
own planform (beam swept 20 deg, semispan 4 m), evaluated with our masses.

Writes ``studies/results/sfw_geometry.json``.  Run: ``python studies/sfw_geometry.py`` (a few
minutes: every evaluation builds the beam of ``models/swept_flying_wing.toml``).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

from aeroctrl import load_case
from aeroctrl.beam.rigid import mass_properties
from aeroctrl.io import write_json_atomic
from aeroctrl.workflows.reports import beam_model

OUT = Path(__file__).resolve().parent / "results"
CASE = Path(__file__).resolve().parents[1] / "models" / "swept_flying_wing.toml"
#: table 5.10: total mass (kg), CoG (% chord aft of the apex), Iroll, Ipitch, Iyaw (kg m^2)
PUBLISHED = {
    0.1: {"mass": 153.1, "cog_pct": 71.90, "inertia": (255.4, 28.18, 271.0)},
    0.2: {"mass": 153.1, "cog_pct": 79.02, "inertia": (293.8, 24.35, 305.6)},
    0.3: {"mass": 153.1, "cog_pct": 86.17, "inertia": (357.8, 22.42, 367.6)},
}
C_ROOT = 1.15  # m
M_LUMPED = 40.0  # kg per side
M_PER_LENGTH = (15.0, 2.0)  # kg/m root, tip
I1 = (0.5, 0.1)  # kg m root, tip (table 5.9)
#: rotary inertia of each lumped mass about each axis (kg m^2): SHARPy's SweptWing generator
LUMPED_INERTIA = 5.0
#: sectional inertia conventions: (I2, I3) as multiples of I1
SECTIONS = {"ours": (0.5, 0.5), "sharpy": (1.0, 2.0)}
#: SHARPy's planform: beam swept 20 deg, span 8 m (semispan 4 m)
SHARPY_PLANFORM = {"sweep_deg": 20.0, "semispan_m": 4.0}


def beam_length(mass: float = PUBLISHED[0.1]["mass"]) -> float:
    """Beam length per side (m) from the total mass (kg): ``M = 2 L mean(m) + 2 m_lumped``."""
    return (mass - 2.0 * M_LUMPED) / (2.0 * 0.5 * sum(M_PER_LENGTH))


def overrides(length: float, sweep_deg: float, convention: str, span_fraction: float = 0.1,
              elastic_axis: float = 0.5, sections: str = "ours",
              lumped_inertia: float = LUMPED_INERTIA) -> dict:
    """Case overrides of the geometry (m, deg), the conventions and the masses' station.

    Parameters
    ----------
    length
        Beam length per side (m).
    sweep_deg
        Sweep of the elastic axis (deg).
    convention
        ``"streamwise"`` or ``"chord_normal"`` offsets of the inertial axis and lumped masses.
    span_fraction
        Station of the lumped masses (fraction of the beam length).
    elastic_axis
        Chord fraction of the elastic axis (moves the whole structure along x only).
    sections
        Sectional inertia convention, a key of :data:`SECTIONS`.
    lumped_inertia
        Rotary inertia of each lumped mass about each of its axes (kg m^2).
    """
    f2, f3 = SECTIONS[sections]
    o: dict = {"surfaces.0.span": length * math.cos(math.radians(sweep_deg)),
               "surfaces.0.sweep_deg": sweep_deg, "surfaces.0.elastic_axis": elastic_axis,
               "beam.centre_of_mass": elastic_axis + 0.1,
               "beam.centre_of_mass_direction": convention,
               "beam.I2": [f2 * v for v in I1], "beam.I3": [f3 * v for v in I1]}
    for k in range(2):
        o[f"beam.lumped_masses.{k}.span_fraction"] = span_fraction
        o[f"beam.lumped_masses.{k}.inertia"] = [lumped_inertia] * 3
        if convention == "chord_normal":  # aft: -y_B on the starboard member, +y_B on its image
            o[f"beam.lumped_masses.{k}.offset_frame"] = "material"
            o[f"beam.lumped_masses.{k}.offset"] = [0.0, -0.1 if k == 0 else 0.1, 0.0]
        else:
            o[f"beam.lumped_masses.{k}.offset_frame"] = "body"
            o[f"beam.lumped_masses.{k}.offset"] = [0.1, 0.0, 0.0]
    return o


def properties(length: float, sweep_deg: float, convention: str, span_fraction: float = 0.1,
               elastic_axis: float = 0.5, sections: str = "ours",
               lumped_inertia: float = LUMPED_INERTIA) -> dict:
    """Rigid-body properties of the beam model (kg, m, kg m^2 about the CoG, body axes).

    Parameters are those of :func:`overrides`.  Returns ``mass``, ``cog_x`` (m aft of the apex),
    ``inertia`` = (Iroll, Ipitch, Iyaw), the diagonal of the inertia tensor about the CoG in
    the body axes, and ``max_product`` (the largest off-diagonal term: the body axes are the
    principal axes of the flat, symmetric wing).
    """
    case = load_case(CASE, overrides(length, sweep_deg, convention, span_fraction,
                                     elastic_axis, sections, lumped_inertia))
    body = mass_properties(beam_model(case))
    j = body.inertia_cg
    return {"mass": float(body.mass), "cog_x": float(body.centre_of_mass[0]),
            "inertia": [float(j[0, 0]), float(j[1, 1]), float(j[2, 2])],
            "max_product": float(np.abs(j - np.diag(np.diag(j))).max())}


def _summary(r, names: tuple[str, ...]) -> dict:
    out = {n: float(v) for n, v in zip(names, r.x, strict=True)}
    out["rms_relative_residual"] = float(np.sqrt(np.mean(r.fun ** 2)))
    out["max_relative_residual"] = float(np.abs(r.fun).max())
    out["relative_residuals"] = [float(v) for v in r.fun]  # (Iroll, Ipitch, Iyaw) x 10/20/30 %
    return out


def fit(convention: str, sections: str, length: float) -> dict:
    """The sweep fits of one offset and one sectional convention (module docstring, 2)."""
    fracs = sorted(PUBLISHED)
    target = np.array([PUBLISHED[f]["inertia"] for f in fracs])

    def nine(sweep: float, j0: float = 0.0, ell: float = length) -> np.ndarray:
        got = np.array([properties(ell, sweep, convention, f, sections=sections)["inertia"]
                        for f in fracs])
        got[:, 1] += j0
        return (got / target - 1.0).ravel()

    r0 = least_squares(lambda p: nine(p[0]), [21.0], diff_step=1e-4)
    r1 = least_squares(lambda p: nine(p[0], p[1]), [21.0, 1.0], diff_step=1e-4,
                       x_scale=[10.0, 5.0])
    return {"sweep_only": _summary(r0, ("sweep_deg",)),
            "with_pitch_offset": _summary(r1, ("sweep_deg", "pitch_offset_J0"))}


def fit_length(convention: str, sections: str, length: float) -> dict:
    """Sweep and beam length both fitted to the nine inertias (``J0 = 0``): checks the mass."""
    fracs = sorted(PUBLISHED)
    target = np.array([PUBLISHED[f]["inertia"] for f in fracs])

    def nine(p: np.ndarray) -> np.ndarray:
        got = np.array([properties(p[1], p[0], convention, f, sections=sections)["inertia"]
                        for f in fracs])
        return (got / target - 1.0).ravel()

    r = least_squares(nine, [21.0, length], diff_step=1e-4, x_scale=[10.0, 1.0])
    out = _summary(r, ("sweep_deg", "beam_length_m"))
    out["mass_kg"] = properties(r.x[1], r.x[0], convention, sections=sections)["mass"]
    return out


def table(length: float, sweep_deg: float, convention: str, elastic_axis: float,
          sections: str = "ours") -> dict:
    """Model vs table 5.10 at the three lumped-mass positions."""
    base = properties(length, sweep_deg, convention, 0.1, elastic_axis, sections)
    out = {}
    for f, pub in PUBLISHED.items():
        p = properties(length, sweep_deg, convention, f, elastic_axis, sections)
        cog_pct = 100.0 * p["cog_x"] / C_ROOT
        out[f"{round(100 * f)}pct"] = {
            "model": {"mass": p["mass"], "cog_pct": cog_pct,
                      "Iroll": p["inertia"][0], "Ipitch": p["inertia"][1],
                      "Iyaw": p["inertia"][2], "max_product": p["max_product"],
                      "Iroll+Ipitch-Iyaw": p["inertia"][0] + p["inertia"][1] - p["inertia"][2]},
            "thesis": {"mass": pub["mass"], "cog_pct": pub["cog_pct"],
                       "Iroll": pub["inertia"][0], "Ipitch": pub["inertia"][1],
                       "Iyaw": pub["inertia"][2],
                       "Iroll+Ipitch-Iyaw": pub["inertia"][0] + pub["inertia"][1]
                       - pub["inertia"][2]},
            "cog_shift_from_baseline_pct": {
                "model": 100.0 * (p["cog_x"] - base["cog_x"]) / C_ROOT,
                "thesis": pub["cog_pct"] - PUBLISHED[0.1]["cog_pct"]},
        }
    return out


def elastic_axis_from_cog(length: float, sweep_deg: float, convention: str,
                          sections: str) -> float:
    """Root chord fraction of the elastic axis that puts the baseline CoG at 71.90 %."""
    x_rel = properties(length, sweep_deg, convention, 0.1, 0.0, sections)["cog_x"]
    return (PUBLISHED[0.1]["cog_pct"] / 100.0 * C_ROOT - x_rel) / C_ROOT


def _print_table(rows: dict) -> None:
    for k, v in rows.items():
        m, t = v["model"], v["thesis"]
        print(f"  {k}: Iroll {m['Iroll']:.2f}/{t['Iroll']}, Ipitch {m['Ipitch']:.2f}/"
              f"{t['Ipitch']}, Iyaw {m['Iyaw']:.2f}/{t['Iyaw']}, CoG {m['cog_pct']:.2f}/"
              f"{t['cog_pct']} %, mass {m['mass']:.2f}", flush=True)


def run() -> dict:
    length = beam_length()
    check = properties(length, 20.0, "streamwise")["mass"]
    print(f"beam length {length:.4f} m per side (model mass {check:.4f} kg)", flush=True)
    fits: dict = {}
    for sec in SECTIONS:
        for conv in ("streamwise", "chord_normal"):
            r = fit(conv, sec, length)
            fits[f"{conv}/{sec}"] = r
            a, b = r["sweep_only"], r["with_pitch_offset"]
            print(f"{conv:13s} {sec:6s}: J0 = 0: sweep {a['sweep_deg']:.4f} deg, rms "
                  f"{a['rms_relative_residual']:.4f}, max {a['max_relative_residual']:.4f}; "
                  f"J0 free: sweep {b['sweep_deg']:.4f} deg, J0 {b['pitch_offset_J0']:.3f} "
                  f"kg m^2, rms {b['rms_relative_residual']:.4f}", flush=True)
    chosen = min(fits, key=lambda c: fits[c]["sweep_only"]["rms_relative_residual"])
    conv, sec = chosen.split("/")
    sweep = fits[chosen]["sweep_only"]["sweep_deg"]
    ea = elastic_axis_from_cog(length, sweep, conv, sec)
    free_length = fit_length(conv, sec, length)
    print(f"sweep and length free: sweep {free_length['sweep_deg']:.4f} deg, length "
          f"{free_length['beam_length_m']:.4f} m (mass {free_length['mass_kg']:.2f} kg), rms "
          f"{free_length['rms_relative_residual']:.4f}", flush=True)
    sharpy_len = SHARPY_PLANFORM["semispan_m"] / math.cos(math.radians(
        SHARPY_PLANFORM["sweep_deg"]))
    sharpy_ea = elastic_axis_from_cog(sharpy_len, SHARPY_PLANFORM["sweep_deg"], conv, sec)
    sharpy = {"beam_length_m": sharpy_len, "elastic_axis_root_chord": sharpy_ea,
              "table_5_10": table(sharpy_len, SHARPY_PLANFORM["sweep_deg"], conv, sharpy_ea,
                                  sec)}
    result = {
        "beam_length_m": length, "convention": conv, "sections": sec,
        "sections_I2_I3_per_I1": SECTIONS[sec], "lumped_inertia_kg_m2": LUMPED_INERTIA,
        "sweep_deg": sweep, "semispan_m": length * math.cos(math.radians(sweep)),
        "elastic_axis_root_chord": ea, "fits": fits, "sweep_and_length_free": free_length,
        "table_5_10": table(length, sweep, conv, ea, sec),
        "sharpy_planform": {**SHARPY_PLANFORM, **sharpy},
        "note": "geometry fitted to the published rigid-body data, with SHARPy's isotropic "
                "5 kg m^2 lumped inertias and no free constant",
    }
    print(f"chosen {chosen}: sweep {sweep:.4f} deg, semispan {result['semispan_m']:.4f} m, "
          f"elastic axis {ea:.4f} of the root chord", flush=True)
    _print_table(result["table_5_10"])
    print(f"SHARPy planform (20 deg, semispan 4 m, length {sharpy_len:.4f} m, elastic axis "
          f"{sharpy_ea:.4f}):", flush=True)
    _print_table(sharpy["table_5_10"])
    write_json_atomic(OUT / "sfw_geometry.json", result)
    return result


if __name__ == "__main__":
    run()
