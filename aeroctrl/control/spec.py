"""Controller specifications (``controllers/*.toml``): schema, loader and builder.

A specification names the controller (MPC or LQR), the model it is synthesised on (ROM
order, disturbance inputs), the weights, limits, horizon, backend and estimator. It is validated
key by key like a case file (:mod:`aeroctrl.case.schema`): an unknown or misspelled key, a wrong
type or an out-of-range value is a one-line :class:`~aeroctrl.errors.CaseError` naming the
dotted key and what is allowed. Limits are in degrees in the file and radians in the
controller. ``controllers/README.md`` documents every key (generated from :data:`SECTIONS` by
:func:`describe_spec`).

::

    spec = load_controller_spec("controllers/goland_mpc.toml")
    mpc = build_controller(spec, rom)          # MPC (or LQR) on a DiscreteLTI
    lqr = build_controller(spec, rom, lqr=True)   # the LQR with the same weights and limits
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..case.schema import Field, check, describe, is_number, parse_table
from ..errors import CaseError
from .backend_options import BACKEND_OPTIONS, check_backend_options
from .model import ControlWarning

TOP = {
    "name": Field("str", doc="controller name"),
    "description": Field("str", "", doc="free text"),
    "kind": Field("str", "mpc", doc="controller type", choices=("mpc", "lqr")),
    "model": Field("table", {}, doc="the model the controller is synthesised on"),
    "weights": Field("table", {}, doc="cost weights"),
    "limits": Field("table", {}, doc="input, rate and soft output limits"),
    "mpc": Field("table", {}, doc="MPC settings (ignored by an LQR)"),
    "estimator": Field("table", {}, doc="state or output feedback, offset-free variants"),
}

MODEL = {
    "rom_order": Field("int", 8, nonnegative=True,
                       doc="order of the balanced ROM the controller is synthesised on; 0: no "
                           "reduction, the full-order model (build_controller takes a model "
                           "of any size; a non-zero order must be its state count)"),
    "disturbance_inputs": Field("floats", (), nonnegative=True,
                                doc="indices of the model inputs that are disturbances (gust)"),
}

WEIGHTS = {
    "states": Field("floats", (), nonnegative=True,
                    doc="state weight Q: one number (Q = q I) or one per state; [] for none"),
    "outputs": Field("floats", (), nonnegative=True,
                     doc="output weight Qy: one number or one per output in the model's output "
                         "order; [] for none"),
    "output_weights": Field("table", {}, doc="output weights by channel name, per squared "
                            "output unit (e.g. m^2 for a strain in 1/m): "
                            "{root_bending_strain = 1.0}; channels not named weigh 0 "
                            "(excludes weights.outputs)"),
    "input": Field("floats", (1.0,), positive=True,
                   doc="input weight R: one number or one per input"),
    "terminal": Field("str", "dare", choices=("dare", "stage"),
                      doc="terminal weight P: the DARE solution, or the stage state weight"),
}

LIMITS = {
    "input_max_deg": Field("floats", (), positive=True, high=90,
                           doc="hard input bound |u| <= value (deg), in (0, 90] (a surface "
                               "at right angles to the flow is the end of any flap's travel); "
                               "[] for none"),
    "rate_max_deg_s": Field("floats", (), positive=True,
                            doc="hard input-rate bound (deg/s); [] for none"),
    "output_max": Field("floats", (), doc="soft upper bound per output (output units)"),
    "output_min": Field("floats", (), doc="soft lower bound per output (output units)"),
    "soft_linear": Field("float", 1.0e3, nonnegative=True,
                         doc="linear penalty per unit slack of a soft bound"),
    "soft_quadratic": Field("float", 1.0e3, positive=True,
                            doc="quadratic penalty per unit slack squared"),
}

MPC_FIELDS = {
    "horizon": Field("int", 20, low=1, high=2000, doc="prediction horizon H (samples)"),
    "backend": Field("str", "fast", choices=("fast", "osqp", "osqp_sparse", "casadi",
                                             "reference"), doc="QP backend"),
    "preview": Field("bool", False, doc="predict with the gust over the horizon (gust preview)"),
    "fallback": Field("str", "shifted_plan", choices=("shifted_plan", "lqr"),
                      doc="command after a failed solve"),
    "options": Field("table", {}, doc="backend options (see the backend tables)"),
}

ESTIMATOR = {
    "kind": Field("str", "state", choices=("state", "prediction_enhancement", "kalman",
                                           "disturbance_observer"),
                  doc="state feedback, prediction enhancement (thesis 6.3), Kalman filter or "
                      "offset-free disturbance observer"),
    "process_noise": Field("float", 1e-6, positive=True,
                           doc="state noise variance (state units squared)"),
    "measurement_noise": Field("float", 1e-6, positive=True,
                               doc="output noise variance (output units squared)"),
    "disturbance_std": Field("floats", (), nonnegative=True,
                             doc="Kalman filter noise model: standard deviation of each "
                                 "disturbance input (model units, e.g. gust w/V); the process "
                                 "noise covariance is Bw diag(std^2) Bw^T + process_noise I; "
                                 "[] for process_noise I alone"),
    "measurement_std": Field("floats", (), positive=True,
                             doc="Kalman filter noise model: standard deviation of each "
                                 "measured output's sensor noise (output units, e.g. 1/m); "
                                 "replaces measurement_noise; [] to use measurement_noise"),
    "disturbance_noise": Field("float", 1e-4, positive=True,
                               doc="disturbance random-walk variance (disturbance observer)"),
    "disturbance_model": Field("str", "output", choices=("output", "input"),
                               doc="where the observer's constant disturbance enters"),
    "tracked_outputs": Field("floats", (), nonnegative=True,
                             doc="output indices held at their reference in steady state"),
}

SECTIONS = {"": TOP, "model": MODEL, "weights": WEIGHTS, "limits": LIMITS, "mpc": MPC_FIELDS,
            "estimator": ESTIMATOR}


@dataclass(frozen=True)
class ControllerSpec:
    """A validated controller specification (units as in the file: limits in deg, deg/s).

    Attributes mirror the sections: ``name``, ``description``, ``kind``, ``model``,
    ``weights``, ``limits``, ``mpc``, ``estimator`` (dicts of converted values with defaults),
    and ``source`` (the file name).
    """

    name: str
    description: str
    kind: str
    model: dict[str, Any]
    weights: dict[str, Any]
    limits: dict[str, Any]
    mpc: dict[str, Any]
    estimator: dict[str, Any]
    source: str = "<dict>"
    backend_options: dict[str, Any] = field(default_factory=dict)

    @property
    def horizon(self) -> int:
        return int(self.mpc["horizon"])

    @property
    def rom_order(self) -> int:
        return int(self.model["rom_order"])

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary of the specification."""
        return {"name": self.name, "description": self.description, "kind": self.kind,
                "model": _jsonable(self.model), "weights": _jsonable(self.weights),
                "limits": _jsonable(self.limits), "mpc": _jsonable(self.mpc),
                "estimator": _jsonable(self.estimator), "source": self.source}


def _jsonable(d: Mapping[str, Any]) -> dict[str, Any]:
    return {k: (list(v) if isinstance(v, tuple) else v) for k, v in d.items()}


def _indices(values: tuple[float, ...], source: str, key: str) -> tuple[int, ...]:
    for v in values:
        check(float(v).is_integer(), source, key, list(values), "must be whole numbers")
    return tuple(int(v) for v in values)


def load_controller_spec(spec: str | Path | Mapping[str, Any]) -> ControllerSpec:
    """Read and validate a controller specification (a TOML file or an equivalent dict).

    Parameters
    ----------
    spec
        Path of a TOML file (``controllers/*.toml``, keys in ``controllers/README.md``) or the
        already-parsed mapping.

    Raises
    ------
    CaseError
        One line naming the file, the key and the bad value.
    """
    if isinstance(spec, Mapping):
        data, source = dict(spec), "<dict>"
    else:
        from ..io import read_toml

        path = Path(spec)
        source = str(path)
        try:
            missing = not path.exists()
        except (OSError, ValueError):  # a name with NUL bytes: read_toml says so
            missing = False
        if missing:
            raise CaseError(f"{source}: no such controller specification")
        # a directory, FIFO, oversized or non-UTF-8 file, invalid TOML: one line each
        data = read_toml(path, "controller specification")
    top = parse_table(data, TOP, "", source)
    sec = {name: parse_table(top[name], fields, name, source)
           for name, fields in SECTIONS.items() if name}
    sec["model"]["disturbance_inputs"] = _indices(sec["model"]["disturbance_inputs"], source,
                                                  "model.disturbance_inputs")
    sec["estimator"]["tracked_outputs"] = _indices(sec["estimator"]["tracked_outputs"], source,
                                                   "estimator.tracked_outputs")
    w = sec["weights"]
    check(not (w["outputs"] and w["output_weights"]), source, "weights.output_weights",
          dict(w["output_weights"]), "give weights.outputs or weights.output_weights, not both")
    for name, value in w["output_weights"].items():
        check(is_number(value) and np.isfinite(value) and value >= 0, source,
              f"weights.output_weights.{name}", value,
              "must be a non-negative number (per squared output unit)")
    check(bool(w["states"]) or bool(w["outputs"]) or bool(w["output_weights"]), source,
          "weights.states", list(w["states"]), "give state weights (weights.states) or output "
          "weights (weights.outputs or weights.output_weights)")
    lim = sec["limits"]
    for lo_key, hi_key in (("output_min", "output_max"),):
        lo, hi = lim[lo_key], lim[hi_key]
        if lo and hi:
            check(len(lo) == len(hi), source, f"limits.{lo_key}", list(lo),
                  f"must have as many entries as limits.{hi_key}")
            check(all(a < b for a, b in zip(lo, hi, strict=True)), source,
                  f"limits.{lo_key}", list(lo), f"must lie below limits.{hi_key}")
    backend = sec["mpc"]["backend"]
    fields = BACKEND_OPTIONS[backend]
    opts = parse_table(sec["mpc"]["options"], fields, "mpc.options", source)
    given = {k: opts[k] for k in sec["mpc"]["options"]}
    sec["mpc"]["options"] = given
    return ControllerSpec(name=top["name"], description=top["description"], kind=top["kind"],
                          source=source, backend_options=given, **sec)


def _vector(values: tuple[float, ...], size: int, source: str, key: str) -> np.ndarray | float:
    if len(values) == 1:
        return float(values[0])
    check(len(values) == size, source, key, list(values),
          f"must be one number or {size} numbers (one per channel)")
    return np.asarray(values, float)


def _noise_model(est: Mapping[str, Any], cm: Any, src: str) -> tuple[Any, Any]:
    """The Kalman filter's process and measurement covariances of a spec's noise model.

    The documented rule: the unknown disturbance inputs (the gust) drive the states through
    their own input matrix, ``Q = Bw diag(disturbance_std^2) Bw^T + process_noise I`` (the
    second term covers the model's truncation error), and each sensor has white noise of
    ``measurement_std`` (``R = diag(measurement_std^2)``; else ``measurement_noise I``).
    """
    q: Any = est["process_noise"]
    if est["disturbance_std"]:
        std = np.atleast_1d(_vector(est["disturbance_std"], cm.nw, src,
                                    "estimator.disturbance_std")) * np.ones(cm.nw)
        check(cm.nw > 0, src, "estimator.disturbance_std", list(est["disturbance_std"]),
              "needs disturbance inputs (model.disturbance_inputs)")
        q = cm.Bw @ np.diag(std ** 2) @ cm.Bw.T + est["process_noise"] * np.eye(cm.n)
    r: Any = est["measurement_noise"]
    if est["measurement_std"]:
        std = np.atleast_1d(_vector(est["measurement_std"], cm.p, src,
                                    "estimator.measurement_std")) * np.ones(cm.p)
        r = np.diag(std ** 2)
    return q, r


def build_controller(spec: ControllerSpec, model: Any, *, lqr: bool = False) -> Any:
    """The :class:`~aeroctrl.control.mpc.MPC` (or :class:`~aeroctrl.control.lqr.LQR` when the
    spec says so or ``lqr=True``) of a specification on a model.

    Size mismatches between the spec and the model are one-line :class:`CaseError` s.

    Parameters
    ----------
    spec
        The validated specification (:func:`load_controller_spec`); its limits in degrees
        and deg/s become rad and rad/s.
    model
        The controller's :class:`~aeroctrl.lti.DiscreteLTI`: the ROM of ``spec.rom_order``
        states, or any model for ``model.rom_order = 0`` (full order); another state count
        gives a :class:`~aeroctrl.control.model.ControlWarning` (the default 8 of a spec that
        does not say is not an error).
    lqr
        Build the saturated LQR with the spec's weights and limits, whatever its ``kind``.
    """
    from .estimation import DisturbanceModel, DisturbanceObserver, KalmanFilter
    from .lqr import LQR
    from .model import ControlModel
    from .mpc import MPC, Fallback

    src = spec.source
    dist = spec.model["disturbance_inputs"]
    try:
        cm = ControlModel.of(model, dist)
    except ValueError as exc:
        raise CaseError(f"{src}: model.disturbance_inputs = {list(dist)}: {exc}") from None
    if spec.rom_order not in (0, cm.n):  # 8 is also the default of a spec that does not say
        warnings.warn(f"{src}: model.rom_order = {spec.rom_order} but the model has {cm.n} "
                      "states: the controller is built on the model given (model.rom_order = 0 "
                      "means any model)", ControlWarning, stacklevel=2)
    w = spec.weights
    q = _vector(w["states"], cm.n, src, "weights.states") if w["states"] else None
    qy = _vector(w["outputs"], cm.p, src, "weights.outputs") if w["outputs"] else None
    if w["output_weights"]:
        names = list(cm.output_names)
        unknown = [n for n in w["output_weights"] if n not in names]
        check(not unknown, src, "weights.output_weights", unknown,
              f"unknown output names; the model's outputs are {names}")
        qy = np.array([float(w["output_weights"].get(n, 0.0)) for n in names])
    r = _vector(w["input"], cm.m, src, "weights.input")
    lim = spec.limits
    umax = (np.radians(_vector(lim["input_max_deg"], cm.m, src, "limits.input_max_deg"))
            if lim["input_max_deg"] else None)
    rate = (np.radians(_vector(lim["rate_max_deg_s"], cm.m, src, "limits.rate_max_deg_s"))
            if lim["rate_max_deg_s"] else None)
    ymax = _vector(lim["output_max"], cm.p, src, "limits.output_max") if lim[
        "output_max"] else None
    ymin = _vector(lim["output_min"], cm.p, src, "limits.output_min") if lim[
        "output_min"] else None
    est = spec.estimator
    tracked = est["tracked_outputs"] or None
    if tracked is not None:
        bad = [i for i in tracked if i >= cm.p]
        check(not bad, src, "estimator.tracked_outputs", list(tracked),
              f"the model has {cm.p} outputs")
    pe = est["kind"] == "prediction_enhancement"
    estimator = None
    with warnings.catch_warnings():
        # the file's limits are degrees by name (limits.input_max_deg <= 90): the API's
        # "degrees passed as radians?" warning on |u| > 1 rad would be wrong advice here
        warnings.filterwarnings("ignore", ".*degrees( per second)? passed as radians",
                                ControlWarning)
        try:
            if est["kind"] == "kalman":
                estimator = KalmanFilter(cm, *_noise_model(est, cm, src))
            elif est["kind"] == "disturbance_observer":
                estimator = DisturbanceObserver(
                    cm, DisturbanceModel(est["disturbance_model"]),
                    process_noise=est["process_noise"], disturbance_noise=est["disturbance_noise"],
                    measurement_noise=est["measurement_noise"])
            common = {"Qy": qy, "u_max": umax, "rate_max": rate, "prediction_enhancement": pe,
                      "estimator": estimator, "tracked_outputs": tracked}
            if lqr or spec.kind == "lqr":
                return LQR(cm, q, r, **common)
            p_term = None
            if w["terminal"] == "stage":
                p_term = q if q is not None else 0.0
            m = spec.mpc
            return MPC(cm, q, r, m["horizon"], P=p_term, y_max=ymax, y_min=ymin,
                       soft_weights=(lim["soft_linear"], lim["soft_quadratic"]),
                       preview=m["preview"], backend=m["backend"],
                       backend_options=dict(spec.backend_options),
                       fallback=Fallback(m["fallback"]), **common)
        except CaseError:  # already "<source>: <key> = ...": not prefixed twice
            raise
        except ValueError as exc:
            raise CaseError(f"{src}: {exc}") from None


def describe_spec() -> str:
    """Markdown tables of every key (for ``controllers/README.md``)."""
    out = []
    for name, fields in SECTIONS.items():
        out.append(f"### {'top level' if not name else '[' + name + ']'}\n")
        out.append("| key | default | meaning |")
        out.append("| --- | --- | --- |")
        for key, default, doc in describe(fields):
            f = fields[key]
            if f.choices:
                doc += f" (one of {', '.join(f.choices)})"
            out.append(f"| `{key}` | {default} | {doc} |")
        out.append("")
    for backend, fields in BACKEND_OPTIONS.items():
        out.append(f"### [mpc.options] for backend = \"{backend}\"\n")
        out.append("| key | default | meaning |")
        out.append("| --- | --- | --- |")
        for key, default, doc in describe(fields):
            out.append(f"| `{key}` | {default} | {doc} |")
        out.append("")
    return "\n".join(out)


__all__ = ["ControllerSpec", "build_controller", "check_backend_options", "describe_spec",
           "load_controller_spec"]
