"""The free-flying Newmark step's Newton iterations: a captured failing state of the swept flying
wing, the tangent against central differences at a large-rotation state, the sub-stepping
fallback and its report."""

from pathlib import Path

import numpy as np
import pytest

import aeroctrl.beam.dynamic as dyn
from aeroctrl.beam import build_beam
from aeroctrl.beam.dynamic import step, step_residual, step_with_report
from aeroctrl.beam.model import BeamState, Loads
from aeroctrl.beam.rotations import crv2rot, rot2crv, rotation_about
from aeroctrl.case.beam import parse_beam
from aeroctrl.errors import ConvergenceError

DATA = Path(__file__).resolve().parent / "data" / "sfw_doublet_3deg_step29.npz"
FIELDS = ("positions", "crv", "velocities", "crv_rates", "accelerations", "crv_accelerations",
          "beta", "beta_dot", "quaternion", "origin")


#: the swept flying wing's geometry when the state was captured (before the refit with the
#: lumped masses' rotary inertias, studies/sfw_geometry.py): the captured state and loads belong
#: to that beam, so the test rebuilds it
CAPTURED_SURFACE = {"span": 4.0069058, "sweep_deg": 21.276749, "elastic_axis": 0.3213}
CAPTURED_BEAM = {"centre_of_mass": 0.4213, "centre_of_mass_direction": "streamwise"}
CAPTURED_LUMPED = {"offset": [0.1, 0.0, 0.0], "offset_frame": "body", "inertia": [0.0, 0.0, 0.0]}


def _sfw_model():
    """The beam of the swept flying wing at the doublet study's 4 x 8 lattice (17 nodes), with
    the geometry of the capture."""
    import tomllib

    from aeroctrl import load_case
    from aeroctrl.coupling.model import build_aeroelastic
    from aeroctrl.io import SOURCE_ROOT

    raw = tomllib.loads((SOURCE_ROOT / "models" / "swept_flying_wing.toml").read_text())
    raw["aero"].update({"chordwise_panels": 4, "spanwise_panels": 8, "wake_chords": 6.0})
    raw["surfaces"][0].update(CAPTURED_SURFACE)
    raw["surfaces"][0]["control_surfaces"] = [
        {"name": "elevon", "hinge": 0.75, "span_start": 0.5, "span_end": 1.0}]
    raw["beam"].update(CAPTURED_BEAM)
    for lumped in raw["beam"]["lumped_masses"]:
        lumped.update(CAPTURED_LUMPED)
    return build_aeroelastic(load_case(raw)).model


def _captured():
    """The beam state and loads of the strongly coupled 3 deg doublet (Newmark damping 0) at the
    step (29, t = 0.2779 s, dt = 9.58 ms) whose Newton iterations diverged before the line
    search (residual 4.3e4 -> 2.3e15 in 30 iterations)."""
    d = np.load(DATA)
    state = BeamState(**{k: np.array(d[k]) for k in FIELDS}, time=float(d["time"]))
    return state, Loads(np.array(d["dead"]), np.array(d["follower"])), float(d["dt"])


def _correction(model, old, new):
    """The acceleration correction from the predictor (n_total,) that gives ``new``."""
    out = np.zeros(model.n_total)
    free = np.asarray(model.node_dof) >= 0
    da = np.hstack([new.accelerations - old.accelerations,
                    new.crv_accelerations - old.crv_accelerations])[free]
    out[:model.n_dof] = da.ravel()
    out[model.n_dof:] = new.beta_dot - old.beta_dot
    return out


def test_captured_sfw_state_converges_at_the_full_step():
    # The step from the captured state, at the plant's dt, meets eps2 = 1e-5 of its first
    # residual.  Checked independently of the iteration: the residual of the step's equations
    # evaluated at the returned accelerations (step_residual) is <= 1e-5 of the predictor's
    # (4.27e4 N), the step's own stopping rule (no looser bound).
    model = _sfw_model()
    state, loads, dt = _captured()
    new = step(model, state, dt, loads)
    r0 = np.abs(step_residual(model, state, dt, np.zeros(model.n_total), loads)[0]).max()
    r = np.abs(step_residual(model, state, dt, _correction(model, state, new), loads)[0]).max()
    assert 4e4 < r0 < 5e4
    assert r <= 1e-5 * r0
    assert new.time == pytest.approx(state.time + dt, abs=1e-15)


def test_captured_sfw_predictor_lands_on_a_nearly_singular_newton_matrix():
    # The diagnosis: the constant-acceleration predictor extrapolates CRV accelerations of up
    # to 48 rad/s^2 over the step, and at that configuration the Newton matrix is nearly
    # singular (the tangent stiffness there has an eigenvalue lambda relative to the mass with
    # theta2 dt^2 lambda = -0.944, singular at -1): smallest singular value 2.0e-3 against
    # 5.3e-2 at the converged accelerations (measured).  A full Newton correction from there
    # overshoots (residual 4.3e4 -> 2.4e6); the line search shortens it.  Bound: the ratio
    # is 0.037, asserted < 0.1 (a property of two matrices, not of an iteration path).
    model = _sfw_model()
    state, loads, dt = _captured()
    new = step(model, state, dt, loads)

    def smallest(x):
        a = step_residual(model, state, dt, x, loads, jacobian=True)[1]
        return np.linalg.svd(a, compute_uv=False)[-1]

    at_predictor = smallest(np.zeros(model.n_total))
    at_solution = smallest(_correction(model, state, new))
    assert at_predictor < 0.1 * at_solution


def _large_rotation_case():
    """A free-flying 4 m beam with gravity, at a state of large elastic rotations (node CRVs up
    to 1.6 rad), a 67 deg attitude, fast rigid-body rates and random loads."""
    table = dict(start=[0, -2, 0], end=[0, 2, 0], elements=6, EA=1e6, GA=1e6, GJ=3e3, EI2=2e3,
                 EI3=8e3, mass_per_length=1.5, I1=0.02, I2=1e-3, I3=1e-3,
                 boundary="free_flying")
    model = build_beam(parse_beam(table, "t"), gravity=9.81)
    rng = np.random.default_rng(3)
    st = BeamState.reference(model)
    nn = model.n_nodes
    free = (np.asarray(model.node_dof) >= 0)[:, None]
    crv = np.array([rot2crv(np.ascontiguousarray(
        rotation_about((1, 0.3, 0.2), 1.2 * (k - nn // 2) / nn)
        @ crv2rot(np.ascontiguousarray(st.crv[k])))) for k in range(nn)])
    q = np.array([np.cos(0.6), 0.6 * np.sin(0.6), 0.8 * np.sin(0.6), 0.0])
    st = st.replace(positions=st.positions + 0.3 * rng.standard_normal((nn, 3)) * free,
                    crv=np.where(free, crv, st.crv), velocities=rng.standard_normal((nn, 3)),
                    crv_rates=rng.standard_normal((nn, 3)),
                    accelerations=5 * rng.standard_normal((nn, 3)),
                    crv_accelerations=5 * rng.standard_normal((nn, 3)),
                    beta=np.array([20.0, 1.0, -2.0, 1.5, -2.0, 3.0]),
                    beta_dot=np.array([1.0, 2.0, -3.0, 4.0, 5.0, -6.0]), quaternion=q)
    loads = Loads(50 * rng.standard_normal((nn, 6)), 50 * rng.standard_normal((nn, 6)))
    return model, st, loads, 2.0 * rng.standard_normal(model.n_total)


def test_free_flying_step_tangent_matches_central_differences():
    # The Newton matrix of the free-flying step (elastic, rigid-elastic gyroscopic and the
    # attitude term of gravity) against central differences of its residual, h = 1e-2 m/s^2 in
    # the acceleration correction: truncation O(h^2) and round-off ~eps |r| / h.  Measured
    # max |J_fd - J| / max |J| = 1.6e-9 (rigid-rigid block 6e-14; 8e-8 before the attitude
    # term used T(phi) of the mean rotation instead of the identity).  Bound 1e-7: round-off
    # and truncation with a 60x margin, and below the 8e-8 of the small-angle attitude term.
    model, st, loads, x = _large_rotation_case()
    assert np.abs(st.crv).max() > 1.5
    dt = 0.01
    n = model.n_total
    _, jac = step_residual(model, st, dt, x, loads, jacobian=True)
    h = 1e-2
    fd = np.empty((n, n))
    for j in range(n):
        e = np.zeros(n)
        e[j] = h
        fd[:, j] = (step_residual(model, st, dt, x + e, loads)[0]
                    - step_residual(model, st, dt, x - e, loads)[0]) / (2 * h)
    scale = np.abs(fd).max()
    assert np.abs(fd - jac).max() <= 1e-7 * scale
    nd = model.n_dof
    assert np.abs(fd[nd:, nd:] - jac[nd:, nd:]).max() <= 1e-10 * scale


def test_sub_stepping_fallback_is_two_half_steps(monkeypatch):
    # When the Newton iterations at dt fail, the step is exactly two steps of dt/2 of the same
    # scheme (loads interpolated linearly when the start loads are given): the same arrays to
    # round-off (1e-13 of the motion), and the report says what happened.
    model, big, loads, _ = _large_rotation_case()
    # a spinning beam under gravity from its undeformed shape, loaded at the end of the step
    # by a 2 N follower force at the tip (the large-rotation state and its loads are far from
    # any equilibrium: first residual 5e17)
    fol = np.zeros((model.n_nodes, 6))
    fol[-1, 2] = 2.0
    loads = Loads(np.zeros((model.n_nodes, 6)), fol)
    st = BeamState.reference(model).replace(beta=big.beta)
    st = dyn.initial_accelerations(model, st, Loads.zeros(model.n_nodes))
    dt = 0.01
    real = dyn._newton_step

    def failing_at_full_dt(model_, state_, h, *args, **kw):
        if h == dt:
            raise ConvergenceError("forced failure at dt", [1.0, 2.0])
        return real(model_, state_, h, *args, **kw)

    start = Loads.zeros(model.n_nodes)
    monkeypatch.setattr(dyn, "_newton_step", failing_at_full_dt)
    new, rep = step_with_report(model, st, dt, loads, start_loads=start, tolerance=1e-10)
    monkeypatch.setattr(dyn, "_newton_step", real)
    mid = step(model, st, dt / 2, start.scaled(0.5) + loads.scaled(0.5), tolerance=1e-10)
    ref = step(model, mid, dt / 2, loads, tolerance=1e-10)
    for k in FIELDS:
        a, b = np.asarray(getattr(new, k)), np.asarray(getattr(ref, k))
        assert np.abs(a - b).max() <= 1e-13 * max(1.0, np.abs(b).max()), k
    assert new.time == pytest.approx(st.time + dt, abs=1e-15)
    assert rep.substeps == 2 and rep.dt_min == dt / 2 and len(rep.iterations) == 2
    assert rep.failures == ("forced failure at dt",) and rep.load_interpolation == "loads"
    # without start loads the generalised forces are interpolated: the same up to the change
    # of the follower load's generalised force with the configuration over the first half
    # step; measured 6.7e-4 of the step's elastic motion, bound 2e-3 (3x)
    monkeypatch.setattr(dyn, "_newton_step", failing_at_full_dt)
    gen, rep = step_with_report(model, st, dt, loads, tolerance=1e-10)
    monkeypatch.setattr(dyn, "_newton_step", real)
    assert rep.load_interpolation == "generalised" and rep.substeps == 2
    motion = np.abs(ref.positions - st.positions).max()
    assert np.abs(gen.positions - ref.positions).max() <= 2e-3 * motion


def test_sub_stepping_that_fails_raises_with_the_full_step_history(monkeypatch):
    # A step that fails at every depth raises ConvergenceError with the history of the step at
    # dt, the message naming the fallback; max_halvings = 0 raises the step's own error.
    model, st, loads, _ = _large_rotation_case()
    calls = []

    def always(model_, state_, h, *args, **kw):
        calls.append(h)
        raise ConvergenceError(f"failure at h = {h:g} (history: 1)", [float(len(calls))])

    monkeypatch.setattr(dyn, "_newton_step", always)
    with pytest.raises(ConvergenceError, match="halving dt 2 times did not converge") as err:
        step(model, st, 0.01, loads, max_halvings=2)
    assert err.value.history == [1.0]
    assert calls == [0.01, 0.005, 0.0025]
    with pytest.raises(ConvergenceError, match=r"failure at h = 0.01 ") as err:
        step(model, st, 0.01, loads, max_halvings=0)
    with pytest.raises(ValueError, match="max_halvings"):
        step(model, st, 0.01, loads, max_halvings=-1)
