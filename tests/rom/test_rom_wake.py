"""The linear UVLM's trailing-edge recurrence for the low-rank Smith factors against the
standard-form operator path (``iteration="wake"`` against ``"operator"``).

Model: the Goland stand-in modal aerodynamics at 6 x 12 x 60 (864 states, 8 inputs, 4
outputs; tests/rom/conftest.py). Tolerances and why:

* Markov parameters ``C A^k B`` on the steps both paths run, and the bases ``L_c c``,
  ``L_o c`` of the same coefficients: the same quantities by different sums of the same
  products, so round-off: 1e-12 relative to the largest entry;
* HSVs: the two paths stop after different step counts (the forward stop test of the
  recurrence measures the trailing-edge and wake entries only), so each truncates the
  Gramians at its own step; each is within its reported error estimate of the exact HSVs, so
  they differ by at most the sum of the two estimates, and by 1e-6 relative (the bar users
  would notice) -- measured 3e-15;
* ROM frequency responses: 1e-6 relative to the largest response (the bases agree to the HSV
  accuracy over the gaps between HSVs, as in test_rom_lowrank.py); measured 1e-15;
* residualised steady gain: exact by construction, 1e-10 relative;
* the Hankel SVD with FFT products against the formed matrix's (same test matrix): round-off,
  1e-12 relative to the largest singular value for the values, 1e-10 for the singular
  subspaces of well-separated values (their sensitivity is round-off over the gap).
"""

import numpy as np
import pytest

from aeroctrl.lti import DiscreteLTI
from aeroctrl.rom import MatrixSolves, ReductionError, lowrank_reduce
from aeroctrl.rom.core import hankel_leading_svd, leading_svd
from aeroctrl.rom.lowrank import StandardOperator, impulse_snapshots
from aeroctrl.rom.wake_snapshots import WakeRecurrence, WakeStructureError, wake_snapshots

from .conftest import dc_gain, rel

K = np.linspace(0.0, 2.0, 11)  # reduced frequency


@pytest.fixture(scope="module")
def paths(goland_small):
    lm, model = goland_small
    op = StandardOperator(model, lm)
    return op, impulse_snapshots(op, store=True), wake_snapshots(WakeRecurrence(op, lm))


def test_markov_parameters_are_those_of_the_operator(paths):
    _, old, new = paths
    n = min(old.markov.shape[0], new.markov.shape[0])
    assert n >= 400
    assert rel(new.markov[:n], old.markov[:n]) < 1e-12
    # the adjoint norms are exact, so the observability factors' norms agree over the steps
    # both ran; the forward one is measured on the trailing-edge and wake entries
    assert new.info["iteration"] == "wake" and not new.info["stored"]
    assert abs(new.steps - old.steps) <= 0.2 * old.steps


def test_bases_from_the_histories_are_the_snapshot_sums(paths):
    """``L_c c`` and ``L_o c`` for random coefficients against the explicit sums of the
    operator's snapshots (run to the recurrence's step count)."""
    op, _, new = paths
    steps, m, p = new.steps, op.b.shape[1], op.c.shape[0]
    rng = np.random.default_rng(1)
    cx, cy = rng.normal(size=(m * steps, 5)), rng.normal(size=(p * steps, 5))
    v, w = new.combine(cx, cy)
    x, y = op.b.copy(), op.c.T.copy()
    v_ref, w_ref = np.zeros_like(v), np.zeros_like(w)
    for k in range(steps):
        v_ref += x @ cx[k * m:(k + 1) * m]
        w_ref += y @ cy[k * p:(k + 1) * p]
        x, y = op.apply(x), op.apply_transpose(y)
    assert rel(v, v_ref) < 1e-12 and rel(w, w_ref) < 1e-12


@pytest.mark.parametrize("method", ["residualise", "truncate"])
def test_wake_and_operator_paths_give_the_same_rom(goland_small, method):
    lm, model = goland_small
    rom_o, proj_o, hsv_o = lowrank_reduce(model, 12, method, solves=lm, iteration="operator")
    rom_w, proj_w, hsv_w = lowrank_reduce(model, 12, method, solves=lm)  # "auto" -> wake
    assert proj_o.info["iteration"] == "operator" and proj_w.info["iteration"] == "wake"
    diff = np.abs(hsv_w[:20] - hsv_o[:20])
    assert diff.max() <= proj_o.info["hsv_error_estimate"] + proj_w.info["hsv_error_estimate"]
    assert (diff / hsv_o[:20]).max() < 1e-6
    assert rel(rom_w.frequency_response(K), rom_o.frequency_response(K)) < 1e-6
    if method == "residualise":
        assert rel(dc_gain(rom_w), dc_gain(model)) < 1e-10
    assert np.abs(proj_w.W.T @ proj_w.V - np.eye(12)).max() < 1e-10


def test_the_structure_is_checked(goland_small):
    lm, model = goland_small
    # a model the UVLM's blocks do not describe: F scaled
    other = DiscreteLTI(0.5 * model.A, model.B, model.C, model.D, model.dt, E=model.E,
                        inputs_at_next_step=True)
    with pytest.raises(WakeStructureError, match="F is not the UVLM"):
        WakeRecurrence(StandardOperator(other, lm), lm)
    with pytest.raises(ReductionError, match="iteration = 'wake'"):
        lowrank_reduce(other, 4, solves=lm, iteration="wake")
    # solves without the wake blocks: "auto" takes the operator path, "wake" refuses
    _, proj, _ = lowrank_reduce(model, 4, solves=MatrixSolves(model))
    assert proj.info["iteration"] == "operator"
    with pytest.raises(ReductionError, match="no UVLM wake blocks"):
        lowrank_reduce(model, 4, solves=MatrixSolves(model), iteration="wake")
    with pytest.raises(ValueError, match="iteration = 'fast': allowed values are 'auto', "
                                         "'wake', 'operator'"):
        lowrank_reduce(model, 4, solves=lm, iteration="fast")


def test_hankel_svd_by_fft_is_that_of_the_formed_matrix():
    """Markov parameters of a random stable 30-state model with 3 inputs and 2 outputs, 700
    blocks: the randomised branch (the matrix is 1400 x 2100)."""
    rng = np.random.default_rng(4)
    a = rng.normal(size=(30, 30))
    a *= 0.97 / np.abs(np.linalg.eigvals(a)).max()
    b, c = rng.normal(size=(30, 3)), rng.normal(size=(2, 30))
    markov, x = [], b
    for _ in range(1400):
        markov.append(c @ x)
        x = a @ x
    markov = np.array(markov)
    n_b = 700
    idx = np.arange(n_b)[:, None] + np.arange(n_b)[None, :]
    h = markov[idx].transpose(0, 2, 1, 3).reshape(2 * n_b, 3 * n_b)
    u_ref, s_ref, z_ref = leading_svd(h, 8)
    u, s, z = hankel_leading_svd(markov, 8)
    assert np.abs(s - s_ref).max() < 1e-12 * s_ref[0]
    gaps = np.abs(np.diff(s_ref[:5])) / s_ref[0]
    assert gaps.min() > 1e-3  # the leading 4 are well separated: compare their vectors
    for j in range(4):
        assert abs(abs(u[:, j] @ u_ref[:, j]) - 1.0) < 1e-10
        assert abs(abs(z[:, j] @ z_ref[:, j]) - 1.0) < 1e-10
