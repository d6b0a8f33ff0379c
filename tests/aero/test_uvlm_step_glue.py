"""The UVLM step's glue shortcuts give the arrays of the code they replace, bit for bit.

* ``convect_wake`` fills the velocity array with zeros only where no wake vertex moves (the
  vertices convected are a leading run, the rest set to zero) instead of zeroing all of it
  first: the convected wake and circulation equal those of a frozen copy of the former code
  exactly, with the wake fully formed and filling up, for the compiled and the numpy gust
  field.
* ``_run_or_index``: an index run becomes the slice of the same elements, anything else stays
  the array.

Case: the coarse Goland GLA wing of the plant tests (M = 6, N = 8, 5-chord wake) in its
steady state (every wake row formed) and 3 steps after an impulsive start, with a '1 - cos'
gust centred on the wake so that the vertical velocity is non-zero and varies.  Equality is
the tolerance: the same operations.
"""

from __future__ import annotations

import copy
from dataclasses import replace

import numpy as np

from aeroctrl import load_case
from aeroctrl.aero.gusts import Atmosphere, one_minus_cos
from aeroctrl.aero.uvlm import _run_or_index, uvlm_from_case

CASE = "models/goland_gla.toml"
COARSE = {"aero.chordwise_panels": 6, "aero.spanwise_panels": 8, "aero.wake_chords": 5.0}


def numpy_convect_wake(uv, state):
    """``UVLM.convect_wake`` as it was (frozen copy)."""
    s = uv.settings
    new_rows = min(state.wake_rows + 1, s.wake_rows)
    idx = uv._shift.moved(new_rows)
    vel = np.zeros_like(state.wake)
    m = idx.size
    if m and idx[-1] == m - 1:
        pts = state.wake[:m]
        vel[:m] = uv.atmosphere(pts, state.time)
    else:
        pts = state.wake[idx]
        vel[idx] = uv.atmosphere(pts, state.time)
    if s.free_wake:
        vel[idx] += uv._induced_all(pts, state, s.wake_core)
    wake, wg = uv._shift(state.wake, vel, s.time_step, state.wake_gamma,
                         state.gamma[uv.te_rings], new_rows)
    return wake, wg, new_rows


def test_convect_wake_equals_the_former_code():
    uv, _ = uvlm_from_case(load_case(CASE, COARSE))
    st = uv.steady()
    start = uv.initial_state(st.zeta, st.zeta_dot)
    for _ in range(3):
        start, _ = uv.step(start, st.zeta, st.zeta_dot)
    assert st.wake_rows == uv.settings.wake_rows and 0 < start.wake_rows < st.wake_rows
    for state in (replace(st, time=0.05), replace(start, time=0.05)):
        # the gust's middle (xi = front + V t - x = L / 2) at the formed wake's median x
        formed = state.wake[uv.wake_vertex_row <= state.wake_rows]
        front = (float(np.median(formed[:, 0])) - uv.atmosphere.speed * state.time + 2.0)
        gusty = uv.atmosphere.with_gusts([one_minus_cos(17.07, 4.0, front=front)])
        assert np.ptp(gusty(formed, state.time)[:, 2]) > 1.0  # m/s: the gust is in the wake
        for compiled in (True, False):
            a = Atmosphere(gusty.speed, gusty.gusts)
            if not compiled:
                object.__setattr__(a, "_compiled", None)
            u = copy.copy(uv)
            u.atmosphere = a
            w1, g1, r1 = u.convect_wake(state)
            w2, g2, r2 = numpy_convect_wake(u, state)
            assert r1 == r2 and np.array_equal(w1, w2) and np.array_equal(g1, g2)


def test_run_or_index():
    assert _run_or_index(np.arange(4, 9)) == slice(4, 9)
    idx = np.array([4, 5, 7])
    assert np.array_equal(_run_or_index(idx), idx)
    assert np.array_equal(_run_or_index(np.array([3, 2, 1])), [3, 2, 1])
    assert _run_or_index(np.zeros(0, dtype=int)).size == 0
    x = np.arange(30.0).reshape(10, 3)
    for idx in (np.arange(2, 7), np.array([1, 4, 5])):
        assert np.array_equal(x[_run_or_index(idx)], x[idx])
