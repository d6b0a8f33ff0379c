"""The plain lean step of :class:`~aeroctrl.control.MPC` (fast backend, state feedback, no
preview) made once as a closure: the same commands, counters and solve information as the
general :meth:`MPC.step <aeroctrl.control.MPC.step>` bit for bit (both make the same compiled
call), the counters of a ``reset`` law counted afresh, other inputs handed to the general
method, and a subclass's own ``step`` kept.
"""

from __future__ import annotations

import numpy as np
import pytest

from aeroctrl.aero.gusts import one_minus_cos
from aeroctrl.control import MPC
from aeroctrl.control.backends.base import Status
from aeroctrl.sim import LinearPlant
from aeroctrl.sim.synthetic import modal_model

U_MAX = np.radians(2.0)


def _law(**extra):
    m = modal_model(3, seed=3)
    return m, MPC(m, Q=1.0, R=1.0, H=15, u_max=U_MAX, disturbance_inputs=[1], **extra)


def test_closure_equals_the_general_step_bit_for_bit():
    """150 closed-loop steps of a saturating gust, once through ``law.step`` (the closure)
    and once through ``MPC.step(law, x)`` on a second law: equal commands (bit for bit),
    counters and last solve information; then ``reset`` gives fresh counters that the closure
    counts into."""
    m, a = _law()
    _, b = _law()
    assert a.step is not MPC.step and a.step.__qualname__ == "MPC.step"
    steps = 150
    g = one_minus_cos(20.0, 20.0, front=-4.0).samples(steps, m.dt, 140.0)
    plant = LinearPlant(m, disturbance=g[:, None], disturbance_inputs=[1])
    plant.reset()
    for _ in range(steps):
        x = plant.state
        ua = a.step(x)
        ub = MPC.step(b, x)
        assert np.array_equal(ua, ub) and ua is not ub
        assert a.saturated == b.saturated
        assert (a.info.status, a.info.iterations, a.info.fallback) == \
            (b.info.status, b.info.iterations, b.info.fallback)
        plant.step(ua)
    assert a.counters == b.counters
    assert a.counters.steps == steps and a.counters.on_input_limit >= 10
    assert a.info.status == Status.SOLVED and a.last_time > 0.0
    a.reset()
    assert a.counters.steps == 0
    a.step(np.zeros(m.n_states))
    assert a.counters.steps == 1 and a.info.iterations >= 1


def test_other_inputs_go_to_the_general_step():
    """A list state is converted (the general method), a wrong size is refused with the
    general method's message, a reference goes to the general path: same command as the
    array state."""
    m, law = _law()
    x = np.full(m.n_states, 1e-3)
    u = law.step(x).copy()
    law.reset()
    assert np.array_equal(law.step(x.tolist()), u)
    with pytest.raises(ValueError, match="measurement"):
        law.step(np.zeros(m.n_states + 1))
    law.reset()
    ur = law.step(x, x_ref=np.zeros(m.n_states))
    assert np.abs(ur - u).max() <= 1e-12


def test_subclass_step_is_kept():
    """A subclass overriding ``step`` gets no closure: its override is what ``law.step``
    calls."""
    calls = []

    class Spy(MPC):
        def step(self, measurement, preview=None, **kw):
            calls.append(1)
            return super().step(measurement, preview, **kw)

    m = modal_model(3, seed=3)
    law = Spy(m, Q=1.0, R=1.0, H=15, u_max=U_MAX, disturbance_inputs=[1])
    law.step(np.zeros(m.n_states))
    assert calls == [1] and "step" not in vars(law)


def test_a_law_refuses_copies_with_a_clear_message():
    """A copy of the law would step the original (the closure holds it) or solve with stale
    buffers (views of one array): copy, deepcopy and pickle raise one clear error."""
    import copy
    import pickle

    _, a = _law()
    for make in (copy.copy, copy.deepcopy, pickle.dumps):
        with pytest.raises(TypeError, match="build another MPC with the same arguments"):
            make(a)
    assert a.counters.steps == 0
