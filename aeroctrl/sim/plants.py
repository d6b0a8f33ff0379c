"""Plants a closed loop can drive one sample at a time: ``y = plant.step(u)``.

The runner (:mod:`aeroctrl.sim.runner`) needs nothing else from a plant; optionally
``reset() -> y0``, a ``state`` property (for full-state feedback) and ``dt`` (s). The
nonlinear aeroelastic plant of :mod:`aeroctrl.coupling` has the same interface; here are the
linear one and a zero controller for open-loop runs.

Timing convention (the project's, shared with :mod:`aeroctrl.control.model` and the nonlinear
plant :meth:`aeroctrl.coupling.plant.NonlinearPlant.step`): ``step(u)`` is called at sample ``k``
with the command ``u[k]`` and returns the outputs measured at ``k + 1``. A model with inputs at
the current step applies ``u[k]`` over the coming sample (zero-order hold):
``x[k+1] = A x[k] + B u[k]``, ``y[k+1] = C x[k+1] + D u[k]``. A model with inputs at the next
step (the linearised UVLM and the coupled aeroelastic models, ``E x[n+1] = A x[n] + B w[n+1]``)
is driven in its command form (:meth:`aeroctrl.lti.DiscreteLTI.command_form`): the command
chosen at ``k`` is the input reached at ``k + 1``, ``w[k+1] = u[k]``, as the nonlinear plant's
flap is, and the disturbance acting over the step is the one at ``k + 1``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ..control.model import as_lti, is_gust_name
from ..lti import DiscreteLTI, _names


class _Factor:
    def __init__(self, e: object) -> None:
        self.sparse = sp.issparse(e)
        self.lu = (spla.splu(sp.csc_matrix(e)) if self.sparse
                   else sla.lu_factor(np.asarray(e, float), check_finite=False))

    def solve(self, b: np.ndarray) -> np.ndarray:
        if self.sparse:
            return self.lu.solve(np.ascontiguousarray(b, dtype=float))
        return sla.lu_solve(self.lu, b, check_finite=False)


class LinearPlant:
    """A :class:`~aeroctrl.lti.DiscreteLTI` simulated sample by sample (dense or sparse,
    explicit or descriptor, without forming ``E^-1``).

    A model with inputs at the next step is simulated in its command form (module docstring):
    the state is its descriptor state ``x`` (the state of controllers designed on
    :meth:`~aeroctrl.lti.DiscreteLTI.command_form`), plus a delay state per input with direct
    feedthrough.

    Parameters
    ----------
    model
        The plant model (a :class:`~aeroctrl.lti.DiscreteLTI`, or an object carrying one as
        ``.model``/``.rom``, e.g. a gust-alleviation ROM); its inputs are the controlled
        inputs followed in place by the disturbance inputs listed in ``disturbance_inputs``.
    disturbance
        ``(N, nw)`` disturbance inputs per sample (the gust; ``(N,)`` for one): row ``k`` is
        the value at sample ``k`` (a model with inputs at the next step takes row ``k + 1``
        over the step from ``k``, one with inputs at the current step row ``k``); zero after
        the last row.
    disturbance_inputs
        Indices (or names) of the model inputs that are disturbances. Default none, but a
        gust-named input must be listed (as for the controllers,
        :meth:`aeroctrl.control.model.ControlModel.of`); ``()`` drives every input by command.
    x0
        Initial state of the (command-form) model (default zero).
    measurement_noise
        Standard deviation of white noise added to each output (scalar or ``(p,)``).
    process_noise
        Standard deviation of white noise added to each state per sample.
    seed
        Seed of the noise generator.

    Attributes
    ----------
    k
        Samples taken since ``reset``.
    dt
        Sample time (s).
    """

    def __init__(self, model: DiscreteLTI, disturbance: np.ndarray | None = None,
                 disturbance_inputs: Sequence[int | str] | None = None,
                 x0: np.ndarray | None = None,
                 measurement_noise: object = 0.0, process_noise: object = 0.0,
                 seed: int = 0) -> None:
        lti = as_lti(model)
        if lti is None:
            raise TypeError(f"LinearPlant: expected a DiscreteLTI (or an object with one as "
                            f".model), got {type(model).__name__}")
        model = lti
        self.model = model
        self._lead = 1 if model.inputs_at_next_step else 0
        model = model.command_form()
        self._sim = model
        n, m_all = model.n_states, model.n_inputs
        self.disturbance_inputs = _disturbance_indices(self.model, disturbance_inputs)
        self.control_inputs = tuple(i for i in range(m_all) if i not in
                                    self.disturbance_inputs)
        nw = len(self.disturbance_inputs)
        if disturbance is None:
            self.disturbance = np.zeros((0, nw))
        else:
            self.set_disturbance(disturbance)
        self._lu = _Factor(model.E) if model.E is not None else None
        self._d = model.D.toarray() if sp.issparse(model.D) else np.asarray(model.D, float)
        self._x0 = np.zeros(n) if x0 is None else np.asarray(x0, float).copy()
        if self._x0.shape != (n,):
            raise ValueError(f"LinearPlant: x0 has shape {self._x0.shape}, expected ({n},) (the "
                             "states of the model's command form)")
        self.measurement_noise = np.broadcast_to(np.asarray(measurement_noise, float),
                                                 (model.n_outputs,)).copy()
        self.process_noise = np.broadcast_to(np.asarray(process_noise, float), (n,)).copy()
        self.seed = seed
        self.dt = float(model.time_step_seconds)
        self.reset()

    @property
    def n_outputs(self) -> int:
        return self.model.n_outputs

    @property
    def output_names(self) -> tuple[str, ...]:
        return tuple(self.model.output_names)

    def set_disturbance(self, disturbance: np.ndarray) -> None:
        """Replace the disturbance inputs per sample.

        Parameters
        ----------
        disturbance
            ``(N, nw)``: row ``k`` acts over sample ``k`` since :meth:`reset`; zero after the
            last row.
        """
        nw = len(self.disturbance_inputs)
        d = np.asarray(disturbance, float)
        if nw == 0:
            raise ValueError("LinearPlant: disturbance given but disturbance_inputs is empty: "
                             "list the model's disturbance inputs (of "
                             f"{_names(self.model.input_names)}), e.g. disturbance_inputs=[1]")
        if d.ndim == 1 and nw == 1:
            d = d[:, None]
        if d.ndim != 2 or d.shape[1] != nw:
            names = _names(tuple(self.model.input_names[i] for i in self.disturbance_inputs)
                           if self.model.input_names else ())
            raise ValueError(f"LinearPlant: disturbance has shape {d.shape}, expected (N, {nw})"
                             f": one column per disturbance input {names}")
        if not np.all(np.isfinite(d)):
            k = int(np.argmax(~np.all(np.isfinite(d), axis=1)))
            raise ValueError(f"LinearPlant: disturbance sample {k} is not finite "
                             f"({d[k].tolist()}): the disturbance must be finite")
        self.disturbance = d

    @property
    def state(self) -> np.ndarray:
        """``(n,)`` the state now (the command form's: descriptor ``x`` for inputs at the next
        step)."""
        return self._x.copy()

    def reset(self) -> np.ndarray:
        """Back to ``x0`` and sample 0; returns the outputs there (zero input)."""
        self._x = self._x0.copy()
        self.k = 0
        self._rng = np.random.default_rng(self.seed)
        return self._measure(np.asarray(self._sim.C @ self._x))

    def _full_input(self, u: np.ndarray) -> np.ndarray:
        full = np.zeros(self._sim.n_inputs)
        full[list(self.control_inputs)] = u
        k = self.k + self._lead
        if self.disturbance_inputs and k < len(self.disturbance):
            full[list(self.disturbance_inputs)] = self.disturbance[k]
        return full

    def _measure(self, y: np.ndarray) -> np.ndarray:
        if np.any(self.measurement_noise):
            y = y + self.measurement_noise * self._rng.standard_normal(y.shape)
        return y

    def step(self, u: np.ndarray) -> np.ndarray:
        """Apply a command for one sample; returns ``y`` ``(p,)`` at the next sample.

        Parameters
        ----------
        u
            ``(m,)`` finite controlled inputs (model units), held over the sample.

        Raises
        ------
        ValueError
            ``u`` of the wrong size, ``None``, or with a NaN or infinite entry.
        """
        md = self._sim
        try:
            u = np.asarray(u, float).reshape(-1)
        except (TypeError, ValueError):
            u = np.zeros(0)
        if u.size != len(self.control_inputs):
            names = tuple(self.model.input_names[i] for i in self.control_inputs) \
                if self.model.input_names else ()
            raise ValueError(f"LinearPlant.step: u has {u.size} entries, the plant has "
                             f"{len(self.control_inputs)} commanded inputs {_names(names)}"
                             + ("" if self.disturbance_inputs else "; list its disturbance "
                                "inputs in disturbance_inputs"))
        if not np.all(np.isfinite(u)):
            raise ValueError(f"LinearPlant.step: u = {u.tolist()}: commands must be finite "
                             "(model units)")
        uf = self._full_input(u)
        rhs = np.asarray(md.A @ self._x) + np.asarray(md.B @ uf)
        x = rhs if self._lu is None else self._lu.solve(rhs)
        if np.any(self.process_noise):
            x = x + self.process_noise * self._rng.standard_normal(x.shape)
        self._x = x
        self.k += 1
        return self._measure(np.asarray(md.C @ x) + self._d @ uf)


def _disturbance_indices(model: DiscreteLTI, given: Sequence[int | str] | None
                         ) -> tuple[int, ...]:
    names = tuple(model.input_names)
    if given is None:
        gusts = [i for i, n in enumerate(names) if is_gust_name(n)]
        if gusts:
            raise ValueError(f"LinearPlant: disturbance_inputs: input {gusts[0]} "
                             f"{names[gusts[0]]!r} is a gust; pass disturbance_inputs={gusts} "
                             f"(or () to command every input {_names(names)})")
        return ()
    out = []
    for i in given:
        if isinstance(i, str):
            if i not in names:
                raise ValueError(f"LinearPlant: disturbance_inputs: no input named {i!r}; the "
                                 f"model's inputs are {_names(names)}")
            i = names.index(i)
        if int(i) != i or not 0 <= int(i) < model.n_inputs:
            raise ValueError(f"LinearPlant: disturbance_inputs: input {i} out of range for "
                             f"{model.n_inputs} inputs")
        out.append(int(i))
    return tuple(sorted(set(out)))


class ZeroInput:
    """The open-loop "controller": always commands zero (never previews the gust).

    Parameters
    ----------
    n_inputs
        Number of commanded inputs ``m``.
    """

    preview = False

    def __init__(self, n_inputs: int = 1) -> None:
        if isinstance(n_inputs, bool) or not isinstance(n_inputs, int | np.integer) \
                or n_inputs < 1:
            raise ValueError(f"ZeroInput: n_inputs = {n_inputs!r}: allowed values are integers "
                             ">= 1 (the commanded inputs)")
        self._u = np.zeros(int(n_inputs))

    def step(self, measurement: np.ndarray, preview: np.ndarray | None = None) -> np.ndarray:
        """Zero ``(m,)``, whatever the arguments.

        Parameters
        ----------
        measurement
            Ignored.
        preview
            Ignored.
        """
        return self._u.copy()

    def reset(self) -> None:
        """Nothing to reset."""
