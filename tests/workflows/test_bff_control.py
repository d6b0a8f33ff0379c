"""Body-freedom-flutter suppression of the free-flying swept flying wing
(:mod:`aeroctrl.workflows.free_flight`): LQR on a balanced ROM of the elevator channel, checked
on the full-order free-flying linear model (closed-loop eigenvalues) and on the nonlinear
free-flying plant (a perturbation that grows open loop decays closed loop).

Case: ``models/swept_flying_wing.toml`` at 4 x 8 panels per side, 6-chord wake, 42 m/s, above
the 4 x 8 open-loop BFF speed (39.0 m/s untrimmed, 8-chord wake, ``studies/sfw_bff_linear.py``;
at this 6-chord wake the BFF root is already +2.44 1/s at 42 m/s), untrimmed and
undeformed without gravity, no Newmark damping.  The full-order model is built here, not
cached (about a second; nothing is written into the source tree).
"""

from __future__ import annotations

import tomllib
import warnings

import numpy as np
import pytest
import scipy.linalg as sla

from aeroctrl import load_case
from aeroctrl.io import SOURCE_ROOT
from aeroctrl.workflows import free_flight as ff

V = 42.0  # m/s
ORDER = 60
FLAP_MAX = np.radians(10.0)


@pytest.fixture(scope="module")
def case():
    raw = tomllib.loads((SOURCE_ROOT / "models" / "swept_flying_wing.toml").read_text())
    raw["aero"].update({"chordwise_panels": 4, "spanwise_panels": 8, "wake_chords": 6.0})
    raw["flight"]["velocity"] = V
    return load_case(raw)


@pytest.fixture(scope="module")
def chain(case):
    dm = ff.design_model(ff.full_model(case, cache=False))
    hid = ff.drop_hidden(dm)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the ROM's "unstable poles kept exactly" notice
        design = ff.Design.of(hid.model, ORDER, FLAP_MAX)
    return dm, hid, design


def _s(z, dt):
    z = z[np.abs(z) > 1e-12]
    return np.log(z.astype(complex)) / dt


def test_open_loop_is_unstable_and_lqr_on_the_rom_stabilises_the_full_model(chain):
    """At 42 m/s the full-order model's BFF root (3.02 Hz: the short period merged with the
    first symmetric bending) is unstable (Re s = 2.44 1/s, bound > 1), and so is a symmetric
    33.5 Hz root (Re s = 0.57 1/s).  The ROM keeps both exactly (4 unstable poles of
    ``ORDER``).  The LQR + Kalman filter designed on the ROM, closed on the full-order model
    without the removed hidden modes: every root below 60 Hz has Re s < -0.1 1/s (margin
    against the unit circle: ``|z| < exp(-0.1 dt) = 0.9993``; measured -0.328 1/s, a 53 Hz
    beam mode; the least damped root at 1-12 Hz -1.04 1/s at 10.5 Hz, damping ratio 0.016),
    none is outside the unit circle (the undamped beam modes near Nyquist stay on it to
    round-off, 1e-9).  On the whole full-order model the only roots with Re s > 1e-3 1/s are
    the removed ones the elevator cannot reach -- the antisymmetric 34.6 Hz flutter root (Re s
    = 0.53 1/s) -- to 1e-6 relative (measured 4e-11): feedback through a symmetric input
    leaves it where it is."""
    dm, hid, design = chain
    dt = dm.time_step_seconds
    bff = ff.bff_root(_s(sla.eigvals(np.asarray(dm.A)), dt))
    assert bff.real > 1.0 and 2.5 < bff.imag / (2 * np.pi) < 4.0
    assert design.rom_unstable == 4 and design.rom.n_states == ORDER
    z = sla.eigvals(ff.closed_loop_matrix(hid.model, design.compensator))
    s = _s(z, dt)
    low = np.abs(s.imag) < 2 * np.pi * 60
    assert s[low].real.max() < -0.1, s[low][np.argmax(s[low].real)]
    assert np.abs(z).max() < 1.0 + 1e-9
    s_full = _s(sla.eigvals(ff.closed_loop_matrix(dm, design.compensator)), dt)
    bad = s_full[s_full.real > 1e-3]
    removed = _s(hid.removed, dt)
    removed = removed[removed.real > 1e-3]
    assert bad.size == removed.size == 2
    for x in bad:
        assert np.min(np.abs(removed - x)) < 1e-6 * abs(x)
    assert 34.0 < abs(bad[0].imag) / (2 * np.pi) < 35.0


def test_drop_hidden_keeps_the_transfer_function(chain):
    """The model without the removed unit-circle modes has the full model's impulse response
    (300 samples, 2 s, through the growing BFF) to 1e-8 of each output's peak (measured
    1.5e-11: the Sylvester decoupling is exact up to round-off)."""
    dm, hid, _ = chain
    u = np.zeros((300, 1))
    u[0] = 1.0
    y_full, _ = dm.simulate(u)
    y_kept, _ = hid.model.simulate(u)
    err = np.abs(y_full - y_kept).max(axis=0) / np.abs(y_full).max(axis=0)
    assert np.all(err < 1e-8), err


STEPS = 146  # 1.0 s at dt = 6.85 ms: three BFF periods
PULSE = (np.radians(0.5), 5)  # elevator pulse: rad, samples


def test_nonlinear_plant_open_loop_grows_closed_loop_decays(case, chain):
    """On the nonlinear free-flying plant, after a 0.5 deg elevator pulse of 5 samples: open
    loop the pitch rate grows at the linear model's BFF rate, 2.438 1/s, within 3 % (peaks of
    |q| after 0.4 s; measured 2.454 1/s, +0.6 %, the rest the decaying roots and the plant's
    nonlinearity at the run's 0.72 rad/s); with the LQR (through its Kalman filter on pitch
    rate and root bending strain) it decays (fitted rate < -0.5 1/s, measured -0.95), its last
    quarter second stays below 5 % of the open loop's (measured 2.2 %) and below 50 % of its
    own peak (measured 31 %), and the elevator stays within its 10 deg limit, which it reaches
    (measured peak 10.0 deg).  On the earlier fitted geometry (BFF 5.87 Hz) the same design
    decayed at -4.76 1/s (bounds -2 1/s, 1 %, 10 %) without reaching the limit (3.95 deg): the
    design's weights are unchanged, the slower 3 Hz BFF saturates it."""
    dm, _, design = chain
    bff = ff.bff_root(_s(sla.eigvals(np.asarray(dm.A)), dm.time_step_seconds))
    open_ = ff.fly(case, STEPS, None, PULSE)
    closed = ff.fly(case, STEPS, design.lqr, PULSE, "LQR")
    q_o, q_c = np.abs(open_.output("pitch_rate")), np.abs(closed.output("pitch_rate"))
    growth = ff.growth_rate(open_.t, q_o, 0.4)
    assert abs(growth / bff.real - 1.0) < 0.03, (growth, bff)
    assert ff.growth_rate(closed.t, q_c, 0.1) < -0.5
    n = STEPS // 4
    assert q_c[-n:].max() < 0.05 * q_o[-n:].max()
    assert q_c[-n:].max() < 0.5 * q_c.max()
    assert np.abs(closed.flap).max() <= FLAP_MAX + 1e-12


def test_mpc_holds_the_bff_where_the_saturated_lqr_loses_it(case, chain):
    """The same design bounded at 2 deg, after a 2 deg elevator pulse: the MPC (``fast``, H =
    20) keeps the elevator within 2 deg (to 1e-12 rad, round-off of the bound), saturates on
    part of the run (measured 45 % of the steps) and the pitch rate decays (fitted rate < -0.3
    1/s, measured -0.68; last quarter second below 30 % of its peak, measured 15 %; on the
    earlier fitted geometry -4.69 1/s and 4 %, bounds -2 1/s and 10 %).  (The saturated LQR
    diverged here on that geometry: ``studies/sfw_bff_control.py``.)"""
    _, _, design = chain
    limit = np.radians(2.0)
    run = ff.fly(case, STEPS, design.with_limit(limit).mpc, (limit, 5), "MPC, 2 deg")
    assert run.failure is None
    q = np.abs(run.output("pitch_rate"))
    after = np.abs(run.flap[6:])
    assert after.max() <= limit + 1e-12
    assert np.mean(after >= limit * (1 - 1e-9)) > 0.05  # the bound is active
    assert ff.growth_rate(run.t, q, 0.1) < -0.3
    assert q[-(STEPS // 4):].max() < 0.3 * q.max()
