"""The discrete-time LTI type: its forms describe one transfer function.

All comparisons are between exact algebraic rewritings of the same model (descriptor vs
explicit, inputs at n+1 vs n, dense vs sparse, ours vs python-control), so they agree to
round-off: tolerances are 1e-10 relative.
"""

import numpy as np
import pytest
import scipy.sparse as sp

from aeroctrl.lti import DiscreteLTI
from aeroctrl.scaling import Scaling


def random_model(n=7, m=2, p=3, seed=0, next_step=True, descriptor=True):
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(n, n))
    a *= 0.8 / np.abs(np.linalg.eigvals(a)).max()
    e = np.eye(n) + 0.3 * rng.normal(size=(n, n)) if descriptor else None
    if e is not None:
        a = e @ a  # keeps the pencil's eigenvalues those of the scaled a (stable)
    return DiscreteLTI(a, rng.normal(size=(n, m)), rng.normal(size=(p, n)),
                       rng.normal(size=(p, m)), 0.1, E=e, inputs_at_next_step=next_step)


def rel(a, b):
    return np.abs(a - b).max() / np.abs(b).max()


@pytest.mark.parametrize("next_step", [True, False])
@pytest.mark.parametrize("descriptor", [True, False])
def test_forms_share_one_transfer_function(next_step, descriptor):
    s = random_model(next_step=next_step, descriptor=descriptor)
    w = np.linspace(0.0, s.nyquist_frequency, 9)
    h = s.frequency_response(w)
    assert h.shape == (3, 2, 9)
    assert rel(s.explicit().frequency_response(w), h) < 1e-10
    std = s.standard()
    assert not std.inputs_at_next_step and not std.is_descriptor
    assert rel(std.frequency_response(w), h) < 1e-10
    sparse = DiscreteLTI(sp.csr_matrix(s.A), sp.csr_matrix(s.B), sp.csr_matrix(s.C),
                         sp.csr_matrix(s.D), s.dt,
                         E=None if s.E is None else sp.csr_matrix(s.E),
                         inputs_at_next_step=next_step)
    assert rel(sparse.frequency_response(w), h) < 1e-10
    # the transfer function by its definition H = C (zE - A)^-1 z^d B + D
    z = np.exp(1j * w[3] * s.dt)
    e = np.eye(7) if s.E is None else s.E
    direct = s.C @ np.linalg.solve(z * e - s.A, s.B) * (z if next_step else 1.0) + s.D
    assert rel(h[:, :, 3], direct) < 1e-10


def test_simulation_matches_the_standard_form_and_the_frequency_response():
    s = random_model(seed=3)
    rng = np.random.default_rng(4)
    u = rng.normal(size=(40, 2))
    u[0] = 0.0  # zero initial state and input: the standard form starts from xi = 0 too
    y, x = s.simulate(u)
    y_std, _ = s.standard().simulate(u)
    assert rel(y_std, y) < 1e-10
    # the state equation holds at every step (inputs at n + 1)
    for n in range(1, 40):
        np.testing.assert_allclose(s.E @ x[n], s.A @ x[n - 1] + s.B @ u[n], atol=1e-10)
    # a sinusoid's steady state is the frequency response (the model is stable)
    w = 0.7
    steps = np.arange(600)
    u = np.stack([np.cos(w * s.dt * steps), np.zeros(600)], axis=1)
    y, _ = s.simulate(u)
    h = s.frequency_response(w)[:, 0, 0]
    expected = np.real(h[:, None] * np.exp(1j * w * s.dt * steps)[None, :]).T
    assert rel(y[-50:], expected[-50:]) < 1e-8


def test_python_control_round_trip():
    import control  # a core dependency: a missing one must fail, not skip

    s = random_model(seed=5)
    cs = s.to_control()
    w = np.linspace(0.05, 3.0, 6)
    assert rel(control.frequency_response(cs, w).complex, s.frequency_response(w)) < 1e-10
    back = DiscreteLTI.from_control(cs)
    assert back.dt == s.dt
    assert rel(back.frequency_response(w), s.frequency_response(w)) < 1e-10
    with pytest.raises(ValueError, match="continuous"):
        DiscreteLTI.from_control(control.ss(cs.A, cs.B, cs.C, cs.D))


def test_eigenvalues_of_the_pencil_and_maps():
    s = random_model(seed=6)
    lam = s.eigenvalues()
    assert np.allclose(np.sort_complex(lam), np.sort_complex(s.explicit().eigenvalues()))
    assert s.spectral_radius() == pytest.approx(0.8, rel=1e-10)
    t_in = np.array([[1.0], [2.0]])
    t_out = np.array([[1.0, 0.0, -1.0]])
    w = np.array([0.3, 1.1])
    h = s.with_input_map(t_in, ("v",)).with_output_map(t_out, ("y",)).frequency_response(w)
    assert rel(h, np.einsum("ij,jkw,kl->ilw", t_out, s.frequency_response(w), t_in)) < 1e-10
    # projection on the whole space is a change of basis
    v = np.linalg.qr(np.random.default_rng(7).normal(size=(7, 7)))[0]
    assert rel(s.project(v).frequency_response(w), s.frequency_response(w)) < 1e-10


def test_scaling_and_validation():
    s = random_model()
    s2 = DiscreteLTI(s.A, s.B, s.C, s.D, 0.1, scaling=Scaling(2.0, 10.0, 1.2))
    assert s2.time_step_seconds == pytest.approx(0.1 * 0.1)  # c/(2V) = 0.1 s
    assert s2.nyquist_frequency == pytest.approx(np.pi / 0.1)
    with pytest.raises(ValueError, match="D has shape"):
        DiscreteLTI(s.A, s.B, s.C, np.zeros((1, 1)), 0.1)
    with pytest.raises(ValueError, match="names"):
        DiscreteLTI(s.A, s.B, s.C, s.D, 0.1, input_names=("a",))


# --- notebook interop: seconds, interconnection, one simulation convention, persistence ------
def scaled_model(seed=11):
    s = random_model(seed=seed)
    return DiscreteLTI(s.A, s.B, s.C, s.D, 0.3, E=s.E, inputs_at_next_step=True,
                       scaling=Scaling(1.8288, 140.0, 1.02), input_names=("flap", "w"),
                       output_names=("a", "b", "c"))


def test_to_control_is_in_seconds_and_from_control_reads_seconds():
    import control

    s = scaled_model()
    cs = s.to_control()
    assert cs.dt == pytest.approx(s.time_step_seconds, rel=1e-15)  # 1.96 ms, not 0.3
    assert cs.input_labels == ["flap", "w"] and cs.output_labels == ["a", "b", "c"]
    assert s.to_control("nondimensional").dt == s.dt
    back = DiscreteLTI.from_control(cs, scaling=s.scaling)
    assert back.dt == pytest.approx(s.dt, rel=1e-14) and back.input_names == ("flap", "w")
    w = np.linspace(1.0, 700.0, 5)  # rad/s
    assert rel(back.frequency_response(w, unit="rad/s"), s.frequency_response(w, "rad/s")) < 1e-10
    nd = DiscreteLTI.from_control(s.to_control("nondimensional"), scaling=s.scaling,
                                  time="nondimensional")
    assert nd.dt == s.dt
    with pytest.warns(UserWarning, match="time='nondimensional'"):   # 0.3 s read as seconds
        DiscreteLTI.from_control(s.to_control("nondimensional"), scaling=s.scaling)
    with pytest.raises(ValueError, match="unspecified"):
        DiscreteLTI.from_control(control.ss(cs.A, cs.B, cs.C, cs.D, True))
    with pytest.raises(ValueError, match="time = 'hours'"):
        s.to_control("hours")


def test_frequency_response_in_reduced_frequency_rad_s_and_hz():
    s = scaled_model()
    f_hz = np.array([1.0, 7.6, 40.0])
    k = s.scaling.reduced_frequency(f_hz)
    h = s.frequency_response(k)
    assert rel(s.frequency_response(2 * np.pi * f_hz, unit="rad/s"), h) < 1e-12
    assert rel(s.frequency_response(f_hz, unit="Hz"), h) < 1e-12
    with pytest.raises(ValueError, match="unit = 'k'"):
        s.frequency_response(k, unit="k")


def test_interconnections_match_python_control_and_keep_names():
    import control

    s = scaled_model()
    o = random_model(n=4, m=3, p=2, seed=12, next_step=False, descriptor=False)
    o = DiscreteLTI(o.A, o.B, o.C, o.D, s.dt, scaling=s.scaling, output_names=("p", "q"))
    k = random_model(n=3, m=3, p=2, seed=13, next_step=False, descriptor=False)
    k = DiscreteLTI(k.A, 0.1 * k.B, k.C, 0.1 * k.D, s.dt, scaling=s.scaling)
    w = np.linspace(1.0, 1500.0, 9)  # rad/s
    cs, co, ck = s.to_control(), o.to_control(), k.to_control()
    pairs = [(s.series(o), control.series(cs, co)),
             (s.parallel(s, sign=-1.0), control.parallel(cs, -cs)),
             (s.feedback(k), control.feedback(cs, ck)),
             (s.feedback(0.05 * np.ones((2, 3)), sign=1.0),
              control.feedback(cs, 0.05 * np.ones((2, 3)), sign=1))]
    for ours, theirs in pairs:
        ref = control.frequency_response(theirs, w).complex
        assert np.abs(ours.frequency_response(w, "rad/s") - ref).max() < 1e-10 * max(
            1.0, np.abs(ref).max())
    ser = s.series(o)
    assert ser.input_names == ("flap", "w") and ser.output_names == ("p", "q")
    assert ser.scaling == s.scaling and ser.dt == s.dt
    other = DiscreteLTI(o.A, o.B, o.C, o.D, 0.002)  # seconds, not the same sample time
    with pytest.raises(ValueError, match="sample times differ"):
        s.series(other)
    with pytest.raises(ValueError, match="inputs"):
        s.series(np.ones((1, 2)))  # a gain of 2 inputs after 3 outputs


def test_simulate_starts_at_rest_in_every_form_like_forced_response():
    """The reported fake 4.7 % error floor: with an input at step 0 the descriptor form started
    from x0 = 0 and the standard form from xi0 = 0. Now both (and python-control) start at
    rest; an explicit x0 is the model's own state at step 0."""
    import control

    s = scaled_model(seed=14)
    u = np.random.default_rng(15).normal(size=(60, 2))   # u[0] != 0
    y, x = s.simulate(u)
    y_std, _ = s.standard().simulate(u)
    assert rel(y_std, y) < 1e-10
    ct = control.forced_response(s.to_control(), T=np.arange(60) * s.time_step_seconds,
                                 U=u.T).outputs.T
    assert rel(ct, y) < 1e-10
    np.testing.assert_allclose(s.E @ x[0], s.B @ u[0], atol=1e-12)   # x[-1] = 0
    y0, x0 = s.simulate(u, x0=np.zeros(s.n_states))    # the reference state, u[0] not yet felt
    assert np.all(x0[0] == 0) and rel(y0, y) > 1e-3
    with pytest.raises(ValueError, match=r"expected \(N, 2\)"):
        s.simulate(np.zeros((10, 3)))


def test_save_load_and_matlab_export(tmp_path):
    import scipy.io

    from aeroctrl.errors import ArtifactError

    s = scaled_model()
    sparse = DiscreteLTI(sp.csr_matrix(s.A), sp.csr_matrix(s.B), sp.csr_matrix(s.C),
                         sp.csr_matrix(s.D), s.dt, E=sp.csr_matrix(s.E),
                         inputs_at_next_step=True, scaling=s.scaling,
                         input_names=s.input_names, output_names=s.output_names)
    for m in (s, sparse):
        back = DiscreteLTI.load(m.save(tmp_path / "m.npz"))
        assert back.scaling == m.scaling and back.input_names == m.input_names
        assert sp.issparse(back.A) == sp.issparse(m.A)
        for name in ("A", "B", "C", "D", "E"):
            a, b = getattr(back, name), getattr(m, name)
            a, b = (x.toarray() if sp.issparse(x) else x for x in (a, b))
            assert np.array_equal(a, b), name
    path = tmp_path / "m.npz"
    data = bytearray(path.read_bytes())
    data[-200] ^= 0xFF
    path.write_bytes(bytes(data))
    with pytest.raises(ArtifactError):
        DiscreteLTI.load(path)
    from aeroctrl.io import save_artifact

    save_artifact(tmp_path / "other.npz", {"x": np.zeros(2)}, {"kind": "something"})
    with pytest.raises(ArtifactError, match="not a DiscreteLTI"):
        DiscreteLTI.load(tmp_path / "other.npz")
    mat = scipy.io.loadmat(s.to_mat(tmp_path / "m.mat"))
    std = s.standard()
    for name in ("A", "B", "C", "D"):
        np.testing.assert_array_equal(mat[name], getattr(std, name))
    assert mat["Ts"][0, 0] == pytest.approx(s.time_step_seconds, rel=1e-15)
    assert [str(x[0][0]) for x in mat["InputName"]] == ["flap", "w"]
    assert [str(x[0][0]) for x in mat["OutputName"]] == ["a", "b", "c"]
    sc = mat["Scaling"][0, 0]
    assert float(sc["velocity"][0, 0]) == 140.0 and float(sc["chord"][0, 0]) == 1.8288


def test_repr_is_short_and_says_sizes_time_and_names():
    n = 3000
    big = DiscreteLTI(sp.identity(n, format="csr") * 0.5, sp.csr_matrix((n, 2)),
                      sp.csr_matrix((3, n)), sp.csr_matrix((3, 2)), 0.3,
                      scaling=Scaling(1.8288, 140.0, 1.02), input_names=("flap", "gust w/V"),
                      output_names=("root_bending_strain", "root_torsion_strain", "tip"))
    text = repr(big)
    assert len(text) < 300, text
    for part in ("3000 states", "'flap'", "'root_torsion_strain'", "1.959 ms", "sparse"):
        assert part in text, (part, text)


def _bad_lti(**kw):
    s = random_model(n=3, m=2, p=2, descriptor=False, next_step=False)
    args = {"A": s.A, "B": s.B, "C": s.C, "D": s.D, "dt": 0.1}
    args.update(kw)
    with pytest.raises(ValueError) as exc:
        DiscreteLTI(**args)
    text = str(exc.value)
    assert "\n" not in text, text
    return text


def test_bad_matrices_and_sample_times_are_one_line_errors():
    a = random_model(n=3, m=2, p=2, descriptor=False).A
    nan = a.copy()
    nan[1, 2] = np.nan
    assert "DiscreteLTI.A has non-finite" in _bad_lti(A=nan)
    assert "DiscreteLTI.B has non-finite" in _bad_lti(B=np.full((3, 2), np.inf))
    assert "DiscreteLTI.C: dtype complex128" in _bad_lti(C=np.ones((2, 3)) * 1j)
    assert "DiscreteLTI.A has shape (3,) (1-D)" in _bad_lti(A=a[0])
    assert "DiscreteLTI.D is not a numeric matrix" in _bad_lti(D=None)
    assert "DiscreteLTI.A is not a matrix" in _bad_lti(A=[[1.0, 2.0], [3.0]])
    assert "inconsistent with A (3, 3)" in _bad_lti(B=np.ones((2, 2)))
    sparse_nan = sp.csr_matrix(nan)
    assert "DiscreteLTI.A has non-finite" in _bad_lti(A=sparse_nan)
    assert "DiscreteLTI.A: dtype complex128" in _bad_lti(A=sp.csr_matrix(a * 1j))
    for dt in (np.inf, np.nan, 0.0, -0.1, "0.01", True, None):
        assert f"DiscreteLTI.dt = {dt!r}: allowed values are finite numbers > 0" in \
            _bad_lti(dt=dt), dt


def test_array_likes_become_float_arrays_and_sparse_stays_sparse():
    s = random_model(n=3, m=2, p=2, descriptor=False, next_step=False)
    listed = DiscreteLTI(s.A.tolist(), s.B.tolist(), s.C.tolist(), s.D.tolist(), 1)
    assert isinstance(listed.A, np.ndarray) and listed.A.dtype == np.float64
    assert isinstance(listed.dt, float) and listed.dt == 1.0
    np.testing.assert_array_equal(listed.simulate(np.ones((4, 2)))[0],
                                  s.simulate(np.ones((4, 2)))[0])  # the same arithmetic
    sparse = DiscreteLTI(sp.csr_matrix(s.A), s.B, s.C, s.D, 0.1, E=sp.identity(3, format="csr"))
    assert sp.issparse(sparse.A) and sp.issparse(sparse.E)
    for fmt in ("lil", "dok"):  # entries in lists / a dict: checked through their CSR form
        other = DiscreteLTI(sp.csr_matrix(s.A).asformat(fmt), s.B, s.C, s.D, 0.1)
        np.testing.assert_allclose(other.simulate(np.ones((4, 2)))[0],
                                   s.simulate(np.ones((4, 2)))[0], rtol=1e-12, atol=1e-14)
        bad = sp.csr_matrix(s.A).asformat(fmt)
        bad[0, 0] = np.nan
        with pytest.raises(ValueError, match="non-finite entries"):
            DiscreteLTI(bad, s.B, s.C, s.D, 0.1)
    # an empty (static gain) model is still a model
    gain = DiscreteLTI(np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((1, 0)), np.ones((1, 2)),
                       0.1)
    assert gain.n_states == 0


def test_a_singular_descriptor_matrix_is_refused():
    s = random_model(n=3, m=2, p=2, descriptor=False, next_step=False)
    # a zero row (an algebraic state) at construction
    assert "DiscreteLTI.E is singular (zero row 0)" in _bad_lti(E=np.zeros((3, 3)))
    e = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 1.0, 0.0]])  # rows non-zero
    assert "zero column 2" in _bad_lti(E=sp.csr_matrix(e))
    # rank 2 without a zero row or column: refused where E is factorised, dense and sparse
    low = np.array([[1.0, 1.0, 0.0], [1.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    for e in (low, sp.csr_matrix(low)):
        m = DiscreteLTI(s.A, s.B, s.C, s.D, 0.1, E=e)
        for call in (m.explicit, lambda m=m: m.simulate(np.ones((3, 2)))):
            with pytest.raises(ValueError, match=r"DiscreteLTI.E is singular .*not supported"):
                call()


def test_an_artifact_missing_an_array_names_it(tmp_path):
    from aeroctrl.errors import ArtifactError
    from aeroctrl.io import load_artifact, save_artifact

    s = random_model(n=3, m=2, p=2)
    arrays, meta = load_artifact(s.save(tmp_path / "m.npz"))
    del arrays["C"]
    meta = {k: v for k, v in meta.items() if k not in ("checksum", "artifact_format")}
    save_artifact(tmp_path / "forged.npz", arrays, meta)  # a valid checksum
    with pytest.raises(ArtifactError, match=r"forged.npz: .*missing entry 'C'"):
        DiscreteLTI.load(tmp_path / "forged.npz")
