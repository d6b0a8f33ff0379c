"""The far wake's velocity interpolated on the lattice (aeroctrl.aero.far_wake_interp) against
the exact Biot-Savart kernel.

Case: the Goland GLA wing at the coarse size of the plant tests (M = 6, N = 8, 5-chord wake =
30 rows), the wake beyond its first 8 rows (``d`` = 1.3 chords behind the trailing edge) after
60 steps into the design gust with a 0.03 rad flap, on the lattice at rest and with its flap
deflected.  The tolerance is
the user's: the accepted velocity must be within it (relative to the far wake's largest speed)
at every target, not only at the check targets; the interpolant's exactness for polynomials is
checked to round-off (1e-12) on the flat, uniformly spaced reference lattice, where the node map
is affine.  Singular fields (vortex lines and sheets near, above and behind the lattice) on
the full-size Goland lattice, a two-surface lattice and the swept flying wing check that
an accepted interpolation is within the tolerance at EVERY target (not only at the check
targets), and that it falls back to every target when it cannot be.  The adaptive node count
(coarser spanwise levels tried first, grown on a failed check): the same sweep at the coarser
levels, and the plans' growth on the coarse plant's far wake compared with the level it ends
at, built directly (bit-identical: the same nodes and the same kernel calls).
"""

from __future__ import annotations

import numpy as np
import pytest

from aeroctrl import load_case
from aeroctrl.aero.far_wake_interp import (
    CHECK_MARGIN,
    MAX_COARSENING,
    MAX_FAILED_CHECKS,
    FarWakeInterpolation,
    FarWakePlans,
    SurfacePlan,
    _kinks,
    box_distance,
    check_coarsening,
    check_interpolation_tolerance,
    coarser,
    lagrange_weights,
    lobatto,
    wake_distance,
)
from aeroctrl.aero.kernels import induced_velocity
from aeroctrl.coupling import NonlinearPlant, PlantSettings
from aeroctrl.lattice import Lattice, SurfaceGrid, build_lattice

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
    _, _, targets = uv._glue.geometry(zeta)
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
    _, _, targets = uv._glue.geometry(zeta)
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
    assert err is None or err <= CHECK_MARGIN * tol or fi.fallbacks == 1  # None: all direct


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
    assert err > CHECK_MARGIN * 1e-6 and fi.fallbacks == 1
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


def _targets(lat, zeta):
    ops = lat.operators
    return np.concatenate([ops.centre @ zeta, ops.midpoint @ zeta])


def _lines(zeta, chord):
    """Singular fields around a lattice: ``(p1, p2, gamma)`` of spanwise vortex lines 0.15-0.9
    chord above its leading edge, mid-chord, trailing edge and 0.3 chord behind it, and
    streamwise lines (tip-vortex like) from the leading edge at root, mid-span and tip."""
    x0, y0, y1 = zeta[:, 0].min(), zeta[:, 1].min(), zeta[:, 1].max()
    z = zeta[:, 2].mean()
    for h in (0.15, 0.4, 0.9):
        for fx in (0.0, 0.5, 1.0, 1.3):
            ys = np.linspace(y0 - 1.0, y1 + 1.0, 80)
            yield np.stack([np.full_like(ys, x0 + fx * chord), ys, np.full_like(ys, z + h * chord)],
                           axis=1)
        for fy in (0.0, 0.5, 1.0):
            xs = np.linspace(x0, x0 + 30.0, 80)
            yield np.stack([xs, np.full_like(xs, y0 + fy * (y1 - y0)),
                            np.full_like(xs, z + h * chord)], axis=1)


def _sweep(lat, tols, level=0):
    """Every accepted interpolation (at spanwise coarsening ``level``) within the tolerance at
    every target; a rejected one gives the direct values.  Returns (accepted, fell back)."""
    zeta = lat.vertices
    targets = _targets(lat, zeta)
    chord = float(np.ptp(lat.vertices[:lat.surfaces[0].vertices, 0]))
    accepted = fell = 0
    for pts in _lines(zeta, chord):
        p1, p2 = pts[:-1], pts[1:]
        g = np.ones(len(p1))
        d = wake_distance(targets, p1, p2)
        ev = lambda p: induced_velocity(p, p1, p2, g, 1e-6)  # noqa: B023, E731
        exact = ev(targets)
        for tol in tols:
            fi = FarWakeInterpolation(lat, tol, d, level=level)
            u, err = fi.velocity(zeta, targets, ev)
            if err is None:  # every target direct: nothing interpolated
                assert np.array_equal(u, exact)
                continue
            if fi.fallbacks:
                assert np.array_equal(u, exact)
                fell += 1
                continue
            true = np.abs(u - exact).max() / np.abs(exact).max()
            assert true <= tol, (tol, d, err, true)
            accepted += 1
    return accepted, fell


def test_singular_fields_within_tolerance_wherever_accepted():
    """Full-size Goland lattice (M = 8, N = 20), vortex lines near and above it: the
    reviewer's cases (a line 0.9 chord above mid-chord at 1e-3, 0.4 chord above the leading
    and trailing edges at 3e-3) were accepted 1.15-1.23 times over the tolerance by the old
    edge-only check.  Here every accepted velocity is within its tolerance at every target
    (measured: at most 0.6 of it), and most cases are accepted (the check is not simply
    rejecting everything)."""
    lat, _ = build_lattice(load_case(CASE))
    accepted, fell = _sweep(lat, (3e-2, 1e-2, 3e-3, 1e-3))
    assert accepted >= 30, (accepted, fell)  # measured 35 accepted, 17 fell back


@pytest.mark.parametrize(("level", "least"), [(1, 20), (2, 12), (3, 10), (4, 5)])
def test_coarser_levels_within_tolerance_wherever_accepted(level, least):
    """The same sweep with the spanwise degree per block (2/3)^level of the a-priori one
    (levels 1-4, every level PlantSettings accepts; at d = 2 m 6 x 16 nodes at level 0, then
    6 x 11, 6 x 8, 6 x 6, 6 x 4),
    the check unchanged: every accepted velocity within its tolerance at every target
    (measured: at most 0.42, 0.42, 0.44, 0.31 of it; the true error at most 1.03, 1.07, 1.19,
    1.19 times the check's, under the 1 / CHECK_MARGIN = 2 the margin covers), fewer accepted
    (measured 24, 16, 12 and 6 of 59-66 tried)."""
    lat, _ = build_lattice(load_case(CASE))
    accepted, fell = _sweep(lat, (3e-2, 1e-2, 3e-3, 1e-3), level)
    assert accepted >= least, (accepted, fell)


def test_coarser_plan_reduces_the_spanwise_degree_only():
    """coarser(): the spanwise degree per block times (2/3)^level rounded up, at least 3
    points per block; the chordwise count and the block edges kept; level 0 the plan itself."""
    plan = SurfacePlan(6, 2, 18, (0.0, 10.0, 20.0))
    assert coarser(plan, 0) == plan
    assert [coarser(plan, k).per_block for k in range(1, 6)] == [13, 9, 7, 5, 4]
    assert coarser(SurfacePlan(4, 1, 3, (0.0, 8.0)), 3).per_block == 3
    c = coarser(plan, 2)
    assert (c.chordwise, c.blocks, c.edges) == (plan.chordwise, plan.blocks, plan.edges)


def test_plans_grow_the_node_count_on_a_failed_check(setup):
    """FarWakePlans with coarsening 4 on the coarse plant's far wake at tolerance 1e-3: the
    levels whose check fails are passed in the same call (counted in escalations) and the
    velocity is the one of the level it stops at, built directly (bit-identical); the next
    call starts from that level.  A field no level follows (a spanwise ripple): every level
    fails, then every target is evaluated (one fallback per call)."""
    plant, uv, wake, wg, rows = setup
    zeta = plant.state.aero.zeta
    targets, f1, f2, fg = _far(uv, wake, wg, rows, zeta)
    cut = uv.settings.cutoff
    tol = 1e-3

    def segments(first, last):
        return f1, f2, fg

    def evaluate(first, last, p):
        return induced_velocity(p, f1, f2, fg, cut)

    plans = FarWakePlans(uv.lattice)
    u, err = plans.velocity(zeta, targets, rows, NEAR, (tol, NEAR, MAX_COARSENING), segments,
                            evaluate)
    (fi,) = plans.values()
    c = plans.counts()
    # measured: levels 4 and 3 (5 x 4, 5 x 5 nodes) fail at 15 and 1.25 times the tolerance,
    # level 2 (5 x 7) passes at 0.21 of it
    assert fi.level < MAX_COARSENING
    assert c.escalations == MAX_COARSENING - fi.level and c.interpolated == 1
    assert c.fallbacks == 0 and err <= CHECK_MARGIN * tol
    d = fi.distance
    ref = FarWakeInterpolation(uv.lattice, tol, d, level=fi.level)
    u_ref, err_ref = ref.velocity(zeta, targets, lambda p: evaluate(0, 0, p))
    assert np.array_equal(u, u_ref) and err == err_ref
    coarse = FarWakeInterpolation(uv.lattice, tol, d, level=fi.level + 1)
    assert coarse.n_nodes < fi.n_nodes
    _, err_coarse = coarse.velocity(zeta, targets, lambda p: evaluate(0, 0, p))
    assert err_coarse > CHECK_MARGIN * tol  # the level passed over did fail its check
    plans.velocity(zeta, targets, rows, NEAR, (tol, NEAR, MAX_COARSENING), segments, evaluate)
    assert plans.counts().escalations == c.escalations  # started at the level reached
    scale = np.abs(evaluate(0, 0, targets)).max()

    def rippled(first, last, p):
        return evaluate(first, last, p) + 0.01 * scale * np.sin(31.4 * p[:, 1:2])

    bad = FarWakePlans(uv.lattice)
    u, _ = bad.velocity(zeta, targets, rows, NEAR, (1e-3, NEAR, 2), segments, rippled)
    assert np.array_equal(u, rippled(0, 0, targets))
    c = bad.counts()
    assert (c.escalations, c.fallbacks, c.interpolated) == (2, 1, 0)
    assert bad.values()[0].level == 0


@pytest.mark.parametrize("bad", [-1, MAX_COARSENING + 1, 1.0, True, "2", None])
def test_coarsening_validated(bad):
    with pytest.raises(ValueError, match="fsi_far_wake_coarsening = .*allowed values are "
                                         "integers 0 .. 4"):
        PlantSettings(fsi_far_wake_coarsening=bad)
    with pytest.raises(ValueError, match="allowed values are integers"):
        check_coarsening(bad, "coarsening")


def test_two_surfaces_within_tolerance_wherever_accepted():
    """Two surfaces (the coarse Goland wing and a copy of it 3 m behind and 0.5 m above, as a
    tail): each surface interpolated on its own nodes, every accepted velocity within the
    tolerance at every target of both."""
    lat, _ = build_lattice(load_case(CASE, COARSE))
    (s,) = lat.surfaces
    second = SurfaceGrid("tail", s.m, s.n, s.vertices, s.rings)
    two = Lattice(np.concatenate([lat.vertices, lat.vertices + [3.0, 0.0, 0.5]]), (s, second))
    accepted, fell = _sweep(two, (1e-2, 1e-3))
    assert accepted >= 3, (accepted, fell)  # measured 4 accepted, 3 fell back


def test_swept_flying_wing_interpolation_accepted():
    """The swept flying wing (full size, M = 8, N = 2 x 20; mirrored: one surface with a
    chevron at the root): the root column is a kink and a block edge, so no target leaves the
    interpolant, and a far wake 1.72 m behind its trailing edge (a sheet of trailing lines) is
    interpolated, accepted and within the tolerance at every target.  (Before, one block
    spanned the chevron: 928 of the 1008 targets were evaluated directly and every check
    failed.)"""
    lat, _ = build_lattice(load_case("models/swept_flying_wing.toml"))
    (s,) = lat.surfaces
    grid = lat.vertices.reshape(s.m + 1, s.n + 1, 3)
    assert s.n // 2 in _kinks(grid)
    zeta = lat.vertices
    targets = _targets(lat, zeta)
    te = grid[-1]
    y = te[:, 1]
    g = np.sqrt(np.maximum(1.0 - (y / np.abs(y).max()) ** 2, 0.0)) + 0.1
    a, b = te + [1.72, 0.0, 0.0], te + [31.72, 0.0, 0.0]
    gam = np.concatenate([[0.0], g[:-1]]) - np.concatenate([g[1:], [0.0]])
    p1 = np.concatenate([a, a[:-1]])
    p2 = np.concatenate([b, a[1:]])
    gam = np.concatenate([gam, g[:-1]])
    ev = lambda p: induced_velocity(p, p1, p2, gam, 1e-6)  # noqa: E731
    exact = ev(targets)
    for tol in (1e-2, 1e-3):
        fi = FarWakeInterpolation(lat, tol, wake_distance(targets, p1, p2))
        u, err = fi.velocity(zeta, targets, ev)
        assert err is not None and fi.fallbacks == 0, (tol, err, fi.last_direct)
        assert fi.last_direct == fi.check.size  # no target off the interpolant
        assert np.abs(u - exact).max() / np.abs(exact).max() <= tol


def test_plans_replan_when_closer_and_stop_after_failed_checks(setup):
    """FarWakePlans: planned again when the far wake's distance shrinks by more than a fifth
    (counted in replans); after MAX_FAILED_CHECKS consecutive failed checks the interpolation
    is no longer tried (counted in skipped), the velocity still the direct one."""
    plant, uv, wake, wg, rows = setup
    zeta = plant.reference_state.aero.zeta
    targets, f1, f2, fg = _far(uv, wake, wg, rows, zeta)
    cut = uv.settings.cutoff
    exact = induced_velocity(targets, f1, f2, fg, cut)
    plans = FarWakePlans(uv.lattice)
    shift = [0.0]

    def segments(first, last):
        return f1 + shift[0], f2 + shift[0], fg

    def evaluate(first, last, p):
        return induced_velocity(p - shift[0], f1, f2, fg, cut)

    u, err = plans.velocity(zeta, targets, rows, NEAR, (1e-3, NEAR), segments, evaluate)
    assert err is not None and np.abs(u - exact).max() <= 1e-3 * np.abs(exact).max()
    (first,) = plans.values()
    d0 = first.distance
    shift[0] = np.array([-0.5 * d0, 0.0, 0.0])  # the far wake half its distance closer
    plans.velocity(zeta, targets, rows, NEAR, (1e-3, NEAR), segments, evaluate)
    (second,) = plans.values()
    assert second is not first and second.distance < 0.8 * d0
    assert plans.counts().replans == 1 and second.n_nodes > first.n_nodes
    # a field no polynomial of the plan's degree follows (a spanwise ripple of 1 % of the
    # speed, wavelength 0.2 m): every check fails, then no more tries
    shift[0] = 0.0
    scale = np.abs(exact).max()

    def rippled(first, last, p):
        return evaluate(first, last, p) + 0.01 * scale * np.sin(31.4 * p[:, 1:2])

    bad = FarWakePlans(uv.lattice)
    calls = MAX_FAILED_CHECKS + 2
    for _ in range(calls):
        u, err = bad.velocity(zeta, targets, rows, NEAR, (1e-3, NEAR), segments, rippled)
        assert np.array_equal(u, rippled(0, 0, targets))
    c = bad.counts()
    assert c.all_direct == 0 and c.interpolated == 0
    assert c.fallbacks == MAX_FAILED_CHECKS and c.skipped == calls - MAX_FAILED_CHECKS


@pytest.mark.parametrize("good", [np.float32(1e-3), np.float64(1e-3), 1e-3, np.int64(0) + 0.05])
def test_numpy_reals_accepted(good):
    check_interpolation_tolerance(good, "tol")
    PlantSettings(fsi_far_wake_interpolation=good)


@pytest.mark.parametrize("bad", [np.nan, np.inf, np.float32(0.5), np.bool_(True), 1j])
def test_non_real_or_out_of_range_refused(bad):
    with pytest.raises(ValueError, match="tol = .*allowed values are None"):
        check_interpolation_tolerance(bad, "tol")


def test_box_distance_is_the_numpy_formula():
    """box_distance (one compiled pass): bit-identical to the numpy expression it replaced,
    on points around, beyond and inside a box (distance 0); no points: inf."""
    rng = np.random.default_rng(3)
    targets = rng.uniform(-1.0, 1.0, (50, 3)) * [2.0, 10.0, 0.3]
    p1 = rng.uniform(-4.0, 30.0, (400, 3))
    p2 = p1 + rng.normal(0.0, 0.5, (400, 3))
    lo, hi = targets.min(axis=0), targets.max(axis=0)

    def reference(a, b):
        out = np.inf
        for p in (a, b):
            gap = np.maximum(np.maximum(lo - p, p - hi), 0.0)
            out = min(out, float(np.sqrt((gap * gap).sum(axis=1)).min(initial=np.inf)))
        return out

    assert box_distance(targets, p1, p2) == reference(p1, p2) > 0
    assert box_distance(targets, p1[p1[:, 0] > 3.0], p2[p1[:, 0] > 3.0]) == reference(
        p1[p1[:, 0] > 3.0], p2[p1[:, 0] > 3.0])
    assert box_distance(targets, targets[:3], targets[3:6]) == 0.0
    assert box_distance(targets, np.zeros((0, 3)), np.zeros((0, 3))) == np.inf
    # no target: no box (numpy's min raised; the compiled pass would read past the array)
    with pytest.raises(ValueError, match=r"^box_distance: targets of shape \(0, 3\): allowed "
                                         r"shape is \(T, 3\), T >= 1$"):
        box_distance(np.zeros((0, 3)), p1, p2)
    with pytest.raises(ValueError, match=r"^box_distance: p1 \(400, 3\) and p2 \(400, 2\)"):
        box_distance(targets, p1, p2[:, :2])


def test_targets_of_another_shape_are_one_clear_error(setup):
    """The compiled direct-target pass indexes without bounds checks: targets that are not the
    plan's lattice targets (too few, too many) raise one clear error instead of reading or
    writing outside the arrays."""
    plant, uv, *_ = setup
    zeta = plant.state.aero.zeta
    _, _, targets = uv._glue.geometry(zeta)
    fi = FarWakeInterpolation(uv.lattice, 1e-3, 2.4)

    def evaluate(pts):
        return np.zeros_like(pts)

    for bad in (targets[:10], np.concatenate([targets, targets])):
        with pytest.raises(ValueError, match="the plan's lattice targets"):
            fi.velocity(zeta, bad, evaluate)
    out, _ = fi.velocity(zeta, targets, evaluate)
    assert out.shape == targets.shape and not out.any()
