"""Nonlinear dynamics (Newmark-beta, eqs 3.26-3.27): energy, modal superposition, free flight."""

import numpy as np
import pytest

from aeroctrl.beam import (
    Loads,
    build_beam,
    linearise,
    natural_modes,
    simulate,
    solve_static,
    step,
)
from aeroctrl.beam.assembly import energy
from aeroctrl.beam.rotations import quat2rot, rotation_about
from aeroctrl.case.beam import parse_beam
from aeroctrl.errors import ConvergenceError

# a spatial (inclined) cantilever with coupled sections: centroid offset, unequal stiffnesses
BASE = dict(start=[0, 0, 0], end=[2, 1, 0.5], normal=[0, 0, 1], elements=6, nodes_per_element=3,
            EA=1e7, GA=5e6, GJ=1e4, EI2=2e4, EI3=5e5, mass_per_length=2.0, I1=0.02,
            mass_offset=[0, 0.05, 0.01])


def _fundamental_period(model) -> float:
    f, _ = natural_modes(model, n=1, loads=Loads.zeros(model.n_nodes))
    return 1.0 / f[0]


def test_free_vibration_conserves_energy():
    # zero algorithmic damping (trapezoidal rule): released from a static deflection of
    # ~1e-3 of the length, the total energy (strain + kinetic) must stay within 1e-6 of its
    # initial value over 1000 steps (required).  The rule conserves a quadratic energy exactly; the
    # cubic (geometric) terms leave an O(amplitude) oscillation, measured 5.9e-7 here, no drift.
    model = build_beam(parse_beam(dict(BASE, tip_force=[0, 0, -5.0]), "e"))
    s0 = solve_static(model)
    dt = _fundamental_period(model) / 100
    states = simulate(model, s0, dt, 1000, Loads.zeros(model.n_nodes), alpha=0.0,
                      tolerance=1e-10)
    e = np.array([sum(energy(model, s)) for s in states])
    assert e[0] > 0
    assert np.abs(e / e[0] - 1).max() < 1e-6


def test_algorithmic_damping_dissipates():
    # alpha > 0 (eq 3.27) damps: energy after 200 steps is below the initial energy
    model = build_beam(parse_beam(dict(BASE, tip_force=[0, 0, -5.0]), "e"))
    s0 = solve_static(model)
    dt = _fundamental_period(model) / 20
    states = simulate(model, s0, dt, 200, Loads.zeros(model.n_nodes), alpha=0.05)
    e0, e1 = sum(energy(model, states[0])), sum(energy(model, states[-1]))
    assert e1 < 0.99 * e0


def test_small_amplitude_response_equals_modal_superposition():
    # step tip load from rest, tip displacement ~2e-4 of the length (nonlinear effects ~1e-4).
    # Modal superposition with all mass-orthonormal modes gives the exact linear response
    # q_k(t) = phi_k^T f (1 - cos w_k t) / w_k^2.  Newmark with dt = T1/500 over one period has
    # period errors (w dt)^2/12: 7e-6 for mode 1 and ~4e-3 for mode 3, whose participation is
    # < 0.5 %, so the discretisation error is ~0.1 %; tolerance 0.5 % of the peak (required).
    model = build_beam(parse_beam(BASE, "m"))
    nn = model.n_nodes
    tip = model.tip_node()
    dead = np.zeros((nn, 6))
    dead[tip, 2] = -1.0
    loads = Loads(np.asarray(dead), np.zeros((nn, 6)))
    period = _fundamental_period(model)
    dt = period / 500
    states = simulate(model, BeamStateRef(model), dt, 500, loads, tolerance=1e-9)
    z_nl = np.array([s.positions[tip, 2] - model.positions[tip, 2] for s in states])
    f, phi = natural_modes(model)
    w = 2 * np.pi * f
    g = linearise(model).G @ dead.ravel()
    t = dt * np.arange(len(states))
    amp = (phi.T @ g) / w**2
    q = amp[None, :] * (1 - np.cos(np.outer(t, w)))
    d_lin = q @ phi.T
    z_lin = d_lin[:, model.node_dof[tip] + 2]
    peak = np.abs(z_lin).max()
    assert np.abs(z_nl - z_lin).max() < 5e-3 * peak


def BeamStateRef(model):  # noqa: N802 - small helper
    from aeroctrl.beam import BeamState

    return BeamState.reference(model)


def test_free_fall_under_gravity():
    # a free-flying beam in a uniform gravity field falls rigidly: v_A = g t exactly (Newmark
    # integrates a constant acceleration exactly), no strain, no rotation; bounds: Newton stops
    # at the residual round-off ~1e-8 N on a 4 kg body, i.e. ~1e-8 m/s
    table = dict(BASE, boundary="free_flying")
    model = build_beam(parse_beam(table, "f"), gravity=9.81)
    s = BeamStateRef(model)
    states = simulate(model, s, 0.01, 20, Loads.zeros(model.n_nodes))
    end = states[-1]
    assert abs(end.beta[2] - (-9.81 * 0.2)) < 1e-8
    assert np.abs(end.beta[[0, 1, 3, 4, 5]]).max() < 1e-8
    assert np.abs(end.positions - model.positions).max() < 1e-9
    assert abs(end.origin[2] - (-0.5 * 9.81 * 0.2**2)) < 1e-8


def test_steady_spin_about_the_beam_axis():
    # a free-flying straight beam with its mass on the axis spinning about that axis is a steady
    # solution (no centrifugal load); the attitude must be the rotation by w t about the axis
    # (exact quaternion update, round-off 1e-12) and the structure stays undeformed
    table = dict(start=[0, 0, 0], end=[3, 0, 0], elements=4, EA=1e7, GA=1e7, GJ=1e4, EI=1e4,
                 mass_per_length=1.0, I1=0.05, I2=0.01, I3=0.01, boundary="free_flying")
    model = build_beam(parse_beam(table, "s"))
    s = BeamStateRef(model).replace(beta=np.array([0, 0, 0, 2.0, 0, 0]))
    states = simulate(model, s, 0.05, 40, Loads.zeros(model.n_nodes))
    end = states[-1]
    expected = rotation_about((1, 0, 0), 2.0 * 40 * 0.05)
    assert np.abs(quat2rot(np.ascontiguousarray(end.quaternion)) - expected).max() < 1e-12
    assert np.abs(end.positions - model.positions).max() < 1e-10
    assert abs(end.beta[3] - 2.0) < 1e-12


def test_dynamic_non_convergence_is_reported():
    # one Newton iteration cannot converge a 2 kN load applied suddenly with a large step: the
    # error names the time and carries the residual history
    model = build_beam(parse_beam(BASE, "d"))
    nn = model.n_nodes
    dead = np.zeros((nn, 6))
    dead[model.tip_node(), 2] = -2000.0
    with pytest.raises(ConvergenceError) as err:
        step(model, BeamStateRef(model), 0.05, Loads(dead, np.zeros((nn, 6))), max_iterations=1,
             tolerance=1e-12)
    assert "t = 0.05" in str(err.value) and len(err.value.history) == 2


def test_modified_and_full_newton_agree():
    # the iteration matrix reuse changes the path, not the converged state: both stop at a
    # residual below eps2 = 1e-10 of the first one, so the states agree to ~1e-10 of the
    # step's motion (bound 1e-9 m / rad on a 2 kN suddenly applied load)
    model = build_beam(parse_beam(BASE, "n"))
    nn = model.n_nodes
    dead = np.zeros((nn, 6))
    dead[model.tip_node(), 2] = -2000.0
    loads = Loads(dead, np.zeros((nn, 6)))
    s0 = BeamStateRef(model)
    a = step(model, s0, 0.01, loads, newton="full", tolerance=1e-10)
    b = step(model, s0, 0.01, loads, newton="modified", tolerance=1e-10)
    assert np.abs(a.positions - b.positions).max() < 1e-9
    assert np.abs(a.crv - b.crv).max() < 1e-9


@pytest.mark.parametrize("kw, name", [({"max_iterations": -1}, "max_iterations"),
                                      ({"max_iterations": 2.5}, "max_iterations"),
                                      ({"max_iterations": True}, "max_iterations"),
                                      ({"dt": 0.0}, "dt"), ({"dt": -1e-3}, "dt"),
                                      ({"dt": float("nan")}, "dt")])
@pytest.mark.parametrize("compiled", [True, False])
def test_step_arguments_are_checked(kw, name, compiled, monkeypatch):
    # the compiled band loop and the Python loop (same model: clamped, banded, modified Newton)
    # reject the same bad values with one line naming the argument and the allowed values
    from aeroctrl.beam import dynamic as D

    monkeypatch.setattr(D, "COMPILED_NEWTON", compiled)
    model = build_beam(parse_beam(dict(BASE, elements=8), "v"))
    assert D.use_band(model)
    args = {"dt": 1e-3, **kw}
    dt = args.pop("dt")
    with pytest.raises(ValueError, match=rf"^{name} = .*allowed values are") as err:
        step(model, BeamStateRef(model), dt, Loads.zeros(model.n_nodes), **args)
    assert "\n" not in str(err.value)


@pytest.mark.parametrize("compiled", [True, False])
def test_zero_iterations_is_a_reported_non_convergence(compiled, monkeypatch):
    # max_iterations = 0 is allowed: a suddenly applied load leaves the predictor's residual,
    # which no iteration reduces -> ConvergenceError with the one-entry history, on both paths
    from aeroctrl.beam import dynamic as D

    monkeypatch.setattr(D, "COMPILED_NEWTON", compiled)
    model = build_beam(parse_beam(dict(BASE, elements=8), "z"))
    nn = model.n_nodes
    dead = np.zeros((nn, 6))
    dead[model.tip_node(), 2] = -2000.0
    with pytest.raises(ConvergenceError) as err:
        step(model, BeamStateRef(model), 1e-3, Loads(dead, np.zeros((nn, 6))), max_iterations=0,
             max_halvings=0)
    assert len(err.value.history) == 1


def test_compiled_loop_checks_the_offset_length():
    # the load-interpolation offset of a sub-step must have one entry per DOF before it reaches
    # the compiled loop (which would read past it)
    from aeroctrl.beam import dynamic as D

    model = build_beam(parse_beam(dict(BASE, elements=8), "o"))
    with pytest.raises(ValueError, match=rf"^offset of shape \(3,\): allowed shape is "
                                         rf"\({model.n_dof},\)"):
        D._newton_step(model, BeamStateRef(model), 1e-3, Loads.zeros(model.n_nodes), 0.0, 1e-5,
                       1e-9, 30, True, "modified", offset=np.zeros(3))
