"""MPC: LQR equivalence without active constraints, hard limits, anticipation, every backend
against the reference QP solution (cvxpy + Clarabel)."""

from __future__ import annotations

import numpy as np
import pytest

from aeroctrl.aero.gusts import one_minus_cos
from aeroctrl.control import LQR, MPC, Status
from aeroctrl.sim import LinearPlant, ZeroInput, run_closed_loop, state_feedback
from aeroctrl.sim.synthetic import modal_model

U_MAX = np.radians(10.0)

BACKENDS = ["fast", "osqp", "osqp_sparse", "casadi"]


@pytest.mark.parametrize("backend", ["fast", "osqp", "casadi"])
@pytest.mark.parametrize("H", [1, 2, 10, 60, 100])
def test_unconstrained_mpc_equals_lqr_for_any_horizon(modal, H, backend):
    """With the DARE terminal weight the first move is -K x whatever the horizon: 1e-8
    relative (measured: at most 5e-12 for fast and casadi; osqp through the exact
    unconstrained polish, 4e-16)."""
    lqr = LQR(modal, Q=1.0, R=0.7, disturbance_inputs=[1])
    # bounds present but inactive for these small states
    mpc = MPC(modal, Q=1.0, R=0.7, H=H, u_max=U_MAX, disturbance_inputs=[1], backend=backend)
    rng = np.random.default_rng(H)
    for _ in range(5):
        x = rng.standard_normal(8) * 1e-4
        u_lqr = -lqr.K @ x
        u = mpc.solve_plan(mpc.theta(x, u_prev=np.zeros(1)))[0][0]
        assert np.abs(u - u_lqr).max() <= 1e-8 * np.abs(u_lqr).max()


@pytest.mark.parametrize("backend", ["fast", "casadi", "osqp"])
def test_output_weighted_mpc_equals_lqr_with_cross_terms(aerofoil_model, backend):
    # the aerofoil's standard form has D != 0, so the stage cost has a cross term S = C'QyD
    lqr = LQR(aerofoil_model, Qy=[1.0, 4.0], R=0.1, disturbance_inputs=[1])
    mpc = MPC(aerofoil_model, Qy=[1.0, 4.0], R=0.1, H=15, disturbance_inputs=[1],
              backend=backend)
    rng = np.random.default_rng(7)
    x = rng.standard_normal(mpc.model.n) * 1e-3
    u_lqr = -lqr.K @ x
    u = mpc.solve_plan(mpc.theta(x))[0][0]
    assert np.abs(u - u_lqr).max() <= 1e-8 * np.abs(u_lqr).max()


def _gust_case(steps=300, amplitude=17.07):
    m = modal_model(4, seed=3)
    g = one_minus_cos(amplitude, 20.0, front=-140.0 * 0.02).samples(steps, m.dt, 140.0)
    return m, g, LinearPlant(m, disturbance=g[:, None], disturbance_inputs=[1])


def _quadratic_cost(res_x, res_u, R=1.0):
    return float(np.sum(res_x**2) + R * np.sum(res_u**2))


def test_hard_limits_hold_saturated_lqr_saturates_and_mpc_anticipates():
    m, g, plant = _gust_case()
    steps = len(g)
    lqr_free = LQR(m, Q=1.0, R=1.0, disturbance_inputs=[1])
    free = run_closed_loop(plant, lqr_free, steps, measure=state_feedback())
    assert np.abs(free.inputs).max() > 1.5 * U_MAX  # the gust asks for more than the flap has
    lqr = LQR(m, Q=1.0, R=1.0, u_max=U_MAX, disturbance_inputs=[1])
    mpc = MPC(m, Q=1.0, R=1.0, H=60, u_max=U_MAX, disturbance_inputs=[1])
    runs = {}
    for name, ctrl in (("lqr", lqr), ("mpc", mpc)):
        xs = []

        def measure(p, y, xs=xs):
            xs.append(p.state)
            return p.state

        res = run_closed_loop(plant, ctrl, steps, measure=measure)
        runs[name] = (res, np.array(xs))
    res_l, x_l = runs["lqr"]
    res_m, x_m = runs["mpc"]
    assert np.abs(res_m.inputs).max() <= U_MAX * (1 + 1e-12)
    assert lqr.counters.saturated > 0 and mpc.counters.solver_failures == 0
    # the MPC plans with the limit: a lower realised cost than the clipped LQR
    assert _quadratic_cost(x_m, res_m.inputs) < _quadratic_cost(x_l, res_l.inputs)
    # and it leaves the limit earlier than the LQR, which stays saturated until the state
    # has grown (anticipation of the constraint)
    on_l = np.abs(np.abs(res_l.inputs[:, 0]) - U_MAX) < 1e-9
    on_m = np.abs(np.abs(res_m.inputs[:, 0]) - U_MAX) < 1e-9
    assert on_m.sum() < on_l.sum()


def test_rate_limits_hold_from_the_first_step():
    m, g, plant = _gust_case(200)
    rate = np.radians(60.0)
    mpc = MPC(m, Q=1.0, R=1.0, H=30, u_max=U_MAX, rate_max=rate, disturbance_inputs=[1])
    res = run_closed_loop(plant, mpc, 200, measure=state_feedback())
    du = np.diff(np.vstack([np.zeros((1, 1)), res.inputs]), axis=0)
    assert np.abs(du).max() <= rate * m.dt * (1 + 1e-12)
    assert np.abs(du).max() >= rate * m.dt * (1 - 1e-9)  # and they are active
    lqr = LQR(m, Q=1.0, R=1.0, u_max=U_MAX, rate_max=rate, disturbance_inputs=[1])
    res_l = run_closed_loop(plant, lqr, 200, measure=state_feedback())
    du_l = np.diff(np.vstack([np.zeros((1, 1)), res_l.inputs]), axis=0)
    assert np.abs(du_l).max() <= rate * m.dt * (1 + 1e-12)


def _random_problem(seed):
    """A seeded random MPC problem with box, rate, soft-output and terminal constraints."""
    rng = np.random.default_rng(seed)
    m = modal_model(int(rng.integers(2, 5)), seed=seed, n_outputs=2)
    n = m.n_states
    kw = dict(Q=rng.uniform(0.1, 2.0, n), R=rng.uniform(0.05, 2.0), H=int(rng.integers(5, 16)),
              Qy=rng.uniform(0.0, 3.0, 2), u_max=np.radians(rng.uniform(0.5, 3)),
              rate_max=np.radians(rng.uniform(20, 200)), y_max=0.02, y_min=-0.03,
              disturbance_inputs=[1], preview=True)
    if seed % 2:
        kw["terminal_set"] = np.vstack([np.eye(n), -np.eye(n)]) / 2.0
    return m, kw


def _thetas(mpc, rng, count):
    n = mpc.model.n
    out = []
    for k in range(count):
        x = rng.standard_normal(n) * 10.0 ** rng.uniform(-2, -0.5)
        u_prev = rng.uniform(-1, 1, 1) * mpc.u_max
        w = rng.standard_normal((mpc.horizon, 1)) * (k % 2)
        out.append(mpc.theta(x, preview=w, u_prev=u_prev))
    return out


def _compare(mpc_ref, thetas, backends, model, kw, first_tol=1e-6, obj_tol=1e-8):
    """Every backend against the reference: first move and objective on the feasible
    problems; the fast backend reports the infeasible ones as infeasible too."""
    refs, feasible = [], []
    fast = MPC(model, **kw)
    for th in thetas:
        plan, st = mpc_ref.solve_plan(th)
        if st == Status.INFEASIBLE:
            assert fast.solve_plan(th)[1] == Status.INFEASIBLE
            continue
        assert st == 0
        refs.append((plan, mpc_ref.cost(plan, th)))
        feasible.append(th)
    assert feasible
    thetas = feasible
    worst = {}
    for name in backends:
        mpc = MPC(model, backend=name, **kw)
        e_u, e_j = 0.0, 0.0
        for th, (plan_r, j_r) in zip(thetas, refs, strict=True):
            plan, st = mpc.solve_plan(th)
            assert st == 0, name
            e_u = max(e_u, float(np.abs(plan[0] - plan_r[0]).max()))
            e_j = max(e_j, abs(mpc.cost(plan, th) - j_r) / abs(j_r))
        worst[name] = (e_u, e_j)
        assert e_u <= first_tol, (name, e_u)
        assert e_j <= obj_tol, (name, e_j)
    return worst


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_backends_match_the_reference_qp_on_random_problems(seed):
    model, kw = _random_problem(seed)
    ref = MPC(model, backend="reference", **kw)
    thetas = _thetas(ref, np.random.default_rng(100 + seed), 6)
    # most of the problems have active constraints
    fast = MPC(model, **kw)
    active = 0
    for th in thetas:
        fast.backend.reset()
        if fast.backend.solve(th, False) == 0:
            active += int(fast.backend.working_set.size > 0)
    assert active >= 2
    _compare(ref, thetas, BACKENDS, model, kw)


def test_backends_match_the_reference_qp_on_the_aerofoil(aerofoil_model):
    kw = dict(Qy=[1.0, 10.0], R=0.01, H=12, u_max=np.radians(2.0), rate_max=np.radians(100.0),
              y_max=0.05, disturbance_inputs=[1], preview=True)
    ref = MPC(aerofoil_model, backend="reference", **kw)
    rng = np.random.default_rng(5)
    n = ref.model.n
    thetas = [ref.theta(rng.standard_normal(n) * 0.02, preview=np.full((12, 1), 0.01 * k),
                        u_prev=np.radians([0.5 * k])) for k in range(4)]
    _compare(ref, thetas, BACKENDS, aerofoil_model, kw)


def test_casadi_plugins_agree(modal):
    kw = dict(Q=1.0, R=0.3, H=20, u_max=U_MAX, rate_max=np.radians(200), disturbance_inputs=[1])
    fast = MPC(modal, **kw)
    rng = np.random.default_rng(11)
    for solver in ("qpoases", "daqp"):
        mpc = MPC(modal, backend="casadi", backend_options={"solver": solver}, **kw)
        for _ in range(3):
            th = fast.theta(rng.standard_normal(8) * 0.05, u_prev=[0.05])
            a, _ = fast.solve_plan(th)
            b, st = mpc.solve_plan(th)
            assert st == 0
            assert np.abs(a - b).max() < 1e-7


def test_open_loop_is_zero_input(modal):
    res = run_closed_loop(LinearPlant(modal, disturbance_inputs=[1]), ZeroInput(1), 5)
    assert np.all(res.inputs == 0)


@pytest.mark.parametrize("extra", [{"H": 60}, {"H": 30, "Qy": [1.0, 1.0], "y_max": 2e-3,
                                             "y_min": -2e-3}], ids=["box", "box+soft"])
def test_fast_warm_starts_in_closed_loop_match_the_reference(extra):
    """The benchmark case (8 states, |u| <= 10 deg, the 20 m gust; H = 60, or H = 30 with
    soft output bounds that the gust violates): along the closed loop the fast backend's
    warm-started plans -- with box bounds only most are certified in the primal from the
    shifted simple-bound working set, the others (and every one with active soft rows) by the
    dual iteration, and with box bounds only the steps before the gust by the unconstrained
    minimiser's feasibility alone (empty working set) -- equal the reference QP solution
    (first move 1e-6 rad, objective 1e-8 relative; measured about 1e-13 and 1e-12), and the
    cold solve of the same QP by the dual
    iteration from the empty set over the whole plan to 1e-9 rad (a plan certified in the
    primal is ``v_unc + d``, d the step its certificate was checked on; the dual's is ``v_unc
    - (A H^-1)_W' S lambda``: the same point up to round-off)."""
    m, g, plant = _gust_case(220)
    kw = dict(Q=1.0, R=1.0, u_max=U_MAX, disturbance_inputs=[1], **extra)
    mpc = MPC(m, **kw)
    cold = MPC(m, **kw)
    ref = MPC(m, backend="reference", **kw)
    plant.reset()
    checked, primal, largest, slack, free, free_checked = 0, 0, 0, 0.0, 0, 0
    for k in range(220):
        x = plant.state
        u_prev = mpc.u_prev
        u = mpc.step(x)
        primal += mpc.backend.solved_in_primal
        free += mpc.backend.working_set.size == 0
        if k % 11 == 5:
            free_checked += mpc.backend.working_set.size == 0
            th = mpc.theta(x, u_prev=u_prev)
            plan_r, st = ref.solve_plan(th)
            assert st == Status.SOLVED
            plan = mpc.plan
            assert np.abs(plan[0] - plan_r[0]).max() <= 1e-6
            j_r = ref.cost(plan_r, th)
            assert abs(mpc.cost(plan, th) - j_r) <= 1e-8 * abs(j_r)
            np.testing.assert_allclose(u, plan[0])
            cold.backend.reset()
            assert cold.backend.solve(th, False) == Status.SOLVED
            assert np.abs(plan - cold.plan).max() <= 1e-9
            largest = max(largest, mpc.backend.working_set.size)
            slack = max(slack, float(mpc.backend.x[mpc.qp.n_plan:].max(initial=0.0)))
            checked += 1
        plant.step(u)
    assert checked == 20 and largest >= extra["H"] // 2  # long saturated stretches checked
    if "y_max" in extra:
        assert slack > 1e-4  # the soft bounds were violated, their rows active
    else:  # the primal certification and unconstrained steps (v_unc feasible) were exercised
        assert primal >= 20 and free >= 20 and free_checked >= 2


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_fast_rate_limited_warm_path_matches_the_reference(seed):
    """Rate-limited random problems (|u| <= u_max, |du| <= rate_max dt; 2-4 modes, H = 10-40,
    a seeded random gust) along a closed loop: every fast plan -- warm-started from the
    shifted working set of box and rate rows, certified in the primal on its trees of rate
    rows (:func:`~aeroctrl.control.backends.fast_primal._primal_check`) or by the dual iteration --
    is the reference QP solution (cvxpy + Clarabel): first move within 1e-6 rad, whole plan
    within 1e-5 rad, objective within 1e-8 relative (measured at most 8e-9 rad, 3e-7 rad and
    1e-10: the interior point's accuracy); and it is the cold solve of the same QP by the dual
    iteration from the empty set to 1e-9 rad over the whole plan (measured at most 2e-12). The
    checks compare solutions only, whichever path produced them; the loop is seeded
    so that both kinds of row are active at checked steps (asserted on the plans, not on
    the path)."""
    rng = np.random.default_rng(500 + seed)
    m = modal_model(int(rng.integers(2, 5)), seed=seed)
    h = int(rng.choice([10, 25, 40]))
    u_max = np.radians(rng.uniform(1.5, 4.0))
    rate = np.radians(rng.uniform(20.0, 80.0))
    kw = dict(Q=rng.uniform(0.3, 2.0), R=rng.uniform(0.3, 2.0), H=h, u_max=u_max,
              rate_max=rate, disturbance_inputs=[1])
    mpc = MPC(m, **kw)
    cold = MPC(m, **kw)
    ref = MPC(m, backend="reference", **kw)
    steps = 160
    g = one_minus_cos(rng.uniform(15.0, 25.0), 20.0, front=-140.0 * 0.02).samples(
        steps, m.dt, 140.0) + 5.0 * rng.standard_normal(steps)
    plant = LinearPlant(m, disturbance=g[:, None], disturbance_inputs=[1])
    plant.reset()
    du = rate * m.dt
    on_rate = on_box = checked = 0
    for k in range(steps):
        x = plant.state
        u_prev = mpc.u_prev
        u = mpc.step(x)
        assert mpc.info.status == Status.SOLVED
        if k % 8 == 3:
            th = mpc.theta(x, u_prev=u_prev)
            plan_r, st = ref.solve_plan(th)
            assert st == Status.SOLVED
            plan = mpc.plan
            assert np.abs(plan[0] - plan_r[0]).max() <= 1e-6
            assert np.abs(plan - plan_r).max() <= 1e-5
            cold.backend.reset()
            assert cold.backend.solve(th, False) == Status.SOLVED
            assert np.abs(plan - cold.plan).max() <= 1e-9
            j_r = ref.cost(plan_r, th)
            assert abs(mpc.cost(plan, th) - j_r) <= 1e-8 * max(abs(j_r), 1e-12)
            rates = np.abs(np.diff(np.vstack([u_prev[None], plan]), axis=0))
            on_rate += int(np.any(rates >= du * (1 - 1e-9)))
            on_box += int(np.any(np.abs(plan) >= u_max * (1 - 1e-9)))
            checked += 1
        plant.step(u)
    assert checked == 20 and on_rate >= 5 and on_box >= 2


@pytest.mark.parametrize("backend", ["osqp", "osqp_sparse", "casadi"])
def test_warm_started_backends_first_move_in_closed_loop(backend):
    """Along the benchmark's closed loop (H = 20, the 20 m gust, 160 steps) every warm-started
    backend's command is the exact first move (the fast backend's, itself checked against the
    reference above) to 1e-6 rad. OSQP on the sparse QP at eps 1e-7 was 4.2e-6 rad off here
    (its polishing rarely succeeds); at its default 1e-8, 1.5e-8."""
    m, g, plant = _gust_case(160)
    kw = dict(Q=1.0, R=1.0, H=20, u_max=U_MAX, disturbance_inputs=[1])
    mpc = MPC(m, backend=backend, **kw)
    exact = MPC(m, **kw)
    plant.reset()
    worst = 0.0
    for _ in range(160):
        x = plant.state
        th = mpc.theta(x, u_prev=mpc.u_prev)
        u = mpc.step(x)
        plan, st = exact.solve_plan(th)
        assert st == Status.SOLVED and mpc.info.fallback is None
        worst = max(worst, float(np.abs(u - plan[0]).max()))
        plant.step(u)
    assert worst <= 1e-6, worst


@pytest.mark.parametrize("backend", ["osqp", "osqp_sparse"])
def test_osqp_that_stops_early_is_answered_exactly_and_says_so(backend):
    """One ADMM iteration (``max_iter = 1``) never reaches OSQP's tolerance: the backend
    solves the condensed QP again with the exact active-set solver, reports SOLVED with
    ``solution == "active_set"`` and OSQP's own status, and its plan is the fast backend's
    (the same solver on the same condensed QP: 1e-12 rad); the sparse backend's states are
    the plan's predictions (its dynamics rows hold to 1e-12). Without the fallback the
    iteration limit is reported as it is and the MPC counts a solver failure."""
    model, kw = _random_problem(3)
    fast = MPC(model, **kw)
    thetas = _thetas(fast, np.random.default_rng(103), 6)
    mpc = MPC(model, backend=backend, backend_options={"max_iter": 1}, **kw)
    solved = 0
    for th in thetas:
        plan_f, st_f = fast.solve_plan(th)
        plan, st = mpc.solve_plan(th)
        assert st == st_f
        b = mpc.backend
        assert b.osqp_status == "maximum iterations reached" and b.iterations == 1
        if st_f != Status.SOLVED:
            assert b.solution == "none"
            continue
        solved += 1
        assert b.solution == "active_set" and b.polished
        assert np.abs(plan - plan_f).max() <= 1e-12
        if backend == "osqp_sparse":  # the whole variable vector: solve on the backend
            b.reset()
            assert b.solve(th, False) == Status.SOLVED
            _, lo, _ = b.qp.vectors(th)
            dyn = slice(0, model.n_states * kw["H"])  # the dynamics: equality rows first
            assert np.abs(b.qp.A[dyn] @ b.x - lo[dyn]).max() <= 1e-12
    extra = solved if backend == "osqp_sparse" else 0  # the direct solves
    assert solved >= 4 and mpc.backend.exact_fallbacks == solved + extra
    strict = MPC(model, backend=backend, backend_options={"max_iter": 1, "exact_fallback": False},
                 **kw)
    strict.step(np.random.default_rng(1).standard_normal(model.n_states) * 0.05)
    assert strict.info.status == Status.MAX_ITERATIONS
    assert strict.counters.solver_failures == 1 and strict.backend.solution == "none"


@pytest.mark.parametrize("backend", ["osqp", "osqp_sparse"])
def test_osqp_cold_solves_do_not_depend_on_the_previous_solves(backend):
    """OSQP keeps its adapted rho between solves; a cold solve (``reset``) restores the
    initial one, so that it does exactly what a freshly set-up solver does: the same
    iterations and the same plan, bit for bit (same machine, same data)."""
    model, kw = _random_problem(3)
    used = MPC(model, backend=backend, **kw)
    thetas = _thetas(used, np.random.default_rng(103), 6)
    for th in thetas[:3]:
        used.solve_plan(th)
    for th in thetas[3:]:
        fresh = MPC(model, backend=backend, **kw)
        a, st_a = used.solve_plan(th)
        b, st_b = fresh.solve_plan(th)
        assert st_a == st_b and used.backend.iterations == fresh.backend.iterations
        assert np.array_equal(a, b)


def test_osqp_refuses_time_based_rho_adaptation(modal):
    with pytest.raises(ValueError, match="time-based"):
        MPC(modal, Q=1.0, H=5, u_max=U_MAX, backend="osqp", backend_options={"adaptive_rho": 2})
