"""The clamped band path's Python wrapper (aeroctrl.beam.band_step): the model's constant
arguments of ``newton_band`` packed once per model, gravity in A kept for the attitude it was
computed for, the results frozen by ``setflags`` -- the same call as the former per-call
packing, so its results are compared exactly (the same compiled function on the same
objects and values: equality is the tolerance).

Cases: an 8-element clamped cantilever with gravity, a lumped mass and a follower tip load (the
gravity cache and the lumped-mass arguments), dt = 1 ms, 0.5 % Newmark damping, on the first
solve of a step, the second on its shared factors, and a sub-step's load offset; the former
wrapper is a frozen copy of main's ``dynamic._newton_step_band`` below.  And the plant: the
Goland GLA wing with a 5-chord wake (the case's 8 x 20 lattice and 10-element beam: band
storage, so the compiled path; the 6 x 8 lattice of tests/coupling/test_plant_glue_calls.py
gives a beam too small for band storage) in the 20 m design gust with a sinusoidal flap
command, strongly coupled (fast path, shared beam tangent), 30 steps with this wrapper and
with the former one patched in: outputs, beam states and every FSI iteration count and
residual history equal exactly.
"""

from __future__ import annotations

import gc
import inspect

import numpy as np
import pytest

from aeroctrl import load_case
from aeroctrl.aero.gusts import one_minus_cos
from aeroctrl.beam import band_step, build_beam
from aeroctrl.beam import dynamic as D
from aeroctrl.beam.band_newton import CONVERGED, SINGULAR, newton_band
from aeroctrl.beam.inertial_loads import to_body
from aeroctrl.beam.model import BeamState, Loads
from aeroctrl.beam.rotations import quat2rot
from aeroctrl.case import parse_beam
from aeroctrl.coupling import NonlinearPlant, PlantSettings
from aeroctrl.coupling.model import build_aeroelastic

FIELDS = ("positions", "crv", "velocities", "crv_rates", "accelerations", "crv_accelerations")
ATTRIBUTE = {"conn": "connectivity", "ndof": "n_dof", "stiff": "stiffness"}
"""``newton_band``'s parameter names that differ from the model's attribute names."""


def former_newton_step_band(model, state, dt, loads, inertial, gravity, mode, t1, t2,
                            tolerance, abs_tolerance, floor, max_iterations, offset, shared, key):
    """main's ``dynamic._newton_step_band`` (the per-call packing), frozen."""
    _frozen, _no_factors = band_step._frozen, band_step._NO_FACTORS
    key = key + ("compiled",)
    if offset is not None:
        shared = None
    q0 = _frozen(state.quaternion)
    g = np.ascontiguousarray(quat2rot(q0).T @ model.gravity) if gravity else np.zeros(3)
    ld = to_body(loads, inertial, q0)
    lu, piv = _no_factors
    use_shared = False
    if (shared is not None and shared.state is state and shared.dt == dt
            and shared.key == key and shared.factors is not None):
        lu, piv = shared.factors[0], shared.factors[1]
        use_shared = True
        shared.reused += 1
    off = _no_factors[0][0] if offset is None else np.ascontiguousarray(offset, dtype=float)
    m = model
    (status, n_hist, hist, info, pos, crv, vel, crvr, acc, crva, lu0, piv0,
     built0) = newton_band(
        m.connectivity, m.node_dof, m.n_dof, m.kl, m.ku, _frozen(state.positions),
        _frozen(state.crv), _frozen(state.velocities), _frozen(state.crv_rates),
        _frozen(state.accelerations), _frozen(state.crv_accelerations),
        g, m.nk, m.dnk, m.wk, m.stiffness, m.gamma0, m.kappa0, m.nm,
        m.wm, m.mass, m.cg, m.inertia, m.lumped_node, m.lumped_mass, m.lumped_cg,
        m.lumped_inertia, ld.dead, ld.follower, mode, float(dt), 0.5 * dt**2,
        t2 * dt**2, t1 * dt, t1 * dt, t2 * dt**2, off, offset is not None, float(tolerance),
        float(abs_tolerance), float(floor), int(max_iterations), lu, piv, use_shared)
    history = hist[:n_hist].tolist()
    if shared is not None and built0:
        shared.state, shared.dt, shared.key, shared.factors = state, dt, key, (lu0, piv0, 0)
    assert status == CONVERGED and status != SINGULAR
    for a in (pos, crv, vel, crvr, acc, crva):
        a.flags.writeable = False
    new = BeamState(pos, crv, vel, crvr, acc, crva, _frozen(state.beta),
                    _frozen(state.beta_dot), _frozen(state.quaternion), _frozen(state.origin),
                    state.time + dt)
    return new, history, 0


def _cantilever():
    spec = {"start": [0.0, 0.0, 0.0], "end": [2.0, 1.0, 0.5], "normal": [0.0, 0.0, 1.0],
            "elements": 8, "nodes_per_element": 3, "EA": 1e7, "GA": 1e7, "GJ": 1e4,
            "EI2": 2e4, "EI3": 4e4, "mass_per_length": 1.0, "I1": 0.1, "boundary": "clamped",
            "lumped_masses": [{"mass": 0.5, "span_fraction": 0.5, "offset": [0.0, 0.05, 0.0]}]}
    return build_beam(parse_beam(spec, "cantilever"), gravity=9.81)


def test_constants_are_the_models_arguments_once_per_model():
    """``head`` and ``arrays`` are the model's own objects in ``newton_band``'s order, one
    cached entry per model, dropped with the model."""
    model = _cantilever()
    c = band_step._model_constants(model)
    assert band_step._model_constants(model) is c
    names = list(inspect.signature(newton_band.py_func).parameters)
    for name, value in zip(names[:5] + names[12:27], c[4] + c[5], strict=True):
        assert value is getattr(model, ATTRIBUTE.get(name, name)), name
    key = id(model)
    del model, c
    gc.collect()
    assert key not in band_step._MODEL_CONSTANTS


def test_gravity_in_a_follows_the_attitude():
    """The kept gravity vector is ``C(q)^T g`` of the quaternion's bytes: the same array for
    the same attitude, recomputed (exactly) for another one and back."""
    model = _cantilever()
    c = band_step._model_constants(model)
    q1 = np.array([1.0, 0.0, 0.0, 0.0])
    q2 = np.array([np.cos(0.2), 0.0, np.sin(0.2), 0.0])
    g1 = band_step._gravity_a(model, c, q1)
    assert band_step._gravity_a(model, c, q1.copy()) is g1
    for q in (q2, q1):
        g = band_step._gravity_a(model, c, q)
        assert np.array_equal(g, np.ascontiguousarray(quat2rot(q).T @ model.gravity))
    assert not np.array_equal(band_step._gravity_a(model, c, q2), g1)


@pytest.mark.parametrize("case", ["first", "shared", "offset"])
def test_wrapper_is_the_former_packing_bit_for_bit(case):
    """One solve, the second solve of the step on the first one's factors, and a solve with a
    sub-step's offset: states, histories and the shared tangent's use equal exactly."""
    model = _cantilever()
    st0 = D.initial_accelerations(model, D.BeamState.reference(model))
    fol = np.zeros((model.n_nodes, 6))
    fol[-1, 2], fol[-1, 4] = -50.0, 5.0
    q = Loads(np.zeros((model.n_nodes, 6)), fol)
    state = D.step(model, st0, 1e-3, q, alpha=0.005)  # a moving state
    q2 = q.scaled(1.1)
    offset = 0.1 * np.random.default_rng(3).standard_normal(model.n_dof) if case == "offset" \
        else None
    c = band_step._model_constants(model)
    t1, t2 = D.newmark_parameters(0.005)
    key = (id(model), 0.005, True, True)
    runs = []
    for new in (True, False):
        tan = D.SharedTangent()
        out = []
        for loads in ((q, q2) if case == "shared" else (q2,)):
            args = (model, state, 1e-3, loads, None, True, c[1], t1, t2, 1e-5, 1e-9, c[0], 30,
                    offset, tan, key)
            out.append(band_step._newton_step_band(*args, c) if new
                       else former_newton_step_band(*args))
        runs.append((out, tan.reused, tan.key))
    (new, reused_n, key_n), (old, reused_o, key_o) = runs
    assert (reused_n, key_n) == (reused_o, key_o)
    assert reused_n == (1 if case == "shared" else 0)
    for (a, ha, ca), (b, hb, cb) in zip(new, old, strict=True):
        assert ha == hb and ca == cb and a.time == b.time
        for f in FIELDS:
            x, y = getattr(a, f), getattr(b, f)
            assert np.array_equal(x, y) and not x.flags.writeable, f


def _plant_run():
    case = load_case("models/goland_gla.toml", {"aero.wake_chords": 5.0})
    lattice = build_aeroelastic(case).lattice
    plant = NonlinearPlant.from_case(case, PlantSettings(newmark_damping=0.005),
                                     gust=one_minus_cos(17.07, 20.0, lattice=lattice))
    calls = []
    real = D._newton_step_band

    def counting(*args):
        calls.append(args[14] is not None and args[14].state is args[1])
        return real(*args)

    rows = []
    D._newton_step_band = counting
    try:
        for k in range(30):
            y = plant.step(np.full(plant.n_inputs, 0.02 * np.sin(0.3 * k)))
            b = plant.state.beam
            rows.append((np.asarray(y).copy(), *(getattr(b, f).copy() for f in FIELDS)))
    finally:
        D._newton_step_band = real
    return rows, [(r.iterations, r.residual, r.history) for r in plant.fsi_history], calls


def test_plant_equals_the_former_wrapper_bit_for_bit(monkeypatch):
    """30 coarse GLA plant steps through the compiled path: the same bits either way."""
    new, new_hist, new_calls = _plant_run()
    with monkeypatch.context() as mp:
        mp.setattr(D, "_newton_step_band", lambda *args: former_newton_step_band(*args[:-1]))
        ref, ref_hist, ref_calls = _plant_run()
    assert len(new_calls) == len(ref_calls) >= 60 and any(new_calls)  # shared solves in
    assert new_hist == ref_hist
    for a, b in zip(new, ref, strict=True):
        for x, y in zip(a, b, strict=True):
            assert np.array_equal(x, y)
