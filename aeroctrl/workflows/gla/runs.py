"""Gust runs of the gust-load alleviation pipeline: the case with its gust, the plants
(nonlinear, full-order linear, ROM), the controller's measurement, open- and closed-loop runs
and their summaries (the JSON of ``aeroctrl gust``).

Timing convention (one for every plant and model): at sample ``k`` the controller measures
``y[k]`` (or the state ``x[k]``) and commands ``u[k]``, the flap the plant reaches at ``k + 1``
(:meth:`~aeroctrl.coupling.plant.NonlinearPlant.step`). The full-order linear plant runs the
model in command form (:meth:`aeroctrl.lti.DiscreteLTI.command_form`), the ROMs and
controllers are designed on it (:func:`~aeroctrl.workflows.gla.models.design_model`), so the
one-sample actuation delay is part of the design model and no plant has an undocumented offset;
the gust input over the step from ``k`` is the gust of ``k + 1`` (the preview window starts
there).

Your own controller on the nonlinear plant, in a notebook::

    su = gla.setup(case, "nonlinear", 8)                   # models (cached) and the plant
    mpc = aeroctrl.MPC(su.rom, Q=1.0, R=1.0, H=60, u_max=np.radians(10), disturbance_inputs=[1])
    ol, cl = su.open_loop(), su.closed_loop(mpc)           # full-state feedback through the ROM
    cl.summary(ol), cl.metrics(ol), cl.plot(ol)            # one result type for every run
    kf_mpc = aeroctrl.MPC(su.rom, ..., estimator=aeroctrl.KalmanFilter(su.rom, ...))
    su.closed_loop(kf_mpc)                                 # measures the strains by name
    turb = su.with_gust(gla.turbulence(case, seed=1))      # the same models in turbulence

The controller's state from the plant (full-state feedback) is the plant's state in the full
model's coordinates restricted to the ROM (:class:`StateMap`, thesis 6.3.3); ``measure=`` takes
``"state"`` (that), output names, or any ``measure(plant, y)``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ...aero.gusts import SampledGust, VerticalGust, gust_input
from ...case.load import Case
from ...errors import CaseError
from ...lti import DiscreteLTI
from ...sim.runner import ClosedLoopResult
from ..models import FullOrder
from .models import (
    PLANT_OUTPUTS,
    PLANTS,
    ROM_OUTPUTS,
    GlaSettings,
    Reduced,
    full_order_model,
    rom_of,
    spec_models,
)
from .plants import GustLike, StateMap, gust_field, nonlinear_plant


@dataclass(repr=False)
class GustRun(ClosedLoopResult):
    """One gust run: the closed-loop result (:class:`aeroctrl.sim.ClosedLoopResult`: time
    histories, ``metrics()``, ``to_dict()``/``to_json()``, ``output(name)``) with the gust
    studies' summaries and figure. Open and closed loops on every plant return it.

    Attributes
    ----------
    outputs
        ``(N, 3)`` outputs in :data:`PLANT_OUTPUTS` order (deviations; the tip column is NaN
        for a ROM plant, which has the strains only); by name with :meth:`output`.
    inputs
        ``(N, 1)`` flap commands (rad); :attr:`flap` is its column.
    fsi_iterations
        Interface evaluations per step of a nonlinear plant (``None`` for a linear one).
    """

    fsi_iterations: np.ndarray | None = None

    @property
    def flap(self) -> np.ndarray:
        """``(N,)`` flap commands (rad)."""
        return self.inputs[:, 0]

    @property
    def saturated_fraction(self) -> float:
        """Share of commands on a limit, magnitude or rate (the metric
        ``saturation_fraction``, the counter ``saturated``)."""
        from ...sim import saturation_fraction

        return saturation_fraction(self)

    def output(self, name: str) -> np.ndarray:
        """One output's history.

        Parameters
        ----------
        name
            One of :data:`PLANT_OUTPUTS`.
        """
        if name not in PLANT_OUTPUTS:
            raise KeyError(f"output {name!r}: allowed {list(PLANT_OUTPUTS)}")
        return self.outputs[:, PLANT_OUTPUTS.index(name)]

    def peaks(self) -> dict[str, float]:
        """Absolute and signed peaks (1/m, m), 2-norms (1/m s^0.5) and RMS values (1/m, m) of
        the outputs."""
        t, b = self.output("root_torsion_strain"), self.output("root_bending_strain")
        tip = self.output("tip_displacement_z")
        return {"peak_root_torsion_strain": float(np.abs(t).max()),
                "peak_root_bending_strain": float(np.abs(b).max()),
                "peak_tip_displacement": float(np.abs(tip).max()),
                "signed_peak_root_torsion_strain": float(t[np.argmax(np.abs(t))]),
                "signed_peak_root_bending_strain": float(b[np.argmax(np.abs(b))]),
                "norm2_root_bending_strain": float(np.sqrt(np.sum(b ** 2) * self.dt)),
                "norm2_root_torsion_strain": float(np.sqrt(np.sum(t ** 2) * self.dt)),
                "rms_root_bending_strain": float(np.sqrt(np.mean(b ** 2))),
                "rms_root_torsion_strain": float(np.sqrt(np.mean(t ** 2))),
                "rms_tip_displacement": float(np.sqrt(np.mean(tip ** 2)))}

    def summary(self, open_loop: GustRun | None = None) -> dict[str, Any]:
        """:func:`run_summary` of this run.

        Parameters
        ----------
        open_loop
            The open-loop run on the same gust (adds the changes from it).
        """
        return run_summary(self, open_loop)

    def plot(self, *others: GustRun, path: str | Path | None = None, title: str = "") -> Any:
        """Root strains and flap of this run and ``others`` (thesis figs 6.10-6.11).

        Parameters
        ----------
        others
            More runs on the same axes (e.g. the open loop).
        path
            Save the figure there (atomically) when given.
        title
            Figure title.

        Returns
        -------
        matplotlib.figure.Figure
            The figure (or the file's path when ``path`` is given).
        """
        from ...plotting import time_histories

        runs = {r.label: {"time": r.time, "outputs": r.outputs, "flap": r.flap}
                for r in (self, *others)}
        return time_histories(runs, path, title, names=PLANT_OUTPUTS)

    def flap_use(self) -> dict[str, float]:
        """Peak flap deflection (deg) and rate (deg/s)."""
        u = np.concatenate([[0.0], self.flap])
        return {"peak_flap_deg": float(np.degrees(np.abs(self.flap).max())),
                "peak_flap_rate_deg_s": float(np.degrees(np.abs(np.diff(u)).max() / self.dt))}

    def to_dict(self, histories: bool = True) -> dict[str, Any]:
        """:meth:`aeroctrl.sim.ClosedLoopResult.to_dict` plus :meth:`summary` and the FSI
        iterations.

        Parameters
        ----------
        histories
            Include the time histories.
        """
        out = super().to_dict(histories)
        out["summary"] = _summary(self)
        if histories and self.fsi_iterations is not None:
            out["fsi_iterations"] = self.fsi_iterations.tolist()
        return out


# --- controllers and runs ---------------------------------------------------------------------
def _measure(spec: Any, full: FullOrder | None, rom: Reduced, gust: np.ndarray,
             plant_kind: str) -> Any:
    """The controller's measurement of a spec: the ROM state (state feedback, prediction
    enhancement) or the measured strains (an output estimator)."""
    if spec.estimator["kind"] in ("kalman", "disturbance_observer"):
        return lambda plant, y: np.asarray(y, float)[:ROM_OUTPUTS]
    return rom_state(plant_kind, full, rom, gust)


def rom_state(plant_kind: str, full: FullOrder | None, rom: Reduced, gust: np.ndarray) -> Any:
    """The ROM state of a plant, ``measure(plant, y) -> x_r`` (full-state feedback): through
    :class:`StateMap` for the nonlinear plant, the ROM's restriction of the full-order linear
    plant's state, the ROM plant's own state.

    Parameters
    ----------
    plant_kind
        ``"nonlinear"``, ``"linear"`` or ``"rom"``.
    full, rom
        The models.
    gust
        ``(N,)`` gust ``w/V`` at the reference line per sample (:attr:`Setup.gust`).
    """
    if plant_kind == "nonlinear":
        return StateMap(full, rom, gust)
    if plant_kind == "linear":
        # the full-order plant runs in command form (descriptor state x, the flap reached at k
        # is the history state beta[k]); the ROM's restriction takes the inputs at k
        h0 = full.blocks["history"][0]

        def full_to_rom(plant: Any, y: np.ndarray) -> np.ndarray:
            x = plant.state
            k = plant.k
            return rom.reduce_state(x, np.array([x[h0], gust[k] if k < len(gust) else 0.0]))

        return full_to_rom
    return lambda plant, y: plant.state


class _LinearPlant:
    """A linear plant (:class:`aeroctrl.sim.LinearPlant`) with the gust as its disturbance."""

    def __init__(self, model: DiscreteLTI, gust: np.ndarray) -> None:
        from ...sim import LinearPlant

        self.inner = LinearPlant(model, disturbance=gust[:, None], disturbance_inputs=[1])
        self.dt = self.inner.dt
        self.n_outputs = model.n_outputs
        self.output_names = tuple(model.output_names)

    @property
    def state(self) -> np.ndarray:
        return self.inner.state

    @property
    def k(self) -> int:
        return self.inner.k

    def reset(self) -> np.ndarray:
        return self.inner.reset()

    def step(self, u: np.ndarray) -> np.ndarray:
        return self.inner.step(u)


def make_plant(kind: str, case: Case, full: FullOrder | None, rom: Reduced | None,
               settings: GlaSettings, gust: np.ndarray,
               field: VerticalGust | SampledGust | None = None) -> Any:
    """A plant with ``step(u) -> y`` (outputs :data:`PLANT_OUTPUTS`, or the ROM's two strains).

    Parameters
    ----------
    kind
        ``"nonlinear"``, ``"linear"`` (full order) or ``"rom"``.
    case
        The case with its gust (the nonlinear plant's).
    full, rom
        The models (``full`` for ``"linear"``, ``rom`` for ``"rom"``; may be ``None``
        otherwise).
    settings
        Passed to :func:`nonlinear_plant`.
    gust
        ``(N,)`` gust ``w/V`` at the reference line per sample (the linear plants'
        disturbance input).
    field
        The gust field the nonlinear plant flies instead of the case's ``[gust]``.
    """
    if kind == "nonlinear":
        return nonlinear_plant(case, settings, field)
    if kind == "linear":
        return _LinearPlant(full.model, gust)
    if kind == "rom":
        return _LinearPlant(rom.model, gust[1:])  # the ROM's gust input at k is g[k + 1]
    raise CaseError(f"--plant = {kind!r}: allowed values are {', '.join(PLANTS)}")


def run_one(plant: Any, controller: Any, steps: int, measure: Any, label: str,
            preview: np.ndarray | None = None, progress: bool = False) -> GustRun:
    """One closed-loop (or open-loop with :class:`aeroctrl.sim.ZeroInput`) run.

    Parameters
    ----------
    plant
        The plant (reset first).
    controller
        The control law (reset first).
    steps
        Samples.
    measure
        ``measure(plant, y) -> measurement`` (a :class:`StateMap` is reset first), or what
        :func:`aeroctrl.sim.run_closed_loop` accepts (``"state"``, output names).
    label
        Name of the run.
    preview
        ``(N, 1)`` gust samples given ahead to a previewing MPC, or ``None``.
    progress
        Progress bar (``tqdm.auto``).
    """
    from ...sim import run_closed_loop

    if isinstance(measure, StateMap):
        measure.reset()
    res = run_closed_loop(plant, controller, steps, measure=measure, label=label,
                          preview=preview, progress=progress)
    y = res.outputs
    if y.shape[1] < 3:  # ROM plant: strains only
        y = np.hstack([y, np.full((len(y), 3 - y.shape[1]), np.nan)])
    history = getattr(plant, "fsi_history", None)
    fsi = np.array([r.iterations for r in history]) if history else None
    kw = {k: getattr(res, k) for k in ("time", "inputs", "controller_time", "status",
                                       "fallback", "dt", "label", "limits", "counters",
                                       "input_names", "gust", "warnings")}
    return GustRun(outputs=y, output_names=PLANT_OUTPUTS, fsi_iterations=fsi, **kw)


def _time_stats(seconds: np.ndarray) -> dict[str, float]:
    from ...sim import time_statistics

    st = time_statistics(seconds)
    return {k: st[k] for k in ("min", "median", "p99", "max")}


def _summary(run: GustRun) -> dict[str, Any]:
    out: dict[str, Any] = run.peaks()
    for k in ("peak_tip_displacement", "rms_tip_displacement"):
        if np.isnan(out[k]):
            out[k] = None
    out.update(run.flap_use())
    out["saturated_fraction"] = run.saturated_fraction
    f = run.fsi_iterations
    out["fsi_iterations"] = (None if f is None or not f.size else
                             {"mean": float(f.mean()), "max": int(f.max())})
    return out


def _is_spec(controller: Any) -> bool:
    return hasattr(controller, "rom_order") and hasattr(controller, "estimator") and \
        isinstance(controller.estimator, Mapping)


@dataclass(repr=False)
class Setup:
    """Everything the runs on one gust share: the case, the models, the plant (reset before
    each run), the gust field it flies and the gust input of the linear models.

    Attributes
    ----------
    case, full, rom, settings
        As for :func:`gust_run`.
    plant_kind
        ``"nonlinear"``, ``"linear"`` or ``"rom"``.
    plant
        The plant object (``step(u) -> y``).
    steps
        Samples per run.
    gust
        ``(steps + 2,)`` gust ``w/V`` at the reference line per sample.
    field
        The gust field the plant flies when it is not the case's ``[gust]`` (a
        :class:`~aeroctrl.aero.gusts.SampledGust` for turbulence or a time series), else
        ``None``.
    """

    case: Case
    full: FullOrder
    rom: Reduced
    settings: GlaSettings
    plant_kind: str
    plant: Any
    steps: int
    gust: np.ndarray
    field: VerticalGust | SampledGust | None = None

    def __repr__(self) -> str:
        what = "the case's [gust]" if self.field is None else repr(self.field)
        return (f"Setup({self.case.name}, {self.plant_kind} plant, full order "
                f"{self.full.n_states} states, ROM {self.rom.order}, {self.steps} steps of "
                f"{self.case.aero.time_step * 1e3:.4g} ms, gust: {what})")

    def state_map(self) -> Any:
        """``measure(plant, y) -> x_r``: the ROM state of this setup's plant (:func:`rom_state`;
        a :class:`StateMap` for the nonlinear plant)."""
        return rom_state(self.plant_kind, self.full, self.rom, self.gust)

    def with_gust(self, gust: GustLike | None) -> Setup:
        """The same models and settings on another gust (a new plant).

        Parameters
        ----------
        gust
            ``None`` (the case's ``[gust]``), a gust field (:func:`turbulence`,
            :func:`aeroctrl.aero.gusts.one_minus_cos`) or a time series (m/s) at the gust
            reference line (:func:`gust_field`).
        """
        return setup(self.case, self.plant_kind, self.rom.order, settings=self.settings,
                     full=self.full, rom=self.rom, gust=gust)

    def open_loop(self, label: str = "open loop", progress: bool = False) -> GustRun:
        """The open-loop run (flap held at its reference).

        Parameters
        ----------
        label
            Name of the run.
        progress
            Progress bar (``tqdm.auto``).
        """
        from ...sim import ZeroInput

        return run_one(self.plant, ZeroInput(1), self.steps, lambda pl, y: y, label,
                       progress=progress)

    def run(self, controller: Any = None, **kwargs: Any) -> GustRun:
        """:meth:`open_loop` without a controller, else :meth:`closed_loop`.

        Parameters
        ----------
        controller
            ``None`` or what :meth:`closed_loop` takes.
        **kwargs
            Passed on (``label``, ``measure``, ``lqr``, ``preview``, ``progress``).
        """
        if controller is None:
            return self.open_loop(**{k: v for k, v in kwargs.items()
                                     if k in ("label", "progress")})
        return self.closed_loop(controller, **kwargs)

    def closed_loop(self, controller: Any, lqr: bool = False, label: str | None = None, *,
                    measure: Any = None, preview: bool | np.ndarray | None = None,
                    progress: bool = False) -> GustRun:
        """The closed loop of a controller -- a spec, a spec file, or your own control law --
        on this setup's plant.

        Parameters
        ----------
        controller
            A :class:`~aeroctrl.control.spec.ControllerSpec` or the path of a spec file
            (``model.rom_order`` must be this ROM's order), or a control law object:
            :class:`~aeroctrl.control.MPC`, :class:`~aeroctrl.control.LQR` or anything with
            ``step(measurement, preview=None)``, designed on :attr:`rom` (``.model``) or on
            any model with the plant's sample time.
        lqr
            With a spec: run the saturated LQR with its weights and limits instead.
        label
            Name of the run (default ``"LQR"``, the spec's name or the law's class name).
        measure
            What the controller measures: ``None`` (default: with a spec, what it says; with
            a law, its estimator's outputs by name if it has one, else the ROM state),
            ``"state"`` (the ROM state: :meth:`state_map`), output names of the plant
            (:data:`PLANT_OUTPUTS`), or a function ``measure(plant, y)``.
        preview
            Give the controller the gust ahead: ``None`` (default: if it was built with
            ``preview=True``), ``True``/``False``, or an ``(N, 1)`` forecast.
        progress
            Progress bar (``tqdm.auto``).

        Raises
        ------
        CaseError
            A spec of another ROM order.
        ValueError
            A state-feedback law whose model has not the ROM's number of states (give
            ``measure``), an unknown output name, sample times that differ.
        """
        from pathlib import Path as _P

        if isinstance(controller, str | _P):
            from ...control.spec import load_controller_spec

            controller = load_controller_spec(controller)
        if _is_spec(controller):
            return self._spec_loop(controller, lqr, label, measure, preview, progress)
        if lqr:
            raise ValueError("closed_loop: lqr=True applies to a controller spec; build the "
                             "LQR yourself (aeroctrl.LQR) and pass it")
        if not hasattr(controller, "step"):
            raise TypeError(f"closed_loop: expected a controller spec, a spec file or an object "
                            f"with step(measurement, preview=None), got "
                            f"{type(controller).__name__}")
        names = tuple(getattr(controller, "measurement_names", ()) or ())
        if measure is None:
            measure = list(names) if names else "state"
        if isinstance(measure, str) and measure == "state":
            n = getattr(getattr(controller, "model", None), "n", None)
            if n is not None and n != self.rom.order:
                raise ValueError(f"closed_loop: the controller's model has {n} states, the "
                                 f"setup's ROM {self.rom.order}: the ROM state cannot be its "
                                 "measurement; pass measure= (a function of the plant) or "
                                 "build the setup with that ROM")
            measure = self.state_map()
        elif isinstance(measure, str | list | tuple) and not callable(measure):
            measure = _by_name(measure, self.plant_kind)
        pv = self._preview(controller, preview)
        return run_one(self.plant, controller, self.steps, measure,
                       label or type(controller).__name__, pv, progress)

    def _preview(self, controller: Any, preview: bool | np.ndarray | None) -> Any:
        # the design model's gust input over the step from k is the gust of k + 1
        if isinstance(preview, np.ndarray):
            return preview
        wants = bool(getattr(controller, "preview", False)) if preview is None else preview
        return self.gust[1:, None] if wants else None

    def _spec_loop(self, spec: Any, lqr: bool, label: str | None, measure: Any,
                   preview: Any, progress: bool) -> GustRun:
        from ...control.spec import build_controller

        if (spec.rom_order or self.full.n_states) != self.rom.order:
            raise CaseError(f"{spec.source}: model.rom_order = {spec.rom_order}, but the setup's "
                            f"ROM has {self.rom.order} states")
        law = build_controller(spec, self.rom.model, lqr=lqr)
        is_mpc = spec.kind == "mpc" and not lqr
        if preview is None:
            preview = bool(is_mpc and spec.mpc["preview"])
        if measure is None:
            measure = _measure(spec, self.full, self.rom, self.gust, self.plant_kind)
        elif isinstance(measure, str) and measure == "state":
            measure = self.state_map()
        elif isinstance(measure, str | list | tuple):
            measure = _by_name(measure, self.plant_kind)
        return run_one(self.plant, law, self.steps, measure,
                       label or ("LQR" if lqr else spec.name), self._preview(law, preview),
                       progress)


def _by_name(names: str | Sequence[str], plant_kind: str) -> Any:
    from ...sim import measured_outputs

    names = [names] if isinstance(names, str) else list(names)
    have = PLANT_OUTPUTS if plant_kind != "rom" else PLANT_OUTPUTS[:ROM_OUTPUTS]
    bad = [n for n in names if n not in have]
    if bad:
        raise ValueError(f"measure: no output named {bad} on the {plant_kind} plant; its "
                         f"outputs are {list(have)} (or measure='state')")
    return measured_outputs(names)


def setup(case: Case, plant: str = "nonlinear", rom_order: int = 8, *,
          settings: GlaSettings | None = None, full: FullOrder | None = None,
          rom: Reduced | None = None, gust: GustLike | None = None, cache: bool = True,
          root: str | Path | None = None, progress: bool = False,
          rebuild: bool = False) -> Setup:
    """Build (or load) the models and the plant of a gust study (see :class:`Setup`).

    Parameters
    ----------
    case
        The case (with its ``[gust]`` unless ``gust`` is given; :func:`gust_case`).
    plant
        ``"nonlinear"``, ``"linear"`` or ``"rom"``.
    rom_order
        ROM order (>= 1), or 0: no reduction, the controllers are designed on the full-order
        design model (:func:`~aeroctrl.workflows.gla.models.full_order_design`).
    settings
        :class:`GlaSettings` (default: residualisation, 0.9 s).
    full, rom
        Models already built; default built or loaded from the cache.
    gust
        The gust to fly instead of the case's ``[gust]``: a field (:func:`turbulence`,
        :func:`aeroctrl.aero.gusts.one_minus_cos`) or a time series (``(N,)`` m/s at the gust
        reference line, :func:`gust_field`); every plant flies the same one.
    cache, root
        As :func:`full_order_model`.
    progress
        Progress bars of the model building and reduction (``tqdm.auto``).
    rebuild
        Rebuild the full-order model and the ROM even if their artifacts exist (``aeroctrl
        gust --rebuild``).
    """
    from ..._progress import compile_notice

    if plant not in PLANTS:
        raise CaseError(f"--plant = {plant!r}: allowed values are {', '.join(PLANTS)}")
    settings = settings or GlaSettings()
    if rom is None and rom_order < 0:
        raise CaseError(f"rom_order = {rom_order}: must be 0 (no reduction: the full-order "
                        "model) or a ROM order >= 1")
    with compile_notice("gust-alleviation setup"):
        full = full or full_order_model(case, settings, cache=cache, root=root,
                                        progress=progress, rebuild=rebuild)
        if rom is None:
            rom = rom_of(full, rom_order, "rom_order", settings, cache=cache, root=root,
                         progress=progress, rebuild=rebuild)
        steps = int(round(settings.duration / case.aero.time_step)) + 1
        field_ = gust_field(case, gust, full.gust_reference)
        g = gust_input(case, steps + 1, full.gust_reference, field_)
        return Setup(case, full, rom, settings, plant,
                     make_plant(plant, case, full, rom, settings, g, field_), steps, g, field_)


def run_summary(run: GustRun, open_loop: GustRun | None = None) -> dict[str, Any]:
    """Peaks, norms and flap use of a run (strains 1/m, tip m, flap deg and deg/s).

    Parameters
    ----------
    run
        The run.
    open_loop
        The open-loop run on the same gust: adds the controller time (us), the counters and
        the relative change of each peak (``change_vs_open_loop``).
    """
    s = _summary(run)
    if open_loop is None:
        return s
    ol = _summary(open_loop)
    s["controller_time_us"] = _time_stats(run.controller_time)
    s["counters"] = run.counters
    s["change_vs_open_loop"] = {
        k: (s[k] - ol[k]) / ol[k] for k in ("peak_root_torsion_strain",
                                            "peak_root_bending_strain",
                                            "peak_tip_displacement",
                                            "norm2_root_bending_strain",
                                            "norm2_root_torsion_strain",
                                            "rms_root_bending_strain",
                                            "rms_root_torsion_strain")
        if ol[k] and s[k] is not None}
    return s


def check_spec(case: Case, spec: Any) -> None:
    """Check, before any model is built, that a controller spec fits the case's pipeline: the
    disturbance input is the gust (``[1]``) and ``model.rom_order`` is 0 (no reduction) or lies
    between 1 and the full-order model's states, estimated from the case's sizes: ``2 K + K_w``
    aerodynamic states, 12 structural states per beam node, one gust delay state per wake row
    and two of input history, which over-counts the Goland models (476 for 442 states at M = 6,
    N = 8; 2254 for 2172 at M = 8, N = 20). The exact count depends on the reference geometry (the
    gust delay line spans the lattice, deformed for a loaded wing) and is checked, before the
    reduction runs, by :func:`spec_models` once the full-order model is built or loaded.

    Parameters
    ----------
    case
        The gust case.
    spec
        The :class:`~aeroctrl.control.spec.ControllerSpec`.

    Raises
    ------
    CaseError
        One line naming the spec's key.
    """
    if tuple(spec.model["disturbance_inputs"]) != (1,):
        raise CaseError(f"{spec.source}: model.disturbance_inputs = "
                        f"{list(spec.model['disturbance_inputs'])}: the GLA ROM has inputs "
                        "[flap, gust]; allowed: [1]")
    from ...case.budget import beam_nodes

    states = 2 * case.panels + case.wake_rings + 12 * beam_nodes(case) + case.aero.wake_panels + 2
    if not 0 <= spec.rom_order < states:
        raise CaseError(f"{spec.source}: model.rom_order = {spec.rom_order}: must be 0 (no "
                        "reduction: the full-order model) or lie between 1 and the full-order "
                        f"model's states (fewer than {states} for {case.source})")


def gust_run(case: Case, spec: Any, plant: str = "nonlinear", *,
             settings: GlaSettings | None = None, full: FullOrder | None = None,
             rom: Reduced | None = None, with_lqr: bool = False, histories: bool = False,
             cache: bool = True, root: str | Path | None = None,
             rebuild: bool = False, progress: bool = False) -> dict[str, Any]:
    """Open and closed loop of one controller on the case's gust (the ``aeroctrl gust`` job).

    Parameters
    ----------
    case
        The case with its ``[gust]`` (:func:`gust_case`).
    spec
        A :class:`~aeroctrl.control.spec.ControllerSpec`.
    plant
        ``"nonlinear"``, ``"linear"`` or ``"rom"``.
    settings
        :class:`GlaSettings`.
    full, rom
        Models already built (default: built or loaded from the cache; the ROM of
        ``spec.rom_order`` with ``settings.rom_method``).
    with_lqr
        Also run the saturated LQR with the spec's weights and limits.
    histories
        Add the time histories (``time``, outputs, flap) of every run.
    cache, root
        As :func:`full_order_model`.
    rebuild
        Rebuild the full-order model and the ROM even if their artifacts exist.
    progress
        Progress bars of the model building, the reduction and every run (``tqdm.auto``).

    Returns
    -------
    dict
        ``open_loop`` and ``closed_loop`` (each ``peak_root_bending_strain``,
        ``peak_root_torsion_strain`` (1/m, absolute peaks), ``peak_tip_displacement`` (m),
        signed peaks and 2-norms), ``peak_flap_deg``, ``peak_flap_rate_deg_s``,
        ``controller_time_us`` ``{min, median, p99, max}`` of the closed loop (``lqr`` too with
        ``with_lqr``; each closed loop with ``change_vs_open_loop``), ``coupling``
        (``"strong"`` or ``"staggered"`` for the nonlinear plant, else ``None``),
        ``fsi_iterations`` ``{mean, max}`` of the closed loop (nonlinear plant) and the model
        sizes.
    """
    check_spec(case, spec)
    full, rom = spec_models(case, spec, settings, full=full, rom=rom, cache=cache, root=root,
                            progress=progress, rebuild=rebuild)
    su = setup(case, plant, spec.rom_order, settings=settings, full=full, rom=rom,
               cache=cache, root=root, progress=progress, rebuild=rebuild)
    runs = {"open_loop": su.open_loop(progress=progress),
            "closed_loop": su.closed_loop(spec, progress=progress)}
    if with_lqr and spec.kind != "lqr":
        runs["lqr"] = su.closed_loop(spec, lqr=True, progress=progress)
    out: dict[str, Any] = {
        "case": case.name, "controller": spec.name, "kind": spec.kind, "plant": plant,
        "gust": {"shape": case.gust.shape, "amplitude": case.gust.amplitude,
                 "length": case.gust.length},
        "steps": su.steps, "dt": float(case.aero.time_step),
        "full_order_states": su.full.n_states, "rom_order": su.rom.order,
        "rom_method": su.rom.method, "open_loop": run_summary(runs["open_loop"])}
    for name in [k for k in runs if k != "open_loop"]:
        out[name] = run_summary(runs[name], runs["open_loop"])
    cl = out["closed_loop"]
    out["peak_flap_deg"] = cl["peak_flap_deg"]
    out["peak_flap_rate_deg_s"] = cl["peak_flap_rate_deg_s"]
    out["controller_time_us"] = cl["controller_time_us"]
    settings = getattr(su.plant, "settings", None)
    out["coupling"] = getattr(settings, "coupling", None)
    out["fsi_iterations"] = cl["fsi_iterations"]
    if histories:
        out["histories"] = {k: {"time": r.time.tolist(), "outputs": r.outputs.tolist(),
                                "flap": r.flap.tolist()} for k, r in runs.items()}
    return out
