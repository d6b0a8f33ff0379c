"""The bank-regulating elevator + aileron law of ``studies/sfw_bff_aileron.py`` (swept flying
wing, 6-chord wake, 45 m/s, untrimmed, no gravity): on the coarse 2 x 4 lattice the neutral
cluster's minimal part (:func:`drop_hidden_neutral`) keeps the transfer function and exactly
the bank integrator; on the study's 4 x 8 lattice the combined law with the bank angle measured
and weighted (:func:`combined_design`) moves that pole off the unit circle without any root
leaving it.  (At 2 x 4 the combined law of this study, designed for 4 x 8, leaves a 35.4 Hz
root of that lattice unstable at ROM order 40, +0.37 1/s, and its DARE fails at order 60: not
a test of the law.)  The full-order models are built here, not cached (seconds; nothing is
written into the source tree); about 2-3 minutes on the loaded 2-core machine."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg as sla

from aeroctrl.workflows import free_flight as ff
from aeroctrl.workflows import free_flight_rate as fr

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "studies"))
try:
    import sfw_bff_aileron as ba
    import sfw_bff_control as bc
finally:
    sys.path.pop(0)

@pytest.fixture(scope="module")
def neutral():
    full = ff.full_model(bc.case_at(45.0, (2, 4)), cache=False)
    dm = ff.channel_model(full, ba.INPUTS, ba.BANK_OUTPUTS)
    return dm, ba.drop_hidden_neutral(dm)


def _near_one(z: np.ndarray, tol: float = 1e-6) -> int:
    return int(np.sum(np.abs(z - 1.0) < tol))


def test_neutral_cluster_keeps_the_bank_integrator_and_the_transfer_function(neutral):
    """Without gravity the model has six poles at z = 1 (heading, heave / flight path, bank
    and three in-plane velocity and yaw-rate directions; measured within 1e-12 of 1, counted
    within 1e-6).  Of them the inputs reach and the bank output sees one direction only (the
    aileron's roll integrated into bank): the kept model has exactly one pole within 1e-6 of
    z = 1.  The kept model's impulse response from each input (300 samples, 2 s) equals the
    full model's to ``eps kappa`` of each output's peak over both inputs, with ``kappa`` the
    largest eigenvalue condition number ``1 / |w^H v|`` (unit left and right eigenvectors)
    among the six poles at z = 1: the cluster is nearly defective (chains of integrators),
    and its minimal part is chosen by rank decisions among directions that a round-off
    perturbation ``eps ||A||`` of the model moves by up to ``eps kappa``.  Measured natively:
    ``kappa`` = 6.4e12, bound 1.4e-3, error 3.3e-7 (the elevator's bank response, which at
    2 x 4 is 3 % of the aileron's; 1.5e-8 in its roll rate -- ``drop_hidden`` alone on the
    three outputs without the bank gives the same 1.5e-8 -- and below 1e-10 elsewhere); 4.0e-7
    and 1.12e-6 with the generic-CPU Numba kernels and Sandybridge / Prescott OpenBLAS.  A
    wrongly dropped bank state would leave the bank response at zero (an error of 1, which
    the bound stays below: checked); a kept unobservable or unreachable direction would
    change nothing here but fail the count."""
    dm, hid = neutral
    z, left, right = sla.eig(np.asarray(dm.A), left=True, right=True)
    near = np.abs(z - 1.0) < 1e-6
    assert int(near.sum()) == 6
    w = left[:, near] / np.linalg.norm(left[:, near], axis=0)
    v = right[:, near] / np.linalg.norm(right[:, near], axis=0)
    kappa = float((1.0 / np.abs(np.einsum("ij,ij->j", w.conj(), v))).max())
    bound = np.finfo(float).eps * kappa
    assert bound < 0.1  # still an order below the error of a wrongly dropped bank state
    assert _near_one(sla.eigvals(np.asarray(hid.model.A))) == 1
    pairs = []
    for ch in range(dm.n_inputs):
        u = np.zeros((300, dm.n_inputs))
        u[0, ch] = 1.0
        pairs.append((dm.simulate(u)[0], hid.model.simulate(u)[0]))
    peak = np.max([np.abs(f).max(axis=0) for f, _ in pairs], axis=0)
    for ch, (y_full, y_kept) in enumerate(pairs):
        err = np.abs(y_full - y_kept).max(axis=0) / peak
        assert np.all(err < bound), (ch, err, bound)
    # the aileron's bank response is the integrator's: it does not return to zero
    u = np.zeros((300, dm.n_inputs))
    u[0, 1] = 1.0
    y, _ = hid.model.simulate(u)
    ib = ba.BANK_OUTPUTS.index("attitude_x")
    assert abs(y[-1, ib]) > 0.5 * np.abs(y[:, ib]).max()


def test_bank_law_moves_the_bank_pole_and_keeps_the_loop_stable():
    """The combined law with the bank angle (:func:`combined_design`, the study's ROM order
    100) at 4 x 8: on the
    full-order model (nothing removed) no root is outside the unit circle (``|z| <= 1 +
    1e-9``: the undamped beam modes near Nyquist stay on it to round-off) and of the six
    neutral poles five stay at z = 1 (not reached or not seen) and the bank one moves inside
    (|z - 1| > 1e-6); the earlier law without the bank angle leaves all six there."""
    full = ff.full_model(bc.case_at(45.0), cache=False)
    for bank, left in ((True, 5), (False, 6)):
        c = ba.combined_design(full, ba.ORDER, bank=bank)
        d = c.design
        z = sla.eigvals(fr.incremental_loop_matrix(c.dm, c.rom, d.Kx, d.Ku, d.L))
        assert np.abs(z).max() < 1.0 + 1e-9, (bank, np.abs(z).max())
        assert _near_one(z) == left, bank
