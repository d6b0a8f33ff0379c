"""What MPC and LQR share: limits, estimation, steady-state targets, counters, one ``step``.

A control law is a plain object with explicit state -- the previous command (for rate limits
and prediction enhancement), the estimator's state, the counters -- and one call per sample::

    u = law.step(measurement, preview=None)

``measurement`` is the state of the controller's model (full-state feedback, e.g. the reduced
state ``T x`` of a balanced ROM) unless an output estimator is attached, in which case it is
the measured outputs ``y``. Offset-free variants:

* ``prediction_enhancement=True`` (thesis 6.3): the offset between the measured state and the
  state the model predicted at the previous step, ``e[k] = x[k] - (A x[k-1] + B u[k-1] +
  Bw w[k-1])``, is held constant along the horizon (an additive state disturbance of the
  prediction) and the references are moved to the steady state it implies
  (:class:`~aeroctrl.control.estimation.SteadyStateTarget`);
* an :class:`~aeroctrl.control.estimation.DisturbanceObserver` estimator: the
  disturbance-augmented model, its observer and the same target calculation (Pannocchia &
  Bemporad 2007);
* a :class:`~aeroctrl.control.estimation.KalmanFilter` estimator: output feedback without a
  disturbance model.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from time import perf_counter

import numpy as np

from .estimation import Estimate, PredictionEnhancement, SteadyStateTarget
from .model import ControlModel, bound_vector


@dataclass
class Counters:
    """Events counted over the life of a law (cleared by ``reset``).

    Attributes
    ----------
    steps
        Calls of ``step``.
    solver_failures
        QP solves that did not return an optimal solution (MPC).
    fallback_shifted_plan, fallback_lqr
        Commands taken from the shifted previous plan / the saturated LQR after a failure.
    saturated
        Commands on an input or rate limit (within 1e-9 relative), before or after limiting.
    nonfinite_measurements
        Measurements with a NaN or infinity (the previous command was held).
    """

    steps: int = 0
    solver_failures: int = 0
    fallback_shifted_plan: int = 0
    fallback_lqr: int = 0
    saturated: int = 0
    nonfinite_measurements: int = 0

    def as_dict(self) -> dict[str, int]:
        return dict(self.__dict__)


class ControlLaw:
    """Base class of :class:`~aeroctrl.control.mpc.MPC` and :class:`~aeroctrl.control.lqr.LQR`.

    Parameters
    ----------
    cm
        The split standard-form model.
    Q, Qy, R
        Validated weights (``None`` where absent).
    u_max, u_min
        Input bounds (model units; ``u_min`` defaults to ``-u_max``).
    rate_max
        Input-rate bound in units per second (converted with the model's sample time).
    prediction_enhancement
        Estimate a constant state offset from the one-step prediction error (thesis 6.3).
    estimator
        An output estimator (``KalmanFilter``, ``DisturbanceObserver``) making ``step`` take
        the measured outputs; ``None`` for state feedback.
    tracked_outputs
        Output indices held at their reference in steady state by the target calculation.

    Attributes
    ----------
    model
        The :class:`~aeroctrl.control.model.ControlModel`.
    u_prev
        ``(m,)`` the last command (explicit state; zero after ``reset``; a copy).
    counters
        :class:`Counters`.
    last_time
        Seconds spent in the last ``step``.
    """

    def __init__(self, cm: ControlModel, Q: np.ndarray | None, Qy: np.ndarray | None,
                 R: np.ndarray, *, u_max: object = None, u_min: object = None,
                 rate_max: object = None, prediction_enhancement: bool = False,
                 estimator: object = None, tracked_outputs: Sequence[int] | None = None
                 ) -> None:
        self.model = cm
        self.Q, self.Qy, self.R = Q, Qy, R
        m = cm.m
        hi = bound_vector(u_max, m, "u_max")
        lo = bound_vector(u_min, m, "u_min")
        if lo is None and hi is not None:
            lo = -hi
        if hi is None and lo is not None:
            hi = np.full(m, np.inf)
        if hi is not None and np.any(lo > hi):
            raise ValueError(f"u_min {lo} exceeds u_max {hi}")
        self.u_max, self.u_min = hi, lo
        rate = bound_vector(rate_max, m, "rate_max")
        if rate is not None and np.any(rate <= 0):
            raise ValueError(f"rate_max = {rate}: must be positive")
        self.rate_max = rate
        self.du_max = None if rate is None else rate * cm.dt  # per step
        if prediction_enhancement and estimator is not None:
            raise ValueError("prediction_enhancement is for state feedback; with an output "
                             "estimator use a DisturbanceObserver for offset-free control")
        self.prediction_enhancement = bool(prediction_enhancement)
        self._pe = PredictionEnhancement(cm) if prediction_enhancement else None
        self.estimator = estimator
        if estimator is not None:
            _check_estimator(estimator, cm)
        wants_target = (prediction_enhancement or tracked_outputs is not None
                        or getattr(estimator, "has_disturbance", False))
        self.target = (SteadyStateTarget(cm, Q, Qy, R, tracked_outputs or ())
                       if wants_target else None)
        self._u_prev = np.zeros(m)
        self._w_prev = np.zeros(cm.nw)
        self.counters = Counters()
        self.last_time = 0.0
        self.saturated = False

    # --- the per-step pipeline ------------------------------------------------------------
    def step(self, measurement: np.ndarray, preview: np.ndarray | None = None, *,
             x_ref: np.ndarray | None = None, u_ref: np.ndarray | None = None,
             y_ref: np.ndarray | None = None) -> np.ndarray:
        """The command for this sample.

        Parameters
        ----------
        measurement
            ``(n,)`` state (state feedback) or ``(p,)`` measured outputs (with an estimator).
        preview
            ``(k, nw)`` disturbance inputs from this step on (the gust ahead), used by laws
            built with gust preview (and for the one-step prediction of estimators).
        x_ref, u_ref, y_ref
            Constant references of the states ``(n,)``, inputs ``(m,)`` and weighted outputs
            ``(p,)``; with a target calculation ``y_ref`` holds the tracked outputs' values
            (the other entries are ignored) and ``x_ref`` is not used.

        Returns
        -------
        ``(m,)`` command within the input and rate limits (never NaN).
        """
        t0 = perf_counter()
        self.counters.steps += 1
        meas = np.asarray(measurement, dtype=float)
        if not np.all(np.isfinite(meas)):
            self.counters.nonfinite_measurements += 1
            u = self._u_prev.copy()
            self._remember(u, preview)
            self.last_time = perf_counter() - t0
            return u
        est = self._estimate(meas)
        refs = self._references(est, x_ref, u_ref, y_ref)
        u = self._command(est.x, est.offset, refs[0], refs[1], preview, refs[2])
        u = self._limit(u)
        self._remember(u, preview)
        self.last_time = perf_counter() - t0
        return u

    def _estimate(self, meas: np.ndarray) -> Estimate:
        if self._pe is not None:
            return self._pe.update(meas, self._u_prev, self._w_prev)
        if self.estimator is not None:
            return self.estimator.update(meas, self._u_prev, self._w_prev)
        return Estimate(meas, None, None)

    def _references(self, est: Estimate, x_ref, u_ref, y_ref):
        if self.target is None:
            return x_ref, u_ref, y_ref
        xs, us = self.target.solve(est.offset, est.output_offset, y_ref, u_ref)
        cm = self.model
        return xs, us, cm.C @ xs + cm.D @ us

    def _command(self, x: np.ndarray, offset: np.ndarray | None, x_ref: np.ndarray | None,
                 u_ref: np.ndarray | None, preview: np.ndarray | None,
                 y_ref: np.ndarray | None = None) -> np.ndarray:
        raise NotImplementedError

    def _limit(self, u: np.ndarray) -> np.ndarray:
        """Rate limit about the previous command, then saturate; records whether the command
        lies on a limit (``saturated``)."""
        lo, hi = self.u_min, self.u_max
        if self.du_max is not None:
            lo_r, hi_r = self._u_prev - self.du_max, self._u_prev + self.du_max
            lo = lo_r if lo is None else np.maximum(lo, lo_r)
            hi = hi_r if hi is None else np.minimum(hi, hi_r)
        if lo is None:
            self.saturated = False
            return u
        tol = 1e-9 * (1.0 + np.abs(u))
        self.saturated = bool(np.any(u >= hi - tol) or np.any(u <= lo + tol))
        if self.saturated:
            self.counters.saturated += 1
        return np.minimum(np.maximum(u, lo), hi)

    @property
    def u_prev(self) -> np.ndarray:
        return self._u_prev.copy()

    def _remember(self, u: np.ndarray, preview: np.ndarray | None) -> None:
        self._u_prev[:] = u
        if self.model.nw:
            if preview is not None and len(preview):
                self._w_prev = np.asarray(preview, float).reshape(-1, self.model.nw)[0]
            else:
                self._w_prev = np.zeros(self.model.nw)

    def reset(self) -> None:
        """Back to the initial state: zero previous command, estimators and counters."""
        self._u_prev[:] = 0.0
        self._w_prev = np.zeros(self.model.nw)
        self.counters = Counters()
        self.saturated = False
        if self._pe is not None:
            self._pe.reset()
        if self.estimator is not None:
            self.estimator.reset()

    @property
    def limits(self) -> dict[str, object]:
        """The input and rate limits (model units, per second) for metrics."""
        return {"u_min": self.u_min, "u_max": self.u_max, "rate_max": self.rate_max}


def _check_estimator(est: object, cm: ControlModel) -> None:
    em = getattr(est, "model", None)
    if em is None or not hasattr(est, "update"):
        raise TypeError("estimator: expected an object with update(y, u_prev, w_prev) and a "
                        "model attribute (KalmanFilter, DisturbanceObserver)")
    if (em.n, em.m, em.nw, em.p) != (cm.n, cm.m, cm.nw, cm.p):
        raise ValueError(f"estimator model has (n, m, nw, p) = {(em.n, em.m, em.nw, em.p)}, "
                         f"the law's has {(cm.n, cm.m, cm.nw, cm.p)}: build both from the "
                         "same model and disturbance_inputs")
