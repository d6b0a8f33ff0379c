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
