"""The free-flying linear model about the level-flight trim (build_linear, reference "trim"):
the swept flying wing with gravity at a coarse lattice (4 x 4 panels per side, 6-chord wake).

* the attitude column of the structure's stiffness about the trim (gravity turning with A and
  the trim's aerodynamic forces held in G) against central differences of the nonlinear
  residual;
* the ``load_factor_z`` output against the nonlinear steady UVLM pitched by a small angle;
* the rigid-body poles: a lightly damped phugoid near Lanchester's ``sqrt(2) g / V`` (absent
  without gravity) and a damped short period;
* the default reference and the refusals.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from aeroctrl import load_case
from aeroctrl.beam.assembly import state_residual
from aeroctrl.beam.linear import linearise
from aeroctrl.beam.rotations import quat2rot, rot2quat, rotation_about
from aeroctrl.coupling.linear.build import LinearSettings, build_linear
from aeroctrl.coupling.linear.coupled import physical_state_slices
from aeroctrl.errors import CaseError

CASE = "models/swept_flying_wing.toml"
COARSE = {"aero.chordwise_panels": 4, "aero.spanwise_panels": 4, "aero.wake_chords": 6.0,
          "flight.gravity": True}
V = 30.0


@pytest.fixture(scope="module")
def trimmed():
    return build_linear(load_case(CASE, COARSE), LinearSettings(n_modes=4, gust=False))


def _rotated(state, axis: int, angle: float):
    c = quat2rot(np.ascontiguousarray(state.quaternion)) @ rotation_about(np.eye(3)[axis], angle)
    return state.replace(quaternion=rot2quat(np.ascontiguousarray(c)))


def test_the_default_reference_of_a_free_flying_case_with_gravity_is_its_trim(trimmed):
    """``reference = None`` resolves to ``"trim"`` (gravity on) and to ``"undeformed"`` without
    gravity; the model has the trim's flap reference and the outputs the trim adds.  An explicit
    ``reference = "trim"`` trims with gravity whatever ``flight.gravity`` says (the same trim to
    round-off)."""
    assert trimmed.settings.reference == "trim" and trimmed.trim is not None and trimmed.loaded
    np.testing.assert_array_equal(trimmed.state.positions, trimmed.trim.beam.positions)
    names = trimmed.physical().output_names
    for key in ("pitch_rate", "attitude_y", "root_bending_strain", "load_factor_z"):
        assert key in names, key
    free = build_linear(load_case(CASE, {**COARSE, "flight.gravity": False}),
                        LinearSettings(n_modes=2, gust=False))
    assert free.settings.reference == "undeformed" and free.trim is None
    assert "load_factor_z" not in free.physical().output_names
    explicit = build_linear(load_case(CASE, {**COARSE, "flight.gravity": False}),
                            LinearSettings(n_modes=2, gust=False, reference="trim"))
    assert explicit.trim.alpha == pytest.approx(trimmed.trim.alpha, rel=1e-12)
    assert explicit.trim.elevator == pytest.approx(trimmed.trim.elevator, rel=1e-12)


def test_the_attitude_stiffness_about_the_trim_is_the_residual_derivative(trimmed):
    """About the trim, the structure's equations see a small rotation ``Theta`` of A through
    gravity (``g_A`` turns: ``K_attitude`` of the beam) and through the trim's aerodynamic
    forces held fixed in G (``force_attitude``): the model's attitude column ``K_attitude -
    force_attitude`` equals central differences (step 1e-6 rad) of ``state_residual -
    generalised_forces`` over every row, rigid-body rows included, to 1e-6 of its largest entry
    (measured 2.6e-9: FD round-off eps |r| / h; truncation ~1e-12)."""
    system, trim = trimmed.system, trimmed.trim
    model = system.model
    iface = system.interface
    st = trim.beam

    def residual(s):
        return (state_residual(model, s, trim.thrust_loads, gravity=True)
                - iface.generalised_forces(s, trim.forces, trim.flaps))

    h = 1e-6
    fd = np.column_stack([(residual(_rotated(st, k, h)) - residual(_rotated(st, k, -h)))
                          / (2 * h) for k in range(3)])
    lin = linearise(model, st, gravity=True)
    analytic = lin.K_attitude - np.asarray(trimmed.interface.force_attitude)
    scale = np.abs(fd).max()
    assert scale > 100.0  # N per rad: gravity on 153 kg and 1.5 kN of lift
    assert np.abs(analytic - fd).max() <= 1e-6 * scale, np.abs(analytic - fd).max() / scale
    # the gravity part alone is not the whole column (the aerodynamic part matters)
    assert np.abs(lin.K_attitude - fd).max() > 1e-2 * scale


def test_the_load_factor_output_is_the_pitched_steady_lift_change(trimmed):
    """``load_factor_z`` of a steady aerodynamic state at a small pitch attitude ``Theta_y``
    (the linear UVLM's own steady solution for that structural state) equals the change of the
    nonlinear steady aerodynamic force along ``z_A`` over the weight when the trimmed lattice is
    pitched by the same angle (central differences, 1e-4 rad), to 2 %: the linear model holds
    the wake where the reference put it, the nonlinear steady solution re-sheds it from the
    pitched trailing edge (measured 12.459 vs 12.390 per rad: 0.56 %)."""
    lin, system, trim = trimmed, trimmed.system, trimmed.trim
    sys_ = lin.physical(sparse=True)
    e, a, c = (sp.csr_matrix(m) for m in (sys_.E, sys_.A, sys_.C))
    sl = physical_state_slices(lin.lm, system.model)
    x = np.zeros(e.shape[0])
    x[sl["attitude"].start + 1] = 1.0
    na = sl["aero"].stop
    lhs = (e - a)[:na, :na].tocsc()
    rhs = -((e - a)[:na] @ x)
    x[:na] = spla.spsolve(lhs, rhs)
    nz = (c @ x)[list(sys_.output_names).index("load_factor_z")]

    def lift_a(angle):
        st = _rotated(trim.beam, 1, angle)
        zeta, _ = system.interface.lattice_kinematics(st, trim.flaps)
        f = system.uvlm.steady(zeta, np.zeros_like(zeta)).loads.vertex_forces.sum(axis=0)
        return (quat2rot(np.ascontiguousarray(st.quaternion)).T @ f)[2]

    h = 1e-4
    ref = (lift_a(h) - lift_a(-h)) / (2 * h) / trim.weight
    assert ref > 5.0  # per rad: a lift slope over the weight of 1 g
    assert nz == pytest.approx(ref, rel=2e-2), (nz, ref)


def _roots_near(sys_, guess: complex, k: int = 6):
    """Eigenvalues ``s`` (1/s) of the descriptor model nearest ``guess`` and their vectors
    (shift-invert on one sparse LU)."""
    dt = sys_.time_step_seconds
    a, e = sp.csc_matrix(sys_.A), sp.csc_matrix(sys_.E)
    sig = np.exp(guess * dt)
    lu = spla.splu((a - sig * e).astype(complex).tocsc())
    op = spla.LinearOperator(a.shape, matvec=lambda v: lu.solve(e @ v), dtype=complex)
    mu, vec = spla.eigs(op, k=k)
    return np.log(sig + 1.0 / mu) / dt, vec


def _longitudinal(lin, vec: np.ndarray) -> np.ndarray:
    """Whether each eigenvector moves the body in its plane of symmetry: ``|v_x| + |v_z|``
    above ``|v_y|`` (a lateral root at nearly the phugoid's frequency mixes into its vector, so
    a cleaner separation is not asked for)."""
    sl = physical_state_slices(lin.lm, lin.system.model)["rigid_body"]
    v = np.abs(vec[sl])
    return v[0] + v[2] > v[1]


def test_the_trimmed_model_has_a_phugoid_and_a_short_period(trimmed):
    """Rigid-body poles about the trim at 30 m/s (measured: phugoid -0.0165 +- 0.445j 1/s,
    0.071 Hz, damping ratio 0.037; short period -3.43 +- 14.57j 1/s, 2.32 Hz, damping ratio
    0.23): the phugoid's |s| is within 10 % of Lanchester's sqrt(2) g / V = 0.462 rad/s (the
    classical point-mass estimate: 3.7 % above this model's) and its damping ratio below 0.1
    (Lanchester's D / (sqrt 2 L) is 0.013); the short period is a damped longitudinal root at
    1.5-4 Hz.  Without gravity (the untrimmed model) there is no oscillatory root within 0.3
    1/s of 0.46j."""
    sys_ = trimmed.physical()
    s, vec = _roots_near(sys_, -0.01 + 0.46j)
    lon = _longitudinal(trimmed, vec)
    ph = s[lon & (s.imag > 0.2) & (s.imag < 0.8)]
    assert ph.size >= 1, s
    ph = ph[np.argmin(np.abs(ph - 0.46j))]
    lanchester = np.sqrt(2.0) * 9.81 / V
    assert abs(ph) == pytest.approx(lanchester, rel=0.1), ph
    assert -ph.real / abs(ph) < 0.1, ph
    s, vec = _roots_near(sys_, -3.0 + 2j * np.pi * 2.3)
    lon = _longitudinal(trimmed, vec)
    sp_ = s[lon & (s.imag > 2 * np.pi * 1.5) & (s.imag < 2 * np.pi * 4)]
    assert sp_.size >= 1, s
    assert np.all(sp_.real < 0), sp_
    free = build_linear(load_case(CASE, {**COARSE, "flight.gravity": False}),
                        LinearSettings(n_modes=4, gust=False)).physical()
    s, vec = _roots_near(free, -0.01 + 0.46j)
    near = s[(np.abs(s - 0.46j) < 0.3) & (s.imag > 0.1)]
    assert near.size == 0, near


def test_bad_references_of_a_free_flying_case_are_one_line():
    """``static`` on a free-flying case, ``undeformed`` with gravity, ``trim`` on a clamped
    case: one CaseError line each naming the allowed values."""
    cases = [(CASE, {}, "static"), (CASE, {}, "undeformed"),
             (CASE, {"beam.boundary": "clamped", "beam.lumped_masses": []}, "trim")]
    for case, over, ref in cases:
        with pytest.raises(CaseError) as err:
            build_linear(load_case(case, {**COARSE, **over}),
                         LinearSettings(n_modes=2, gust=False, reference=ref))
        msg = str(err.value)
        assert "\n" not in msg and ("allowed values" in msg or "use reference" in msg), msg
