"""The swept flying wing's mirror symmetry at coarse lattices: an antisymmetrically ganged
surface pair (the case file's ``inner`` aileron) moves no symmetric output, the symmetric pair
(``outer``, the elevator) no antisymmetric one.

The finding: at 2 x 4 panels the aileron's impulse moved the pitch rate by 3.5 % of the roll
rate's peak (the elevator the roll rate by 0.29 % of the pitch rate's) in the linear model and
1.6 % on the nonlinear plant, round-off at 4 x 8.  The lattice, the flap vertex selection and
its hinge axes, and the mirrored beam's nodes are mirror-symmetric at both; the asymmetry was
the beam's lumped masses: each is put at the member node nearest its span fraction, and at 2 x
4 (five nodes per member) the 10 % span masses of the case file both land on the root node,
which the two members share.  The port mass's offset, given in its member's material frame
("aft on the mirrored member"), was applied in the root node's frame, which is the starboard
member's: the port mass sat forward and to starboard, the pair symmetric under a half turn
about z instead of the mirror, a product of inertia ``J_xy`` that couples roll and pitch.  The
model now rotates a lumped mass's offset and inertia from its own member's material frame to
the frame of the node that carries it (:func:`aeroctrl.beam.model.build_beam`).

Cases: ``models/swept_flying_wing.toml`` at 2 x 4 and 4 x 8 panels per side, 2-chord wake,
45 m/s, untrimmed (undeformed reference, no gravity) as tests/workflows/test_free_flight_rate.py
(each model built without the cache in about a second).
"""

from __future__ import annotations

import tomllib

import numpy as np
import pytest

from aeroctrl import load_case
from aeroctrl.beam.model import Loads
from aeroctrl.beam.rigid import mass_properties
from aeroctrl.beam.rotations import crv2rot
from aeroctrl.beam.static import solve_static
from aeroctrl.coupling import LinearSettings, build_linear
from aeroctrl.coupling.model import build_aeroelastic
from aeroctrl.io import SOURCE_ROOT
from aeroctrl.workflows import free_flight as ff
from tests.workflows.test_free_flight_rate import (
    test_aileron_and_elevator_columns_follow_the_mirror_symmetry as mirror_check,
)

MIRROR = np.array([1.0, -1.0, 1.0])  # y -> -y of a polar vector


def _case(panels: tuple[int, int], beam: dict | None = None):
    raw = tomllib.loads((SOURCE_ROOT / "models" / "swept_flying_wing.toml").read_text())
    raw["aero"].update({"chordwise_panels": panels[0], "spanwise_panels": panels[1],
                        "wake_chords": 2.0})
    raw["beam"].update(beam or {})
    raw["flight"]["velocity"] = 45.0
    return load_case(raw)


@pytest.fixture(scope="module", params=[(2, 4), (4, 8)], ids=["2x4", "4x8"])
def linear(request):
    return build_linear(_case(request.param), LinearSettings(n_modes=4, gust=False))


def test_lattice_and_flap_columns_are_mirror_images(linear):
    """The mirrored lattice is its own mirror image exactly (built from ``|eta|``), and the
    linearised interface's flap columns ``d zeta / d beta`` (m per rad) are exactly
    antisymmetric (``inner``) and symmetric (``outer``) under the mirror: the other part is
    below 1e-15 of the column (round-off of the hinge axes' gradients)."""
    lat = linear.system.lattice
    sf = lat.surfaces[0]
    grid = np.asarray(lat.vertices)[:sf.vertices].reshape(sf.m + 1, sf.n + 1, 3)
    assert np.array_equal(grid[:, ::-1] * MIRROR, grid)
    li = linear.interface
    for j, name in enumerate(li.flap_names):
        col = np.asarray(li.zeta_flap)[:, j].reshape(-1, 3)[:sf.vertices]
        col = col.reshape(sf.m + 1, sf.n + 1, 3)
        image = col[:, ::-1] * MIRROR
        odd = {"inner": 1.0, "outer": -1.0}[name]  # the part that must vanish: col + odd image
        assert np.abs(col).max() > 0.1
        assert np.abs(col + odd * image).max() < 1e-15 * np.abs(col).max(), name


def test_mass_distribution_is_mirror_symmetric(linear):
    """The free-flying beam's rigid-body inertia about the A origin has no mirror-odd part:
    ``J_xy = J_yz = 0`` and no ``y`` first moment, to 1e-12 of ``J_yy`` and of ``m c_x``
    (round-off of sums over the nodes), and the two lumped masses' centres (node position plus
    the node frame's ``C_AN`` times the offset) are mirror images to 1e-14 m.  Before the fix
    ``J_xy`` was 0.26 kg m^2 at 2 x 4, 2.3e-3 of ``J_yy`` (the two 40 kg masses 0.1 m off the
    shared root node on a half-turn pattern, ``m d^2 sin 2 Lambda``; the first moment ``m c_x``
    107.1 instead of 114.6 kg m)."""
    model = linear.system.model
    rb = mass_properties(model)
    j = rb.inertia
    assert abs(j[0, 1]) < 1e-12 * j[1, 1] and abs(j[1, 2]) < 1e-12 * j[1, 1], j
    assert abs(rb.first_moment[1]) < 1e-12 * abs(rb.first_moment[0]), rb.first_moment
    # the case file's two lumped masses sit at mirror images of each other in A
    pos = [np.asarray(model.positions[n]) + crv2rot(np.ascontiguousarray(model.crv[n])) @ cg
           for n, cg in zip(model.lumped_node, model.lumped_cg, strict=True)]
    assert len(pos) == 2
    assert np.allclose(pos[1], pos[0] * MIRROR, rtol=0.0, atol=1e-14), pos


def test_aileron_moves_no_symmetric_output_and_elevator_no_antisymmetric(linear):
    """Impulse responses (40 samples) of the linear free-flying model: each surface pair's
    outputs of the other parity stay below 1e-6 of the moved outputs' peak -- the check of
    tests/workflows/test_free_flight_rate.py, here at 2 x 4 too (measured 9e-9 at 2 x 4 after
    the fix; before it 3.5e-2, aileron -> pitch rate, and 2.9e-3, elevator -> roll rate)."""
    mirror_check((linear.case, ff.full_model(linear.case, cache=False)))


def test_static_beam_mirror_asymmetry_of_each_stiffness_quadrature_is_bounded():
    """Symmetric tip forces (100 N up at both tips, no gravity) on the 4 x 8 model's beam: with
    the full stiffness quadrature the static solution is its own mirror image to 1e-8 of the
    deflection (measured 1.1e-9); with the case's reduced quadrature (npe - 1 Gauss points)
    within 1e-5 of it (measured 1.2e-6, a characterisation of the reduced quadrature, not
    asserted as a lower bound; 2-node elements 3.8e-5).  This is the
    trimmed reference's mirror asymmetry (1.8e-7 m at a 71 mm tip deflection, 7e-9 m with the
    full quadrature) behind the aileron's symmetric response at trim, 1.3e-5 of the roll rate
    in the linear model and on the plant alike (studies/sfw_small_signal_anti.py); the
    solver's tolerance does not change it (1e-12: the same to all digits)."""
    errs = {}
    for quad in ("reduced", "full"):
        model = build_aeroelastic(_case((4, 8), {"stiffness_quadrature": quad})).model
        s0, s1 = model.member_nodes
        f = np.zeros((model.n_nodes, 6))
        f[s0[-1], 2] = f[s1[-1], 2] = 100.0
        st = solve_static(model, Loads(f, np.zeros_like(f)), gravity=False)
        p, p0 = np.asarray(st.positions), np.asarray(model.positions)
        errs[quad] = (np.abs(p[s1] * MIRROR - p[s0]).max() / np.abs(p - p0).max())
    assert errs["full"] < 1e-8 and errs["reduced"] < 1e-5, errs
