"""The plant step's glue with fewer calls -- one compiled call for the interface kinematics that
keeps the section coordinates and node frames for the loads, the IQN-ILS QR and solve by
numpy's LAPACK gufuncs with the kept columns stacked once per step, load vectors made once per
:class:`Loads`, the beam step's first attempt called directly, the thread limit through the
BLAS library controllers -- is the code before, bit for bit.

Each new piece is checked against a frozen copy of what it replaced (below: the former numpy
and kernel code), and the plant as a whole: the coarse Goland GLA wing of
tests/coupling/test_plant_glue.py (M = 6, N = 8, 5-chord wake) in the 20 m design gust with a
sinusoidal flap command, strongly coupled on the fast and the exact path, stepped with the
current code and with the former pieces patched in.  Outputs, local incidence, circulation,
wake, beam state, converged loads and every FSI residual and iteration count agree exactly:
the same floating-point operations in the same order, so equality is the tolerance.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

import numpy as np
import pytest
from numba import njit

from aeroctrl import load_case
from aeroctrl.aero.gusts import one_minus_cos
from aeroctrl.beam import dynamic
from aeroctrl.beam.data import _frozen
from aeroctrl.beam.model import Loads
from aeroctrl.beam.rotations import cross, crv2rot, crv2tan, quat2rot, rot2crv
from aeroctrl.coupling import NonlinearPlant, PlantSettings, fsi, plant_eval
from aeroctrl.coupling import kernels as K
from aeroctrl.coupling import plant as plant_module
from aeroctrl.coupling.interface import Interface
from aeroctrl.coupling.model import build_aeroelastic
from aeroctrl.coupling.threads import _blas_controller, limited_threads

CASE = "models/goland_gla.toml"
COARSE = {"aero.chordwise_panels": 6, "aero.spanwise_panels": 8, "aero.wake_chords": 5.0}
STEPS = 30
EXACT = {"fsi_near_wake_rows": None, "fsi_predictor": "previous", "fsi_beam_tangent": "own"}


# --- the former code (frozen copies) -----------------------------------------------------------
@njit
def old_section_coordinates(xi, flap, hinge_point, hinge_axis, beta, beta_dot):
    kz = xi.shape[0]
    x = xi.copy()
    xd = np.zeros((kz, 3))
    e = np.zeros((kz, 3))
    for p in range(kz):
        f = flap[p]
        if f < 0:
            continue
        a = hinge_axis[p]
        r = xi[p] - hinge_point[p]
        c = np.cos(beta[f])
        s = np.sin(beta[f])
        axr = cross(a, r)
        adr = a[0] * r[0] + a[1] * r[1] + a[2] * r[2]
        for i in range(3):
            x[p, i] = hinge_point[p, i] + r[i] * c + axr[i] * s + a[i] * adr * (1.0 - c)
        ep = cross(a, x[p] - hinge_point[p])
        for i in range(3):
            e[p, i] = ep[i]
            xd[p, i] = beta_dot[f] * ep[i]
    return x, xd, e


@njit
def old_node_frames(crv, crv_rate):
    nn = crv.shape[0]
    cab = np.empty((nn, 3, 3))
    tan = np.empty((nn, 3, 3))
    om = np.empty((nn, 3))
    for n in range(nn):
        psi = crv[n].copy()
        cab[n] = crv2rot(psi)
        tan[n] = crv2tan(psi)
        om[n] = K._mv(tan[n], crv_rate[n])
    return cab, tan, om


def old_qr_filter(v, eps):
    n, m = v.shape
    if m == 0:
        return np.zeros(0, dtype=int), None
    q, r = np.linalg.qr(v[:, :min(n, m)])
    d = np.abs(np.diag(r))
    norms = np.linalg.norm(v[:, :d.size], axis=0)
    return np.nonzero((d > eps * norms) & (norms > 0) & np.isfinite(d))[0], (q, r)


class OldIQNILS(fsi.IQNILS):
    """IQN-ILS as it was: columns stacked on every update, numpy's qr and solve."""

    def _columns(self):
        cur_v, cur_w = self._differences()
        if self.reuse > 0 and self._old:
            return (np.hstack([cur_v, *(o[0] for o in reversed(self._old))]),
                    np.hstack([cur_w, *(o[1] for o in reversed(self._old))]))
        return cur_v, cur_w

    def update(self, x, xt):
        r = xt - x
        self._r.append(r)
        self._xt.append(xt)
        v, wt = self._columns()
        if v.shape[1] == 0:
            return x + self.omega * r
        vs = self.weights[:, None] * v
        keep, qr = old_qr_filter(vs, self.qr_filter)
        if keep.size < vs.shape[1]:
            vs, wt = vs[:, keep], wt[:, keep]
            if vs.shape[1] == 0:
                return x + self.omega * r
            qr = np.linalg.qr(vs)
        q, rr = qr
        alpha = np.linalg.solve(rr, -(q.T @ (self.weights * r)))
        return xt + wt @ alpha

    def commit(self, x, xt):
        self._r.append(xt - x)
        self._xt.append(xt)
        if self.reuse > 0 and len(self._r) > 1:
            self._old.append(self._differences())


def old_vector(self, loads):
    return np.concatenate([loads.dead.ravel(), loads.follower.ravel()])


def old_loads(self, x):
    nn = self.n_nodes
    return Loads(x[:6 * nn].reshape(nn, 6), x[6 * nn:].reshape(nn, 6))


@contextmanager
def old_limited_threads(n) -> Iterator[None]:
    if n is None:
        yield
        return
    import numba

    old = numba.get_num_threads()
    numba.set_num_threads(max(1, min(int(n), numba.config.NUMBA_NUM_THREADS)))
    ctl = _blas_controller()
    try:
        if ctl is None:
            yield
        else:
            with ctl.limit(limits=int(n), user_api="blas"):
                yield
    finally:
        numba.set_num_threads(old)


def old_lattice_motion(self, state, flaps=None, flap_rates=None):
    """The former path: section coordinates, node frames and kinematics as separate calls
    (the former kernels); no frames kept, so the loads take the separate calls too."""
    return (*self.lattice_kinematics(state, flaps, flap_rates), None)


def old_beam_step(model, state, dt, loads=None, *, alpha=0.0, tolerance=1e-5, newton="modified",
                  tangent=None):
    """The former wrapper's first attempt (through step_with_report's fallback closure)."""
    return dynamic._newton_step(model, state, dt, loads, alpha, tolerance, 1e-9, 30, True,
                                newton, offset=None, inertial=None, shared=tangent)[0]


def _patch_former_code(monkeypatch):
    monkeypatch.setattr(K, "section_coordinates", old_section_coordinates)
    monkeypatch.setattr(K, "node_frames", old_node_frames)
    monkeypatch.setattr(Interface, "lattice_motion", old_lattice_motion)
    monkeypatch.setattr(fsi.LoadVector, "vector", old_vector)
    monkeypatch.setattr(fsi.LoadVector, "loads", old_loads)
    monkeypatch.setattr(Loads, "owning", classmethod(lambda cls, d, f: cls(d, f)))
    monkeypatch.setattr(Loads, "__add__", lambda a, b: Loads(_frozen(a.dead + b.dead),
                                                             _frozen(a.follower + b.follower)))
    monkeypatch.setattr(plant_module, "_threads", old_limited_threads)
    monkeypatch.setattr(plant_eval, "beam_step", old_beam_step)


# --- the plant, both ways ----------------------------------------------------------------------
def _run(settings: dict, former: bool):
    case = load_case(CASE, COARSE)
    lattice = build_aeroelastic(case).lattice
    plant = NonlinearPlant.from_case(case, PlantSettings(newmark_damping=0.005, **settings),
                                     gust=one_minus_cos(17.07, 20.0, lattice=lattice))
    if former:
        a = plant._accelerator
        plant._accelerator = OldIQNILS(a.weights, a.reuse, a.omega, a.qr_filter)
    m = plant.system.model
    n = plant.system.tip_node
    rows = []
    for k in range(STEPS):
        y = plant.step(np.full(plant.n_inputs, 0.02 * np.sin(0.3 * k)))
        st = plant.state
        b = st.beam
        twist = rot2crv(np.ascontiguousarray(crv2rot(np.ascontiguousarray(m.crv[n])).T
                                             @ crv2rot(np.ascontiguousarray(b.crv[n]))))
        assert st.output.tip_twist_deg == float(np.degrees(twist[0]))  # the former expression
        rows.append((np.asarray(y).copy(), st.output.incidence_deg, st.aero.gamma.copy(),
                     st.aero.wake.copy(), st.aero_loads.dead.copy(), st.aero_loads.follower.copy(),
                     b.positions.copy(), b.crv.copy(), b.accelerations.copy(),
                     b.crv_accelerations.copy(), st.output.root_strains.copy()))
    hist = [(r.iterations, r.residual, r.history) for r in plant.fsi_history]
    return rows, hist


@pytest.mark.parametrize("settings", [{}, EXACT], ids=["fast", "exact"])
def test_plant_equals_the_former_code_bit_for_bit(settings, monkeypatch):
    new, new_hist = _run(settings, former=False)
    with monkeypatch.context() as mp:
        _patch_former_code(mp)
        ref, ref_hist = _run(settings, former=True)
    assert new_hist == ref_hist
    for a, b in zip(new, ref, strict=True):
        for x, y in zip(a, b, strict=True):
            assert np.array_equal(x, y)
    iterations = [h[0] for h in new_hist]
    assert max(iterations) >= 3  # steps with more than one secant column are compared
    peaks = [r[1] for r in new]
    assert max(peaks) - min(peaks) > 0.1  # deg: the gust and the flap are in the steps


# --- the pieces --------------------------------------------------------------------------------
def _random_state(rng, system, scale: float):
    m = system.model
    nn = m.n_nodes
    base = system.undeformed()
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    return base.replace(positions=m.positions + 0.05 * rng.normal(size=(nn, 3)),
                        crv=scale * rng.normal(size=(nn, 3)),
                        velocities=rng.normal(size=(nn, 3)),
                        crv_rates=rng.normal(size=(nn, 3)), beta=rng.normal(size=6),
                        quaternion=q, origin=rng.normal(size=3))


@pytest.mark.parametrize("scale", [0.0, 1e-4, 0.3, 2.5])  # CRVs: zero, series, closed form
def test_lattice_motion_and_frame_loads_are_the_separate_calls(scale):
    """The one-call kinematics and the loads from its frames equal the former separate
    kernels (section coordinates, node frames, kinematics, nodal loads) bit for bit on random
    states: deformation, rates, attitude, origin, frame velocity and flaps."""
    system = build_aeroelastic(load_case(CASE, COARSE))
    iface = system.interface
    rng = np.random.default_rng(int(10 * scale) + 3)
    c = np.ascontiguousarray
    for _ in range(5):
        st = _random_state(rng, system, scale)
        b, bd = rng.normal(size=iface.n_flaps) * 0.3, rng.normal(size=iface.n_flaps)
        forces = rng.normal(size=(iface.n_vertices, 3)) * 10.0 ** rng.uniform(-3, 3)
        x, xd, e = old_section_coordinates(iface.xi, iface.flap, iface.hinge_point,
                                           iface.hinge_axis, c(b), c(bd))
        assert np.array_equal(np.stack(K.section_coordinates(
            iface.xi, iface.flap, iface.hinge_point, iface.hinge_axis, c(b), c(bd))),
            np.stack((x, xd, e)))
        cab, tan, om = old_node_frames(c(st.crv), c(st.crv_rates))
        new_frames = K.node_frames(c(st.crv), c(st.crv_rates))
        for u, v in zip(new_frames, (cab, tan, om), strict=True):
            assert np.array_equal(u, v)
        zeta, zdot = K.lattice_kinematics(iface.vertex_node, x, xd, c(st.positions),
                                          c(st.velocities), cab, om,
                                          c(quat2rot(c(st.quaternion))), c(st.origin),
                                          c(st.beta[:3]), c(st.beta[3:]))
        z2, zd2, frames = iface.lattice_motion(st, b, bd)
        assert np.array_equal(z2, zeta) and np.array_equal(zd2, zdot)
        assert frames.state is st and np.array_equal(frames.x, x)
        assert np.array_equal(frames.cab, cab)
        fol, dead = K.nodal_loads(iface.vertex_node, x, cab, c(quat2rot(c(st.quaternion)).T),
                                  c(forces), iface.model.n_nodes, -1, np.zeros(3))
        loads = iface.frame_loads(frames, forces)
        assert np.array_equal(loads.follower, fol) and np.array_equal(loads.dead, dead)
        assert not loads.follower.flags.writeable and np.abs(fol).max() > 0.0
        via = iface.nodal_loads(st, forces, b)  # the public call: the same numbers
        assert np.array_equal(via.follower, fol)


@pytest.mark.parametrize("n, m", [(252, 16), (252, 1), (252, 17), (5, 9), (3, 3), (40, 40)])
def test_qr_and_solve_are_numpys(n, m):
    """The IQN-ILS QR, its filter and the solve are numpy.linalg's qr (reduced), the former
    filter and numpy.linalg.solve bit for bit, columns spanning twelve decades; a singular
    matrix raises numpy's error."""
    rng = np.random.default_rng(n + 100 * m)
    for _ in range(10):
        v = rng.normal(size=(n, m)) * 10.0 ** rng.uniform(-6, 6, size=(1, m))
        q, r = fsi._qr(v)
        q0, r0 = np.linalg.qr(v)
        assert np.array_equal(q, q0) and np.array_equal(r, r0)
        assert not np.signbit(r[np.tril_indices(r.shape[0], -1, r.shape[1])]).any()
        keep, (q1, r1) = fsi._qr_filter(v, 1e-4)
        keep0, (q2, r2) = old_qr_filter(v, 1e-4)
        assert np.array_equal(keep, keep0) and np.array_equal(r1, r2)
        k = r.shape[0]
        if k == r.shape[1]:
            rhs = rng.normal(size=k)
            assert np.array_equal(fsi._solve(r, rhs), np.linalg.solve(r, rhs))
    with pytest.raises(np.linalg.LinAlgError, match="Singular matrix"):
        fsi._solve(np.zeros((3, 3)), np.ones(3))


def test_filter_keep_is_the_numpy_mask():
    """The QR filter's compiled mask keeps the columns numpy's expression kept, diagonals
    and norms over twelve decades with NaN, infinite and zero entries among them."""
    rng = np.random.default_rng(11)
    special = np.array([np.nan, np.inf, -np.inf, 0.0, -0.0, 1e-300])
    for _ in range(200):
        k = int(rng.integers(1, 20))
        r = rng.normal(size=(k, k + int(rng.integers(0, 3)))) * 10.0 ** rng.uniform(-6, 6)
        norms = np.abs(rng.normal(size=k)) * 10.0 ** rng.uniform(-6, 6, size=k)
        hit = rng.random(k) < 0.2
        r[np.arange(k)[hit], np.arange(k)[hit]] = rng.choice(special, hit.sum())
        norms[rng.random(k) < 0.1] = 0.0
        norms = np.where(rng.random(k) < 0.05, np.nan, norms)
        eps = 10.0 ** rng.uniform(-8, 0)
        d = np.abs(np.diag(r))[:k]
        with np.errstate(invalid="ignore"):
            ref = np.nonzero((d > eps * norms) & (norms > 0) & np.isfinite(d))[0]
        assert np.array_equal(K.qr_filter_keep(r, norms, eps), ref)


@pytest.mark.parametrize("seed, reuse", [(7, 4), (8, 4), (9, 16), (10, 1)])
def test_iqnils_stacked_columns_are_the_former_updates(seed, reuse):
    """IQN-ILS with its kept columns stacked once per step returns the former updates bit
    for bit over steps of one to five evaluations, past the reuse window (kept steps
    dropped) and a reset, and hands its least squares the same columns in the same memory
    order (C or Fortran, which the products and norms depend on): driven by a random
    linear interface map."""
    rng = np.random.default_rng(seed)
    n = 48
    weights = np.where(np.arange(n) % 6 >= 3, 1.0 / 1.8, 1.0)
    new, old = fsi.IQNILS(weights, reuse=reuse), OldIQNILS(weights, reuse=reuse)
    orders = set()
    jac = 0.5 * rng.normal(size=(n, n)) / np.sqrt(n)
    for step in range(24):
        if step == 13:
            new.reset()
            old.reset()
        new.start()
        old.start()
        f = rng.normal(size=n)
        x = rng.normal(size=n)
        for _ in range(int(rng.integers(1, 6))):
            xt = jac @ x + f
            for acc in (new, old):  # the columns as the update sees them, and their layout
                acc._r.append(xt - x)
                acc._xt.append(xt)
            for a, b in zip(new._columns(), old._columns(), strict=True):
                assert np.array_equal(a, b)
                assert (a.flags.c_contiguous, a.flags.f_contiguous) == (
                    b.flags.c_contiguous, b.flags.f_contiguous)
                if b.shape[1] >= 2:
                    orders.add("C" if b.flags.c_contiguous else "F")
            for acc in (new, old):
                acc._r.pop()
                acc._xt.pop()
            xn, xo = new.update(x, xt), old.update(x, xt)
            assert np.array_equal(xn, xo)
            x = xn
        xt = jac @ x + f
        new.commit(x, xt)
        old.commit(x, xt)
        assert len(new._old) == len(old._old) == min(step + 1 - (step >= 13) * 13, reuse)
        former = [np.hstack([o[i] for o in reversed(old._old)]) for i in (0, 1)]
        for a, b in zip(new._stacked, former, strict=True):
            assert np.array_equal(a, b) and a.flags.c_contiguous
    assert orders == {"C", "F"}  # both memory orders were compared


def test_load_vectors_round_trip_exactly():
    """A Loads made from a vector holds read-only views of one copy of it, which is also its
    vector; a Loads' vector is the former concatenation, read-only and made once."""
    space = fsi.LoadVector(5, 1.8)
    rng = np.random.default_rng(2)
    x = rng.normal(size=60)
    loads = space.loads(x)
    x[0] = 99.0  # the Loads copied it
    assert loads.dead[0, 0] != 99.0 and not loads.dead.flags.writeable
    v = space.vector(loads)
    assert np.array_equal(v, old_vector(space, loads)) and not v.flags.writeable
    other = Loads(rng.normal(size=(5, 6)), rng.normal(size=(5, 6)))
    w = space.vector(other)
    assert w is space.vector(other) and np.array_equal(w, old_vector(space, other))
    total = loads + other
    assert np.array_equal(total.dead, loads.dead + other.dead)
    assert not total.dead.flags.writeable and not total.follower.flags.writeable



def test_copied_loads_are_read_only_and_carry_no_cached_vector():
    """copy, deepcopy and a pickle round trip in memory rebuild a Loads from its two arrays:
    read-only, equal, and without the original's cached load vector (which a writable copy
    could otherwise contradict)."""
    import copy
    import pickle

    space = fsi.LoadVector(3, 1.0)
    loads = Loads(np.arange(18.0).reshape(3, 6), -np.arange(18.0).reshape(3, 6))
    space.vector(loads)
    for other in (copy.copy(loads), copy.deepcopy(loads), pickle.loads(pickle.dumps(loads))):
        assert np.array_equal(other.dead, loads.dead)
        assert np.array_equal(other.follower, loads.follower)
        assert not other.dead.flags.writeable and not other.follower.flags.writeable
        assert fsi._VECTOR not in other.__dict__
        assert np.array_equal(space.vector(other), space.vector(loads))


def test_private_gufuncs_agree_with_numpy_or_are_not_used():
    """The QR / solve shortcut through numpy's private gufuncs is used only if its import-time
    self-check (the public functions' bits on a fixed system) passes."""
    assert fsi._lapack is None or fsi._private_gufuncs_agree()

def test_thread_limit_sets_and_restores_the_counts():
    """Inside the block Numba and every BLAS library run ``n`` threads, as with
    threadpoolctl's own limiter; afterwards the counts are back, nested blocks included;
    ``None`` changes nothing."""
    import numba

    ctl = _blas_controller()

    def counts():
        blas = [] if ctl is None else [lib.num_threads for lib in ctl.lib_controllers
                                       if lib.user_api == "blas"]
        return numba.get_num_threads(), blas

    before = counts()
    with limited_threads(1):
        inside = counts()
        with limited_threads(1):
            assert counts() == inside
        assert counts() == inside
        with old_limited_threads(1):
            assert counts() == inside  # the former limiter: the same counts
    assert inside[0] == 1 and all(c == 1 for c in inside[1])
    assert counts() == before
    with limited_threads(None):
        assert counts() == before


def test_beam_step_first_attempt_and_its_fallback(monkeypatch):
    """The beam step's directly called first attempt is the former path's state bit for bit;
    a step whose first attempt fails still falls back to halved steps, reporting the
    failure (not repeating the attempt)."""
    case = load_case(CASE, COARSE)
    plant = NonlinearPlant.from_case(case, PlantSettings(newmark_damping=0.005))
    st, m = plant.state, plant.system.model
    loads = st.aero_loads + plant.constant_loads
    new = dynamic.step(m, st.beam, plant.dt, loads, alpha=0.005)
    ref = old_beam_step(m, st.beam, plant.dt, loads, alpha=0.005)
    for name in ("positions", "crv", "velocities", "crv_rates", "accelerations"):
        assert np.array_equal(getattr(new, name), getattr(ref, name))
    calls = []
    real = dynamic._newton_step

    def once_failing(*args, **kwargs):
        calls.append(args[2])
        if len(calls) == 1:
            raise dynamic.ConvergenceError("first attempt fails (test)", [1.0])
        return real(*args, **kwargs)

    monkeypatch.setattr(dynamic, "_newton_step", once_failing)
    out, report = dynamic.step_with_report(m, st.beam, plant.dt, loads, alpha=0.005)
    assert calls == [plant.dt, plant.dt / 2, plant.dt / 2]  # attempted once at dt
    assert report.substeps == 2 and report.failures == ("first attempt fails (test)",)
    assert out.time == pytest.approx(st.beam.time + plant.dt, abs=1e-15)
