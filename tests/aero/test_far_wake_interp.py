"""The far wake's velocity interpolated on the lattice (aeroctrl.aero.far_wake_interp) against
the exact Biot-Savart kernel.

Case: the Goland GLA wing at the coarse size of the plant tests (M = 6, N = 8, 5-chord wake =
30 rows), the wake beyond its first 8 rows (``d`` = 1.3 chords behind the trailing edge) after
60 steps into the design gust with a 0.03 rad flap, on the lattice at rest and with its flap
deflected.  The tolerance is
the user's: the accepted velocity must be within it (relative to the far wake's largest speed)
at every target, not only at the check targets; the interpolant's exactness for polynomials is
checked to round-off (1e-12) on the flat, uniformly spaced reference lattice, where the node map
is affine.
"""

from __future__ import annotations

import numpy as np
import pytest

from aeroctrl import load_case
from aeroctrl.aero.far_wake_interp import (
    FarWakeInterpolation,
    lagrange_weights,
    lobatto,
    wake_distance,
)
from aeroctrl.aero.kernels import induced_velocity
from aeroctrl.coupling import NonlinearPlant, PlantSettings

CASE = "models/goland_gla.toml"
COARSE = {"aero.chordwise_panels": 6, "aero.spanwise_panels": 8, "aero.wake_chords": 5.0}
NEAR = 8
STEPS = 60  # 0.1 s: the gust's front has passed the wing and the wake carries its response


@pytest.fixture(scope="module")
def setup():
    case = load_case(CASE, COARSE)
    plant = NonlinearPlant.from_case(case, PlantSettings(newmark_damping=0.005))
    for _ in range(STEPS):  # into the design gust, the flap moving
        plant.step(np.array([0.03]))
    uv = plant.system.uvlm
    wake, wg, rows = uv.convect_wake(plant.state.aero)
    return plant, uv, wake, wg, rows


def _far(uv, wake, wg, rows, zeta):
    w = wake.copy()
    w[uv.wake_first_vertices] = zeta[uv.te_vertices]
    f1, f2, fg = uv._wake_segments(w, wg, rows, NEAR + 1)
    _, _, targets, _ = uv._glue.geometry(zeta)
    return targets, f1, f2, fg


def test_lagrange_weights_reproduce_polynomials():
    """Lobatto points and barycentric weights: a degree n - 1 polynomial exactly (1e-12),
    at the nodes the unit basis."""
    x = lobatto(7, 0.0, 8.0)
    t = np.linspace(-0.5, 8.5, 41)
    w = lagrange_weights(x, t)
    f = lambda s: 1.0 - 2.0 * s + 0.3 * s**3 - 0.01 * s**6  # noqa: E731
    assert np.abs(w @ f(x) - f(t)).max() < 1e-12 * np.abs(f(t)).max()
    assert np.array_equal(lagrange_weights(x, x), np.eye(x.size))


def test_interpolation_is_exact_for_polynomial_fields(setup):
    """On the flat reference lattice (uniform spacing: the node map is affine in (xi, eta)) a
    field polynomial in x and y below the node counts' degrees is reproduced at every target
    to round-off."""
    plant, uv, *_ = setup
    zeta = plant.reference_state.aero.zeta
    _, _, targets, _ = uv._glue.geometry(zeta)
    fi = FarWakeInterpolation(uv.lattice, 1e-3, 2.4)
    p = fi.plans[0]
    x, y = zeta[:, 0].mean(), zeta[:, 1].mean()

    def field(pts):
        a, b = pts[:, 0] - x, pts[:, 1] - y
        return np.stack([a ** (p.chordwise - 1), b ** (p.per_block - 1) * a, a * b + 1.0],
                        axis=1)

    u = fi.interpolate(field(fi.nodes(zeta)))
    ref = field(targets)
    assert np.abs(u - ref).max() < 1e-12 * np.abs(ref).max()


@pytest.mark.parametrize("flap", [0.0, 0.05])
@pytest.mark.parametrize("tol", [1e-2, 1e-3, 1e-4])
def test_accepted_velocity_within_tolerance_at_every_target(setup, flap, tol):
    """The velocity returned (interpolated where the check passed, direct where the lattice
    leaves its interpolant or the check failed) is within the tolerance of the exact kernel at
    every target, with the lattice at rest and its flap at 0.05 rad (its kink)."""
    plant, uv, wake, wg, rows = setup
    zeta, _ = plant.system.interface.lattice_kinematics(plant.state.beam,
                                                        np.array([flap]), np.zeros(1))
    targets, f1, f2, fg = _far(uv, wake, wg, rows, zeta)
    cut = uv.settings.cutoff
    exact = induced_velocity(targets, f1, f2, fg, cut)
    fi = FarWakeInterpolation(uv.lattice, tol, wake_distance(targets, f1, f2))
    u, err = fi.velocity(zeta, targets, lambda p: induced_velocity(p, f1, f2, fg, cut))
    true = np.abs(u - exact).max() / np.abs(exact).max()
    assert true <= tol, (true, err)
    assert err <= tol or fi.fallbacks == 1


def test_failed_check_falls_back_to_every_target(setup):
    """Too few nodes for the tolerance (planned for a distance 50 times too large): the check
    on the edges fails and the far wake is evaluated at every target -- the direct values.  (The
    flat reference lattice: it follows its interpolant exactly, so no target is direct.)"""
    plant, uv, wake, wg, rows = setup
    zeta = plant.reference_state.aero.zeta
    targets, f1, f2, fg = _far(uv, wake, wg, rows, zeta)
    cut = uv.settings.cutoff
    d = wake_distance(targets, f1, f2)
    fi = FarWakeInterpolation(uv.lattice, 1e-6, 50.0 * d)
    assert fi.points < targets.shape[0]
    u, err = fi.velocity(zeta, targets, lambda p: induced_velocity(p, f1, f2, fg, cut))
    assert err > 1e-6 and fi.fallbacks == 1
    assert np.array_equal(u, induced_velocity(targets, f1, f2, fg, cut))


def test_node_counts_follow_the_tolerance(setup):
    """More nodes for a tighter tolerance; the distance to the far wake is the nearest far
    segment's (about 8 rows = 1.3 chords behind the trailing edge at this size)."""
    plant, uv, wake, wg, rows = setup
    zeta = plant.state.aero.zeta
    targets, f1, f2, _ = _far(uv, wake, wg, rows, zeta)
    d = wake_distance(targets, f1, f2)
    chord = 1.8288
    assert 1.2 * chord < d < 1.5 * chord
    counts = [FarWakeInterpolation(uv.lattice, t, d).n_nodes for t in (1e-2, 1e-3, 1e-4)]
    assert counts[0] < counts[1] < counts[2]


@pytest.mark.parametrize("bad", [0, -1e-3, 0.5, True, "1e-3"])
def test_interpolation_tolerance_validated(setup, bad):
    with pytest.raises(ValueError, match="fsi_far_wake_interpolation"):
        PlantSettings(fsi_far_wake_interpolation=bad)
    plant, uv, *_ = setup
    st = plant.reference_state.aero
    with pytest.raises(ValueError, match="interpolation"):
        uv.step_frozen_far_wake(st, st.zeta, st.zeta_dot, NEAR, interpolation=bad)


@pytest.mark.parametrize("bad", [0, -2, 2.5, True])
def test_interpolation_rows_validated(bad):
    with pytest.raises(ValueError, match="fsi_far_wake_interpolation_rows"):
        PlantSettings(fsi_far_wake_interpolation_rows=bad)
