"""The beam's Newton matrix shared by repeated solves of one step
(aeroctrl.beam.dynamic.SharedTangent, the FSI sub-iterations of the strongly coupled plant).

Case: the Goland GLA beam (models/goland_gla.toml, 10 three-noded elements, band storage),
one Newmark step of dt = 1.633 ms from its undeformed state under follower tip and span loads
of the size of the gust's aerodynamic loads, solved first under loads ``Q`` and then under
``1.02 Q`` (a sub-iteration's load correction), with and without the first solve's matrix.
"""

from __future__ import annotations

import numpy as np

from aeroctrl import load_case
from aeroctrl.beam import dynamic as D
from aeroctrl.beam.model import Loads
from aeroctrl.coupling.model import build_aeroelastic

TOL = 1e-5  # eps_2 of the plant (PlantSettings.tolerance)


def _setup():
    system = build_aeroelastic(load_case("models/goland_gla.toml"))
    model = system.model
    state = D.initial_accelerations(model, system.undeformed(), Loads.zeros(model.n_nodes))
    rng = np.random.default_rng(3)
    follower = np.zeros((model.n_nodes, 6))
    follower[1:, 2] = 2e3 * (1.0 + 0.1 * rng.standard_normal(model.n_nodes - 1))  # lift (N)
    follower[1:, 3] = 1e2 * rng.standard_normal(model.n_nodes - 1)  # pitching moment (N m)
    q = Loads(np.zeros((model.n_nodes, 6)), follower)
    return model, state, q


def test_shared_matrix_converges_to_the_same_tolerance_and_state():
    """The second solve starts with the first one's matrix (one factorisation fewer), has the
    same first residual (the same predictor and loads: bit-identical), converges to the same
    criterion ``||r|| <= eps_2 ||r_0||``, and its state equals that of a solve with its own
    matrix to well within what the criterion allows: both satisfy it, so they differ by at
    most ~eps_2 of the step's increment (bound 10 eps_2; measured 7.8e-11)."""
    model, state, q = _setup()
    dt = 1.633e-3
    q2 = q.scaled(1.02)
    args = (0.005, TOL, 1e-9, 30, True, "modified")
    shared = D.SharedTangent()
    D._newton_step(model, state, dt, q, *args, shared=shared)
    assert shared.state is state and shared.factors is not None and shared.reused == 0
    new_s, hist_s, _ = D._newton_step(model, state, dt, q2, *args, shared=shared)
    assert shared.reused == 1
    new_o, hist_o, _ = D._newton_step(model, state, dt, q2, *args)
    assert hist_s[0] == hist_o[0]
    assert hist_s[-1] <= TOL * hist_s[0]
    inc = np.abs(new_o.positions - state.positions).max()
    assert inc > 0
    assert np.abs(new_s.positions - new_o.positions).max() < 10 * TOL * inc
    # the public entry point passes it through
    again = D.step(model, state, dt, q2, alpha=0.005, tolerance=TOL, tangent=shared)
    assert shared.reused == 2
    assert np.abs(again.positions - new_s.positions).max() == 0.0


def test_shared_matrix_only_for_its_state_and_modified_newton():
    """A matrix stored for another state or step size is not used; full Newton ignores it."""
    model, state, q = _setup()
    dt = 1.633e-3
    args = (0.005, TOL, 1e-9, 30, True, "modified")
    shared = D.SharedTangent()
    D._newton_step(model, state, dt, q, *args, shared=shared)
    other = state.replace(time=state.time)  # equal values, another object
    D._newton_step(model, other, dt, q, *args, shared=shared)
    assert shared.reused == 0 and shared.state is other  # rebuilt and stored for `other`
    D._newton_step(model, other, 0.5 * dt, q, *args, shared=shared)
    assert shared.reused == 0 and shared.dt == 0.5 * dt
    full = (0.005, TOL, 1e-9, 30, True, "full")
    D._newton_step(model, other, 0.5 * dt, q, *full, shared=shared)
    assert shared.reused == 0
