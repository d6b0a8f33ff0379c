"""Consistent tangents (eqs 3.30-3.31) against central differences of the residual (eq 3.24).

The reference is deformed (random nodal perturbations of 0.1 m and 0.4 rad), moving (random nodal
rates and accelerations) and, for the non-fixed cases, in a translating and rotating A frame;
the model has two members joined at a junction with different material frames, anisotropic
stiffness with couplings, mass-centroid offsets, a lumped mass, dead and follower loads and
gravity in a tilted A frame.
"""


import numpy as np
import pytest

from aeroctrl.beam.assembly import state_residual, state_tangents
from aeroctrl.beam.model import BeamState, Member, line_frames, make_model


def _model(npe: int, free_flying: bool):
    ne = 2
    n = ne * (npe - 1) + 1
    s = np.linspace(0.0, 1.0, n)
    pts = np.column_stack([0.3 * np.sin(s), 2.0 * s, 0.2 * s**2])
    stiff = np.diag([1e5, 5e4, 6e4, 2e3, 3e3, 8e3])
    stiff[0, 4] = stiff[4, 0] = 300.0
    stiff[1, 5] = stiff[5, 1] = -200.0
    jj = np.array([[0.5, 0.02, 0.01], [0.02, 0.2, 0.03], [0.01, 0.03, 0.4]])
    m0 = Member("main", pts, line_frames(pts, (0, 0, 1), 0.3 * s), np.stack([stiff, 1.3 * stiff]),
                np.array([2.0, 1.5]), np.array([[0.0, 0.05, 0.02], [0.0, 0.03, -0.01]]),
                np.stack([jj, 0.8 * jj]))
    # second member from the middle node of member 0, along -x with its own frames
    root = pts[npe - 1]
    pts1 = root + np.column_stack([-1.5 * s, 0.1 * s, -0.2 * s])
    m1 = Member("branch", pts1, line_frames(pts1, (0, 1, 1), -0.2 * s), np.stack([stiff, stiff]),
                np.array([1.0, 1.0]), np.array([[0.0, -0.04, 0.0], [0.0, -0.04, 0.0]]),
                np.stack([jj, jj]), parent=(0, npe - 1))
    nn = 2 * n - 1
    dead = np.zeros((nn, 6))
    fol = np.zeros((nn, 6))
    dead[n - 1] = [1, 2, 3, 0.4, 0.5, 0.6]
    fol[n - 1] = [3, -2, 1, 0.3, -0.2, 0.5]
    fol[nn - 1] = [1, 1, 1, 0.1, 0.2, 0.3]
    return make_model([m0, m1], npe, clamped_nodes=() if free_flying else (0,),
                      free_flying=free_flying, body_node=0, gravity=(0.3, -0.2, -9.8),
                      lumped=[(n - 1, 3.0, (0.1, 0.2, -0.1), np.diag([0.1, 0.2, 0.3]))],
                      dead_loads=dead, follower_loads=fol)


def _state(model, moving_frame: bool, seed: int) -> BeamState:
    rng = np.random.default_rng(seed)
    nn = model.n_nodes
    q = np.array([0.9, 0.1, -0.3, 0.2])
    return BeamState.reference(model).replace(
        positions=model.positions + 0.1 * rng.normal(size=(nn, 3)),
        crv=model.crv + 0.4 * rng.normal(size=(nn, 3)),
        velocities=rng.normal(size=(nn, 3)), crv_rates=rng.normal(size=(nn, 3)),
        accelerations=rng.normal(size=(nn, 3)), crv_accelerations=rng.normal(size=(nn, 3)),
        beta=rng.normal(size=6) if moving_frame else np.zeros(6),
        beta_dot=rng.normal(size=6) if moving_frame else np.zeros(6),
        quaternion=q / np.linalg.norm(q))


def _perturbed(model, st, j, kind, h):
    """The state with DOF j of the displacement/rate/acceleration fields shifted by h."""
    fields = {"K": ("positions", "crv", None), "C": ("velocities", "crv_rates", "beta"),
              "M": ("accelerations", "crv_accelerations", "beta_dot")}[kind]
    if j >= model.n_dof:
        if fields[2] is None:
            return None
        b = np.array(getattr(st, fields[2]))
        b[j - model.n_dof] += h
        return st.replace(**{fields[2]: b})
    node = int(np.nonzero((model.node_dof >= 0) & (model.node_dof <= j)
                          & (model.node_dof + 6 > j))[0][0])
    k = j - int(model.node_dof[node])
    name = fields[0] if k < 3 else fields[1]
    arr = np.array(getattr(st, name))
    arr[node, k % 3] += h
    return st.replace(**{name: arr})


@pytest.mark.parametrize("npe", [2, 3])
@pytest.mark.parametrize("case", ["fixed_frame", "moving_frame", "free_flying"])
def test_tangents_equal_central_differences(npe, case):
    model = _model(npe, free_flying=case == "free_flying")
    st = _state(model, moving_frame=case != "fixed_frame", seed=npe)
    k, c, m = state_tangents(model, st)
    nt = model.n_total
    # Step sizes: displacements h = 1e-6 (truncation ~1e-12 relative, round-off of the 1e5 N
    # residual ~1e-16 * 1e5 / 1e-6 = 1e-5 absolute, i.e. ~1e-10 relative to |K| ~ 1e5).  The
    # residual is exactly quadratic in the rates and linear in the accelerations, so central
    # differences with h = 1e-2 are exact up to round-off (~1e-9 relative to |C|, |M| ~ 1-10).
    for kind, mat, h in (("K", k, 1e-6), ("C", c, 1e-2), ("M", m, 1e-2)):
        fd = np.zeros((nt, nt))
        for j in range(nt):
            plus = _perturbed(model, st, j, kind, h)
            if plus is None:
                continue
            minus = _perturbed(model, st, j, kind, -h)
            fd[:, j] = (state_residual(model, plus) - state_residual(model, minus)) / (2 * h)
        rel = np.abs(mat - fd).max() / np.abs(fd).max()
        assert rel < 1e-6, f"{kind}: relative error {rel:.2e}"


def test_parallel_element_driver_equals_serial():
    # models with >= PARALLEL_MIN_ELEMENTS elements use the prange driver; it must give the same
    # element terms as the serial one (identical arithmetic per element: exact equality).
    from aeroctrl.beam import elements as el
    from aeroctrl.beam.assembly import _w

    model = _model(3, free_flying=True)
    st = _state(model, moving_frame=True, seed=5)
    args = (model.connectivity, _w(st.positions), _w(st.crv), _w(st.velocities),
            _w(st.crv_rates), _w(st.accelerations), _w(st.crv_accelerations), _w(st.beta),
            _w(st.beta_dot), _w(st.gravity_a(model)), model.nk, model.dnk, model.wk,
            model.stiffness, model.gamma0, model.kappa0, model.nm, model.wm, model.mass,
            model.cg, model.inertia, 2, True, False, 1.0, 1.0, 1.0, False)
    for a, b in zip(el._element_terms_parallel(*args), el._element_terms_serial(*args),
                    strict=True):
        assert np.array_equal(a, b)


def test_fixed_frame_element_driver_equals_general():
    # clamped structures at rest use the driver without the moving-frame inertial terms; it
    # runs the same element arithmetic in the same order as the general driver with
    # fixed=True: exact equality, for each inertia mode, with and without combined tangents
    from aeroctrl.beam import elements as el
    from aeroctrl.beam.assembly import _w

    model = _model(3, free_flying=False)
    st = _state(model, moving_frame=False, seed=7)
    for mode in (0, 1, 2):
        for comb in ((1.0, 1.0, 1.0, False), (1.0, 2e3, 4e6, True)):
            args = (model.connectivity, _w(st.positions), _w(st.crv), _w(st.velocities),
                    _w(st.crv_rates), _w(st.accelerations), _w(st.crv_accelerations),
                    _w(st.beta), _w(st.beta_dot), _w(st.gravity_a(model)), model.nk,
                    model.dnk, model.wk, model.stiffness, model.gamma0, model.kappa0,
                    model.nm, model.wm, model.mass, model.cg, model.inertia, mode, True, True,
                    *comb)
            for a, b in zip(el._element_terms_fixed(*args), el._element_terms_serial(*args),
                            strict=True):
                assert np.array_equal(a, b), (mode, comb)


def test_attitude_derivative_of_gravity():
    # free-flying with gravity: the residual depends on the attitude through g_A = C_AG g_G;
    # K_attitude = d r / d phi for a small rotation phi of A (C_GA -> C_GA exp(skew(phi))),
    # against central differences (h = 1e-6: truncation ~1e-12, round-off ~1e-9 relative)
    from aeroctrl.beam import linearise
    from aeroctrl.beam.rotations import quat_multiply

    model = _model(3, free_flying=True)
    st = _state(model, moving_frame=True, seed=11)
    lin = linearise(model, st)
    h = 1e-6
    fd = np.zeros((model.n_total, 3))
    for j in range(3):
        cols = []
        for sg in (1.0, -1.0):
            dq = np.zeros(4)
            dq[0] = np.cos(0.5 * h)
            dq[1 + j] = sg * np.sin(0.5 * h)
            q = quat_multiply(np.ascontiguousarray(st.quaternion), dq)
            cols.append(state_residual(model, st.replace(quaternion=q)))
        fd[:, j] = (cols[0] - cols[1]) / (2 * h)
    assert np.abs(lin.K_attitude - fd).max() / np.abs(fd).max() < 1e-6
