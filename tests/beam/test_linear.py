"""Linearised beam: natural modes (eq 3.33), state-space (eq 3.38) and modal forms (eq 3.40)."""

from pathlib import Path

import numpy as np
import pytest
import scipy.linalg

from aeroctrl import load_case
from aeroctrl.beam import (
    build_beam,
    linearise,
    modal_state_space,
    natural_modes,
    state_space,
)
from aeroctrl.case.beam import parse_beam
from aeroctrl.scaling import Scaling

MODELS = Path(__file__).resolve().parents[2] / "models"


def _uniform(boundary: str, elements: int = 16, **extra):
    # slender, shear-rigid uniform beam along y with small bending rotary inertia
    table = dict(start=[0, 0, 0], end=[0, 4.0, 0], elements=elements, EA=1e9, GA=1e9,
                 GJ=3.0e3, EI2=2.0e4, EI3=8.0e4, mass_per_length=1.5, I1=0.02, I2=1e-5,
                 I3=1e-5, boundary=boundary)
    table.update(extra)
    return build_beam(parse_beam(table, "t"))


def test_goland_clamped_modes():
    # thesis table 5.4 / fig 5.9: 7.66, 15.2, 38.8, 53.3 Hz, within 1 % (required); measured
    # -0.61, +0.14, -0.72, -0.59 %.  Modes 1-3 are insensitive to the unspecified bending rotary
    # inertias; mode 4 moves by ~4 % between I2 = 0 and I2 = I1/2 (numbers in
    # models/goland.toml), and the case file takes the schema default I2 = I3 = I1/2, fixed a
    # priori (Goland's data give only the polar moment).
    case = load_case(MODELS / "goland.toml")
    model = build_beam(case.beam)
    f, phi = natural_modes(model, n=4)
    assert np.all(np.abs(f / np.array([7.66, 15.2, 38.8, 53.3]) - 1) < 0.01)
    lin = linearise(model)
    assert np.abs(phi.T @ lin.M @ phi - np.eye(4)).max() < 1e-10  # mass-orthonormal


def test_cantilever_frequencies_match_euler_bernoulli_and_torsion():
    # bending: f = (beta L)^2 / (2 pi L^2) sqrt(EI/m), beta L = 1.87510, 4.69409; torsion:
    # f = (2k-1)/(4L) sqrt(GJ/I1).  Shear-rigid and small rotary inertia, 16 quadratic
    # elements: discretisation error < 1e-5; the rotary inertia 1e-5 kg m lowers the second
    # bending frequency by ~ I2 (beta_2)^2 / (2 m) = 5e-6 and shear (GA = 1e9 N) by
    # ~ (beta_2)^2 EI / (2 GA) = 1.4e-5 relative; tolerance 1e-4.
    model = _uniform("clamped")
    f, _ = natural_modes(model)
    L, m = 4.0, 1.5
    flap = [(b**2) / (2 * np.pi * L**2) * np.sqrt(2.0e4 / m) for b in (1.87510407, 4.69409113)]
    edge = [(b**2) / (2 * np.pi * L**2) * np.sqrt(8.0e4 / m) for b in (1.87510407,)]
    tors = [(2 * k - 1) / (4 * L) * np.sqrt(3.0e3 / 0.02) for k in (1, 2)]
    for target in flap + edge + tors:
        assert np.min(np.abs(f / target - 1)) < 1e-4, target


@pytest.mark.parametrize("boundary", ["free", "free_flying"])
def test_free_free_beam_has_six_rigid_modes(boundary):
    # unconstrained: exactly six zero frequencies, then the free-free bending mode
    # beta L = 4.73004 (closed form, shear-rigid; tolerance 1e-4).  The two formulations (all
    # nodes free with an inertial A frame; root node attached to a free-flying A frame with
    # rigid-body DOFs, x_b = [eta; int beta]) must give the same elastic frequencies.
    model = _uniform(boundary, elements=12)
    f, phi = natural_modes(model, n=8)
    assert np.all(f[:6] == 0.0) and f[6] > 1.0
    target = 4.73004074**2 / (2 * np.pi * 16.0) * np.sqrt(2.0e4 / 1.5)
    assert abs(f[6] / target - 1) < 1e-4
    lin = linearise(model)
    assert np.abs(phi.T @ lin.M @ phi - np.eye(8)).max() < 1e-9


def test_free_and_free_flying_elastic_frequencies_agree():
    # the two unconstrained formulations are the same structure: their eigenvalues differ by
    # round-off only.  A backward-stable symmetric-definite eigensolver perturbs each eigenvalue
    # by ~ eps lambda_max (absolute), i.e. by eps lambda_max / lambda_i relative to mode i;
    # here lambda_max ~ 1e14 (stiff axial/shear terms) against lambda_i ~ 3e4..8e5 (bending),
    # so the bound is 3e-8..9e-7 and grows for the lower modes.  The frequencies (sqrt lambda)
    # of the two models are compared per mode against c eps lambda_max / lambda_i with c = 10:
    # measured ratios to eps lambda_max / lambda_i are at most 0.52 with the native, Sandybridge
    # and Prescott OpenBLAS kernels (a margin of 20), and the largest bound, 8.5e-6, is ten
    # times below the 1e-4 that a real formulation difference (a mass or stiffness term
    # missing in one of them) produces.
    eps = np.finfo(float).eps
    models = [_uniform(b, elements=6) for b in ("free", "free_flying")]
    lam_max = max(np.abs(scipy.linalg.eigvalsh(0.5 * (lin.K + lin.K.T),
                                               0.5 * (lin.M + lin.M.T))).max()
                  for lin in map(linearise, models))
    f1, _ = natural_modes(models[0], n=14)
    f2, _ = natural_modes(models[1], n=14)
    lam_i = (2 * np.pi * f1[6:]) ** 2
    bound = 10.0 * eps * lam_max / lam_i
    assert np.all(bound < 1e-5)  # the bound still separates round-off from a real difference
    assert np.all(np.abs(f1[6:] / f2[6:] - 1) < bound)


@pytest.mark.parametrize("alpha", [0.0, 0.02])
def test_state_space_eigenvalues_follow_newmark(alpha):
    # eq 3.38 for a clamped beam: each mode of frequency w maps to a pair of eigenvalues of the
    # Newmark recurrence.  For alpha = 0 (trapezoidal rule) they are exp(+-2i atan(w dt / 2))
    # (closed form); checked for the six lowest modes, which are well separated (the highest
    # modes crowd near -1, where the eigenvalues are ill-conditioned).  Moderate section
    # stiffness and rotary inertia keep lambda_max / lambda_1 ~ 1e6, so both eigensolvers are
    # accurate to ~ eps lambda_max / lambda_1 ~ 1e-10; tolerance 1e-9.  For alpha > 0 every
    # eigenvalue lies inside the unit circle (algorithmic damping).
    model = _uniform("clamped", elements=4, EA=1e7, GA=1e7, I2=0.01, I3=0.01)
    f, _ = natural_modes(model)
    dt = 0.2 / f[0]
    ss = state_space(model, dt, alpha=alpha)
    ad, _, _ = ss.explicit()
    lam = np.linalg.eigvals(ad)
    if alpha == 0.0:
        for fk in f[:6]:
            target = np.exp(2j * np.arctan(np.pi * fk * dt))
            assert np.min(np.abs(lam - target)) < 1e-9
            assert np.min(np.abs(lam - np.conj(target))) < 1e-9
    else:
        assert np.abs(lam).max() < 1.0 - 1e-6


def test_state_space_static_gain():
    # a constant tip force held for many steps (with algorithmic damping to let the transient
    # decay) tends to the static linear deflection K^-1 G u (closed form; tolerance 1e-6 m on a
    # 4 mm deflection after the transient has decayed by > 1e-12)
    model = _uniform("clamped", elements=4)
    dt = 0.005
    ss = state_space(model, dt, alpha=0.3)
    ad, b0, b1 = ss.explicit()
    u = np.zeros(ss.B.shape[1])
    tip = model.tip_node()
    u[6 * tip + 2] = 10.0
    x = np.zeros(ss.n_states)
    for _ in range(6000):
        x = ad @ x + (b0 + b1) @ u
    lin = linearise(model)
    static = np.linalg.solve(lin.K, lin.G @ u)
    assert np.abs(x[:ss.n_dof] - static).max() < 1e-6


def test_modal_form_in_reduced_time_is_exact_zoh():
    # eq 3.40 with ZOH: for a constant generalised force Q the exact modal response is
    # q(t') = b Q (1 - cos k t') / k^2 (b = rho c^4 / 4) and q = b Q t'^2 / 2 for a rigid mode;
    # the discrete model must reproduce it at the samples to round-off (1e-12 relative)
    sc = Scaling(chord=1.8, velocity=140.0, density=1.02)
    f = np.array([0.0, 7.66, 38.8])
    dt = 1.633e-3
    ms = modal_state_space(f, sc, dt)
    q_in = np.array([0.3, -0.2, 0.5])
    x = np.zeros(6)
    n = 50
    for _ in range(n):
        x = ms.A @ x + ms.B @ q_in
    tp = n * ms.dt
    b = sc.density * sc.chord**4 / 4
    k = 2 * np.pi * f * sc.chord / (2 * sc.velocity)
    expected = np.empty(3)
    expected[0] = b * q_in[0] * tp**2 / 2
    expected[1:] = b * q_in[1:] * (1 - np.cos(k[1:] * tp)) / k[1:] ** 2
    assert np.abs(x[3:] / expected - 1).max() < 1e-12
    assert abs(ms.dt - dt * 2 * sc.velocity / sc.chord) < 1e-12


def test_free_flying_state_space():
    # eq 3.38 with rigid-body and attitude states (no gravity): the rigid-body velocity and
    # attitude states give eigenvalues at 1; the elastic modes map to exp(+-2i atan(w dt/2))
    # of the free-free frequencies (trapezoidal rule; tolerance 1e-8 for moderate stiffness)
    model = _uniform("free_flying", elements=4, EA=1e7, GA=1e7, I2=0.01, I3=0.01)
    f, _ = natural_modes(model)
    dt = 0.2 / f[6]
    ss = state_space(model, dt)
    assert ss.n_states == 2 * model.n_dof + 6 + 3
    lam = np.linalg.eigvals(ss.explicit()[0])
    assert np.sum(np.abs(lam - 1.0) < 1e-6) >= 6
    for fk in f[6:10]:
        target = np.exp(2j * np.arctan(np.pi * fk * dt))
        assert np.min(np.abs(lam - target)) < 1e-8
