"""The Biot-Savart kernels that share each vertex's distance (aeroctrl.aero.vertex_kernels)
against the per-segment kernels of aeroctrl.aero.kernels, and the UVLM step and the coarse GLA
plant on them against the same with the per-segment kernels.

The bound.  Both kernels evaluate each target-segment term ``t_s = gamma_s coef_s (r0 x r1)``
from the same ``r0``, ``r1``, ``r2``; they differ in how the coefficient is formed (``(d1 n2 -
d2 n1) / (n1 n2 cc)`` there, ``(d1 / n1 - d2 / n2) / cc`` here), in fused multiply-adds and in
the order of the sums.  To first order in the unit round-off ``eps = 2^-53``, the error of one
term is at most ``21 eps W_s`` per kernel with the term's error scale

    W_s = |gamma_s| / (4 pi) (|r0|^2 |r1| / max(cc, thr) + |r0| / sqrt(max(cc, thr)))

(``cc = |r0 x r1|^2``, ``thr = cutoff^2 |r0|^2``; zero within the cut-off): the cross product
keeps an absolute error ``~2 eps |r0| |r1|`` (large against ``|r0 x r1|`` near the segment's
line) and ``d1 / n1 - d2 / n2`` one ``~10 eps |r0|`` (it cancels near the line's extension
beyond the segment); ``|t_s| <= 2 W_s``.  A sum evaluated as chains of at most ``n`` additions
adds ``n eps sum |t_s|``.  So ``|u_new - u_old| <= eps (48 + 2 n_old + 2 n_new) sum_s W_s``
with ``n_old = S / 4 + 4`` (four vector lanes, then their reduction) and ``n_new = P_max / 4
+ R + 4`` (the longest run, the runs' sums); ``U_abs = sum_s W_s`` is ``sum_s |gamma_s| |v_s|``
between the segment's ends and its side-on magnitude near its line.  The AIC entries sum four
terms each (``48 + 16``).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import aeroctrl.aero.uvlm as uvlm_module
from aeroctrl import load_case
from aeroctrl.aero.kernels import induced_velocity, influence_matrix_soa, soa
from aeroctrl.aero.uvlm import uvlm_from_case
from aeroctrl.aero.vertex_kernels import (
    MIN_MEAN_RUN,
    VECTOR,
    VertexRuns,
    vertex_influence,
    vertex_velocity,
)
from aeroctrl.coupling import NonlinearPlant, PlantSettings
from aeroctrl.lattice import Lattice, SurfaceGrid

EPS = np.finfo(float).eps / 2  # unit round-off
CASE = "models/goland_gla.toml"
COARSE = {"aero.chordwise_panels": 6, "aero.spanwise_panels": 8, "aero.wake_chords": 5.0}


def _terms_scale(targets, p1, p2, gamma, cutoff):
    """``W`` ``(T, S)`` of the module docstring (1/m per unit ``gamma``: m/s)."""
    r0 = p2 - p1
    n0 = np.linalg.norm(r0, axis=1)
    out = np.empty((targets.shape[0], p1.shape[0]))
    for a in range(0, targets.shape[0], 64):
        x = targets[a:a + 64, None, :]
        r1 = x - p1[None]
        c = np.cross(r0[None], r1)
        cc = (c * c).sum(axis=2)
        thr = cutoff**2 * n0**2
        den = np.maximum(cc, thr)
        with np.errstate(divide="ignore", invalid="ignore"):
            w = np.abs(gamma) / (4 * np.pi) * (n0**2 * np.linalg.norm(r1, axis=2) / den
                                               + n0 / np.sqrt(den))
        out[a:a + 64] = np.where(cc > thr, w, 0.0)
    return out


def _chains(runs: VertexRuns) -> int:
    """``n_old + n_new`` of the module docstring."""
    return (-(-len(runs) // 4) + 4) + (int(np.diff(runs.ptr).max()) // 4 + runs.ptr.size + 4)


def _check_velocity(targets, vertices, first, second, gamma, cutoff):
    """New against old velocity at every target within the bound; returns the largest
    difference over ``eps U_abs`` and the runs."""
    runs = VertexRuns(first, second)
    p1, p2 = vertices[first], vertices[second]
    old = induced_velocity(targets, p1, p2, gamma, cutoff)
    new = vertex_velocity(targets, runs, vertices, gamma, cutoff)
    assert np.all(np.isfinite(new))
    u_abs = _terms_scale(targets, p1, p2, gamma, cutoff).sum(axis=1)
    diff = np.abs(new - old).max(axis=1)
    bound = EPS * (48 + 2 * _chains(runs)) * u_abs
    assert np.all(diff <= bound), (diff / np.maximum(EPS * u_abs, 1e-300)).max()
    return (diff / np.maximum(EPS * u_abs, 1e-300)).max(), runs


def _random_lattice(rng, surfaces=((3, 5), (2, 4))):
    """A lattice of ``surfaces`` ``(m, n)`` with vertices perturbed off a plane (m)."""
    grids, v_off, r_off, pts = [], 0, 0, []
    for k, (m, n) in enumerate(surfaces):
        grids.append(SurfaceGrid(f"s{k}", m, n, v_off, r_off))
        i, j = np.meshgrid(np.arange(m + 1), np.arange(n + 1), indexing="ij")
        p = np.stack([0.4 * i, 0.7 * j + 10.0 * k, 0.05 * np.sin(i + j)], axis=-1).reshape(-1, 3)
        pts.append(p + 0.03 * rng.standard_normal(p.shape))
        v_off += (m + 1) * (n + 1)
        r_off += m * n
    return Lattice(np.concatenate(pts), tuple(grids))


def test_runs_of_a_lattice_are_joined_by_zero_phantoms():
    """The layout of a two-surface lattice's segments: per surface its spanwise rows joined
    into one run (phantoms between the rows) and its chordwise segments one run, every run a
    multiple of ``VECTOR`` long, each segment in its own padded slot with its own vertices, and
    the ring runs one per spanwise row of rings."""
    lat = _random_lattice(np.random.default_rng(0))
    ends, rings = lat.segments()
    runs = VertexRuns(ends[:, 0], ends[:, 1], rings, lat.n_rings)
    assert runs.ptr.size - 1 == 4 and runs.mean_run >= MIN_MEAN_RUN
    assert np.all(np.diff(runs.ptr) % VECTOR == 0) and runs.used.size % VECTOR == 0
    assert len(np.unique(runs.slot)) == len(runs) == len(ends)
    r = np.searchsorted(runs.ptr, runs.slot, side="right") - 1
    k = runs.slot - runs.ptr[r]
    assert np.array_equal(runs.used[runs.start1[r] + k], ends[:, 0])
    assert np.array_equal(runs.used[runs.start2[r] + k], ends[:, 1])
    assert runs.ring_ptr.size - 1 == 3 + 2 and runs.ring_ptr[-1] == lat.n_rings


def test_random_lattice_targets_on_vertices_lines_extensions_cutoff_and_far():
    """Random two-surface lattices, random circulations, targets on every vertex, on the
    segments' lines (midpoints and other points of the segments, also of the phantoms), on
    their extensions beyond either end, within the cut-off of a segment, just outside it and
    far away (1e3 spans): new within the bound of the module docstring (measured: below 10
    ``eps U_abs``)."""
    rng = np.random.default_rng(1)
    cutoff = 1e-4
    worst = 0.0
    for _ in range(3):
        lat = _random_lattice(rng)
        v = lat.vertices
        ends, _ = lat.segments()
        p1, p2 = v[ends[:, 0]], v[ends[:, 1]]
        r0 = p2 - p1
        side = np.cross(r0, [0.0, 0.0, 1.0])
        side /= np.linalg.norm(side, axis=1)[:, None]
        phantom = 0.5 * (v[:-1] + v[1:])  # v -> v + 1 across rows too
        targets = np.concatenate([
            v, 0.5 * (p1 + p2), p1 + 0.3 * r0, p1 - 0.5 * r0, p2 + 0.7 * r0,
            0.5 * (p1 + p2) + 0.5 * cutoff * side, 0.5 * (p1 + p2) + 3.0 * cutoff * side,
            phantom, 1e3 * rng.standard_normal((20, 3)) + v.mean(axis=0)])
        gamma = rng.standard_normal(len(ends))
        ratio, runs = _check_velocity(targets, v, ends[:, 0], ends[:, 1], gamma, cutoff)
        assert runs.runs
        worst = max(worst, ratio)
    assert worst < 10.0, worst


def test_scattered_segments_use_the_per_segment_kernel():
    """Segments in a random order make runs of about one: the per-segment kernel is called,
    so the result is its result bit for bit."""
    rng = np.random.default_rng(2)
    lat = _random_lattice(rng)
    ends, _ = lat.segments()
    order = rng.permutation(len(ends))
    e1, e2 = ends[order, 0], ends[order, 1]
    runs = VertexRuns(e1, e2)
    assert not runs.runs
    targets = rng.standard_normal((9, 3))
    gamma = rng.standard_normal(len(ends))
    v = lat.vertices
    assert np.array_equal(vertex_velocity(targets, runs, v, gamma, 1e-6),
                          induced_velocity(targets, v[e1], v[e2], gamma, 1e-6))


def test_wrong_circulation_count_is_one_clear_error():
    runs = VertexRuns(np.arange(4), np.arange(1, 5))
    with pytest.raises(ValueError, match="gamma must have one entry per segment \\(4\\); got 3"):
        vertex_velocity(np.zeros((1, 3)), runs, np.zeros((5, 3)), np.ones(3), 1e-6)
    with pytest.raises(ValueError, match="first and second"):
        VertexRuns(np.arange(4), np.arange(3))


@pytest.fixture(scope="module")
def goland():
    """The Goland GLA UVLM (M = 8, N = 20, 80 wake rows) in its steady state (at zero
    incidence: no circulation), the wake displaced off its plane (1 % of the chord), random
    surface and wake circulations (m^2/s)."""
    uv, _ = uvlm_from_case(load_case(CASE))
    st = uv.steady()
    rng = np.random.default_rng(3)
    wake = st.wake + 0.02 * rng.standard_normal(st.wake.shape)
    st = dataclasses.replace(st, gamma=rng.standard_normal(st.gamma.shape))
    wake_gamma = rng.standard_normal(st.wake_gamma.shape)
    return uv, st, wake, wake_gamma


def test_goland_surface_near_rows_and_whole_wake(goland):
    """On the Goland lattice and wake: the surface's segments at their midpoints and at the
    collocation points, the wake's rows 0-2 and all rows at the step's targets (the whole
    wake: the parallel kernel), each within the bound (measured: a few ``eps U_abs``)."""
    uv, st, wake, wake_gamma = goland
    normals, areas, targets = uv._glue.geometry(st.zeta)
    seg_gamma = uv._glue.net(st.gamma)
    assert np.abs(seg_gamma).min() > 0 and st.wake_rows == 80
    e = uv.seg_ends
    worst = [_check_velocity(targets, st.zeta, e[:, 0], e[:, 1], seg_gamma, uv.settings.cutoff)[0]]
    for rows in (2, st.wake_rows):
        uv._active_set(0, rows)
        e1, e2, rings = uv._gathered[(0, rows)]
        g = uv._net(wake_gamma, rings)
        worst.append(_check_velocity(targets, wake, e1, e2, g, uv.settings.cutoff)[0])
    assert max(worst) < 10.0, worst


def _check_influence(targets, directions, vertices, ends, rings, n_rings, cutoff):
    """New against old influence matrix within ``64 eps`` of the sum of each entry's segments'
    error scales (module docstring); returns the vertex kernel's matrix and the runs."""
    p1, p2 = vertices[ends[:, 0]], vertices[ends[:, 1]]
    old = influence_matrix_soa(targets, directions, *soa(p1, p2), np.array(rings[:, 0]),
                               np.array(rings[:, 1]), n_rings, cutoff)
    runs = VertexRuns(ends[:, 0], ends[:, 1], rings, n_rings)
    new = vertex_influence(targets, directions, runs, vertices, cutoff)
    w = _terms_scale(targets, p1, p2, np.ones(len(ends)), cutoff)
    a_abs = np.zeros((targets.shape[0], n_rings))
    for col in (0, 1):
        r = rings[:, col]
        ok = r >= 0
        np.add.at(a_abs.T, r[ok], w[:, ok].T)
    assert np.all(np.abs(new - old) <= 64 * EPS * a_abs)
    return new, runs


def test_random_lattice_influence_matrix():
    """The ring influence matrix of random two-surface lattices (runs filled up with phantoms
    to a multiple of ``VECTOR``: the ring tables index the padded slots) at the ring centres
    with random directions: new within the bound."""
    rng = np.random.default_rng(4)
    for surfaces in (((3, 5), (2, 4)), ((6, 8),), ((1, 1), (2, 3))):
        lat = _random_lattice(rng, surfaces)
        ends, rings = lat.segments()
        targets = np.ascontiguousarray(lat.collocation_points())
        d = rng.standard_normal(targets.shape)
        _check_influence(targets, d, lat.vertices, ends, rings, lat.n_rings, 1e-6)


def test_goland_aic_and_surface_matrix(goland):
    """The AIC by the vertex kernel against ``influence_matrix_soa`` within ``64 eps`` of the
    sum of its four segments' error scales per entry (module docstring), and the UVLM's AIC
    (``UVLM.aic``) is the vertex kernel's."""
    uv, st, _, _ = goland
    zeta = st.zeta
    normals, _, targets = uv._glue.geometry(zeta)
    k = uv.lattice.n_rings
    cut = uv.settings.cutoff
    new, runs = _check_influence(targets[:k], normals, zeta, uv.seg_ends, uv.seg_rings, k, cut)
    assert np.array_equal(uv.aic(zeta), new)
    # the rigid reuse's velocity matrix at the midpoints: per axis the same kernel
    mid = targets[k:]
    m = uv._surface_matrix(zeta)
    assert np.array_equal(m[:len(mid)], vertex_influence(
        mid, np.tile([1.0, 0.0, 0.0], (len(mid), 1)), runs, zeta, cut))


def _old_velocity(targets, runs, vertices, gamma, cutoff):
    """:func:`vertex_velocity`'s call answered by the per-segment kernel."""
    v = np.asarray(vertices)
    return induced_velocity(targets, v[runs.first], v[runs.second], gamma, cutoff)


def _old_influence(targets, directions, runs, vertices, cutoff):
    """:func:`vertex_influence`'s call answered by the per-segment kernel."""
    v = np.asarray(vertices)
    return influence_matrix_soa(np.ascontiguousarray(targets), np.ascontiguousarray(directions),
                                *soa(v[runs.first], v[runs.second]), runs.ring_plus,
                                runs.ring_minus, runs.n_rings, float(cutoff))


@pytest.mark.parametrize("path", ["fast", "exact"])
def test_coarse_gla_plant_with_vertex_kernels_equals_per_segment_kernels(monkeypatch, path):
    """The coarse Goland GLA plant in the design gust, 40 steps, with a proportional flap law
    (the closed loop of tests/coupling/test_aic_reuse.py), fast and exact path: with the
    vertex kernels (the UVLM's AIC, its surface on the midpoints, the near rows; the exact
    path: every row) the outputs are within 1e-9 of their peaks of the same run on the
    per-segment kernels (the kernels agree to round-off, which the FSI iteration amplifies
    but keeps far below its tolerance 1e-6), with the same FSI evaluation count in every step."""
    case = load_case(CASE, COARSE)
    extra = {} if path == "fast" else {"fsi_near_wake_rows": None,
                                       "fsi_predictor": "previous", "fsi_beam_tangent": "own"}
    outputs = ("root_torsion_strain", "root_bending_strain", "tip_displacement_z")
    runs = []
    for old in (False, True):
        with monkeypatch.context() as mp:
            if old:
                mp.setattr(uvlm_module, "vertex_velocity", _old_velocity)
                mp.setattr(uvlm_module, "vertex_influence", _old_influence)
            plant = NonlinearPlant.from_case(case, PlantSettings(
                newmark_damping=0.005, outputs=outputs, **extra))
            ys = [plant.output()]
            for _ in range(40):
                ys.append(plant.step([-3.0 * ys[-1][0]]))
            runs.append((np.array(ys), [r.iterations for r in plant.fsi_history]))
    (y_new, it_new), (y_old, it_old) = runs
    peak = np.abs(y_old).max(axis=0)
    assert np.all(peak > 0)
    err = np.abs(y_new - y_old).max(axis=0) / peak
    assert np.all(err < 1e-9), err
    assert it_new == it_old


def test_empty_segment_list_and_no_near_rows():
    """No segments: empty runs and a zero velocity; the frozen-far-wake step with no
    re-evaluated near row (``near_rows = 0``) steps as before."""
    runs = VertexRuns(np.zeros(0, int), np.zeros(0, int))
    out = vertex_velocity(np.ones((4, 3)), runs, np.zeros((3, 3)), np.zeros(0), 1e-6)
    assert out.shape == (4, 3) and not out.any()
    uv, _ = uvlm_from_case(load_case(CASE, {"aero.chordwise_panels": 2,
                                            "aero.spanwise_panels": 4, "aero.wake_chords": 2.0}))
    st = uv.steady()
    z = st.zeta
    new, _, _ = uv.step_frozen_far_wake(st, z, 0 * z, 0)
    ref, _ = uv.step(st, z, 0 * z)
    assert np.allclose(new.gamma, ref.gamma, rtol=1e-12, atol=1e-14 * np.abs(ref.gamma).max())


def test_wake_runs_kept_only_for_reused_row_counts():
    """While the wake fills up each row count is used once: the full wake's and the near
    rows' vertex runs are kept, of the others only the latest (the caches do not grow with
    wake_rows^2); the index sets likewise."""
    uv, _ = uvlm_from_case(load_case(CASE, {"aero.chordwise_panels": 2,
                                            "aero.spanwise_panels": 4, "aero.wake_chords": 12.0}))
    z = uv.lattice.vertices
    st = uv.initial_state(z)
    for _ in range(uv.settings.wake_rows + 3):
        st, _ = uv.step(st, z, 0 * z)
    kept = sorted(r for _, r in uv._wake_runs)
    assert uv.settings.wake_rows > uvlm_module.KEPT_NEAR_ROWS + 2
    n = uv.settings.wake_rows
    assert kept == [*range(1, uvlm_module.KEPT_NEAR_ROWS + 1), n - 1, n]
    assert sorted(r for f, r in uv._active if f == 0) == kept
    assert sorted(r for f, r in uv._gathered if f == 0) == kept
