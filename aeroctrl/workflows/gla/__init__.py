"""Gust-load alleviation end to end (thesis section 6.3): case -> full-order coupled model ->
balanced ROM -> MPC / LQR -> closed-loop runs against the nonlinear plant.

:mod:`~aeroctrl.workflows.gla.models` builds (once) the models,
:mod:`~aeroctrl.workflows.gla.plants` gives the case its gust and makes the plants and the state
map, :mod:`~aeroctrl.workflows.gla.runs` flies them; every public name of the three is importable
from here::

    from aeroctrl.workflows import gla
    case = gla.gust_case("models/goland_gla.toml", 20.0)
    su = gla.setup(case, "nonlinear", 8)


The names below are imported lazily.
"""

from __future__ import annotations

from ..._exports import lazy_exports

_EXPORTS = {
    "FullOrder": ".models",
    "CRITICAL_LENGTH": "models",
    "DURATION": "models",
    "GUST_LENGTHS": "models",
    "LINEAR_SETTINGS": "models",
    "linear_settings": "models",
    "MODEL_OUTPUTS": "models",
    "PLANT_OUTPUTS": "models",
    "PLANTS": "models",
    "ROM_OUTPUTS": "models",
    "ROM_VERSION": "models",
    "ROM_BALANCINGS": "models",
    "ROM_BAND_K": "models",
    "ROM_BAND_METHOD": "models",
    "FLAP_RANGE_DEG": "models",
    "SCALE_WINDOW_S": "models",
    "rom_scales": "models",
    "rom_key": "models",
    "rom_artifact_path": "models",
    "U_DESIGN": "models",
    "GlaSettings": "models",
    "Reduced": "models",
    "REDUCED_KIND": "models",
    "full_order_model": "models",
    "full_order_design": "models",
    "reduced_model": "models",
    "reduced_models": "models",
    "strain_model": "models",
    "design_model": "models",
    "GustRun": "runs",
    "Setup": "runs",
    "StateMap": "plants",
    "gust_case": "plants",
    "gust_field": "plants",
    "rom_state": "runs",
    "turbulence": "plants",
    "gust_run": "runs",
    "check_spec": "runs",
    "check_rom_order": "models",
    "rom_of": "models",
    "spec_models": "models",
    "make_plant": "runs",
    "nonlinear_plant": "plants",
    "run_one": "runs",
    "run_summary": "runs",
    "setup": "runs",
}

__all__, __getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
