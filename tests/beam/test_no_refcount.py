"""The beam kernels compiled without reference counting (``aeroctrl.beam.points.NO_REFCOUNT``:
``elastic_point_into``, ``inertial_point_fixed_into``, the applied-load kernel
``aeroctrl.beam.elements._node_load``, the frame-at-rest element kernel ``_element_fixed``, the
band scatter ``aeroctrl.beam.scatter._band_elements_into`` / ``_band_loads_into``, the Newmark
correction and the band LU and solves of ``aeroctrl.beam.band_newton``) allocate nothing.

Such a kernel borrows its arrays; an array created in a function it calls would never be
freed, and, from an empty cache, such a callee fails to type when it is first compiled there.
Both are checked in a fresh interpreter with ``NUMBA_NRT_STATS=1`` (the runtime counts its
allocations and frees) and an empty temporary ``NUMBA_CACHE_DIR``:

* ``nodal_terms`` with applied loads and the Jacobian is the first compiled call of the
  process (it compiles the load kernel and its callees first);
* over N = 200 calls of each caller of these kernels -- the dense nodal kernels (with and
  without lumped masses, always with the rigid-body rows), the element drivers (fixed and
  moving frame), the band system kernel and the compiled Newmark-Newton loop -- the number of
  live allocations (allocations minus frees, results released after each call) does not
  grow.  A leak in a point or load kernel grows it by at least one per call (the old load
  kernel: two per loaded node), so the bound, growth < N, is an exact test of "no leak per
  call" and does not depend on floating point or iteration counts.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

N_CALLS = 200

_SCRIPT = textwrap.dedent("""
    import json
    import sys

    import numpy as np
    from numba.core.runtime import rtsys

    from aeroctrl.beam.elements import nodal_terms

    def _all_callers():
        from aeroctrl.beam import build_beam
        from aeroctrl.beam import dynamic as D
        from aeroctrl.beam.assembly import band_system, evaluate
        from aeroctrl.beam.model import Loads
        from aeroctrl.case import parse_beam

        spec = {"start": [0.0, 0.0, 0.0], "end": [2.0, 1.0, 0.5], "normal": [0.0, 0.0, 1.0],
                "elements": 8, "nodes_per_element": 3, "EA": 1e7, "GA": 1e7, "GJ": 1e4,
                "EI2": 2e4, "EI3": 4e4, "mass_per_length": 1.0, "I1": 0.1,
                "boundary": "clamped",
                "lumped_masses": [{"mass": 0.5, "span_fraction": 0.5,
                                   "offset": [0.0, 0.05, 0.0]}]}
        model = build_beam(parse_beam(spec, "cantilever"), gravity=9.81)
        m = model.n_nodes
        fol = np.zeros((m, 6))
        fol[1:, 2] = -50.0
        fol[1:, 4] = 5.0
        dd = np.zeros((m, 6))
        dd[1:, 1] = 7.0
        dd[1:, 3] = 0.5
        loads = Loads(dd, fol)
        st = D.initial_accelerations(model, D.BeamState.reference(model), loads)
        args = (st.positions, st.crv, st.velocities, st.crv_rates, st.accelerations,
                st.crv_accelerations)
        g = np.array([0.0, 0.0, -9.81])
        om = np.array([0.1, -0.2, 0.3, 0.05, 0.02, -0.04])

        cases = {
            "dense fixed frame (element driver, nodal loads + lumped)":
                lambda: evaluate(model, *args, np.zeros(6), np.zeros(6), g, loads, 2),
            "dense moving frame (element driver, nodal loads + lumped)":
                lambda: evaluate(model, *args, om, 0.5 * om, g, loads, 2),
            "dense static (nodal loads, no lumped)":
                lambda: evaluate(model, *args, np.zeros(6), np.zeros(6), g, loads, 0),
            "band system":
                lambda: band_system(model, *args, g, loads, 2, 1e-6, 1e-3, 1.0),
            "band Newmark-Newton loop":
                lambda: D.step_with_report(model, st, 1e-3, loads),
        }
        assert D.use_band(model) and not model.free_flying and D.COMPILED_NEWTON
        return cases

    N = int(sys.argv[1])
    nn = 5
    z = np.zeros((nn, 3))
    crv = np.zeros((nn, 3))
    crv[:, 1] = 0.1
    pos = np.zeros((nn, 3))
    pos[:, 0] = np.linspace(0.0, 2.0, nn)
    dead = np.zeros((nn, 6))
    follower = np.zeros((nn, 6))
    dead[1:, 2] = 10.0
    dead[1:, 4] = 1.0
    follower[1:, 0] = 3.0
    follower[1:, 5] = 2.0
    no_lumped = (np.zeros(0, np.int64), np.zeros(0), np.zeros((0, 3)), np.zeros((0, 3, 3)))
    beta = np.zeros(6)
    first = nodal_terms(pos, crv, z, z, z, z, beta, beta, np.zeros(3), *no_lumped, dead,
                        follower, 2, True)
    out = {"first_kn_norm": float(np.abs(first[1]).sum())}
    del first
    cases = {
        "nodal loads (dense, rigid-body rows)":
            lambda: nodal_terms(pos, crv, z, z, z, z, beta, beta, np.zeros(3), *no_lumped,
                                dead, follower, 2, True),
    }
    if sys.argv[2] == "all":
        cases.update(_all_callers())
    for name, fn in cases.items():
        fn()  # compile / load
        a0, f0 = rtsys.get_allocation_stats()[:2]
        for _ in range(N):
            fn()
        a1, f1 = rtsys.get_allocation_stats()[:2]
        out[name] = {"allocations": a1 - a0, "growth": (a1 - f1) - (a0 - f0)}
    print(json.dumps(out))

""")


def _run(tmp_path: Path, which: str) -> dict:
    """The script in a fresh interpreter with the runtime's counters on and an empty cache."""
    env = dict(os.environ)
    env["NUMBA_NRT_STATS"] = "1"
    env["NUMBA_CACHE_DIR"] = str(tmp_path / "numba")
    proc = subprocess.run([sys.executable, "-c", _SCRIPT, str(N_CALLS), which], env=env,
                          capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert out.pop("first_kn_norm") > 0.0  # the load stiffness was computed
    for name, stats in out.items():
        assert stats["allocations"] > 0, name  # the counters are on (each call allocates)
        assert stats["growth"] < N_CALLS, (name, stats)
    return out


def test_loaded_node_jacobian_compiles_first_and_does_not_leak(tmp_path: Path):
    """The dense nodal kernel with loads and the Jacobian as the first compiled call of a fresh
    interpreter (empty cache), then N calls: no growth of the live allocations (the old load
    kernel: 2 x 4 loaded nodes x N)."""
    assert len(_run(tmp_path, "nodal")) == 1


@pytest.mark.slow  # compiles the whole beam from an empty cache: 1.5-2.5 min at load 4
def test_every_caller_of_the_no_refcount_kernels_does_not_leak(tmp_path: Path):
    """Also the element drivers (fixed and moving frame), the lumped-mass nodal kernel, the
    band system kernel and the compiled Newmark-Newton loop: no growth over N calls each."""
    assert len(_run(tmp_path, "all")) == 6
