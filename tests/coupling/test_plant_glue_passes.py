"""The plant step with the compiled gust field and rigid-image rejection is the step with the
numpy code they replaced, bit for bit.

The coarse Goland GLA wing of tests/coupling/test_plant_glue.py (M = 6, N = 8, 5-chord wake)
in the 20 m design gust (17.07 m/s), strongly coupled on the fast path, 12 steps (the gust's
front reaches the leading edge at about step 4): once as it runs, once with the atmosphere on
its numpy path and the rigid check's early rejection by the former numpy expressions.  The
outputs, the local incidence, the circulation, the wake and the FSI iteration counts and
residuals agree exactly -- the same floating-point operations, so equality is the tolerance.
The FSI residual's one-pass weighted norm equals the numpy norm of the difference, bit for bit.
"""

from __future__ import annotations

import numpy as np

from aeroctrl import load_case
from aeroctrl.aero import rigid
from aeroctrl.aero.gusts import one_minus_cos
from aeroctrl.coupling import NonlinearPlant, PlantSettings
from aeroctrl.coupling.model import build_aeroelastic
from tests.aero.test_step_glue_passes import numpy_centred

CASE = "models/goland_gla.toml"
COARSE = {"aero.chordwise_panels": 6, "aero.spanwise_panels": 8, "aero.wake_chords": 5.0}
STEPS = 12


def _run(numpy_path: bool):
    case = load_case(CASE, COARSE)
    lattice = build_aeroelastic(case).lattice
    plant = NonlinearPlant.from_case(case, PlantSettings(newmark_damping=0.005),
                                     gust=one_minus_cos(17.07, 20.0, lattice=lattice))
    atm = plant.system.uvlm.atmosphere
    assert atm._compiled is not None  # the compiled field is what the plant runs by default
    if numpy_path:
        object.__setattr__(atm, "_compiled", None)
    rows = []
    for _ in range(STEPS):
        y = plant.step(np.zeros(plant.n_inputs))
        st = plant.state
        rows.append((np.asarray(y).copy(), st.output.incidence_deg, st.aero.gamma.copy(),
                     st.aero.wake.copy()))
    hist = [(r.iterations, r.residual) for r in plant.fsi_history]
    return rows, hist


def test_compiled_glue_equals_the_numpy_glue(monkeypatch):
    fast, fast_hist = _run(numpy_path=False)
    monkeypatch.setattr(rigid, "centred_spread", numpy_centred)
    ref, ref_hist = _run(numpy_path=True)
    assert fast_hist == ref_hist
    for a, b in zip(fast, ref, strict=True):
        for x, y in zip(a, b, strict=True):
            assert np.array_equal(x, y)
    peaks = [r[1] for r in fast]
    assert max(peaks) - min(peaks) > 0.1  # deg: the gust is in the compared steps


def test_residual_norm_is_the_numpy_norm_of_the_difference():
    """The FSI residual's one-pass weighted norm (:meth:`LoadVector.difference_norm`) equals
    :meth:`LoadVector.norm` of the numpy difference bit for bit, loads over twelve decades,
    with NaN propagated and an empty vector 0."""
    from aeroctrl.coupling.fsi import LoadVector

    rng = np.random.default_rng(4)
    for nn, length in ((1, 0.3), (11, 1.83), (40, 6.1)):
        space = LoadVector(nn, length)
        for _ in range(20):
            a, b = rng.normal(size=(2, 12 * nn)) * 10.0 ** rng.uniform(-6, 6, size=(2, 12 * nn))
            assert space.difference_norm(a, b) == space.norm(a - b) > 0.0
        a[5] = np.nan
        assert np.isnan(space.difference_norm(a, b)) and np.isnan(space.norm(a - b))
    assert LoadVector(0, 1.0).difference_norm(np.zeros(0), np.zeros(0)) == 0.0
