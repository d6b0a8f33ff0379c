"""``ControlLaw.hold``: a command applied outside the law (a pilot's pulse) becomes the previous
command of the next step, so the rate limit and the estimator's prediction start from it; bad
commands are one clear error and leave the law as it was."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla

from aeroctrl.control import LQR, MPC
from aeroctrl.lti import DiscreteLTI

DT = 0.01  # s
RATE = 1.0  # rad/s: a move of at most RATE * DT = 0.01 rad per sample


def _plant() -> DiscreteLTI:
    """A lightly damped oscillator driven by one surface (rad), state feedback."""
    w, z = 2 * np.pi * 3.0, 0.02
    ac = np.array([[0.0, 1.0], [-w * w, -2 * z * w]])
    bc = np.array([[0.0], [w * w]])
    e = sla.expm(np.block([[ac, bc], [np.zeros((1, 3))]]) * DT)
    return DiscreteLTI(e[:2, :2], e[:2, 2:], np.eye(2), np.zeros((2, 1)), DT,
                       input_names=("flap",))


@pytest.mark.parametrize("make", [
    lambda m: LQR(m, Q=np.eye(2), R=1e-3, u_max=0.2, rate_max=RATE),
    lambda m: MPC(m, Q=np.eye(2), R=1e-3, H=10, u_max=0.2, rate_max=RATE, backend="fast"),
], ids=["lqr", "mpc"])
def test_the_next_move_is_rate_limited_about_the_held_command(make):
    # from rest the law commands ~0 at x = 0; after hold(0.15) the command can leave 0.15 by at
    # most RATE * DT (the clipping is exact arithmetic: bound 1e-12 rad), not jump to ~0
    law = make(_plant())
    law.hold(0.15)
    np.testing.assert_array_equal(law.u_prev, [0.15])
    u = law.step(np.zeros(2))
    assert abs(u[0] - 0.15) <= RATE * DT + 1e-12
    assert abs(u[0] - 0.15) >= RATE * DT * (1 - 1e-9)  # on the limit: it wants to go to ~0
    law.reset()
    u0 = law.step(np.zeros(2))
    assert abs(u0[0]) <= RATE * DT + 1e-12  # reset: from zero again


@pytest.mark.parametrize("bad", [np.nan, np.inf, [0.1, 0.2], "x", None])
def test_a_bad_held_command_is_refused_and_changes_nothing(bad):
    law = LQR(_plant(), Q=np.eye(2), R=1e-3, u_max=0.2, rate_max=RATE)
    law.hold(0.05)
    with pytest.raises(ValueError, match=r"LQR\.hold: u = .*allowed values are \(1,\) finite"):
        law.hold(bad)
    np.testing.assert_array_equal(law.u_prev, [0.05])
