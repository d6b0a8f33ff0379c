"""The wake-vertex motion blocks of :mod:`aeroctrl.aero.linear_wake` against the nonlinear
UVLM: central finite differences of the boundary residual and of the vertex forces with
respect to single wake vertices, the exact convection of the prescribed wake, and the blocks'
vanishing about a reference without circulation."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from aeroctrl.aero.linear import LinearUVLM
from aeroctrl.aero.linear_wake import WakeMotion
from aeroctrl.aero.uvlm import uvlm_from_case

from .test_linear import wing_case

H = 1e-5  # m: central-difference step (truncation ~(h/d)^2 ~ 1e-8, round-off ~eps / h)
EPS = np.finfo(float).eps


@pytest.fixture(scope="module")
def wing():
    case = wing_case(alpha=5.0, m=3, n=4, wake_chords=2.0)
    uv, _ = uvlm_from_case(case)
    st = uv.steady()
    lm = LinearUVLM(uv, st, case.scaling)
    return case, uv, st, lm, WakeMotion.of(lm)


def _perturbed(uv, st, vertex, axis, h):
    wake = np.array(st.wake, float)
    wake[vertex, axis] += h
    nu = uv.atmosphere(st.zeta, st.time)
    r = uv.boundary_residual(st.zeta, st.zeta_dot, nu, st.gamma, wake, st.wake_gamma,
                             st.wake_rows)
    f = uv.vertex_forces(st.zeta, st.zeta_dot, nu, st.gamma, st.gamma_dot, wake,
                         st.wake_gamma, st.wake_rows)
    return r, f.ravel()


@pytest.mark.parametrize("row", [1, 3, 6])
def test_wake_derivatives_are_the_finite_differences(wing, row):
    """d(normalwash)/d(wake vertex) and d(vertex forces)/d(wake vertex) for one vertex of the
    row next to the attached one, one in the middle and one of the last row, all three axes,
    against central differences (h = 1e-5 m, chord ~1 m) of UVLM.boundary_residual and
    UVLM.vertex_forces at the steady reference.  Bound: 1e-5 of the vertex's largest entry
    (truncation; measured at most 2.1e-7) plus the round-off floor 100 eps |y0| / h of the
    differenced function.  The streamwise (x) column of an interior row vanishes in a steady
    wake (its spanwise segments carry zero net circulation) and is checked by the floor only."""
    case, uv, st, lm, wm = wing
    sc = case.scaling
    j = int(np.nonzero(uv.wake_vertex_row[wm.vertices] == row)[0][2])
    vertex = wm.vertices[j]
    h_nd = H / sc.chord
    blk_r, blk_f = wm.R_wake[:, 3 * j:3 * j + 3], wm.D_wake[:, 3 * j:3 * j + 3]
    assert np.abs(blk_r).max() > 1e-5 and np.abs(blk_f).max() > 1e-7
    floor_r = 100 * EPS * (np.abs(lm.rel0).max() + 1.0) / h_nd
    floor_f = 100 * EPS * np.abs(lm.forces0).max() / h_nd
    for axis in range(3):
        rp, fp = _perturbed(uv, st, vertex, axis, H)
        rm, fm = _perturbed(uv, st, vertex, axis, -H)
        dr = (rp - rm) / (2 * H) * sc.chord / sc.velocity
        df = (fp - fm) / (2 * H) / (sc.density * sc.velocity**2 * sc.chord)
        err_r = np.abs(dr - wm.R_wake[:, 3 * j + axis]).max()
        err_f = np.abs(df - wm.D_wake[:, 3 * j + axis]).max()
        assert err_r < 1e-5 * np.abs(blk_r).max() + floor_r, (row, axis, err_r)
        assert err_f < 1e-5 * np.abs(blk_f).max() + floor_f, (row, axis, err_f)


def test_shift_and_feed_are_the_prescribed_wake_convection(wing):
    """The nonlinear convection (UVLM.convect_wake, atmosphere only) of a wake with random
    vertex displacements shed from a displaced trailing edge, minus that of the reference:
    ``shift @ d + feed @ dzeta`` exactly (the convection is linear in the positions under a
    uniform atmosphere; bound 1e-12 m of a 1e-3 m displacement, round-off)."""
    _, uv, st, lm, wm = wing
    rng = np.random.default_rng(0)
    dwake = np.zeros_like(st.wake)
    dwake[wm.vertices] = 1e-3 * rng.standard_normal((wm.vertices.size, 3))
    dzeta = 1e-3 * rng.standard_normal(st.zeta.shape)
    dwake[uv.wake_first_vertices] = dzeta[uv.te_vertices]  # the attached row
    pert = replace(st, zeta=st.zeta + dzeta, wake=st.wake + dwake)
    new, _, _ = uv.convect_wake(pert)
    ref, _, _ = uv.convect_wake(st)
    got = wm.displacement(new, ref)
    want = wm.shift @ wm.displacement(st.wake + dwake, st.wake) + wm.feed @ dzeta.ravel()
    assert np.abs(got - want).max() < 1e-12


def test_blocks_vanish_without_reference_circulation(wing):
    """About the same geometry with zero circulation the derivatives are exactly zero (each
    term carries a wake segment's circulation): a model about an unloaded reference is
    unchanged by them."""
    case, uv, st, _, _ = wing
    zero = replace(st, gamma=np.zeros_like(st.gamma), gamma_dot=np.zeros_like(st.gamma),
                   wake_gamma=np.zeros_like(st.wake_gamma))
    wm = WakeMotion.of(LinearUVLM(uv, zero, case.scaling))
    assert wm.is_zero
    assert not np.any(wm.R_wake) and not np.any(wm.D_wake)
