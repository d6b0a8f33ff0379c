"""The swept flying wing of thesis 5.4.2: rigid-body properties and unconstrained modes.

``models/swept_flying_wing.toml`` with its geometry fitted to the published mass and inertias
(``studies/sfw_geometry.py``; lumped rotary inertias 5 kg m^2 from SHARPy's case generator) and
the modes against table 5.10 (``studies/sfw_modes.py``, whose mode identification
:func:`studies.sfw_modes.match` is used here).  Ten three-noded elements per side (the case's own
discretisation: the frequencies are within 0.1 % of 20 elements, the study), a few seconds.
"""

import math

import numpy as np
import pytest

from aeroctrl import load_case
from aeroctrl.beam.rigid import free_modes, mass_properties
from aeroctrl.workflows.reports import beam_model
from studies.sfw_modes import THESIS_HZ, THESIS_MODES, classify, match
from tests.case.test_beam_schema import MODELS

CASE = MODELS / "swept_flying_wing.toml"
#: table 5.10: CoG (% chord aft of the apex), Iroll, Ipitch, Iyaw (kg m^2)
THESIS = {0.1: (71.90, 255.4, 28.18, 271.0), 0.2: (79.02, 293.8, 24.35, 305.6),
          0.3: (86.17, 357.8, 22.42, 367.6)}


def _model(frac: float):
    return beam_model(load_case(CASE, {f"beam.lumped_masses.{k}.span_fraction": frac
                                       for k in range(2)}))


@pytest.fixture(scope="module")
def bodies():
    return {f: mass_properties(_model(f)) for f in THESIS}


def test_mass_and_centre_of_mass(bodies):
    # the beam length is exact from the mass (153.1 kg; the case file's 8 digits: 1e-7), the
    # elastic axis is fitted to the baseline CoG (71.90 % of the root chord, to the 5 digits of
    # the case file: 0.01 %).  The CoG shift between configurations is the closed form of the
    # two 40 kg masses moving along the beam (their chord-normal offsets keep a constant x):
    # 2 * 40 kg * (delta span fraction) * L sin(sweep) / 153.1 kg (to 1e-9: round-off)
    case = load_case(CASE)
    sweep = math.radians(case.surfaces[0].sweep_deg)
    length = case.surfaces[0].span / math.cos(sweep)
    cog = {f: b.centre_of_mass[0] for f, b in bodies.items()}
    for b in bodies.values():
        assert b.mass == pytest.approx(153.1, rel=1e-7)
        assert abs(b.centre_of_mass[1]) < 1e-12 and abs(b.centre_of_mass[2]) < 1e-12
    assert 100 * cog[0.1] / 1.15 == pytest.approx(71.90, abs=0.01)
    for f in (0.2, 0.3):
        shift = 2 * 40.0 * (f - 0.1) * length * math.sin(sweep) / 153.1
        assert cog[f] - cog[0.1] == pytest.approx(shift, rel=1e-9)


@pytest.mark.xfail(strict=True, reason="CoG shifts 6.79 / 13.57 % of the root chord against the "
                   "published 7.12 / 14.27 % (4.7 % low): the sweep fitted to the nine inertias "
                   "(20.33 deg) is not the one the shifts alone imply (21.4 deg at L = 4.30 m); "
                   "studies/sfw_geometry.py")
def test_centre_of_mass_shifts_against_table_5_10(bodies):
    cog = {f: 100 * b.centre_of_mass[0] / 1.15 for f, b in bodies.items()}
    for f in (0.2, 0.3):
        assert cog[f] - cog[0.1] == pytest.approx(THESIS[f][0] - THESIS[0.1][0], rel=0.01)


def test_inertias_against_table_5_10(bodies):
    # the sweep fitted to the nine inertias with no free constant (studies/sfw_geometry.py):
    # measured Ipitch +0.46/+0.84/+0.37 %, Iroll +1.93/+1.13/+0.59 %, Iyaw +1.87/+1.14/+0.61 %
    # at 10/20/30 % span; tolerances 1 % and 2.5 % (the fit's residuals, with margin for the
    # last digits of the case file: they are not tuned).  The principal axes are the body axes
    # (flat, symmetric wing: products 1e-12 of the largest inertia)
    for f, b in bodies.items():
        j = b.inertia_cg
        assert j[0, 0] == pytest.approx(THESIS[f][1], rel=2.5e-2)
        assert j[1, 1] == pytest.approx(THESIS[f][2], rel=1e-2)
        assert j[2, 2] == pytest.approx(THESIS[f][3], rel=2.5e-2)
        assert np.abs(j - np.diag(np.diag(j))).max() < 1e-9 * j.max()


def test_out_of_plane_inertia_identity_with_the_lumped_inertias(bodies):
    # about the CoG, Iroll + Ipitch - Iyaw = 2 int z^2 dm + sum over the bodies of (J1 + J2 - J3):
    # zero heights (flat wing), the sections' I1 + I2 - I3 = I1 integrated over both members,
    # 2 * (0.5 + 0.1) / 2 kg m * 4.3 m = 2.58 kg m^2, and the two isotropic 5 kg m^2 lumped
    # inertias, 10 kg m^2: 12.58 (exact to 1e-5: the case file's digits).  Table 5.10 gives
    # 12.58 / 12.55 / 12.62 kg m^2 (its four-digit inertias: within 0.4 %)
    for f, b in bodies.items():
        j = np.diag(b.inertia_cg)
        assert j[0] + j[1] - j[2] == pytest.approx(12.58, rel=1e-5)
        published = THESIS[f][1] + THESIS[f][2] - THESIS[f][3]
        assert j[0] + j[1] - j[2] == pytest.approx(published, rel=4e-3)


@pytest.fixture(scope="module")
def modes():
    out = {}
    for f in THESIS:
        model = _model(f)
        rigid, freqs, shapes = free_modes(model, 10)
        labels = classify(model, shapes)
        out[f] = (model, rigid, freqs, match(labels, list(freqs), THESIS_HZ[f]))
    return out


def test_six_rigid_body_modes_and_ordered_elastic_modes(modes):
    for model, rigid, f, _ in modes.values():
        assert rigid.shape == (model.n_total, 6)
        assert f[0] > 1.0 and np.all(np.diff(f) > 0)


def _rel(matched, name):
    m = matched[THESIS_MODES.index(name)]
    assert m["mode"] is not None, name
    return m["relative"]


def test_first_symmetric_and_antisymmetric_bending_against_table_5_10(modes):
    # 1sfb -1.7/-0.7/-1.2 % and 1asfb -3.4/+0.6/+0.7 % at 10/20/30 % span (the lowest two elastic
    # modes, identified by symmetry and kind); tolerance 4 %: the geometry is a reconstruction
    # whose inertias are up to 1.9 % and CoG shifts 4.7 % off the thesis's
    for f, (_, _, _, matched) in modes.items():
        assert [m["mode"] for m in matched[:2]] == [0, 1]
        assert abs(_rel(matched, "1sfb")) < 0.04, f
        assert abs(_rel(matched, "1asfb")) < 0.04, f


def test_baseline_higher_modes_against_table_5_10(modes):
    # baseline: 2sfb 15.21 Hz (15.8: -3.7 %), 2asfb/1asT 20.64 (20.3: +1.7 %), 1sllb 23.17
    # (22.2: +4.4 %), 3asfb/2asT 24.61 (23.7: +3.8 %); tolerance 5 % (as above, and these modes
    # couple bending and torsion, which the unknown section details of the thesis's model move).
    # 2asfb/1asT also at 20 % span: 17.39 Hz (17.3: +0.5 %)
    matched = modes[0.1][3]
    for name in ("2sfb", "2asfb/1asT", "1sllb", "3asfb/2asT"):
        assert abs(_rel(matched, name)) < 0.05, name
    assert abs(_rel(modes[0.2][3], "2asfb/1asT")) < 0.05


@pytest.mark.xfail(strict=True, reason="baseline 1sT 28.53 Hz vs 34.2 (-16.6 %) and 3asT/3asfb "
                   "41.29 Hz vs 35.4 (+16.6 %); at 20/30 % span 2sfb -10.5 %, 1sllb +9.1 %, "
                   "2asfb/1asT and 3asfb/2asT -15 %: not reproduced by the reconstruction; the "
                   "modes that miss couple torsion, which depends on section details the thesis "
                   "does not give (sectional inertias, the elastic axis), studies/sfw_modes.py")
def test_every_mode_within_ten_percent_of_table_5_10(modes):
    for f, (_, _, _, matched) in modes.items():
        for m in matched:
            assert abs(m["relative"]) < 0.1, (f, m["thesis"])
