"""The error of freezing wake rows between the FSI sub-iterations of one step.

``PlantSettings.fsi_near_wake_rows = 2`` (the default) re-evaluates only the first two wake
rows on each sub-iteration's lattice; rows 3-8 are evaluated once per step, on the first
sub-iteration's lattice, at every target (and the rows beyond are interpolated).  Their
velocity then misses its change over the lattice's motion between sub-iterations, first order
in that motion: ``|u(x2) - u(x1)| <= max |grad u| |x2 - x1|``, with ``|grad u| <= 3 U / r`` for
a field bounded by ``U`` in a ball of radius ``r`` free of its sources (the gradient estimate
of harmonic functions, each component of a Biot-Savart field being harmonic away from the
segments).  Case: the Goland GLA wing at the coarse size of the plant tests (M = 6, N = 8,
5-chord wake), a step 0.1 s into the design gust with a proportional flap law; the lattices
are those of that step's own sub-iterations, at fsi_tolerance = 1e-10 so that the step takes
more than one (at the default 1e-6 the extrapolated predictor can make one enough).
"""

from __future__ import annotations

import numpy as np

from aeroctrl import load_case
from aeroctrl.aero.far_wake_interp import wake_distance
from aeroctrl.aero.kernels import induced_velocity
from aeroctrl.coupling import NonlinearPlant, PlantSettings

CASE = "models/goland_gla.toml"
COARSE = {"aero.chordwise_panels": 6, "aero.spanwise_panels": 8, "aero.wake_chords": 5.0}
STEPS = 60
GAIN = 3.0


def test_frozen_rows_error_is_first_order_in_the_lattice_motion():
    """Rows 3-8 on the last sub-iteration's lattice against their frozen values from the first:
    within ``3 U / (r/2) max |dx|`` (the estimate on balls of radius ``r / 2``, ``r`` the rows'
    distance from the lattice, ``U`` their largest speed on the lattice, doubled for the ball's
    reach): the error the default accepts, proportional to the lattice's motion between
    sub-iterations (whatever it is: no absolute bound, which would depend on that motion).
    Measured (4 sub-iterations): 1.4e-7 m/s for a lattice motion of 1.3e-7 m between the
    first and the last (bound 1.5e-6 m/s; rows 3-8 0.68 m from the lattice, their largest
    speed 0.62 m/s): a second-order
    correction by the velocity gradient would remove 1e-8 of the gust's speed, at the cost of
    a gradient evaluation as large as the rows' re-evaluation it would save."""
    case = load_case(CASE, COARSE)
    plant = NonlinearPlant.from_case(case, PlantSettings(
        newmark_damping=0.005, outputs=("root_torsion_strain",), fsi_tolerance=1e-10))
    y = plant.output()
    for _ in range(STEPS):
        y = plant.step(np.array([-GAIN * y[0]]))
    uv = plant.system.uvlm
    seen = []
    frozen = uv.step_frozen_far_wake

    def record(state, zeta, *args, **kw):
        seen.append(np.array(zeta))
        return frozen(state, zeta, *args, **kw)

    uv.step_frozen_far_wake = record
    try:
        plant.step(np.array([-GAIN * y[0]]))
    finally:
        del uv.step_frozen_far_wake
    assert len(seen) >= 2  # the step iterated (a 1e-10 residual is not met by the predictor)
    st = plant.state.aero  # the accepted state: its wake is the step's convected wake
    rows = st.wake_rows
    f1, f2, fg = uv._wake_segments(st.wake, st.wake_gamma, 8, 3)
    assert rows > 8 and fg.size > 0
    t1 = uv._glue.geometry(seen[0])[2]
    t2 = uv._glue.geometry(seen[-1])[2]
    cut = uv.settings.cutoff
    u1 = induced_velocity(t1, f1, f2, fg, cut)
    u2 = induced_velocity(t2, f1, f2, fg, cut)
    moved = float(np.sqrt(((t2 - t1) ** 2).sum(axis=1)).max())
    r = wake_distance(t2, f1, f2)
    big_u = float(np.abs(u2).max())
    err = float(np.abs(u2 - u1).max())
    assert moved > 0.0
    assert err <= 3.0 * (2.0 * big_u) / (0.5 * r) * moved, (err, big_u, r, moved)
