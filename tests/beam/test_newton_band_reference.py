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

Why 1e-12 relative: the speed-up changed memory layouts (the band LU on the transposed
storage, the work space as views of one array), allocation and reference counting, and computes
C's and T's coefficients from one sine and cosine, but no floating-point operation or its order,
so on the machine that recorded the reference the states came out equal bit for bit.  The test
does not ask for that: another machine's C library may round sin and cos differently in the
last bit, and one step's round-off is ~1e-15 relative (tests/beam/test_band_newton.py's bound),
so 1e-12 relative leaves three orders of margin and still catches any change of the arithmetic
beyond round-off.  Only the converged states and the status are compared, not the Newton
iteration count (a residual at the tolerance's edge may take one iteration more elsewhere).
The coarse plant run recorded in the file ((b)) is the benchmark script's, not a test's: the
plant's outputs also depend on the UVLM and the FSI loop, whose round-off changes independently.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from aeroctrl.beam.band_newton import CONVERGED, newton_band

DATA = Path(__file__).parent / "data" / "gla_newton_band_reference.npz"
MODEL = ("conn", "node_dof", "ndof", "kl", "ku")
MODEL_ARRAYS = ("nk", "dnk", "wk", "stiff", "gamma0", "kappa0", "nm", "wm", "mass", "cg",
                "inertia", "lumped_node", "lumped_mass", "lumped_cg", "lumped_inertia")
STATE = ("pos0", "crv0", "vel0", "crvr0", "acc0", "crva0")
OUT = ("pos", "crv", "vel", "crvr", "acc", "crva")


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


def test_recorded_plant_calls_give_the_same_states():
    """The 6 recorded calls replayed in order (each second sub-iteration on the factors of the
    first, as the plant does): converged, and the six state arrays within 1e-12 relative of the
    reference (module docstring)."""
    ref = np.load(DATA)
    shared = None
    for k in range(int(ref["calls"])):
        res = newton_band(*_args(ref, k, shared))
        if res[12]:
            shared = (res[10], res[11])
        assert res[0] == int(ref[f"call{k}_status"]) == CONVERGED
        for name, got in zip(OUT, res[4:10], strict=True):
            want = ref[f"call{k}_out_{name}"]
            assert np.abs(got - want).max() <= 1e-12 * np.abs(want).max(), (k, name)
