"""Flap-rate limits of the free-flight gust-load-alleviation design
(:class:`aeroctrl.workflows.free_flight_gla.GlaDesign`, ``rate_max``): both laws keep every
flap move within ``rate_max dt``, the bound is active where the unlimited laws move faster, and
a bad rate is refused with one line.

A small synthetic model with the design model's channels (two flaps and the gust in, the four
measured outputs out) stands in for the ROM: the rate bound is a property of the laws, not of
the aircraft, and the synthetic model keeps the test to a fraction of a second.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla

from aeroctrl.lti import DiscreteLTI
from aeroctrl.workflows import free_flight_gla as fg

DT = 0.01  # s
STEPS = 60
FLAP_MAX = np.radians(5.0)


def _model() -> DiscreteLTI:
    """Stable 6-state model (two lightly damped pairs, two real poles) with the channels of
    :func:`aeroctrl.workflows.free_flight_gla.design_model`."""
    rng = np.random.default_rng(7)
    blocks = []
    for f_hz, zeta in ((2.0, 0.05), (6.0, 0.03)):
        w = 2 * np.pi * f_hz
        s = complex(-zeta * w, w * np.sqrt(1 - zeta ** 2))
        z = np.exp(s * DT)
        blocks.append(np.array([[z.real, z.imag], [-z.imag, z.real]]))
    a = sla.block_diag(*blocks, np.diag([0.95, 0.8]))
    b = rng.normal(size=(6, 3))
    c = rng.normal(size=(4, 6)) * np.array([[0.1], [1e-3], [0.1], [0.01]])
    return DiscreteLTI(A=a, B=b, C=c, D=np.zeros((4, 3)), dt=DT,
                       input_names=fg.CONTROLS + (fg.GUST,), output_names=fg.OUTPUTS)


def _fly(model: DiscreteLTI, law) -> np.ndarray:
    """Closed loop of ``law`` on ``model`` through a 1-cos gust of w/V = 1e-2 over 20 samples;
    returns the ``(STEPS, 2)`` flap commands."""
    k = np.arange(STEPS + 40)
    gust = np.where(k < 20, 0.5e-2 * (1 - np.cos(2 * np.pi * k / 20)), 0.0)
    law.reset()
    x = np.zeros(model.n_states)
    out = np.zeros((STEPS, 2))
    for n in range(STEPS):
        y = model.C @ x
        u = law.step(y, preview=gust[n + 1:n + 1 + 20, None])
        out[n] = u
        x = model.A @ x + model.B @ np.r_[u, gust[n]]
    return out


@pytest.fixture(scope="module")
def designs():
    model = _model()
    free = fg.GlaDesign.on(model, np.ones(1), FLAP_MAX, horizon=20)
    u_free = {law: _fly(model, getattr(free, law)) for law in ("lqr", "mpc")}
    peak = min(np.abs(np.diff(np.vstack([np.zeros((1, 2)), u]), axis=0)).max() / DT
               for u in u_free.values())
    rate = 0.3 * peak  # rad/s: well inside what both unlimited laws command
    return model, free, u_free, rate


@pytest.mark.parametrize("law", ["lqr", "mpc"])
def test_rate_limited_laws_keep_every_move_within_rate_dt(designs, law):
    """With ``rate_max`` = 30 % of the unlimited laws' fastest move, every command differs
    from the previous one (zero before the first) by at most ``rate_max dt`` (to 1e-12 rad,
    round-off of the clipping), some moves sit on the bound (it is active), and the unlimited
    law moves faster than it (so the check can fail)."""
    model, free, u_free, rate = designs
    limited = free.with_limit(FLAP_MAX, rate)
    assert limited.weights["rate_max_rad_s"] == rate
    u = _fly(model, getattr(limited, law))
    du = np.abs(np.diff(np.vstack([np.zeros((1, 2)), u]), axis=0))
    assert du.max() <= rate * DT + 1e-12
    assert np.mean(du >= rate * DT * (1 - 1e-9)) > 0.0
    du_free = np.abs(np.diff(np.vstack([np.zeros((1, 2)), u_free[law]]), axis=0))
    assert du_free.max() > 2.0 * rate * DT


def test_without_a_rate_limit_the_design_is_unchanged(designs):
    """``rate_max = None`` (the default) builds the same laws as before the option: the same
    LQR gain (exactly: the same weights) and no rate bound on either law."""
    model, free, _, _ = designs
    again = free.with_limit(FLAP_MAX)
    np.testing.assert_array_equal(again.lqr.K, free.lqr.K)
    assert again.lqr.rate_max is None and again.mpc.rate_max is None
    assert free.weights["rate_max_rad_s"] is None


@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan"), float("inf")])
def test_a_bad_rate_is_refused(designs, bad):
    """A rate that is not a positive finite number is one clear error naming ``rate_max``."""
    _, free, _, _ = designs
    with pytest.raises(ValueError, match="rate_max"):
        free.with_limit(FLAP_MAX, bad)


def test_a_rate_in_degrees_or_of_the_wrong_shape_is_refused(designs):
    """60 given for 60 deg/s (1.05 rad/s) would be a 3438 deg/s bound that never binds: above
    2 pi rad/s is refused with the hint; a per-surface rate must have one entry per flap."""
    _, free, _, _ = designs
    with pytest.raises(ValueError, match=r"rate_max.*np\.radians"):
        free.with_limit(FLAP_MAX, 60.0)
    with pytest.raises(ValueError, match="rate_max"):
        free.with_limit(FLAP_MAX, [1.0, 1.0, 1.0])
    per_surface = free.with_limit(FLAP_MAX, [1.0, 2.0])
    np.testing.assert_array_equal(per_surface.lqr.rate_max, [1.0, 2.0])
    assert per_surface.weights["rate_max_rad_s"] == [1.0, 2.0]
