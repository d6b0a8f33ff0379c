"""Gust-load alleviation of the free-flying swept flying wing about its level-flight trim
(:mod:`aeroctrl.workflows.free_flight_gla`): the ROM keeps the phugoid exactly, the LQR on the
ROM holds the full-order linear model, and on the nonlinear free-flying plant started at the
trim the LQR and the MPC cut the peak root bending of a '1 - cos' gust while holding the load
factor and the pitch attitude near the trim; at small amplitude the nonlinear closed loop is
the linear full-order one.

Case: ``models/swept_flying_wing.toml`` at 4 x 8 panels per side with a 2-chord wake (879
states, as the study; a 6-chord wake has 1951), 30 m/s, gravity, trimmed with thrust, inner
pair ganged symmetrically (``GLA_OVERRIDES``), ROM order 60 (16 poles kept exactly), |flap| <=
5 deg.  Gust: 10 m, front at the reference line 0.1 s after the start.  The full-order model
is built here, not cached.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from aeroctrl.aero.gusts import one_minus_cos
from aeroctrl.coupling import build_aeroelastic
from aeroctrl.coupling.trim import solve_trim
from aeroctrl.rom.core import RomWarning
from aeroctrl.workflows import free_flight as ff
from aeroctrl.workflows import free_flight_gla as fg

V = 30.0  # m/s
ORDER = 60
FLAP_MAX = np.radians(5.0)
STEPS = 120  # 1.15 s at dt = 9.58 ms: the gust (0.1 s delay + 0.33 s) and the response peaks


@pytest.fixture(scope="module")
def chain():
    case = fg.gla_case(V, (4, 8), 2.0)
    full = fg.full_model(case, cache=False)
    dm = fg.design_model(full)
    hid = fg.design_reduction_input(dm)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RomWarning)  # "unstable poles kept exactly"
        design = fg.GlaDesign.of(hid.model, ORDER, FLAP_MAX)
    trim = solve_trim(build_aeroelastic(case, gravity=True))
    return case, full, dm, hid, design, trim


def _s(z, dt):
    z = z[np.abs(z) > 1e-12]
    return np.log(z.astype(complex)) / dt


def _gust(case, full, wv):
    x_ref = float(full.gust_reference)
    gust = one_minus_cos(wv * V, 10.0, front=x_ref, delay=0.1, speed=V)
    return gust, x_ref, fg.gust_history(case, gust, STEPS, x_ref)


def test_rom_keeps_the_phugoid_exactly_and_the_hidden_spiral_is_removed(chain):
    """The full model's poles near the unit circle below 1 Hz (``|z| >= 1 - 1e-4``) are the
    phugoid (0.068 Hz, Re s = -0.0038 1/s), the neutral heading and the unstable spiral (Re s
    = +0.0210 1/s).  The last two are lateral: the symmetric inputs do not reach them, and
    they are among the removed hidden poles (to 1e-9 in z: the same eigenvalue; measured 5e-15,
    round-off); the ROM keeps the phugoid exactly (a Schur block of the kept model: its poles
    equal the full model's to 1e-9 in z, measured 3e-15)."""
    _, _, dm, hid, design, _ = chain
    dt = dm.time_step_seconds
    full = fg.rigid_poles(dm.A, dt)
    rom = fg.rigid_poles(design.rom.A, dt)
    s_full = _s(full, dt)
    assert full.size == 4, s_full
    osc = full[np.abs(full.imag) > 1e-9]
    assert osc.size == 2 and 0.05 < abs(_s(osc, dt)[0].imag) / (2 * np.pi) < 0.1
    assert rom.size == 2
    for x in rom:
        assert np.min(np.abs(osc - x)) < 1e-9
    lateral = full[np.abs(full.imag) <= 1e-9]
    assert _s(lateral, dt).real.max() > 0.01  # the spiral is unstable
    for x in lateral:
        assert np.min(np.abs(hid.removed - x)) < 1e-9


def test_lqr_on_the_rom_holds_the_full_order_model(chain):
    """The LQR + Kalman filter designed on the ROM, closed on the full-order linear model
    (unsaturated): below 30 Hz every root but those of the removed poles (the spiral, the
    hidden antisymmetric flutter root at 30.3 Hz, Re s = +0.104 1/s, which the symmetric flaps
    cannot move) has Re s < -1e-3 1/s (measured max -0.020 1/s at 20.3 Hz); above 30 Hz the
    undamped beam modes near Nyquist that the design left out (residue < 1e-5) stay near the
    circle: Re s < 1e-3 1/s (a growth of 0.1 % over the 1.15 s runs at worst), measured
    -2.6e-4 1/s at 47.2 Hz, stable (on the earlier fitted geometry, at ROM order 40, one of
    them was pushed out to +0.0047 1/s: spillover)."""
    _, _, dm, hid, design, _ = chain
    roots = fg.closed_loop_roots(dm, hid, design)
    rest = roots["rest"]
    low = np.abs(rest.imag) < 2 * np.pi * 30
    assert rest[low].real.max() < -1e-3, rest[low][np.argmax(rest[low].real)]
    assert rest[~low].real.max() < 1e-3, rest[~low][np.argmax(rest[~low].real)]


def test_gla_on_the_nonlinear_plant(chain):
    """A gust of ``w/V = 1e-2`` (0.3 m/s) on the nonlinear plant from the trim: the LQR cuts the
    peak root bending strain by more than 25 % (measured 57 %: 2.96e-3 -> 1.28e-3) and the MPC
    with gust preview by more than 45 % (measured 91 %, 2.79e-4); both keep the peak
    load-factor deviation below the open loop's (0.182; measured 0.070 and 0.014) and the peak
    pitch attitude below 40 % of it (0.96 deg; measured 36 % and 24 %; the bound was 30 % on
    the earlier fitted geometry, where the LQR measured 23 %: the design's weights are the
    same, the aircraft is not), with the flaps within their 5 deg (to 1e-12 rad, the bound's
    round-off; measured peaks 1.70 and 0.89 deg)."""
    case, full, _, _, design, trim = chain
    gust, x_ref, _ = _gust(case, full, 1e-2)
    runs = {k: fg.fly_gust(case, trim, gust, STEPS, x_ref, law, k, FLAP_MAX)
            for k, law in (("open", None), ("LQR", design.lqr), ("MPC", design.mpc))}
    p = {k: fg.peaks(r) for k, r in runs.items()}
    assert all(r.failure is None for r in runs.values())
    for k, relief in (("LQR", 0.25), ("MPC", 0.45)):
        assert p[k]["root_bending_strain"] < (1 - relief) * p["open"]["root_bending_strain"], p
        assert p[k]["load_factor"] < p["open"]["load_factor"], p
        assert p[k]["attitude_y"] < 0.4 * p["open"]["attitude_y"], p
        assert np.abs(runs[k].flaps).max() <= FLAP_MAX + 1e-12


def test_linear_closed_loop_is_the_nonlinear_one_at_small_amplitude(chain):
    """A gust of ``w/V = 1e-3`` with the MPC (gust preview) and with the LQR: the nonlinear
    closed loop's root bending strain, load factor and pitch attitude equal the linear
    full-order closed loop's within 1 % of the linear open loop's peak (measured 0.07-0.15 %;
    of the closed loop's own, smaller peaks 0.2-1.8 %; on the earlier fitted geometry 0.15-0.23
    % and 0.3-1.4 %).  The plant and the model share the trim, the lattice and the timing;
    what is left is the additive small-signal remainder of the open loop (on the earlier
    geometry 0.5-0.6 % of its peak at this amplitude, the same at ``w/V = 1e-2`` within 0.5 %:
    not the nonlinearity), hence the open loop's peak as the scale."""
    case, full, dm, _, design, trim = chain
    gust, x_ref, g = _gust(case, full, 1e-3)
    scale = fg.fly_linear(dm, g, STEPS)
    for law in (design.mpc, design.lqr):
        nl = fg.fly_gust(case, trim, gust, STEPS, x_ref, law, "nl", FLAP_MAX)
        lin = fg.fly_linear(dm, g, STEPS, law, "lin", FLAP_MAX)
        for name in ("root_bending_strain", "load_factor", "attitude_y"):
            a, b = nl.output(name), lin.output(name)
            err = np.abs(a - b).max() / np.abs(scale.output(name)).max()
            assert err < 0.01, (type(law).__name__, name, err)


def test_bad_channel_and_design_inputs_name_the_allowed_values(chain):
    """A wrong input or output name of the channel, or a design model with other inputs, is one
    error line naming the allowed values."""
    _, full, dm, _, design, _ = chain
    with pytest.raises(ValueError, match=r"inputs = 'flap': allowed values are 'inner', "
                                         r"'outer', 'gust w/V'"):
        ff.channel_model(full, ("flap",), fg.OUTPUTS)
    with pytest.raises(ValueError, match=r"outputs = 'lift': allowed values are "):
        ff.channel_model(full, fg.CONTROLS, ("lift",))
    with pytest.raises(ValueError, match=r"allowed: inputs \('inner', 'outer', 'gust w/V'\)"):
        fg.GlaDesign.of(fg.controls_only(dm), 10, FLAP_MAX)
    with pytest.raises(ValueError, match=r"limit = -1\.0: must be a positive angle"):
        design.with_limit(-1.0)
