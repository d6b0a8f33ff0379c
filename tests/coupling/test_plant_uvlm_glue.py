"""The plant step with the UVLM step's compiled glue is the step with the numpy code it
replaced, bit for bit.

The coarse Goland GLA wing of tests/coupling/test_plant_glue.py (M = 6, N = 8, 5-chord wake)
in the 20 m design gust (17.07 m/s), strongly coupled on the fast path (far wake frozen and
interpolated) with the flap at 0.05 rad, 16 steps: once as it
runs, once with the replaced code -- frozen copies below (the far-wake interpolation's direct
targets and check in numpy).  The outputs, the local incidence, the circulation, the wake, the
interpolation's errors and counts and the FSI iteration counts and residuals agree exactly --
the same floating-point operations, so equality is the tolerance.
"""

from __future__ import annotations

import numpy as np

from aeroctrl import load_case
from aeroctrl.aero import far_wake_interp as fwi
from aeroctrl.aero.gusts import one_minus_cos
from aeroctrl.coupling import NonlinearPlant, PlantSettings
from aeroctrl.coupling.model import build_aeroelastic

CASE = "models/goland_gla.toml"
COARSE = {"aero.chordwise_panels": 6, "aero.spanwise_panels": 8, "aero.wake_chords": 5.0}
STEPS = 16  # the far wake (rows beyond the 8th) carries circulation from step 10
FLAP = 0.05  # rad: the flap's hinge and side edges put targets off the interpolant


def numpy_velocity(self, zeta, targets, evaluate, fallback=True):
    """:meth:`FarWakeInterpolation.velocity` as it was, its passes in numpy (frozen copy)."""
    nodes = self.nodes(zeta)
    e = np.ascontiguousarray(targets, dtype=np.float64) - self.interpolate(nodes)
    off = np.sqrt((e * e).sum(axis=1)) > self.tolerance * self.distance / 6.0
    direct = np.union1d(self.check, np.nonzero(off)[0])
    nn = self.n_nodes
    if nn + direct.size >= targets.shape[0]:
        self.counts.all_direct += 1
        self.last_error = 0.0
        self.last_direct = targets.shape[0]
        return evaluate(targets), None
    u = evaluate(np.concatenate([nodes, targets[direct]]))
    out = self.interpolate(u[:nn])
    scale = float(np.abs(u).max(initial=0.0))
    check = self.check[~off[self.check]]
    err = float(np.abs(out[check] - u[nn + np.searchsorted(direct, check)]
                       ).max(initial=0.0))
    err = err / scale if scale > 0 else 0.0
    self.counts.evaluations += 1
    self.last_error = err
    self.last_direct = direct.size
    if err > fwi.CHECK_MARGIN * self.tolerance:
        if not fallback:
            self.counts.escalations += 1
            return None, err
        self.counts.fallbacks += 1
        return evaluate(targets), err
    self.counts.interpolated += 1
    out[direct] = u[nn:]
    return out, err


def _run(monkeypatch):
    """The plant's rows (outputs, incidence, circulation, wake), FSI history and the far-wake
    interpolations' (error, direct targets, counts) per call."""
    calls = []
    inner = fwi.FarWakeInterpolation.velocity

    def recorded(self, *args, **kwargs):
        u, err = inner(self, *args, **kwargs)
        calls.append((err, self.last_direct, self.check.size, self.counts.as_dict()))
        return u, err

    monkeypatch.setattr(fwi.FarWakeInterpolation, "velocity", recorded)
    case = load_case(CASE, COARSE)
    lattice = build_aeroelastic(case).lattice
    plant = NonlinearPlant.from_case(case, PlantSettings(newmark_damping=0.005),
                                     gust=one_minus_cos(17.07, 20.0, lattice=lattice))
    flap = np.full(plant.n_inputs, FLAP)
    rows = []
    for _ in range(STEPS):
        out = plant.step(flap)
        aero = plant.state.aero
        rows.append((np.array(out), plant.state.output.incidence_deg, aero.gamma.copy(),
                     aero.wake.copy()))
    return rows, [(r.iterations, r.residual) for r in plant.fsi_history], calls


def test_compiled_uvlm_glue_equals_the_numpy_glue(monkeypatch):
    fast = _run(monkeypatch)
    monkeypatch.setattr(fwi.FarWakeInterpolation, "velocity", numpy_velocity)
    ref = _run(monkeypatch)
    assert fast[1] == ref[1]  # FSI iteration counts and residuals
    assert fast[2] == ref[2]  # the interpolation's errors, direct targets and counts
    for a, b in zip(fast[0], ref[0], strict=True):
        for x, y in zip(a, b, strict=True):
            assert np.array_equal(x, y)
    # the compared calls interpolate a far wake of non-zero speed, with targets off it
    assert fast[2][-1][3]["interpolated"] > 0 and fast[2][-1][0] > 0.0
    assert any(direct > check for _, direct, check, _ in fast[2])
    peaks = [r[1] for r in fast[0]]
    assert max(peaks) - min(peaks) > 0.1  # deg: the gust is in the compared steps
