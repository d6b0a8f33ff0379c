"""The windowed amplitude fit and its growth rate (aeroctrl.workflows.free_flight
``window_amplitudes`` / ``window_growth``): two damped sinusoids with known growth rates, and the
checks of bad arguments.

Why the bound of the two-frequency test (derived, not tuned).  The signal is
``x = A1 e^(s1 t) cos(w1 t) + A2 e^(s2 t) cos(w2 t + phi)`` sampled at dt = 2^-8 s, windows of
T = 0.25 s from 0.125 s (all exact in binary, so every window holds the same 64 samples, and
the columns' matrix ``A`` is the same for all), each frequency an integer number of cycles per
window (8 and 16 Hz: 2 and 4), so component j's phase at every window start is the same.
Write component j in window k as ``e^(s_j tc_k) (c_j + d_j)``: ``c_j`` the sinusoid of
constant amplitude ``A_j`` (its value at the window centre ``tc_k``), which the fit reproduces
exactly in its own columns, and ``d_j`` the same (k-independent) deviation
``A_j (e^(s_j (tau - T/2)) - 1) cos(...)``.  With ``P`` the first two rows of ``pinv(A)``
(component 1's cos/sin coefficients) the fitted vector is
``e^(s1 tc) [(A1, 0) rotated + P d1] + e^(s2 tc) P d2``, so
``log amp_k = s1 tc_k + const + log |1 + e^((s2 - s1) tc_k) u|`` with
``|u| <= rho = |P d2| / (A1 - |P d1|)`` (triangle inequality; ``P d_j`` computed).  The
least-squares slope of the log amplitudes (weights
``w_k = (tc_k - mean) / sum (tc - mean)^2``, which sum to zero and remove the constant)
is then within ``sum_k |w_k| (-log(1 - rho e^((s2 - s1) tc_k)))`` of ``s1``.
The same with the roles swapped for component 2 (frequencies given in the other order).
"""

from __future__ import annotations

import numpy as np
import pytest

from aeroctrl.workflows import free_flight as ff

DT = 2.0 ** -8
T_WIN = 0.25
START = 0.125
T_GROWTH = 0.5  # window_growth's default transient cut


def _bound(t, fa, sa, aa, pha, fb, sb, ab, phb, centres):
    """The derived bound on ``|growth - sa|`` (module docstring) for component a measured
    with component b fitted too."""
    tau = t[(t >= START) & (t < START + T_WIN)] - START
    cols = [f(2 * np.pi * fz * tau) for fz in (fa, fb) for f in (np.cos, np.sin)]
    a = np.column_stack(cols + [np.ones_like(tau), tau, tau ** 2])
    p = np.linalg.pinv(a)[:2]
    w_a, w_b = 2 * np.pi * fa, 2 * np.pi * fb
    d_a = aa * (np.exp(sa * (tau - T_WIN / 2)) - 1.0) * np.cos(w_a * (tau + START) + pha)
    d_b = ab * (np.exp(sb * (tau - T_WIN / 2)) - 1.0) * np.cos(w_b * (tau + START) + phb)
    rho = np.linalg.norm(p @ d_b) / (aa - np.linalg.norm(p @ d_a))
    tc = centres[centres > T_GROWTH]
    w = (tc - tc.mean()) / np.sum((tc - tc.mean()) ** 2)
    r = rho * np.exp((sb - sa) * tc)
    assert r.max() < 1.0
    return float(np.sum(np.abs(w) * -np.log1p(-r)))


F1, S1, A1 = 8.0, 0.4, 1.0
F2, S2, A2, PHI = 16.0, -0.4, 3.0, 0.7


def test_two_damped_sinusoids_recovered_within_the_derived_bound():
    """Both growth rates (+0.4 and -0.4 1/s, 8 Hz apart in 0.25 s windows, 4 s) recovered
    within the module docstring's bound (measured errors 0.0021 and 0.0105 1/s, bounds 0.0048
    and 0.028), the bound below 0.03 1/s, < 8 % of the rates (so the check is not vacuous)."""
    t = np.arange(int(4.0 / DT) + 1) * DT
    x = A1 * np.exp(S1 * t) * np.cos(2 * np.pi * F1 * t) + A2 * np.exp(S2 * t) * np.cos(
        2 * np.pi * F2 * t + PHI)
    w1 = ff.window_amplitudes(t, x, [F1, F2], T_WIN, START)
    w2 = ff.window_amplitudes(t, x, [F2, F1], T_WIN, START)
    assert w1.shape == (15, 2)
    assert np.array_equal(w1[:, 0], START + T_WIN * (np.arange(15) + 0.5))
    b1 = _bound(t, F1, S1, A1, 0.0, F2, S2, A2, PHI, w1[:, 0])
    b2 = _bound(t, F2, S2, A2, PHI, F1, S1, A1, 0.0, w2[:, 0])
    assert b1 < 0.03 and b2 < 0.03
    assert abs(ff.window_growth(w1) - S1) <= b1
    assert abs(ff.window_growth(w2) - S2) <= b2


def test_empty_and_short_records():
    """No full window: a (0, 2) result, and window_growth gives None on it."""
    t = np.arange(50) * DT
    w = ff.window_amplitudes(t, np.cos(t), [8.0], T_WIN, START)
    assert w.shape == (0, 2)
    assert ff.window_growth(w) is None


@pytest.mark.parametrize("kwargs, match", [
    ({"window": 0.0}, r"window = 0\.0: allowed values are finite numbers > 0"),
    ({"window": -0.1}, r"window = -0\.1: allowed values"),
    ({"window": float("inf")}, r"window = inf: allowed values"),
    ({"freqs_hz": []}, r"freqs_hz is empty"),
    ({"window": 6 * DT}, r"holds 6 samples: allowed are windows of at least 7"),
    ({"freqs_hz": [8.0, 8.0]}, r"7 columns .* have rank 5: allowed are distinct frequencies"),
])
def test_bad_arguments_are_one_line_errors(kwargs, match):
    t = np.arange(1024) * DT
    args = {"freqs_hz": [8.0, 14.0], "window": T_WIN, **kwargs}
    with pytest.raises(ValueError, match=match) as err:
        ff.window_amplitudes(t, np.cos(t), args["freqs_hz"], args["window"], START)
    assert "\n" not in str(err.value)


def test_zero_amplitude_and_bad_shape_in_window_growth():
    amp = np.column_stack([np.arange(1.0, 6.0), [1.0, 0.5, 0.0, 0.2, 0.1]])
    with pytest.raises(ValueError, match=r"amplitude 0\.0 in the window centred at t = 3 s"):
        ff.window_growth(amp)
    with pytest.raises(ValueError, match=r"amplitudes of shape \(5,\)"):
        ff.window_growth(amp[:, 1])
