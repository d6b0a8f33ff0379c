"""Where the trimmed linear model departs from the nonlinear plant (the 1.4-2.1 % doublet gap of
tests/coupling/test_trim_flight.py), localised block by block with finite differences.

Case: the swept flying wing at 4 x 8 panels, 6-chord wake, 30 m/s, trimmed with gravity (as in
test_trim_flight.py).  Findings, each a test below:

* the linear blocks that exist are exact: the generalised forces of the trim's vertex forces
  under a rotation of A (``force_attitude``), the one-step UVLM response to that rotation, and
  the quasi-steady force per lattice velocity (the rigid-body ``u``, ``w``) agree with central
  finite differences of the nonlinear functions to round-off;
* the linearised beam (rigid-body rows included, gravity at the trim) driven by the plant's own
  generalised aerodynamic loads reproduces the plant's rigid-body response to 0.1 % of peak:
  the structure is not where the gap is;
* the linear model's load map evaluated on the plant's own states misses 0.2-0.3 % of the lift
  and pitching-moment peaks, and that miss is two terms the linear model does not have: the
  wake's vertex motion (the plant sheds its wake from the moving trailing edge; the linear wake
  is frozen apart from its attached first row) and the translation of the A origin against the
  wake (the linear state has no A-origin position).  Both vanish with the reference
  circulation, i.e. about the untrimmed zero-incidence reference;
* closed loop, through the lightly damped short period, this 0.3 % load miss is the 1.4-1.8 %
  output gap: added to the linear model as a load disturbance it brings heave velocity, pitch
  rate and attitude within 0.4-0.6 % of the plant.

The linear model about a trim now has these terms (:mod:`aeroctrl.coupling.linear.wake`:
wake-vertex displacement states relative to the A origin, convected from the trailing edge, with
the boundary-condition and force derivatives at the reference wake circulation); the last test
compares the frozen-wake model (``physical_model`` without ``wake_motion``), the frozen-wake
model with the missing loads injected, and the model with the wake states.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from aeroctrl import load_case
from aeroctrl.aero.linear import skew
from aeroctrl.beam.assembly import state_residual
from aeroctrl.beam.data import Loads
from aeroctrl.beam.linear import input_matrix, state_space
from aeroctrl.beam.quaternions import quat2rot, quat_multiply
from aeroctrl.coupling import LinearSettings, NonlinearPlant, PlantSettings, build_linear
from aeroctrl.coupling.coordinates import StateLayout
from aeroctrl.coupling.linear import coupled

from ..test_trim_flight import CASE, COARSE, ELEVATOR

STEPS = 60  # 0.57 s: the doublet and one short-period cycle
AMP = 1e-3  # rad: small-signal (the gap is proportional to the input)


@pytest.fixture(scope="module")
def linear():
    return build_linear(load_case(CASE, COARSE), LinearSettings(n_modes=4, gust=False))


def _plant(linear) -> NonlinearPlant:
    return NonlinearPlant(linear.system, PlantSettings(outputs=("pitch_rate",)),
                          reference=linear.trim)


def _generalised(lin, beam, forces, flaps) -> np.ndarray:
    """Generalised aerodynamic forces (n_total,) of vertex forces (N, G) on a beam state."""
    m = lin.system.model
    loads = lin.system.interface.nodal_loads(beam, forces, flaps)
    return state_residual(m, beam, Loads.zeros(m.n_nodes)) - state_residual(m, beam, loads)


def _rotated(beam, h: float, axis: int = 1):
    """The beam with A rotated by ``h`` (rad) about its own ``axis``: C_GA (I + h [e]x)."""
    q0 = np.asarray(beam.quaternion)
    e = np.zeros(3)
    e[axis] = 1.0
    target = quat2rot(q0) @ (np.eye(3) + h * skew(e))
    dq = np.r_[np.cos(h / 2), np.sin(h / 2) * e]
    for q in (quat_multiply(q0, dq), quat_multiply(dq, q0)):
        if np.abs(quat2rot(q) - target).max() < 10 * h * h:
            return beam.replace(quaternion=q)
    raise AssertionError("quaternion convention")


def _load_map(lin):
    """The linear model's generalised aerodynamic loads as a function of its states: the
    pieces of :func:`~aeroctrl.coupling.linear.coupled.physical_model` (N per state)."""
    lm, m = lin.lm, lin.system.model
    pi = lin.physical_interface()
    sc = coupled.condition(lm, None, None)
    lmat = sp.csr_matrix(pi.loads)
    bss = state_space(m, lm.dt * sc.time, lin.state, gravity=True)
    s_mat = coupled._kinematic_inputs(lm, pi, m.n_dof, bss.n_states, sc, True)
    flap_map = sp.hstack([f.matrix for f in lin.flaps], format="csr")
    lc = np.hstack([np.asarray(lmat @ lm.C_gamma), np.asarray(lmat @ lm.C_wake),
                    np.asarray((lm.C_rate.T @ lmat.T).T.toarray())])
    ld_s = np.asarray(lmat @ lm.apply_D(s_mat.toarray()))
    ld_v = np.asarray(lmat @ lm.apply_D(flap_map.toarray()))
    return sc.force, lc, ld_s, ld_v, input_matrix(m, lin.state), np.asarray(pi.force_stiffness)


@pytest.fixture(scope="module")
def doublet(linear):
    """Plant under a 1e-3 rad elevator doublet minus the unforced plant, step by step: its
    generalised aerodynamic loads, the linear load map on its states, its beam states, and
    the force change of its wake's vertex motion (its forces with the unforced plant's wake
    vertices, first row kept on the trailing edge, at its own circulation)."""
    lin = linear
    m, uv, lm = lin.system.model, lin.system.uvlm, lin.lm
    nd = m.n_dof
    q_inf, lc, ld_s, ld_v, g, fs = _load_map(lin)
    ns = ld_s.shape[1]
    u = np.zeros((STEPS, 2))
    u[:10, ELEVATOR] = AMP
    u[10:20, ELEVATOR] = -AMP
    p, p0 = _plant(lin), _plant(lin)
    la = StateLayout(("gamma", "wake_gamma", "gamma_rate"), scaling=lin.scaling)
    lb = StateLayout(("eta", "eta_rate", "beta", "attitude"))
    out = {k: [] for k in ("plant", "map", "beam", "wake")}
    prev = np.zeros(2)
    for k in range(STEPS):
        p.step(u[k])
        p0.step()
        st, st0 = p.state, p0.state
        out["plant"].append(_generalised(lin, st.beam, st.aero.loads.vertex_forces, st.flaps)
                            - _generalised(lin, st0.beam, st0.aero.loads.vertex_forces,
                                           st0.flaps))
        xa = p.linear_state(la) - p0.linear_state(la)
        xs = p.linear_state(lb) - p0.linear_state(lb)
        v = np.ravel([[u[k, i], (u[k, i] - prev[i]) / lm.dt] for i in range(2)])
        prev = u[k]
        loads = q_inf * (lc @ xa + ld_s @ xs + ld_v @ v)
        out["map"].append(g @ loads + fs[:, :nd] @ xs[:nd] + fs[:, nd:] @ xs[ns - 3:])
        out["beam"].append(xs)
        a, a0 = st.aero, st0.aero
        wake = np.array(a0.wake, float)
        te = np.min(np.linalg.norm(wake[:, None] - np.asarray(a0.zeta)[None], axis=2),
                    axis=1) < 1e-9
        wake[te] = np.asarray(a.wake)[te]
        nu = uv.atmosphere(np.asarray(a.zeta), a.time)
        f_ref_wake = uv.vertex_forces(a.zeta, a.zeta_dot, nu, a.gamma, a.gamma_dot, wake,
                                      a.wake_gamma, a.wake_rows)
        out["wake"].append(_generalised(lin, st.beam, a.loads.vertex_forces, st.flaps)
                           - _generalised(lin, st.beam, f_ref_wake, st.flaps))
    res = {k: np.array(v) for k, v in out.items()}
    res["dt"] = p.dt
    return res


def test_attitude_blocks_are_the_finite_differences(linear):
    """A rotation of A about y at the trim: the generalised forces of the fixed trim forces
    (``force_attitude``) and the one-step vertex forces of the linear UVLM on the rotated
    lattice (``zeta_attitude``, ``zetadot_attitude``) against central differences (h = 1e-5
    rad) of the interface and of one nonlinear UVLM step from the trim.  Bound 1e-6 of the
    largest entry (central-difference truncation h^2 and round-off / h; measured 2e-11, 7e-11)."""
    lin = linear
    sysm, nd, lm, li = lin.system, lin.system.model.n_dof, lin.lm, lin.interface
    flaps, h = lin.trim.flaps, 1e-5
    ref = lin.trim.reference_aero(sysm)
    f0 = np.asarray(ref.loads.vertex_forces)
    fd = (_generalised(lin, _rotated(lin.state, h), f0, flaps)
          - _generalised(lin, _rotated(lin.state, -h), f0, flaps)) / (2 * h)
    fa = np.asarray(li.force_attitude)[:, 1]
    assert np.abs(fd - fa).max() < 1e-6 * np.abs(fa).max(), np.abs(fd - fa).max()
    df = []
    for s in (h, -h):
        z, zd = sysm.interface.lattice_kinematics(_rotated(lin.state, s), flaps,
                                                  np.zeros_like(flaps))
        df.append(np.asarray(sysm.uvlm.step(ref, z, zd)[0].loads.vertex_forces).ravel())
    df_nl = (df[0] - df[1]) / (2 * h)
    mats = lm.matrices(sparse=True)
    e, g, c, d = (sp.csc_matrix(mats[k]) for k in ("E", "G", "C", "D"))
    sc, n3 = lin.scaling, 3 * lm.n_vertices
    u = np.zeros(3 * n3)
    u[:n3] = np.asarray(li.zetadot_attitude)[:, 1] / (2 * sc.velocity)
    u[n3:2 * n3] = np.asarray(li.zeta_attitude)[:, 1] / sc.chord
    df_l = sc.density * sc.velocity**2 * sc.chord**2 * (c @ spla.spsolve(e, g @ u) + d @ u)
    assert np.abs(df_nl - df_l).max() < 1e-6 * np.abs(df_nl).max(), np.abs(df_nl - df_l).max()
    # the rigid x row: the trim's lift along z_A (W cos(alpha): the trim balances n_z to
    # 1e-6) rotated onto x_A by the pitch rotation (measured -1491.7 N; weight 1501.9 N)
    assert fa[nd] == pytest.approx(-lin.trim.weight * np.cos(lin.trim.alpha), rel=1e-4)


def test_lattice_velocity_gain_is_the_steady_finite_difference(linear):
    """Quasi-steady total force per uniform lattice velocity along x and z (the rigid-body
    ``u`` and ``w``, N per m/s) at the trim: the linear UVLM's DC gain against central
    differences (h = 1e-4 m/s) of the nonlinear steady solution on the trimmed lattice, bound
    1e-6 relative (measured agreement to all printed digits: -1.809/-99.915 and 33.806/-619.873;
    the lift per u is 2 L / V = 99.9 N s/m)."""
    lin = linear
    lm, uv, sc = lin.lm, lin.system.uvlm, lin.scaling
    ref = lin.trim.reference_aero(lin.system)
    z0, zd0 = np.asarray(ref.zeta), np.asarray(ref.zeta_dot)
    mats = lm.matrices(sparse=True)
    e, f, g, c, d = (sp.csc_matrix(mats[k]) for k in ("E", "F", "G", "C", "D"))
    n3, h = 3 * lm.n_vertices, 1e-4
    for j in (0, 2):
        dv = np.zeros(3)
        dv[j] = h
        fp = np.asarray(uv.steady(z0, zd0 + dv).loads.vertex_forces).sum(axis=0)
        fm = np.asarray(uv.steady(z0, zd0 - dv).loads.vertex_forces).sum(axis=0)
        fd = (fp - fm) / (2 * h)
        u = np.zeros(3 * n3)
        u[:n3] = np.tile(dv, lm.n_vertices) / (2 * sc.velocity)
        y = c @ spla.spsolve(sp.csc_matrix(e - f), g @ u) + d @ u
        lin_gain = sc.density * sc.velocity**2 * sc.chord**2 * y.reshape(-1, 3).sum(0) / h
        assert np.abs(fd - lin_gain).max() < 1e-6 * np.abs(fd).max(), (j, fd, lin_gain)


def test_the_linear_beam_follows_the_plants_loads(linear, doublet):
    """The linear beam about the trim (route (b)'s, gravity's stiffness included, without the
    aerodynamic load stiffness: the plant's loads already hold it) driven by the plant's
    generalised aerodynamic loads reproduces the plant's heave velocity, pitch rate and
    attitude to 0.2 % of their peaks (measured 0.05, 0.03, 0.03 %): an order below the 1.4-2.1 %
    output gap, so the structure and rigid-body linearisation are not its source."""
    lin = linear
    m = lin.system.model
    nd = m.n_dof
    bss = state_space(m, doublet["dt"], lin.state, alpha=0.0, gravity=True)
    g = input_matrix(m, lin.state)
    un = np.linalg.lstsq(g, doublet["plant"].T, rcond=None)[0].T
    assert np.abs(g @ un.T - doublet["plant"].T).max() < 1e-12 * np.abs(doublet["plant"]).max()
    x, xs, prev = np.zeros(bss.E.shape[0]), [], np.zeros(g.shape[1])
    for uk in un:
        x = np.linalg.solve(bss.E, bss.A @ x + bss.B @ prev - bss.F @ uk)
        prev = uk
        xs.append(x)
    xs, xb = np.array(xs), doublet["beam"]
    cols = [2 * nd + 2, 2 * nd + 4, 2 * nd + 7]  # w, q, theta
    err = np.abs(xs - xb)[:, cols].max(axis=0) / np.abs(xb)[:, cols].max(axis=0)
    assert np.all(err < 2e-3), err


def test_the_load_gap_is_the_wake_motion_and_the_origin_translation(doublet):
    """The linear load map on the plant's own states misses lift and pitching moment by
    0.1-0.5 % of their peaks (measured 0.20 %, 0.33 %).  Subtracting the force change of the
    plant's wake vertex motion (the nonlinear UVLM's forces with and without it, at the plant's
    circulation) leaves a remainder that is a fixed combination of the A origin's axial and
    heave displacement (least squares over the run; residual below 10 %, measured 3.9 % and
    3.7 %; -21.7 N of z force and +37.7 N m of pitching moment per metre of heave), whereas
    neither term alone fits the miss (residuals above 50 %; measured 86 %, 84 % for the
    displacement alone, 76 %, 72 % for the wake motion alone).  Neither is in the linear
    model: its wake is frozen (first row attached) and its state has no A-origin position."""
    nd = (doublet["beam"].shape[1] - 9) // 2
    e = doublet["plant"] - doublet["map"]
    rem = e - doublet["wake"]
    xb, dt = doublet["beam"], doublet["dt"]
    disp = np.c_[np.cumsum(xb[:, 2 * nd]), np.cumsum(xb[:, 2 * nd + 2])] * dt
    for row in (nd + 2, nd + 4):  # the z force and the pitching moment
        rel = np.abs(e[:, row]).max() / np.abs(doublet["plant"][:, row]).max()
        assert 1e-3 < rel < 5e-3, rel
        c, *_ = np.linalg.lstsq(disp, rem[:, row], rcond=None)
        fit = np.linalg.norm(rem[:, row] - disp @ c) / np.linalg.norm(rem[:, row])
        assert fit < 0.1, (row, fit, c)
        c0, *_ = np.linalg.lstsq(disp, e[:, row], rcond=None)
        assert np.linalg.norm(e[:, row] - disp @ c0) / np.linalg.norm(e[:, row]) > 0.5
        assert np.linalg.norm(rem[:, row]) / np.linalg.norm(e[:, row]) > 0.5


def test_the_two_terms_are_the_closed_loop_gap(linear, doublet):
    """The frozen-wake linear model about the trim (route (b), no Newmark damping, no wake-vertex
    states) under the same doublet, with the plant's missing loads added as a generalised-force
    disturbance (through the beam's load input): without it, its heave velocity, pitch rate and
    attitude differ from the plant by about the 1 % target (measured 1.51, 0.97, 1.64 % of peak
    on the refitted geometry with the lumped inertias; 1.44, 1.53, 1.80 % before, the gap of
    test_trim_flight.py then); with the wake-motion force term plus, per row, the least-squares
    fit of the remainder on the A origin's axial and heave displacement (a diagnostic fit, 2
    coefficients per row over the run) they agree within 1 % (measured 0.33, 0.34, 0.48 %:
    2.8-4.5x closer). The rest is presumably the same two geometric terms' effect on the
    circulation (the boundary condition), which a force disturbance cannot carry. The linear
    model with the wake-vertex states (``lin.physical``, no disturbance) agrees within 1 % too
    (measured 0.069, 0.044, 0.068 % over this 60-step run, 22-24x closer than the frozen wake:
    the terms of the injection plus their effect on the circulation).  Bounds: the injected and
    the wake-state models within 1 %, and at least 2x / 10x closer than the frozen wake."""
    lin = linear
    m = lin.system.model
    nd = m.n_dof
    frozen = coupled.physical_model(lin.lm, m, lin.physical_interface(), lin.basis,
                                    state=lin.state, flaps=lin.flaps, gravity=True,
                                    flap_rate=lin.settings.flap_rate, sparse=False,
                                    weight=lin.trim.weight)
    x0 = coupled.physical_state_slices(lin.lm, m, None)["eta"].start
    bss = state_space(m, doublet["dt"], lin.state, alpha=0.0, gravity=True)
    ns = bss.n_states
    g = input_matrix(m, lin.state)
    u = np.zeros((STEPS, 2))
    u[:10, ELEVATOR] = AMP
    u[10:20, ELEVATOR] = -AMP
    xb = doublet["beam"]
    miss = doublet["plant"] - doublet["map"]
    disp = np.c_[np.cumsum(xb[:, 2 * nd]), np.cumsum(xb[:, 2 * nd + 2])] * doublet["dt"]
    rem = miss - doublet["wake"]
    coef, *_ = np.linalg.lstsq(disp, rem, rcond=None)
    assert np.linalg.norm(rem - disp @ coef) / np.linalg.norm(rem) < 0.2
    cols = [2 * nd + 2, 2 * nd + 4, 2 * nd + 7]  # w, q, theta
    errs = {}
    wake_model = lin.physical(newmark_damping=0.0, sparse=False)
    assert wake_model.E.shape[0] > frozen.E.shape[0]  # the wake states are appended
    for name, dist, sysd in (("none", np.zeros_like(miss), frozen),
                             ("terms", doublet["wake"] + disp @ coef, frozen),
                             ("model", np.zeros_like(miss), wake_model)):
        a_mat, b_mat = np.asarray(sysd.A), np.asarray(sysd.B)
        lu = sla.lu_factor(np.asarray(sysd.E))
        un = np.linalg.lstsq(g, dist.T, rcond=None)[0].T
        x, prev, xs = np.zeros(a_mat.shape[0]), np.zeros(g.shape[1]), []
        for k in range(STEPS):
            rhs = a_mat @ x + b_mat @ u[k]  # the command at sample k is the input w[k+1]
            rhs[x0:x0 + ns] += bss.B @ prev - bss.F @ un[k]
            prev = un[k]
            x = sla.lu_solve(lu, rhs)
            xs.append(x[x0:x0 + ns])
        xs = np.array(xs)
        errs[name] = np.abs(xs - xb)[:, cols].max(axis=0) / np.abs(xb)[:, cols].max(axis=0)
    assert np.all(errs["none"] > 0.008), errs
    assert np.all(errs["terms"] < 0.01) and np.all(errs["none"] > 2.0 * errs["terms"]), errs
    assert np.all(errs["model"] < 0.01) and np.all(errs["none"] > 10.0 * errs["model"]), errs
