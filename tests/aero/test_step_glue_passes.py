"""The compiled passes of the plant step's glue equal the numpy expressions they replaced, bit
for bit.

* The atmosphere of vertical gusts (:class:`~aeroctrl.aero.gusts.Atmosphere`, compiled by
  :func:`~aeroctrl.aero.step_kernels.gust_field`) against its numpy path
  (``Atmosphere._numpy``, the gusts' :meth:`~aeroctrl.aero.gusts.VerticalGust.vertical`
  summed), on random points, times, speeds and mixes of the three shapes spanning three
  decades of gust length -- points inside, outside and at the edges of each gust.
* The rigid-image check's early rejection (:func:`~aeroctrl.aero.rigid.centred_spread`)
  against the numpy code it replaced (centred points, extent, the spread of the distances from
  the centroid), on rigid images of a lattice-like grid (accepted) and deformed ones
  (rejected), including NaN and infinite inputs (equal numbers: the former decision).

Equality is the tolerance: the same floating-point operations on the same numbers.
"""

from __future__ import annotations

import numpy as np
import pytest

from aeroctrl.aero.gusts import Atmosphere, VerticalGust, one_minus_cos
from aeroctrl.aero.rigid import centred_spread, rigid_rotation
from aeroctrl.aero.step_kernels import GUST_SHAPES


@pytest.mark.parametrize("seed", range(6))
def test_gust_field_is_the_numpy_atmosphere(seed):
    rng = np.random.default_rng(seed)
    inside = 0
    for _ in range(30):
        length = 10.0 ** rng.uniform(-1.0, 2.0)
        gusts = tuple(VerticalGust(str(rng.choice(GUST_SHAPES)), rng.normal() * 20.0, length,
                                   rng.normal() * 5.0) for _ in range(rng.integers(1, 4)))
        atm = Atmosphere(10.0 ** rng.uniform(0.0, 2.5), gusts)
        pts = rng.normal(size=(int(rng.integers(1, 400)), 3)) * 10.0 ** rng.uniform(-1, 2)
        t = float(rng.uniform(0.0, 2.0))
        # points exactly at a gust's two edges (xi = 0 and xi = L)
        g = gusts[0]
        pts[0, 0] = g.front + atm.speed * t
        pts[-1, 0] = g.front + atm.speed * t - g.length
        v = atm(pts, t)
        ref = atm._numpy(pts, t)
        assert np.array_equal(v, ref)
        inside += int(np.count_nonzero(ref[:, 2]))
    assert inside > 1000  # the gusts act on many of the compared points


def test_gust_field_keeps_numpy_for_sampled_gusts_and_adds_fields():
    from aeroctrl.aero.gusts import gust_series

    pts = np.random.default_rng(1).normal(size=(50, 3))
    sampled = Atmosphere(30.0, (gust_series(np.linspace(0, 2, 20), 0.01, 30.0),))
    assert sampled._compiled is None
    g = one_minus_cos(5.0, 3.0, front=1.0)
    with_field = Atmosphere(30.0, (g,), (lambda p, t: np.ones_like(p) * t,))
    assert np.array_equal(with_field(pts, 0.05), with_field._numpy(pts, 0.05))
    assert np.array_equal(with_field(pts, 0.05)[:, 1], np.full(50, 0.05))


def numpy_centred(ref, cur):
    """The early rejection's numpy code that centred_spread replaced (non-finite inputs are
    among the cases: their invalid-value warnings are expected)."""
    with np.errstate(invalid="ignore"):
        a = ref - ref.mean(axis=0)
        b = cur - cur.mean(axis=0)
    extent = np.sqrt((a * a).sum(axis=1).max())
    spread = np.abs(np.sqrt((b * b).sum(axis=1)) - np.sqrt((a * a).sum(axis=1))).max()
    return a, b, extent, bool(np.isfinite(b).all()), spread


def _rotation(rng):
    q = rng.normal(size=4)
    w, x, y, z = q / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


@pytest.mark.parametrize("seed", range(4))
def test_centred_spread_is_the_numpy_rejection(seed):
    rng = np.random.default_rng(seed)
    # a 9 x 21 vertex grid like the Goland lattice (1.83 m chord, 6.1 m span), cambered
    x, y = np.meshgrid(np.linspace(0, 1.83, 9), np.linspace(0, 6.1, 21), indexing="ij")
    ref = np.stack([x, y, 0.02 * np.sin(x)], axis=-1).reshape(-1, 3) + rng.normal(size=3)
    accepted = rejected = 0
    for k in range(40):
        cur = ref @ _rotation(rng).T + rng.normal(size=3) * 10.0
        if k % 2:  # deformed: bending of 1e-9 to 1e-3 of the span
            cur = cur + 10.0 ** rng.uniform(-9, -3) * np.outer(ref[:, 1] ** 2, rng.normal(size=3))
        got = centred_spread(np.ascontiguousarray(ref), np.ascontiguousarray(cur))
        want = numpy_centred(ref, cur)
        for g, w in zip(got, want, strict=True):
            assert np.array_equal(g, w)
        # equal numbers give the former decision; both outcomes are among the compared
        r = rigid_rotation(ref, cur)
        accepted += r is not None
        rejected += r is None
    assert accepted >= 15 and rejected >= 15


def test_centred_spread_non_finite_inputs_are_rejected_as_before():
    ref = np.random.default_rng(3).normal(size=(12, 3))
    for bad in (np.nan, np.inf):
        for which in ("ref", "cur"):
            r, c = ref.copy(), ref.copy()
            (r if which == "ref" else c)[4, 1] = bad
            a, b, extent, finite, _ = centred_spread(r, c)
            a0, b0, extent0, finite0, _ = numpy_centred(r, c)
            assert np.array_equal(a, a0, equal_nan=True) and finite == finite0
            assert np.array_equal(extent, extent0, equal_nan=True)
            assert rigid_rotation(r, c) is None
