"""aeroctrl: low-order aeroelastic models and predictive control of flexible wings.

The pipeline of Simpson (2016): unsteady vortex-lattice aerodynamics, a geometrically-exact
beam, their linearisation into discrete-time state-space models, balanced reduction, and MPC/LQR
tested in closed loop against the nonlinear plant. What a notebook needs is one attribute away,
like ``ct.dlqr`` in python-control::

    import aeroctrl
    case = aeroctrl.load_case("models/goland_gla.toml")
    full = aeroctrl.full_order_model(case)             # built once, kept in models/generated/
    rom, projection, hsv = aeroctrl.reduce(full.model, 8)
    mpc = aeroctrl.MPC(rom, Q=1.0, R=1.0, H=100, u_max=0.17, disturbance_inputs=[1])
    plant = aeroctrl.NonlinearPlant.from_case(case)

The subpackages (``aero``, ``beam``, ``case``, ``coupling``, ``rom``, ``control``, ``sim``,
``analysis``, ``workflows``) and ``plotting`` hold the rest; every name here is imported on
first use.

Importing the package (which does not import Numba) arranges that its Numba kernels are cached
in a directory keyed on all kernel sources (:mod:`aeroctrl._kernel_cache`).
"""

from __future__ import annotations

from . import _kernel_cache
from ._exports import lazy_exports

_kernel_cache.activate()

__version__ = "0.1.0"

_EXPORTS = {
    # case files and conventions
    "Case": "case.load",
    "load_case": "case.load",
    "Scaling": "scaling",
    "AeroctrlError": "errors",
    "ArtifactError": "errors",
    "CaseError": "errors",
    "ConvergenceError": "errors",
    # LTI models and artifacts
    "DiscreteLTI": "lti",
    "save_artifact": "io",
    "load_artifact": "io",
    # aerodynamics and gusts
    "UVLM": "aero.uvlm",
    "LinearUVLM": "aero.linear",
    "VerticalGust": "aero.gusts",
    "one_minus_cos": "aero.gusts",
    "gust_input": "aero.gusts",
    "SampledGust": "aero.gusts",
    "gust_series": "aero.gusts",
    "von_karman": "aero.gusts",
    "dryden": "aero.gusts",
    "turbulence_intensity": "aero.gusts",
    # structure and coupling
    "build_beam": "beam.model",
    "natural_modes": "beam.linear",
    "build_aeroelastic": "coupling.model",
    "solve_static_aeroelastic": "coupling.static",
    "NonlinearPlant": "coupling.plant",
    "PlantSettings": "coupling.plant",
    "LinearStateMap": "coupling.coordinates",
    "LinearSettings": "coupling.linear.build",
    "build_linear": "coupling.linear.build",
    "full_order_model": "workflows.models",
    "modal_aero_model": "workflows.models",
    # analyses
    "modal_flutter": "analysis.flutter",
    # reduction
    "reduce": "rom.api",
    "reduce_orders": "rom.api",
    "hankel_singular_values": "rom.api",
    # control
    "MPC": "control.mpc",
    "LQR": "control.lqr",
    "dare": "control.lqr",
    "KalmanFilter": "control.estimation",
    "load_controller": "control.persist",
    "load_controller_spec": "control.spec",
    "build_controller": "control.spec",
    # closed loops
    "run_closed_loop": "sim.runner",
    "measured_outputs": "sim.runner",
    "state_feedback": "sim.runner",
    "output_feedback": "sim.runner",
    "LinearPlant": "sim.plants",
    "ZeroInput": "sim.plants",
    # subpackages and modules
    "aero": "aero",
    "analysis": "analysis",
    "beam": "beam",
    "case": "case",
    "control": "control",
    "coupling": "coupling",
    "plotting": "plotting",
    "rom": "rom",
    "sim": "sim",
    "workflows": "workflows",
}

__all__, __getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
