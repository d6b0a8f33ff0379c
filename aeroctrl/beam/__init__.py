"""Geometrically-exact composite beam (thesis chapter 3).

Modules: :mod:`~aeroctrl.beam.rotations` (CRV, T, A1 and their derivatives),
:mod:`~aeroctrl.beam.quaternions` (quaternions, the rotation logarithm),
:mod:`~aeroctrl.beam.linalg3` (3x3 helpers), :mod:`~aeroctrl.beam.points`
(point kernels and the derivation of residuals and tangents), :mod:`~aeroctrl.beam.elements`
(Numba element and nodal loops), :mod:`~aeroctrl.beam.scatter` (global assembly kernels),
:mod:`~aeroctrl.beam.data` (model, state, loads),
:mod:`~aeroctrl.beam.model` (building the model; the data types re-exported),
:mod:`~aeroctrl.beam.assembly` (global residual and tangents),
:mod:`~aeroctrl.beam.static` (Newton-Raphson with load stepping),
:mod:`~aeroctrl.beam.dynamic` (Newmark-beta with Newton sub-iterations),
:mod:`~aeroctrl.beam.inertial_loads` (dead loads fixed in the inertial frame, load histories),
:mod:`~aeroctrl.beam.linear` (M, C, K, modes, state-space and modal forms),
:mod:`~aeroctrl.beam.strains` (strain and load outputs), :mod:`~aeroctrl.beam.rigid` (momenta,
mass properties, rigid-body equations and modes of the unconstrained beam),
:mod:`~aeroctrl.beam.quasi_static` (the free-flying beam started on the quasi-static
deformation of its rigid-body motion).  The ``[beam]`` case
table is :mod:`aeroctrl.case.beam`.

The names below are imported lazily (Numba kernels and SciPy load on first use).
"""

from __future__ import annotations

from .._exports import lazy_exports

_EXPORTS = {
    "BeamModel": "model",
    "BeamState": "model",
    "Loads": "model",
    "Member": "model",
    "build_beam": "model",
    "make_model": "model",
    "solve_static": "static",
    "initial_accelerations": "dynamic",
    "simulate": "dynamic",
    "step": "dynamic",
    "step_with_report": "dynamic",
    "StepReport": "dynamic",
    "LinearBeam": "linear",
    "BeamStateSpace": "linear",
    "ModalStateSpace": "linear",
    "linearise": "linear",
    "natural_modes": "linear",
    "state_space": "linear",
    "modal_state_space": "linear",
    "modal_input_matrix": "linear",
    "energy": "assembly",
    "state_residual": "assembly",
    "state_tangents": "assembly",
    "RigidBody": "rigid",
    "free_modes": "rigid",
    "inertial_momenta": "rigid",
    "mass_properties": "rigid",
    "momenta": "rigid",
    "rigid_body_modes": "rigid",
    "simulate_rigid": "rigid",
    "relative_equilibrium": "quasi_static",
    "nodal_strains": "strains",
    "root_loads": "strains",
    "root_strain_matrix": "strains",
    "section_loads": "strains",
    "strain_jacobian": "strains",
}

__all__, __getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
