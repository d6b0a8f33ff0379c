"""The compiled glue of the UVLM step (aeroctrl.aero.step_kernels) against the numpy code it
replaces, and the compiled step against an independent recomputation of its state.

Case: the Goland GLA wing at the coarse size of the plant tests (M = 6, N = 8, 5-chord wake),
its lattice moved off the reference by a random 1e-3 m and given random vertex velocities,
so that no ring is planar and every term is non-zero.  The kernels use the numpy code's
formulas in the same order of operations; only the order of a few sums may differ (numpy's
reductions against a running sum), so they agree to a few units of round-off: the bounds are
1e-13 relative (measured ~1e-16).
"""

from __future__ import annotations

import numpy as np
import pytest

from aeroctrl import load_case
from aeroctrl.aero import forces as F
from aeroctrl.aero.kernels import induced_velocity, induced_velocity_segments
from aeroctrl.aero.step_kernels import gather_segments
from aeroctrl.aero.uvlm import uvlm_from_case
from aeroctrl.lattice import cross3

CASE = "models/goland_gla.toml"
COARSE = {"aero.chordwise_panels": 6, "aero.spanwise_panels": 8, "aero.wake_chords": 5.0}
TOL = 1e-13


@pytest.fixture(scope="module")
def setup():
    uv, _ = uvlm_from_case(load_case(CASE, COARSE))
    st = uv.steady()
    rng = np.random.default_rng(7)
    zeta = st.zeta + 1e-3 * rng.standard_normal(st.zeta.shape)
    zdot = 0.5 * rng.standard_normal(st.zeta.shape)
    return uv, st, zeta, zdot, rng


def _rel(a, b):
    return np.abs(a - b).max() / np.abs(b).max()


def test_geometry_equals_the_lattice_functions(setup):
    uv, _, zeta, _, _ = setup
    normals, areas, targets = uv._glue.geometry(zeta)
    lat = uv.lattice.with_vertices(zeta)
    n_ref, a_ref = lat.normals_and_areas()
    k = lat.n_rings
    assert _rel(normals, n_ref) < TOL and _rel(areas, a_ref) < TOL
    assert _rel(targets[:k], lat.operators.centre @ zeta) < TOL
    assert _rel(targets[k:], lat.operators.midpoint @ zeta) < TOL


def test_rhs_equals_the_normalwash(setup):
    uv, st, zeta, zdot, rng = setup
    normals, _, targets = uv._glue.geometry(zeta)
    nu = uv.atmosphere(zeta, st.time)
    u_wake = rng.standard_normal(targets.shape)
    rel, rel_c, rhs = uv._glue.rhs(nu, zdot, u_wake, normals)
    c = uv.lattice.operators.centre
    k = uv.lattice.n_rings
    assert np.array_equal(rel, nu - zdot)
    assert _rel(rel_c, c @ (nu - zdot)) < TOL
    ref = -np.einsum("ij,ij->i", c @ (nu - zdot) + u_wake[:k], normals)
    assert _rel(rhs, ref) < TOL


def test_joukowski_loads_equal_the_forces_module(setup):
    uv, st, zeta, zdot, rng = setup
    g = uv._glue
    normals, areas, targets = g.geometry(zeta)
    k = uv.lattice.n_rings
    gamma = rng.standard_normal(k)
    gamma_dot = rng.standard_normal(k)
    seg_gamma = g.net(gamma)
    assert np.array_equal(seg_gamma, uv._net(gamma, uv.seg_rings))
    u_wake = rng.standard_normal(targets.shape)
    u_surf = rng.standard_normal((len(uv.seg_ends), 3))
    rel = uv.atmosphere(zeta, st.time) - zdot
    te_gamma = rng.standard_normal(len(uv.te_segments))
    ref_point = np.array([0.3, -1.0, 0.2])
    fa, force, moment = g.loads(zeta, seg_gamma, te_gamma, u_surf, u_wake, rel, areas,
                                normals, gamma_dot, 1.02, ref_point)
    lat = uv.lattice.with_vertices(zeta)
    bound = seg_gamma.copy()
    bound[uv.te_segments] += te_gamma
    v = u_surf + u_wake[k:] + lat.operators.midpoint @ rel
    fa_ref = F.joukowski(lat, uv.seg_ends, bound, v, areas, normals, gamma_dot, 1.02)
    loads = F.loads_from_vertex_forces(zeta, fa_ref, ref_point)
    assert _rel(fa, fa_ref) < TOL
    assert _rel(force, loads.force) < TOL and _rel(moment, loads.moment) < TOL
    # the moment is that of the forces: r x f summed, checked once more independently
    assert _rel(moment, cross3(zeta - ref_point, fa).sum(axis=0)) < TOL


def test_gathered_wake_segments_give_the_induced_velocity(setup):
    uv, st, zeta, _, _ = setup
    rows = st.wake_rows
    w1, w2, wg = uv._wake_segments(st.wake, st.wake_gamma, rows)
    e1, e2, rings = uv._gathered[(0, rows)]
    seg, g = gather_segments(st.wake, e1, e2, st.wake_gamma, rings)
    assert np.array_equal(seg[:3].T, w1) and np.array_equal(seg[3:].T, w2)
    assert np.array_equal(g, wg)
    targets = np.ascontiguousarray(uv.lattice.operators.centre @ zeta)
    assert np.array_equal(induced_velocity_segments(targets, seg, g, 1e-6),
                          induced_velocity(targets, w1, w2, wg, 1e-6))


def test_compiled_step_equals_its_recomputed_state(setup):
    """The step (compiled glue) against the numpy path recomputing the same state from
    scratch: its loads by ``UVLM.loads`` (every wake row, scipy's CSR products, the forces
    module) to 1e-12 of the largest vertex force, and its circulation solving eq 2.3
    (``UVLM.boundary_residual``) to 1e-12 of the normalwash's scale (an LU solve of a
    well-conditioned 48 x 48 system: round-off, measured ~1e-15)."""
    uv, st, zeta, zdot, _ = setup
    new, _ = uv.step(st, zeta, zdot)
    ref = uv.loads(new)
    f = ref.vertex_forces
    assert np.abs(new.loads.vertex_forces - f).max() < 1e-12 * np.abs(f).max()
    assert _rel(new.loads.force, ref.force) < 1e-12
    assert _rel(new.loads.moment, ref.moment) < 1e-12
    nu = uv.atmosphere(zeta, new.time)
    res = uv.boundary_residual(zeta, zdot, nu, new.gamma, new.wake, new.wake_gamma,
                               new.wake_rows)
    scale = np.abs(uv.lattice.operators.centre @ (nu - zdot)).max()
    assert np.abs(res).max() < 1e-12 * scale


def _convect_numpy(uv, state):
    """The wake convection and circulation shift as numpy code (eqs 2.4-2.5): the reference
    of the compiled :func:`~aeroctrl.aero.step_kernels.shift_wake`."""
    s = uv.settings
    new_rows = min(state.wake_rows + 1, s.wake_rows)
    idx = np.nonzero(uv.wake_vertex_row <= new_rows - 1)[0]
    vel = np.zeros_like(state.wake)
    vel[idx] = uv.atmosphere(state.wake[idx], state.time)
    moved = state.wake + s.time_step * vel
    wake = state.wake.copy()
    dst, src = uv.wake_vertex_shift
    keep = uv.wake_vertex_row[src] <= new_rows - 1
    wake[dst[keep]] = moved[src[keep]]
    wg = np.zeros_like(state.wake_gamma)
    dst, src = uv.wake_ring_shift
    wg[dst] = state.wake_gamma[src]
    wg[uv.wake_first_rings] = state.gamma[uv.te_rings]
    return wake, wg, new_rows


@pytest.mark.parametrize("rows", [0, 3, None])
def test_wake_convection_is_bit_identical_to_numpy(setup, rows):
    """The compiled convection and shift equal the numpy code exactly (the same ``wake + dt
    vel`` per element; gathers and copies): an impulsive start, a wake filling up and the
    developed wake, with random circulations and vertex positions."""
    uv, st, _, _, rng = setup
    rows = uv.settings.wake_rows if rows is None else rows
    state = type(st)(**{**st.__dict__, "wake_rows": rows,
                        "wake": st.wake + 1e-2 * rng.standard_normal(st.wake.shape),
                        "wake_gamma": rng.standard_normal(st.wake_gamma.shape),
                        "gamma": rng.standard_normal(st.gamma.shape)})
    wake, wg, n = uv.convect_wake(state)
    ref_wake, ref_wg, ref_n = _convect_numpy(uv, state)
    assert n == ref_n
    assert np.array_equal(wake, ref_wake) and np.array_equal(wg, ref_wg)
