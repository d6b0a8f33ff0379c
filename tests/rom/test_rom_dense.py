"""Dense balanced truncation and residualisation of discrete-time models (thesis 6.1).

References and tolerances:

* HSVs against Slycot ``ab09md`` (dico='D') and against the singular values of the block
  Hankel matrix of Markov parameters (no Lyapunov solver at all): 1e-10 relative to sigma_1
  (round-off; ``sqrt(eig(P Q))`` is no reference -- it loses the small HSVs to ~1e-7);
* ROM transfer functions against Slycot ``ab09nd``/``ab09md`` and against the thesis
  formulas (eqs 6.2-6.3) on the full balanced realisation: 1e-8 relative (round-off of two
  different O(n^3) computations on conditioned-by-1/sqrt(sigma) bases);
* the truncation bound ``||G - G_r||_inf <= 2 sum(discarded HSVs)``: a theorem, checked with
  the exact H-infinity norm of Slycot ``ab13dd`` and no slack;
* the residualised steady-state gain: exact by construction, 1e-10 relative (round-off);
* order n: the original transfer function to 1e-9 relative.
"""

import warnings

import numpy as np
import pytest
import scipy.linalg as sla

from aeroctrl.lti import DiscreteLTI
from aeroctrl.rom import (
    ReductionError,
    RomWarning,
    balanced_realisation,
    dense_reduce,
    hankel_singular_values,
    lowrank_reduce,
    order_for_tolerance,
    reduce,
    reduce_orders,
    slycot_reduce,
    summary,
)

from .conftest import dc_gain, hinf_error, markov_hankel_hsv, random_stable, rel, standard

MODELS = [dict(seed=0), dict(seed=1, n=20, m=3, p=2, rho=0.95),
          dict(seed=2, next_step=False, descriptor=False),
          dict(seed=3, n=15, m=1, p=1, next_step=False)]


def freqs(model, count=40):
    return np.linspace(0.0, model.nyquist_frequency, count)


@pytest.mark.parametrize("spec", MODELS)
def test_hsvs_equal_the_dense_references(spec):
    model = random_stable(**spec)
    hsv = hankel_singular_values(model, algorithm="dense")
    _, hsv_slycot = slycot_reduce(model, 2, "truncate")
    assert hsv.shape == (model.n_states,)
    assert np.all(np.diff(hsv) <= 0)
    assert np.abs(hsv - hsv_slycot).max() < 1e-10 * hsv[0]
    ref = markov_hankel_hsv(model)
    assert np.abs(hsv - ref[:hsv.size]).max() < 1e-10 * hsv[0]


def test_balanced_realisation_has_equal_diagonal_gramians():
    model = random_stable(seed=4)
    bal, t, t_inv, hsv = balanced_realisation(model)
    assert t.shape == (12, 12) and np.abs(t_inv @ t - np.eye(12)).max() < 1e-10
    p = sla.solve_discrete_lyapunov(bal.A, bal.B @ bal.B.T)
    q = sla.solve_discrete_lyapunov(bal.A.T, bal.C.T @ bal.C)
    assert np.abs(p - np.diag(hsv)).max() < 1e-9 * hsv[0]
    assert np.abs(q - np.diag(hsv)).max() < 1e-9 * hsv[0]
    w = freqs(model)
    assert rel(bal.frequency_response(w), model.frequency_response(w)) < 1e-9


@pytest.mark.parametrize("spec", MODELS)
@pytest.mark.parametrize("order", [1, 3, 6])
def test_truncation_error_below_twice_the_discarded_hsvs(spec, order):
    model = random_stable(**spec)
    rom, proj, hsv = dense_reduce(model, order, "truncate")
    assert rom.n_states == order and proj.method == "truncate"
    err = hinf_error(model, rom)
    assert err <= 2.0 * hsv[order:].sum()
    assert err >= hsv[order] * (1 - 1e-8)  # the lower bound sigma_(r+1) holds for any ROM
    ref, _ = slycot_reduce(model, order, "truncate")
    w = freqs(model)
    assert rel(rom.frequency_response(w), ref.frequency_response(w)) < 1e-8


@pytest.mark.parametrize("spec", MODELS)
@pytest.mark.parametrize("order", [0, 1, 3, 6])
def test_residualisation_keeps_the_dc_gain_and_matches_eq_6_2(spec, order):
    model = random_stable(**spec)
    rom, proj, hsv = dense_reduce(model, order)
    assert rom.n_states == order and not rom.is_descriptor and not rom.inputs_at_next_step
    assert rel(dc_gain(rom), dc_gain(model)) < 1e-10
    # the thesis formulas on the partitioned full balanced realisation
    bal, *_ = balanced_realisation(model)
    a, b, c, d = bal.A, bal.B, bal.C, bal.D
    r = order
    m22 = np.linalg.inv(np.eye(a.shape[0] - r) - a[r:, r:])
    thesis = DiscreteLTI(a[:r, :r] + a[:r, r:] @ m22 @ a[r:, :r],
                         b[:r] + a[:r, r:] @ m22 @ b[r:], c[:, :r] + c[:, r:] @ m22 @ a[r:, :r],
                         d + c[:, r:] @ m22 @ b[r:], model.dt)
    w = freqs(model)
    h = rom.frequency_response(w)
    assert rel(h, thesis.frequency_response(w)) < 1e-8
    ref, _ = slycot_reduce(model, order)
    assert rel(h, ref.frequency_response(w)) < 1e-8
    if order:  # the SPA error obeys the same bound as truncation (Liu & Anderson 1989)
        assert hinf_error(model, rom) <= 2.0 * hsv[order:].sum()


@pytest.mark.parametrize("method", ["residualise", "truncate"])
def test_full_order_returns_the_original_transfer_function(method):
    model = random_stable(seed=5)
    rom, proj, _ = dense_reduce(model, model.n_states, method)
    w = freqs(model)
    assert rel(rom.frequency_response(w), model.frequency_response(w)) < 1e-9
    assert np.abs(proj.W.T @ proj.V - np.eye(12)).max() < 1e-9


def test_projection_maps_states_both_ways():
    model = random_stable(seed=6, n=10, m=2, p=2)  # descriptor, inputs at the next step
    n = model.n_states
    rng = np.random.default_rng(7)
    u = np.cumsum(rng.normal(size=(60, 2)), axis=0) * 0.1
    y, x = model.simulate(u)
    # full order: x = xi + E^-1 B u exactly, and the ROM reproduces the states
    rom, proj, _ = dense_reduce(model, n, "truncate")
    x_r = proj.reduce_state(x.T, u.T)
    assert rel(proj.full_state(x_r, u.T), x.T) < 1e-9
    y_r, xr_sim = rom.simulate(u, x0=proj.reduce_state(x[0], u[0]))
    assert rel(y_r, y) < 1e-9 and rel(xr_sim.T, x_r) < 1e-9
    # residualised, order 4: the lifted steady state of a constant input is the full one
    rom, proj, _ = dense_reduce(model, 4)
    u0 = np.array([0.3, -1.2])
    a, b, _, _ = standard(model)
    xi_ss = np.linalg.solve(np.eye(n) - a, b @ u0)
    x_ss = xi_ss + np.linalg.solve(model.E, model.B @ u0)
    xr_ss = np.linalg.solve(np.eye(4) - rom.A, rom.B @ u0)
    assert rel(proj.full_state(xr_ss, u0), x_ss) < 1e-10
    assert rel(proj.reduce_state(x_ss, u0), xr_ss) < 1e-10


def test_unstable_poles_are_kept_exactly_and_said_so():
    z_u = (1.05 + 0.2j, 1.1)
    model = random_stable(seed=8, n=14, unstable=z_u, next_step=False)
    with pytest.warns(RomWarning, match="3 unstable pole"):
        rom, proj, hsv = dense_reduce(model, 7)
    assert proj.n_unstable == 3 and rom.n_states == 7 and hsv.size == 11
    poles = rom.eigenvalues()
    for z in (z_u[0], np.conj(z_u[0]), z_u[1]):
        assert np.abs(poles - z).min() < 1e-10
    assert rel(dc_gain(rom), dc_gain(model)) < 1e-10
    # the stable part is what Slycot's ab09nd reduces (alpha-stable part, unstable kept)
    ref, hsv_ref = slycot_reduce(model, 7)
    assert np.abs(hsv - hsv_ref).max() < 1e-10 * hsv[0]
    w = np.linspace(0.0, model.nyquist_frequency, 30)
    assert rel(rom.frequency_response(w), ref.frequency_response(w)) < 1e-8
    with pytest.raises(ReductionError, match="below the 3 unstable poles"):
        dense_reduce(model, 2)
    with pytest.raises(ReductionError, match="unstable"):
        lowrank_reduce(model, 7, unstable="error")
    # the automatic choice: when the low-rank method gives up (here: snapshots that must be
    # stored in a budget too small for the response to decay) a small model falls back to the
    # dense method, saying so
    with pytest.warns(RomWarning, match="falling back to the dense method"):
        rom_auto, proj_auto, _ = _auto_with_lowrank_first(model, 7, memory_gb=1e-5, store=True)
    assert rom_auto.n_states == 7 and proj_auto.algorithm == "dense"


def _auto_with_lowrank_first(model, order, **kw):
    """``reduce(..., algorithm='auto')`` goes dense below ``DENSE_LIMIT`` states; lower the
    limit so that the low-rank attempt (and its fallback) is exercised on a small model."""
    import aeroctrl.rom.api as api

    old = api.DENSE_LIMIT
    api.DENSE_LIMIT = 0
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RomWarning)  # only the fallback's warning matters
            warnings.filterwarnings("always", message=".*falling back", category=RomWarning)
            return reduce(model, order, **kw)
    finally:
        api.DENSE_LIMIT = old


def test_orders_above_the_minimal_order_are_capped_with_a_warning():
    model = random_stable(seed=9, n=8)
    # append 4 uncontrollable and unobservable states: numerically minimal order 8
    a = sla.block_diag(model.standard().A, 0.5 * np.eye(4))
    s = model.standard()
    big = DiscreteLTI(a, np.vstack([s.B, np.zeros((4, 2))]), np.hstack([s.C, np.zeros((3, 4))]),
                      s.D, model.dt)
    with pytest.warns(RomWarning, match="numerically minimal order 8"):
        rom, proj, _ = dense_reduce(big, 12)
    assert rom.n_states == 8 and proj.info["minimal_order"] == 8
    w = freqs(model)
    assert rel(rom.frequency_response(w), model.frequency_response(w)) < 1e-9


def test_aerofoil_model(aerofoil):
    """The linear-UVLM aerofoil (96 states, 5 inputs, CL/CM): HSVs against Slycot, the
    truncation bound, exact steady gain, full order."""
    model = aerofoil
    n = model.n_states
    rom, proj, hsv = dense_reduce(model, 6, "truncate")
    _, hsv_ref = slycot_reduce(model, 6, "truncate")
    assert np.abs(hsv - hsv_ref).max() < 1e-10 * hsv[0]
    assert hinf_error(model, rom) <= 2.0 * hsv[6:].sum()
    res, _, _ = dense_reduce(model, 6)
    assert rel(dc_gain(res), dc_gain(model)) < 1e-10
    assert rel(dc_gain(res), model.frequency_response(0.0)[:, :, 0].real) < 1e-10
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RomWarning)  # the UVLM aerofoil is not minimal
        full, proj, _ = dense_reduce(model, n)
    w = np.linspace(0.0, 2.0, 21)  # reduced frequencies
    assert rel(full.frequency_response(w), model.frequency_response(w)) < 1e-9
    r = order_for_tolerance(hsv, 1e-2)
    assert 2 * hsv[r:].sum() <= 1e-2 * hsv[0] < 2 * hsv[r - 1:].sum()


def test_bad_arguments():
    model = random_stable(seed=10, n=5)
    with pytest.raises(ValueError, match="method"):
        reduce(model, 2, "balance")
    with pytest.raises(ValueError, match="order"):
        reduce(model, 6)
    with pytest.raises(ValueError, match="algorithm"):
        reduce(model, 2, algorithm="magic")


@pytest.mark.parametrize("algorithm", ["dense", "lowrank"])
def test_several_orders_at_once_equal_one_at_a_time(algorithm):
    model = random_stable(seed=11)
    many = reduce_orders(model, [5, 0, 2], algorithm=algorithm)
    w = freqs(model, 10)
    for order, res in zip([5, 0, 2], many, strict=True):
        one = reduce(model, order, algorithm=algorithm)
        assert res.rom.n_states == order
        assert rel(res.rom.frequency_response(w), one.rom.frequency_response(w)) < 1e-12
    out = summary(many[0])
    assert out["order"] == 5 and out["algorithm"] == algorithm
    assert len(out["hankel_singular_values"]) == many[0].hsv.size
