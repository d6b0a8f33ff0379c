"""The plant step's glue reuses what the step already computed, bit for bit.

The local incidence of each step is computed from the relative velocity ``nu - zeta_dot`` the
UVLM step evaluated on the accepted lattice at the new time
(:attr:`~aeroctrl.aero.uvlm.UVLMState.relative_velocity`), instead of evaluating the
atmosphere (gust field) again.  Checked exactly -- the same floating-point operations on the
same numbers, so equality is the tolerance -- against the path that evaluates the atmosphere
again (:meth:`NonlinearPlant.local_incidence_deg` of a state), on the coarse Goland GLA wing
of tests/coupling/test_plant_speed.py (M = 6, N = 8, 5-chord wake) in the 20 m design gust
(17.07 m/s), strongly coupled on the fast path, until the gust has reached the lattice.
"""

from __future__ import annotations

import numpy as np
import pytest

from aeroctrl import load_case
from aeroctrl.aero.gusts import one_minus_cos
from aeroctrl.coupling import NonlinearPlant, PlantSettings
from aeroctrl.coupling.model import build_aeroelastic

CASE = "models/goland_gla.toml"
COARSE = {"aero.chordwise_panels": 6, "aero.spanwise_panels": 8, "aero.wake_chords": 5.0}
STEPS = 12  # the gust's front reaches the leading edge at about step 4


@pytest.fixture(scope="module")
def gust_run():
    case = load_case(CASE, COARSE)
    lattice = build_aeroelastic(case).lattice
    plant = NonlinearPlant.from_case(case, PlantSettings(newmark_damping=0.005),
                                     gust=one_minus_cos(17.07, 20.0, lattice=lattice))
    states = []
    for _ in range(STEPS):
        plant.step(np.zeros(plant.n_inputs))
        states.append(plant.state)
    return plant, states


def test_relative_velocity_is_the_atmosphere_minus_the_lattice_velocity(gust_run):
    plant, states = gust_run
    atmosphere = plant.system.uvlm.atmosphere
    gusty = 0
    for st in states:
        a = st.aero
        nu = atmosphere(a.zeta, st.time)
        assert a.time == st.time
        assert np.array_equal(a.relative_velocity, nu - a.zeta_dot)
        steady = atmosphere(a.zeta, -1.0e3)  # long before the gust
        gusty += bool(np.abs(nu - steady).max() > 1e-3)
    assert gusty >= STEPS // 2  # the gust field is in the compared velocities


def test_step_incidence_equals_the_reevaluated_incidence_bit_for_bit(gust_run):
    plant, states = gust_run
    peaks = []
    for st in states:
        inc = plant.local_incidence_deg(st)  # evaluates the atmosphere again
        peaks.append(float(np.max(np.abs(inc))))
        assert st.output.incidence_deg == peaks[-1]
    assert max(peaks) - min(peaks) > 0.1  # deg: the gust moves the incidence


@pytest.mark.parametrize("n", [2, 3, 21])
def test_incidence_helpers_are_numpys_expressions(n):
    """The local incidence's gradient, norm and cross product equal numpy's generic
    functions bit for bit (the same operations in the same order)."""
    from aeroctrl.coupling.plant_runs import _cross, _gradient, _norm

    rng = np.random.default_rng(n)
    a, b = rng.normal(size=(2, n, 3)) * 10.0 ** rng.uniform(-3, 3, size=(2, n, 1))
    assert np.array_equal(_gradient(a), np.gradient(a, axis=0))
    assert np.array_equal(_norm(a), np.linalg.norm(a, axis=1, keepdims=True))
    assert np.array_equal(_cross(a, b), np.cross(a, b))


def test_net_circulation_is_the_gathered_difference(gust_run):
    """The UVLM's net segment circulation (one compiled pass) equals the numpy expression
    it replaced (ring -1: no ring, circulation 0), surface and wake segments."""
    plant, states = gust_run
    uv = plant.system.uvlm
    a = states[-1].aero
    for gamma, rings in ((a.gamma, uv.seg_rings), (a.wake_gamma, uv.wake_seg_rings)):
        g = np.concatenate([gamma, [0.0]])
        assert (rings < 0).any() and np.abs(gamma).max() > 0.0
        assert np.array_equal(uv._net(gamma, rings), g[rings[:, 0]] - g[rings[:, 1]])
