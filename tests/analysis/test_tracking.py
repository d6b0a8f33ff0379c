"""Tracking and crossings of the flutter sweep on hard cases (coarse sizes).

* Typical section with a 100-chord wake (the long wake's eigenvalues form a curtain spaced
  ``2 pi V / L`` in frequency, close to the structural ones): a 9-speed grid from 0.8 to 1.2
  times the exact Theodorsen flutter speed used to lose the flutter branch to a wake
  eigenvalue; the adaptive continuation finds it. At M = 8 it is the M = 8 value (-3.7 %, the
  first-order discretisation error of tests/analysis/test_flutter.py), at M = 32 within 1 % of
  Theodorsen (measured -0.73 %).
* HALE wing, both halves, ten modes, zero incidence (the reported case at a small lattice): the
  edgewise pair is not coupled to the air (its real part is round-off) and is reported undamped,
  never flutter; the flutter crossing is the torsion branch's, and one dense decomposition of the
  coupled system at the refined speed confirms it: the least stable damped eigenvalue has
  ``|Re lambda|`` below the refinement's residual bound and every other one is stable.
* A mirrored wing's dense sweep (every eigenvalue, no symmetry used) and its sparse sweep (the
  symmetric and antisymmetric halves) give the same branches, both members of each pair.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

from aeroctrl import load_case
from aeroctrl.analysis.flutter import ModalPencil, eig_dense, modal_flutter
from aeroctrl.analysis.symmetry import inert_modes, mirror_permutation, symmetric_split
from aeroctrl.analysis.typical_section import TypicalSection, theodorsen_flutter, uvlm_section
from aeroctrl.coupling.linear.build import LinearSettings, build_linear

SECTION = TypicalSection(semichord=0.5, a=-0.2, x_alpha=0.1, r2=0.24, mu=20.0,
                         omega_h=0.4 * 2 * np.pi * 5.0, omega_alpha=2 * np.pi * 5.0,
                         density=1.225)


@pytest.fixture(scope="module")
def v_theodorsen():
    return theodorsen_flutter(SECTION)[0]


@pytest.mark.parametrize("m, bound", [(8, (-0.045, -0.030)), (32, (-0.01, 0.0))])
def test_typical_section_long_wake_nine_speeds(v_theodorsen, m, bound):
    """9 speeds, 100-chord wake: flutter found; M = 8 within the first-order error band of
    test_flutter.py (-3.8 % at M = 8 with a 30-chord wake), M = 32 within 1 % (required)."""
    ma = uvlm_section(SECTION, m, 100.0)
    speeds = np.linspace(0.8 * v_theodorsen, 1.2 * v_theodorsen, 9)
    res = modal_flutter(ma, speeds, SECTION.density, method="sparse")
    assert res.flutter_mode == 1 and not res.unstable_at_start
    err = res.flutter_speed / v_theodorsen - 1.0
    assert bound[0] < err < bound[1], err
    # the refined crossing is a root of Re lambda to the stated speed tolerance
    c = res.crossings[0]
    assert c.kind == "flutter" and c.refined and c.bracket[1] - c.bracket[0] < 1e-5 * c.speed


def test_typical_section_grid_independent(v_theodorsen):
    """The crossing does not depend on the grid: 9 and 13 speeds agree to the refinement
    tolerance (1e-5 of the speed)."""
    ma = uvlm_section(SECTION, 8, 100.0)
    a = modal_flutter(ma, np.linspace(0.8, 1.2, 9) * v_theodorsen, SECTION.density,
                      method="sparse")
    b = modal_flutter(ma, np.linspace(0.8, 1.2, 13) * v_theodorsen, SECTION.density,
                      method="sparse")
    assert a.flutter_speed == pytest.approx(b.flutter_speed, rel=2e-5)


def test_typical_section_divergence_closed_form():
    """Thin-aerofoil divergence of the section, q_D = K_alpha / (2 pi b^2 (1 + 2a)), with the
    finite wake's starting vortex (L chords downstream, strength -Gamma: a downwash Gamma /
    (2 pi L c) at the plate, lift reduced by 1/(2L)) -- q_D (1 + 1/(2L)) -- to 0.1 % (measured
    -0.03 %); the coupled pencil's real root nearest zero changes sign there (1e-5)."""
    L = 100.0
    ma = uvlm_section(SECTION, 8, L)
    m = SECTION.mass
    k_alpha = m * SECTION.r2 * SECTION.semichord**2 * SECTION.omega_alpha**2
    b = SECTION.semichord
    q_d = k_alpha / (2 * np.pi * b * b * (1 + 2 * SECTION.a)) * (1 + 1 / (2 * L))
    speeds = np.linspace(40.0, 48.0, 5)
    res = modal_flutter(ma, speeds, SECTION.density, method="sparse")
    assert res.divergence_dynamic_pressure == pytest.approx(q_d, rel=1e-3)
    v_d = res.divergence_speed
    assert v_d == pytest.approx(np.sqrt(2 * q_d / SECTION.density), rel=1e-3)
    assert res.divergence["sweep_check"]["speed"] == pytest.approx(v_d, rel=1e-5)


@pytest.fixture(scope="module")
def hale_4x8():
    case = load_case("models/hale_wing.toml", {"flight.alpha_deg": 0.0,
                                               "aero.chordwise_panels": 4,
                                               "aero.spanwise_panels": 8,
                                               "aero.wake_chords": 5.0})
    ma = build_linear(case, LinearSettings(n_modes=10, gust=False)).modal_aero()
    return case, ma


def test_hale_edgewise_pair_is_undamped_not_flutter(hale_4x8):
    case, ma = hale_4x8
    rho = case.flight.density
    res = modal_flutter(ma, np.arange(20.0, 30.1, 2.0), rho, method="sparse")
    f0 = ma.basis.frequencies_hz
    edge = [b for b in res.branches if abs(b.frequency_hz - 5.64) < 0.05]
    assert len(edge) == 2 and all(b.classification == "undamped" for b in edge)
    assert all(not b.crossings for b in edge)
    # the flutter crossing is the torsion branch's (in vacuo 4.94 Hz = (1/4L) sqrt(GJ/I1))
    assert res.flutter_speed is not None
    assert f0[res.flutter_mode] == pytest.approx(1 / (4 * 16.0) * np.sqrt(1e4 / 0.1), rel=0.01)
    assert res.symmetry == "split" and res.summary()["undamped_modes"] == [7, 8]
    # every eigenvalue of the coupled system at the refined speed (dense): the least stable
    # damped one sits on the axis at the reported frequency; |Re| below dRe/dV times the
    # bracket (1e-5 V): 1e-3 1/s
    es = eig_dense(ModalPencil(ma, res.flutter_speed, rho))
    lam = es.values[(es.values.imag > 0) & np.isfinite(es.values)]
    edge_w = 2 * np.pi * f0[[b.mode for b in edge]]
    damped = lam[np.min(np.abs(lam[:, None] - 1j * edge_w[None, :]), axis=1) > 1e-6]
    top = damped[np.argmax(damped.real)]
    assert abs(top.real) < 1e-3
    assert top.imag / (2 * np.pi) == pytest.approx(res.flutter_frequency_hz, rel=1e-4)


def test_mirrored_wing_dense_and_sparse_branches_agree():
    """HALE wing 2 x 4, 5-chord wake, 6 modes (three pairs): dense with no symmetry, sparse in
    symmetric and antisymmetric halves, and sparse with the pairs solved together give the same
    eigenvalues at each speed (1e-9 relative: the eigensolvers' accuracy), and in each path
    the two members of each pair are two branches (apart by 0.03-1 % at the last speed, four
    orders above that accuracy: never one eigenvalue twice) tracked continuously.

    The eigenvalues are compared as sets at each speed (each matched to its nearest by an
    optimal assignment), not column by column: without the split, the in-vacuo modes of a
    mirrored pair are any orthonormal combination within their two-dimensional eigenspace
    (the eigensolver's choice, which differs between BLAS builds), so which column of a path
    carries which member of a pair is not machine-independent.  Each path's continuity is its
    own: every step accepted by the tracker's tests (corrector within ``eps`` of the
    predictor, eigenvector MAC) without a step flagged uncertain."""
    case = load_case("models/hale_wing.toml", {"flight.alpha_deg": 0.0,
                                               "aero.chordwise_panels": 2,
                                               "aero.spanwise_panels": 4,
                                               "aero.wake_chords": 5.0})
    ma = build_linear(case, LinearSettings(n_modes=6, gust=False)).modal_aero()
    speeds = np.array([6.0, 14.0, 22.0])
    rho = case.flight.density
    dense = modal_flutter(ma, speeds, rho, method="dense", symmetry=False)
    split = modal_flutter(ma, speeds, rho, method="sparse")
    joint = modal_flutter(ma, speeds, rho, method="sparse", symmetry=False)
    assert split.symmetry == "split" and dense.symmetry == "none"
    scale = np.abs(dense.eigenvalues).max()
    for other in (split, joint):
        for a, b in zip(other.eigenvalues, dense.eigenvalues, strict=True):
            rows, cols = linear_sum_assignment(np.abs(a[:, None] - b[None, :]))
            assert np.abs(a[rows] - b[cols]).max() < 1e-9 * scale
    for res in (dense, split, joint):
        assert len(res.branches) == 6
        assert not any(b.uncertain.any() for b in res.branches)
        lam = res.eigenvalues[-1]
        for j in range(0, 6, 2):
            assert abs(lam[j] - lam[j + 1]) > 1e-5 * abs(lam[j])
    assert {b.parity for b in split.branches} == {1, -1}


@pytest.mark.parametrize("method", ["dense", "sparse"])
def test_mirrored_pair_labels_do_not_depend_on_the_in_vacuo_basis(method):
    """The in-vacuo modes of each pair of equal frequency are any orthonormal combination
    within their eigenspace (the eigensolver's choice, which differs between BLAS builds):
    the HALE wing (as above, no symmetry split) in its modes rotated within each pair by 0,
    0.7 rad and 90 degrees (the frequencies of a pair set to their mean, as
    :func:`symmetric_split` does) gives the same eigenvalue in every column at every speed to
    1e-9 of the largest (the eigensolvers' accuracy; before the labels were made independent
    of the basis, 0.7 rad and 90 degrees swapped the first pair's columns, a 3.4e-3
    difference), and the members of each pair are numbered by ascending frequency at the first
    speed."""
    from aeroctrl.analysis.symmetry import rotate_modes

    case = load_case("models/hale_wing.toml", {"flight.alpha_deg": 0.0,
                                               "aero.chordwise_panels": 2,
                                               "aero.spanwise_panels": 4,
                                               "aero.wake_chords": 5.0})
    ma = build_linear(case, LinearSettings(n_modes=6, gust=False)).modal_aero()
    f = ma.basis.frequencies_hz
    mean = np.repeat(0.5 * (f[0::2] + f[1::2]), 2)
    speeds = np.array([6.0, 14.0, 22.0])
    runs = []
    for angle in (0.0, 0.7, np.pi / 2):
        c, s = np.cos(angle), np.sin(angle)
        r = np.kron(np.eye(3), np.array([[c, -s], [s, c]]))
        runs.append(modal_flutter(rotate_modes(ma, r, mean), speeds, case.flight.density,
                                  method=method, symmetry=False))
    ref = runs[0].eigenvalues
    for other in runs[1:]:
        assert np.abs(other.eigenvalues - ref).max() < 1e-9 * np.abs(ref).max()
        assert [b.mode for b in other.branches] == list(range(6))
    assert np.all(ref[0, 0::2].imag < ref[0, 1::2].imag)


def test_degenerate_order_numbers_a_group_by_its_first_eigenvalues():
    """Closed-form labels: modes 1 and 2 share a frequency (within 1e-5) and take the order
    of their eigenvalues' imaginary parts; modes 3 and 4 have equal imaginary parts (to
    1e-12, below the 1e-8 tie tolerance) and take the order of their real parts; mode 0 is
    alone, mode 5 is skipped; with a parity that separates 1 and 2 they stay."""
    from aeroctrl.analysis.symmetry import degenerate_order

    f = np.array([1.0, 2.0, 2.0 + 1e-6, 3.0, 3.0, 3.0])
    v = np.array([1j, -1 + 12.6j, -2 + 12.5j, -1 + 19j, -3 + 19j + 1e-11j, 19j])
    skip = np.array([False] * 5 + [True])
    assert degenerate_order(f, v, skip).tolist() == [0, 2, 1, 4, 3, 5]
    assert degenerate_order(f, v, skip, parity=np.array([1, 1, -1, 1, 1, 1])).tolist() == \
        [0, 1, 2, 4, 3, 5]


def test_symmetry_split_of_a_mirrored_wing():
    """The lattice of a mirrored wing is its own image (AIC invariant), the in-vacuo pairs split
    into symmetric and antisymmetric modes, the halves do not couple (transfer between them
    below 1e-7 of the largest: the lattice's round-off asymmetry), and the edgewise pair of a
    flat wing at zero incidence is inert."""
    case = load_case("models/hale_wing.toml", {"flight.alpha_deg": 0.0,
                                               "aero.chordwise_panels": 2,
                                               "aero.spanwise_panels": 4,
                                               "aero.wake_chords": 5.0})
    ma = build_linear(case, LinearSettings(n_modes=10, gust=False)).modal_aero()
    assert mirror_permutation(ma) is not None
    inert = inert_modes(ma, 10)
    f = ma.basis.frequencies_hz
    assert set(np.flatnonzero(inert)) == set(np.flatnonzero(np.abs(f - f[inert][0]) < 1e-6))
    s = symmetric_split(ma)
    assert s is not None and np.allclose(s.rotation.T @ s.rotation, np.eye(10))
    assert sorted(s.parity.tolist()) == [-1] * 4 + [0] * 2 + [1] * 4
    h = s.model.transfer(np.exp(0.3j * ma.dt))[:10, 10:20]
    cross = np.abs(h[np.ix_(s.parity == 1, s.parity == -1)]).max()
    assert cross < 1e-7 * np.abs(h).max()
    # not a mirrored lattice: no split
    g = load_case("models/goland.toml", {"aero.chordwise_panels": 2, "aero.spanwise_panels": 4,
                                         "aero.wake_chords": 2.0})
    assert symmetric_split(build_linear(g, LinearSettings(n_modes=2, gust=False))
                           .modal_aero()) is None
