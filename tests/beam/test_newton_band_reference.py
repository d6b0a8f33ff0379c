"""The compiled beam Newton step (aeroctrl.beam.band_newton.newton_band) against the code before
its speed-up, on the Goland GLA plant's own calls and on a coarse GLA plant run.

Reference: tests/beam/data/gla_newton_band_reference.npz, written by
``studies/benchmarks/newton_band_vs_main.py --reference`` from the code before the change (main
at 42c716a): (a) the ``newton_band`` calls of 3 steps of the full-size plant after 30 steps --
each step's two FSI sub-iterations, the first building and factorising the Newton matrix, the
second starting from its factors -- with their model constants, states, loads and results;
(b) the coarse GLA plant (the case with a 5-chord wake: its lattice, time step and 10-element
band beam) over 60 steps: its outputs, the FSI iterations of every step and the Newton residual
evaluations of every beam solve.

Why exact for (a): the speed-up changed memory layouts (the band LU on the transposed storage,
the work space as views of one array), allocation and reference counting, and computes C's and
T's coefficients from one sine and cosine, but no floating-point operation or its order (each
result is the same IEEE operation on the same operands).  So on the reference's platform
(machine and C library, recorded in it: its sin and cos) the states, residual histories and
statuses are equal bit for bit.  On another platform the C library may round sin/cos
differently in the last bit, and the states are compared to 1e-12 relative instead (one step's
round-off is ~1e-15 relative: tests/beam/test_band_newton.py's bound).

Why 1e-10 of peak for (b), with equal iteration counts: the plant's outputs also depend on the
UVLM, the interface and the FSI loop, which may change by round-off independently of the beam;
a round-off perturbation of one step propagates through the damped Newmark recursion and the FSI
loop (tolerance 1e-6) without growth beyond ~1e5 eps over a few hundred steps (the beam-step
benchmark's compiled and Python loops, which differ by the LU's round-off, agree to 1.7e-10 of
peak over 551 steps).  Measured for this change: 0 (bit-identical outputs).
"""

from __future__ import annotations

import platform
from pathlib import Path

import numpy as np

from aeroctrl.beam.band_newton import CONVERGED, newton_band

DATA = Path(__file__).parent / "data" / "gla_newton_band_reference.npz"
MODEL = ("conn", "node_dof", "ndof", "kl", "ku")
MODEL_ARRAYS = ("nk", "dnk", "wk", "stiff", "gamma0", "kappa0", "nm", "wm", "mass", "cg",
                "inertia", "lumped_node", "lumped_mass", "lumped_cg", "lumped_inertia")
STATE = ("pos0", "crv0", "vel0", "crvr0", "acc0", "crva0")
OUT = ("pos", "crv", "vel", "crvr", "acc", "crva")


def _same_platform(ref) -> bool:
    return str(ref["platform"]) == f"{platform.machine()} {' '.join(platform.libc_ver())}"


def _args(ref, k, shared):
    """``newton_band``'s arguments of recorded call ``k`` (the shared factors: ``shared``)."""
    sc = ref[f"call{k}_scalars"]
    model = [ref[f"model_{n}"] for n in MODEL]
    model[2:] = [int(x) for x in model[2:]]
    use_shared = bool(ref[f"call{k}_use_shared"])
    lu, piv = shared if use_shared else (np.zeros((1, 1)), np.zeros(1, dtype=np.int32))
    return (*model, *(ref[f"call{k}_{n}"] for n in STATE), ref[f"call{k}_g"],
            *(ref[f"model_{n}"] for n in MODEL_ARRAYS), ref[f"call{k}_dead"],
            ref[f"call{k}_follower"], int(sc[0]), *(float(x) for x in sc[1:7]), np.zeros(1),
            False, float(sc[7]), float(sc[8]), float(sc[9]), int(sc[10]), lu, piv, use_shared)


def test_recorded_plant_calls_give_the_same_bits():
    """The 6 recorded calls replayed in order (each second sub-iteration on the factors of the
    first, as the plant does): status, residual history and the six state arrays equal to the
    reference bit for bit on its platform, else within 1e-12 relative."""
    ref = np.load(DATA)
    exact = _same_platform(ref)
    shared = None
    for k in range(int(ref["calls"])):
        res = newton_band(*_args(ref, k, shared))
        if res[12]:
            shared = (res[10], res[11])
        assert res[0] == int(ref[f"call{k}_status"]) == CONVERGED
        hist = res[2][:res[1]]
        href = ref[f"call{k}_history"]
        assert hist.shape == href.shape  # the same Newton iterations
        for name, got in zip(("history", *OUT), (hist, *res[4:10]), strict=True):
            want = href if name == "history" else ref[f"call{k}_out_{name}"]
            if exact:
                assert np.array_equal(got, want), (k, name)
            else:
                assert np.abs(got - want).max() <= 1e-12 * np.abs(want).max(), (k, name)


def test_coarse_gla_plant_run_is_unchanged():
    """60 steps of the coarse GLA plant: every output within 1e-10 of its peak of the
    reference, the same FSI iterations per step and Newton residual evaluations per beam
    solve."""
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "studies" / "benchmarks"))
    import newton_band_vs_main as bench

    ref = np.load(DATA)
    ys, fsi, counts = bench.coarse_run(bench.REFERENCE_PLANT_STEPS)
    want = ref["coarse_outputs"]
    assert ys.shape == want.shape
    assert np.array_equal(fsi, ref["coarse_fsi"])
    assert np.array_equal(counts, ref["coarse_newton_residuals"])
    assert (np.abs(ys - want).max(axis=0) <= 1e-10 * np.abs(want).max(axis=0)).all()
