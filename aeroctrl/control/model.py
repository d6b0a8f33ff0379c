"""The plant model as the controllers see it: standard form, controlled and disturbance inputs.

Every controller of :mod:`aeroctrl.control` works on the usual explicit form with inputs at the
current step. A descriptor model is made explicit (``E^-1 A``, ``E^-1 B``); a model whose inputs
act at the next step (the linearised UVLM, thesis eq 2.32, and the coupled aeroelastic models)
is taken in its command form (:meth:`aeroctrl.lti.DiscreteLTI.command_form`, the project's
timing convention): the command chosen at step ``k`` is the input the plant reaches at
``k + 1``, as the nonlinear plant's flap does, so the controller's state is the model's own
descriptor state and the one-sample actuation delay is part of the design model. The inputs
split into the controlled ones
``u`` (the flap) and the disturbance inputs ``w`` (the gust), which the controller never
commands but may know ahead (gust preview)::

    x[k+1] = A x[k] + B u[k] + Bw w[k]
    y[k]   = C x[k] + D u[k] + Dw w[k]

Measurement convention of the closed loop (:mod:`aeroctrl.sim`): the output measured at step
``k``, before the new input is chosen, is taken with the previous input still applied,
``y[k] = C x[k] + D u[k-1] + Dw w[k-1]``.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..lti import DiscreteLTI, _names


class ControlWarning(UserWarning):
    """A controller setting that may be a mistake (e.g. a flap bound above 1 rad: degrees
    passed as radians?); filter it with ``warnings.filterwarnings("ignore",
    category=ControlWarning)`` when intended."""


def is_gust_name(name: str) -> bool:
    """Whether an input's name says it is a gust (a disturbance no controller commands).

    Parameters
    ----------
    name
        The input's name (e.g. ``"gust w/V"``).
    """
    return "gust" in name.lower()


def as_lti(model: Any) -> DiscreteLTI | None:
    """The :class:`DiscreteLTI` of a model-like object: the model itself, the ``.model`` of a
    gust-alleviation :class:`~aeroctrl.workflows.gla.models.Reduced`, or the ``.rom`` of a
    :class:`~aeroctrl.rom.core.ReductionResult`; ``None`` for anything else.

    Parameters
    ----------
    model
        The object.
    """
    if isinstance(model, DiscreteLTI):
        return model
    for attr in ("model", "rom"):
        inner = getattr(model, attr, None)
        if isinstance(inner, DiscreteLTI):
            return inner
    return None


def _dense(m: object) -> np.ndarray:
    return m.toarray() if hasattr(m, "toarray") else np.asarray(m, dtype=float)


def _index_list(values: object, names: tuple[str, ...], m: int) -> list[int | str]:
    """``disturbance_inputs`` as a list of input indices (ints) and names: a bare name or
    index is one item; booleans, non-integral numbers and other types are one-line
    ``ValueError`` s naming the allowed values."""
    allowed = (f"allowed values are input indices 0..{m - 1}"
               f"{' or names ' + _names(names) if names else ''}, one or a list")
    if isinstance(values, str | int | float | np.integer | np.floating):
        values = [values]
    try:
        items = list(values)  # type: ignore[call-overload]
    except TypeError:
        raise ValueError(f"disturbance_inputs = {values!r}: {allowed}") from None
    out: list[int | str] = []
    for i in items:
        if isinstance(i, str):
            out.append(i)
        elif isinstance(i, bool | np.bool_) or not isinstance(
                i, int | float | np.integer | np.floating) or not np.isfinite(i) \
                or int(i) != i:
            raise ValueError(f"disturbance_inputs: {i!r} is not an input: {allowed}")
        else:
            out.append(int(i))
    return out


@dataclass(frozen=True)
class ControlModel:
    """Standard-form matrices of a model split into controlled and disturbance inputs.

    Attributes
    ----------
    A, B, Bw, C, D, Dw
        ``(n, n)``, ``(n, m)``, ``(n, nw)``, ``(p, n)``, ``(p, m)``, ``(p, nw)``.
    dt
        Sample time in seconds (:attr:`DiscreteLTI.time_step_seconds`).
    inputs, disturbances
        Indices of the controlled and disturbance inputs in the model's inputs.
    input_names, output_names
        Channel names (may be empty): ``input_names`` of the controlled inputs.
    disturbance_names
        Names of the disturbance inputs (may be empty).
    """

    A: np.ndarray
    B: np.ndarray
    Bw: np.ndarray
    C: np.ndarray
    D: np.ndarray
    Dw: np.ndarray
    dt: float
    inputs: tuple[int, ...]
    disturbances: tuple[int, ...]
    input_names: tuple[str, ...] = ()
    output_names: tuple[str, ...] = ()
    disturbance_names: tuple[str, ...] = ()

    @classmethod
    def of(cls, model: Any, disturbance_inputs: Sequence[int | str] | None = None
           ) -> ControlModel:
        """Split a model's inputs into controlled and disturbance inputs.

        Parameters
        ----------
        model
            A :class:`~aeroctrl.lti.DiscreteLTI` (explicit, in command form when its inputs act
            at the next step), an object carrying one (a gust-alleviation ``Reduced`` as
            ``.model``, a ``ReductionResult`` as ``.rom``), or a ``ControlModel``, returned as
            it is.
        disturbance_inputs
            The model's inputs that are disturbances, by index or by name (one, or a list;
            whole-number floats are indices, booleans are refused); all others are
            controlled. ``None`` (default) means none -- but an input named as a gust
            (``"gust w/V"``) is then an error, since no controller can command a gust: pass
            its index (or name), or ``()`` to command every input on purpose.

        Raises
        ------
        ValueError
            An index out of range, an unknown name, no controlled input left, or a gust input
            left to be commanded by default.
        """
        if isinstance(model, ControlModel):
            return model
        lti = as_lti(model)
        if lti is None:
            raise TypeError(f"expected a DiscreteLTI (or an object with one as .model), got "
                            f"{type(model).__name__}")
        model = lti
        names = tuple(model.input_names)
        m_all = model.n_inputs
        if disturbance_inputs is None:
            gusts = [i for i, n in enumerate(names) if is_gust_name(n)]
            if gusts:
                raise ValueError(
                    f"disturbance_inputs: input {gusts[0]} {names[gusts[0]]!r} is a gust, which "
                    f"no controller commands; pass disturbance_inputs={gusts} (or () to command "
                    f"every input {_names(names)})")
            disturbance_inputs = ()
        dist_set = set()
        for i in _index_list(disturbance_inputs, names, m_all):
            if isinstance(i, str):
                if i not in names:
                    raise ValueError(f"disturbance_inputs: no input named {i!r}; the model's "
                                     f"inputs are {_names(names)}")
                i = names.index(i)
            if not 0 <= i < m_all:
                raise ValueError(f"disturbance_inputs: input {i} out of range: the model has "
                                 f"{m_all} inputs {_names(names)}")
            dist_set.add(i)
        dist = tuple(sorted(dist_set))
        ctrl = tuple(i for i in range(m_all) if i not in dist)
        if not ctrl:
            raise ValueError("disturbance_inputs: the model has no controlled input left")
        s = model.command_form().standard()
        a, b, c, d = (_dense(s.A), _dense(s.B), _dense(s.C), _dense(s.D))
        return cls(A=a, B=b[:, ctrl], Bw=b[:, dist], C=c, D=d[:, ctrl], Dw=d[:, dist],
                   dt=float(model.time_step_seconds), inputs=ctrl, disturbances=dist,
                   input_names=tuple(names[i] for i in ctrl) if names else (),
                   output_names=tuple(model.output_names),
                   disturbance_names=tuple(names[i] for i in dist) if names else ())

    def __repr__(self) -> str:
        return (f"ControlModel({self.n} states, controlled {_names(self.input_names)}"
                f"{'' if self.input_names else f' ({self.m})'}, disturbances "
                f"{_names(self.disturbance_names) if self.nw else 'none'}, outputs "
                f"{_names(self.output_names)}, dt = {self.dt * 1e3:.4g} ms)")

    def output_indices(self, outputs: Sequence[int | str] | str | None) -> np.ndarray:
        """Indices of outputs given by index or by name.

        Parameters
        ----------
        outputs
            ``None`` (all), one name, or a sequence of indices and names.

        Raises
        ------
        ValueError
            An unknown name or an index out of range, naming the model's outputs.
        """
        if outputs is None:
            return np.arange(self.p)
        if isinstance(outputs, str):
            outputs = [outputs]
        out = []
        for o in outputs:
            if isinstance(o, str):
                if o not in self.output_names:
                    raise ValueError(f"outputs: no output named {o!r}; the model's outputs are "
                                     f"{_names(self.output_names)}")
                out.append(self.output_names.index(o))
            elif int(o) != o or not 0 <= int(o) < self.p:
                raise ValueError(f"outputs: index {o} out of range for {self.p} outputs "
                                 f"{_names(self.output_names)}")
            else:
                out.append(int(o))
        return np.asarray(out, int)

    @property
    def n(self) -> int:
        return self.A.shape[0]

    @property
    def m(self) -> int:
        return self.B.shape[1]

    @property
    def nw(self) -> int:
        return self.Bw.shape[1]

    @property
    def p(self) -> int:
        return self.C.shape[0]


def _as_float_array(value: object, name: str, allowed: str) -> np.ndarray:
    """``value`` as a float array, or a one-line ``ValueError`` naming ``name`` and what is
    allowed (a string, ``None`` inside a list, an object)."""
    try:
        return np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        shown = repr(value)
        shown = shown if len(shown) <= 40 else shown[:37] + "..."
        raise ValueError(f"{name} = {shown}: not a number or array of numbers; allowed values "
                         f"are {allowed}") from None


def _first_bad(a: np.ndarray, bad: np.ndarray) -> str:
    """``"nan at (i, j)"``: the first flagged entry of ``a`` and its index."""
    idx = np.unravel_index(int(np.argmax(bad)), a.shape) if a.size > 1 else ()
    if a.size == 1:
        return f"{a.reshape(-1)[0]:g}"
    where = "" if not idx else f" at {idx[0] if len(idx) == 1 else tuple(int(i) for i in idx)}"
    return f"{a[idx]:g}{where}"


def weight(value: object, size: int, name: str) -> np.ndarray:
    """A weight matrix from a scalar (``value * I``), a vector (diagonal) or a matrix.

    Parameters
    ----------
    value
        Scalar, ``(size,)`` diagonal or ``(size, size)`` matrix; finite entries.
    size
        Number of channels.
    name
        Name used in error messages (``"Q"``, ``"R"``, ...).

    Raises
    ------
    ValueError
        One line naming ``name`` and the allowed values if it is not numeric, has a NaN or an
        infinite entry, is not of the right size, or is not symmetric positive semidefinite.
    """
    allowed = (f"a finite scalar >= 0, ({size},) diagonal or ({size}, {size}) symmetric "
               "positive semidefinite matrix")
    w = _as_float_array(value, name, allowed)
    if not np.all(np.isfinite(w)):
        raise ValueError(f"{name}: entry {_first_bad(w, ~np.isfinite(w))} is not finite; "
                         f"allowed values are {allowed}")
    if w.ndim <= 1 and np.any(w < 0):
        raise ValueError(f"{name}: entry {_first_bad(w, w < 0)} is negative; allowed values "
                         f"are {allowed}")
    if w.ndim == 0:
        w = float(w) * np.eye(size)
    elif w.ndim == 1:
        if w.size != size:
            raise ValueError(f"{name}: {w.size} diagonal entries for {size} channels")
        w = np.diag(w)
    if w.shape != (size, size):
        raise ValueError(f"{name}: shape {w.shape}, expected {(size, size)}")
    if not np.allclose(w, w.T, atol=1e-12 * max(1.0, np.abs(w).max())):
        raise ValueError(f"{name}: not symmetric; allowed values are {allowed}")
    w = 0.5 * (w + w.T)
    if size and np.linalg.eigvalsh(w).min() < -1e-10 * max(1.0, np.abs(w).max()):
        raise ValueError(f"{name}: not positive semidefinite; allowed values are {allowed}")
    return w


def positive_definite(value: object, size: int, name: str, hint: str = "") -> np.ndarray:
    """:func:`weight`, required positive definite (a covariance that is inverted).

    Parameters
    ----------
    value, size, name
        As :func:`weight`.
    hint
        What to pass instead, appended to the error.

    Raises
    ------
    ValueError
        Naming ``name`` and the value if it is singular or indefinite.
    """
    w = weight(value, size, name)
    if size and np.linalg.eigvalsh(w).min() <= 1e-300:
        shown = value if np.ndim(value) == 0 else "a singular matrix"
        raise ValueError(f"{name} = {shown}: must be positive definite"
                         + (f"; {hint}" if hint else ""))
    return w


def check_input_bound(bound: np.ndarray | None, names: Sequence[str], name: str,
                      limit: float, unit: str) -> None:
    """Warn (:class:`ControlWarning`) about a bound that looks like degrees passed as radians:
    ``|bound| > limit`` on an input that is an angle (a name with ``flap``, ``beta``, ``rad``,
    ``deflection``, ``aileron``, ``elevator``, ``rudder``, or unnamed).

    Parameters
    ----------
    bound
        ``(m,)`` bound per controlled input (model units), or ``None``.
    names
        The controlled inputs' names (may be empty).
    name
        The argument's name (``"u_max"``, ``"u_min"``, ``"rate_max"``).
    limit
        Largest plausible magnitude (1 rad for deflections, 2 pi rad/s for rates).
    unit
        ``"rad"`` or ``"rad/s"`` (the message).
    """
    if bound is None:
        return
    angle = ("flap", "beta", "rad", "deflection", "aileron", "elevator", "rudder", "surface")
    for i, b in enumerate(np.atleast_1d(bound)):
        label = names[i] if i < len(names) else ""
        if not (np.isfinite(b) and abs(b) > limit):
            continue
        if label and not any(a in label.lower() for a in angle):
            continue
        deg = "deg/s" if unit == "rad/s" else "deg"
        warnings.warn(f"{name} = {b:g} {unit} for input {label or i!r} ({np.degrees(b):.4g} "
                      f"{deg}): degrees passed as radians? Give {unit}, e.g. "
                      f"np.radians({b:g})", ControlWarning, stacklevel=4)


def bound_vector(value: object, size: int, name: str) -> np.ndarray | None:
    """A bound per channel from a scalar or a vector (``None`` stays ``None``); NaN refused.

    Parameters
    ----------
    value
        ``None``, a scalar (the same for every channel) or ``(size,)``.
    size
        Number of channels.
    name
        Name used in error messages.

    Raises
    ------
    ValueError
        One line naming ``name``: not numeric, the wrong shape, or a NaN entry.
    """
    if value is None:
        return None
    allowed = f"a number or ({size},) numbers, +-inf for none"
    v = _as_float_array(value, name, allowed)
    if v.ndim == 0:
        v = np.full(size, float(v))
    if v.shape != (size,):
        raise ValueError(f"{name}: shape {v.shape}, expected ({size},)")
    if np.any(np.isnan(v)):
        raise ValueError(f"{name} = {_first_bad(v, np.isnan(v))}: NaN; allowed values are "
                         f"{allowed}")
    return v


def limit_vector(value: object, size: int, name: str, kind: str) -> np.ndarray | None:
    """A hard input bound per channel, checked against what the bound can mean.

    Parameters
    ----------
    value
        ``None`` (no bound), a scalar or ``(size,)``.
    size
        Number of controlled inputs.
    name
        The argument's name in error messages (``"u_max"``, ``"u_min"``, ``"rate_max"``).
    kind
        ``"upper"`` (finite or ``+inf``), ``"lower"`` (finite or ``-inf``) or ``"rate"``
        (positive, finite or ``+inf``).

    Raises
    ------
    ValueError
        One line naming ``name``, the offending entry and the allowed values.
    """
    units = {"upper": "model units, rad for a flap", "lower": "model units, rad for a flap",
             "rate": "units per second, rad/s for a flap"}[kind]
    allowed = {"upper": "finite numbers or +inf (no bound)",
               "lower": "finite numbers or -inf (no bound)",
               "rate": "positive finite numbers or +inf (no bound)"}[kind]
    allowed = f"{allowed}, scalar or ({size},), {units}"
    if value is None:
        return None
    v = _as_float_array(value, name, allowed)
    if v.ndim == 0:
        v = np.full(size, float(v))
    if v.shape != (size,):
        raise ValueError(f"{name}: shape {v.shape}, expected () or ({size},); allowed values "
                         f"are {allowed}")
    bad = {"upper": ~(v > -np.inf), "lower": ~(v < np.inf), "rate": ~(v > 0)}[kind]
    if np.any(bad):
        raise ValueError(f"{name} = {_first_bad(v, bad)}: allowed values are {allowed}")
    return v
