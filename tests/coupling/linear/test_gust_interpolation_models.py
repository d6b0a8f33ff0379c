"""The gust delay line's interpolation option in the coupled linear models
(``LinearSettings.gust_interpolation``): validation, what it leaves unchanged, and the wake
vertices' gust states of a model about a trim, which read the line at the trailing edge.

Bit-identity is asserted with ``numpy.array_equal`` (the option must not touch any other
block).  The wake gust states are checked against the exact gust each carried vertex left the
trailing edge with: their error is the line's interpolation error at the trailing-edge vertices
(the states copy those values row by row), so it is held to the closed-form bound of
:func:`aeroctrl.aero.linear_maps.delay_error_bound` there, within round-off.
"""

from __future__ import annotations

import numpy as np
import pytest

from aeroctrl import load_case
from aeroctrl.aero.linear_maps import delay_error_bound
from aeroctrl.coupling.linear.build import LinearSettings, build_linear
from aeroctrl.coupling.linear.coupled import physical_state_slices
from aeroctrl.errors import CaseError
from tests.cases import goland

SFW = "models/swept_flying_wing.toml"
SFW_COARSE = {"aero.chordwise_panels": 4, "aero.spanwise_panels": 4, "aero.wake_chords": 6.0,
              "flight.gravity": True}


def _dense(sys_) -> list[np.ndarray]:
    return [np.asarray(m.toarray() if hasattr(m, "toarray") else m)
            for m in (sys_.E, sys_.A, sys_.B, sys_.C, sys_.D)]


def test_settings_validation_and_artifact_key():
    """An unknown value is one line naming the key and the allowed values; the default is
    ``"linear"`` (eq 5.6) and leaves the settings' artifact key as it was before the option
    (no ``gust_interpolation`` entry), the cubic adds it when the model has gust states."""
    with pytest.raises(CaseError, match=r"^gust_interpolation = 'quintic': allowed values "
                                        r"are linear, cubic$"):
        LinearSettings(gust_interpolation="quintic")
    assert LinearSettings().gust_interpolation == "linear"
    assert LinearSettings().as_dict() == {"n_modes": 4, "reference": None, "gust": True,
                                          "flap_rate": "difference", "scheme": "zoh"}
    assert LinearSettings(gust_interpolation="cubic").as_dict()["gust_interpolation"] == "cubic"
    # without gust states the option changes nothing, so it is not part of the key
    assert (LinearSettings(gust=False, gust_interpolation="cubic").as_dict()
            == LinearSettings(gust=False).as_dict())


def test_the_option_leaves_the_rest_of_the_model_bit_identical():
    """Goland 6 x 12: without the gust input both options give bit-identical modal and
    physical models; with it, the physical model differs only in its gust block (one more lag
    state, the cubic's weights): every other row and column of ``E, A, B, C`` and all of ``D``
    are bit-identical."""
    case = goland()
    for gust in (False, True):
        lin = {k: build_linear(case, LinearSettings(n_modes=4, gust=gust, gust_interpolation=k))
               for k in ("linear", "cubic")}
        phys = {k: v.physical() for k, v in lin.items()}
        if not gust:
            for a, b in zip(_dense(phys["linear"]), _dense(phys["cubic"]), strict=True):
                assert np.array_equal(a, b)
            for a, b in zip(_dense(lin["linear"].modal()), _dense(lin["cubic"].modal()),
                            strict=True):
                assert np.array_equal(a, b)
            continue
        assert lin["cubic"].gust.n_states == lin["linear"].gust.n_states + 1
        kept = {}
        for k, v in lin.items():
            sl = physical_state_slices(v.lm, v.system.model, v.gust)["gust"]
            n = phys[k].n_states
            keep = np.r_[0:sl.start, sl.stop:n]
            e, a, b, c, d = _dense(phys[k])
            kept[k] = (e[np.ix_(keep, keep)], a[np.ix_(keep, keep)], b[keep], c[:, keep], d)
            assert not np.any(b[keep][:, -1])  # the gust input reaches the gust block only
        for a, b in zip(kept["linear"], kept["cubic"], strict=True):
            assert np.array_equal(a, b)


@pytest.fixture(scope="module")
def trimmed():
    case = load_case(SFW, SFW_COARSE)
    return {k: build_linear(case, LinearSettings(n_modes=4, gust=True, gust_interpolation=k))
            for k in ("linear", "cubic")}


def test_wake_gust_states_read_the_line_with_its_interpolation(trimmed):
    """The swept flying wing trimmed at 30 m/s (4 x 4, 6-chord wake): fed a sinusoidal gust
    ``w/V = sin(theta n)``, theta = 0.3, the gust each carried wake vertex holds against the
    exact gust at the trailing-edge vertex it left, at the step it left (``h[n+1] = P h[n] +
    T w_te(t_n)`` with the exact field), once the line and the wake have filled: at most the
    line's closed-form bound at the trailing-edge vertices (linear ``theta^2 f (1 - f) / 2``,
    cubic ``theta^4 |prod (x - x_i)| / 24``) and at least half of it (the bound is tight to
    O(theta), the samples come within ``cos(theta / 2)`` of the error's peak): the wake
    inherits the line's interpolation.  The cubic's error is below the linear's by more than
    40 (the two bounds' ratio there: 62; measured 62, 0.74 % against 0.012 % of the
    amplitude)."""
    theta, steps = 0.3, 120
    err = {}
    for kind, lin in trimmed.items():
        model = lin.physical(newmark_damping=0.0)
        wm = lin.wake_motion()
        nw = wm.n_states // 3
        shift = wm.shift.tocsr()[2::3, 2::3]
        feed = wm.feed.tocsr()[2::3, 2::3]  # (Nw, Kz): row 1 from the trailing-edge vertices
        te = np.unique(feed.indices)
        w = np.zeros((steps + 1, model.n_inputs))
        w[:, -1] = np.sin(theta * np.arange(steps + 1))
        _, x = model.simulate(w)
        h = x[:, -nw:]
        tau = lin.gust.delays
        h_exact = np.zeros_like(h)
        for n in range(steps):
            h_exact[n + 1] = shift @ h_exact[n] + feed @ np.sin(theta * (n - tau))
        start = lin.gust.n_states + nw // te.size + 2  # the line filled, then every wake row
        e = np.abs(h[start:] - h_exact[start:]).max()
        bound = delay_error_bound(theta, tau[te], kind).max()
        assert e <= bound + 1e-12, (kind, e, bound)
        assert e >= 0.5 * bound, (kind, e, bound)
        err[kind] = e
    assert err["cubic"] < err["linear"] / 40, err
