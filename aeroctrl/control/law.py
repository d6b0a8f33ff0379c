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

The command contract (every MPC backend and the LQR): whatever a Python caller passes, ``step``
returns a finite ``(m,)`` command within the hard input bounds ``[u_min, u_max]`` and within
``rate_max dt`` of the previous command, or raises a one-line ``ValueError``. The rules:

* construction refuses, naming the argument and the allowed values: a NaN anywhere,
  ``u_max = -inf`` or ``u_min = +inf`` (an empty range), ``u_min > u_max``, ``rate_max <= 0``,
  non-finite, negative or indefinite weights, ``R`` not positive definite, weights too far
  apart for a finite Riccati solution or condensed QP;
* the previous command starts (after construction and ``reset``) at the admissible value
  nearest zero, ``clip(0, u_min, u_max)``, so that bounds excluding zero with a rate limit
  (``u_min = 5 deg, u_max = 10 deg, rate_max = 1 deg/s``) are feasible from the first step; a
  :class:`~aeroctrl.control.model.ControlWarning` says so at construction. Each command is
  rate-limited about the previous one and then saturated at the magnitude bounds, so every
  later command is in the bounds and the rate window always meets them;
* a non-finite **measurement** (a sensor dropout) holds the previous command (counted,
  ``counters.nonfinite_measurements``); a non-finite **reference** (``x_ref``, ``u_ref``,
  ``y_ref``) or preview, and a measurement or reference of the wrong shape (``step(0.5)``,
  ``step(None)``), is a ``ValueError`` that leaves the law's state unchanged;
* a command that comes out non-finite from finite data (an overflow without input bounds)
  holds the previous command (``counters.nonfinite_commands``);
* MPC solver statuses are honest: a solve whose plan breaks a hard input or rate bound by more
  than :data:`~aeroctrl.control.backends.fast.PLAN_TOLERANCE` ``(1 + |u|)`` -- round-off at
  extreme scales such as a state of 1e10 -- is reported as ``Status.INACCURATE`` and falls
  back like any failed solve.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from time import perf_counter
from typing import Any

import numpy as np

from .estimation import Estimate, PredictionEnhancement, SteadyStateTarget
from .model import ControlModel, ControlWarning, _names, check_input_bound, limit_vector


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
        Commands on any limit, magnitude or rate (within 1e-9 relative, before or after
        limiting): ``on_input_limit`` or ``on_rate_limit`` or both. The closed-loop metric
        ``saturation_fraction`` (:func:`aeroctrl.sim.performance.metrics`) is the same
        event's share of the samples, ``input_limit_fraction`` and ``rate_limit_fraction``
        those of the other two.
    on_input_limit
        Commands on a magnitude limit (``u_min``, ``u_max``).
    on_rate_limit
        Commands on the rate limit about the previous command (``rate_max``).
    nonfinite_measurements
        Measurements with a NaN or infinity (the previous command was held).
    nonfinite_commands
        Commands that came out non-finite from finite data (an overflow, e.g. ``-K x`` at
        ``|x| ~ 1e308`` without input bounds): the previous command was held.
    missing_preview
        Steps of a law built with ``preview=True`` that were given no preview (it predicted
        with a zero disturbance).
    """

    steps: int = 0
    solver_failures: int = 0
    fallback_shifted_plan: int = 0
    fallback_lqr: int = 0
    saturated: int = 0
    on_input_limit: int = 0
    on_rate_limit: int = 0
    nonfinite_measurements: int = 0
    nonfinite_commands: int = 0
    missing_preview: int = 0

    def as_dict(self) -> dict[str, int]:
        return dict(self.__dict__)


class ControlLaw:
    """Base class of :class:`~aeroctrl.control.mpc.MPC` and :class:`~aeroctrl.control.lqr.LQR`
    (the command contract and its rules: see the module docstring).

    Parameters
    ----------
    cm
        The split standard-form model.
    Q, Qy, R
        Validated weights (``None`` where absent).
    u_max, u_min
        Hard input bounds (model units; ``u_min`` defaults to ``-u_max``): finite, or
        ``+inf``/``-inf`` for none; never NaN.
    rate_max
        Hard input-rate bound in units per second (converted with the model's sample time):
        positive, finite or ``+inf``.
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
        ``(m,)`` the last command (explicit state; after ``reset`` the admissible value nearest
        zero, ``clip(0, u_min, u_max)``; a copy).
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
        hi = limit_vector(u_max, m, "u_max", "upper")
        lo = limit_vector(u_min, m, "u_min", "lower")
        if lo is None and hi is not None:
            if np.any(hi < 0):
                i = int(np.argmax(hi < 0))
                raise ValueError(f"u_max = {hi[i]:g} (input {i}) with u_min omitted (u_min = "
                                 "-u_max): the range is empty; allowed values are u_max >= 0, "
                                 "or give u_min <= u_max")
            lo = -hi
        if hi is None and lo is not None:
            hi = np.full(m, np.inf)
        if hi is not None and np.any(lo > hi):
            i = int(np.argmax(lo > hi))
            raise ValueError(f"u_min = {lo[i]:g} exceeds u_max = {hi[i]:g} (input {i}): allowed "
                             "values are u_min <= u_max")
        check_input_bound(hi, cm.input_names, "u_max", 1.0, "rad")
        if u_min is not None:
            check_input_bound(lo, cm.input_names, "u_min", 1.0, "rad")
        self.u_max, self.u_min = hi, lo
        rate = limit_vector(rate_max, m, "rate_max", "rate")
        check_input_bound(rate, cm.input_names, "rate_max", 2.0 * np.pi, "rad/s")
        self.rate_max = rate
        self.du_max = None if rate is None else rate * cm.dt  # per step
        # the previous command after construction and reset: the admissible value nearest
        # zero, so that the first command can meet the magnitude and the rate bounds together
        self._u_start = np.zeros(m) if lo is None else np.clip(0.0, lo, hi)
        if np.any(self._u_start != 0.0):
            i = int(np.argmax(self._u_start != 0.0))
            warnings.warn(f"u_min = {lo[i]:g}, u_max = {hi[i]:g} (input {i}) exclude zero: the "
                          f"previous command starts at {self._u_start[i]:g}, the admissible "
                          "value nearest zero (see ControlLaw)", ControlWarning, stacklevel=3)
        if prediction_enhancement and estimator is not None:
            raise ValueError("prediction_enhancement is for state feedback; with an output "
                             "estimator use a DisturbanceObserver for offset-free control")
        self.prediction_enhancement = bool(prediction_enhancement)
        self.tracked_outputs = None if tracked_outputs is None else tuple(
            int(i) for i in tracked_outputs)
        self._pe = PredictionEnhancement(cm) if prediction_enhancement else None
        self.estimator = estimator
        if estimator is not None:
            _check_estimator(estimator, cm)
        wants_target = (prediction_enhancement or tracked_outputs is not None
                        or getattr(estimator, "has_disturbance", False))
        self.target = (SteadyStateTarget(cm, Q, Qy, R, tracked_outputs or ())
                       if wants_target else None)
        self._u_prev = self._u_start.copy()
        self._w_prev = np.zeros(cm.nw)
        self.counters = Counters()
        self.last_time = 0.0
        self.saturated = False
        if estimator is None:
            self._meas_shape, self._meas_also = (cm.n,), ()
        else:
            o = getattr(estimator, "outputs", None)
            k = cm.p if o is None else len(o)
            self._meas_shape = (k,)
            self._meas_also = ((cm.p,),) if k != cm.p else ()

    @property
    def measurement_names(self) -> tuple[str, ...]:
        """What ``step`` takes: the measured outputs' names with an estimator, else ``()``
        (the model's states)."""
        if self.estimator is None:
            return ()
        names = self.model.output_names
        o = getattr(self.estimator, "outputs", None)
        if not names:
            return ()
        return tuple(names[i] for i in (range(len(names)) if o is None else o))

    def _measurement_error(self, meas: np.ndarray) -> str:
        who = type(self).__name__
        if self.estimator is None:
            return (f"{who}.step: measurement has shape {meas.shape}, expected "
                    f"{self._meas_shape}: this {who} uses state feedback on the {self.model.n} "
                    "states of its model; pass the controller's state (in run_closed_loop: "
                    "measure='state' or a state map, e.g. workflows.gla.StateMap for a ROM on "
                    "the nonlinear plant)")
        names = self.measurement_names
        what = f"the measured outputs {_names(names)}" if names else \
            f"the {self._meas_shape[0]} measured outputs"
        hint = (f"measure={list(names)}" if names else "measure=<a function (plant, y) -> the "
                "measured outputs>")
        return (f"{who}.step: measurement has shape {meas.shape}, expected "
                f"{self._meas_shape}: {what} of its estimator; pass them (in run_closed_loop: "
                f"{hint})")

    def check_preview(self, preview: object) -> np.ndarray:
        """A preview as a ``(k, nw)`` array, or a one-line error naming the expected shape.

        Parameters
        ----------
        preview
            ``(k, nw)`` disturbance inputs from this step on, or ``(k,)`` for one disturbance
            input.
        """
        nw = self.model.nw
        try:
            p = np.asarray(preview, dtype=float)
        except (TypeError, ValueError):
            p = np.zeros((0, 0, 0))
        if p.ndim == 1 and nw == 1:
            p = p[:, None]
        if p.ndim != 2 or p.shape[1] != nw:
            names = _names(self.model.disturbance_names) if nw else "none"
            raise ValueError(f"preview: shape {p.shape}, expected (k, {nw}): k samples from "
                             f"this step on of the disturbance inputs {names}")
        if not np.all(np.isfinite(p)):
            k = int(np.argmax(~np.all(np.isfinite(p), axis=1)))
            raise ValueError(f"preview: sample {k} is not finite ({p[k].tolist()}): the "
                             "disturbance preview must be finite")
        return p

    def _as_measurement(self, measurement: object) -> np.ndarray:
        """The measurement as a float array of an accepted shape, or the one-line error."""
        try:
            meas = np.asarray(measurement, dtype=float)
        except (TypeError, ValueError):
            meas = np.zeros(0)
        if measurement is None or (meas.shape != self._meas_shape
                                   and meas.shape not in self._meas_also):
            raise ValueError(self._measurement_error(np.asarray(measurement, dtype=object)))
        return meas

    def _reference(self, value: object, size: int, name: str) -> np.ndarray | None:
        """A per-step reference as a finite ``(size,)`` array (a scalar for one channel), or
        ``None``; else a one-line ``ValueError`` (a NaN reference is an error, not held)."""
        if value is None:
            return None
        who = f"{type(self).__name__}.step"
        try:
            v = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"{who}: {name} = {value!r:.40}: allowed values are ({size},) "
                             "finite numbers") from None
        if v.ndim == 0 and size == 1:
            v = v.reshape(1)
        if v.shape != (size,):
            raise ValueError(f"{who}: {name} has shape {v.shape}, expected ({size},) finite "
                             "numbers")
        if not np.all(np.isfinite(v)):
            i = int(np.argmax(~np.isfinite(v)))
            raise ValueError(f"{who}: {name}[{i}] = {v[i]}: references must be finite (a "
                             "non-finite reference is an error; a non-finite measurement holds "
                             "the previous command)")
        return v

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
        ``(m,)`` command within the input and rate limits (never NaN, see :class:`ControlLaw`
        for the rules).

        Raises
        ------
        ValueError
            A measurement of the wrong shape (or ``None``), a reference or preview of the wrong
            shape or with a NaN or infinite entry; the law's state is left unchanged.
        """
        t0 = perf_counter()
        meas = self._as_measurement(measurement)
        cm = self.model
        x_ref = self._reference(x_ref, cm.n, "x_ref")
        u_ref = self._reference(u_ref, cm.m, "u_ref")
        y_ref = self._reference(y_ref, cm.p, "y_ref")
        if preview is not None and cm.nw:
            preview = self.check_preview(preview)
        self.counters.steps += 1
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
        if not np.all(np.isfinite(u)):  # e.g. -K x overflowing without bounds: hold
            self.counters.nonfinite_commands += 1
            u = self._u_prev.copy()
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
        """Rate limit about the previous command, then saturate at the magnitude bounds (which
        win should the two ever conflict); records whether the command lies on a limit
        (``saturated``)."""
        lo, hi = self.u_min, self.u_max
        if self.du_max is None and lo is None:
            self.saturated = False
            return u
        self._count_limits(u)
        if self.du_max is not None:
            u = np.minimum(np.maximum(u, self._u_prev - self.du_max), self._u_prev + self.du_max)
        if lo is not None:
            u = np.minimum(np.maximum(u, lo), hi)
        return u

    def _count_limits(self, u: np.ndarray, u_prev: np.ndarray | None = None) -> None:
        """Count a command (before or after limiting) on a magnitude or a rate limit."""
        tol = 1e-9 * (1.0 + np.abs(u))
        mag = rate = False
        if self.u_max is not None:
            mag = bool(np.any(u >= self.u_max - tol) or np.any(u <= self.u_min + tol))
        if self.du_max is not None:
            prev = self._u_prev if u_prev is None else u_prev
            rate = bool(np.any(u >= prev + self.du_max - tol)
                        or np.any(u <= prev - self.du_max + tol))
        c = self.counters
        self.saturated = mag or rate
        c.saturated += self.saturated
        c.on_input_limit += mag
        c.on_rate_limit += rate

    @property
    def u_prev(self) -> np.ndarray:
        return self._u_prev.copy()

    def _remember(self, u: np.ndarray, preview: np.ndarray | None) -> None:
        self._u_prev[:] = u
        if self.model.nw:
            if preview is not None and len(preview):
                self._w_prev = self.check_preview(preview)[0]
            else:
                self._w_prev = np.zeros(self.model.nw)

    def hold(self, u: np.ndarray) -> None:
        """Record a command applied outside the law (a pilot's pulse, a manual override): the
        next :meth:`step`'s rate limit, input increment and estimator prediction start from it.

        Parameters
        ----------
        u
            ``(m,)`` applied command (the model's input units: rad for surfaces), finite; it
            may lie outside the law's magnitude bounds (it is what was applied).

        Raises
        ------
        ValueError
            A command of the wrong shape or with a NaN or infinite entry.
        """
        m = self.model.m
        try:
            v = np.asarray(u, dtype=float)
        except (TypeError, ValueError):
            v = np.zeros(0)
        if v.ndim == 0 and m == 1:
            v = v.reshape(1)
        if v.shape != (m,) or not np.all(np.isfinite(v)):
            raise ValueError(f"{type(self).__name__}.hold: u = {u!r:.40}: allowed values are "
                             f"({m},) finite commands")
        self._u_prev[:] = v

    def reset(self) -> None:
        """Back to the initial state: the starting previous command (zero, or the admissible
        value nearest zero), estimators and counters cleared."""
        self._u_prev[:] = self._u_start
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


    # --- design data on disk -----------------------------------------------------------------
    def _design(self) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        cm = self.model
        arrays = {k: getattr(cm, k) for k in ("A", "B", "Bw", "C", "D", "Dw")}
        for k, v in (("Q", self.Q), ("Qy", self.Qy), ("R", self.R), ("u_min", self.u_min),
                     ("u_max", self.u_max), ("rate_max", self.rate_max)):
            if v is not None:
                arrays[k] = np.asarray(v, float)
        meta: dict[str, Any] = {
            "law": type(self).__name__, "dt": cm.dt, "inputs": list(cm.inputs),
            "disturbances": list(cm.disturbances), "input_names": list(cm.input_names),
            "output_names": list(cm.output_names),
            "disturbance_names": list(cm.disturbance_names),
            "prediction_enhancement": self.prediction_enhancement,
            "tracked_outputs": None if self.tracked_outputs is None else list(
                self.tracked_outputs), "estimator": None}
        est = self.estimator
        if est is not None:
            from .estimation import DisturbanceObserver, KalmanFilter

            if isinstance(est, KalmanFilter):
                meta["estimator"] = {"kind": "kalman", "outputs": est.outputs.tolist()}
                arrays["est_Qn"], arrays["est_Rn"] = (est.process_covariance,
                                                      est.measurement_covariance)
            elif isinstance(est, DisturbanceObserver):
                meta["estimator"] = {"kind": "disturbance_observer"}
                arrays.update(est_Bd=est.Bd, est_Cd=est.Cd, est_Qn=est.process_covariance,
                              est_Qd=est.disturbance_covariance,
                              est_Rn=est.measurement_covariance)
            else:
                raise TypeError(f"save: an estimator of type {type(est).__name__} cannot be "
                                "saved (KalmanFilter and DisturbanceObserver can)")
        return arrays, meta

    def save(self, path: str | Path, meta: dict[str, Any] | None = None) -> Path:
        """Save the design data -- the controller's model, weights, limits, horizon and
        settings, estimator covariances -- as a checksummed artifact
        (:func:`aeroctrl.io.save_artifact`, no pickle); :meth:`load` rebuilds the controller.

        The explicit state (previous command, plan, estimates, counters) is not saved: a
        loaded controller starts as after ``reset()``.

        Parameters
        ----------
        path
            Target file (``.npz``).
        meta
            Extra JSON-ready metadata (e.g. the case and ROM it was designed on).

        Returns
        -------
        Path
            ``path``.
        """
        from ..io import save_artifact

        arrays, m = self._design()
        return save_artifact(path, arrays, {"kind": DESIGN_KIND, "controller": m,
                                            "user": dict(meta or {})})

    @classmethod
    def load(cls, path: str | Path) -> ControlLaw:
        """Rebuild a controller of this class saved by :meth:`save` (``MPC.load``,
        ``LQR.load``; :func:`aeroctrl.control.load_controller` takes either).

        Parameters
        ----------
        path
            The ``.npz`` file.

        Raises
        ------
        aeroctrl.errors.ArtifactError
            Missing, corrupt or foreign file, or the design of another controller class.
        """
        from ..errors import ArtifactError
        from ..io import load_artifact

        a, meta = load_artifact(path)
        if meta.get("kind") != DESIGN_KIND:
            raise ArtifactError(f"{path}: holds a {meta.get('kind')!r} artifact, not a "
                                f"controller design ({DESIGN_KIND!r})")
        try:
            return cls._load_design(path, a, meta)
        except (KeyError, TypeError, IndexError, AttributeError) as exc:
            what = f"missing entry {exc}" if isinstance(exc, KeyError) else \
                (str(exc).splitlines() or [""])[0]
            raise ArtifactError(f"{path}: the design is incomplete or malformed "
                                f"({type(exc).__name__}: {what})") from None

    @classmethod
    def _load_design(cls, path: str | Path, a: dict[str, np.ndarray], meta: dict[str, Any]
                     ) -> ControlLaw:
        """:meth:`load` after the artifact's kind is checked (a missing entry raises
        ``KeyError``)."""
        from ..errors import ArtifactError
        from .estimation import DisturbanceObserver, KalmanFilter

        d = meta["controller"]
        law = cls
        if d["law"] != cls.__name__:
            raise ArtifactError(f"{path}: holds a {d['law']} design; load it with "
                                f"{d['law']}.load or aeroctrl.control.load_controller")
        cm = ControlModel(A=a["A"], B=a["B"], Bw=a["Bw"], C=a["C"], D=a["D"], Dw=a["Dw"],
                          dt=float(d["dt"]), inputs=tuple(d["inputs"]),
                          disturbances=tuple(d["disturbances"]),
                          input_names=tuple(d["input_names"]),
                          output_names=tuple(d["output_names"]),
                          disturbance_names=tuple(d["disturbance_names"]))
        est = None
        e = d["estimator"]
        if e is not None and e["kind"] == "kalman":
            est = KalmanFilter(cm, a["est_Qn"], a["est_Rn"], outputs=e["outputs"])
        elif e is not None:
            est = DisturbanceObserver(cm, None, a["est_Bd"], a["est_Cd"], a["est_Qn"],
                                      a["est_Qd"], a["est_Rn"])
        kw = {"Qy": a.get("Qy"), "u_max": a.get("u_max"), "u_min": a.get("u_min"),
              "rate_max": a.get("rate_max"), "estimator": est,
              "prediction_enhancement": d["prediction_enhancement"],
              "tracked_outputs": d["tracked_outputs"]}
        return law._from_design(cm, a, d, kw)

    @classmethod
    def _from_design(cls, cm: ControlModel, a: dict[str, np.ndarray], d: dict[str, Any],
                     kw: dict[str, Any]) -> ControlLaw:
        return cls(cm, a.get("Q"), a["R"], **kw)


DESIGN_KIND = "controller_design"
"""The ``kind`` of a saved controller design (:meth:`ControlLaw.save`)."""


def design_law(path: str | Path) -> str:
    """The controller class (``"MPC"``, ``"LQR"``) of a saved design.

    Parameters
    ----------
    path
        The ``.npz`` file of :meth:`ControlLaw.save`.
    """
    from ..errors import ArtifactError
    from ..io import load_artifact

    _, meta = load_artifact(path)
    if meta.get("kind") != DESIGN_KIND:
        raise ArtifactError(f"{path}: holds a {meta.get('kind')!r} artifact, not a "
                            f"controller design ({DESIGN_KIND!r})")
    law = meta.get("controller")
    law = law.get("law") if isinstance(law, dict) else None
    if law not in ("MPC", "LQR"):
        raise ArtifactError(f"{path}: the design names no controller class (controller.law "
                            f"= {law!r}; allowed values are 'MPC', 'LQR')")
    return str(law)


def _check_estimator(est: object, cm: ControlModel) -> None:
    em = getattr(est, "model", None)
    if em is None or not hasattr(est, "update"):
        raise TypeError("estimator: expected an object with update(y, u_prev, w_prev) and a "
                        "model attribute (KalmanFilter, DisturbanceObserver)")
    if (em.n, em.m, em.nw, em.p) != (cm.n, cm.m, cm.nw, cm.p):
        raise ValueError(f"estimator model has (n, m, nw, p) = {(em.n, em.m, em.nw, em.p)}, "
                         f"the law's has {(cm.n, cm.m, cm.nw, cm.p)}: build both from the "
                         "same model and disturbance_inputs")
