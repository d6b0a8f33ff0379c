"""The exported C MPC of the GLA demo: its measured iteration bound at H = 10-100 and its closed
loop against the nonlinear plant next to the Python controller's.

The design is ``controllers/goland_gla_mpc.toml`` (unit state and flap weights, |flap| <= 10
deg, state feedback) on the 8-state balanced ROM of ``models/goland_gla.toml``, exported with
:func:`aeroctrl.control.codegen.export_c` and compiled with the system C compiler.

* ``iteration_bound``: per horizon, :func:`aeroctrl.control.codegen.bound.iteration_study` on
  the ROM's own closed loop -- '1 - cos' gusts of 10-120 m at 1, 1.5 and 2 times the case's
  17.07 m/s choose the cap (twice the worst count), 15-100 m gusts at 1.25 and 1.75 times are
  flown with and without it; what is proven and what is measured is in
  :mod:`aeroctrl.control.codegen.bound`;
* ``float32`` (per horizon, next to the iteration bound): the float32 build's first-move
  tolerance per command row, :func:`aeroctrl.control.codegen.bound.float32_tolerance` -- 10
  times the largest float32-vs-float64 difference over the design gusts (floor: 4 float32
  spacings of the row's largest command), then checked on the held-out gusts;
* ``nonlinear``: the critical 20 m gust on the nonlinear plant, 0.3 s, the Python MPC (``fast``)
  and the C controller in the loop (:class:`~aeroctrl.control.codegen.NativeController` as the
  control law); peaks of both and the largest flap difference.

What is proven and what is measured: proven by the generated code's structure -- bounded work
per step (at most 2 attempts x cap iterations), every command within the hard input and rate
bounds, and bit-identical commands to the uncapped solver on any run that stays under the cap
(a capped step is flagged and falls back); measured, not proven -- the iteration count (the
cap is the design gusts' worst count times 2, checked on held-out gusts) and the float32
tolerance. No a-priori bound on the iteration count is claimed.

Writes ``studies/results/codegen_bound.json``. Run: ``python studies/codegen_bound.py
[--quick]`` (``--quick``: M = 6, N = 8, the test suite's coarse models, written to
``codegen_bound_quick.json``).
"""

from __future__ import annotations

import dataclasses
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from aeroctrl.control.codegen import NativeController, compile_shared, export_c
from aeroctrl.control.codegen.bound import float32_tolerance, iteration_study, one_minus_cos
from aeroctrl.control.spec import build_controller, load_controller_spec
from aeroctrl.io import write_json_atomic
from aeroctrl.workflows import gla

HERE = Path(__file__).resolve().parent
OUT = HERE / "results"
ROOT = HERE.parent
QUICK = {"aero.chordwise_panels": 6, "aero.spanwise_panels": 8, "aero.wake_chords": 5.0}
HORIZONS = (10, 20, 40, 60, 80, 100)
DESIGN = ((10, 20, 40, 80, 120), (1.0, 1.5, 2.0))
HELD_OUT = ((15, 30, 60, 100), (1.25, 1.75))


def _gusts(case: Any, lengths: tuple[float, ...], amplitudes: tuple[float, ...],
           steps: int = 300) -> list[np.ndarray]:
    v, dt = case.flight.velocity, case.aero.time_step
    return [one_minus_cos(steps, max(2, round(ln / (v * dt))), a * 17.07 / v, start=2)
            for ln in lengths for a in amplitudes]


def run(quick: bool = False) -> dict[str, Any]:
    """The study's results (see the module docstring)."""
    case = gla.gust_case(ROOT / "models/goland_gla.toml", 20.0,
                         overrides=QUICK if quick else {})
    full = gla.full_order_model(case)
    rom = gla.reduced_model(full, 8)
    spec = load_controller_spec(ROOT / "controllers/goland_gla_mpc.toml")
    res: dict[str, Any] = {"study": "codegen_bound", "quick": quick,
                           "grid": {"M": case.aero.chordwise_panels,
                                    "N": case.aero.spanwise_panels,
                                    "dt": case.aero.time_step,
                                    "full_order_states": full.n_states, "rom_order": rom.order},
                           "design": "controllers/goland_gla_mpc.toml at each horizon",
                           "gusts": {"design": {"lengths_m": DESIGN[0],
                                                "amplitude_x_17.07": DESIGN[1]},
                                     "held_out": {"lengths_m": HELD_OUT[0],
                                                  "amplitude_x_17.07": HELD_OUT[1]}}}
    design, held = _gusts(case, *DESIGN), _gusts(case, *HELD_OUT)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for h in HORIZONS:
            mpc = build_controller(dataclasses.replace(spec, mpc={**spec.mpc, "horizon": h}),
                                   rom.model)
            exp = export_c(mpc, Path(tmp) / f"h{h}", name="gla")
            nat = NativeController(exp, compile_shared(exp))
            e32 = export_c(mpc, Path(tmp) / f"h{h}_f32", name="gla32", precision="float")
            nat32 = NativeController(e32, compile_shared(e32))
            rows.append({"horizon": h, "nv": exp.sizes["nv"], "nc": exp.sizes["nc"],
                         **iteration_study(nat, mpc.model, design, held),
                         "float32": float32_tolerance(nat, nat32, mpc.model, design, held)})
            print(f"  H = {h}: worst {rows[-1]['worst_design']}, cap {rows[-1]['cap']}, float32 "
                  f"tolerance {rows[-1]['float32']['tolerance']} (held out "
                  f"{rows[-1]['float32']['held_out_max']})", flush=True)
        res["iteration_bound"] = rows
        su = gla.setup(case, "nonlinear", 8, full=full, rom=rom,
                       settings=gla.GlaSettings(duration=0.3))
        mpc = build_controller(spec, rom.model)
        exp = export_c(mpc, Path(tmp) / "nl", name="gla")
        law = NativeController(exp, compile_shared(exp), model=mpc.model)
        t0 = time.perf_counter()
        py = su.closed_loop(mpc)
        c = su.closed_loop(law, label="C")
        res["nonlinear"] = {
            "horizon": mpc.horizon, "steps": su.steps, "run_s": time.perf_counter() - t0,
            "python": py.peaks(), "c": c.peaks(),
            "peak_flap_deg": {"python": float(np.degrees(np.abs(py.flap).max())),
                              "c": float(np.degrees(np.abs(c.flap).max()))},
            "max_abs_flap_difference_rad": float(np.abs(c.flap - py.flap).max()),
            "max_relative_peak_difference": max(
                abs(c.peaks()[k] - v) / abs(v) for k, v in py.peaks().items()
                if np.isfinite(v) and v != 0)}
    res = _jsonable(res)
    OUT.mkdir(exist_ok=True)
    write_json_atomic(OUT / ("codegen_bound_quick.json" if quick else "codegen_bound.json"), res)
    return res


def _jsonable(x: Any) -> Any:
    if isinstance(x, dict):
        return {k: _jsonable(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_jsonable(v) for v in x]
    if isinstance(x, float) and not np.isfinite(x):
        return None
    return x


if __name__ == "__main__":
    r = run(quick="--quick" in sys.argv[1:])
    nl = r["nonlinear"]
    print(f"nonlinear plant: peak flap {nl['peak_flap_deg']}, flap difference "
          f"{nl['max_abs_flap_difference_rad']:.3g} rad, peaks within "
          f"{nl['max_relative_peak_difference']:.3g} relative")
