"""The records of the nonlinear plant: its physical outputs at one sample and its state.

:class:`PlantOutput` holds the totals (not deviations) a sample's outputs are read from
(:meth:`PlantOutput.value`, the channels of :data:`aeroctrl.coupling.channels.OUTPUTS`);
:class:`PlantState` is the immutable state of :class:`~aeroctrl.coupling.plant.NonlinearPlant`
at one sample.  Both are importable from :mod:`aeroctrl.coupling.plant`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..aero.uvlm import UVLMState
from ..beam.model import BeamState, Loads
from .channels import FLIGHT_OUTPUTS, OUTPUTS
from .fsi import FSIRecord
from .plant_flight import FlightState


@dataclass(frozen=True)
class PlantOutput:
    """Physical outputs at one time (totals, not deviations).

    Attributes
    ----------
    time
        (s).
    root_strains
        (6,) ``[gamma; kappa]`` at the starboard root node, material frame (-, 1/m).
    tip_position, tip_displacement
        (3,) tip node in G and its displacement from the undeformed position (m); free
        flying, the displacement is relative to the body frame A, in the reference attitude's
        axes (``C_GA,ref (R_tip - R_tip,0)``: the elastic part, without the rigid-body
        motion, as the free-flying linear model's ``tip_displacement_z``).
    tip_twist_deg
        Tip twist from the undeformed orientation (deg, nose-up).
    aero_force, aero_moment
        (3,) aerodynamic resultant (N) and moment about the case's moment reference (N m), G.
    flaps, flap_rates
        (nf,) deflections (rad) and rates (rad/s).
    incidence_deg
        Largest magnitude of the local incidence over the spanwise stations (deg; see the
        module docstring), 0 without aerodynamics.
    flight
        Body velocity, rates, attitude, position and load factor of a free-flying plant
        (:class:`~aeroctrl.coupling.plant_flight.FlightState`), ``None`` when clamped.
    """

    time: float
    root_strains: np.ndarray
    tip_position: np.ndarray
    tip_displacement: np.ndarray
    tip_twist_deg: float
    aero_force: np.ndarray
    aero_moment: np.ndarray
    flaps: np.ndarray
    flap_rates: np.ndarray
    incidence_deg: float = 0.0
    flight: FlightState | None = None

    def value(self, name: str) -> float:
        """One output by name.

        Parameters
        ----------
        name
            One of :data:`OUTPUTS` or, free flying, of :data:`FLIGHT_OUTPUTS`.

        Returns
        -------
        float
            Its value (1/m, m, deg, N, m/s, rad/s, rad or -; totals, not deviations).
        """
        if name == "root_bending_strain":
            return float(self.root_strains[4])
        if name == "root_torsion_strain":
            return float(self.root_strains[3])
        if name.startswith("tip_displacement_"):
            return float(self.tip_displacement["xyz".index(name[-1])])
        if name == "tip_twist_deg":
            return float(self.tip_twist_deg)
        if name == "lift":
            return float(self.aero_force[2])
        if name in FLIGHT_OUTPUTS and self.flight is not None:
            f = self.flight
            k = FLIGHT_OUTPUTS.index(name)
            if k < 9:
                return float(np.concatenate([f.body_velocity, f.body_rates, f.attitude])[k])
            return float(f.origin[2]) if name == "altitude" else float(f.load_factor)
        if name in FLIGHT_OUTPUTS:
            raise KeyError(f"output {name!r} is a free-flight output; a clamped plant has "
                           f"{list(OUTPUTS)}")
        raise KeyError(f"unknown output {name!r}; allowed: {list(OUTPUTS)} and, free flying, "
                       f"{list(FLIGHT_OUTPUTS)}")


@dataclass(frozen=True)
class PlantState:
    """The plant at one sample (immutable).

    Attributes
    ----------
    step, time
        Sample counter and time (s).
    beam
        Beam state (with consistent accelerations).
    aero
        UVLM state (circulation, wake, forces).
    flaps, flap_rates
        (nf,) deflections (rad) and rates (rad/s).
    loads
        Beam loads of this sample: follower loads of the current aerodynamic forces plus
        the case's tip loads (the loads of the staggered scheme's next step, and the
        predictor of the strongly coupled one).
    output
        Physical outputs at this sample.
    factor
        LU factorisation of the AIC if the lattice has not deformed since it was made
        (rigid structure, steady flaps), else ``None`` (always for a flexible structure).
    aero_loads
        The aerodynamic part of ``loads`` (``loads = aero_loads + model.loads``).
    fsi
        How the step that reached this sample was coupled (iterations, residual), ``None``
        at a reference or reset state.
    aic_reuse
        On the strongly coupled fast path of a flexible structure, the AIC factorisation the
        step used, of a nearby (earlier) lattice, with which the next step's AIC is solved by
        iterative refinement (``PlantSettings.fsi_aic_reuse``); else ``None``. Never used as
        the factorisation of this state's own lattice.
    """

    step: int
    time: float
    beam: BeamState
    aero: UVLMState
    flaps: np.ndarray
    flap_rates: np.ndarray
    loads: Loads
    output: PlantOutput
    factor: tuple | None = field(default=None, repr=False, compare=False)
    aero_loads: Loads | None = field(default=None, repr=False, compare=False)
    fsi: FSIRecord | None = None
    aic_reuse: tuple | None = field(default=None, repr=False, compare=False)

