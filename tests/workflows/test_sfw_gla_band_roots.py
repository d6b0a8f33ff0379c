"""The open-loop root identification of ``studies/sfw_gla_control.py`` (:func:`band_roots`) on
the coarse 2 x 4 swept flying wing trimmed with gravity at 30 m/s (2-chord wake): the roots it
finds by shift-invert near the unit circle are the least damped 1-12 Hz roots of a dense
eigendecomposition, and its eigenvector shares are a partition.  The full-order model is built
here, not cached (seconds; nothing is written into the source tree)."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg as sla

from aeroctrl.workflows import free_flight_gla as fg

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "studies"))
try:
    import sfw_gla_control as gc
finally:
    sys.path.pop(0)


@pytest.fixture(scope="module")
def coarse():
    case = fg.gla_case(30.0, (2, 4), 2.0)
    return case, fg.full_model(case, cache=False)


def test_band_roots_are_the_least_damped_of_the_dense_spectrum(coarse):
    """The ``n = 3`` roots reported are the three least damped roots of the upper half plane
    between 1 and 12 Hz of ``scipy.linalg.eigvals`` of the design model, in that order, to
    1e-8 1/s (both are converged eigenvalues of a well-separated part of the spectrum, ``|z|``
    0.97-1.02: at 2 x 4 the least damped is an unstable 1.98 Hz root, +0.95 1/s; measured
    1.4e-11); the shares of ``|v|^2`` over the state blocks sum to 1 to
    1e-12 (the unit eigenvector; the ``history`` block overlaps the rigid-body ones and is
    left out, so a double count would exceed 1); the beam fit by 12 in-vacuo modes leaves a
    residual below 0.1 (measured 0.007-0.015: the 4-mode model's beam motion lies in the
    low modes)."""
    case, full = coarse
    out = gc.band_roots(full, case, n=3)
    dm = fg.design_model(full)
    dt = dm.time_step_seconds
    z = sla.eigvals(np.asarray(dm.A))
    z = z[np.abs(z) > 1e-12]
    s = np.log(z.astype(complex)) / dt
    f = s.imag / (2 * np.pi)
    band = s[(f > 1.0) & (f < 12.0)]
    ref = band[np.argsort(-band.real)][:3]
    got = np.array([r["real_1_per_s"] + 2j * np.pi * r["frequency_hz"] for r in out["roots"]])
    assert got.size == 3
    assert np.abs(got - ref).max() < 1e-8, (got, ref)
    for r in out["roots"]:
        assert abs(sum(r["block_share"].values()) - 1.0) < 1e-12
        assert r["beam_fit_residual"] < 0.1
        assert max(r["rigid"].values()) == 1.0
