"""The far-wake interpolation's compiled passes
(:func:`aeroctrl.aero.step_kernels.interpolation_direct`, :func:`interpolation_check`) equal
the numpy expressions they replaced bit for bit, on random inputs of twelve decades with the
threshold at the offsets' median (so both outcomes occur), NaN propagated as numpy's ``max``
does.  Integer and boolean results are exact; the float ones are one subtraction, ``abs`` and
``max`` each -- no rounding that could differ -- so equality is the tolerance.
"""

from __future__ import annotations

import numpy as np

from aeroctrl.aero.step_kernels import interpolation_check, interpolation_direct


def _numpy_direct(targets, interp, check, threshold):
    e = targets - interp
    off = np.sqrt((e * e).sum(axis=1)) > threshold
    return off, np.union1d(check, np.nonzero(off)[0])


def _numpy_check(out, u, nn, check_all, off, direct):
    scale = float(np.abs(u).max(initial=0.0))
    check = check_all[~off[check_all]]
    err = float(np.abs(out[check] - u[nn + np.searchsorted(direct, check)]).max(initial=0.0))
    return err, scale


def _case(rng, t, nc):
    mag = 10.0 ** rng.uniform(-6, 6, size=(t, 1))
    targets = rng.normal(size=(t, 3)) * mag
    interp = targets + rng.normal(size=(t, 3)) * mag * 1e-3
    check = np.unique(rng.integers(0, t, size=nc)).astype(np.int64)
    e = targets - interp
    threshold = float(np.median(np.sqrt((e * e).sum(axis=1))))
    return targets, interp, check, threshold


def test_direct_targets_equal_numpy():
    rng = np.random.default_rng(11)
    for t, nc in ((1, 1), (5, 2), (158, 48), (508, 85), (1008, 100)):
        for _ in range(10):
            targets, interp, check, threshold = _case(rng, t, nc)
            off, direct = interpolation_direct(targets, interp, check, threshold)
            ref_off, ref_direct = _numpy_direct(targets, interp, check, threshold)
            assert off.dtype == np.bool_ and direct.dtype == np.int64
            assert np.array_equal(off, ref_off) and np.array_equal(direct, ref_direct)
    # an empty check set and a threshold nothing exceeds: no direct target
    off, direct = interpolation_direct(targets, targets, np.zeros(0, dtype=np.int64), 1.0)
    assert not off.any() and direct.size == 0


def test_check_equals_numpy():
    rng = np.random.default_rng(12)
    for t, nc, nn in ((5, 2, 3), (158, 48, 70), (508, 85, 108), (1008, 100, 135)):
        for _ in range(10):
            targets, interp, check, threshold = _case(rng, t, nc)
            off, direct = _numpy_direct(targets, interp, check, threshold)
            u = rng.normal(size=(nn + direct.size, 3)) * 10.0 ** rng.uniform(-6, 6)
            out = rng.normal(size=(t, 3)) * 10.0 ** rng.uniform(-6, 6)
            got = interpolation_check(out, u, nn, check, off, direct)
            assert got == _numpy_check(out, u, nn, check, off, direct)
            assert got[0] > 0.0 or not (~off[check]).any()
    for where in ("u", "out"):  # NaN in either propagates, as in numpy
        u2, out2 = u.copy(), out.copy()
        served = check[~off[check]][0]
        if where == "u":
            u2[nn + np.searchsorted(direct, served), 1] = np.nan
        else:
            out2[served, 2] = np.nan
        got = interpolation_check(out2, u2, nn, check, off, direct)
        ref = _numpy_check(out2, u2, nn, check, off, direct)
        assert np.isnan(got[0]) and np.isnan(ref[0])
        assert np.isnan(got[1]) == np.isnan(ref[1])
        assert got[1] == ref[1] or np.isnan(ref[1])
