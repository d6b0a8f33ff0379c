"""The nonlinear plant flying freely (free-flying UVLM-beam time stepping) against its own
equilibrium, the free-flying linear model and the beam's own free-flight integration.

Case: the swept flying wing (models/swept_flying_wing.toml, thesis 5.4.2) at a coarse lattice,
4 x 8 panels per side with a 6-chord wake (dt = c / (M V) = 9.58 ms at 30 m/s), about the
untrimmed, undeformed reference without gravity at zero incidence (the reference of the
free-flying linear model; an equilibrium of a flat symmetric wing in still air).  The
SFW case has no control surface: the linear comparison uses a test-only case built from the
file's text with a 25 % chord elevon on the outer half span (both sides deflect together:
symmetric).  The air moves at V along x_G; the aircraft is at rest in G at the reference.
"""

from __future__ import annotations

import tomllib

import numpy as np
import pytest

from aeroctrl import load_case
from aeroctrl.beam.dynamic import simulate
from aeroctrl.beam.rotations import rot2quat, rotation_about
from aeroctrl.coupling import (
    FlightReference,
    LinearSettings,
    NonlinearPlant,
    PlantSettings,
    build_linear,
)
from aeroctrl.coupling.channels import FLIGHT_OUTPUTS
from aeroctrl.io import SOURCE_ROOT

from .conftest import wing_case

SFW = SOURCE_ROOT / "models" / "swept_flying_wing.toml"
COARSE = {"chordwise_panels": 4, "spanwise_panels": 8, "wake_chords": 6.0}
OUTS = ("root_bending_strain", "tip_displacement_z", "body_velocity_z", "pitch_rate",
        "attitude_y")
"""Compared with the linear model (its output names are the same)."""
STEPS = 100  # 0.96 s: the short period (about 2.3 Hz) twice over
DOUBLET = 10  # samples up, then as many down


def _sfw(elevon: bool = False, **flight: object):
    raw = tomllib.loads(SFW.read_text())
    raw["aero"].update(COARSE)
    raw["flight"].update(flight)
    if elevon:
        raw["surfaces"][0]["control_surfaces"] = [
            {"name": "elevon", "hinge": 0.75, "span_start": 0.5, "span_end": 1.0}]
    return load_case(raw)


@pytest.fixture(scope="module")
def elevon_case():
    return _sfw(elevon=True)


@pytest.fixture(scope="module")
def linear_model(elevon_case):
    """The free-flying linear model, route (b), same lattice, reference and time step; the
    flap rate differenced as the plant's; no Newmark damping (the plant's default)."""
    lin = build_linear(elevon_case, LinearSettings(n_modes=4, gust=False,
                                                   flap_rate="difference"))
    return lin.physical(newmark_damping=0.0, sparse=False)


def _doublet(amplitude: float) -> np.ndarray:
    u = np.zeros((STEPS, 1))
    u[:DOUBLET] = amplitude
    u[DOUBLET:2 * DOUBLET] = -amplitude
    return u


@pytest.fixture(scope="module")
def doublets(elevon_case, linear_model):
    """Plant and linear responses to elevon doublets of 1e-3 and 1e-2 rad."""
    names = list(linear_model.output_names)
    cols = [names.index(o) for o in OUTS]
    out = {}
    for amp in (1e-3, 1e-2):
        plant = NonlinearPlant.from_case(elevon_case,
                                         PlantSettings(outputs=OUTS + ("body_velocity_x",)))
        u = _doublet(amp)
        run = plant.run(STEPS, u)
        w = np.zeros((STEPS + 1, 1))
        w[1:] = u  # the command at sample n is the linear model's input w[n+1]
        y_lin, _ = linear_model.simulate(w)
        out[amp] = (run, y_lin[:, cols])
    return out


def test_equilibrium_stays_there():
    """The default free-flying reference (undeformed, at rest in the moving air, zero
    incidence, no gravity) is a fixed point: over 50 steps every output (flight ones
    included), the A frame's origin, attitude and velocity stay at the reference.  The flat
    lattice sees no normalwash, so circulation and forces are exactly zero and nothing moves:
    bound 1e-12 in SI units (room for round-off only), measured 0.  Each step converges at its
    first interface evaluation (the loads reproduce themselves)."""
    plant = NonlinearPlant.from_case(_sfw(), PlantSettings(
        outputs=("root_bending_strain", "tip_displacement_z") + FLIGHT_OUTPUTS))
    run = plant.run(50)
    assert np.abs(run["y"]).max() <= 1e-12
    beam = plant.state.beam
    assert np.abs(beam.origin).max() <= 1e-12 and np.abs(beam.beta).max() <= 1e-12
    assert np.abs(np.asarray(beam.quaternion) - [1.0, 0.0, 0.0, 0.0]).max() <= 1e-12
    assert np.all(run["fsi_iterations"] == 1)


def test_small_doublet_is_the_free_flying_linear_model(doublets):
    """Elevon doublet (10 samples up, 10 down) of 1e-3 and 1e-2 rad, 100 steps: root bending
    strain, elastic tip displacement, heave velocity, pitch rate and pitch attitude of the
    strongly coupled plant against the linear model within 1 % of their peaks.  Measured
    (bending, tip, w, q, theta): 5.6e-5, 3.4e-5, 1.0e-4, 8.8e-5, 0.9e-5 at 1e-3 rad;
    3.1e-4, 2.5e-4, 3.3e-4, 2.8e-4, 1.1e-4 at 1e-2 rad.  The difference shrinks with the
    amplitude (by 3.2 to 12 times for the 10 times smaller doublet; bound 2): it is the
    plant's nonlinearity, not a modelling gap (the FSI tolerance, 1e-6 of the loads, is below
    both).  The strong coupling converges in 3.0 interface evaluations per step on average
    (at most 6) with the body freedoms."""
    errs = {}
    for amp, (run, y_lin) in doublets.items():
        peak = np.abs(y_lin).max(axis=0)
        assert np.all(peak > 0)
        errs[amp] = np.abs(run["y"][:, :len(OUTS)] - y_lin).max(axis=0) / peak
        assert np.all(errs[amp] < 0.01), (amp, errs[amp])
    assert np.all(errs[1e-3] < 0.5 * errs[1e-2]), errs


def test_forward_velocity_is_second_order(doublets):
    """At zero incidence the linear model has no forward-velocity response (no drag
    derivative), the plant's is the induced drag of the doublet's lift: second order, so its
    peak grows with the amplitude squared: 100 times for a 10 times larger doublet (measured
    99.996; bound 90-110, the remainder being fourth order).  (It is 0.86 times the amplitude
    in rad of the heave velocity's peak at both amplitudes.)"""
    vx = {amp: np.abs(run["y"][:, -1]).max() for amp, (run, _) in doublets.items()}
    assert vx[1e-3] > 0.0
    assert 90.0 < vx[1e-2] / vx[1e-3] < 110.0, vx


def test_without_aerodynamics_it_is_the_beams_free_flight():
    """Vacuum (``aerodynamics = False``), gravity on, started from a tumbling, rotated,
    displaced state: 30 plant steps reproduce :func:`aeroctrl.beam.dynamic.simulate` of the
    same beam step for step -- positions, rotations, rates, body velocity, attitude quaternion
    and origin exactly equal (the same operations on the same numbers: bound 0)."""
    case = _sfw(gravity=True)
    plant = NonlinearPlant.from_case(case, PlantSettings(aerodynamics=False,
                                                         outputs=FLIGHT_OUTPUTS))
    system = plant.system
    # a tumbling start (roll, pitch and yaw rates, sideslip and climb), rotated and displaced:
    # the rotation deforms the wing and gravity follows the attitude
    c = rotation_about(np.array([0.3, 1.0, -0.2]) / np.sqrt(1.13), 0.3) @ system.rotation
    start = system.undeformed().replace(beta=[0.5, 0.2, -0.3, 0.4, 0.6, -0.2],
                                        quaternion=rot2quat(np.ascontiguousarray(c)),
                                        origin=[1.0, -0.5, 2.0])
    plant.reset(start)
    ref = simulate(system.model, start, plant.dt, 30)
    for k in range(31):
        if k:
            plant.step()
        ours = plant.state.beam
        for name in ("positions", "crv", "velocities", "crv_rates", "beta", "quaternion",
                     "origin"):
            assert np.array_equal(getattr(ours, name), getattr(ref[k], name)), (k, name)
    # the wing deformed under its rotation, and the flight outputs read the beam's state
    assert np.abs(np.asarray(ref[-1].positions) - system.model.positions).max() > 1e-6
    y = plant.output()
    assert y[FLIGHT_OUTPUTS.index("altitude")] == ref[-1].origin[2]  # from the reference, 0
    assert y[FLIGHT_OUTPUTS.index("pitch_rate")] == ref[-1].beta[4]


def test_flight_reference_argument(elevon_case):
    """A :class:`FlightReference` is the plant's start: one with deflected flaps and its
    steady circulation passed explicitly has the steady solution's loads (to 1e-12 of their
    size: loads recomputed from the given circulation), its load factor is the lift over the
    aircraft's weight, and bad sizes are one clear error line."""
    settings = PlantSettings(outputs=("pitch_rate", "load_factor"))
    p0 = NonlinearPlant.from_case(elevon_case, settings)
    system = p0.system
    flaps = np.array([0.02])
    beam = system.undeformed()
    ref = FlightReference(beam, flaps)
    sol, aero = ref.resolve(system)
    p1 = NonlinearPlant(system, settings, FlightReference(beam, flaps, aero.gamma))
    f0 = p1.reference_state.aero.loads.vertex_forces
    assert np.abs(f0).max() > 1.0  # the flaps load the wing
    assert np.abs(f0 - aero.loads.vertex_forces).max() <= 1e-12 * np.abs(f0).max()
    assert np.array_equal(p1.reference_state.flaps, flaps)
    # its load factor: the lift over the case's weight, 153.1 kg (the total mass the case
    # file's beam length was fitted to; the mass quadrature is exact, the fitted semispan has 8
    # digits): bound 1e-6 relative, measured 1.2e-9
    lift = p1.reference_state.aero.loads.force[2]
    nz = p1.reference_output.value("load_factor")
    assert nz == pytest.approx(lift / (153.1 * elevon_case.flight.gravity_acceleration),
                               rel=1e-6)
    assert np.array_equal(p0.reference_state.beam.quaternion, beam.quaternion)
    with pytest.raises(ValueError, match="FlightReference.flaps has 2 entries"):
        FlightReference(beam, [0.0, 0.0]).resolve(system)
    with pytest.raises(ValueError, match="FlightReference.circulation: 3 values"):
        FlightReference(beam, None, np.zeros(3)).resolve(system)


def test_flight_outputs_need_a_free_flying_case():
    """Asking a clamped plant for a flight output is one clear error naming the outputs, and
    a free-flying plant is not silently held in space by a rigid structure."""
    with pytest.raises(ValueError, match="structure = 'rigid' holds the beam"):
        NonlinearPlant.from_case(_sfw(), PlantSettings(structure="rigid"))
    case = load_case(wing_case(flight__alpha_deg=0.0))
    with pytest.raises(ValueError, match=r"\['pitch_rate'\] are free-flight outputs"):
        NonlinearPlant.from_case(case, PlantSettings(outputs=("pitch_rate",)),
                                 reference="undeformed")


def test_gust_is_seen_at_the_lattice_inertial_position():
    """The aircraft moved 3 samples' worth of free stream downstream (``FlightReference``
    with ``origin = (3 V dt, 0, 0)``) meets the same '1 - cos' gust 3 samples later: its
    response is the first one's, delayed by 3 steps, because the lattice, its wake and the
    gust all live in G and the flow is uniform.  Before the gust arrives it stays at rest (0
    exactly); after, the two agree to 1e-8 of peak.  The strong coupling is run to
    ``fsi_tolerance = 1e-10``: the two runs take different iterates (the delayed one's secant
    memory differs), which moves the outputs by about the tolerance (at the default 1e-6,
    measured 5e-7 of peak); the bound is 100 times the tolerance, measured 3.5e-11 (root
    bending 1.2e-11, pitch rate 2.6e-11, heave velocity 3.5e-11, pitch attitude 3e-12)."""
    from aeroctrl.aero.gusts import one_minus_cos
    from aeroctrl.coupling.model import build_aeroelastic

    case = _sfw()
    outs = ("root_bending_strain", "pitch_rate", "body_velocity_z", "attitude_y")
    settings = PlantSettings(outputs=outs, fsi_tolerance=1e-10)
    gust = one_minus_cos(1.0, 10.0, lattice=build_aeroelastic(case).lattice)
    runs = []
    for shift in (0, 3):
        plant = NonlinearPlant.from_case(case, settings, gust=gust)
        system = plant.system
        start = system.undeformed().replace(origin=[shift * case.flight.velocity * plant.dt,
                                                    0.0, 0.0])
        plant = NonlinearPlant(system, settings, FlightReference(start))
        runs.append(plant.run(40)["y"])
    y0, y3 = runs
    peak = np.abs(y0).max(axis=0)
    assert np.all(peak > 0)
    assert np.all(y3[:4] == 0.0)
    err = np.abs(y3[3:] - y0[:-3]).max(axis=0) / peak
    assert np.all(err <= 1e-8), err


def test_gravity_from_the_case_accelerates_the_untrimmed_aircraft():
    """With ``flight.gravity = true`` the untrimmed reference is no equilibrium: at t = 0 the
    aircraft accelerates at ``g`` straight down (``beta_dot = (0, 0, -g)`` in A at zero
    incidence, the wing undeformed and unloaded: round-off, bound 1e-9 relative) and after 10
    steps it has lost height and gained a sink rate."""
    case = _sfw(gravity=True)
    plant = NonlinearPlant.from_case(case, PlantSettings(outputs=("altitude",
                                                                  "body_velocity_z")))
    g = case.flight.gravity_acceleration
    bd = np.asarray(plant.reference_state.beam.beta_dot)
    assert np.abs(bd - [0.0, 0.0, -g, 0.0, 0.0, 0.0]).max() <= 1e-9 * g
    y = plant.run(10)["y"][-1]
    assert y[0] < 0.0 and y[1] < 0.0
