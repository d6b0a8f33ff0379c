"""Model predictive control of thesis eqs 6.5-6.9 on a (reduced) discrete-time model.

Notebook use::

    mpc = MPC(model, Q=1.0, R=1.0, H=60, u_max=np.radians(10))
    u = mpc.step(x)                     # the first move of the optimal plan (rad)

The problem (:class:`~aeroctrl.control.qp.MPCProblem`) is condensed once at construction
(:func:`~aeroctrl.control.qp.condense`: fixed Hessian and parameter maps); each ``step`` writes
the state (and the previous command, offsets, references, gust preview) into one parameter
vector and asks the backend for the plan, changing only vectors. The terminal weight defaults
to the DARE solution of the same stage cost, so that without active constraints the first move
equals the LQR command ``-K x`` for any horizon.

Backends, chosen by name (:data:`BACKENDS`): ``"fast"`` (the project's Numba dual active-set
solver, exact, warm-started), ``"osqp"`` (condensed) and ``"osqp_sparse"`` (states kept as
variables), ``"casadi"`` (a CasADi ``conic`` QP built once as a function), ``"reference"``
(cvxpy + Clarabel, slow, for verification).

Failure handling: a solve that is not optimal (iteration limit, infeasible terminal set,
numerical trouble) or returns a non-finite plan is counted, and the command is taken from the
previous optimal plan shifted by the steps since it was computed, or from the saturated LQR
(:class:`Fallback`), then limited to the hard input and rate bounds like every command. Soft
output/state bounds keep the QP feasible whatever the state.

Explicit state of an MPC object: the previous command ``u_prev``, the last optimal plan
``plan`` and its age, the backend's warm start (for ``"fast"`` the shifted active set), the
estimator's state and the counters; ``reset()`` clears them all.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from enum import Enum
from pathlib import Path
from time import perf_counter
from typing import TYPE_CHECKING, Any

import numpy as np

from ..lti import DiscreteLTI
from .backends.base import Backend, Status
from .law import ControlLaw
from .lqr import dare
from .model import ControlModel, _names, bound_vector, weight
from .qp import MPCProblem, ParametricQP, condense, condensed_bytes, sparse_qp

if TYPE_CHECKING:  # pragma: no cover
    from .codegen import CExport


class Fallback(Enum):
    """What a failed solve falls back to."""

    SHIFTED_PLAN = "shifted_plan"  # the previous plan shifted, then the saturated LQR
    LQR = "lqr"                    # the saturated (rate-limited) LQR at once


def _backend_classes() -> dict[str, type[Backend]]:
    from .backends.fast import FastBackend
    from .backends.osqp import OSQPBackend, OSQPSparseBackend

    out: dict[str, type[Backend]] = {"fast": FastBackend, "osqp": OSQPBackend,
                                     "osqp_sparse": OSQPSparseBackend}
    try:
        from .backends.casadi import CasadiBackend

        out["casadi"] = CasadiBackend
    except ImportError:  # pragma: no cover - casadi is a dependency
        pass
    from .backends.reference import ReferenceBackend

    out["reference"] = ReferenceBackend
    return out


BACKENDS = ("fast", "osqp", "osqp_sparse", "casadi", "reference")
"""Backend names accepted by :class:`MPC`."""


@dataclass
class SolveInfo:
    """Statistics of the last ``step``.

    Attributes
    ----------
    status
        :class:`~aeroctrl.control.backends.base.Status` of the QP solve.
    iterations
        Solver iterations.
    solve_time
        Seconds in the backend's solve.
    fallback
        The :class:`Fallback` used, or ``None`` when the plan was optimal.
    """

    status: Status = Status.FAILED
    iterations: int = 0
    solve_time: float = 0.0
    fallback: Fallback | None = None


def _check_horizon_memory(cm: ControlModel, horizon: int, cost_outputs: int) -> None:
    """Refuse a horizon whose condensed QP cannot fit in memory, before anything is allocated
    (:func:`~aeroctrl.control.qp.condensed_bytes`, a lower bound, against
    :func:`~aeroctrl.case.budget.memory_budget`: ``$AEROCTRL_MEMORY`` or the available memory).

    Raises
    ------
    TooLargeError
        One line naming ``H``, the estimate, the machine's memory and the longest horizon that
        fits.
    """
    from ..case.budget import _gib, memory_budget
    from ..errors import TooLargeError

    sizes = (cm.n, cm.m, cm.nw)
    need = condensed_bytes(*sizes, horizon, cost_outputs)
    budget, machine = memory_budget()
    if need <= budget:
        return
    lo, hi = 0, horizon  # the longest fitting horizon: need is increasing in H
    while hi - lo > 1:
        mid = (lo + hi) // 2
        lo, hi = (mid, hi) if condensed_bytes(*sizes, mid, cost_outputs) <= budget \
            else (lo, mid)
    fits = f"H <= {lo}" if lo else "no horizon of this model"
    raise TooLargeError(f"H = {horizon}: the condensed QP needs at least {_gib(need)} "
                        f"({cm.n} states, {cm.m} commanded and {cm.nw} disturbance inputs); "
                        f"{machine}; allowed: {fits} here (or set AEROCTRL_MEMORY)")


class MPC(ControlLaw):
    """Model predictive controller (thesis eqs 6.5-6.9).

    Parameters
    ----------
    model
        The controller's model (:class:`~aeroctrl.lti.DiscreteLTI`: explicit, in command form
        when its inputs act at the next step, see :mod:`aeroctrl.control.model`).
    Q
        State weight: scalar (``Q I``), diagonal ``(n,)`` or ``(n, n)``; ``None`` for none.
    R
        Input weight: scalar, ``(m,)`` or ``(m, m)``, positive definite.
    H
        Prediction horizon (steps, ``>= 1``); one whose condensed QP cannot fit in memory
        (:func:`~aeroctrl.control.qp.condensed_bytes` against ``$AEROCTRL_MEMORY`` or the
        available memory) is a one-line :class:`~aeroctrl.errors.TooLargeError`.
    Qy
        Output weight ``(p,)`` or ``(p, p)`` on ``y = C x + D u``, or ``None``.
    P
        Terminal weight ``(n, n)``; default the DARE solution of the stage cost.
    u_max, u_min
        Hard input bounds (model units, rad for a flap); ``u_min`` defaults to ``-u_max``.
    rate_max
        Hard input-rate bound (units per second; ``rate_max * dt`` per step), or ``None``.
    y_min, y_max, x_min, x_max
        Soft bounds on the predicted outputs (steps ``1..H-1``) and states (``1..H``), scalar
        or per channel, ``+-inf`` for none.
    soft_weights
        ``(linear, quadratic)`` penalty of each slack (output units).
    terminal_set
        ``(nf, n)`` matrix ``F`` of the hard terminal polyhedron ``F x_H <= 1`` (eq 6.9).
    disturbance_inputs
        Indices (or names) of the model inputs that are disturbances (the gust), never
        commanded (:meth:`~aeroctrl.control.model.ControlModel.of`: a gust-named input must
        be listed).
    preview
        Predict with the disturbance over the horizon given to ``step(..., preview=...)``.
    backend
        One of :data:`BACKENDS`, or a :class:`~aeroctrl.control.backends.base.Backend`
        subclass.
    backend_options
        Keyword arguments of the backend (e.g. ``{"solver": "qpoases"}`` for CasADi); for a
        named backend checked against the spec's tables
        (:func:`~aeroctrl.control.backend_options.check_backend_options`: the
        ``[mpc.options]`` keys, a few Python-only ones, any OSQP setting for the OSQP
        backends).
    prediction_enhancement, estimator, tracked_outputs
        Offset-free variants and output feedback (:class:`~aeroctrl.control.law.ControlLaw`).
    fallback
        :class:`Fallback` after a failed solve.

    Attributes
    ----------
    problem
        The :class:`~aeroctrl.control.qp.MPCProblem`.
    qp
        The condensed :class:`~aeroctrl.control.qp.ParametricQP`.
    K
        ``(m, n)`` LQR gain of the same stage cost (the fallback).
    plan
        ``(H, m)`` last optimal plan (explicit state, kept in the backend's solution).
    info
        :class:`SolveInfo` of the last step.
    """

    def __init__(self, model: DiscreteLTI | ControlModel, Q: object = None, R: object = 1.0,
                 H: int = 20, *, Qy: object = None, P: object = None, u_max: object = None,
                 u_min: object = None, rate_max: object = None, y_min: object = None,
                 y_max: object = None, x_min: object = None, x_max: object = None,
                 soft_weights: tuple[float, float] = (1.0e3, 1.0e3),
                 terminal_set: np.ndarray | None = None,
                 disturbance_inputs: Sequence[int | str] | None = None, preview: bool = False,
                 backend: str | type[Backend] = "fast",
                 backend_options: Mapping[str, Any] | None = None,
                 prediction_enhancement: bool = False, estimator: object = None,
                 tracked_outputs: Sequence[int] | None = None,
                 fallback: Fallback = Fallback.SHIFTED_PLAN) -> None:
        cm = ControlModel.of(model, disturbance_inputs)
        if (isinstance(H, bool) or not isinstance(H, int | float | np.integer | np.floating)
                or not np.isfinite(H) or int(H) != H or H < 1):
            raise ValueError(f"H = {H!r}: the horizon must be a positive integer (steps)")
        H = int(H)
        q = None if Q is None else weight(Q, cm.n, "Q")
        qy = None if Qy is None else weight(Qy, cm.p, "Qy")
        if q is None and qy is None:
            raise ValueError("MPC: give state weights Q or output weights Qy")
        r = weight(R, cm.m, "R")
        if np.linalg.eigvalsh(r).min() <= 0:
            raise ValueError("R: must be positive definite (allowed values: a scalar > 0, "
                             f"({cm.m},) positive diagonal or positive definite matrix)")
        _check_horizon_memory(cm, H, (cm.n if q is not None else 0)
                              + (cm.p if qy is not None else 0))
        super().__init__(cm, q, qy, r, u_max=u_max, u_min=u_min, rate_max=rate_max,
                         prediction_enhancement=prediction_enhancement, estimator=estimator,
                         tracked_outputs=tracked_outputs)
        if preview and cm.nw == 0:
            raise ValueError("preview = True needs disturbance_inputs (the gust input)")
        p_dare, self.K = dare(cm, q, qy, r)
        self.P = p_dare if P is None else weight(P, cm.n, "P")
        sw = np.asarray(soft_weights, dtype=object)
        try:
            lin, quad = (float(soft_weights[0]), float(soft_weights[1]))
        except (TypeError, ValueError, IndexError):
            lin = quad = np.nan
        if sw.shape != (2,) or not (0 <= lin < np.inf and 0 < quad < np.inf):
            raise ValueError(f"soft_weights = {soft_weights!r}: allowed values are (linear, "
                             "quadratic) finite numbers with linear >= 0, quadratic > 0")
        f = None if terminal_set is None else np.atleast_2d(np.asarray(terminal_set, float))
        if f is not None and (f.ndim != 2 or f.shape[1] != cm.n):
            raise ValueError(f"terminal_set: shape {f.shape}, expected (nf, {cm.n})")
        if f is not None and not np.all(np.isfinite(f)):
            raise ValueError("terminal_set: entries must be finite (the polyhedron F x_H <= 1)")
        self.horizon = H
        self.preview = bool(preview)
        try:
            self.fallback = Fallback(fallback)
        except ValueError:
            raise ValueError(f"fallback = {fallback!r}: allowed values are "
                             f"{', '.join(repr(f.value) for f in Fallback)} (or Fallback."
                             f"{', Fallback.'.join(f.name for f in Fallback)})") from None
        soft = {}
        for lo_name, hi_name, lo_v, hi_v, size in (("y_min", "y_max", y_min, y_max, cm.p),
                                                   ("x_min", "x_max", x_min, x_max, cm.n)):
            lo_b, hi_b = _soft(lo_v, size, lo_name, -1), _soft(hi_v, size, hi_name, 1)
            if lo_b is not None and hi_b is not None and np.any(lo_b > hi_b):
                i = int(np.argmax(lo_b > hi_b))
                raise ValueError(f"{lo_name} = {lo_b[i]:g} exceeds {hi_name} = {hi_b[i]:g} "
                                 f"(channel {i}): need {lo_name} <= {hi_name}")
            soft[lo_name], soft[hi_name] = lo_b, hi_b
        self.problem = MPCProblem(
            A=cm.A, B=cm.B, Bw=cm.Bw, C=cm.C, D=cm.D, Dw=cm.Dw, horizon=H, Q=q, Qy=qy, R=r,
            P=self.P, u_min=self.u_min, u_max=self.u_max, du_max=self.du_max,
            soft_linear=lin, soft_quadratic=quad, terminal_F=f, preview=self.preview, **soft)
        with np.errstate(all="ignore"):
            self.qp = condense(self.problem)
        if not all(np.all(np.isfinite(getattr(self.qp, k))) for k in ("P", "q0", "Q", "A")):
            raise ValueError("MPC: the condensed QP is not finite: the weights Q, Qy, R, P (or "
                             "the model over the horizon H) are too large for double "
                             "precision; scale them down")
        if isinstance(backend, str):
            from .backend_options import check_backend_options

            if backend not in BACKENDS:
                raise ValueError(f"backend = {backend!r}: allowed values are "
                                 f"{', '.join(BACKENDS)}")
            self.backend_options = check_backend_options(backend, backend_options)
        else:
            self.backend_options = dict(backend_options or {})
        self.backend = self._make_backend(backend, dict(self.backend_options))
        lay = self.problem.layout
        self._theta = np.zeros(lay.size)
        self._theta[lay.u_prev] = self._u_start
        self._lay = lay
        self._u_prev = self._theta[lay.u_prev]  # the law's previous command lives in theta
        self._plan_age = -1
        self.info = SolveInfo()
        from .backends.fast import FastBackend

        self._checks_plan = isinstance(self.backend, FastBackend)  # the kernel does it
        self._lean = (isinstance(self.backend, FastBackend) and self._pe is None
                      and self.estimator is None and self.target is None)
        self._sx = lay.x
        self._has_w = cm.nw > 0
        # the plain lean step (no preview buffer to fill): see step
        self._plain = self._lean and not self.preview
        if isinstance(self.backend, FastBackend):
            # the parameter vector lives in the backend's packed buffer (one call, one array)
            own = self.backend.theta
            own[:] = self._theta
            self._theta = own
            self._u_prev = own[lay.u_prev]
        self._xshape = (cm.n,)
        if isinstance(self.backend, FastBackend):
            # compile (or load from Numba's cache) now, not in the first step's timing
            from .._progress import compile_notice

            with compile_notice("MPC"):
                self._kernel, (self._kF,) = self.backend.step_entry_point()
                # the general path (estimators, references) calls fast_qp_solve itself: a
                # cache load of fast_qp_step does not give its callee a signature
                self.backend.entry_point()
            self._outs = self._new_outputs()
            self._lean_call = self._lean_tail()
        self._w_zero = np.zeros(cm.nw)  # the lean path's w_prev without a preview (never
        # written in place)
        if self._plain and type(self).step is MPC.step:
            # the plain lean step as a closure (no attribute lookups for what never changes);
            # not when a subclass overrides step, which must stay in the call path
            self.step = self._plain_step()

    def __reduce_ex__(self, protocol: object) -> tuple:
        """Refuse copies and pickles: the law's parameter vector, previous command and the
        compiled solver's packed buffer are views of one array and its lean step is a closure
        over this object, so a copy would step the original or solve with stale data."""
        raise TypeError("MPC: a law cannot be copied or pickled (its solver's buffers are "
                        "shared views of one array); build another MPC with the same "
                        "arguments")

    def __repr__(self) -> str:
        cm = self.model
        lim = "" if self.u_max is None else \
            f", |u| <= {np.array2string(self.u_max, precision=4)}"
        rate = "" if self.rate_max is None else \
            f", rate <= {np.array2string(self.rate_max, precision=4)}/s"
        est = "state feedback" if self.estimator is None else type(self.estimator).__name__
        if self.prediction_enhancement:
            est = "prediction enhancement"
        return (f"MPC(H = {self.horizon}, {cm.n} states, inputs {_names(cm.input_names)}, "
                f"disturbances {_names(cm.disturbance_names) if cm.nw else 'none'}, "
                f"dt = {cm.dt * 1e3:.4g} ms{lim}{rate}, backend {type(self.backend).__name__}"
                f", {est}{', preview' if self.preview else ''})")

    @property
    def plan(self) -> np.ndarray:
        """``(H, m)`` the last optimal plan (a copy; the backend keeps it as its solution)."""
        return self.backend.x[:self.qp.n_plan].reshape(self.horizon, self.model.m).copy()

    def step(self, measurement: np.ndarray, preview: np.ndarray | None = None, *,
             x_ref: np.ndarray | None = None, u_ref: np.ndarray | None = None,
             y_ref: np.ndarray | None = None) -> np.ndarray:
        """The first move of the optimal plan for this sample, within the hard input and rate
        bounds.

        Parameters
        ----------
        measurement, preview, x_ref, u_ref, y_ref
            As :meth:`~aeroctrl.control.law.ControlLaw.step`; ``preview`` ``(k, nw)`` is the
            gust from this step on, zero-padded (or cut) to the horizon.
        """
        t0 = perf_counter()
        meas = measurement
        w_prev = self._w_zero
        # the plain lean step (fast backend, state feedback, no preview or reference, a
        # float64 state vector as it is: no NumPy call) goes straight to the compiled call
        if not (self._plain and preview is None and x_ref is None and u_ref is None
                and y_ref is None and type(meas) is _NDARRAY and meas.dtype is _F64
                and meas.shape == self._xshape):
            if self.preview and preview is None:
                self.counters.missing_preview += 1
            if not self._lean or x_ref is not None or u_ref is not None or y_ref is not None:
                return super().step(measurement, preview, x_ref=x_ref, u_ref=u_ref,
                                    y_ref=y_ref)
            # lean path of the fast backend: one Numba call solves, limits and stores u_prev
            if type(meas) is not _NDARRAY or meas.dtype is not _F64 \
                    or meas.shape != self._xshape:
                try:
                    meas = np.asarray(measurement, dtype=float)
                except (TypeError, ValueError):  # the general path says what was expected
                    return super().step(measurement, preview)
                if meas.shape != self._xshape:
                    raise ValueError(self._measurement_error(meas))
            if preview is not None and self._has_w:
                preview = self.check_preview(preview)
                if len(preview):
                    w_prev = preview[0]
            if self.preview:
                self._fill_preview(self._theta, preview)
        # one compiled call sets theta's state block, solves, limits the command, stores it
        # as u_prev (which it leaves untouched unless it solved) and writes it to u
        return self._lean_call(measurement, meas, preview, w_prev, t0)

    def _lean_tail(self):
        """The lean path's compiled call and bookkeeping, made once as a closure over the
        compiled entry point and its buffer: ``tail(measurement, x, preview, w_prev, t0)``
        writes the command to a row of a block allocated beforehand (no allocation per step;
        each step its own memory), counts, records the solve and returns the command; a
        failed solve goes to :meth:`ControlLaw.step <aeroctrl.control.law.ControlLaw.step>`
        (the fallbacks). The counters and the solve information are read from the law each
        call (``reset`` replaces them)."""
        kernel, buf = self._kernel, self._kF
        law_step = ControlLaw.step
        clock = perf_counter
        law = self

        def tail(measurement: Any, x: np.ndarray, preview: np.ndarray | None,
                 w_prev: np.ndarray, t0: float) -> np.ndarray:
            outs = law._outs
            u = outs.pop() if outs else law._next_output()
            code = kernel(buf, x, u)
            if code & 15:
                return law_step(law, measurement, preview)
            law.counters.steps += 1
            if code & 48:  # the limited command on a magnitude (16) or rate (32) limit
                law._count_code(code)
            else:
                law.saturated = False
            info = law.info
            info.status = _SOLVED
            info.iterations = code >> 6
            info.fallback = None
            law._plan_age = 0
            law._w_prev = w_prev
            law.last_time = info.solve_time = clock() - t0
            return u

        return tail

    def _plain_step(self):
        """:meth:`step` for the plain lean path (fast backend, state feedback, no preview):
        the same function, made once with the state's shape, the lean tail
        (:meth:`_lean_tail`) and the bound general :meth:`step` as closure variables instead
        of attribute lookups on every call (about 0.4 us of a 4.5 us closed-loop step here).
        Anything but a float64 state of the model's size goes to :meth:`step` itself."""
        general = MPC.step.__get__(self)
        shape, w_zero, tail = self._xshape, self._w_zero, self._lean_call
        clock = perf_counter

        def step(measurement: np.ndarray, preview: np.ndarray | None = None, *,
                 x_ref: np.ndarray | None = None, u_ref: np.ndarray | None = None,
                 y_ref: np.ndarray | None = None) -> np.ndarray:
            t0 = clock()
            if (preview is not None or x_ref is not None or u_ref is not None
                    or y_ref is not None or type(measurement) is not _NDARRAY
                    or measurement.dtype is not _F64 or measurement.shape != shape):
                return general(measurement, preview, x_ref=x_ref, u_ref=u_ref, y_ref=y_ref)
            return tail(measurement, measurement, None, w_zero, t0)

        step.__doc__ = MPC.step.__doc__
        step.__qualname__ = "MPC.step"
        return step

    def _count_code(self, code: int) -> None:
        """Record a lean step's limited command on a magnitude (code bit 16) or a rate (32)
        limit."""
        c = self.counters
        self.saturated = True
        c.saturated += 1
        c.on_input_limit += (code >> 4) & 1
        c.on_rate_limit += (code >> 5) & 1

    def _next_output(self) -> np.ndarray:
        """The first command of a new output block (the previous one is used up)."""
        self._outs = self._new_outputs()
        return self._outs.pop()

    def _new_outputs(self) -> list[np.ndarray]:
        """The lean step's next :data:`_OUTPUT_BLOCK` commands: rows of one new block, in the
        order ``list.pop`` hands them out (each a distinct writable ``(m,)`` array)."""
        rows = list(np.zeros((_OUTPUT_BLOCK, self.model.m)))
        rows.reverse()
        return rows

    def _fill_preview(self, th: np.ndarray, preview: np.ndarray | None) -> None:
        h, nw = self.horizon, self.model.nw
        buf = th[self._lay.preview].reshape(h, nw)
        buf[:] = 0.0
        if preview is None:
            return
        w = preview[:h]  # checked by the caller (check_preview)
        buf[:len(w)] = w

    def _make_backend(self, backend: str | type[Backend], options: dict) -> Backend:
        classes = _backend_classes()
        self.backend_name = backend if isinstance(backend, str) else next(
            (k for k, v in classes.items() if v is backend), None)
        if isinstance(backend, str):
            if backend not in classes:
                raise ValueError(f"backend = {backend!r}: allowed values are "
                                 f"{', '.join(classes)}")
            cls = classes[backend]
        elif isinstance(backend, type) and issubclass(backend, Backend):
            cls = backend
        else:
            raise TypeError(f"backend: a name or a Backend subclass, not {backend!r}")
        qp: ParametricQP = self.qp if cls.formulation == "condensed" else sparse_qp(
            self.problem)
        return cls(qp, self.problem, **options)

    # --- per step -----------------------------------------------------------------------------
    def theta(self, x: np.ndarray, offset: np.ndarray | None = None,
              x_ref: np.ndarray | None = None, u_ref: np.ndarray | None = None,
              y_ref: np.ndarray | None = None, preview: np.ndarray | None = None,
              u_prev: np.ndarray | None = None) -> np.ndarray:
        """The parameter vector of the QP for these values (a new array; for verification
        and for driving a backend directly).

        Parameters
        ----------
        x
            ``(n,)`` state of the controller's model.
        offset
            ``(n,)`` constant state offset ``e``; default zero.
        x_ref, u_ref, y_ref
            References ``(n,)``, ``(m,)``, ``(p,)``; default zero.
        preview
            ``(k, nw)`` disturbance from this step on (with ``preview=True``).
        u_prev
            ``(m,)`` previous command; default the law's.
        """
        th = np.zeros(self._lay.size)
        if preview is not None:
            preview = self.check_preview(preview)
        self._fill(th, x, offset, x_ref, u_ref, y_ref, preview,
                   self._u_prev.copy() if u_prev is None else u_prev)
        return th

    def _fill(self, th, x, offset, x_ref, u_ref, y_ref, preview, u_prev) -> None:
        lay = self._lay
        th[lay.x] = x
        th[lay.u_prev] = u_prev
        th[lay.offset] = 0.0 if offset is None else offset
        th[lay.x_ref] = 0.0 if x_ref is None else x_ref
        th[lay.u_ref] = 0.0 if u_ref is None else u_ref
        th[lay.y_ref] = 0.0 if y_ref is None else y_ref
        if self.preview:
            self._fill_preview(th, preview)

    def _command(self, x, offset, x_ref, u_ref, preview, y_ref=None) -> np.ndarray:
        th = self._theta
        self._fill(th, x, offset, x_ref, u_ref, y_ref, preview, self._u_prev)
        t0 = perf_counter()
        st = self.backend.solve(th, True)
        self.info.solve_time = perf_counter() - t0
        th[self._lay.offset.start:self._lay.y_ref.stop] = 0.0  # the lean path expects zeros
        self.info.status = Status(st)
        self.info.iterations = self.backend.iterations
        nu = self.qp.n_plan
        v = self.backend.x
        if st == 0 and not np.all(np.isfinite(v[:nu])):
            st = Status.NUMERICAL
        elif st == 0 and not self._checks_plan and self._plan_violation(v[:nu]):
            st = Status.INACCURATE
        self.info.status = Status(st)
        if st == 0:
            self._plan_age = 0
            self.info.fallback = None
            return v[:self.model.m].copy()
        return self._fall_back(x, x_ref, u_ref)

    def _plan_violation(self, plan: np.ndarray) -> bool:
        """Whether a plan ``(H m,)`` breaks a hard input or rate bound by more than
        :data:`~aeroctrl.control.backends.fast.PLAN_TOLERANCE` ``(1 + |u|)`` (the same test
        as the fast backend's kernel)."""
        from .backends.fast import PLAN_TOLERANCE

        m = self.model.m
        u = plan.reshape(self.horizon, m)
        tol = PLAN_TOLERANCE * (1.0 + np.abs(u))
        bad = False
        if self.u_max is not None:
            bad = bool(np.any(u > self.u_max + tol) or np.any(u < self.u_min - tol))
        if self.du_max is not None and not bad:
            steps = np.diff(np.vstack([self._u_prev, u]), axis=0)
            bad = bool(np.any(np.abs(steps) > self.du_max + tol))
        return bad

    def _fall_back(self, x, x_ref, u_ref) -> np.ndarray:
        """The command after a failed solve (the backend's solution buffer still holds the
        last optimal plan: backends write it only on success)."""
        self.counters.solver_failures += 1
        self.backend.reset()
        if (self.fallback is Fallback.SHIFTED_PLAN and 0 <= self._plan_age
                and self._plan_age + 1 < self.horizon):
            self._plan_age += 1
            self.counters.fallback_shifted_plan += 1
            self.info.fallback = Fallback.SHIFTED_PLAN
            m = self.model.m
            u = self.backend.x[self._plan_age * m:(self._plan_age + 1) * m].copy()
            if np.all(np.isfinite(u)):
                return u
        self._plan_age = -1
        self.counters.fallback_lqr += 1
        self.info.fallback = Fallback.LQR
        dx = x if x_ref is None else x - x_ref
        u = -(self.K @ dx)
        return u if u_ref is None else u + u_ref

    def reset(self) -> None:
        """Clear the previous command, plan, warm start, estimator and counters."""
        super().reset()
        self.backend.reset()
        self.backend.x[:] = 0.0
        self._plan_age = -1
        self.info = SolveInfo()

    # --- design data ---------------------------------------------------------------------------
    def _design(self) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        if self.backend_name is None:
            raise TypeError(f"save: the backend {type(self.backend).__name__} has no name in "
                            f"BACKENDS ({', '.join(BACKENDS)}); it cannot be saved by name")
        arrays, meta = super()._design()
        pr = self.problem
        arrays["P"] = self.P
        for k in ("y_min", "y_max", "x_min", "x_max"):
            if getattr(pr, k) is not None:
                arrays[k] = getattr(pr, k)
        if pr.terminal_F is not None:
            arrays["terminal_set"] = pr.terminal_F
        meta.update(horizon=self.horizon, preview=self.preview, backend=self.backend_name,
                    backend_options=self.backend_options, fallback=self.fallback.value,
                    soft_weights=[pr.soft_linear, pr.soft_quadratic])
        return arrays, meta

    @classmethod
    def _from_design(cls, cm: ControlModel, a: dict[str, np.ndarray], d: dict[str, Any],
                     kw: dict[str, Any]) -> MPC:
        return cls(cm, a.get("Q"), a["R"], int(d["horizon"]), P=a["P"],
                   y_min=a.get("y_min"), y_max=a.get("y_max"), x_min=a.get("x_min"),
                   x_max=a.get("x_max"), soft_weights=tuple(d["soft_weights"]),
                   terminal_set=a.get("terminal_set"), preview=bool(d["preview"]),
                   backend=d["backend"], backend_options=d["backend_options"],
                   fallback=Fallback(d["fallback"]), **kw)

    def to_c(self, outdir: str | Path, **options: Any) -> CExport:
        """Export this controller as library-free C99 (``NAME.h``/``NAME.c``): estimator,
        target, condensed QP, dual active-set solver, fallback and limits
        (:func:`aeroctrl.control.codegen.export_c`).

        Parameters
        ----------
        outdir
            Directory of the two files.
        **options
            ``name``, ``precision`` (``"double"``/``"float"``), ``max_iterations``.
        """
        from .codegen import export_c

        return export_c(self, outdir, **options)

    # --- verification helpers -------------------------------------------------------------
    def solve_plan(self, theta: np.ndarray) -> tuple[np.ndarray, Status]:
        """Solve the QP at ``theta`` without touching the law's state (cold backend start):
        the plan ``(H, m)`` and the status.

        Parameters
        ----------
        theta
            ``(ntheta,)`` parameters (e.g. from :meth:`theta`).
        """
        saved = self.backend.x.copy()
        self.backend.reset()
        st = self.backend.solve(np.asarray(theta, float), False)
        plan = self.backend.x[:self.qp.n_plan].reshape(self.horizon, self.model.m).copy()
        self.backend.reset()
        self.backend.x[:] = saved
        return plan, Status(st)

    def cost(self, plan: np.ndarray, theta: np.ndarray) -> float:
        """The objective of eq 6.5 (with slack penalties) of ``plan`` at ``theta``.

        Parameters
        ----------
        plan
            ``(H, m)`` inputs.
        theta
            ``(ntheta,)`` parameters.
        """
        return self.problem.cost(plan, theta)


_SOLVED = Status.SOLVED
_NDARRAY = np.ndarray
_OUTPUT_BLOCK = 512
"""Commands the lean step's output block holds (the block's views are made at once, about
70 us every 512 steps, instead of one array, about 0.5 us, per step)."""
_F64 = np.dtype(np.float64)
"""The lean path's state type: a float64 array in native byte order (else converted)."""


def _soft(value: object, size: int, name: str, side: int) -> np.ndarray | None:
    """A soft bound per channel: finite, or ``+inf`` for an upper (``side = 1``), ``-inf``
    for a lower bound (``side = -1``) meaning none."""
    v = bound_vector(value, size, name)
    if v is not None and np.any(v == -side * np.inf):
        word = "+inf" if side < 0 else "-inf"
        ok = "-inf" if side < 0 else "+inf"
        raise ValueError(f"{name} = {word}: no value can meet it; allowed values are finite "
                         f"numbers or {ok} (no bound), output or state units")
    return v
