"""One interface evaluation of the nonlinear plant's step and the state record it makes
(:class:`~aeroctrl.coupling.plant.NonlinearPlant`'s ``_evaluate``, ``_make_state``,
``_aero_loads``, ``_predictor`` and ``_staggered_record``, which are these functions).

An evaluation (module docstring of :mod:`aeroctrl.coupling.plant`, step 2) advances the beam
from the state at ``n`` under given interface loads, moves the lattice with it, steps the UVLM
from its state at ``n`` on that lattice -- on the fast path with the step's far wake, the
first evaluation's AIC factorisation and an earlier step's (``PlantSettings.fsi_aic_reuse``)
-- and returns the nodal loads of the new forces on the new beam state; :func:`make_state`
turns the accepted one into a :class:`~aeroctrl.coupling.plant_state.PlantState` with its
outputs.  :func:`predictor` gives a strongly coupled step its first interface loads.
"""

from __future__ import annotations

import time
from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np

from ..aero.uvlm import UVLMState
from ..beam.dynamic import SharedTangent, initial_accelerations
from ..beam.dynamic import step as beam_step
from ..beam.model import BeamState, Loads
from ..beam.rotations import crv2rot, quat2rot, rot2crv
from . import kernels as K
from .fsi import FSIRecord
from .interface import SectionFrames
from .plant_flight import flight_state
from .plant_state import PlantOutput, PlantState

if TYPE_CHECKING:
    from .plant import NonlinearPlant


def predictor(plant: NonlinearPlant, st: PlantState) -> Loads:
    """The first interface loads of the strongly coupled step from ``st``
    (``PlantSettings.fsi_predictor``): the loads of step ``n``, or their extrapolation in
    time through the states this plant stepped to just before -- quadratic over steps
    ``n-2, n-1, n`` (``3 x_n - 3 x_(n-1) + x_(n-2)``), linear with only ``n-1`` -- when
    they are consecutive and ``st`` is the last of them (not after a ``reset``).

    Parameters
    ----------
    plant : NonlinearPlant
        The plant whose settings, system and caches are used.
    st : PlantState
        The state at step ``n``.

    Returns
    -------
    Loads
        The first interface loads of step ``n + 1`` (N, N m at the beam's nodes).
    """
    if plant.settings.fsi_predictor == "previous":
        return st.aero_loads
    chain = [st]
    for old in reversed(plant._recent):
        if old is chain[-1]:
            continue
        if old.step != chain[-1].step - 1 or len(chain) == 3:
            break
        chain.append(old)
    if len(chain) < 2 or not (plant._recent and plant._recent[-1] is st):
        return st.aero_loads
    v = [plant._space.vector(c.aero_loads) for c in chain]
    x = 2.0 * v[0] - v[1] if len(v) == 2 else 3.0 * (v[0] - v[1]) + v[2]
    return plant._space.loads(x)


def staggered_record(plant: NonlinearPlant, st: PlantState, xt: np.ndarray) -> FSIRecord:
    """The interface defect of a staggered step (informative, no check).

    Parameters
    ----------
    plant : NonlinearPlant
        The plant whose settings, system and caches are used.
    st : PlantState
        The staggered step's new state.
    xt : numpy.ndarray
        ``(n,)`` the interface loads the step was advanced with, as a load-space vector.

    Returns
    -------
    FSIRecord
        One evaluation, its relative defect, no history.
    """
    xv = plant._space.vector(st.aero_loads)
    rho = plant._space.norm(xt - xv) / max(plant._space.norm(xt - plant._x_ref), plant._floor)
    return FSIRecord(1, rho, None, (rho,))


def evaluate(plant: NonlinearPlant, st: PlantState, aero_loads: Loads, b: np.ndarray,
             b_rate: np.ndarray, far: list | None = None,
             tangent: SharedTangent | None = None) -> tuple:
    """One interface evaluation of the step from ``st``: the beam under ``aero_loads``
    (plus the model's loads), the lattice of the new beam state and flaps ``b`` (rad) with
    rates ``b_rate`` (rad/s), the UVLM step from ``st.aero``; returns the arguments of
    :func:`make_state` for the new state, the last being its ``aero_loads`` (the loads of
    the new forces on the new beam state; the outputs are made for the accepted evaluation
    only).  ``far``: a
    one-element list holding the step's :class:`~aeroctrl.aero.uvlm.FarWake` (``None``
    before the first evaluation; updated here), or empty/``None`` for every wake row on
    every evaluation.  ``tangent``: the beam's Newton matrix shared by the step's
    evaluations (:class:`~aeroctrl.beam.dynamic.SharedTangent`), or ``None``.

    Parameters
    ----------
    plant : NonlinearPlant
        The plant whose settings, system and caches are used.
    st : PlantState
        The state at step ``n``.
    aero_loads : Loads
        Interface loads on the beam (N, N m).
    b, b_rate : numpy.ndarray
        ``(n_flaps,)`` flap deflections (rad) and rates (rad/s) at ``n + 1``.
    far : list or None
        The step's far wake holder (above).
    tangent : SharedTangent or None
        The beam's shared Newton matrix (above).

    Returns
    -------
    tuple
        ``(beam, aero, b, b_rate, step, factor, aic_reuse, loads)``: the arguments of
        :func:`make_state` (``loads`` last: the evaluation's result for the interface
        iteration).
    """
    s = plant.settings
    sysm = plant.system
    dt = plant.dt
    plant.timing["evaluations"] += 1
    t0 = time.perf_counter()
    if s.structure == "flexible":
        beam = beam_step(sysm.model, st.beam, dt, aero_loads + plant.constant_loads,
                         alpha=s.newmark_damping, tolerance=s.tolerance, newton=s.newton,
                         tangent=tangent)
    else:
        beam = st.beam.replace(time=st.beam.time + dt)
    t1 = time.perf_counter()
    plant.timing["structure"] += t1 - t0
    aero, factor, aic_reuse, frames = st.aero, None, None, None
    if s.aerodynamics:  # the frames kept for the nodal loads on the same beam state
        zeta, zdot, frames = sysm.interface.lattice_motion(beam, b, b_rate)
        t2 = time.perf_counter()
        # the AIC of a rigid lattice is reused while the flaps do not move
        same = s.structure == "rigid" and np.array_equal(b, st.flaps)
        if far:
            aero, factor, far[0] = sysm.uvlm.step_frozen_far_wake(
                st.aero, zeta, zdot, s.fsi_near_wake_rows, far[0],
                st.factor if same else None, s.fsi_far_wake_precision == "single",
                s.fsi_far_wake_interpolation, s.fsi_far_wake_interpolation_rows,
                s.fsi_far_wake_coarsening, plans=plant.far_plans,
                reuse=st.aic_reuse if s.structure == "flexible" else None,
                reuse_iterations=s.fsi_aic_reuse)
        else:
            aero, factor = sysm.uvlm.step(st.aero, zeta, zdot, st.factor if same else None)
        t3 = time.perf_counter()
        plant.timing["interface"] += t2 - t1
        plant.timing["aerodynamics"] += t3 - t2
        if s.structure == "flexible":  # the lattice deforms: no exact factorisation to keep
            if far and s.fsi_aic_reuse:
                aic_reuse = factor  # the next step's refinement starts from it
            factor = None
    else:
        aero = _shifted(aero, dt)
    t4 = time.perf_counter()
    loads = plant._aero_loads(beam, aero, b, frames)
    plant.timing["interface"] += time.perf_counter() - t4
    return beam, aero, b, b_rate, st.step + 1, factor, aic_reuse, loads


def aero_nodal_loads(plant: NonlinearPlant, beam: BeamState, aero: UVLMState,
                     flaps: np.ndarray, frames: SectionFrames | None = None) -> Loads:
    """Nodal loads of the UVLM state's forces on the beam state (zero without them); with
    ``frames`` (:meth:`~aeroctrl.coupling.interface.Interface.lattice_motion` of ``beam`` and
    ``flaps``) from its section coordinates and node frames, bit for bit the same.

    Parameters
    ----------
    plant : NonlinearPlant
        The plant whose settings, system and caches are used.
    beam : BeamState
        The beam state the forces act on.
    aero : UVLMState
        The UVLM state with its vertex forces (N).
    flaps : numpy.ndarray
        ``(n_flaps,)`` flap deflections (rad).
    frames : SectionFrames or None
        The section coordinates and node frames of ``beam`` and ``flaps``, if known.

    Returns
    -------
    Loads
        Nodal forces (N) and moments (N m).
    """
    if plant.settings.aerodynamics and aero.loads is not None:
        iface = plant.system.interface
        if frames is not None and frames.state is beam:
            return iface.frame_loads(frames, aero.loads.vertex_forces)
        return iface.nodal_loads(beam, aero.loads.vertex_forces, flaps)
    return Loads.zeros(plant.system.model.n_nodes)


def make_state(plant: NonlinearPlant, beam: BeamState, aero: UVLMState, flaps: np.ndarray,
               flap_rates: np.ndarray, step: int, factor: tuple | None = None,
               aic_reuse: tuple | None = None, aero_loads: Loads | None = None,
               fsi: FSIRecord | None = None,
               incidence_deg: float | None = None) -> PlantState:
    """The plant state of a beam and UVLM state, with its outputs (``incidence_deg``, if
    known, their peak local incidence, deg; else 0) and ``fsi`` record.

    Parameters
    ----------
    plant : NonlinearPlant
        The plant whose settings, system and caches are used.
    beam : BeamState
        The beam state.
    aero : UVLMState
        The UVLM state on the beam state's lattice.
    flaps, flap_rates : numpy.ndarray
        ``(n_flaps,)`` flap deflections (rad) and rates (rad/s).
    step : int
        The step index of the state.
    factor : tuple or None
        The AIC factorisation of this state's lattice, kept while it does not deform (rigid
        structure), or ``None``.
    aic_reuse : tuple or None
        An earlier lattice's AIC factorisation for the next step's iterative refinement
        (flexible structure, ``PlantSettings.fsi_aic_reuse``), or ``None``.
    aero_loads : Loads or None
        The nodal loads of the UVLM state's forces (N, N m); computed when ``None``.
    fsi : FSIRecord or None
        The interface iteration's record of the step.
    incidence_deg : float or None
        The peak local incidence (deg), if known.

    Returns
    -------
    PlantState
        The state with its outputs.
    """
    sysm = plant.system
    m = sysm.model
    if aero_loads is None:
        aero_loads = plant._aero_loads(beam, aero, flaps)
    if plant.settings.aerodynamics and aero.loads is not None:
        force, moment = aero.loads.force, aero.loads.moment
    else:
        force = moment = np.zeros(3)
    loads = aero_loads + plant.constant_loads
    if step == 0:
        beam = initial_accelerations(m, beam, loads)
    conn, dn, g0, k0, k = plant._root
    eps = K.root_strains(conn, np.ascontiguousarray(beam.positions),
                         np.ascontiguousarray(beam.crv), dn, g0, k0, k)
    n, c_na0 = plant._tip_frame  # the tip node, its undeformed C_NA
    c_ga = quat2rot(np.ascontiguousarray(beam.quaternion))
    tip = np.asarray(beam.origin) + c_ga @ np.asarray(beam.positions[n])
    flight = None
    if plant._flight is not None:  # the elastic tip displacement, in the reference axes
        q_ref, weight = plant._flight
        c_ref = quat2rot(np.ascontiguousarray(q_ref))
        tip_d = c_ref @ np.asarray(beam.positions[n]) - plant._tip0
        flight = flight_state(beam, q_ref, np.asarray(force, float), weight)
    else:
        tip_d = tip - plant._tip0
    rel = rot2crv(np.ascontiguousarray(c_na0 @ crv2rot(np.ascontiguousarray(beam.crv[n]))))
    out = PlantOutput(beam.time, eps, tip, tip_d, float(np.degrees(rel[0])),
                      np.asarray(force, float), np.asarray(moment, float),
                      np.array(flaps, float), np.array(flap_rates, float),
                      0.0 if incidence_deg is None else incidence_deg, flight=flight)
    return PlantState(step, beam.time, beam, aero, np.array(flaps, float),
                      np.array(flap_rates, float), loads, out, factor, aero_loads, fsi,
                      aic_reuse)


def _shifted(aero: UVLMState, dt: float) -> UVLMState:
    """The UVLM state ``aero`` one step ``dt`` (s) later, unchanged (no aerodynamics)."""
    return replace(aero, step=aero.step + 1, time=aero.time + dt)
