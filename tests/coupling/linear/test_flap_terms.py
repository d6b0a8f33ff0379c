"""The flap's two first-order terms of route (b) about a loaded reference, against the nonlinear
operators they linearise:

* the reference vertex forces at the vertices a flap moves: their dead nodal loads per radian
  (``PhysicalInterface.flap_loads``, the interface's ``nodal_dead_flap``) against central
  differences of the interface's generalised forces of the reference forces at the flap
  deflected by ``+-h`` (:meth:`aeroctrl.coupling.interface.Interface.generalised_forces`), and
  their exact path into the beam rows of the model;
* the wake shed from the deflected flap's trailing edge: the wake-vertex states' feed from the
  flap history against central differences of the lattice's trailing edge
  (:meth:`~aeroctrl.coupling.interface.Interface.lattice_kinematics`) at ``+-h``;
* models without flaps or about an unloaded reference are unchanged (bit for bit).

Cases: the swept flying wing trimmed with gravity at 4 x 4 panels per side, 6-chord wake (as
tests/coupling/linear/test_trimmed_linear.py; free-flying, wake-vertex states), the Goland
wing at its static aeroelastic equilibrium at 4 deg (clamped, loaded, no wake-vertex states)
and undeformed (unloaded).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from aeroctrl import load_case
from aeroctrl.beam.linear import input_matrix, state_space
from aeroctrl.coupling.linear.build import LinearSettings, build_linear
from aeroctrl.coupling.linear.coupled import (
    PhysicalInterface,
    _flap_history,
    _history_gain,
    physical_model,
    physical_state_slices,
)
from tests.cases import goland

CASE = "models/swept_flying_wing.toml"
COARSE = {"aero.chordwise_panels": 4, "aero.spanwise_panels": 4, "aero.wake_chords": 6.0,
          "flight.gravity": True}
H = 1e-4  # rad: central differences of trigonometric functions of the deflection
FD_TOL = 1e-7
"""Central differences at ``h`` = 1e-4 rad of a rotation of the flap's vertices about its hinge
have a truncation error of ``h^2 / 6`` = 1.7e-9 of the derivative (measured 0.6-1.7e-9 for
the loads and the trailing edge, 1.7e-7 at ``h`` = 1e-3: the ``h^2`` law); round-off of the
loads differenced at ``h`` stays below 1e-9 of the derivative (about 1e-8 at ``h`` = 1e-5):
1e-7 of a column's largest entry is 60 times the measured error."""


@pytest.fixture(scope="module")
def trimmed():
    return build_linear(load_case(CASE, COARSE), LinearSettings(n_modes=4, gust=False))


@pytest.fixture(scope="module")
def static_goland():
    case = goland(4, 8, **{"flight.alpha_deg": 4.0, "flight.gravity": True})
    return build_linear(case, LinearSettings(n_modes=4, gust=False, reference="static"))


def _reference(lin):
    """Beam state, vertex forces (N, G) and flap deflections (rad) of the reference."""
    if lin.trim is not None:
        return lin.trim.beam, np.asarray(lin.trim.forces), np.asarray(lin.trim.flaps, float)
    nf = len(lin.interface.flap_names)
    return lin.state, lin.lm.forces0 * lin.scaling.force, np.zeros(nf)


def _model(lin, interface=None, flaps=None):
    """Route (b) of ``lin`` (dense, no Newmark damping) with another interface or flaps."""
    m = lin.system.model
    return physical_model(lin.lm, m, lin.physical_interface() if interface is None
                          else interface, lin.basis, None, None, lin.state,
                          lin.flaps if flaps is None else flaps, lin.gust,
                          lin.settings.flap_rate, 0.0, False,
                          gravity=bool(np.any(np.asarray(m.gravity) != 0.0)),
                          weight=None if lin.trim is None else lin.trim.weight,
                          wake_motion=None if lin.trim is None else lin.wake_motion())


@pytest.mark.parametrize("name", ["trimmed", "static_goland"])
def test_flap_loads_are_the_reference_forces_at_the_moved_vertices(name, request):
    """``G flap_loads`` (the dead nodal loads per rad through the beam's input matrix at the
    reference) against central differences of the generalised forces of the reference vertex
    forces with the flap at ``beta0 +- h``: within ``FD_TOL`` of each column's largest entry
    (every row, the free-flying rigid-body rows included); and equal to the interface's
    ``force_flap`` to round-off (1e-12 of the column)."""
    lin = request.getfixturevalue(name)
    state, forces, beta0 = _reference(lin)
    iface = lin.system.interface
    loads = lin.physical_interface().flap_loads
    assert loads is not None and loads.shape[1] == beta0.size
    g = input_matrix(lin.system.model, state)
    for j in range(beta0.size):
        e = np.eye(beta0.size)[j]
        fd = (iface.generalised_forces(state, forces, beta0 + H * e)
              - iface.generalised_forces(state, forces, beta0 - H * e)) / (2 * H)
        lin_q = g @ loads[:, j]
        scale = np.abs(fd).max()
        assert scale > 1e-3, scale  # the term is there: N m per rad
        assert np.abs(lin_q - fd).max() < FD_TOL * scale, np.abs(lin_q - fd).max() / scale
        ff = np.asarray(lin.interface.force_flap)[:, j]
        assert np.abs(lin_q - ff).max() < 1e-12 * scale


@pytest.mark.parametrize("name", ["trimmed", "static_goland"])
def test_flap_loads_enter_the_beam_rows_as_the_other_flap_loads(name, request):
    """The exact path: the model minus the same model without ``flap_loads`` is, in the beam
    rows, ``B_s L V_now - F_s L V_next`` in the flap history columns and ``-F_s L P0`` in the
    flap inputs (the nodal loads of steps ``n`` and ``n + 1`` of eq 3.38), and zero elsewhere
    (so poles are unchanged: the history states are driven by the inputs only); to 1e-12 of
    the largest entry (round-off of the summed products)."""
    lin = request.getfixturevalue(name)
    pi = lin.physical_interface()
    new, old = _model(lin), _model(lin, replace(pi, flap_loads=None))
    m = lin.system.model
    names = tuple(n for f in lin.flaps for n in f.names)
    hist = _flap_history(names, lin.lm.dt, lin.settings.flap_rate)
    v_now, v_next = _history_gain(hist)
    extra = None if pi.force_stiffness is None else -np.asarray(pi.force_stiffness, float)
    bss = state_space(m, lin.sample_time, lin.state, alpha=0.0,
                      gravity=bool(np.any(np.asarray(m.gravity) != 0.0)), extra_stiffness=extra)
    fb, bb = (np.asarray(x.todense() if hasattr(x, "todense") else x) for x in (bss.F, bss.B))
    lv = np.zeros((pi.flap_loads.shape[0], len(names)))
    lv[:, [i for i, n in enumerate(names) if not n.endswith("'")]] = pi.flap_loads
    x0, ns, nh = physical_state_slices(lin.lm, m, lin.gust)["eta"].start, bss.n_states, \
        hist.n_states
    da = np.asarray(new.A) - np.asarray(old.A)
    db = np.asarray(new.B) - np.asarray(old.B)
    want_a = np.zeros_like(da)
    want_a[x0:x0 + ns, x0 + ns:x0 + ns + nh] = bb @ lv @ v_now - fb @ lv @ v_next
    want_b = np.zeros_like(db)
    want_b[x0:x0 + ns, :hist.n_inputs] = -fb @ lv @ hist.p0
    assert np.abs(want_a).max() > 0
    tol = 1e-12 * max(np.abs(np.asarray(new.A)).max(), 1.0)
    assert np.abs(da - want_a).max() < tol
    assert np.abs(db - want_b).max() < 1e-12 * np.abs(np.asarray(new.B)).max()
    for k in ("E", "C", "D"):
        np.testing.assert_array_equal(np.asarray(getattr(new, k)), np.asarray(getattr(old, k)))


def test_wake_is_shed_from_the_deflected_flaps_trailing_edge(trimmed):
    """The wake-vertex states' column of each flap's ``beta[n]`` history state is the feed of
    the first carried row from the trailing edge, ``T Z_flap`` (chords per rad), against
    central differences of the lattice at the flap deflected by ``+-h`` (the plant sheds row 1
    from ``zeta[te]`` of the deflected lattice): within ``FD_TOL`` of the column's largest
    entry; the moved trailing-edge vertices (the elevator's) give nonzero rows, and the beta'
    history columns have none (a trim at rest: the rate moves no vertex)."""
    lin = trimmed
    state, _, beta0 = _reference(lin)
    wm = lin.wake_motion()
    model = _model(lin)
    a = np.asarray(model.A)
    s0 = a.shape[0] - wm.n_states  # no gust: the wake-vertex states are last
    x0 = physical_state_slices(lin.lm, lin.system.model, None)["eta"].start
    h0 = x0 + 2 * lin.system.model.n_dof + 9  # the flap history [w[n]; w[n-1]]
    nf = beta0.size
    c = lin.scaling.chord
    iface = lin.system.interface
    for j in range(nf):
        e = np.eye(nf)[j]
        dz = (iface.lattice_kinematics(state, beta0 + H * e)[0]
              - iface.lattice_kinematics(state, beta0 - H * e)[0]) / (2 * H) / c
        want = wm.feed @ dz.ravel()
        got = a[s0:, h0 + j]
        assert np.abs(want).max() > 1e-3, np.abs(want).max()  # chords per rad
        assert np.abs(got - want).max() < FD_TOL * np.abs(want).max()
        assert not np.any(a[s0:, h0 + nf + j])


def test_unloaded_and_flapless_models_are_unchanged(coarse, trimmed):
    """About the unloaded undeformed Goland reference the interface's flap loads are exactly
    zero and left out, and the model is bit for bit that of the interface without them (as
    built before the terms); a model without flaps about the trim is bit for bit that of the
    interface without flap loads (nothing of the terms enters)."""
    assert not coarse.loaded and coarse.physical_interface().flap_loads is None
    assert not np.any(coarse.interface.nodal_dead_flap)
    li = coarse.interface
    before = PhysicalInterface(li.zeta_eta, li.nodal_dead)
    new, old = coarse.physical(newmark_damping=0.0, sparse=False), _model(coarse, before)
    for k in ("E", "A", "B", "C", "D"):
        np.testing.assert_array_equal(np.asarray(getattr(new, k)), np.asarray(getattr(old, k)))
    pi = trimmed.physical_interface()
    new, old = _model(trimmed, flaps=()), _model(trimmed, replace(pi, flap_loads=None), ())
    assert new.n_inputs == 0
    for k in ("E", "A", "B", "C", "D"):
        np.testing.assert_array_equal(np.asarray(getattr(new, k)), np.asarray(getattr(old, k)))
