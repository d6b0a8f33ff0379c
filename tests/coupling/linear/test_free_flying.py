"""The free-flying coupled linear model (route (b) with the rigid-body states of eq 3.38).

Reference: undeformed, unloaded, zero-incidence flight without gravity (the A frame at rest in
G, the air moving at ``V`` along x_G).

* Aerodynamics off (rho = 0): the structural block is the beam's eq 3.38 model, bit for bit, the
  aerodynamics do not act on it, and the nine zero-frequency modes are there.
* The coupling blocks against the nonlinear interface: the lattice kinematics of the body
  velocity, angular rate and attitude (central differences of ``Interface.lattice_kinematics``)
  and the rigid-body rows of the load map (the nonlinear generalised forces, linear in the
  vertex forces).
* A rigid (very stiff), heavy, flat wing: the rigid-body eigenvalues of the linear model against
  the quasi-steady rigid aircraft whose aerodynamic derivatives are central differences of the
  nonlinear steady UVLM (same lattice and wake) -- short period, roll subsidence, the zero
  eigenvalues of the modes no aerodynamic force resists; and the plunge estimate
  ``-rho V S CL_alpha / (2 m)``.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sl

from aeroctrl import load_case
from aeroctrl.beam.linear import state_space
from aeroctrl.beam.rigid import mass_properties
from aeroctrl.beam.rotations import quat2rot, rot2quat, skew
from aeroctrl.coupling.linear.build import LinearSettings, build_linear
from aeroctrl.coupling.linear.coupled import _kinematic_inputs, physical_state_slices

V, RHO = 20.0, 1.0  # m/s, kg/m^3


def _flat_wing(stiff: float = 1.0, mass: float = 50.0) -> dict:
    """Rectangular, flat, mirrored wing, 2 x 4 m per side, free flying; CoG at 20 % chord
    (ahead of the quarter chord: statically stable)."""
    return {
        "name": "free_flat_wing",
        "flight": {"velocity": V, "density": RHO},
        "aero": {"chordwise_panels": 4, "spanwise_panels": 4, "wake_chords": 8.0},
        "surfaces": [{"name": "wing", "span": 4.0, "chord": 1.0, "elastic_axis": 0.2,
                      "mirror": True}],
        "beam": {"surface": "wing", "nodes_per_element": 3, "boundary": "free_flying",
                 "EA": 1e9 * stiff, "GA": 1e9 * stiff, "GJ": 1e8 * stiff, "EI2": 1e8 * stiff,
                 "EI3": 1e9 * stiff, "mass_per_length": mass, "I1": 0.1 * mass,
                 "centre_of_mass": 0.2},
    }


@pytest.fixture(scope="module")
def flat():
    return build_linear(load_case(_flat_wing()), LinearSettings(n_modes=2, gust=False))


def _continuous(sys):
    lam = sl.eigvals(np.asarray(sys.A), np.asarray(sys.E))
    lam = lam[np.isfinite(lam) & (np.abs(lam) > 0)]
    return np.log(lam.astype(complex)) / sys.time_step_seconds


def test_without_aerodynamics_it_is_the_beam_model_of_eq_3_38(flat):
    """rho -> 0 (1e-300: a Scaling needs rho > 0, so the aerodynamic terms are 1e-300 of their
    size and underflow against the beam's): the beam rows and columns are eq 3.38 to 1e-280
    relative (nothing but those terms differs), the aerodynamic states do not drive them
    (below 1e-280 in E and A: the loads are q_inf times them, q_inf ~ 4e-298), and the nine
    zero-frequency modes (v_A, omega_A, Theta) are eigenvalues at 1 (semi-simple up to the
    omega -> Theta chains: measured 7e-9, bound 1e-6; the next, of the aerodynamics, beyond
    0.01: measured 0.11)."""
    model = flat.system.model
    sys = flat.physical(density=1e-300, sparse=False)
    sl_ = physical_state_slices(flat.lm, model)
    x0 = sl_["eta"].start
    bss = state_space(model, flat.sample_time, flat.state,
                      alpha=flat.case.beam.newmark_damping, gravity=False)
    ns = bss.n_states
    assert ns == 2 * model.n_dof + 9
    assert sl_["attitude"].stop == x0 + ns
    e, a = np.asarray(sys.E), np.asarray(sys.A)
    for ours, ref in ((e, bss.E), (a, bss.A)):
        assert np.abs(ours[x0:x0 + ns, x0:x0 + ns] - ref).max() <= 1e-280 * np.abs(ref).max()
        assert np.abs(ours[x0:x0 + ns, :x0]).max() <= 1e-280
    z = sl.eigvals(a, e)
    d = np.sort(np.abs(z[np.isfinite(z)] - 1.0))
    assert d[8] < 1e-6 and d[9] > 1e-2, d[:10]


def test_rigid_body_kinematics_against_the_nonlinear_interface(flat):
    """The columns of ``v_A``, ``omega_A`` and ``Theta`` in the aerodynamic input map equal
    central differences (step 1e-6) of the nonlinear lattice kinematics: the map is linear
    in ``v_A`` and ``omega_A`` at fixed attitude (round-off) and the attitude's truncation is
    O(h^2) ~ 1e-12 of the lattice size; bound 1e-8 relative."""
    system, lm, sc = flat.system, flat.lm, flat.scaling
    model = system.model
    nd = model.n_dof
    ns = 2 * nd + 9
    s = _kinematic_inputs(lm, flat.physical_interface(), nd, ns, sc, True).toarray()
    n3 = 3 * lm.n_vertices
    st = flat.state
    c0 = quat2rot(np.ascontiguousarray(st.quaternion))
    h = 1e-6
    for j in range(9):
        def kin(sign, j=j):
            if j < 6:
                b = np.zeros(6)
                b[j] = sign * h
                return system.interface.lattice_kinematics(st.replace(beta=b))
            th = np.zeros(3)
            th[j - 6] = sign * h
            q = rot2quat(np.ascontiguousarray(c0 @ sl.expm(skew(th))))
            return system.interface.lattice_kinematics(st.replace(quaternion=q))
        (zp, zdp), (zm, zdm) = kin(1.0), kin(-1.0)
        col = 2 * nd + j
        dz = (zp - zm).ravel() / (2 * h) / sc.chord
        dzd = (zdp - zdm).ravel() / (2 * h) * (sc.time / sc.chord)
        scale = max(np.abs(dz).max(), np.abs(dzd).max())
        assert scale > 0
        assert np.abs(s[n3:2 * n3, col] - dz).max() <= 1e-8 * scale, j
        assert np.abs(s[:n3, col] - dzd).max() <= 1e-8 * scale, j


def test_rigid_body_load_rows_are_the_nonlinear_generalised_forces(flat):
    """The loads enter through the beam's ``G``: ``G @ nodal_dead`` equals the nonlinear
    generalised forces of random vertex forces, the six rigid-body rows (resultant force and
    moment about the A origin, A frame) included; linear in the forces, so round-off (1e-12)."""
    from aeroctrl.beam.linear import input_matrix

    system = flat.system
    st = flat.state
    g = input_matrix(system.model, st)
    f = np.random.default_rng(3).normal(size=(flat.lm.n_vertices, 3))
    ref = system.interface.generalised_forces(st, f)
    ours = g @ (flat.physical_interface().loads @ f.ravel())
    assert np.abs(ours - ref).max() <= 1e-12 * np.abs(ref).max()
    assert np.abs(ref[-6:]).max() > 0.1 * np.abs(ref).max()


def _quasi_steady_derivatives(lin, h: float = 1e-5) -> np.ndarray:
    """``d [F_A; M_A] / d [v_A; omega_A; Theta]`` (6, 9) of the nonlinear steady UVLM (same
    lattice and wake as the linear model) by central differences: the columns of heave
    velocity, roll and pitch rate and pitch attitude; the others are zero at zero incidence
    (no lift to tilt or scale; the linear model's six zero eigenvalues confirm it)."""
    system = lin.system
    st = lin.state
    c0 = quat2rot(np.ascontiguousarray(st.quaternion))
    out = np.zeros((6, 9))
    for j in (2, 3, 4, 7):
        loads = []
        for sign in (1.0, -1.0):
            if j < 6:
                b = np.zeros(6)
                b[j] = sign * h
                sj = st.replace(beta=b)
            else:
                th = np.zeros(3)
                th[j - 6] = sign * h
                sj = st.replace(quaternion=rot2quat(np.ascontiguousarray(c0 @ sl.expm(skew(th)))))
            zeta, zeta_dot = system.interface.lattice_kinematics(sj)
            f = system.uvlm.loads(system.uvlm.steady(zeta, zeta_dot)).vertex_forces
            loads.append(system.interface.generalised_forces(sj, f)[-6:])
        out[:, j] = (loads[0] - loads[1]) / (2 * h)
    return out


def _rigid_comparison(mass: float) -> tuple[complex, complex, float, float, np.ndarray, float]:
    """Short period and roll subsidence, quasi-steady vs linear, for a wing of ``mass``
    kg/m; also the linear model's eigenvalues below 30 rad/s and ``CL_alpha``."""
    lin = build_linear(load_case(_flat_wing(mass=mass)), LinearSettings(n_modes=2, gust=False))
    body = mass_properties(lin.system.model, lin.state)
    d = _quasi_steady_derivatives(lin)
    # heave velocity and pitch attitude give the same angle of attack (z up, nose-up Theta_y):
    # Z_w = -Z_theta / V; central differences of a smooth map, 1e-6 relative
    assert d[2, 2] == pytest.approx(-d[2, 7] / V, rel=1e-6)
    ac = np.zeros((9, 9))
    ac[:6] = np.linalg.solve(body.mass_matrix(), d)
    ac[6:, 3:6] = np.eye(3)
    s_qs = np.linalg.eigvals(ac)
    s_lin = _continuous(lin.physical(sparse=False))
    rigid = s_lin[np.abs(s_lin) < 8.0]  # below the aerodynamic lags and the elastic modes
    sp_qs = s_qs[s_qs.imag > 1e-6]
    roll_qs = s_qs[np.abs(s_qs.imag) <= 1e-6].real.min() + 0j
    assert sp_qs.size == 1
    near = [rigid[np.argmin(np.abs(rigid - x))] for x in (sp_qs[0], roll_qs)]
    cla = d[2, 7] / (0.5 * RHO * V**2 * 8.0)  # lift (z up) per radian nose-up attitude
    return sp_qs[0], near[0], roll_qs, near[1], rigid, cla


def test_rigid_wing_against_the_quasi_steady_rigid_aircraft():
    """Very stiff, heavy flat wing (elastic modes > 70 Hz): the rigid-body eigenvalues of the
    linear model against the quasi-steady rigid aircraft ``M_rb [v; omega]' = D [v; omega;
    Theta]``, ``Theta' = omega`` (``D`` from the nonlinear steady UVLM).

    Their difference is the unsteady aerodynamics (wake lag, added mass), which vanish with the
    reduced frequency ``k = |s| c / (2 V)``: so the check is the convergence as the mass (per
    length, 50 -> 200 kg/m) is raised and ``k`` halves.  Measured: short period 8.6 % -> 4.1 %
    of ``|s|`` (k = 0.076 -> 0.037: first order in k, ratio 2.1, bound 1.6-2.6 and error
    < 1.5 k), roll subsidence 0.21 % -> 0.04 % (k ~ 0.018 -> 0.005: higher order; bound 1 %).
    Nine eigenvalues below 8 rad/s in the linear model, six of them zero (forward and lateral
    velocity, yaw rate, the attitudes combined with them: no aerodynamic force at zero
    incidence without gravity; |s| < 1e-4 1/s).  The plunge estimate
    ``-rho V S CL_alpha / (2 m)`` is ``Z_w / m`` (checked through ``Z_w = -Z_theta / V``);
    ``CL_alpha`` of this aspect-ratio-8 lattice is measured 4.83 (lifting line: 5.0)."""
    errs = []
    for mass in (50.0, 200.0):
        sp_qs, sp_lin, roll_qs, roll_lin, rigid, cla = _rigid_comparison(mass)
        assert rigid.size == 9 and np.sum(np.abs(rigid) < 1e-4) == 6, np.sort_complex(rigid)
        k = abs(sp_qs) * 0.5 / V
        err = abs(sp_lin - sp_qs) / abs(sp_qs)
        assert err < 1.5 * k, (mass, sp_qs, sp_lin, k)
        assert abs(roll_lin - roll_qs) <= 0.01 * abs(roll_qs), (roll_qs, roll_lin)
        assert 4.0 < cla < 2 * np.pi * 8 / 10
        errs.append(err)
    assert 1.6 < errs[0] / errs[1] < 2.6, errs


def _roots_near(lin, v: float, s_guess: complex, k: int = 4) -> np.ndarray:
    """The ``k`` eigenvalues ``s = ln(z) / dt`` (1/s) of the model at ``v`` nearest ``s_guess``
    (shift-invert about ``z = exp(s_guess dt)``, one sparse LU)."""
    import scipy.sparse as sp
    import scipy.sparse.linalg as spla

    sys = lin.physical(velocity=v)
    dt = sys.time_step_seconds
    a, e = sp.csc_matrix(sys.A), sp.csc_matrix(sys.E)
    sig = np.exp(s_guess * dt)
    lu = spla.splu((a - sig * e).astype(complex).tocsc())
    op = spla.LinearOperator(a.shape, matvec=lambda x: lu.solve(e @ x), dtype=complex)
    z = sig + 1.0 / spla.eigs(op, k=k, return_eigenvectors=False)
    return np.log(z) / dt


def test_swept_flying_wing_body_freedom_flutter_at_a_coarse_lattice():
    """The SFW (4 x 4 panels per side, 6-chord wake, rho = 1.225, undeformed reference without
    gravity): the short period is a damped symmetric root whose frequency rises with speed
    (measured 2.09 Hz at 30 m/s, 3.12 Hz at 38), and the first symmetric bending root (5.19 Hz
    in vacuo with these 4 modes; 4.68 Hz at 30 m/s, falling towards it: 4.07 Hz at 38) merges
    with it and the merged root crosses into the right half plane between 38 and 42 m/s (Re s
    = -2.31, -3.39 at 30, 38 m/s; +0.96 at 3.65 Hz at 42, +3.20 at 3.73 Hz at 46, its damped
    partner -11.5 1/s at 3.85 Hz): body-freedom flutter.  Signs and the direction of travel
    only: the speed itself depends on the lattice, see studies/sfw_bff_linear.py.  The bands
    (2.5-6 Hz for the bending root, 1.5-3.5 Hz near 2.5 Hz for the short period) separate the
    two roots at 30 and 38 m/s by at least 0.38 Hz on either side."""
    case = load_case("models/swept_flying_wing.toml",
                     {"aero.chordwise_panels": 4, "aero.spanwise_panels": 4,
                      "aero.wake_chords": 6.0})
    lin = build_linear(case, LinearSettings(n_modes=4, gust=False))

    def bending(v):
        r = _roots_near(lin, v, -2.0 + 2j * np.pi * 4.2)
        r = r[(r.imag > 2 * np.pi * 2.5) & (r.imag < 2 * np.pi * 6.0)]
        return r[np.argmax(r.real)]

    def short_period(v):
        r = _roots_near(lin, v, -3.0 + 2j * np.pi * 2.5)
        r = r[(r.imag > 2 * np.pi * 1.5) & (r.imag < 2 * np.pi * 3.5)]
        return r[np.argmin(np.abs(r.imag - 2 * np.pi * 2.5))]

    b30, b46 = bending(30.0), bending(46.0)
    assert b30.real < -1.0 and b46.real > 0.0, (b30, b46)
    assert b46.imag < b30.imag
    s30, s38 = short_period(30.0), short_period(38.0)
    assert s30.real < 0 and s38.real < 0 and s38.imag > s30.imag, (s30, s38)


def test_a_translation_of_the_a_origin_does_not_act_at_the_planar_reference(flat):
    """The A origin's position is no state (as in eq 3.38): at the planar, unloaded reference a
    uniform translation of the lattice changes neither the boundary condition nor the forces of
    the linear UVLM (exact zeros), while a pitch rotation does (order 1)."""
    import scipy.sparse as sp

    lm, li = flat.lm, flat.interface
    n3 = 3 * lm.n_vertices

    def response(col):
        s = np.zeros((9 * lm.n_vertices, 1))
        s[n3:2 * n3, 0] = col / lm.scaling.chord
        g = lm.apply_G1(sp.csr_matrix(s))
        g = g.toarray() if sp.issparse(g) else np.asarray(g)
        return np.abs(g).max(), np.abs(np.asarray(lm.apply_D(s))).max()

    for ax in range(3):
        assert response(li.zeta_origin[:, ax]) == (0.0, 0.0)
    assert response(li.zeta_attitude[:, 1])[0] > 0.1


def test_modal_route_with_the_rigid_body_modes_is_the_physical_route():
    """Route (a) with the six rigid-body modes kept (modes over ``[eta; int v_A; int
    omega_A]``, the attitude as ``int omega_A``) and every elastic mode, trapezoidal structure:
    the same equations as route (b) in other coordinates, so the same rigid-body eigenvalues
    (short period, roll subsidence: bound 1e-6 relative, measured 5e-10; the extra three
    zero eigenvalues are the translation integrals that act on nothing).  With two elastic modes
    and the thesis's zero-order hold the roots move by 1.0 % (the ZOH's one-step lag and
    the truncation): bound 3 %."""
    case = load_case(_flat_wing())
    lin2 = build_linear(case, LinearSettings(n_modes=2, gust=False))
    n_all = lin2.system.model.n_total - 6
    lin = build_linear(case, LinearSettings(n_modes=n_all, gust=False, scheme="newmark"))
    assert np.all(lin.basis.frequencies_hz[:6] == 0.0)

    def rigid(sys):
        s = _continuous(sys)
        s = s[(np.abs(s) < 8.0) & (np.abs(s) > 1e-3)]
        return np.sort_complex(s)

    ref = rigid(lin.physical(sparse=False))
    assert ref.size == 3
    modal = rigid(lin.modal(sparse=False))
    assert modal.size == 3 and np.abs(modal - ref).max() <= 1e-6 * np.abs(ref).max(), (modal, ref)
    zoh = rigid(lin2.modal(sparse=False))
    assert zoh.size == 3 and np.abs(zoh - ref).max() <= 0.03 * np.abs(ref).max(), (zoh, ref)


def test_flutter_command_refuses_a_free_flying_case_in_one_line(capsys):
    """`aeroctrl flutter` does not track rigid-body modes yet: a clear one-line error (exit
    status 2), not an unverified sweep."""
    from aeroctrl.cli import main

    assert main(["flutter", "models/swept_flying_wing.toml", "--speeds", "30:40:10"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "free_flying" in err[0]
