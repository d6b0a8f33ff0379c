"""Level-flight trim of the free-flying swept flying wing with gravity (aeroctrl.coupling.trim)
and the control-surface ganging it trims with, at a coarse lattice (4 x 8 panels per side).

* a very stiff wing trims where the linear aerodynamics of the same UVLM says it must;
* at the trim the resultant on the body vanishes and the deformation is the held-body static
  solution under the trim's loads;
* ganged control surfaces move the lattice as their ganging says;
* bad trim input is one clear line.
"""

from __future__ import annotations

import numpy as np
import pytest

from aeroctrl import load_case
from aeroctrl.beam.rigid import mass_properties
from aeroctrl.beam.rotations import quat2rot
from aeroctrl.cli import main
from aeroctrl.coupling.model import build_aeroelastic
from aeroctrl.coupling.static import _static_uvlm, solve_static_aeroelastic
from aeroctrl.coupling.trim import (
    body_resultant,
    elevator_vector,
    pitch_attitude,
    solve_trim,
    trim_summary,
)
from aeroctrl.errors import CaseError, ConvergenceError

CASE = "models/swept_flying_wing.toml"
COARSE = {"aero.chordwise_panels": 4, "aero.spanwise_panels": 8, "flight.gravity": True}
STIFF = {f"beam.{k}": [1e4 * a, 1e4 * b] for k, (a, b) in
         {"EA": (1e7, 1e7), "GJ": (7.5e4, 3e4), "EI2": (4.5e4, 2e4), "EI3": (2.4e6, 1e6)}.items()}


@pytest.fixture(scope="module")
def sfw():
    system = build_aeroelastic(load_case(CASE, COARSE))
    return system, solve_trim(system)


def _aero_lift_moment(system, uv, far, alpha: float, delta: float, cog_a: np.ndarray):
    """Aerodynamic force along z_G (N) and pitching moment about the CoG (N m) of the rigid,
    undeformed wing at ``alpha`` with the elevator at ``delta`` (the same steady UVLM)."""
    unit, _ = elevator_vector(system)
    q = pitch_attitude(alpha)
    state = system.undeformed().replace(quaternion=q)
    zeta, _ = system.interface.lattice_kinematics(state, delta * unit)
    f = uv.steady(zeta, far_field_chords=far, chord=system.case.aero.reference_chord
                  ).loads.vertex_forces
    cog = quat2rot(np.ascontiguousarray(q)) @ cog_a
    return f[:, 2].sum(), np.cross(zeta - cog, f).sum(axis=0)[1]


def test_a_stiff_wing_trims_at_the_linear_aerodynamics_prediction():
    """A wing 1e4 times stiffer than the SFW, trimmed without thrust (the vertical force and
    the pitching moment, as the closed form): ``W = L_0 + L_a a + L_d d`` and ``0 = M_0 + M_a a
    + M_d d`` about the centre of mass, with the slopes from central differences of the same
    steady UVLM on the rigid lattice (steps 1e-3 rad).  At 60 m/s (alpha 1.55 deg, elevator
    -2.09 deg) the closed form leaves out terms of relative order alpha^2, delta^2 (2e-3) of
    the lattice and flap rotations: measured differences 0.04 % in alpha, 0.10 % in delta;
    bound 0.5 % of each.  The stiff wing's deformation is 7.8e-6 m (bound 1e-5 of the span)."""
    case = load_case(CASE, {**COARSE, **STIFF, "flight.velocity": 60.0, "trim.thrust": False})
    system = build_aeroelastic(case)
    trim = solve_trim(system)
    assert trim.thrust == 0.0
    mp = mass_properties(system.model)
    weight = trim.weight
    assert weight == pytest.approx(153.1 * 9.81, rel=1e-6)
    uv, far = _static_uvlm(system)
    h = 1e-3
    l0, m0 = _aero_lift_moment(system, uv, far, 0.0, 0.0, mp.centre_of_mass)
    la = np.subtract(*[_aero_lift_moment(system, uv, far, s * h, 0.0, mp.centre_of_mass)
                       for s in (1, -1)]) / (2 * h)
    ld = np.subtract(*[_aero_lift_moment(system, uv, far, 0.0, s * h, mp.centre_of_mass)
                       for s in (1, -1)]) / (2 * h)
    a, d = np.linalg.solve(np.array([[la[0], ld[0]], [la[1], ld[1]]]),
                           np.array([weight - l0, -m0]))
    assert 0.01 < a < 0.05 and -0.08 < d < -0.02, (a, d)  # the regime the bound is for
    assert trim.alpha == pytest.approx(a, rel=5e-3)
    assert trim.elevator == pytest.approx(d, rel=5e-3)
    span = np.abs(system.model.positions).max()
    assert np.abs(trim.beam.positions - system.model.positions).max() < 1e-5 * span


def test_the_resultant_vanishes_at_the_trim_and_the_deformation_is_the_static_one(sfw):
    """At the trim of the SFW (30 m/s) the balanced resultants ``F_x, F_z`` (A) over the weight
    and ``M_y`` over weight x chord are below the trim tolerance 1e-8, and the lateral ones
    vanish by symmetry to the flexible solve's resolution (measured 5e-9 and 2.3e-8: the beam
    residual below 1e3 eps max|S| = 2e-4 N counts as converged, and it need not be symmetric);
    bound 1e-7.  The static aeroelastic solver,
    load-stepped from the undeformed wing with the trim's attitude, elevator and thrust and the
    body held, reaches the same deformation (1e-7 m, 1e-7 rad: both converge to 1e-9 in eq 4.16)
    and the same (zero) resultant; the two deformations agree to what the beam resolves: its
    residual counts as converged below ``1e3 eps max|S|`` (2.2e-4 N here, the GA = 1e9 N of
    the case), a force that moves the tip by up to ``floor L^3 / (3 EI2_tip)`` (2.9e-7 m) and
    turns it by ``floor L^2 / (2 EI2_tip)`` (1.0e-7 rad); measured 1.7e-7 m on the refitted
    geometry (each solve re-solved at 1e-12 moves by under 1e-15: the two paths stop at
    different points of that band)."""
    system, trim = sfw
    c = system.case.aero.reference_chord
    w = trim.weight
    r = trim.resultant
    assert abs(r[0]) / w < 1e-8 and abs(r[2]) / w < 1e-8 and abs(r[4]) / (w * c) < 1e-8, r
    assert abs(r[1]) / w < 1e-7 and abs(r[3]) / (w * c) < 1e-7 and abs(r[5]) / (w * c) < 1e-7
    assert trim.history[-1] < 1e-8 and len(trim.history) == trim.iterations + 1
    # the regime (a sanity range, not a regression): nose up, trailing edge up, thrust forward
    assert 0.05 < trim.alpha < 0.2 and -0.3 < trim.elevator < 0.0 and trim.thrust > 0.0
    np.testing.assert_allclose(quat2rot(np.ascontiguousarray(trim.beam.quaternion)),
                               quat2rot(np.ascontiguousarray(pitch_attitude(trim.alpha))),
                               atol=1e-15)
    sol = solve_static_aeroelastic(system, tolerance=1e-9, attitude=trim.attitude,
                                   flaps=trim.flaps, extra_loads=trim.thrust_loads,
                                   hold_body=True)
    model = system.model
    floor = 1e3 * np.finfo(float).eps * float(np.abs(model.stiffness).max())
    wing = system.case.surfaces[0]
    length = wing.span / np.cos(np.radians(wing.sweep_deg))  # m, one side's beam: 4.30
    ei_tip = float(system.case.beam.EI2[1])
    assert (np.abs(sol.beam.positions - trim.beam.positions).max()
            < floor * length**3 / (3 * ei_tip))
    assert np.abs(sol.beam.crv - trim.beam.crv).max() < max(floor * length**2 / (2 * ei_tip),
                                                            1e-7)
    r2 = body_resultant(system, sol, trim.attitude)
    assert np.abs(r2[:3]).max() / w < 1e-6 and np.abs(r2[3:]).max() / (w * c) < 1e-6, r2
    out = trim_summary(system, trim)
    assert out["alpha_deg"] == pytest.approx(np.degrees(trim.alpha), rel=1e-15)
    # vertical balance in G: the forward thrust -T x_A has the upward part T sin(alpha)
    assert out["lift_N"] == pytest.approx(w - trim.thrust * np.sin(trim.alpha), rel=1e-7)


def test_ganged_control_surfaces_move_the_mirrored_lattice_as_ganged(sfw):
    """On the mirrored SFW lattice a unit input of the antisymmetric ``inner`` surface moves
    each starboard vertex down exactly as far as its mirror image moves up; the symmetric
    ``outer`` surface moves both the same way; a ``starboard`` surface leaves the port side at
    rest, and a ``port`` surface on the same span (allowed: they share no side) moves the port
    side as the mirror image of the starboard one (round-off: 1e-14 m)."""
    system, _ = sfw
    st = system.undeformed()
    z0, _ = system.interface.lattice_kinematics(st)
    mirror = _mirror_index(z0)
    for name, sign in (("inner", -1.0), ("outer", 1.0)):
        b = np.array([0.1 if n == name else 0.0 for n in system.interface.flap_names])
        dz = system.interface.lattice_kinematics(st, b)[0] - z0
        moved = np.abs(dz[:, 2]) > 1e-9
        assert moved.sum() > 0
        np.testing.assert_allclose(dz[mirror, 2], sign * dz[:, 2], atol=1e-14)
    case = load_case(CASE, {**COARSE, "surfaces.0.control_surfaces.0.ganging": "starboard"})
    one = build_aeroelastic(case)
    b = np.array([0.1, 0.0])
    dz = one.interface.lattice_kinematics(one.undeformed(), b)[0] - z0
    port = z0[:, 1] < -1e-9
    assert np.abs(dz[port]).max() == 0.0 and np.abs(dz[~port, 2]).max() > 1e-3
    # a port surface may share the starboard one's span (they do not overlap on a side)
    import tomllib

    with open(CASE, "rb") as fh:
        raw = tomllib.load(fh)
    raw["surfaces"][0]["control_surfaces"][0]["ganging"] = "starboard"
    raw["surfaces"][0]["control_surfaces"].append(
        {"name": "inner_port", "hinge": 0.75, "span_start": 0.25, "span_end": 0.5,
         "ganging": "port"})
    two = build_aeroelastic(load_case(raw, COARSE))
    assert two.interface.flap_names == ("inner", "outer", "inner_port")
    dz = two.interface.lattice_kinematics(two.undeformed(), [0.0, 0.0, 0.1])[0] - z0
    assert np.abs(dz[~port]).max() == 0.0
    # mirror images, except on the column at |eta| = 0.5 that "outer" shares (a column on the
    # edge of two surfaces turns with the one listed last: "outer" in `one`, not in `two`)
    edge = np.isclose(np.abs(z0[:, 1]), np.abs(z0[:, 1])[np.argmin(np.abs(
        np.abs(z0[:, 1]) - 0.5 * system.case.surfaces[0].span))])
    ref = one.interface.lattice_kinematics(one.undeformed(), b)[0][:, 2] - z0[:, 2]
    np.testing.assert_allclose(dz[mirror, 2][~edge], ref[~edge], atol=1e-14)
    assert np.abs(ref[~edge]).max() > 1e-3


def _mirror_index(z: np.ndarray) -> np.ndarray:
    """Index of each vertex's mirror image about y = 0."""
    key = {(round(p[0], 9), round(p[1], 9), round(p[2], 9)): i for i, p in enumerate(z)}
    return np.array([key[(round(p[0], 9), round(-p[1], 9) + 0.0, round(p[2], 9))]
                     for p in z])


@pytest.mark.parametrize(("over", "key"), [
    ({"trim.elevator": ["inner"]}, "trim.elevator"),
    ({"trim.elevator": ["nope"]}, "trim.elevator"),
    ({"surfaces.0.control_surfaces.0.ganging": "both"}, "ganging"),
    ({"surfaces.0.mirror": False, "beam.lumped_masses": [],
      "surfaces.0.control_surfaces.0.ganging": "port"}, "ganging"),
])
def test_bad_trim_and_ganging_keys_are_one_line(over, key):
    """An antisymmetric or unknown elevator, an unknown ganging, and a port-side surface on an
    unmirrored wing: one CaseError line naming the key and the allowed values."""
    with pytest.raises(CaseError) as err:
        load_case(CASE, {**COARSE, **over})
    msg = str(err.value)
    assert "\n" not in msg and key in msg and "allowed values" in msg, msg


def test_a_case_without_an_elevator_or_gravity_or_freedom_cannot_trim():
    """No symmetric control surface, no gravity, or a clamped wing: one CaseError line that
    names the key to change."""
    import tomllib

    with open(CASE, "rb") as fh:
        raw = tomllib.load(fh)
    raw.pop("trim")
    raw["surfaces"][0]["control_surfaces"] = raw["surfaces"][0]["control_surfaces"][:1]
    with pytest.raises(CaseError, match="trim.elevator"):  # named, but antisymmetric
        load_case(CASE, {**COARSE, "trim.elevator": ["inner"]})
    cases = [(raw, {}, "trim.elevator"),
             (CASE, {"flight.gravity": False}, "flight.gravity"),
             (CASE, {"beam.boundary": "clamped", "beam.lumped_masses": []}, "beam.boundary")]
    for case, over, key in cases:
        system = build_aeroelastic(load_case(case, {**COARSE, **over}))
        with pytest.raises(CaseError) as err:
            solve_trim(system)
        msg = str(err.value)
        assert "\n" not in msg and key in msg, msg


def test_no_level_flight_at_low_speed_is_a_convergence_error_with_its_history(capsys):
    """At 8 m/s the weight needs more lift than the attached-flow model gives within 20 deg:
    ConvergenceError with the Newton history; `aeroctrl static` prints it as one line
    (exit status 1).  Too few Newton iterations: the same error, with the history."""
    system = build_aeroelastic(load_case(CASE, {**COARSE, "flight.velocity": 8.0}))
    with pytest.raises(ConvergenceError) as err:
        solve_trim(system)
    assert "no level flight" in str(err.value) and len(err.value.history) >= 1
    fast = build_aeroelastic(load_case(CASE, COARSE))
    with pytest.raises(ConvergenceError) as err:
        solve_trim(fast, max_iterations=1)
    assert "did not converge" in str(err.value) and len(err.value.history) == 2
    rc = main(["static", CASE, "--set", "aero.chordwise_panels=4", "--set",
               "aero.spanwise_panels=8", "--set", "flight.velocity=8"])
    lines = capsys.readouterr().err.strip().splitlines()
    assert rc == 1 and len(lines) == 1 and "no level flight" in lines[0], lines


def test_aeroctrl_static_reports_the_trim_of_a_free_flying_case(capsys, sfw):
    """`aeroctrl static --json` on the SFW: the trim keys, equal to the solver's result."""
    import json

    system, trim = sfw
    assert main(["static", CASE, "--set", "aero.chordwise_panels=4", "--set",
                 "aero.spanwise_panels=8", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("alpha_deg", "elevator_deg", "thrust_N", "tip_deflection", "iterations"):
        assert key in out, key
    assert out["alpha_deg"] == pytest.approx(np.degrees(trim.alpha), rel=1e-9)
    assert out["elevator_deg"] == pytest.approx(np.degrees(trim.elevator), rel=1e-9)
    assert out["thrust_N"] == pytest.approx(trim.thrust, rel=1e-6)
    assert out["tip_deflection"] == pytest.approx(
        trim.beam.positions[system.tip_node][2] - system.model.positions[system.tip_node][2],
        rel=1e-9)


def test_the_trim_keys_are_documented():
    """Every [trim] and control-surface key has its row in models/README.md."""
    from pathlib import Path

    from aeroctrl.case.sections import CONTROL_SURFACE_FIELDS, TRIM_FIELDS

    doc = (Path(__file__).resolve().parents[2] / "models" / "README.md").read_text()
    for key in (*TRIM_FIELDS, *CONTROL_SURFACE_FIELDS):
        assert f"| `{key}` |" in doc, key
