"""The AIC factorisation reused across the steps of the strongly coupled fast path
(``PlantSettings.fsi_aic_reuse``): a step's first sub-iteration solves its own AIC's system by
iterative refinement with the factorisation an earlier step used, to the same round-off level
as the later sub-iterations (``REFINE_TOLERANCE = 1e-13`` of the circulation), and factorises
anew when that takes more than the allowed corrections.

Checked: the refinement's direct LAPACK solve equals ``scipy.linalg.lu_solve`` bit for bit; a
first evaluation refined with an earlier lattice's factorisation gives the fresh solve's
circulation and forces to round-off and hands that factorisation on to the step's later
sub-iterations; a factorisation too far off (or no corrections allowed) falls back to a new
one with the same result; on the coarse Goland GLA closed loop, where the reused
factorisation is kept in its own state field (``aic_reuse``, never the state's ``factor``), the
outputs with reuse equal those without to round-off, the exact path is unaffected, and the
validation of the setting.
"""

from __future__ import annotations

import copy
import dataclasses

import numpy as np
import pytest
import scipy.linalg as sla

from aeroctrl import load_case
from aeroctrl.aero import step_kernels
from aeroctrl.coupling import NonlinearPlant, PlantSettings

CASE = "models/goland_gla.toml"
COARSE = {"aero.chordwise_panels": 6, "aero.spanwise_panels": 8, "aero.wake_chords": 5.0}
OUTPUTS = ("root_torsion_strain", "root_bending_strain", "tip_displacement_z")
GAIN = 3.0  # rad per unit torsion strain: the proportional flap law of test_plant_speed.py
STEPS = 60


def test_refinement_triangular_solve_is_lu_solve_bit_for_bit():
    """``step_kernels._getrs`` is the LAPACK call ``scipy.linalg.lu_solve`` makes (``dgetrs``,
    no transpose): the same bits on a random system."""
    rng = np.random.default_rng(3)
    a = rng.standard_normal((57, 57)) + 10.0 * np.eye(57)
    b = rng.standard_normal(57)
    lu, piv = sla.lu_factor(a)
    assert np.array_equal(step_kernels._getrs(lu, piv, b),
                          sla.lu_solve((lu, piv), b, check_finite=False))


def _lattices():
    case = load_case(CASE, COARSE)
    plant = NonlinearPlant.from_case(case, PlantSettings(newmark_damping=0.005))
    uv = plant.system.uvlm
    st = plant.reference_state.aero
    rng = np.random.default_rng(1)
    z1 = st.zeta + 1e-3 * rng.standard_normal(st.zeta.shape)  # an earlier step's lattice
    z2 = z1 + 1e-4 * rng.standard_normal(st.zeta.shape)  # this step's first lattice
    return uv, st, z1, z2


def test_first_evaluation_refined_with_an_earlier_factorisation_is_exact():
    """The first evaluation of a step (``far = None``) with an earlier lattice's factorisation:
    the circulation of a fresh factorisation to 1e-12 of its largest value and the vertex
    forces to 1e-10 of theirs (the refinement stops at 1e-13 of the circulation; the forces
    are quadratic in it and add the wake's velocity, hence the looser bound), that
    factorisation returned and kept in the step's far wake for its later sub-iterations."""
    uv, st, z1, z2 = _lattices()
    # the fresh reference on its own copy: a UVLM reuses the factorisation of a lattice it has
    # already factorised (a rigid image of it), which would bypass the refinement
    uv_fresh = copy.deepcopy(uv)
    _, earlier, _ = uv.step_frozen_far_wake(st, z1, st.zeta_dot, 4)
    ref, fresh, _ = uv_fresh.step_frozen_far_wake(st, z2, st.zeta_dot, 4)
    new, factor, far = uv.step_frozen_far_wake(st, z2, st.zeta_dot, 4, reuse=earlier,
                                               reuse_iterations=step_kernels.REFINE_ITERATIONS)
    assert factor is earlier and far.factor is earlier  # refined, not refactorised
    assert fresh is not earlier
    assert np.abs(new.gamma - ref.gamma).max() < 1e-12 * np.abs(ref.gamma).max()
    f = ref.loads.vertex_forces
    assert np.abs(new.loads.vertex_forces - f).max() < 1e-10 * np.abs(f).max()
    # a later sub-iteration (far given, its lattice moved again): ``reuse`` is not used, the
    # far wake's factorisation is (its exactness: test_plant_speed.py's refinement test)
    z3 = z2 + 1e-5 * np.random.default_rng(2).standard_normal(z2.shape)
    _, factor2, _ = uv.step_frozen_far_wake(st, z3, st.zeta_dot, 4, far,
                                            reuse=sla.lu_factor(np.eye(st.gamma.size)),
                                            reuse_iterations=3)
    assert factor2 is earlier


def test_reuse_falls_back_to_a_new_factorisation():
    """A factorisation that does not refine to round-off within the allowed corrections (the
    identity's: the correction is the residual itself, which does not contract for this AIC)
    or ``reuse_iterations = 0``: a new factorisation, the fresh solve's circulation to
    round-off (the same AIC; 1e-12 of its largest value)."""
    uv, st, _, z2 = _lattices()
    uv_fresh = copy.deepcopy(uv)
    ref, _, _ = uv_fresh.step_frozen_far_wake(st, z2, st.zeta_dot, 4)
    far_off = sla.lu_factor(np.eye(st.gamma.size))
    for reuse, iterations in ((far_off, 3), (far_off, 0)):
        new, factor, far = copy.deepcopy(uv).step_frozen_far_wake(
            st, z2, st.zeta_dot, 4, reuse=reuse, reuse_iterations=iterations)
        assert factor is not far_off and far.factor is factor
        assert np.abs(new.gamma - ref.gamma).max() < 1e-12 * np.abs(ref.gamma).max()
    for bad in (-1, 2.5, None):
        with pytest.raises(ValueError, match="reuse_iterations"):
            uv.step_frozen_far_wake(st, z2, st.zeta_dot, 4, reuse_iterations=bad)


def _closed_loop(**settings) -> tuple[list, list, NonlinearPlant]:
    """The coarse GLA closed loop of test_plant_speed.py, ``STEPS`` samples: outputs and the
    factorisation kept in each state for the next step's refinement (``aic_reuse``), after
    checking that none is kept as the state's own lattice's (``factor``: the lattice deforms,
    so a plant reset to such a state must not solve with it)."""
    case = load_case(CASE, COARSE)
    plant = NonlinearPlant.from_case(case, PlantSettings(
        newmark_damping=0.005, outputs=OUTPUTS, **settings))
    ys, factors = [plant.output()], []
    for _ in range(STEPS):
        ys.append(plant.step([-GAIN * ys[-1][0]]))
        assert plant.state.factor is None
        factors.append(plant.state.aic_reuse)
    return ys, factors, plant


def test_closed_loop_with_reuse_equals_a_new_factorisation_every_step():
    """Coarse GLA closed loop in the design gust, fast path, 60 samples: with the factorisation
    reused across steps (the default, ``fsi_aic_reuse = 3``) the outputs are within 1e-8 of
    their peaks of the run that factorises every step (``0``).  Each circulation is the
    direct solve's to 1e-13; the two FSI iterations then differ at round-off, which the
    coupled iteration amplifies but keeps far below the FSI tolerance 1e-6 (measured 9.2e-13
    here; 5.2e-10 on the full-size open loop, docs/plant-speed.md).  The factorisation was
    reused (at most one new one per 4 steps; measured 4 in 60 steps) and, without reuse, none
    is kept in the states."""
    y1, f1, p1 = _closed_loop()
    y0, f0, _ = _closed_loop(fsi_aic_reuse=0)
    y1, y0 = np.array(y1), np.array(y0)
    peak = np.abs(y0).max(axis=0)
    assert np.all(peak > 0)
    err = np.abs(y1 - y0).max(axis=0) / peak
    assert np.all(err < 1e-8), err
    assert all(f is None for f in f0)
    assert all(f is not None for f in f1)
    distinct = len({id(f) for f in f1})
    assert distinct <= STEPS // 4, distinct
    assert all(r.residual <= 1e-6 for r in p1.fsi_history)  # the criterion is unchanged


def test_exact_path_keeps_no_factorisation():
    """The exact path (every wake row on every sub-iteration) factorises every evaluation as
    before: no factorisation is kept for the next step, and its results do not depend on
    ``fsi_aic_reuse`` (bit for bit)."""
    exact = {"fsi_near_wake_rows": None, "fsi_predictor": "previous",
             "fsi_beam_tangent": "own"}
    case = load_case(CASE, COARSE)
    runs = []
    for reuse in (3, 0):
        plant = NonlinearPlant.from_case(case, PlantSettings(
            newmark_damping=0.005, outputs=OUTPUTS, fsi_aic_reuse=reuse, **exact))
        runs.append(plant.run(5))
        assert plant.state.factor is None and plant.state.aic_reuse is None
    assert np.array_equal(runs[0]["y"], runs[1]["y"])


def test_aic_reuse_setting_validated():
    assert PlantSettings().fsi_aic_reuse == 3
    for bad in (-1, 2.5, True, None):
        with pytest.raises(ValueError, match="fsi_aic_reuse"):
            PlantSettings(fsi_aic_reuse=bad)


def test_a_rigid_plant_reset_to_a_fast_path_state_solves_its_own_aic():
    """A rigid-structure plant reset to a flexible fast-path state, flaps unchanged, steps as
    from that state without any kept factorisation (bit for bit): the factorisation the
    flexible steps reuse (``aic_reuse``, of an earlier lattice) is not taken as the state's own
    (``factor``, which a rigid plant reuses while the flaps do not move). Before they shared
    the field: the rigid plant's lift was 5.8e-5 off on the 60-sample closed loop's state."""
    _, _, flexible = _closed_loop()
    state = flexible.state
    assert state.factor is None and state.aic_reuse is not None
    case = load_case(CASE, COARSE)
    lifts = []
    for start in (state, dataclasses.replace(state, aic_reuse=None)):
        rigid = NonlinearPlant.from_case(case, PlantSettings(structure="rigid",
                                                             outputs=("lift",)))
        rigid.reset(start)
        lifts.append([rigid.step(state.flaps) for _ in range(3)])
    assert np.array_equal(lifts[0], lifts[1])
