"""The GLA design pipeline's reuse of its Schur forms (:mod:`aeroctrl.workflows.free_flight_gla`,
:func:`aeroctrl.workflows.free_flight.drop_hidden`): the hidden poles decoupled by LAPACK
``trsyl`` on the ordered Schur form's quasi-triangular blocks give the kept model of the former
``scipy.linalg.solve_sylvester`` path (which Schur-decomposed both blocks again), the full
model's poles read off the Schur forms (:func:`design_poles`) are its eigenvalues, and the ROM
designed on the kept model keeps the unit-circle poles exactly and follows the full model's
gust response.

A synthetic 90-state model with the design model's inputs and outputs (no aeroelastic build):
stable poles ``0.3 < |z| < 0.95``, a hidden unit-circle pair (``|z| = 1``, unreachable), an
unobservable unstable pole (``z = 1.02``) and a reached and seen phugoid-like pair
(``|z| = 1 - 2e-5``), in a random orthogonal basis.  Tolerances are round-off bounds of a
well-conditioned problem (separated simple poles, orthogonal basis): 1e-10 relative.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
import scipy.linalg as sla

from aeroctrl.lti import DiscreteLTI
from aeroctrl.rom.core import RomWarning
from aeroctrl.workflows import free_flight as ff
from aeroctrl.workflows import free_flight_gla as fg

N_STABLE = 84
DT = 0.01  # s


def _block(r: float, theta: float) -> np.ndarray:
    return r * np.array([[np.cos(theta), -np.sin(theta)], [np.sin(theta), np.cos(theta)]])


@pytest.fixture(scope="module")
def model() -> DiscreteLTI:
    rng = np.random.default_rng(7)
    blocks = [_block(r, th) for r, th in zip(rng.uniform(0.3, 0.95, N_STABLE // 2),
                                              rng.uniform(0.05, 3.0, N_STABLE // 2),
                                              strict=True)]
    hidden_pair = _block(1.0, 0.4)       # unreachable: B rows zero
    unobservable = np.array([[1.02]])    # unseen: C column zero
    phugoid = _block(1.0 - 2e-5, 0.004)  # reached and seen: kept exactly by the ROM
    a_modal = sla.block_diag(*blocks, hidden_pair, unobservable, phugoid)
    n = a_modal.shape[0]
    b_modal = rng.standard_normal((n, 3))
    b_modal[N_STABLE:N_STABLE + 2] = 0.0
    c_modal = rng.standard_normal((4, n))
    c_modal[:, N_STABLE + 2] = 0.0
    # a coupling of the hidden pair to the rest that the Sylvester step must remove
    a_modal[:N_STABLE, N_STABLE:N_STABLE + 2] = 0.1 * rng.standard_normal((N_STABLE, 2))
    q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    return DiscreteLTI(A=q @ a_modal @ q.T, B=q @ b_modal, C=c_modal @ q.T,
                       D=np.zeros((4, 3)), dt=DT, input_names=fg.CONTROLS + (fg.GUST,),
                       output_names=fg.OUTPUTS)


def _old_kept_c(model: DiscreteLTI, hid: ff.Hidden) -> np.ndarray:
    """The kept model's output matrix by the former path: the same ordered Schur form, the
    Sylvester equation by ``scipy.linalg.solve_sylvester``."""
    a = np.asarray(model.A)
    k = hid.removed.size
    keep_z = np.array([z for z in sla.eigvals(a) if abs(z) >= 1 - fg.HIDDEN_MARGIN
                       and np.min(np.abs(hid.removed - z)) > 1e-6])

    def first(re: float, im: float = 0.0) -> bool:
        lam = complex(re, im)
        near = keep_z.size and np.min(np.abs(keep_z - lam)) < 1e-6 * max(1.0, abs(lam))
        return bool(abs(lam) >= 1.0 - fg.HIDDEN_MARGIN and not near)

    t, q, kk = sla.schur(a, output="real", sort=first)
    assert kk == k
    x = sla.solve_sylvester(t[:k, :k], -t[k:, k:], -t[:k, k:])
    return np.asarray(model.C) @ (q[:, :k] @ x + q[:, k:])


def test_trsyl_decoupling_is_the_solve_sylvester_one(model):
    """The hidden pair and the unobservable pole are removed (3 poles); the kept model's ``C``
    equals the former ``solve_sylvester`` path's to 1e-10 of its norm (both solve the same
    well-conditioned Sylvester equation; measured 3.3e-15), and the kept model has the full
    model's impulse response to 1e-10 of each output's peak (the removed poles are exactly
    hidden; measured 3.6e-13)."""
    hid = fg.design_reduction_input(model)
    assert hid.removed.size == 3
    assert np.sort(np.abs(hid.removed)) == pytest.approx([1.0, 1.0, 1.02], abs=1e-12)
    c_old = _old_kept_c(model, hid)
    c_new = np.asarray(hid.model.C)
    assert np.abs(c_new - c_old).max() <= 1e-10 * np.abs(c_old).max()
    u = np.zeros((200, 3))
    u[0] = 1.0
    y_full, _ = model.simulate(u)
    y_kept, _ = hid.model.simulate(u)
    err = np.abs(y_full - y_kept).max(axis=0) / np.abs(y_full).max(axis=0)
    assert np.all(err < 1e-10), err


def test_design_poles_are_the_eigenvalues(model):
    """:func:`design_poles` (removed poles + the kept Schur form's diagonal blocks) matches
    ``eigvals(A)`` one to one to 1e-10 (simple, separated poles); with nothing removed it
    falls back to ``eigvals`` of the model itself."""
    hid = fg.design_reduction_input(model)
    z = fg.design_poles(hid)
    ref = sla.eigvals(np.asarray(model.A))
    assert z.size == ref.size
    for x in ref:
        assert np.min(np.abs(z - x)) < 1e-10
    for x in z:
        assert np.min(np.abs(ref - x)) < 1e-10
    nothing = ff.Hidden(model, np.eye(model.n_states), np.zeros(0, complex), np.zeros(0))
    z0 = fg.design_poles(nothing)
    assert all(np.min(np.abs(z0 - x)) < 1e-10 for x in ref)


def test_rigid_poles_from_known_poles(model):
    """``rigid_poles(poles=...)`` selects the same poles as from the matrix (the phugoid pair
    and the unstable real pole below 1 Hz; the hidden pair, 6.4 Hz, is above), to 1e-12 in z,
    and without either input it raises."""
    hid = fg.design_reduction_input(model)
    from_matrix = fg.rigid_poles(np.asarray(model.A), DT)
    from_poles = fg.rigid_poles(None, DT, poles=fg.design_poles(hid))
    assert from_matrix.size == from_poles.size == 3
    assert np.abs(np.sort_complex(from_matrix) - np.sort_complex(from_poles)).max() < 1e-12
    with pytest.raises(ValueError, match="rigid_poles"):
        fg.rigid_poles(None, DT)


ORDER = 20


def test_rom_keeps_the_phugoid_exactly_and_follows_the_gust_response(model):
    """The order-20 ROM on the kept model keeps the phugoid pair (``|z| >= 1 - 1e-4``) equal
    to the full model's poles to 1e-12 in z (an ordered-Schur split: round-off only), and its
    response to a unit scaled gust impulse (``w/V = GUST_SCALE`` at one sample) differs from
    the full model's, in scaled outputs (``y / SCALES``), by at most the balanced
    residualisation's bound ``2 sum`` of the discarded HSVs (the error's H-infinity norm
    bounds every sample of the response to a unit-energy input; measured 6.7 against a
    bound of 234 and a peak of 87: a sanity bound; the equality is test_rom_is_the_former_paths)."""
    hid = fg.design_reduction_input(model)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RomWarning)
        design = fg.GlaDesign.of(hid.model, ORDER, np.radians(5.0))
    assert design.rom_kept == 2
    full = fg.rigid_poles(None, DT, poles=fg.design_poles(hid))
    rom = fg.rigid_poles(np.asarray(design.rom.A), DT)
    assert rom.size == 2
    assert max(np.min(np.abs(full - x)) for x in rom) < 1e-12
    u = np.zeros((600, 3))
    u[0, 2] = fg.GUST_SCALE
    y_full, _ = model.simulate(u)
    y_rom, _ = design.rom.simulate(u)
    scales = np.array([fg.SCALES[o] for o in fg.OUTPUTS])
    err = (np.abs(y_full - y_rom) / scales).max()
    bound = 2 * design.hsv[ORDER - 2:].sum()
    assert 0 < err <= bound, (err, bound)


def test_rom_is_the_former_paths(model):
    """The order-20 ROM designed on the kept model equals the one designed on the former
    ``solve_sylvester`` path's kept model (same ``A``, ``B``; its ``C``): gust and flap impulse
    responses to 1e-9 of each output's peak (the two kept models differ by round-off, 3e-15
    relative in ``C``; the balancing's Gramian factors and SVD amplify it by their condition,
    not beyond 1e-9 at this size; measured 1.2e-14) and the same HSVs to 1e-9 relative
    (measured 8.8e-16)."""
    from dataclasses import replace

    hid = fg.design_reduction_input(model)
    old = replace(hid.model, C=_old_kept_c(model, hid))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RomWarning)
        new_d = fg.GlaDesign.of(hid.model, ORDER, np.radians(5.0))
        old_d = fg.GlaDesign.of(old, ORDER, np.radians(5.0))
    assert np.abs(new_d.hsv[:ORDER] - old_d.hsv[:ORDER]).max() <= 1e-9 * old_d.hsv[0]
    u = np.zeros((300, 3))
    u[0] = [np.radians(5.0), np.radians(5.0), fg.GUST_SCALE]
    y_new, _ = new_d.rom.simulate(u)
    y_old, _ = old_d.rom.simulate(u)
    err = np.abs(y_new - y_old).max(axis=0) / np.abs(y_old).max(axis=0)
    assert np.all(err < 1e-9), err
