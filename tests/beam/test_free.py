"""The unconstrained beam: rigid-body modes, free-free frequencies, mass properties."""

import numpy as np
import pytest

from aeroctrl.beam import build_beam, linearise
from aeroctrl.beam.rigid import free_modes, mass_properties, rigid_body_modes
from aeroctrl.case.beam import parse_beam

L, MU = 4.0, 1.5
EI2, EI3, GJ, I1 = 2.0e4, 8.0e4, 3.0e3, 0.02
BETA_L = np.array([4.73004074, 7.85320462, 10.99560784, 14.13716549])  # free-free roots


def _uniform(boundary: str, elements: int = 16, **extra):
    # slender, shear-rigid uniform beam along y with small bending rotary inertia
    table = dict(start=[0, 0, 0], end=[0, L, 0], elements=elements, EA=1e9, GA=1e9, GJ=GJ,
                 EI2=EI2, EI3=EI3, mass_per_length=MU, I1=I1, I2=1e-5, I3=1e-5,
                 boundary=boundary)
    table.update(extra)
    return build_beam(parse_beam(table, "t"))


def _closed_form_errors(f: np.ndarray) -> np.ndarray:
    """Relative errors of the nearest computed frequency to each closed-form value."""
    targets = [b**2 / (2 * np.pi * L**2) * np.sqrt(ei / MU) for ei in (EI2, EI3) for b in BETA_L]
    targets += [k / (2 * L) * np.sqrt(GJ / I1) for k in (1, 2, 3)]
    return np.array([np.min(np.abs(f / t - 1)) for t in targets])


@pytest.mark.parametrize("boundary", ["free", "free_flying"])
def test_free_free_frequencies_match_closed_form(boundary):
    # Euler-Bernoulli free-free bending f = (beta L)^2 / (2 pi L^2) sqrt(EI/m), beta L = 4.7300,
    # 7.8532, 10.9956, 14.1372, in both planes, and free-free torsion f = k/(2L) sqrt(GJ/I1).
    # 16 quadratic elements, measured relative errors: bending about y_B 2e-6, 7e-5, 3.5e-4,
    # 1.05e-3, about z_B 2.5e-5, 1.9e-5, 1.7e-4, 7.3e-4, torsion 1e-6, 1.6e-5, 8.2e-5.  They are
    # discretisation (falling ~16-fold when the elements are doubled from 8: O(h^4), checked
    # below), the Timoshenko shift (beta_k)^2 (EI/GA + I2/m) / 2 <= 1e-4 and eigensolver
    # round-off ~2e-5 (GA = 1e9 against EI ~ 1e4).  Tolerances: about 2x the measured errors.
    f = free_modes(_uniform(boundary), 24)[1]
    err = _closed_form_errors(f)
    tol = np.array([4e-5, 2e-4, 1e-3, 2.5e-3] * 2 + [2e-5, 1e-4, 2e-4])
    assert np.all(err < tol), err
    coarse = _closed_form_errors(free_modes(_uniform(boundary, elements=8), 24)[1])
    # discretisation-dominated modes (bending 3-4 in both planes) converge at least 8-fold
    assert np.all(err[[2, 3, 6, 7]] < coarse[[2, 3, 6, 7]] / 8), (err, coarse)


@pytest.mark.parametrize("boundary", ["free", "free_flying"])
def test_rigid_body_modes_are_clean_and_separate(boundary):
    # six mass-orthonormal rigid-body modes in the null space of K (to round-off of the 1e9 N
    # axial/shear terms: |K X| <= 1e-13 |K| |X|), elastic modes M-orthogonal to them
    # (round-off, 1e-12)
    model = _uniform(boundary, elements=6)
    x, axes = rigid_body_modes(model)
    lin = linearise(model)
    assert np.abs(x.T @ lin.M @ x - np.eye(6)).max() < 1e-12
    assert np.abs(lin.K @ x).max() < 1e-13 * np.abs(lin.K).max() * np.abs(x).max()
    rigid, f, phi = free_modes(model, 10)
    assert np.abs(rigid.T @ lin.M @ phi).max() < 1e-12
    assert np.abs(phi.T @ lin.M @ phi - np.eye(10)).max() < 1e-12
    assert f[0] > 20.0  # the first elastic mode (25.7 Hz), not a round-off zero
    # principal axes of a beam along y: the smallest moment is about y
    assert abs(abs(axes[1, 0]) - 1.0) < 1e-12


def test_mass_properties_of_a_uniform_beam():
    # closed form for a uniform beam from the origin along y with mass offset xi = (0, 0.1, 0.2)
    # in its material frame (x_B along y, z_B along z, y_B = z x y = -x): m = mu L,
    # c = (-0.1, L/2, 0.2), inertia about c: m L^2/12 + sectional terms; quadrature is exact
    # (3 Gauss points on quadratic fields) so round-off, 1e-12 relative
    xi = np.array([0.0, 0.1, 0.2])
    model = _uniform("free_flying", elements=3, mass_offset=list(xi), I1=0.2, I2=0.1, I3=0.05)
    body = mass_properties(model)
    assert abs(body.mass - MU * L) < 1e-12 * MU * L
    c = np.array([-xi[1], L / 2, xi[2]])
    assert np.abs(body.centre_of_mass - c).max() < 1e-12
    # inertia about the centre of mass: the rod's m L^2/12 about x and z, plus the sectional
    # inertia at the reference line (I1 about y, I2 about x, I3 about z per unit length) moved to
    # the centroid (minus mu (|xi|^2 I - xi xi^T) per unit length, in A components)
    xa = np.array([-xi[1], 0.0, xi[2]])
    j_sec = np.diag([0.1, 0.2, 0.05]) * L - MU * L * (xa @ xa * np.eye(3) - np.outer(xa, xa))
    j_rod = MU * L**3 / 12 * np.diag([1.0, 0.0, 1.0])
    assert np.abs(body.inertia_cg - (j_sec + j_rod)).max() < 1e-12 * MU * L**3


# ---------------------------------------------------------------------------------------------
# nonlinear dynamics of the free-flying beam


def _flying(stiffness: float | None = None, elements: int = 2):
    # a 2 m free-flying beam along y, anisotropic, with a centroid offset; flexible (first
    # free-free modes 8.6 and 10.6 Hz) unless a uniform section stiffness is given
    s = stiffness
    table = dict(start=[0, 0, 0], end=[0, 2.0, 0], elements=elements,
                 EA=s or 1e5, GA=s or 1e5, GJ=s or 60.0, EI2=s or 100.0, EI3=s or 150.0,
                 mass_per_length=1.0, I1=0.01, I2=0.005, I3=0.005, mass_offset=[0, 0.02, 0.01],
                 boundary="free_flying")
    return build_beam(parse_beam(table, "f"))


SPIN = np.array([0.3, -0.2, 0.1, 0.4, 1.5, -0.3])  # v_A (m/s), omega_A (rad/s): a tumble


def _drifts(dt: float, n_steps: int) -> np.ndarray:
    """Largest changes of P_G, H_G and energy over a free flight, relative to their sizes."""
    from aeroctrl.beam import BeamState, Loads, energy, simulate
    from aeroctrl.beam.rigid import inertial_momenta

    model = _flying()
    _, _, phi = free_modes(model, 1)
    q = 0.3 * phi[:, 0]  # the first elastic mode's velocity on top of the tumble
    nodal = model.nodal_array(q)
    s = BeamState.reference(model).replace(velocities=nodal[:, :3], crv_rates=nodal[:, 3:],
                                           beta=SPIN + q[model.n_dof:])
    states = simulate(model, s, dt, n_steps, Loads.zeros(model.n_nodes), tolerance=1e-10,
                      abs_tolerance=1e-12)
    p0, h0 = inertial_momenta(model, states[0])
    e0 = sum(energy(model, states[0]))
    dp = dh = de = 0.0
    for st in states:
        p, h = inertial_momenta(model, st)
        dp = max(dp, np.abs(p - p0).max() / np.abs(p0).max())
        dh = max(dh, np.abs(h - h0).max() / np.abs(h0).max())
        de = max(de, abs(sum(energy(model, st)) - e0) / e0)
    return np.array([dp, dh, de])


def test_free_flight_conserves_momenta_and_energy_to_integration_order():
    # no loads, no gravity, no damping (alpha = 0): linear and angular momentum in G and the
    # energy are constants of the motion; the Newmark (trapezoidal) solution keeps them up to
    # its O(dt^2) error.  A tumbling, vibrating beam for 2 s (its first mode has ~17 cycles):
    # measured drifts at dt = 5 ms 2.0e-4, 8.8e-5, 1.5e-4 (P, H, E), falling 3.7-4.0-fold when
    # dt is halved (orders 2.0, 1.9, 1.9).  Bounds: 2x the measured drifts, and the order of
    # convergence 2 +- 0.3 (a conservation error of the formulation would not fall with dt).
    coarse = _drifts(0.01, 200)
    fine = _drifts(0.005, 400)
    assert np.all(fine < np.array([4e-4, 1.8e-4, 3e-4])), fine
    order = np.log2(coarse / fine)
    assert np.all(np.abs(order - 2.0) < 0.3), order


@pytest.mark.slow
def test_free_flight_over_1000_steps():
    # the same flight for 1000 steps of 5 ms (5 s, ~43 cycles of the first mode): measured
    # drifts 2.0e-4, 4.0e-4, 2.5e-4 of P, H, E (bounded, not growing: the same order as over
    # 2 s); bounds 2x
    assert np.all(_drifts(0.005, 1000) < np.array([4e-4, 8e-4, 5e-4]))


def test_rigid_body_rows_are_the_newton_euler_equations():
    # a structure moving rigidly with A (no elastic rates or accelerations): the six rigid-body
    # rows of the beam residual are the Newton-Euler equations of the rigid body with the same
    # mass properties, for any stiffness, velocity and acceleration (exact quadrature of the
    # polynomial fields; round-off, 1e-12 of the largest term)
    from aeroctrl.beam import BeamState
    from aeroctrl.beam.assembly import state_residual
    from aeroctrl.beam.rigid import mass_properties

    model = _flying(elements=3)
    body = mass_properties(model)
    rng = np.random.default_rng(3)
    for _ in range(3):
        beta, beta_dot = rng.normal(size=6), rng.normal(size=6)
        st = BeamState.reference(model).replace(beta=beta, beta_dot=beta_dot)
        r = state_residual(model, st)[model.n_dof:]
        expected = body.residual(beta, beta_dot)
        assert np.abs(r - expected).max() < 1e-12 * np.abs(expected).max()


# the very stiff beam against these equations in flight (the rigid-body limit) and its
# quasi-static start: tests/beam/test_rigid_limit.py


# ---------------------------------------------------------------------------------------------
# linearisation with the rigid-body states (eq 3.38)


@pytest.mark.parametrize("gravity", [None, 9.81])
def test_state_space_has_nine_zero_frequency_modes(gravity):
    # eq 3.38 with x = [d eta; d eta_dot; d beta; d Theta]: the six rigid-body velocities
    # (v_A, omega_A) and the three attitude angles give exactly nine discrete eigenvalues at 1
    # (zero frequency); the elastic modes are far from 1 (next at |lambda - 1| = 1.06 for
    # dt = 0.2 / f_1).  Without gravity they are semi-simple up to the omega -> Theta chains:
    # measured |lambda - 1| <= 3e-15.  With gravity the attitude feeds the velocity
    # (Theta -> v -> ...: Jordan chains), whose eigenvalues round-off splits as ~eps^(1/2) to
    # eps^(1/3): measured 3.6e-7; bound 1e-5.
    from aeroctrl.beam import state_space

    model = _uniform("free_flying", elements=4, EA=1e7, GA=1e7, I2=0.01, I3=0.01)
    if gravity:
        table = dict(start=[0, 0, 0], end=[0, L, 0], elements=4, EA=1e7, GA=1e7, GJ=GJ,
                     EI2=EI2, EI3=EI3, mass_per_length=MU, I1=I1, I2=0.01, I3=0.01,
                     boundary="free_flying")
        model = build_beam(parse_beam(table, "g"), gravity=gravity)
    f1 = free_modes(model, 1)[1][0]
    ss = state_space(model, 0.2 / f1)
    assert ss.n_states == 2 * model.n_dof + 9
    d = np.sort(np.abs(np.linalg.eigvals(ss.explicit()[0]) - 1.0))
    assert d[8] < (1e-5 if gravity else 1e-12) and d[9] > 0.5, d[:10]
