"""The wake-vertex states in route (b) (:mod:`aeroctrl.coupling.linear.wake`): skipped, with
the model unchanged to the last bit, about an unloaded reference; the origin's translation
against the wake over one step in closed form."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from aeroctrl import load_case
from aeroctrl.aero.linear_wake import WakeMotion
from aeroctrl.beam.quaternions import quat2rot
from aeroctrl.coupling.linear import coupled
from aeroctrl.coupling.linear.build import LinearSettings, build_linear
from aeroctrl.coupling.linear.wake import wake_rows

from ..coupling.linear.test_free_flying import _flat_wing


def test_unloaded_free_flying_model_is_unchanged():
    """About the untrimmed, zero-incidence reference of a free-flying flat wing the wake
    blocks are exactly zero, and ``physical_model`` with them returns bit-identical matrices
    (no state is added): existing untrimmed models and results do not change."""
    lin = build_linear(load_case(_flat_wing()), LinearSettings(n_modes=2, gust=False))
    wm = WakeMotion.of(lin.lm)
    assert wm.is_zero and wm.n_states > 0
    args = (lin.lm, lin.system.model, lin.physical_interface(), lin.basis)
    kw = {"state": lin.state, "flaps": lin.flaps, "sparse": False}
    plain = coupled.physical_model(*args, **kw)
    with_wake = coupled.physical_model(*args, wake_motion=wm, **kw)
    for name in ("E", "A", "B", "C", "D"):
        assert np.array_equal(getattr(plain, name), getattr(with_wake, name)), name


def test_origin_translation_over_one_step_is_closed_form():
    """Wake states at rest and a constant A-origin velocity ``dv`` (A components) over one
    step: every carried wake vertex moves by ``-dt C_GA dv / c`` relative to the origin (the
    trapezoidal rule of the plant's origin, exact for a constant velocity; bound 1e-14,
    round-off), independent of the lattice."""
    lin = build_linear(load_case(_flat_wing()), LinearSettings(n_modes=2, gust=False))
    wm = WakeMotion.of(lin.lm)
    nd = lin.system.model.n_dof
    ns = 2 * nd + 9
    rot = quat2rot(np.asarray(lin.state.quaternion)) @ quat2rot(
        np.array([np.cos(0.1), 0.0, np.sin(0.1), 0.0]))  # any attitude
    dt_s, chord = 0.01, 0.7
    e_w, a_w = wake_rows(wm, sp.csr_matrix((3 * lin.lm.n_vertices, ns)), rot, dt_s, chord,
                         slice(2 * nd, 2 * nd + 3), ns)
    dv = np.array([0.3, -0.2, 1.1])
    x = np.zeros(ns + wm.n_states)
    x[2 * nd:2 * nd + 3] = dv
    # E_w [x_s; s]+ = A_w [x_s; s] with x_s+ = x_s (constant velocity), s = 0
    rhs = a_w @ x - e_w[:, :ns] @ x[:ns]
    s_next = rhs  # the s block of E_w is the identity
    want = np.tile(-dt_s * rot @ dv / chord, wm.vertices.size)
    assert np.abs(s_next - want).max() < 1e-14
