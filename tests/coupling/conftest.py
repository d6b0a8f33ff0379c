"""Small cases shared by the coupling tests (seconds to build and run)."""

from __future__ import annotations

import numpy as np
import pytest

from aeroctrl import load_case
from aeroctrl.beam.assembly import add_increment
from aeroctrl.beam.rotations import rot2quat, rotation_about


def wing_case(boundary: str = "clamped", mirror: bool = False, **extra: object) -> dict:
    """A swept, twisted, tapered wing with a flap: every term of the interface is exercised."""
    case = {
        "name": "coupling_test_wing",
        "flight": {"velocity": 30.0, "density": 1.0, "alpha_deg": 3.0},
        "aero": {"chordwise_panels": 4, "spanwise_panels": 6, "wake_chords": 2.0},
        "surfaces": [{
            "name": "wing", "span": 6.0, "chord": [1.2, 0.8], "sweep_deg": 10.0,
            "dihedral_deg": 4.0, "twist_deg": [2.0, -1.0], "elastic_axis": 0.4,
            "mirror": mirror,
            "control_surfaces": [{"name": "flap", "hinge": 0.7, "span_start": 0.5,
                                  "span_end": 1.0}]}],
        "beam": {"surface": "wing", "nodes_per_element": 3, "EA": 1e7, "GA": 1e7, "GJ": 2e4,
                 "EI2": 4e4, "EI3": 1e6, "mass_per_length": 2.0, "I1": 0.2,
                 "centre_of_mass": 0.45, "boundary": boundary},
    }
    for key, value in extra.items():
        section, name = key.split("__")
        case[section][name] = value
    return case


def perturbed_state(system, seed: int = 0, scale: float = 1.0):
    """A deformed, moving, rotated configuration of the system's beam (random, seeded)."""
    rng = np.random.default_rng(seed)
    m = system.model
    st = system.undeformed()
    pos, crv = np.array(st.positions), np.array(st.crv)
    dq = np.zeros(m.n_total)
    dq[:m.n_dof] = rng.normal(scale=0.05 * scale, size=m.n_dof)
    add_increment(m, pos, crv, dq)
    vel = np.zeros_like(pos)
    crvr = np.zeros_like(crv)
    dv = np.zeros(m.n_total)
    dv[:m.n_dof] = rng.normal(scale=0.5 * scale, size=m.n_dof)
    add_increment(m, vel, crvr, dv)
    beta = rng.normal(scale=0.3 * scale, size=6) if m.free_flying else np.zeros(6)
    c = rotation_about(rng.normal(size=3) / np.sqrt(3.0), 0.4 * scale) @ system.rotation
    return st.replace(positions=pos, crv=crv, velocities=vel, crv_rates=crvr, beta=beta,
                      quaternion=rot2quat(np.ascontiguousarray(c)),
                      origin=rng.normal(size=3) if m.free_flying else np.zeros(3))


@pytest.fixture(scope="session")
def clamped_system():
    from aeroctrl.coupling.model import build_aeroelastic

    return build_aeroelastic(load_case(wing_case()))


@pytest.fixture(scope="session")
def free_system():
    from aeroctrl.coupling.model import build_aeroelastic

    return build_aeroelastic(load_case(wing_case("free_flying", mirror=True)))
