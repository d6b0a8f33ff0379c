"""The compiled Newmark-Newton step of a clamped band structure (aeroctrl.beam.band_newton, the
path of aeroctrl.beam.dynamic.step for banded models on an A frame at rest with modified
Newton) against the Python loop it replaces (``dynamic.COMPILED_NEWTON = False``), and its
band LU against LAPACK's.

Cases: the Goland GLA beam (models/goland_gla.toml: 10 three-noded elements, 120 DOFs, band
storage) under follower lift and pitching moments of the size of the gust's aerodynamic loads,
dt = 1.633 ms, 0.5 % Newmark damping (the plant's step); an 8-element cantilever with gravity,
a lumped mass and a follower tip load (other inertia terms and the lumped-mass kernel).

Why the tolerances: both paths take the same iterations (counts and the accept/rebuild
decisions are compared exactly); they differ only by the round-off of the LU and solves (the
same operations as LAPACK's ``dgbtf2``/``dgbtrs``, summed in another order by OpenBLAS).  After
one step the states agree to ~1e-15 relative (bound 1e-12).  Over a sequence, position
round-off ``eps |R|`` reappears in the rates divided by ``theta1 dt`` and in the accelerations
divided by ``theta2 dt^2`` (the Newmark rules), so each field is compared in units of
``eps max|R| / (theta1 dt)^k`` (k = 0, 1, 2): bound 1e3 (measured over 40 steps: 5 for
positions and CRVs, 10 for rates, 142 for accelerations).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import lapack

from aeroctrl import load_case
from aeroctrl.beam import build_beam
from aeroctrl.beam import dynamic as D
from aeroctrl.beam.band_newton import band_lu, band_lu_solve
from aeroctrl.beam.model import Loads
from aeroctrl.case import parse_beam
from aeroctrl.coupling.model import build_aeroelastic
from aeroctrl.errors import ConvergenceError

DT = 1.633e-3
ALPHA = 0.005
TOL = 1e-5  # eps_2 of the plant
FIELDS = ("positions", "crv", "velocities", "crv_rates", "accelerations", "crv_accelerations")
EPS = np.finfo(float).eps


@pytest.fixture(autouse=True)
def _restore_switch():
    yield
    D.COMPILED_NEWTON = True


def _gla():
    system = build_aeroelastic(load_case("models/goland_gla.toml"))
    model = system.model
    state = D.initial_accelerations(model, system.undeformed(), Loads.zeros(model.n_nodes))
    return model, state


def _loads(model, k, rng):
    nn = model.n_nodes
    f = np.zeros((nn, 6))
    f[1:, 2] = 2e3 * (1.0 + 0.5 * np.sin(0.3 * k)) * (1.0 + 0.1 * rng.standard_normal(nn - 1))
    f[1:, 3] = 1e2 * rng.standard_normal(nn - 1)
    return Loads(np.zeros((nn, 6)), f)


def _both(fn):
    """``fn()`` with the compiled loop and with the Python loop."""
    out = []
    for flag in (True, False):
        D.COMPILED_NEWTON = flag
        out.append(fn())
    D.COMPILED_NEWTON = True
    return out


def _scaled_difference(a, b, t1, dt):
    """Largest difference of each field in units of ``eps max|R| / (theta1 dt)^k``."""
    scale = EPS * np.abs(b.positions).max()
    out = {}
    for f in FIELDS:
        k = 0 if f in ("positions", "crv") else 1 if f in ("velocities", "crv_rates") else 2
        out[f] = np.abs(getattr(a, f) - getattr(b, f)).max() / (scale / (t1 * dt) ** k)
    return out


def test_band_lu_equals_lapack():
    """Factors, pivots and info of :func:`band_lu` against ``dgbtrf``, and the solve against
    ``dgbtrs`` and a dense solve: a random non-symmetric band matrix that needs row
    interchanges (kl = 3, ku = 2), and the GLA beam's Newton matrix.  The same operations:
    factors to 1e-14 relative, pivots and info exact; the two solutions within
    ``10 eps cond(A)`` of each other (cond ~1e2 and 8e4), the residual to 1e-13 relative."""
    rng = np.random.default_rng(0)
    mats = []
    n, kl, ku = 15, 3, 2
    ab = np.zeros((2 * kl + ku + 1, n))
    for j in range(n):
        for i in range(max(0, j - ku), min(n, j + kl + 1)):
            ab[kl + ku + i - j, j] = rng.standard_normal() + (0.1 if i == j else 0.0)
    mats.append((ab, kl, ku))
    model, state = _gla()
    t1, t2 = 0.5 + ALPHA, (1.0 + ALPHA) ** 2 / 4.0
    from aeroctrl.beam.assembly import band_system

    _, ab = band_system(model, state.positions, state.crv, state.velocities, state.crv_rates,
                        state.accelerations, state.crv_accelerations, np.zeros(3),
                        _loads(model, 0, rng), 2, t2 * DT**2, t1 * DT, 1.0)
    mats.append((ab, model.kl, model.ku))
    for ab, kl, ku in mats:
        n = ab.shape[1]
        lu_s, piv_s, info_s = lapack.dgbtrf(ab.copy(), kl, ku)
        lu_m = np.ascontiguousarray(ab.T)  # band_lu's storage: gbsv's transposed
        piv_m = np.zeros(n, dtype=np.int32)
        assert band_lu(lu_m, kl, ku, piv_m) == info_s == 0
        assert np.array_equal(piv_m, piv_s)
        assert np.abs(lu_m.T - lu_s).max() <= 1e-14 * np.abs(lu_s).max()
        b = rng.standard_normal(n)
        x_s = lapack.dgbtrs(lu_s, kl, ku, b.reshape(-1, 1), piv_s)[0].ravel()
        x_m = b.copy()
        band_lu_solve(lu_m, kl, ku, piv_m, x_m)
        dense = np.zeros((n, n))
        for j in range(n):
            for i in range(max(0, j - ku), min(n, j + kl + 1)):
                dense[i, j] = ab[kl + ku + i - j, j]
        bound = 10.0 * EPS * np.linalg.cond(dense)  # forward error of a backward-stable LU
        assert np.abs(x_m - x_s).max() <= bound * np.abs(x_s).max()
        assert np.abs(dense @ x_m - b).max() <= 1e-13 * np.abs(dense).max() * np.abs(x_m).max()
    # a zero column: LAPACK's info is its 1-based index
    ab, kl, ku = mats[0]
    sing = ab.copy()
    sing[:, 4] = 0.0
    info_s = lapack.dgbtrf(sing.copy(), kl, ku)[2]
    assert band_lu(np.ascontiguousarray(sing.T), kl, ku,
                   np.zeros(sing.shape[1], dtype=np.int32)) == info_s == 5


def _dgbtf2(ab, kl, ku, piv):
    """LAPACK's dgbtf2 on gbsv storage in plain Python floats (the reference of
    test_band_lu_is_dgbtf2_bit_for_bit; IEEE double arithmetic, one operation at a time)."""
    n = ab.shape[1]
    kv = ku + kl
    a = ab.tolist()
    for j in range(ku + 1, min(kv, n)):
        for i in range(kv - j, kl):
            a[i][j] = 0.0
    ju = 0
    for j in range(n):
        if j + kv < n:
            for i in range(kl):
                a[i][j + kv] = 0.0
        km = min(kl, n - 1 - j)
        jp = 0
        big = abs(a[kv][j])
        for i in range(1, km + 1):
            if abs(a[kv + i][j]) > big:
                big, jp = abs(a[kv + i][j]), i
        piv[j] = jp + j
        if a[kv + jp][j] == 0.0:
            return j + 1, np.array(a)
        ju = max(ju, min(j + ku + jp, n - 1))
        if jp != 0:
            for k in range(ju - j + 1):
                a[kv + jp - k][j + k], a[kv - k][j + k] = a[kv - k][j + k], a[kv + jp - k][j + k]
        if km > 0:
            rp = 1.0 / a[kv][j]
            for i in range(1, km + 1):
                a[kv + i][j] *= rp
            for q in range(1, ju - j + 1):
                t = -a[kv - q][j + q]
                if t != 0.0:
                    for p in range(1, km + 1):
                        a[kv + p - q][j + q] += a[kv + p][j] * t
    return 0, np.array(a)


def _dgbtrs(lu, kl, ku, piv, b):
    """LAPACK's dgbtrs (one right-hand side) on gbsv storage in plain Python floats."""
    n = lu.shape[1]
    kv = kl + ku
    a = lu.tolist()
    x = b.tolist()
    for j in range(n - 1):
        lm = min(kl, n - 1 - j)
        p = int(piv[j])
        x[p], x[j] = x[j], x[p]
        t = -x[j]
        if t != 0.0:
            for i in range(1, lm + 1):
                x[j + i] += a[kv + i][j] * t
    for j in range(n - 1, -1, -1):
        if x[j] != 0.0:
            x[j] /= a[kv][j]
            t = x[j]
            for i in range(j - 1, max(0, j - kv) - 1, -1):
                x[i] -= t * a[kv + i - j][j]
    return np.array(x)


def test_band_lu_is_dgbtf2_bit_for_bit():
    """:func:`band_lu` / :func:`band_lu_solve` on their transposed storage against
    ``dgbtf2`` / ``dgbtrs`` transcribed in plain Python on LAPACK's storage: the same IEEE
    operations in the same order, so factors, pivots and solution are equal exactly (no
    tolerance: a reordered sum or a fused multiply-add would show), on a random band matrix
    that needs row interchanges (kl = 3, ku = 2), on the GLA beam's Newton matrix, and the
    zero-pivot stop."""
    rng = np.random.default_rng(3)
    n, kl, ku = 15, 3, 2
    ab = np.zeros((2 * kl + ku + 1, n))
    for j in range(n):
        for i in range(max(0, j - ku), min(n, j + kl + 1)):
            ab[kl + ku + i - j, j] = rng.standard_normal()
    model, state = _gla()
    from aeroctrl.beam.assembly import band_system

    t1, t2 = 0.5 + ALPHA, (1.0 + ALPHA) ** 2 / 4.0
    _, ab2 = band_system(model, state.positions, state.crv, state.velocities, state.crv_rates,
                         state.accelerations, state.crv_accelerations, np.zeros(3),
                         _loads(model, 0, rng), 2, t2 * DT**2, t1 * DT, 1.0)
    sing = ab.copy()
    sing[:, 6] = 0.0
    for m, kl_, ku_ in ((ab, kl, ku), (ab2, model.kl, model.ku), (sing, kl, ku)):
        nn = m.shape[1]
        piv_r = np.zeros(nn, dtype=np.int32)
        info_r, lu_r = _dgbtf2(m, kl_, ku_, piv_r)
        lut = np.ascontiguousarray(m.T)
        piv = np.zeros(nn, dtype=np.int32)
        assert band_lu(lut, kl_, ku_, piv) == info_r
        assert np.array_equal(piv, piv_r) and np.array_equal(lut.T, lu_r)
        if info_r:
            assert info_r == 7
            continue
        b = rng.standard_normal(nn)
        x = b.copy()
        band_lu_solve(lut, kl_, ku_, piv, x)
        assert np.array_equal(x, _dgbtrs(lu_r, kl_, ku_, piv_r, b))


def test_one_step_and_a_sequence_equal_the_python_loop():
    """The GLA beam: 40 steps under changing follower loads; every step's iterations equal
    the Python loop's, the first step's state to 1e-12 relative, the sequence's states within
    1e3 of the round-off units of the module docstring."""
    model, state = _gla()
    t1 = 0.5 + ALPHA

    def run():
        rng = np.random.default_rng(3)
        s, states, its = state, [], []
        for k in range(40):
            s, rep = D.step_with_report(model, s, DT, _loads(model, k, rng), alpha=ALPHA,
                                        tolerance=TOL)
            states.append(s)
            its.append(rep.iterations)
        return states, its

    (new, it_new), (old, it_old) = _both(run)
    assert it_new == it_old
    assert all(i[0] >= 1 for i in it_new)
    for f in FIELDS:
        a, b = getattr(new[0], f), getattr(old[0], f)
        assert np.abs(a - b).max() <= 1e-12 * np.abs(b).max(), f
    worst = {f: 0.0 for f in FIELDS}
    for a, b in zip(new, old, strict=True):
        for f, v in _scaled_difference(a, b, t1, DT).items():
            worst[f] = max(worst[f], v)
    assert max(worst.values()) <= 1e3, worst
    assert new[-1].time == old[-1].time
    for s in new:  # a state's arrays are read-only, as BeamState.replace makes them
        assert not s.positions.flags.writeable and not s.crv_accelerations.flags.writeable


def test_cantilever_with_gravity_and_lumped_mass():
    """8 elements, gravity, a lumped mass and a follower tip load (dt = 1 ms, no damping):
    the same iterations and states (round-off units <= 1e3) over 10 steps."""
    spec = {"start": [0.0, 0.0, 0.0], "end": [2.0, 1.0, 0.5], "normal": [0.0, 0.0, 1.0],
            "elements": 8, "nodes_per_element": 3, "EA": 1e7, "GA": 1e7, "GJ": 1e4,
            "EI2": 2e4, "EI3": 4e4, "mass_per_length": 1.0, "I1": 0.1, "boundary": "clamped",
            "lumped_masses": [{"mass": 0.5, "span_fraction": 0.5, "offset": [0.0, 0.05, 0.0]}]}
    model = build_beam(parse_beam(spec, "cantilever"), gravity=9.81)
    assert D.use_band(model) and not model.free_flying
    st0 = D.initial_accelerations(model, D.BeamState.reference(model))
    fol = np.zeros((model.n_nodes, 6))
    fol[-1, 2] = -50.0
    fol[-1, 4] = 5.0
    q = Loads(np.zeros((model.n_nodes, 6)), fol)

    def run():
        s, out = st0, []
        for _ in range(10):
            s, rep = D.step_with_report(model, s, 1e-3, q)
            out.append((s, rep.iterations))
        return out

    new, old = _both(run)
    assert [i for _, i in new] == [i for _, i in old]
    for (a, _), (b, _) in zip(new, old, strict=True):
        assert max(_scaled_difference(a, b, 0.5, 1e-3).values()) <= 1e3


def test_shared_tangent_and_offset_paths():
    """The shared matrix (the second solve of a step starts from the first one's factors) and
    the load-interpolation offset of sub-steps: the same histories' lengths, first residuals
    and states (1e-12 relative) as the Python loop; the compiled factors are stored under their
    own key."""
    model, state = _gla()
    rng = np.random.default_rng(5)
    q = _loads(model, 0, rng)
    q2 = q.scaled(1.02)
    args = (ALPHA, TOL, 1e-9, 30, True, "modified")
    offset = 1e2 * rng.standard_normal(model.n_dof)

    def run():
        shared = D.SharedTangent()
        first = D._newton_step(model, state, DT, q, *args, shared=shared)
        second = D._newton_step(model, state, DT, q2, *args, shared=shared)
        off = D._newton_step(model, state, DT, q, *args, offset=offset)
        return shared, first, second, off

    (sh_n, *res_n), (sh_o, *res_o) = _both(run)
    assert sh_n.reused == sh_o.reused == 1
    assert sh_n.key == sh_o.key + ("compiled",)
    for (sa, ha, _), (sb, hb, _) in zip(res_n, res_o, strict=True):
        assert len(ha) == len(hb) and ha[0] == pytest.approx(hb[0], rel=1e-14)
        assert np.abs(np.array(ha) - hb).max() <= 1e-9 * hb[0]
        for f in FIELDS:
            a, b = getattr(sa, f), getattr(sb, f)
            assert np.abs(a - b).max() <= 1e-12 * np.abs(b).max(), f


def test_failure_reports_the_same_history():
    """Too few iterations: the same ConvergenceError (message up to the residuals' last digits,
    the residual history to 1e-9 of its first entry) from both loops."""
    model, state = _gla()
    q = _loads(model, 0, np.random.default_rng(1))

    def run():
        with pytest.raises(ConvergenceError) as err:
            D.step(model, state, DT, q, alpha=ALPHA, tolerance=1e-12, max_iterations=1,
                   max_halvings=0)
        return err.value

    new, old = _both(run)
    assert len(new.history) == len(old.history) == 2
    assert np.abs(np.array(new.history) - old.history).max() <= 1e-9 * old.history[0]
    head = "no convergence after 1 Newton iterations, residual"
    assert head in str(new) and head in str(old)
    assert str(new).split(" (history")[0][:60] == str(old).split(" (history")[0][:60]


def test_beam_step_benchmark_smoke():
    """The ``beam_step`` benchmark at its smoke size (10 steps of the coarse GLA plant; the
    beam barely moves there, so this checks the code path and the record, not the timing):
    both plants give the same outputs and FSI iterations, the replayed solves the same
    Newton iterations, and every case has the statistics of the ``bench`` contract."""
    from aeroctrl.benchmarks import beam_step

    result = beam_step.run(smoke=True)
    c = result["comparison"]
    assert c["replay_iterations_equal"]
    assert c["plant_fsi_iterations"]["compiled"] == c["plant_fsi_iterations"]["python"]
    assert c["plant_outputs_max_difference_rel_peak"] <= 1e-9
    names = {case["name"] for case in result["cases"]}
    assert {"plant_beam_per_step_compiled", "plant_beam_per_step_python",
            "replay_solve_compiled", "replay_solve_python"} <= names
    for case in result["cases"]:
        assert case["min"] <= case["median"] <= case["p99"] <= case["max"]
        assert case["unit"] == "ms" and case["peer"] is False


def test_point_kernels_without_refcounting_give_the_same_bits():
    """The point kernels compiled without reference counting (``points.NO_REFCOUNT``) against
    the same source compiled with it: bit-identical gradients, Hessians and Jacobians at random
    points (the arithmetic is the same; only the increments and decrements of the arrays'
    reference counts are gone)."""
    from numba import njit

    from aeroctrl.beam import points

    rng = np.random.default_rng(11)
    w1, w2 = points.new_work(), points.new_work()
    el = njit(points.elastic_point_into.py_func)
    ine = njit(points.inertial_point_fixed_into.py_func)
    for _ in range(5):
        rp, psi, psip = rng.standard_normal(3), 0.5 * rng.standard_normal(3), rng.standard_normal(3)
        s = rng.standard_normal((6, 6))
        s = s @ s.T + 6.0 * np.eye(6)
        g0, k0 = rng.standard_normal(3), rng.standard_normal(3)
        out1 = (np.zeros(9), np.zeros((9, 9)), np.zeros(6))
        out2 = (np.zeros(9), np.zeros((9, 9)), np.zeros(6))
        points.elastic_point_into(rp, psi, psip, s, g0, k0, True, *out1, w1)
        el(rp, psi, psip, s, g0, k0, True, *out2, w2)
        assert all(np.array_equal(a, b) for a, b in zip(out1, out2, strict=True))
        psid, rdd, psidd, g = (rng.standard_normal(3) for _ in range(4))
        xi, jm = rng.standard_normal(3), np.diag(rng.uniform(0.1, 1.0, 3))
        o1 = (np.zeros(6), np.zeros((6, 12)))
        o2 = (np.zeros(6), np.zeros((6, 12)))
        points.inertial_point_fixed_into(psi, psid, rdd, psidd, g, 2.0, xi, jm, True, *o1, w1)
        ine(psi, psid, rdd, psidd, g, 2.0, xi, jm, True, *o2, w2)
        assert all(np.array_equal(a, b) for a, b in zip(o1, o2, strict=True))
