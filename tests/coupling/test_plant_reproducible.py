"""A plant's results depend on its own history only: the far wake's interpolation plans (their
node levels, re-plans and counters) belong to the plant, not to the UVLM it shares with other
plants built on the same aeroelastic system, and a reset plant repeats its run bit for bit.

Before, the plans lived on the UVLM: a second plant on the same system started from the first
one's node level and planned distance, and its outputs differed from a fresh plant's by about
1e-7 of their peaks (within the interpolation's tolerance, but not reproducible: an exported
controller's closed loop compared with the Python one's on one setup differed by 4.5e-7 rad).
Coarse Goland GLA case (M = 6, N = 8, 5-chord wake), fast defaults (far wake interpolated with
the adaptive node count), proportional flap law on the root torsion strain, through the gust.
"""

from __future__ import annotations

import numpy as np

from aeroctrl import load_case
from aeroctrl.coupling import NonlinearPlant, PlantSettings

CASE = "models/goland_gla.toml"
COARSE = {"aero.chordwise_panels": 6, "aero.spanwise_panels": 8, "aero.wake_chords": 5.0}
OUTPUTS = ("root_torsion_strain", "root_bending_strain", "tip_displacement_z")
STEPS = 100  # past the steps where the coarse lattice's node level grows (61 and 92)


def _run(plant: NonlinearPlant) -> np.ndarray:
    run = plant.run(STEPS, inputs=lambda t, y: np.array([-3.0 * y[0]]))
    return np.column_stack([run["y"], run["flaps"]])


def test_plants_on_one_system_and_a_reset_plant_repeat_their_results():
    case = load_case(CASE, COARSE)
    settings = PlantSettings(newmark_damping=0.005, outputs=OUTPUTS,
                             fsi_far_wake_coarsening=2)
    first = NonlinearPlant.from_case(case, settings)
    a = _run(first)
    assert first.far_plans.counts().escalations > 0  # the level moved during the run
    second = NonlinearPlant(first.system, settings, reference=first.reference)
    assert second.far_plans is not first.far_plans
    b = _run(second)
    first.reset()
    c = _run(first)
    np.testing.assert_array_equal(b, a)
    np.testing.assert_array_equal(c, a)
