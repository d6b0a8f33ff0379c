"""The band system kernel's layout (aeroctrl.beam.scatter.system_band): it assembles into a
Fortran-ordered view of the band, the layout of the compiled Newton loop's matrix
(aeroctrl.beam.band_newton.newton_band), so that the two calls compile one specialisation of
``system_band_into`` and its callees, and returns the band in C order as a fresh array, as
before (LAPACK's ``overwrite_ab`` then still leaves the caller's matrix alone)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import lapack

from aeroctrl.beam import build_beam
from aeroctrl.beam.assembly import band_system
from aeroctrl.beam.model import BeamState, Loads
from aeroctrl.case import parse_beam


def _model():
    spec = {"start": [0.0, 0.0, 0.0], "end": [2.0, 1.0, 0.5], "normal": [0.0, 0.0, 1.0],
            "elements": 8, "nodes_per_element": 3, "EA": 1e7, "GA": 1e7, "GJ": 1e4,
            "EI2": 2e4, "EI3": 4e4, "mass_per_length": 1.0, "I1": 0.1,
            "tip_force": [0.0, 0.0, -5.0]}
    return build_beam(parse_beam(spec, "band_layout"))


def test_band_system_returns_a_c_ordered_matrix_of_its_own():
    """The returned band is C-contiguous and writable, and a factorisation that overwrites
    its input (as the static and dynamic solvers call it) leaves it unchanged: LAPACK gets a
    copy, as it did before the kernel assembled through a Fortran-ordered view."""
    model = _model()
    st = BeamState.reference(model)
    z = np.zeros_like(st.positions)
    loads = Loads.zeros(model.n_nodes)
    r, ab = band_system(model, st.positions, st.crv, z, z, z, z, np.zeros(3), loads, 0,
                        1.0, 0.0, 0.0)
    assert model.kl > 0 and ab.shape == (2 * model.kl + model.ku + 1, model.n_dof)
    assert ab.flags.c_contiguous and ab.flags.writeable and np.abs(ab).max() > 0.0
    before = ab.copy()
    lapack.dgbtrf(ab, model.kl, model.ku, overwrite_ab=True)
    assert np.array_equal(ab, before)
    r2, ab2 = band_system(model, st.positions, st.crv, z, z, z, z, np.zeros(3), loads, 0,
                          1.0, 0.0, 0.0, want_jac=False)
    assert np.array_equal(r2, r) and ab2.shape == (1, 1)


@pytest.mark.slow
def test_band_part_compiles_one_band_system_specialisation(tmp_path):
    """From an empty cache (a kernel loaded from the cache does not load its callees, so only a
    cold run shows them), the ``beam_band`` warm-up part -- the static solve through
    ``system_band``, the modified Newton step through ``newton_band`` -- compiles one
    specialisation each of ``system_band_into`` and the two kernels it calls, with the band
    Fortran-ordered (before: a C- and an F-ordered one, ~5 s of compile CPU more). A fresh
    interpreter: about 50 s of compilation."""
    from tests.test_warmup import cold_part_signatures

    sigs = cold_part_signatures("beam_band", tmp_path)
    for name in ("system_band_into", "_band_elements_into", "_band_loads_into"):
        found = sigs[f"aeroctrl.beam.scatter.{name}"]
        assert len(found) == 1, (name, found)
        assert "Array(float64, 2, 'F'" in found[0], (name, found)
