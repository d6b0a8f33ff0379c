"""The closed-loop runner: any plant with ``step(u) -> y``, any controller with ``step``.

::

    gust = one_minus_cos(17.07, 20.0, front=0.0).samples(551, dt, 140.0)  # (N,) gust samples
    res = run_closed_loop(plant, mpc, gust)                       # output feedback, or ...
    res = run_closed_loop(plant, mpc, gust, measure=state_feedback(T))   # x_r = T x
    ol = run_closed_loop(plant, ZeroInput(1), gust, label="open loop")
    res.metrics(open_loop=ol, lqr=...)
    aeroctrl.plotting.plot_closed_loop([ol, res])                # the standard figure

A controller built with ``preview=True`` receives the gust ahead of the wing over its horizon
(gust preview); every other controller only sees its measurements.

What the controller measures (``measure=``): the plant's outputs (default), ``"state"`` (the
plant's state, full-state feedback), output names (``["root_bending_strain",
"root_torsion_strain"]``: those of the plant's outputs, in that order), or any function
``measure(plant, y)``. By default a controller with an estimator is given its measured outputs
by name when the plant has more (a ROM's two strains of the nonlinear plant's three outputs).

No silent misuse: a plant and a controller whose sample times differ are an error; a run in
which the controller fell back after failed solves, ran without the preview it was built for or
received non-finite measurements ends with a :class:`ClosedLoopWarning` that counts them.

At sample ``k`` the runner forms the controller's measurement from the plant's outputs ``y[k]``
(``measure(plant, y)``; by default ``y`` itself), times ``u[k] = controller.step(measurement,
preview=...)`` with :func:`time.perf_counter` around the Python call, logs both, and advances
the plant with ``y[k+1] = plant.step(u[k])``. The controller time therefore includes every
Python overhead of the call (estimators, limits, fallbacks), which is what a real-time loop pays.

Controllers: :class:`~aeroctrl.control.mpc.MPC`, :class:`~aeroctrl.control.lqr.LQR`,
:class:`~aeroctrl.sim.plants.ZeroInput` or anything with ``step(measurement, preview=None)``;
optional ``reset()``, ``horizon`` (preview length), ``info`` (``status``, ``fallback``) and
``counters``, which the runner records when present.
"""

from __future__ import annotations

import json
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from time import perf_counter
from typing import Any

import numpy as np

Measure = Callable[[Any, np.ndarray], np.ndarray]


class ClosedLoopWarning(UserWarning):
    """A closed-loop run that did not run as designed: solves that fell back, steps without the
    preview the controller was built for, non-finite measurements (counted in the message and
    in ``result.counters``)."""


def measured_outputs(names: Sequence[str] | str) -> Measure:
    """A measurement function that picks plant outputs by name, in the order given.

    Parameters
    ----------
    names
        Output names of the plant (``plant.output_names``), e.g. ``["root_bending_strain",
        "root_torsion_strain"]``.
    """
    names = (names,) if isinstance(names, str) else tuple(names)
    cache: dict[tuple[str, ...], np.ndarray] = {}

    def measure(plant: Any, y: np.ndarray) -> np.ndarray:
        have = _output_names(plant)
        idx = cache.get(have)
        if idx is None:
            if not have:
                raise ValueError(f"measure = {list(names)}: the plant has no output names; "
                                 "pass a function (plant, y) -> measurement")
            missing = [n for n in names if n not in have]
            if missing:
                raise ValueError(f"measure: no plant output named {missing}; the plant's "
                                 f"outputs are {list(have)}")
            idx = cache[have] = np.array([have.index(n) for n in names], int)
        return np.asarray(y, float)[idx]

    measure.names = names  # type: ignore[attr-defined]
    return measure


def _output_names(plant: Any) -> tuple[str, ...]:
    return (tuple(getattr(plant, "output_names", ()) or ())
            or tuple(getattr(getattr(plant, "model", None), "output_names", ()) or ()))


def _resolve_measure(measure: Measure | str | Sequence[str] | None, plant: Any,
                     controller: Any) -> Measure:
    if callable(measure):
        return measure
    if measure is None:
        want = tuple(getattr(controller, "measurement_names", ()) or ())
        have = _output_names(plant)
        if want and have and want != have and set(want) <= set(have):
            return measured_outputs(want)
        return output_feedback
    if isinstance(measure, str) and measure in ("state", "outputs"):
        return state_feedback() if measure == "state" else output_feedback
    if isinstance(measure, str | list | tuple) and all(isinstance(n, str) for n in
                                                      ([measure] if isinstance(measure, str)
                                                       else measure)):
        return measured_outputs(measure)
    raise TypeError(f"measure = {measure!r}: allowed are None (the outputs), 'state', "
                    "'outputs', output names, or a function (plant, y) -> measurement")


def _seconds(model: Any) -> float | None:
    if model is None:
        return None
    t = getattr(model, "time_step_seconds", None)
    if t is None:
        t = getattr(model, "dt", None)
    return None if t is None else float(t)


def state_feedback(transform: np.ndarray | None = None) -> Measure:
    """A measurement function for full-state feedback: ``T @ plant.state`` (e.g. the balancing
    transformation of a ROM, thesis 6.3), or the state itself.

    Parameters
    ----------
    transform
        ``(r, n)`` map ``T`` from the plant's state to the controller's (e.g. ``W^T`` of a
        ROM's projection); ``None`` for the state itself.
    """
    t = None if transform is None else np.asarray(transform, float)

    def measure(plant: Any, y: np.ndarray) -> np.ndarray:
        x = np.asarray(plant.state, float)
        return x if t is None else t @ x

    return measure


def output_feedback(plant: Any, y: np.ndarray) -> np.ndarray:
    """The default measurement: the plant's outputs.

    Parameters
    ----------
    plant
        The plant (unused).
    y
        ``(p,)`` its outputs at this sample, returned as they are.
    """
    return y


@dataclass
class ClosedLoopResult:
    """Time histories of one closed-loop run.

    Attributes
    ----------
    time
        ``(N,)`` s.
    outputs
        ``(N, p)`` plant outputs ``y[k]`` (before the command of sample ``k``).
    inputs
        ``(N, m)`` commands ``u[k]``.
    controller_time
        ``(N,)`` seconds per ``controller.step`` call (Python call included).
    status
        ``(N,)`` solve status per sample (``-1`` when the controller reports none).
    fallback
        ``(N,)`` whether the command came from a fallback.
    dt
        Sample time (s).
    label
        Name of the run (legend).
    limits
        The controller's input and rate limits (``u_min``, ``u_max``, ``rate_max``) or empty.
    counters
        The controller's counters at the end of the run, or empty.
    output_names, input_names
        Channel names.
    gust
        ``(N, nw)`` the gust samples the run was given, or ``None``.
    warnings
        What did not run as designed, one line each: the plant's range events (a local
        incidence beyond the attached-flow range of the nonlinear plant, its
        ``range_warnings``) and the controller's fallbacks, missing previews and non-finite
        measurements or commands (also issued as warnings).
    """

    time: np.ndarray
    outputs: np.ndarray
    inputs: np.ndarray
    controller_time: np.ndarray
    status: np.ndarray
    fallback: np.ndarray
    dt: float
    label: str = ""
    limits: dict[str, Any] = field(default_factory=dict)
    counters: dict[str, int] = field(default_factory=dict)
    output_names: tuple[str, ...] = ()
    input_names: tuple[str, ...] = ()
    gust: np.ndarray | None = None
    warnings: tuple[str, ...] = ()

    @property
    def steps(self) -> int:
        return len(self.time)

    def output(self, name: str) -> np.ndarray:
        """One output's history ``(N,)`` by name.

        Parameters
        ----------
        name
            One of :attr:`output_names`.
        """
        if name not in self.output_names:
            raise KeyError(f"output {name!r}: allowed {list(self.output_names)}")
        return self.outputs[:, self.output_names.index(name)]

    def __repr__(self) -> str:
        c = {k: v for k, v in self.counters.items() if v and k != "steps"}
        outs = list(self.output_names) or self.outputs.shape[1]
        ins = list(self.input_names) or self.inputs.shape[1]
        return (f"{type(self).__name__}({self.label!r}, {self.steps} steps of "
                f"{self.dt * 1e3:.4g} ms, outputs {outs}, inputs {ins}"
                f"{', counters ' + str(c) if c else ''})")

    def to_dict(self, histories: bool = True) -> dict[str, Any]:
        """JSON-ready dictionary (SI units: s, model output units, rad).

        Parameters
        ----------
        histories
            Include the time histories (else the labels, limits and counters only).
        """
        out: dict[str, Any] = {"label": self.label, "dt": self.dt, "steps": self.steps,
                               "output_names": list(self.output_names),
                               "input_names": list(self.input_names),
                               "limits": {k: (None if v is None else np.asarray(v).tolist())
                                          for k, v in self.limits.items()},
                               "counters": dict(self.counters),
                               "warnings": list(self.warnings)}
        if histories:
            out.update({"time": self.time.tolist(), "outputs": self.outputs.tolist(),
                        "inputs": self.inputs.tolist(),
                        "controller_time": self.controller_time.tolist(),
                        "status": self.status.tolist(),
                        "fallback": self.fallback.astype(int).tolist()})
            if self.gust is not None:
                out["gust"] = self.gust.tolist()
        return out

    def metrics(self, open_loop: ClosedLoopResult | None = None,
                lqr: ClosedLoopResult | None = None) -> dict[str, Any]:
        """:func:`aeroctrl.sim.performance.metrics` of this run.

        Parameters
        ----------
        open_loop, lqr
            Reference runs for the normalised norms, or ``None``.
        """
        from .performance import metrics

        return metrics(self, open_loop, lqr)


    def to_json(self, histories: bool = True) -> str:
        """:meth:`to_dict` as a JSON string (write it with :func:`aeroctrl.io.write_json_atomic`
        for an atomic file).

        Parameters
        ----------
        histories
            As :meth:`to_dict`.
        """
        return json.dumps(self.to_dict(histories))


def _short(value: object) -> str:
    text = repr(value).replace("\n", " ")
    return text if len(text) <= 60 else text[:55] + "..."


def run_closed_loop(plant: Any, controller: Any, gust: np.ndarray | int | None = None,
                    steps: int | None = None, *, dt: float | None = None,
                    preview: bool | np.ndarray | None = None,
                    measure: Measure | str | Sequence[str] | None = None,
                    label: str = "", output_names: Sequence[str] = (),
                    reset: bool = True, progress: bool = False) -> ClosedLoopResult:
    """Run the closed loop for ``steps`` samples.

    Parameters
    ----------
    plant
        Anything with ``step(u) -> y``; optionally ``reset() -> y0``, ``state``, ``dt``,
        ``n_outputs`` and ``set_disturbance(gust)`` (:class:`~aeroctrl.sim.plants.LinearPlant`).
    controller
        Anything with ``step(measurement, preview=None) -> u``.
    gust
        ``(N,)`` or ``(N, nw)`` disturbance inputs per sample (the gust, in the units of the
        models' gust input), or ``None``. A plant with ``set_disturbance`` is given it (so a
        linear plant flies through it); a plant that carries its own gust (the nonlinear plant
        built with ``gust=``) is not, and the samples are then only what a previewing
        controller knows of the gust. An integer is taken as ``steps`` (no gust).
    steps
        Number of samples ``N`` (default ``len(gust)``).
    dt
        Sample time (s); default ``plant.dt``, else the controller model's.
    preview
        Whether the controller is given the gust ahead: sample ``k`` passes rows ``k .. k + H -
        1`` of the gust (``H`` the controller's horizon, zero-padded). ``None`` (default): when
        the controller was built with ``preview=True``. An array ``(M, nw)`` is passed in
        windows instead of the gust (e.g. an imperfect forecast).
    measure
        What the controller measures: ``None`` (default: the outputs, :func:`output_feedback`;
        a controller with an estimator gets its measured outputs by name from a plant with
        more), ``"state"`` (:func:`state_feedback`), ``"outputs"``, output names
        (:func:`measured_outputs`), or ``measure(plant, y) -> measurement`` (e.g.
        :func:`state_feedback` with a ROM's restriction).
    label
        Name stored in the result.
    output_names
        Output names (default ``plant.output_names`` or ``plant.model.output_names``).
    reset
        Call ``plant.reset()`` and ``controller.reset()`` first (when they exist).
    progress
        Show a progress bar (``tqdm.auto``: in a notebook too).

    Returns
    -------
    ClosedLoopResult
        Time histories; ``result.metrics(open_loop, lqr)``; the figure is
        :func:`aeroctrl.plotting.plot_closed_loop`.

    Raises
    ------
    ValueError
        Plant and controller sample times that differ (or a ``dt`` that differs from the
        plant's), a preview of the wrong width, an unknown output name.

    Warns
    -----
    ClosedLoopWarning
        At the end of a run with fallbacks after failed solves, steps without the preview the
        controller was built for, or non-finite measurements.
    """
    if isinstance(gust, (int, np.integer)) and not isinstance(gust, bool):
        if steps is not None:
            raise ValueError("run_closed_loop: steps given twice (as gust and as steps)")
        gust, steps = None, int(gust)
    try:
        g = None if gust is None else np.asarray(gust, float)
    except (TypeError, ValueError):
        g = np.full((), np.nan)
    if g is not None and g.ndim not in (1, 2):
        raise ValueError(f"run_closed_loop: gust = {_short(gust)}: allowed values are (N,) or "
                         "(N, nw) disturbance samples, an integer number of steps, or None "
                         "(pass steps= by keyword with a gust)")
    if g is not None and g.ndim == 1:
        g = g[:, None]
    if steps is None:
        if g is None:
            raise ValueError("run_closed_loop: give the gust samples or the number of steps")
        steps = len(g)
    if isinstance(steps, bool) or not isinstance(steps, int | float | np.integer | np.floating) \
            or not np.isfinite(steps) or int(steps) != steps or steps < 1:
        raise ValueError(f"run_closed_loop: steps = {steps!r}: allowed values are integers >= 1")
    steps = int(steps)
    if g is not None and hasattr(plant, "set_disturbance"):
        plant.set_disturbance(g)
    if isinstance(preview, np.ndarray):
        pv = preview
    elif preview is None:
        pv = g if bool(getattr(controller, "preview", False)) else None
    else:
        pv = g if preview else None
    if preview is True and g is None:
        raise ValueError("run_closed_loop: preview=True needs the gust samples")
    if pv is not None:
        pv = np.asarray(pv, float)
        if pv.ndim == 1:
            pv = pv[:, None]
        nw = getattr(getattr(controller, "model", None), "nw", None)
        if pv.ndim != 2 or (nw is not None and pv.shape[1] != nw):
            raise ValueError(f"run_closed_loop: preview has shape {pv.shape}, expected (N, "
                             f"{nw}): one column per disturbance input of the controller")
    measure = _resolve_measure(measure, plant, controller)
    plant_dt = getattr(plant, "dt", None)
    ctrl_dt = _seconds(getattr(controller, "model", None))
    for name, other in (("the controller's model", ctrl_dt), ("dt", dt)):
        if plant_dt is not None and other is not None and abs(other - plant_dt) > 1e-6 * plant_dt:
            raise ValueError(f"run_closed_loop: the plant's sample time is "
                             f"{plant_dt * 1e3:.6g} ms, {name}'s {other * 1e3:.6g} ms; design "
                             "the controller on a model with the plant's sample time (the "
                             "case's aero.time_step)")
    if dt is None:
        dt = plant_dt if plant_dt is not None else ctrl_dt
    if dt is None:
        raise ValueError("run_closed_loop: give dt (the plant and controller carry none)")
    y0 = plant.reset() if (reset and hasattr(plant, "reset")) else None
    if reset and hasattr(controller, "reset"):
        controller.reset()
    if y0 is None:
        p = getattr(plant, "n_outputs", None)
        if p is None:
            p = controller.model.p
        y0 = np.zeros(p)
    y = np.asarray(y0, float).reshape(-1)
    horizon = int(getattr(controller, "horizon", 1) or 1)
    if pv is not None:
        pad = np.zeros((steps + horizon, pv.shape[1]))
        k = min(len(pv), len(pad))
        pad[:k] = pv[:k]
        pv = pad
    outs, ins = [], []
    times = np.zeros(steps)
    status = np.full(steps, -1, np.int64)
    fallback = np.zeros(steps, bool)
    info_of = getattr(controller, "info", None) is not None
    from .._progress import bar

    it = bar(range(steps), progress, desc=label or "closed loop", unit="step")
    for k in it:
        meas = measure(plant, y)
        if pv is None:
            t0 = perf_counter()
            u = controller.step(meas)
            t1 = perf_counter()
        else:
            window = pv[k:k + horizon]
            t0 = perf_counter()
            u = controller.step(meas, preview=window)
            t1 = perf_counter()
        times[k] = t1 - t0
        u = np.asarray(u, float).reshape(-1)
        if info_of:
            info = controller.info
            status[k] = int(info.status)
            fallback[k] = info.fallback is not None
        outs.append(y)
        ins.append(u)
        y = np.asarray(plant.step(u), float).reshape(-1)
    names = (tuple(output_names) or tuple(getattr(plant, "output_names", ()) or ())
             or tuple(getattr(getattr(plant, "model", None), "output_names", ()) or ()))
    limits = dict(getattr(controller, "limits", {}) or {})
    counters = controller.counters.as_dict() if hasattr(controller, "counters") else {}
    events = list(getattr(plant, "range_warnings", ()) or ())
    events += _warn_events(label or type(controller).__name__, counters, steps)
    model = getattr(controller, "model", None)
    return ClosedLoopResult(time=np.arange(steps) * dt, outputs=np.array(outs),
                            inputs=np.array(ins), controller_time=times, status=status,
                            fallback=fallback, dt=float(dt), label=label, limits=limits,
                            counters=counters, output_names=names,
                            input_names=tuple(getattr(model, "input_names", ()) or ()),
                            gust=None if g is None else _padded(g, steps),
                            warnings=tuple(events))


def _warn_events(label: str, c: dict[str, int], steps: int) -> list[str]:
    """Warn (:class:`ClosedLoopWarning`) about the controller's events; returns them."""
    events = []
    if c.get("solver_failures"):
        events.append(f"{c['solver_failures']} of {c.get('steps', steps)} solves failed and fell "
                      f"back ({c.get('fallback_shifted_plan', 0)} to the shifted plan, "
                      f"{c.get('fallback_lqr', 0)} to the saturated LQR)")
    if c.get("missing_preview"):
        events.append(f"{c['missing_preview']} of {c.get('steps', steps)} steps had no preview "
                      "although the controller was built with preview=True (pass the gust to "
                      "run_closed_loop)")
    if c.get("nonfinite_measurements"):
        events.append(f"{c['nonfinite_measurements']} non-finite measurements (the previous "
                      "command was held)")
    if c.get("nonfinite_commands"):
        events.append(f"{c['nonfinite_commands']} commands overflowed to non-finite values (the "
                      "previous command was held)")
    if events:
        warnings.warn(f"closed loop {label!r}: " + "; ".join(events) + "; see result.counters",
                      ClosedLoopWarning, stacklevel=3)
    return [f"controller: {e}" for e in events]


def _padded(g: np.ndarray, steps: int) -> np.ndarray:
    out = np.zeros((steps, g.shape[1]))
    k = min(steps, len(g))
    out[:k] = g[:k]
    return out

