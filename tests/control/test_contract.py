"""The controller contract, property-based: whatever a Python caller passes, every
MPC backend and the LQR either refuse it with a clear one-line error naming the argument, or
return a finite command within the hard input bounds and within the rate bound about the
previous command; a solve reported as solved has a plan within those bounds.

Hypothesis generates bounds, weights, horizons, soft bounds, references and states, with NaN,
infinities, zeros, negatives and extremes (1e-300 .. 1e300) among ordinary values, on small
random stable models (4 states, one flap, one gust input). Deterministic (``derandomize``, no
example database); the assertions hold by the rules of the contract, not by a solver's
iteration path or the last digits of its arithmetic (the plan check uses twice the
controllers' own tolerance).

The rules under test (see :mod:`aeroctrl.control.law`):

* construction refuses NaN anywhere, ``u_max = -inf``, ``u_min = +inf``, ``u_min > u_max``,
  ``rate_max <= 0``, non-finite or indefinite weights, ``R`` not positive definite;
* the previous command starts at the admissible value nearest zero (bounds that exclude zero
  with a rate limit are thereby feasible from the first step; checked in
  :func:`test_reported_cases`, the rate bound of the properties is about the law's own previous
  command);
* a non-finite measurement holds the previous command; a non-finite reference, or a
  measurement or reference of the wrong shape, is a ``ValueError`` that leaves the law as it
  was.
"""

from __future__ import annotations

import contextlib
import functools
import warnings
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from aeroctrl.control import LQR, MPC
from aeroctrl.control.backends import fast as _fast
from aeroctrl.sim.synthetic import modal_model

NAN, INF = float("nan"), float("inf")
PLAN_TOL = 2.0 * getattr(_fast, "PLAN_TOLERANCE", 1e-6)
ARGUMENTS = ("u_max", "u_min", "rate_max", "Q", "R", "Qy", "P", "H", "soft_weights", "y_max",
             "y_min", "x_max", "x_min", "measurement", "x_ref", "u_ref", "y_ref", "preview")
STRICT = True
"""Assert the contract (``False``: only record :data:`OUTCOMES`, for counting)."""
OUTCOMES: list[tuple[str, str, str]] = []
"""``(law, outcome, detail)`` per example: ``ok`` (accepted, every step within the contract,
invalid steps refused clearly), ``clear_error`` (refused at construction), ``traceback``,
``wrong``."""

STEPS: list[str] = []
"""Outcome of every ``step`` call of an accepted law: ``ok`` or ``clear_error`` (a refused
invalid step)."""

EXTREMES = [NAN, INF, -INF, 0.0, -0.0, 1e-300, -1e-300, 1e300, -1e300, 1e10, -1e10]


@functools.cache
def _model(seed: int):
    """A random stable 4-state model (two light modes), inputs [flap, gust]."""
    return modal_model(2, seed=seed)


@st.composite
def _mixed(draw: st.DrawFn, ordinary: st.SearchStrategy, special: list[Any],
           percent: int = 20) -> Any:
    """Mostly ``ordinary``; ``percent`` % of the draws one of ``special``."""
    if draw(st.integers(0, 99)) >= 100 - percent:
        return draw(st.sampled_from(special))
    return draw(ordinary)


def _numbers(ordinary: list[float], lo: float, hi: float, bad: list[Any] | None = None,
             none: bool = True) -> st.SearchStrategy:
    """A scalar setting: ``None`` (when allowed), ordinary values in ``[lo, hi]`` or a listed
    one, and sometimes an extreme or a wrong type."""
    usual = st.one_of(st.sampled_from(ordinary), st.floats(lo, hi))
    if none:
        usual = st.one_of(st.none(), usual)
    return _mixed(usual, EXTREMES + (bad or []))


u_max_s = _numbers([0.05, np.radians(10), 1.0], 0.0, 0.5, ["10 deg", [0.1, 0.2], -0.1])
u_min_s = _numbers([-np.radians(10), np.radians(5), -0.05], -0.5, 0.2, [[0.1, 0.2]])
rate_s = _numbers([np.radians(1), np.radians(60), 1e-9], 0.0, 2.0, [-1.0, "fast"])
q_s = st.one_of(_numbers([1.0, 1e-8, 1e8, 1e150], 0.0, 10.0, ["one", [1.0, 1.0]], False),
                st.lists(_mixed(st.floats(0.0, 10.0), EXTREMES, 5), min_size=4, max_size=4))
r_s = _numbers([1.0, 1e-12, 1e12, 1e-6], 1e-3, 10.0, [[1.0, 2.0], [[1.0]], [[-1.0]]], False)
h_s = _mixed(st.sampled_from([1, 2, 5, 10]), [0, -3, 2.5, NAN, "5", True, 10.0])
element_s = _mixed(st.floats(-1.0, 1.0), EXTREMES)
vector_s = _mixed(st.lists(element_s, min_size=4, max_size=4),
                  [0.5, None, [0.1, 0.2, 0.3], "x", [[0.1] * 4]], 10)
ref_s = _mixed(st.none(), [[NAN] * 4, [0.0, INF, 0.0, 0.0], [0.1] * 4, [1e300] * 4, 0.5,
                           "ref"], 25)
uref_s = _mixed(st.none(), [NAN, [NAN], 0.01, [0.02], [1e300], -INF, [0.1, 0.2]], 25)


@st.composite
def specs(draw: st.DrawFn, mpc: bool) -> dict[str, Any]:
    """Construction arguments of a law (model seed, weights, bounds; MPC: horizon, soft)."""
    kw: dict[str, Any] = {"Q": draw(q_s), "R": draw(r_s), "u_max": draw(u_max_s),
                          "u_min": draw(u_min_s), "rate_max": draw(rate_s),
                          "prediction_enhancement": draw(st.integers(0, 4)) == 0}
    if mpc:
        kw["H"] = draw(h_s)
        kw["y_max"] = draw(_mixed(st.one_of(st.none(), st.sampled_from([0.01, INF])),
                                  [NAN, -INF, [0.1, NAN], 1e-300]))
        sw = draw(_mixed(st.none(), [(1e3, 1e3), (NAN, 1.0), (1.0, 0.0), (0.0, INF), (1.0,),
                                     (0.0, 1e-300)]))
        if sw is not None:
            kw["soft_weights"] = sw
    return kw


@st.composite
def steps(draw: st.DrawFn) -> list[tuple[Any, Any, Any]]:
    """1-4 calls of ``step``: (measurement, x_ref, u_ref)."""
    n = draw(st.integers(1, 4))
    return [(draw(vector_s), draw(ref_s), draw(uref_s)) for _ in range(n)]


@dataclass
class _Bounds:
    lo: np.ndarray
    hi: np.ndarray
    du: np.ndarray
    valid: bool
    why: list[str] = field(default_factory=list)


def _vector(value: Any) -> np.ndarray | None:
    try:
        v = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        return None
    if v.ndim == 0:
        v = v.reshape(1)
    return v if v.shape == (1,) else None


def _expected_bounds(kw: dict[str, Any], dt: float) -> _Bounds:
    """The hard bounds a valid spec means, and whether the spec is valid at all (by the
    documented rules, independently of the implementation)."""
    why = []
    hi = np.full(1, INF) if kw["u_max"] is None else _vector(kw["u_max"])
    lo = None if kw["u_min"] is None else _vector(kw["u_min"])
    rate = np.full(1, INF) if kw["rate_max"] is None else _vector(kw["rate_max"])
    if hi is None or lo is None and kw["u_min"] is not None or rate is None:
        return _Bounds(np.zeros(1), np.zeros(1), np.zeros(1), False, ["bound shape/type"])
    if lo is None:
        lo = -hi
    if np.isnan(hi).any() or np.isnan(lo).any() or np.isnan(rate).any():
        why.append("nan bound")
    if (hi == -INF).any() or (lo == INF).any():
        why.append("empty bound")
    if (lo > hi).any():
        why.append("u_min > u_max")
    if not (rate > 0).all():
        why.append("rate <= 0")
    for name in ("Q", "R"):
        try:
            w = np.asarray(kw[name], dtype=float)
        except (TypeError, ValueError):
            why.append(f"{name} type")
            continue
        if not np.isfinite(w).all():
            why.append(f"{name} non-finite")
        elif (w < 0).any() or (name == "R" and (w <= 0).any()):
            why.append(f"{name} negative")
        if w.shape not in ((), (4,) if name == "Q" else (1,), (1, 1) if name == "R" else ()):
            why.append(f"{name} shape")
    if "H" in kw:
        h = kw["H"]
        if isinstance(h, bool) or not isinstance(h, int | float) or not (
                np.isfinite(h) and h == int(h) and h >= 1):
            why.append("H")
        y = kw.get("y_max")
        if y is not None and (np.isnan(np.asarray(y, float)).any()
                              or (np.asarray(y, float) == -INF).any()):
            why.append("y_max")
        sw = kw.get("soft_weights", (1e3, 1e3))
        if len(sw) != 2 or not (0 <= sw[0] < INF and 0 < sw[1] < INF):
            why.append("soft_weights")
    return _Bounds(lo, hi, rate * dt, not why, why)


def _one_line_naming(exc: BaseException) -> bool:
    text = str(exc)
    return (isinstance(exc, ValueError | TypeError) and "\n" not in text
            and any(a in text for a in ARGUMENTS))


def _valid_step(meas: Any, x_ref: Any, u_ref: Any) -> tuple[bool, bool]:
    """(shape and references valid, measurement finite)."""
    try:
        m = np.asarray(meas, dtype=float)
    except (TypeError, ValueError):
        return False, False
    if meas is None or m.shape != (4,):
        return False, False
    ok = True
    if x_ref is not None:
        xr = _vector4(x_ref)
        ok = xr is not None and bool(np.isfinite(xr).all())
    if u_ref is not None:
        ur = _vector(u_ref)
        ok = ok and ur is not None and bool(np.isfinite(ur).all())
    return ok, bool(np.isfinite(m).all())


def _vector4(value: Any) -> np.ndarray | None:
    try:
        v = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        return None
    return v if v.shape == (4,) else None


def _exercise(kind: str, seed: int, kw: dict[str, Any], calls: list[tuple[Any, Any, Any]]
              ) -> tuple[str, str]:
    """Build the law and step it; returns ``(outcome, detail)``."""
    model = _model(seed)
    b = _expected_bounds(kw, model.dt)
    args = dict(kw)
    q, r = args.pop("Q"), args.pop("R")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            if kind == "lqr":
                law = LQR(model, Q=q, R=r, disturbance_inputs=[1], **args)
            else:
                h = args.pop("H")
                law = MPC(model, Q=q, R=r, H=h, disturbance_inputs=[1], backend=kind, **args)
        except Exception as exc:  # noqa: BLE001 - classified
            if _one_line_naming(exc):
                return "clear_error", f"construction: {exc}"[:160]
            return "traceback", f"construction {type(exc).__name__}: {exc}"[:300]
        if not b.valid:
            return "wrong", f"accepted an invalid spec ({', '.join(b.why)})"
        # the rate bound holds about the law's own previous command; where it starts is the
        # documented rule, clip(0, u_min, u_max), checked in test_reported_cases
        prev = law.u_prev
        for meas, x_ref, u_ref in calls:
            valid, finite = _valid_step(meas, x_ref, u_ref)
            try:
                u = law.step(meas, x_ref=x_ref, u_ref=u_ref)
            except Exception as exc:  # noqa: BLE001 - classified
                if valid:
                    return "traceback", f"step {type(exc).__name__}: {exc}"[:300]
                if not _one_line_naming(exc):
                    return "traceback", f"step {type(exc).__name__}: {exc}"[:300]
                if not np.array_equal(law.u_prev, prev):
                    return "wrong", "a refused step changed the previous command"
                STEPS.append("clear_error")
                continue
            if not valid:
                return "wrong", f"accepted step({meas!r}, x_ref={x_ref!r}, u_ref={u_ref!r})"
            u = np.asarray(u)
            if u.shape != (1,) or not np.isfinite(u).all():
                return "wrong", f"command {u!r}"
            if not (b.lo <= u).all() or not (u <= b.hi).all():
                return "wrong", f"command {u} outside [{b.lo}, {b.hi}]"
            if not (np.abs(u - prev) <= b.du + 1e-12 * (1.0 + np.abs(prev))).all():
                return "wrong", f"command {u} moves {u - prev} from {prev}, rate bound {b.du}"
            if not finite and not np.array_equal(u, prev):
                return "wrong", "a non-finite measurement did not hold the previous command"
            if finite and kind != "lqr" and law.info.status == 0:
                plan = law.plan[:, 0]
                tol = PLAN_TOL * (1.0 + np.abs(plan))
                moves = np.abs(np.diff(np.concatenate([prev, plan])))
                if ((plan > b.hi + tol) | (plan < b.lo - tol) | (moves > b.du + tol)).any():
                    return "wrong", f"status SOLVED with a plan outside the bounds {plan}"
            prev = u
            STEPS.append("ok")
        return "ok", ""


def _record(kind: str, outcome: tuple[str, str]) -> None:
    OUTCOMES.append((kind, *outcome))
    if STRICT:
        assert outcome[0] in ("ok", "clear_error"), outcome[1]


def _one_blas_thread() -> Any:
    """Single-threaded BLAS: on a loaded machine threaded OpenBLAS makes the 4x4 Riccati
    solves of each construction 20 ms instead of 1 ms."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # pragma: no cover - a dependency
        return contextlib.nullcontext()
    return threadpool_limits(limits=1)


def _settings(n: int) -> settings:
    return settings(max_examples=n, derandomize=True, database=None, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
                    print_blob=False)


@pytest.fixture(scope="module", autouse=True)
def _fixed_constant_pool() -> None:
    """Every ``aeroctrl`` module imported before the first example is drawn.

    Hypothesis (6.x) sometimes draws a literal found in the source of the local modules
    imported so far (its constants pool, fixed per draw type at the first draw in a process);
    no setting switches that off.  Importing the whole package first makes the package's share
    of the pool, and so the derandomized examples, independent of which tests ran before in
    the same process.  (The test modules collected by the run still contribute theirs, and so
    do the benchmarks' peer modules only where their optional package -- the ``bench`` extra --
    is installed: without it they cannot be imported and are left out.)"""
    import importlib
    import pkgutil

    import aeroctrl

    for mod in pkgutil.walk_packages(aeroctrl.__path__, "aeroctrl."):
        if mod.name.rsplit(".", 1)[-1] == "__main__":  # __main__ would run the CLI
            continue
        try:
            importlib.import_module(mod.name)
        except ModuleNotFoundError as exc:  # an optional peer package (the bench extra)
            if exc.name is None or exc.name.split(".")[0] == "aeroctrl":
                raise


EXAMPLES = {"fast": 200, "osqp": 80, "osqp_sparse": 60, "casadi": 25, "reference": 10,
            "lqr": 200}


@pytest.mark.parametrize("backend", ["fast", "osqp", "osqp_sparse", "casadi", "reference"])
def test_mpc_contract(backend: str) -> None:
    @_settings(EXAMPLES[backend])
    @given(seed=st.integers(0, 2), kw=specs(True), calls=steps())
    def check(seed: int, kw: dict[str, Any], calls: list[tuple[Any, Any, Any]]) -> None:
        _record(backend, _exercise(backend, seed, kw, calls))

    with _one_blas_thread():
        check()


def test_lqr_contract() -> None:
    @_settings(EXAMPLES["lqr"])
    @given(seed=st.integers(0, 2), kw=specs(False), calls=steps())
    def check(seed: int, kw: dict[str, Any], calls: list[tuple[Any, Any, Any]]) -> None:
        _record("lqr", _exercise("lqr", seed, kw, calls))

    with _one_blas_thread():
        check()


@pytest.mark.parametrize("backend", ["fast", "osqp", "osqp_sparse", "casadi", "lqr"])
def test_reported_cases(backend: str) -> None:
    """The failures a hostile tester reported, one by one."""
    with _one_blas_thread():
        _reported_cases(backend)


def _reported_cases(backend: str) -> None:
    model = _model(0)
    make = (lambda **k: LQR(model, disturbance_inputs=[1], **k)) if backend == "lqr" else (
        lambda **k: MPC(model, H=10, disturbance_inputs=[1], backend=backend, **k))
    for name, bad in (("u_max", {"u_max": NAN}), ("rate_max", {"rate_max": NAN}),
                      ("Q", {"Q": NAN}), ("R", {"R": 0.0}), ("u_min", {"u_min": INF})):
        with pytest.raises(ValueError) as exc:
            make(**{"Q": 1.0, "u_max": 0.17, **bad})
        text = str(exc.value)
        assert "\n" not in text and text.startswith(name) and "allowed" in text, text
    assert "not finite" in str(pytest.raises(ValueError, make, Q=NAN).value)
    law = make(Q=1.0, u_max=0.17, rate_max=1.0)
    u0 = law.step(np.full(4, 0.01))
    for ref in ({"x_ref": np.full(4, NAN)}, {"u_ref": np.array([NAN])}):
        with pytest.raises(ValueError, match="must be finite"):
            law.step(np.ones(4), **ref)
    np.testing.assert_array_equal(law.u_prev, u0)
    assert np.isfinite(law.step(np.ones(4))).all()
    for meas in (0.5, None, np.zeros(3)):
        with pytest.raises(ValueError, match="measurement has shape"):
            law.step(meas)
    # bounds that exclude zero with a rate limit: the previous command starts at u_min
    with pytest.warns(UserWarning, match="exclude zero"):
        law = make(Q=1.0, u_min=np.radians(5), u_max=np.radians(10), rate_max=np.radians(1))
    assert law.u_prev[0] == np.radians(5)
    for x in (np.ones(4), -np.ones(4) * 100, np.zeros(4)):
        u = law.step(x)[0]
        assert np.radians(5) <= u <= np.radians(10)
    # a huge state: an honest status, a bounded command
    law = make(Q=1.0, u_max=0.17, rate_max=np.radians(20))
    u = law.step(np.full(4, 1e10))
    assert abs(u[0]) <= np.radians(20) * model.dt * (1 + 1e-12)
    if backend != "lqr" and law.info.status == 0:
        plan = law.plan[:, 0]
        moves = np.abs(np.diff(np.concatenate([[0.0], plan])))
        assert moves.max() <= np.radians(20) * model.dt * (1 + PLAN_TOL) + PLAN_TOL
