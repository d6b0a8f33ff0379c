"""The fluid-structure interface: nonlinear map properties and linearisation vs central finite
differences of the nonlinear map, about deformed, moving, rotated references with deflected,
moving flaps (clamped and free-flying, single and mirrored surfaces).

Tolerances: central differences with step h = 1e-6 have truncation error ~h^2 |f'''| ~ 1e-12
and round-off ~eps |f| / h ~ 1e-10 relative to the entries, so the analytic Jacobians must agree
to 1e-6 of the largest entry of each matrix -- loose enough for round-off, six orders tighter
than any missing or wrong-signed term (which would be of the order of the entries).
"""

from __future__ import annotations

import numpy as np
import pytest

from aeroctrl import load_case
from aeroctrl.beam.assembly import add_increment, state_residual
from aeroctrl.beam.model import Loads
from aeroctrl.beam.rotations import rot2quat, rotation_about
from aeroctrl.coupling.model import build_aeroelastic
from aeroctrl.errors import CaseError

from .conftest import perturbed_state, wing_case

H = 1e-6
RTOL = 1e-6


def _close(analytic, numeric, what):
    a = analytic.toarray() if hasattr(analytic, "toarray") else np.asarray(analytic)
    scale = max(np.abs(numeric).max(), 1e-12)
    err = np.abs(a - numeric).max()
    assert err <= RTOL * scale, f"{what}: max error {err:.3e} vs max entry {scale:.3e}"


def _with_dof(system, state, k, h, rates=False):
    m = system.model
    dq = np.zeros(m.n_total)
    dq[k] = h
    if rates:
        vel, crvr = np.array(state.velocities), np.array(state.crv_rates)
        add_increment(m, vel, crvr, dq)
        return state.replace(velocities=vel, crv_rates=crvr)
    pos, crv = np.array(state.positions), np.array(state.crv)
    add_increment(m, pos, crv, dq)
    return state.replace(positions=pos, crv=crv)


def _rotated(state, k, h):
    from aeroctrl.beam.rotations import quat2rot

    c = quat2rot(np.ascontiguousarray(state.quaternion)) @ rotation_about(np.eye(3)[k], h)
    return state.replace(quaternion=rot2quat(np.ascontiguousarray(c)))


def _fd(fun, perturb, n):
    cols = []
    for k in range(n):
        cols.append((np.ravel(fun(perturb(k, H))) - np.ravel(fun(perturb(k, -H)))) / (2 * H))
    return np.column_stack(cols)


@pytest.fixture(params=["clamped", "free"])
def setup(request, clamped_system, free_system):
    system = clamped_system if request.param == "clamped" else free_system
    state = perturbed_state(system, seed=3)
    rng = np.random.default_rng(7)
    nf = system.interface.n_flaps
    flaps, rates = rng.normal(scale=0.2, size=nf), rng.normal(scale=2.0, size=nf)
    forces = rng.normal(size=(system.lattice.n_vertices, 3))
    lin = system.interface.linearise(state, forces, flaps, rates)
    return system, state, flaps, rates, forces, lin


def test_undeformed_map_is_the_lattice(clamped_system, free_system):
    """At the undeformed reference the map returns the case lattice at rest (round-off)."""
    for system in (clamped_system, free_system):
        z, zd = system.interface.lattice_kinematics(system.undeformed())
        assert np.abs(z - system.lattice.vertices).max() < 1e-12
        assert np.abs(zd).max() == 0.0


def test_sections_are_rigid(clamped_system):
    """Distances between the vertices of one section do not change under deformation."""
    system = clamped_system
    z0 = system.lattice.vertices
    z, _ = system.interface.lattice_kinematics(perturbed_state(system, seed=1, scale=3.0))
    g = system.lattice.surface("wing")
    for j in (0, 3, g.n):
        v = g.vertex(np.arange(g.m + 1), j)
        d0 = np.linalg.norm(z0[v][:, None] - z0[v][None], axis=-1)
        d1 = np.linalg.norm(z[v][:, None] - z[v][None], axis=-1)
        assert np.abs(d1 - d0).max() < 1e-12


def test_power_balance(clamped_system, free_system):
    """Virtual work: Q(f) . q_dot = sum f . zeta_dot for any motion (force map = transpose of
    the velocity map), to round-off."""
    for system in (clamped_system, free_system):
        st = perturbed_state(system, seed=5)
        f = np.random.default_rng(2).normal(size=(system.lattice.n_vertices, 3))
        _, zd = system.interface.lattice_kinematics(st)
        q = system.interface.generalised_forces(st, f)
        m = system.model
        qdot = m.dof_vector(np.hstack([st.velocities, st.crv_rates]), st.beta)
        # Q_psi is conjugate to psi_dot: the rates in the DOF vector are the CRV rates
        assert abs(q @ qdot - np.sum(f * zd)) < 1e-12 * np.abs(f).sum() * np.abs(zd).max()


def test_generalised_forces_match_the_beam(clamped_system, free_system):
    """The nodal loads of eqs 4.14-4.15, applied to the beam, give exactly the generalised
    forces of the interface (the beam's residual changes by -Q)."""
    for system in (clamped_system, free_system):
        st = perturbed_state(system, seed=4).replace(velocities=np.zeros_like(
            system.model.positions), crv_rates=np.zeros_like(system.model.positions),
            beta=np.zeros(6))
        f = np.random.default_rng(9).normal(size=(system.lattice.n_vertices, 3))
        flaps = np.full(system.interface.n_flaps, 0.1)
        loads = system.interface.nodal_loads(st, f, flaps)
        zero = Loads.zeros(system.model.n_nodes)
        r1 = state_residual(system.model, st, loads, gravity=False)
        r0 = state_residual(system.model, st, zero, gravity=False)
        q = system.interface.generalised_forces(st, f, flaps)
        assert np.abs((r0 - r1) - q).max() < 1e-10 * np.abs(q).max()


def test_lattice_jacobians(setup):
    system, st, flaps, rates, _, lin = setup
    iface, m = system.interface, system.model
    nd = m.n_dof

    def zeta(s):
        return iface.lattice_kinematics(s, flaps, rates)[0]

    def zdot(s):
        return iface.lattice_kinematics(s, flaps, rates)[1]

    _close(lin.zeta_eta, _fd(zeta, lambda k, h: _with_dof(system, st, k, h), nd), "zeta_eta")
    _close(lin.zetadot_eta, _fd(zdot, lambda k, h: _with_dof(system, st, k, h), nd),
           "zetadot_eta")
    _close(lin.zetadot_rate[:, :nd],
           _fd(zdot, lambda k, h: _with_dof(system, st, k, h, rates=True), nd), "zetadot_rate")
    _close(lin.zeta_attitude, _fd(zeta, lambda k, h: _rotated(st, k, h), 3), "zeta_attitude")
    _close(lin.zetadot_attitude, _fd(zdot, lambda k, h: _rotated(st, k, h), 3),
           "zetadot_attitude")
    _close(lin.zeta_origin, _fd(zeta, lambda k, h: st.replace(
        origin=np.asarray(st.origin) + h * np.eye(3)[k]), 3), "zeta_origin")
    nf = iface.n_flaps
    _close(lin.zeta_flap, _fd(lambda b: iface.lattice_kinematics(st, b, rates)[0],
                              lambda k, h: flaps + h * np.eye(nf)[k], nf), "zeta_flap")
    _close(lin.zetadot_flap, _fd(lambda b: iface.lattice_kinematics(st, b, rates)[1],
                                 lambda k, h: flaps + h * np.eye(nf)[k], nf), "zetadot_flap")
    _close(lin.zeta_flap, _fd(lambda r: iface.lattice_kinematics(st, flaps, r)[1],
                              lambda k, h: rates + h * np.eye(nf)[k], nf), "zetadot_flap_rate")
    if m.free_flying:
        _close(lin.zetadot_rate[:, nd:], _fd(zdot, lambda k, h: st.replace(
            beta=np.asarray(st.beta) + h * np.eye(6)[k]), 6), "zetadot_rigid")


def test_force_jacobians(setup):
    system, st, flaps, _, forces, lin = setup
    iface, m = system.interface, system.model
    nd, kz, nf = m.n_dof, system.lattice.n_vertices, iface.n_flaps

    def q(s, f=forces, b=flaps):
        return iface.generalised_forces(s, f, b)

    _close(lin.force, _fd(lambda f: q(st, f.reshape(kz, 3)),
                          lambda k, h: forces.ravel() + h * np.eye(3 * kz)[k], 3 * kz), "force")
    fe = _fd(q, lambda k, h: _with_dof(system, st, k, h), nd)
    _close(lin.force_eta, fe, "force_eta")
    _close(lin.force_eta[:nd], lin.force_eta[:nd].T, "symmetry of force_eta")
    _close(lin.force_attitude, _fd(q, lambda k, h: _rotated(st, k, h), 3), "force_attitude")
    _close(lin.force_flap, _fd(lambda b: q(st, forces, b), lambda k, h: flaps + h * np.eye(nf)[k],
                               nf), "force_flap")


def test_nodal_load_jacobians(setup):
    system, st, flaps, _, forces, lin = setup
    iface, m = system.interface, system.model
    nd, kz, nf = m.n_dof, system.lattice.n_vertices, iface.n_flaps

    def nodal(s, f=forces, b=flaps):
        return iface.nodal_loads(s, f, b).follower

    _close(lin.nodal, _fd(lambda f: nodal(st, f.reshape(kz, 3)),
                          lambda k, h: forces.ravel() + h * np.eye(3 * kz)[k], 3 * kz), "nodal")
    _close(lin.nodal_eta, _fd(nodal, lambda k, h: _with_dof(system, st, k, h), nd), "nodal_eta")
    _close(lin.nodal_attitude, _fd(nodal, lambda k, h: _rotated(st, k, h), 3), "nodal_attitude")
    _close(lin.nodal_flap, _fd(lambda b: nodal(st, forces, b),
                               lambda k, h: flaps + h * np.eye(nf)[k], nf), "nodal_flap")


def test_follower_route_equals_generalised(setup):
    """Linearising through the nodal follower loads and the beam's follower-load stiffness gives
    the same dQ/d eta as the generalised form: force_eta = -dK_follower + N_in nodal_eta."""
    from aeroctrl.beam.assembly import state_tangents

    system, st, flaps, _, forces, lin = setup
    m = system.model
    st0 = st.replace(velocities=np.zeros_like(m.positions), crv_rates=np.zeros_like(m.positions),
                     beta=np.zeros(6))
    lin0 = system.interface.linearise(st0, forces, flaps)
    loads = system.interface.nodal_loads(st0, forces, flaps)
    k_with, _, _ = state_tangents(m, st0, loads, gravity=False)
    k_without, _, _ = state_tangents(m, st0, Loads.zeros(m.n_nodes), gravity=False)
    # the residual's load stiffness is -dQ/d eta at fixed follower loads
    route = -(k_with - k_without)[:, :m.n_dof] + lin0.nodal_follower_input @ lin0.nodal_eta
    if m.free_flying:  # body-fixed vertices are dead loads on the body node: none here
        pass
    _close(route, lin0.force_eta, "follower route")


def test_thesis_tas_layout(clamped_system):
    st = perturbed_state(clamped_system, seed=2)
    lin = clamped_system.interface.linearise(st)
    kz, nd = clamped_system.lattice.n_vertices, clamped_system.model.n_dof
    assert lin.Tas.shape == (6 * kz, 2 * nd)
    assert lin.Tsa.shape == (nd, 3 * kz)
    assert abs(lin.Tsa - lin.zeta_eta.T).max() == 0.0  # clamped: Tsa = zeta_eta^T


def test_mismatched_beam_is_a_clear_error():
    with pytest.raises(CaseError, match=r"beam.elements = 2: .*beam.elements = 3"):
        build_aeroelastic(load_case(wing_case(beam__elements=2)))


def test_elements_follow_the_surface():
    case = load_case(wing_case(aero__spanwise_panels=10))
    assert case.beam.elements == 5
    with pytest.raises(CaseError, match="not a multiple of 2"):
        load_case(wing_case(aero__spanwise_panels=7))
    case = load_case(wing_case(aero__spanwise_panels=7, beam__nodes_per_element=2))
    assert case.beam.elements == 7
    system = build_aeroelastic(case)
    assert system.model.n_nodes == 8


def test_material_frame_loads(free_system):
    """Eq 4.14: f_B = C_BA C_AG sum f per section, in each node's material frame (C_AB =
    C_AN C_BN^T), also on the mirrored image member."""
    from aeroctrl.beam.rotations import crv2rot, quat2rot

    system = free_system
    st = perturbed_state(system, seed=8)
    f = np.random.default_rng(1).normal(size=(system.lattice.n_vertices, 3))
    mat = system.interface.material_loads(st, f)
    cag = quat2rot(np.ascontiguousarray(st.quaternion)).T
    m = system.model
    for n in (m.tip_node(0), m.tip_node(1)):
        c_ab = crv2rot(np.ascontiguousarray(st.crv[n])) @ m.node_offset[n].T
        fb = c_ab.T @ cag @ f[system.interface.vertex_node == n].sum(axis=0)
        assert np.allclose(mat[n, :3], fb, rtol=1e-12, atol=1e-12)


def test_dead_load_form(setup):
    """The dead-load (A frame) nodal form reproduces the generalised maps through the beam's
    input matrix G at the reference (to round-off)."""
    from aeroctrl.beam.linear import input_matrix

    system, st, _, _, _, lin = setup
    g = input_matrix(system.model, st)
    nd = system.model.n_dof
    _close(g @ lin.nodal_dead, lin.force.toarray(), "G nodal_dead")
    _close((g @ lin.nodal_dead_eta)[:nd], lin.force_eta[:nd], "G nodal_dead_eta")
    _close((g @ lin.nodal_dead_flap)[:nd], lin.force_flap[:nd], "G nodal_dead_flap")
