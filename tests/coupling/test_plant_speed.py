"""The fast path of the strongly coupled plant against its exact path.

The fast path (the defaults): ``PlantSettings.fsi_near_wake_rows = 2`` evaluates the velocity
of the wake beyond its first rows once per step instead of on every FSI sub-iteration's
lattice, ``fsi_far_wake_precision = "single"`` evaluates that far wake in single precision and
``fsi_far_wake_interpolation = 1e-3`` interpolates that far wake from a grid of nodes on the
lattice (aeroctrl.aero.far_wake_interp; tested here on and off, with the a-priori node count
and with the adaptive one from two levels below it, ``fsi_far_wake_coarsening = 2``; the
default is 1), ``fsi_predictor =
"extrapolated"`` starts each step's sub-iterations from the loads of the last
three steps extrapolated in time, ``fsi_beam_tangent = "shared"`` starts the beam's Newton of
the later sub-iterations with the first one's matrix.  The exact path (the original
algorithm): ``fsi_near_wake_rows = None`` (every row on every sub-iteration, double
precision), ``fsi_predictor = "previous"`` (the loads of step n) and ``fsi_beam_tangent =
"own"``.  The case is the Goland
gust-load-alleviation wing (models/goland_gla.toml, the full 20 m design gust of 17.07 m/s) at
the coarse size of the strong-coupling tests (M = 6, N = 8, 5-chord wake = 30 wake rows), in
closed loop with a proportional flap law on the root torsion strain, 0.3 s = 138 samples.
"""

from __future__ import annotations

import numpy as np
import pytest

from aeroctrl import load_case
from aeroctrl.beam.model import Loads
from aeroctrl.coupling import NonlinearPlant, PlantSettings

CASE = "models/goland_gla.toml"
COARSE = {"aero.chordwise_panels": 6, "aero.spanwise_panels": 8, "aero.wake_chords": 5.0}
OUTPUTS = ("root_torsion_strain", "root_bending_strain", "tip_displacement_z")
STEPS = 138  # 0.3 s: the gust passes and the first response peaks
GAIN = 3.0  # rad per unit torsion strain (flap peak 0.043 rad, below the 30 deg limit)


EXACT = {"fsi_near_wake_rows": None, "fsi_predictor": "previous",
         "fsi_beam_tangent": "own"}
"""The settings of the exact path (the fast path is the defaults)."""


def _closed_loop(**settings) -> tuple[dict, NonlinearPlant]:
    case = load_case(CASE, COARSE)
    plant = NonlinearPlant.from_case(case, PlantSettings(
        newmark_damping=0.005, outputs=OUTPUTS, **settings))
    run = plant.run(STEPS, inputs=lambda t, y: np.array([-GAIN * y[0]]))
    return run, plant


@pytest.fixture(scope="module")
def runs():
    return {None: _closed_loop(**EXACT),
            8: _closed_loop(fsi_near_wake_rows=8, fsi_far_wake_interpolation=None),
            "interpolated": _closed_loop(fsi_near_wake_rows=8, fsi_far_wake_interpolation=1e-3,
                                         fsi_far_wake_coarsening=0),
            "adaptive": _closed_loop(fsi_near_wake_rows=8, fsi_far_wake_interpolation=1e-3,
                                     fsi_far_wake_coarsening=2),
            "default": _closed_loop(),
            # both at a tight FSI tolerance: their difference is then the frozen rows' own,
            # not that of two iterations stopped at fsi_tolerance = 1e-6
            "interpolated_tight": _closed_loop(fsi_near_wake_rows=8, fsi_tolerance=TIGHT),
            "default_tight": _closed_loop(fsi_tolerance=TIGHT)}


TIGHT = 1e-10
"""The FSI tolerance of the runs compared to 1e-7 (each converged far below that)."""


def test_fast_path_closed_loop_equals_exact_path(runs):
    """Outputs and flap of the fast path, the far wake not interpolated, within 1e-5 of their
    peaks of the exact path (0.1 % is allowed); measured 3.8e-7 (torsion), 7.4e-8 (bending),
    2.8e-8 (tip), flap 3.8e-7 (flap peak 0.043 rad): the level at which two runs converged to
    fsi_tolerance = 1e-6 from different first loads (the extrapolated predictor) may differ."""
    exact, fast = runs[None][0], runs[8][0]
    peak = np.abs(exact["y"]).max(axis=0)
    assert np.all(peak > 0)
    assert 0.02 < np.abs(exact["flaps"]).max() < np.radians(30.0)  # the loop acts, unsaturated
    err = np.abs(fast["y"] - exact["y"]).max(axis=0) / peak
    assert np.all(err < 1e-5), err
    flap_err = np.abs(fast["flaps"] - exact["flaps"]).max() / np.abs(exact["flaps"]).max()
    assert flap_err < 1e-5, flap_err
    assert np.all(fast["fsi_residual"] <= 1e-6)  # the criterion is unchanged


def _assert_within_exact(fast: dict, exact: dict) -> None:
    """Outputs and flap of a run within 1e-5 of their peaks of the exact run; every step's
    FSI residual within fsi_tolerance = 1e-6."""
    peak = np.abs(exact["y"]).max(axis=0)
    err = np.abs(fast["y"] - exact["y"]).max(axis=0) / peak
    assert np.all(err < 1e-5), err
    flap_err = np.abs(fast["flaps"] - exact["flaps"]).max() / np.abs(exact["flaps"]).max()
    assert flap_err < 1e-5, flap_err
    assert np.all(fast["fsi_residual"] <= 1e-6)


def test_interpolated_far_wake_closed_loop_equals_exact_path(runs):
    """With the far wake interpolated on the lattice at tolerance 1e-3
    (``fsi_far_wake_interpolation``, aeroctrl.aero.far_wake_interp), outputs and flap within
    1e-5 of their peaks of the exact path (0.1 % is allowed): the far wake's velocity is a
    fraction of a m/s and its error 1e-3 of that, against a 17 m/s gust; measured 2.6e-6
    (torsion), 6.4e-7 (bending), 6.6e-7 (tip), flap 2.6e-6.  The interpolation proper was
    tried in every step (never the all-direct shortcut) and accepted in at least 90 % of them
    (measured 136 of 138: the check, at half the tolerance, rejected two steps where the
    gust's wake passes the split, 5.1e-4 and 5.9e-4, and every target was evaluated there)."""
    exact, (fast, plant) = runs[None][0], runs["interpolated"]
    _assert_within_exact(fast, exact)
    (interp,) = plant.far_plans.values()
    counts = plant.far_plans.counts()
    assert counts.evaluations == STEPS and counts.all_direct == 0 and counts.skipped == 0
    assert counts.interpolated + counts.fallbacks == STEPS
    assert counts.interpolated >= 0.9 * STEPS, counts
    assert interp.n_nodes + interp.check.size < interp.n_targets


def test_adaptive_node_count_closed_loop_equals_exact_path(runs):
    """The far wake interpolated at tolerance 1e-3 with the adaptive node count (starting two
    spanwise levels below the a-priori count, ``fsi_far_wake_coarsening = 2``; grown on a
    failed check): outputs and flap within 1e-5 of their peaks of the exact path, as with the
    a-priori count (measured 2.3e-6 torsion, 6.7e-7 bending, 4.9e-7 tip, flap 2.3e-6; the
    a-priori count 2.6e-6 / 6.4e-7 / 6.6e-7 / 2.6e-6), every step's FSI converged; each step's
    far wake accepted by the same
    check; each coarse level passed over once at most (this coarse lattice's wake needs the
    a-priori count after the gust: the full-size case stays at level 1 after step 84,
    docs/plant-speed.md)."""
    exact, (fast, plant) = runs[None][0], runs["adaptive"]
    (_, fixed) = runs["interpolated"]
    _assert_within_exact(fast, exact)
    counts = plant.far_plans.counts()
    assert counts.evaluations == STEPS + counts.escalations and counts.skipped == 0
    assert counts.interpolated + counts.fallbacks == STEPS
    assert counts.interpolated >= 0.9 * STEPS, counts
    # the level only grows within a plan: each coarse level failed at most once per plan
    # (measured: both, at steps 61 and 92 here, as the gust's wake passes the split)
    assert 0 < counts.escalations <= 2 * (counts.replans + 1)
    (interp,) = plant.far_plans.values()
    (a_priori,) = fixed.far_plans.values()
    assert interp.points <= a_priori.points


def test_default_near_rows_closed_loop_equals_exact_path(runs):
    """The defaults: 2 near rows re-evaluated on every sub-iteration, rows 3-8 evaluated once
    per step at every target, the rest interpolated.  Outputs and flap within 1e-5 of their
    peaks of the exact path; and, both runs converged to fsi_tolerance = 1e-10 (so that the
    difference is not that of two iterations stopped at 1e-6), within 1e-7 of the 8-near-row
    interpolated run's peaks (freezing rows 3-8 is first order in the lattice's motion
    between sub-iterations, far below the FSI tolerance); measured 2.6e-6 torsion against the
    exact path, 9.2e-9 against 8 near rows (1.2e-8 at fsi_tolerance = 1e-6)."""
    exact, fast = runs[None][0], runs["default"][0]
    near8, tight = runs["interpolated_tight"][0], runs["default_tight"][0]
    peak = np.abs(exact["y"]).max(axis=0)
    assert np.all(np.abs(fast["y"] - exact["y"]).max(axis=0) / peak < 1e-5)
    flap_peak = np.abs(exact["flaps"]).max()
    assert np.abs(fast["flaps"] - exact["flaps"]).max() / flap_peak < 1e-5
    err = np.abs(tight["y"] - near8["y"]).max(axis=0) / peak
    assert np.all(err < 1e-7), err
    assert np.all(fast["fsi_residual"] <= 1e-6)
    assert np.all(tight["fsi_residual"] <= TIGHT) and np.all(near8["fsi_residual"] <= TIGHT)


def test_fast_path_loads_within_the_fsi_tolerance(runs):
    """The interface loads of the last sample of the two paths agree to 1e-5 relative to their
    deviation from the reference (the measure of aeroctrl.coupling.fsi); measured 6.4e-7. Each
    run converged to fsi_tolerance = 1e-6 on its own, so their difference is bounded by the sum
    of two errors that the residual only estimates: the bound is ten tolerances, not one."""
    (_, exact), (_, fast) = runs[None], runs[8]
    space = exact._space
    xe, xf = space.vector(exact.state.aero_loads), space.vector(fast.state.aero_loads)
    rho = space.norm(xf - xe) / space.norm(xe - exact._x_ref)
    assert rho < 1e-5, rho


def test_far_wake_is_exact_for_an_unmoved_lattice():
    """With the same lattice in every evaluation, the split far/near wake gives the exact
    step to round-off (the only approximation is the lattice's motion between evaluations)."""
    case = load_case(CASE, COARSE)
    plant = NonlinearPlant.from_case(case, PlantSettings(newmark_damping=0.005))
    uv = plant.system.uvlm
    st = plant.reference_state.aero
    zeta = st.zeta + 1e-3 * np.random.default_rng(0).standard_normal(st.zeta.shape)
    ref, _ = uv.step(st, zeta, st.zeta_dot)
    first, _, far = uv.step_frozen_far_wake(st, zeta, st.zeta_dot, 4)
    again, _, far2 = uv.step_frozen_far_wake(st, zeta, st.zeta_dot, 4, far)
    assert far2 is far
    for new in (first, again):
        scale = np.abs(ref.gamma).max()
        assert np.abs(new.gamma - ref.gamma).max() < 1e-12 * scale
        f = ref.loads.vertex_forces
        assert np.abs(new.loads.vertex_forces - f).max() < 1e-10 * np.abs(f).max()


def test_near_wake_rows_validated():
    for bad in (0, -1, 2.5, True):
        with pytest.raises(ValueError, match="fsi_near_wake_rows"):
            PlantSettings(fsi_near_wake_rows=bad)


def test_refined_solve_with_a_nearby_factorisation_is_exact():
    """A later sub-iteration solves its own AIC's system with the first one's LU by iterative
    refinement: the same circulation and forces as a fresh factorisation, to round-off."""
    import copy
    from dataclasses import replace

    case = load_case(CASE, COARSE)
    plant = NonlinearPlant.from_case(case, PlantSettings(newmark_damping=0.005))
    uv = plant.system.uvlm
    # the fresh reference on its own copy: a UVLM reuses the factorisation of a lattice it has
    # already factorised (a rigid image of it), which would bypass the refinement tested here
    uv_fresh = copy.deepcopy(uv)
    st = plant.reference_state.aero
    rng = np.random.default_rng(1)
    z1 = st.zeta + 1e-3 * rng.standard_normal(st.zeta.shape)
    z2 = z1 + 1e-4 * rng.standard_normal(st.zeta.shape)  # the next sub-iteration's lattice
    _, _, far1 = uv.step_frozen_far_wake(st, z1, st.zeta_dot, 4)
    _, _, far2 = uv_fresh.step_frozen_far_wake(st, z2, st.zeta_dot, 4)  # far wake on z2 itself
    assert far1.factor is not None
    ref, _, _ = uv_fresh.step_frozen_far_wake(st, z2, st.zeta_dot, 4,
                                              replace(far2, factor=None))
    new, factor, _ = uv.step_frozen_far_wake(st, z2, st.zeta_dot, 4,
                                             replace(far2, factor=far1.factor))
    assert factor is far1.factor  # refined, not refactorised
    assert np.abs(new.gamma - ref.gamma).max() < 1e-12 * np.abs(ref.gamma).max()
    f = ref.loads.vertex_forces
    assert np.abs(new.loads.vertex_forces - f).max() < 1e-10 * np.abs(f).max()


def test_fast_path_settings_are_the_defaults_and_validated():
    s = PlantSettings()
    assert (s.fsi_near_wake_rows, s.fsi_far_wake_precision, s.fsi_far_wake_interpolation,
            s.fsi_far_wake_interpolation_rows, s.fsi_predictor, s.fsi_beam_tangent) == (
        2, "single", 1e-3, 8, "extrapolated", "shared")
    for key in ("fsi_far_wake_precision", "fsi_predictor", "fsi_beam_tangent"):
        with pytest.raises(ValueError, match=key):
            PlantSettings(**{key: "quadruple"})


def test_single_precision_far_wake_within_its_bound_of_double():
    """The far wake's velocity on the lattice in single precision against double (a lattice
    1e-3 m off the reference, the developed reference wake with a random circulation): the
    circulation and forces of the step agree to 1e-5 relative, the velocity bound of
    induced_velocity_single being ~5e-5 of the absolute-strength speed (far below the wake's
    own share of the lattice's velocity); measured 3.1e-7 (velocity), 1.6e-7 (circulation),
    9.4e-8 (forces)."""
    case = load_case(CASE, COARSE)
    plant = NonlinearPlant.from_case(case, PlantSettings(newmark_damping=0.005))
    uv = plant.system.uvlm
    st = plant.reference_state.aero
    rng = np.random.default_rng(2)
    st = type(st)(**{**st.__dict__, "wake_gamma": rng.normal(0.0, 5.0, st.wake_gamma.shape)})
    zeta = st.zeta + 1e-3 * rng.standard_normal(st.zeta.shape)
    double, _, fd = uv.step_frozen_far_wake(st, zeta, st.zeta_dot, 4)
    single, _, fs = uv.step_frozen_far_wake(st, zeta, st.zeta_dot, 4, single=True)
    du = np.abs(fs.velocity - fd.velocity).max()
    assert 0.0 < du < 1e-5 * np.abs(fd.velocity).max(), du
    assert np.abs(single.gamma - double.gamma).max() < 1e-5 * np.abs(double.gamma).max()
    f = double.loads.vertex_forces
    assert np.abs(single.loads.vertex_forces - f).max() < 1e-5 * np.abs(f).max()


def test_predictor_extrapolates_consecutive_steps_only():
    """The first interface loads of a step: the quadratic through the loads of steps n-2, n-1,
    n (exact for loads quadratic in time, to round-off), linear after two steps, the loads of
    step n after a reset or with ``fsi_predictor = "previous"``."""
    from dataclasses import replace

    case = load_case(CASE, COARSE)
    plant = NonlinearPlant.from_case(case, PlantSettings(newmark_damping=0.005))
    sp = plant._space
    s0 = plant.reference_state
    n = sp.vector(s0.aero_loads).size
    a, b, c = np.random.default_rng(4).standard_normal((3, n))

    def q(k):  # loads quadratic in the step number
        return a + b * k + c * k**2

    states = [replace(s0, step=k, aero_loads=sp.loads(q(k))) for k in (5, 6, 7)]
    plant._recent.extend(states)
    x = sp.vector(plant._predictor(states[-1]))
    assert np.abs(x - q(8)).max() < 1e-12 * np.abs(q(8)).max()
    plant._recent.popleft()  # two consecutive steps: linear
    x = sp.vector(plant._predictor(states[-1]))
    assert np.abs(x - (2 * q(7) - q(6))).max() < 1e-12 * np.abs(q(8)).max()
    gap = replace(s0, step=3, aero_loads=sp.loads(q(3)))  # not consecutive: step n's loads
    plant._recent.clear()
    plant._recent.extend([gap, states[-1]])
    assert plant._predictor(states[-1]) is states[-1].aero_loads
    plant.reset()
    assert plant._predictor(plant.state) is plant.state.aero_loads
    prev = NonlinearPlant.from_case(case, PlantSettings(newmark_damping=0.005,
                                                        fsi_predictor="previous"))
    prev._recent.extend(states)
    assert isinstance(prev._predictor(states[-1]), Loads)
    assert prev._predictor(states[-1]) is states[-1].aero_loads


def test_extrapolated_start_that_fails_is_retried_from_the_previous_loads(monkeypatch):
    """A step whose extrapolated first loads make the FSI iteration fail is solved again from
    the loads of step n: the same state as a plant that starts every step from them (to the FSI
    tolerance's level, 1e-5 of the peak), not an error."""
    from aeroctrl.coupling import plant as plant_module
    from aeroctrl.errors import ConvergenceError

    case = load_case(CASE, COARSE)
    settings = PlantSettings(newmark_damping=0.005, outputs=OUTPUTS)
    ref = NonlinearPlant.from_case(case, PlantSettings(
        newmark_damping=0.005, outputs=OUTPUTS, fsi_predictor="previous"))
    plant = NonlinearPlant.from_case(case, settings)
    solve = plant_module.solve_step
    failed = []

    def failing(evaluate, x0, *args):
        if not failed and len(plant._recent) == 3 and x0 is not plant.state.aero_loads:
            failed.append(x0)
            raise ConvergenceError("injected", [1.0])
        return solve(evaluate, x0, *args)

    monkeypatch.setattr(plant_module, "solve_step", failing)
    u = np.array([0.01])
    y_ref = np.array([ref.step(u) for _ in range(6)])
    y = np.array([plant.step(u) for _ in range(6)])
    assert failed  # the extrapolated start was tried, failed and retried
    assert np.abs(y - y_ref).max() <= 1e-5 * np.abs(y_ref).max()
