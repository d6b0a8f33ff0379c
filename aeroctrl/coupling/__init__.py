"""Aeroelastic coupling of the UVLM and the beam (thesis chapter 4).

* :mod:`~aeroctrl.coupling.interface` -- the fluid-structure interface, nonlinear (eqs 4.2-4.3,
  4.14-4.15) and linearised (``Tas``/``Tsa``, section 4.1.2);
* :mod:`~aeroctrl.coupling.model` -- :func:`build_aeroelastic`: lattice, beam, interface and UVLM
  of a case;
* :mod:`~aeroctrl.coupling.static` -- static aeroelastic equilibrium (fig 4.2, eq 4.16);
* :mod:`~aeroctrl.coupling.trim` -- :func:`solve_trim`: level-flight trim of a free-flying case
  with gravity (alpha, elevator, thrust, deformation), the reference of its linear models;
* :mod:`~aeroctrl.coupling.plant` -- :class:`NonlinearPlant`, the UVLM-beam time stepping of
  fig 4.3 (strongly coupled by default, :mod:`~aeroctrl.coupling.fsi`; eq 4.17's staggered
  scheme as an option) with a ``step(u) -> y`` interface;
* :mod:`aeroctrl.coupling.linear` -- the linearised interface, linear FSI maps (eqs 4.7-4.10),
  modal aerodynamics (eq 5.7) and the coupled linear models (routes (a) modal and (b) physical)
  of a case: ``build_linear(case).modal()`` / ``.physical()``.

A plant from a case file in three lines::

    from aeroctrl import load_case
    from aeroctrl.coupling import NonlinearPlant
    plant = NonlinearPlant.from_case(load_case("models/goland.toml"))

The names below are imported lazily (the plant pulls in Numba kernels and SciPy).
"""

from __future__ import annotations

from .._exports import lazy_exports

_EXPORTS = {
    "Interface": "interface",
    "LinearInterface": "linear.interface",
    "build_interface": "interface",
    "Aeroelastic": "model",
    "build_aeroelastic": "model",
    "StaticSolution": "static",
    "solve_static_aeroelastic": "static",
    "TrimResult": "trim",
    "solve_trim": "trim",
    "NonlinearPlant": "plant",
    "PlantSettings": "plant",
    "PlantState": "plant",
    "PlantOutput": "plant",
    "StateLayout": "plant",
    "FlightReference": "plant_flight",
    "LinearSettings": "linear.build",
    "LinearAeroelastic": "linear.build",
    "build_linear": "linear.build",
    "ModalAerodynamics": "linear.modal_aero",
    "ModalBasis": "linear.modal_aero",
    "modal_aerodynamics": "linear.modal_aero",
    "couple_modal": "linear.coupled",
    "modal_model": "linear.coupled",
    "physical_model": "linear.coupled",
    "ModalStructure": "linear.coupled",
    "modal_structure": "linear.coupled",
}

__all__, __getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
