"""The plant step's glue reuses what the step already computed, bit for bit.

The local incidence of each step is computed from the relative velocity ``nu - zeta_dot`` the
UVLM step evaluated on the accepted lattice at the new time
(:attr:`~aeroctrl.aero.uvlm.UVLMState.relative_velocity`), instead of evaluating the
atmosphere (gust field) again.  Checked exactly -- the same floating-point operations on the
same numbers, so equality is the tolerance -- against the path that evaluates the atmosphere
again (:meth:`NonlinearPlant.local_incidence_deg` of a state), on the coarse Goland GLA wing
of tests/coupling/test_plant_speed.py (M = 6, N = 8, 5-chord wake) in the 20 m design gust
(17.07 m/s), strongly coupled on the fast path, until the gust has reached the lattice.
The compiled passes that replaced numpy expressions in the step (the incidence's geometry,
the net segment circulation, the wake segments' ends) are checked equal to those expressions
bit for bit.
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


@pytest.mark.parametrize("m, n", [(1, 1), (2, 2), (8, 20)])
def test_incidence_axes_are_numpys_expressions(m, n):
    """The local incidence's compiled geometry (chord-mean flow, unit chord, unit normal)
    equals the numpy expressions it replaced bit for bit (the same operations in numpy's
    order), on random lattices and flows spanning six decades."""
    from aeroctrl.coupling.kernels import incidence_axes

    rng = np.random.default_rng(10 * m + n)
    g, rel = rng.normal(size=(2, m + 1, n + 1, 3)) * 10.0 ** rng.uniform(
        -3, 3, size=(2, 1, n + 1, 1))
    v, c_hat, up = incidence_axes(g, rel)
    chord = g[-1] - g[0]
    c_ref = chord / np.linalg.norm(chord, axis=1, keepdims=True)
    up_ref = np.cross(c_ref, np.gradient(g[0], axis=0))
    up_ref /= np.linalg.norm(up_ref, axis=1, keepdims=True)
    assert np.array_equal(v, rel.mean(axis=0))
    assert np.array_equal(c_hat, c_ref)
    assert np.array_equal(up, up_ref)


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


def test_wake_segment_ends_are_the_gathered_vertices(gust_run):
    """The wake segments' ends (one compiled pass) are the fancy-indexed vertices they
    replaced, for the near rows, the far rows and the whole formed wake."""
    plant, states = gust_run
    uv = plant.system.uvlm
    a = states[-1].aero
    ends = uv.wake_seg_ends
    for first, rows in ((0, 2), (3, a.wake_rows), (0, a.wake_rows)):
        p1, p2, g = uv._wake_segments(a.wake, a.wake_gamma, rows, first)
        active = uv._active[(first, rows)]
        assert active.size > 0
        assert np.array_equal(p1, a.wake[ends[active, 0]])
        assert np.array_equal(p2, a.wake[ends[active, 1]])
        assert np.array_equal(g, uv._net(a.wake_gamma, uv.wake_seg_rings[active]))


def test_free_flying_step_incidence_equals_the_reevaluated_incidence():
    """The same in free flight (the coarse SFW of tests/coupling/test_free_flying_plant.py in
    a 10 m, 1 m/s gust: the lattice moves with the A frame, the gust acts at its inertial
    positions): each step's peak incidence is the re-evaluated one, bit for bit."""
    import tomllib

    from aeroctrl.io import SOURCE_ROOT

    raw = tomllib.loads((SOURCE_ROOT / "models" / "swept_flying_wing.toml").read_text())
    raw["aero"].update({"chordwise_panels": 4, "spanwise_panels": 8, "wake_chords": 6.0})
    case = load_case(raw)
    gust = one_minus_cos(1.0, 10.0, lattice=build_aeroelastic(case).lattice)
    plant = NonlinearPlant.from_case(case, PlantSettings(), gust=gust)
    assert plant.system.model.free_flying
    peaks = []
    for _ in range(8):
        plant.step(np.zeros(plant.n_inputs))
        st = plant.state
        peaks.append(float(np.max(np.abs(plant.local_incidence_deg(st)))))
        assert st.output.incidence_deg == peaks[-1]
    assert max(peaks) - min(peaks) > 1e-3  # deg: the gust and the motion move it
