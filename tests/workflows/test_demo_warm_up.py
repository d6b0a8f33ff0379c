"""The GLA demo's warm-up parts (aeroctrl.workflows.demos.GLA_WARM_UP_PARTS) against what its
case uses: the band kernel for a clamped beam of band storage, no free-wake, moving-frame or
lumped-mass parts; and the warm-up's order (aeroctrl.workflows.warmup.AFTER) keeps parts that
compile the same functions out of each other's way."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from aeroctrl.io import SOURCE_ROOT
from aeroctrl.workflows import demos, gla, warmup


def _demo_case():
    return gla.gust_case(SOURCE_ROOT / "models" / "goland_gla.toml", gla.CRITICAL_LENGTH)


def test_demo_parts_follow_its_case():
    """The Goland GLA wing is clamped, without lumped masses or gravity, with a prescribed
    wake, and its 10-element beam has band storage (its plant's static and dynamic steps call
    the band system kernel): the demo warms ``beam_band`` (it compiled that kernel in the main
    process, 16.5 s of CPU, before) and neither ``beam_free`` nor ``aero_free``."""
    from aeroctrl.beam import build_beam
    from aeroctrl.beam.assembly import use_band

    case = _demo_case()
    model = build_beam(case.beam)
    assert not model.free_flying and model.lumped_node.size == 0
    assert not case.flight.gravity and case.aero.wake == "prescribed"
    assert use_band(model)
    parts = set(demos.GLA_WARM_UP_PARTS)
    assert {"beam_dense", "beam_band", "aero", "coupling", "control"} == parts
    assert parts <= set(warmup.PARTS)


def _ordered(a: str, b: str) -> bool:
    """Whether ``a`` runs only after ``b`` has finished (directly or through other parts)."""
    todo, seen = list(warmup.AFTER.get(a, ())), set()
    while todo:
        p = todo.pop()
        if p == b:
            return True
        if p not in seen:
            seen.add(p)
            todo.extend(warmup.AFTER.get(p, ()))
    return False


@pytest.mark.parametrize("pair", [
    # measured from an empty cache (studies/benchmarks/results/coldstart_profile.json): the
    # quaternion step and *_co operators (free-flying beam and rotations), dxtv and hess
    # (interface and rotations), the moving-frame point kernels (beam_free, and the band kernel
    # without it: the demo's warm-up)
    ("beam_free", "rotations"), ("coupling", "rotations"), ("beam_free", "beam_band"),
    # the band kernel reuses beam_dense's element and nodal-load specialisations
    ("beam_dense", "beam_band")])
def test_parts_compiling_the_same_functions_never_run_together(pair):
    a, b = pair
    assert _ordered(a, b) or _ordered(b, a), pair


@pytest.mark.slow
def test_cold_quick_demo_compiles_nothing_after_its_warm_up(tmp_path):
    """From an empty kernel and model cache, ``aeroctrl demo --quick`` (its parallel warm-up of
    the demo's parts, then the demo in the main process) compiles no kernel in the main
    process: the parts hold every specialisation the demo calls. Minutes (a cold compile)."""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "numba"),
               AEROCTRL_CACHE=str(tmp_path / "models"))
    (tmp_path / "models").mkdir()
    out = subprocess.run([sys.executable, "-m", "aeroctrl.cli", "demo", "--quick", "--json",
                          "--out", str(tmp_path / "demo")], capture_output=True, text=True,
                         check=True, env=env)
    import json

    result = json.loads(out.stdout.strip().splitlines()[-1])
    assert result["compile"]["precompile"]["ran"]
    assert result["compile"]["in_process"]["kernels"] == 0, result["compile"]["in_process"]
