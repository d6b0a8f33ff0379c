"""The compiled input preparation of the single-precision Biot-Savart kernel
(aeroctrl.aero.kernels.single_inputs) against the numpy expressions it replaced.

The float32 inputs (targets and first segment ends relative to the targets' bounding-box
centre, segment vectors formed in float64, circulations) must be bit-identical to the numpy
code -- the same float64 subtractions rounded to nearest float32 -- so that the kernel's
results are unchanged; and the velocity of :func:`induced_velocity_single` must equal the
kernel called on the numpy-prepared inputs, bit for bit.
"""

from __future__ import annotations

import numpy as np

from aeroctrl.aero.kernels import (
    induced_velocity_single,
    induced_velocity_single_serial,
    induced_velocity_single_soa,
    single_inputs,
)


def _numpy_inputs(t, p1, p2, g):
    """The numpy code before the compiled preparation."""
    o = 0.5 * (t.min(axis=0) + t.max(axis=0))
    f4 = np.float32
    tc = tuple(np.ascontiguousarray(t[:, d] - o[d], dtype=f4) for d in range(3))
    sc = (tuple(np.ascontiguousarray(p1[:, d] - o[d], dtype=f4) for d in range(3))
          + tuple(np.ascontiguousarray(p2[:, d] - p1[:, d], dtype=f4) for d in range(3)))
    return (*tc, *sc, np.ascontiguousarray(g, dtype=f4))


def _case(seed, nt=300, ns=900):
    rng = np.random.default_rng(seed)
    t = rng.uniform(-1.0, 1.0, (nt, 3)) * [1.0, 6.0, 0.2] + [3.0, 0.0, 0.5]
    p1 = rng.uniform(0.0, 40.0, (ns, 3)) * [1.0, 0.3, 0.05] + [5.0, -6.0, 0.0]
    p2 = p1 + rng.normal(0.0, 0.2, (ns, 3))
    g = rng.normal(0.0, 3.0, ns)
    return t, p1, p2, g


def test_inputs_bit_identical_to_numpy():
    for seed in range(3):
        t, p1, p2, g = _case(seed)
        got = single_inputs(t, p1, p2, g)
        ref = _numpy_inputs(t, p1, p2, g)
        assert len(got) == len(ref) == 10
        for a, b in zip(got, ref, strict=True):
            assert a.dtype == np.float32 and np.array_equal(a, b)


def test_velocity_unchanged_bit_for_bit():
    """Both kernels (the parallel one above the threshold, the serial one below) on the
    numpy-prepared inputs give exactly induced_velocity_single's result."""
    c2 = np.float32(1e-6 ** 2)
    for nt, ns, kernel in ((300, 900, induced_velocity_single_soa),
                           (4, 5, induced_velocity_single_serial)):
        t, p1, p2, g = _case(7, nt, ns)
        ref = kernel(*_numpy_inputs(t, p1, p2, g), c2)
        assert np.array_equal(induced_velocity_single(t, p1, p2, g, 1e-6), ref)
