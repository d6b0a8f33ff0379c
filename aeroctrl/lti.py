"""One discrete-time state-space type for every linear model of the project.

:class:`DiscreteLTI` is explicit (``E = I``) or descriptor, and its inputs act either at the
current step or, as in the linearised UVLM (thesis eq 2.32), at the next one::

    E x[n+1] = A x[n] + B u[n]        (inputs_at_next_step=False, the usual form)
    E x[n+1] = A x[n] + B u[n+1]      (inputs_at_next_step=True)
    y[n]     = C x[n] + D u[n]

Both describe the transfer function ``H(z) = C (zE - A)^-1 z^d B + D`` (``d = 1`` for inputs at
the next step). :meth:`DiscreteLTI.standard` converts to the usual explicit form with the state
``xi[n] = x[n] - E^-1 B u[n]``, which python-control and most algorithms expect:
``xi[n+1] = Ah xi[n] + Ah Bh u[n]``, ``y[n] = C xi[n] + (D + C Bh) u[n]`` with
``Ah = E^-1 A``, ``Bh = E^-1 B``.

Frequencies are angular frequencies in the model's time unit: for the nondimensional
aerodynamics (time unit ``c/(2V)``) they are reduced frequencies ``k = omega c/(2V)`` and
``z = exp(i k dt)``. A nondimensional model carries the :class:`~aeroctrl.scaling.Scaling` that
makes it dimensional (``time_step_seconds``).

Matrices are numpy arrays or scipy sparse matrices (for large descriptor models); every method
works with either, converting to dense only where an algorithm needs it (eigenvalues, explicit
forms).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .scaling import Scaling

Matrix = Any  # numpy.ndarray or scipy sparse matrix
_MATRICES = ("A", "B", "C", "D", "E")


def _dense(m: Matrix) -> np.ndarray:
    return m.toarray() if sp.issparse(m) else np.asarray(m)


def _matmul(a: Matrix, b: Matrix) -> Matrix:
    out = a @ b
    return sp.csr_matrix(out) if sp.issparse(out) else np.asarray(out)


_SINGULAR = ("DiscreteLTI.E is singular{detail}: allowed values are a non-singular descriptor "
             "matrix (a model with algebraic states, E x[n+1] = A x[n] + B u with rank(E) < n, "
             "is not supported: eliminate those states first)")


def _checked_matrix(value: Any, name: str) -> Matrix:
    """``value`` as a real, finite 2-D float matrix (dense: a float64 array; scipy sparse kept
    sparse); else a one-line ``ValueError`` naming ``DiscreteLTI.<name>``."""
    if sp.issparse(value):
        if value.format in ("lil", "dok"):
            value = value.tocsr()  # lil / dok hold their entries in lists or a dict
        if np.iscomplexobj(value.data) or not np.issubdtype(value.dtype, np.number):
            raise ValueError(f"DiscreteLTI.{name}: dtype {value.dtype}: allowed values are "
                             "real matrices (float)")
        if not np.all(np.isfinite(value.data)):
            raise ValueError(f"DiscreteLTI.{name} has non-finite entries (NaN or inf): allowed "
                             "values are finite real matrices")
        return value
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError):  # ragged nested lists
        raise ValueError(f"DiscreteLTI.{name} is not a matrix ({type(value).__name__}): "
                         "allowed values are 2-D real arrays or scipy sparse matrices") from None
    if not (np.issubdtype(arr.dtype, np.number) or arr.dtype == np.bool_):
        raise ValueError(f"DiscreteLTI.{name} is not a numeric matrix ({type(value).__name__}"
                         f", dtype {arr.dtype}): allowed values are 2-D real arrays or scipy "
                         "sparse matrices")
    if np.iscomplexobj(arr):
        raise ValueError(f"DiscreteLTI.{name}: dtype {arr.dtype}: allowed values are real "
                         "matrices (float)")
    if arr.ndim != 2:
        raise ValueError(f"DiscreteLTI.{name} has shape {arr.shape} ({arr.ndim}-D): allowed "
                         "values are 2-D matrices (e.g. np.atleast_2d or reshape(n, m))")
    arr = np.asarray(arr, dtype=float)
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"DiscreteLTI.{name} has non-finite entries (NaN or inf): allowed "
                         "values are finite real matrices")
    return arr


def _check_no_zero_row(e: Matrix) -> None:
    """Refuse a descriptor matrix with a zero row or column (an algebraic state: singular)."""
    if sp.issparse(e):
        nz = abs(sp.csr_matrix(e))
        rows, cols = np.asarray(nz.max(axis=1).todense()).ravel(), \
            np.asarray(nz.max(axis=0).todense()).ravel()
    else:
        rows, cols = np.abs(e).max(axis=1, initial=0.0), np.abs(e).max(axis=0, initial=0.0)
    for what, v in (("row", rows), ("column", cols)):
        if v.size and v.min() == 0.0:
            raise ValueError(_SINGULAR.format(detail=f" (zero {what} {int(np.argmin(v))})"))


class _Solver:
    """Factorisation of one square matrix, dense or sparse (the descriptor matrix ``E``);
    a singular one is a one-line ``ValueError``."""

    def __init__(self, m: Matrix) -> None:
        self.sparse = sp.issparse(m)
        if self.sparse:
            try:
                self.lu = spla.splu(sp.csc_matrix(m))
            except RuntimeError as exc:  # "Factor is exactly singular"
                raise ValueError(_SINGULAR.format(detail=f" ({exc})")) from None
        else:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", sla.LinAlgWarning)
                self.lu = sla.lu_factor(np.asarray(m), check_finite=False)
            piv = np.abs(np.diag(self.lu[0]))
            if piv.size and not (piv.min() > 0 and np.isfinite(piv.max())):
                # an exactly zero pivot, as LAPACK reports it (a nearly singular E is the
                # model's conditioning, not refused here)
                raise ValueError(_SINGULAR.format(detail=f" (zero LU pivot {int(np.argmin(piv))})"))

    def solve(self, b: Matrix) -> np.ndarray:
        b = _dense(b)
        if not self.sparse:
            return sla.lu_solve(self.lu, b, check_finite=False)
        if np.iscomplexobj(b):
            return self.lu.solve(b.real.copy()) + 1j * self.lu.solve(b.imag.copy())
        return self.lu.solve(np.ascontiguousarray(b, dtype=float))


TIME_UNITS = ("seconds", "nondimensional")
"""The time units of :meth:`DiscreteLTI.to_control` and :meth:`DiscreteLTI.from_control`."""
FREQUENCY_UNITS = ("model", "rad/s", "Hz")
"""The frequency units of :meth:`DiscreteLTI.frequency_response`: the model's own (reduced
frequency ``k`` for a nondimensional model, rad/s otherwise), rad/s or Hz."""
KIND = "discrete_lti"
"""The ``kind`` of a saved :class:`DiscreteLTI` artifact."""


def _names(names: tuple[str, ...], limit: int = 6) -> str:
    if not names:
        return "unnamed"
    if len(names) <= limit:
        return "[" + ", ".join(repr(n) for n in names) + "]"
    head = ", ".join(repr(n) for n in names[:3])
    return f"[{head}, ... {names[-1]!r}] ({len(names)})"


def _check_time_unit(time: str, where: str) -> None:
    if time not in TIME_UNITS:
        raise ValueError(f"{where}: time = {time!r}: allowed values are "
                         + ", ".join(repr(t) for t in TIME_UNITS))


@dataclass(frozen=True, repr=False)
class DiscreteLTI:
    """A discrete-time linear time-invariant model, explicit or descriptor.

    Parameters
    ----------
    A, B, C, D
        ``(n, n)``, ``(n, m)``, ``(p, n)``, ``(p, m)``, real and finite: array-likes (kept as
        float64 arrays) or scipy sparse matrices (kept sparse).
    dt
        Sample time in the model's time unit (nondimensional ``2 V dt_s / c`` for the
        aerodynamics, seconds for dimensional models), finite and ``> 0``.
    E
        ``(n, n)`` non-singular descriptor matrix, or ``None`` for the identity. Algebraic
        states (a singular ``E``) are not supported: a zero row or column is refused here, any
        other singular ``E`` where it is factorised (:meth:`explicit`, :meth:`simulate`).
    inputs_at_next_step
        ``True`` when the state equation takes ``u[n+1]`` (thesis eq 2.32).
    scaling
        The :class:`~aeroctrl.scaling.Scaling` of a nondimensional model, else ``None``.
    input_names, output_names
        Optional channel names.

    Raises
    ------
    ValueError
        One line naming the matrix (``DiscreteLTI.A`` ...) or ``dt`` and what is allowed:
        complex, non-finite, not 2-D, inconsistent shapes, a non-positive or non-finite
        ``dt``, a singular ``E``.
    """

    A: Matrix
    B: Matrix
    C: Matrix
    D: Matrix
    dt: float
    E: Matrix | None = None
    inputs_at_next_step: bool = False
    scaling: Scaling | None = None
    input_names: tuple[str, ...] = ()
    output_names: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        for name in _MATRICES:
            value = getattr(self, name)
            if value is not None or name != "E":
                object.__setattr__(self, name, _checked_matrix(value, name))
        dt = self.dt
        if isinstance(dt, bool) or not isinstance(dt, int | float | np.integer | np.floating) \
                or not 0 < dt < np.inf:
            raise ValueError(f"DiscreteLTI.dt = {dt!r}: allowed values are finite numbers > 0 "
                             "(the sample time in the model's time unit)")
        object.__setattr__(self, "dt", float(dt))
        n = self.A.shape[0]
        shapes = {"A": (n, n), "B": (n, None), "C": (None, n)}
        if self.E is not None:
            shapes["E"] = (n, n)
        for name, (r, c) in shapes.items():
            s = getattr(self, name).shape
            if (r is not None and s[0] != r) or (c is not None and s[1] != c):
                raise ValueError(f"DiscreteLTI.{name} has shape {s}, inconsistent with "
                                 f"A {self.A.shape}")
        if self.D.shape != (self.C.shape[0], self.B.shape[1]):
            raise ValueError(f"DiscreteLTI.D has shape {self.D.shape}, expected "
                             f"{(self.C.shape[0], self.B.shape[1])}")
        if self.E is not None:
            _check_no_zero_row(self.E)
        for name, size in (("input_names", self.n_inputs), ("output_names", self.n_outputs)):
            names = getattr(self, name)
            if names and len(names) != size:
                raise ValueError(f"DiscreteLTI.{name} has {len(names)} names for {size} "
                                 "channels")

    # --- sizes and properties -----------------------------------------------------------------
    @property
    def n_states(self) -> int:
        return self.A.shape[0]

    @property
    def n_inputs(self) -> int:
        return self.B.shape[1]

    @property
    def n_outputs(self) -> int:
        return self.C.shape[0]

    @property
    def is_descriptor(self) -> bool:
        return self.E is not None

    @property
    def nyquist_frequency(self) -> float:
        """``pi / dt``: the highest angular frequency the sampling resolves (model units)."""
        return float(np.pi / self.dt)

    @property
    def time_step_seconds(self) -> float:
        """The sample time in seconds (``dt`` times the scaling's time unit if nondimensional)."""
        return self.dt * (self.scaling.time if self.scaling is not None else 1.0)

    def _e(self) -> Matrix:
        if self.E is not None:
            return self.E
        n = self.n_states
        return sp.identity(n, format="csr") if sp.issparse(self.A) else np.eye(n)

    # --- conversions --------------------------------------------------------------------------
    def explicit(self) -> DiscreteLTI:
        """The same model with ``E = I`` (dense ``E^-1 A``, ``E^-1 B``), timing unchanged."""
        if self.E is None:
            return self
        lu = _Solver(self.E)
        return replace(self, A=lu.solve(self.A), B=lu.solve(self.B), C=_dense(self.C),
                       D=_dense(self.D), E=None)

    def standard(self) -> DiscreteLTI:
        """The usual explicit form with inputs at the current step (``xi = x - E^-1 B u``)."""
        m = self.explicit()
        if not self.inputs_at_next_step:
            return m
        a, b, c, d = _dense(m.A), _dense(m.B), _dense(m.C), _dense(m.D)
        return replace(m, A=a, B=a @ b, C=c, D=d + c @ b, inputs_at_next_step=False)

    def command_form(self) -> DiscreteLTI:
        """The model driven by commands: the input chosen at sample ``k`` acts at ``k + 1``.

        This is the project's timing convention for closed loops (the nonlinear plant's, see
        :meth:`aeroctrl.coupling.plant.NonlinearPlant.step`): at sample ``k`` a controller
        measures ``y[k]`` (or the state ``x[k]``) and issues ``u[k]``, which the plant reaches
        at ``k + 1``. For a model with inputs at the next step (``E x[n+1] = A x[n] +
        B w[n+1]``) that is ``w[k+1] = u[k]``, so the same matrices read as an ordinary model
        with inputs at the current step: ``E x[k+1] = A x[k] + B u[k]``, ``y[k] = C x[k] +
        D u[k-1]``. An input with direct feedthrough (a non-zero column of ``D``) gets a delay
        state ``z[k] = u[k-1]`` so that the outputs stay strictly causal; the transfer function
        is ``z^-1 H(z)``: one sample of delay, carried by the model rather than by an offset in
        the loop. A model with inputs at the current step is returned unchanged.

        Returns
        -------
        DiscreteLTI
            ``inputs_at_next_step=False``, states ``[x; z]`` (``z``: one delay state per input
            with feedthrough), the same inputs, outputs, sample time and scaling.
        """
        if not self.inputs_at_next_step:
            return self
        d = self.D.toarray() if sp.issparse(self.D) else np.asarray(self.D, float)
        fed = np.nonzero(np.any(d != 0.0, axis=0))[0]
        if fed.size == 0:
            return replace(self, inputs_at_next_step=False)
        m, nz = self.n_inputs, fed.size
        sel = np.zeros((nz, m))
        sel[np.arange(nz), fed] = 1.0
        if sp.issparse(self.A) or sp.issparse(self.B):
            a = sp.block_diag([sp.csr_matrix(self.A), sp.csr_matrix((nz, nz))], format="csr")
            b = sp.vstack([sp.csr_matrix(self.B), sp.csr_matrix(sel)], format="csr")
            c = sp.hstack([sp.csr_matrix(self.C), sp.csr_matrix(d[:, fed])], format="csr")
            e = sp.block_diag([sp.csr_matrix(self._e()), sp.identity(nz)], format="csr")
            dd = sp.csr_matrix((self.n_outputs, m))
        else:
            a = sla.block_diag(_dense(self.A), np.zeros((nz, nz)))
            b = np.vstack([_dense(self.B), sel])
            c = np.hstack([_dense(self.C), d[:, fed]])
            e = None if self.E is None else sla.block_diag(_dense(self.E), np.eye(nz))
            dd = np.zeros((self.n_outputs, m))
        return replace(self, A=a, B=b, C=c, D=dd, E=e, inputs_at_next_step=False)

    def to_control(self, time: str = "seconds") -> Any:
        """A python-control ``StateSpace`` of the standard form, with the channel names.

        Parameters
        ----------
        time
            ``"seconds"`` (default): sample time :attr:`time_step_seconds`, so that
            ``control.forced_response`` takes times in s and ``control.bode`` frequencies in
            rad/s; ``"nondimensional"``: the model's own :attr:`dt` (for the nondimensional
            aerodynamics, frequencies are then reduced frequencies ``k``).

        Returns
        -------
        control.StateSpace
            Discrete-time, inputs acting at the current step (:meth:`standard`); the matrices
            are the same for either time unit, only ``dt`` differs.
        """
        import control

        _check_time_unit(time, "to_control")
        s = self.standard()
        kw = {}
        if self.input_names:
            kw["inputs"] = list(self.input_names)
        if self.output_names:
            kw["outputs"] = list(self.output_names)
        dt = self.time_step_seconds if time == "seconds" else self.dt
        return control.ss(_dense(s.A), _dense(s.B), _dense(s.C), _dense(s.D), dt, **kw)

    @classmethod
    def from_control(cls, system: Any, scaling: Scaling | None = None,
                     time: str = "seconds") -> DiscreteLTI:
        """From a discrete-time python-control ``StateSpace``.

        Parameters
        ----------
        system
            The ``control.StateSpace`` (its input and output labels become the names); its
            ``dt`` must be a number (``dt=True``, unspecified, is an error).
        scaling
            The :class:`~aeroctrl.scaling.Scaling` of a nondimensional model, or ``None`` for
            a model in seconds.
        time
            The unit of ``system.dt``: ``"seconds"`` (default, as :meth:`to_control` writes
            it; with a ``scaling`` the model's ``dt`` is ``system.dt / scaling.time``) or
            ``"nondimensional"`` (``system.dt`` is already in the scaling's time unit).

        Raises
        ------
        ValueError
            For a continuous-time system, an unspecified sample time or an unknown ``time``.

        Warns
        -----
        UserWarning
            With a ``scaling`` and ``time="seconds"``, when ``system.dt`` is more than 20 of
            the scaling's time units (ten chords travelled per step): probably a
            nondimensional sample time read as seconds.
        """
        _check_time_unit(time, "from_control")
        dt = system.dt
        if dt is None or dt is False or dt == 0:
            raise ValueError("from_control: the system is continuous-time (dt = 0 or None); "
                             "discretise it first (control.sample_system)")
        if dt is True:
            raise ValueError("from_control: the system's sample time is unspecified "
                             "(dt=True); give it one, e.g. control.ss(A, B, C, D, 0.002)")
        dt = float(dt)
        if scaling is not None and time == "seconds":
            nd = dt / scaling.time
            if nd > 20.0:
                warnings.warn(f"from_control: dt = {dt:.6g} s is {nd:.4g} time units c/(2V) = "
                              f"{scaling.time:.4g} s of the scaling; if the system's dt is "
                              "nondimensional pass time='nondimensional'", stacklevel=2)
            dt = nd
        names_in = tuple(getattr(system, "input_labels", ()) or ())
        names_out = tuple(getattr(system, "output_labels", ()) or ())
        return cls(np.asarray(system.A), np.asarray(system.B), np.asarray(system.C),
                   np.asarray(system.D), dt, scaling=scaling, input_names=names_in,
                   output_names=names_out)

    # --- persistence and export -------------------------------------------------------------
    def __repr__(self) -> str:
        form = "descriptor" if self.is_descriptor else "explicit"
        timing = "inputs at the next step" if self.inputs_at_next_step else \
            "inputs at the current step"
        storage = "sparse" if sp.issparse(self.A) else "dense"
        if self.scaling is not None:
            dt = f"dt = {self.time_step_seconds * 1e3:.4g} ms ({self.dt:.4g} c/2V)"
        else:
            dt = f"dt = {self.dt * 1e3:.4g} ms"
        return (f"DiscreteLTI({self.n_states} states, inputs {_names(self.input_names)}, "
                f"outputs {_names(self.output_names)}, {dt}, {form}, {timing}, {storage})")

    def save(self, path: str | Path, meta: dict[str, Any] | None = None) -> Path:
        """Save the model as a checksummed ``.npz`` artifact (:func:`aeroctrl.io.save_artifact`:
        atomic, no pickle), sparse matrices kept sparse; :meth:`load` reads it back.

        Parameters
        ----------
        path
            Target file (``.npz``).
        meta
            Extra JSON-ready metadata stored with it (e.g. the case name).

        Returns
        -------
        Path
            ``path``.
        """
        from .io import save_artifact

        arrays, m = self.to_arrays()
        return save_artifact(path, arrays, {"kind": KIND, "model": m, "user": dict(meta or {})})

    @classmethod
    def load(cls, path: str | Path) -> DiscreteLTI:
        """Load a model written by :meth:`save` (checksum verified).

        Parameters
        ----------
        path
            The ``.npz`` file.

        Raises
        ------
        aeroctrl.errors.ArtifactError
            Missing, corrupt or foreign file, or an artifact of another kind.
        """
        from .errors import ArtifactError
        from .io import load_artifact

        arrays, meta = load_artifact(path)
        if meta.get("kind") != KIND:
            raise ArtifactError(f"{path}: holds a {meta.get('kind')!r} artifact, not a "
                                f"DiscreteLTI ({KIND!r}); load it with its own class")
        try:
            return cls.from_arrays(arrays, meta["model"])
        except (ArtifactError, KeyError) as exc:
            raise ArtifactError(f"{path}: {exc}") from None

    def to_mat(self, path: str | Path, extra: dict[str, Any] | None = None) -> Path:
        """Write the standard form for MATLAB (``scipy.io.savemat``, atomically).

        The file holds ``A, B, C, D`` (dense), ``Ts`` (s), ``InputName`` and ``OutputName``
        (cell arrays), ``TimeUnit = 'seconds'``, and for a nondimensional model
        ``Ts_nondimensional`` and ``Scaling`` (a struct: ``chord`` m, ``velocity`` m/s,
        ``density`` kg/m^3, ``time`` s). In MATLAB::

            S = load('rom.mat');
            sys = ss(S.A, S.B, S.C, S.D, S.Ts, 'InputName', S.InputName, ...
                     'OutputName', S.OutputName);

        Parameters
        ----------
        path
            Target file (``.mat``).
        extra
            More variables (name -> array or scalar), e.g. Hankel singular values.

        Returns
        -------
        Path
            ``path``.
        """
        from .io import save_mat

        s = self.standard()
        data: dict[str, Any] = {
            "A": _dense(s.A), "B": _dense(s.B), "C": _dense(s.C), "D": _dense(s.D),
            "Ts": float(self.time_step_seconds), "TimeUnit": "seconds",
            "InputName": np.array(list(self.input_names) or
                                  [f"u{i}" for i in range(self.n_inputs)], dtype=object),
            "OutputName": np.array(list(self.output_names) or
                                   [f"y{i}" for i in range(self.n_outputs)], dtype=object)}
        if self.scaling is not None:
            sc = self.scaling
            data["Ts_nondimensional"] = float(self.dt)
            data["Scaling"] = {"chord": sc.chord, "velocity": sc.velocity,
                               "density": sc.density, "time": sc.time}
        data.update(extra or {})
        return save_mat(path, data)

    # --- composition --------------------------------------------------------------------------
    def to_arrays(self, prefix: str = "") -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """The model as plain arrays and JSON metadata, for :func:`aeroctrl.io.save_artifact`.

        Parameters
        ----------
        prefix
            Prepended to every array name (to store several models in one artifact).

        Returns
        -------
        arrays, meta
            ``arrays``: each matrix, sparse ones as CSR ``_data``/``_indices``/``_indptr``
            triplets; ``meta``: ``dt``, ``inputs_at_next_step``, names, the scaling
            ``[chord (m), velocity (m/s), density (kg/m^3)]`` and the shapes of the sparse ones.
        """
        arrays: dict[str, np.ndarray] = {}
        meta: dict[str, Any] = {"dt": float(self.dt),
                                "inputs_at_next_step": bool(self.inputs_at_next_step),
                                "input_names": list(self.input_names),
                                "output_names": list(self.output_names), "sparse": {}}
        if self.scaling is not None:
            sc = self.scaling
            meta["scaling"] = [sc.chord, sc.velocity, sc.density]
        for name in _MATRICES:
            m = getattr(self, name)
            if m is None:
                continue
            key = prefix + name
            if sp.issparse(m):
                m = sp.csr_matrix(m)
                arrays[key + "_data"], arrays[key + "_indices"] = m.data, m.indices
                arrays[key + "_indptr"] = m.indptr
                meta["sparse"][name] = list(m.shape)
            else:
                arrays[key] = np.asarray(m)
        return arrays, meta

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray], meta: dict[str, Any],
                    prefix: str = "") -> DiscreteLTI:
        """The inverse of :meth:`to_arrays`.

        Parameters
        ----------
        arrays, meta
            As returned by :meth:`to_arrays` (e.g. from :func:`aeroctrl.io.load_artifact`).
        prefix
            The prefix the arrays were stored with.

        Raises
        ------
        aeroctrl.errors.ArtifactError
            Arrays and metadata that do not make a model (missing entries, inconsistent sparse
            shapes or indices): one line naming the reason.
        """
        from .errors import ArtifactError

        try:
            mats: dict[str, Any] = {}
            for name in _MATRICES:
                key = prefix + name
                if name in meta.get("sparse", {}):
                    shape = tuple(int(n) for n in meta["sparse"][name])
                    m = sp.csr_matrix((arrays[key + "_data"], arrays[key + "_indices"],
                                       arrays[key + "_indptr"]), shape=shape)
                    m.check_format(full_check=True)
                    mats[name] = m
                elif name == "E":
                    mats[name] = arrays.get(key)
                else:
                    mats[name] = arrays[key]
            sc = Scaling(*meta["scaling"]) if meta.get("scaling") else None
            return cls(A=mats["A"], B=mats["B"], C=mats["C"], D=mats["D"],
                       dt=float(meta["dt"]), E=mats["E"],
                       inputs_at_next_step=bool(meta["inputs_at_next_step"]), scaling=sc,
                       input_names=tuple(meta["input_names"]),
                       output_names=tuple(meta["output_names"]))
        except (KeyError, ValueError, TypeError, IndexError) as exc:
            what = f"missing entry {exc}" if isinstance(exc, KeyError) else str(exc)
            raise ArtifactError(f"arrays and metadata do not make a model "
                                f"({type(exc).__name__}: {what.splitlines()[0] if what else ''})"
                                ) from None

    def with_input_map(self, t: Matrix, names: tuple[str, ...] = ()) -> DiscreteLTI:
        """Inputs ``v`` with ``u = T v``: ``B -> B T``, ``D -> D T``.

        Parameters
        ----------
        t
            ``(m, k)`` map from the new inputs to the model's, dense or sparse.
        names
            ``k`` new input names (default none).
        """
        return replace(self, B=_matmul(self.B, t), D=_matmul(self.D, t), input_names=names)

    def with_output_map(self, t: Matrix, names: tuple[str, ...] = ()) -> DiscreteLTI:
        """Outputs ``T y``: ``C -> T C``, ``D -> T D``.

        Parameters
        ----------
        t
            ``(k, p)`` map from the model's outputs to the new ones, dense or sparse.
        names
            ``k`` new output names (default none).
        """
        return replace(self, C=_matmul(t, self.C), D=_matmul(t, self.D), output_names=names)

    def project(self, v: np.ndarray, w: np.ndarray | None = None) -> DiscreteLTI:
        """Petrov-Galerkin projection ``x = V x_r`` with test basis ``W`` (default ``V``):
        ``W^T E V, W^T A V, W^T B, C V`` (a descriptor model unless ``W^T E V = I``).

        Parameters
        ----------
        v
            ``(n, r)`` trial basis.
        w
            ``(n, r)`` test basis; default ``v`` (Galerkin).
        """
        w = v if w is None else w
        e = _dense(w.T @ self._e() @ v)
        a = _dense(w.T @ (self.A @ v))
        b = _dense(w.T @ self.B)
        c = _dense(self.C @ v)
        return replace(self, A=a, B=b, C=c, D=_dense(self.D),
                       E=None if np.allclose(e, np.eye(e.shape[0])) else e)

    # --- analysis -----------------------------------------------------------------------------
    def eigenvalues(self) -> np.ndarray:
        """Discrete-time poles: eigenvalues of the pencil ``(A, E)`` (dense; sorted by
        decreasing modulus)."""
        a = _dense(self.A)
        lam = sla.eigvals(a) if self.E is None else sla.eigvals(a, _dense(self.E))
        return lam[np.argsort(-np.abs(lam))]

    def spectral_radius(self) -> float:
        """Largest pole modulus (``< 1``: asymptotically stable)."""
        return float(np.abs(self.eigenvalues()).max())

    def frequency_response(self, omega: float | np.ndarray, unit: str = "model"
                           ) -> np.ndarray:
        """``H(z)`` at ``z = exp(i omega dt)``: ``(p, m, nw)`` complex, ``nw`` frequencies.

        Parameters
        ----------
        omega
            Frequencies, scalar or ``(nw,)``, in ``unit``.
        unit
            ``"model"`` (default): radians per model time unit -- the reduced frequency
            ``k = omega c/(2V)`` for a nondimensional model, rad/s for a model in seconds;
            ``"rad/s"``; ``"Hz"`` (cycles per second).
        """
        if unit not in FREQUENCY_UNITS:
            raise ValueError(f"frequency_response: unit = {unit!r}: allowed values are "
                             + ", ".join(repr(u) for u in FREQUENCY_UNITS))
        omega = np.asarray(omega, dtype=float)
        if unit == "Hz":
            omega = 2.0 * np.pi * omega
        if unit != "model" and self.scaling is not None:
            omega = omega * self.scaling.time
        w = np.atleast_1d(np.asarray(omega, dtype=float))
        e = self._e()
        out = np.empty((self.n_outputs, self.n_inputs, w.size), dtype=complex)
        b = _dense(self.B) if not sp.issparse(self.A) else sp.csc_matrix(self.B)
        c, d = self.C, _dense(self.D)
        for i, om in enumerate(w):
            z = np.exp(1j * om * self.dt)
            m = z * e - self.A
            if sp.issparse(m):
                x = spla.splu(sp.csc_matrix(m, dtype=complex)).solve(
                    _dense(b).astype(complex))
            else:
                x = sla.solve(m, b.astype(complex), check_finite=False)
            x = x * z if self.inputs_at_next_step else x
            out[:, :, i] = np.asarray(c @ x) + d
        return out

    def simulate(self, u: np.ndarray, x0: np.ndarray | None = None
                 ) -> tuple[np.ndarray, np.ndarray]:
        """Time response to inputs ``u`` ``(N, m)``.

        One initial-state convention for every form: by default the model is *at rest* before
        step 0 (zero state, zero inputs), as ``control.forced_response`` assumes for the
        standard form, so ``model.simulate(u)``, ``model.standard().simulate(u)`` and
        ``control.forced_response(model.to_control(), U=u.T)`` give the same outputs. With
        inputs at the next step, ``x[n]`` for ``n >= 0`` solves ``E x[n] = A x[n-1] + B u[n]``
        (``x[-1] = 0``: the input of step 0 already acts on ``x[0] = E^-1 B u[0]``); otherwise
        ``E x[n] = A x[n-1] + B u[n-1]`` from ``x[0] = 0``.

        Parameters
        ----------
        u
            ``(N, m)`` inputs at steps ``0 .. N-1`` (``(N,)`` for one input).
        x0
            ``(n,)`` this model's own state at step 0 (the descriptor ``x[0]`` with inputs at
            the next step; ``x0 = 0`` there is the reference state with ``u[0]`` not yet
            felt); default: at rest, as above.

        Returns
        -------
        y
            ``(N, p)`` outputs.
        x
            ``(N, n)`` states.
        """
        u = np.asarray(u, dtype=float)
        if u.ndim == 1 and self.n_inputs == 1:
            u = u[:, None]
        if u.ndim != 2 or u.shape[1] != self.n_inputs:
            raise ValueError(f"simulate: u has shape {u.shape}, expected (N, {self.n_inputs}) "
                             f"for the inputs {_names(self.input_names)}")
        steps = u.shape[0]
        x = np.zeros((steps, self.n_states))
        lu = _Solver(self.E) if self.E is not None else None
        shift = 0 if self.inputs_at_next_step else 1
        bu = np.asarray(self.B @ u.T).T  # (N, n)
        if x0 is not None:
            x0 = np.asarray(x0, dtype=float).reshape(-1)
            if x0.shape != (self.n_states,):
                raise ValueError(f"simulate: x0 has {x0.size} entries, expected "
                                 f"{self.n_states} (the model's states)")
            x[0] = x0
        elif self.inputs_at_next_step and steps:
            x[0] = bu[0] if lu is None else lu.solve(bu[0])
        for n in range(1, steps):
            rhs = np.asarray(self.A @ x[n - 1]) + bu[n - shift]
            x[n] = rhs if lu is None else lu.solve(rhs)
        y = np.asarray(self.C @ x.T).T + np.asarray(self.D @ u.T).T
        return y, x

    # --- interconnection ----------------------------------------------------------------------
    def _check_same_time(self, other: DiscreteLTI, where: str) -> None:
        a, b = self.time_step_seconds, other.time_step_seconds
        if abs(a - b) > 1e-9 * max(a, b):
            raise ValueError(f"{where}: sample times differ ({a * 1e3:.6g} ms and "
                             f"{b * 1e3:.6g} ms); both models must have the same dt in seconds")

    def series(self, other: DiscreteLTI | np.ndarray | float) -> DiscreteLTI:
        """``self`` followed by ``other`` (``y = other(self(u))``; python-control's
        ``series(self, other)``), in standard form.

        Parameters
        ----------
        other
            A :class:`DiscreteLTI` with as many inputs as ``self`` has outputs and the same
            sample time in seconds, or a static gain ``(q, p)`` (a scalar: ``k I``).

        Returns
        -------
        DiscreteLTI
            Explicit, inputs at the current step, states ``[x_self; x_other]``, ``self``'s
            input names and time unit, ``other``'s output names.
        """
        o = self._as_system(other, self.n_outputs, "series")
        if o.n_inputs != self.n_outputs:
            raise ValueError(f"series: other has {o.n_inputs} inputs, self has "
                             f"{self.n_outputs} outputs")
        a1, b1, c1, d1 = _standard_arrays(self)
        a2, b2, c2, d2 = _standard_arrays(o)
        n1, n2 = a1.shape[0], a2.shape[0]
        a = np.block([[a1, np.zeros((n1, n2))], [b2 @ c1, a2]])
        b = np.vstack([b1, b2 @ d1])
        c = np.hstack([d2 @ c1, c2])
        return DiscreteLTI(a, b, c, d2 @ d1, self.dt, scaling=self.scaling,
                           input_names=self.input_names, output_names=o.output_names)

    def parallel(self, other: DiscreteLTI | np.ndarray | float, sign: float = 1.0
                 ) -> DiscreteLTI:
        """``self + sign * other`` on the same inputs (python-control's ``parallel``).

        Parameters
        ----------
        other
            A :class:`DiscreteLTI` of the same input and output sizes and sample time, or a
            static gain ``(p, m)``.
        sign
            ``+1`` (sum) or ``-1`` (difference, e.g. a model's error against another).

        Returns
        -------
        DiscreteLTI
            Explicit, states ``[x_self; x_other]``, ``self``'s names and time unit.
        """
        o = self._as_system(other, self.n_inputs, "parallel", rows=self.n_outputs)
        if (o.n_inputs, o.n_outputs) != (self.n_inputs, self.n_outputs):
            raise ValueError(f"parallel: other has {o.n_inputs} inputs and {o.n_outputs} "
                             f"outputs, self {self.n_inputs} and {self.n_outputs}")
        a1, b1, c1, d1 = _standard_arrays(self)
        a2, b2, c2, d2 = _standard_arrays(o)
        a = sla.block_diag(a1, a2)
        return DiscreteLTI(a, np.vstack([b1, b2]), np.hstack([c1, sign * c2]), d1 + sign * d2,
                           self.dt, scaling=self.scaling, input_names=self.input_names,
                           output_names=self.output_names)

    def feedback(self, other: DiscreteLTI | np.ndarray | float = 1.0, sign: float = -1.0
                 ) -> DiscreteLTI:
        """The loop of ``self`` with ``other`` in its feedback path (python-control's
        ``feedback``): ``u_self = r + sign * other(y_self)``, ``y = y_self``.

        Parameters
        ----------
        other
            A :class:`DiscreteLTI` from ``self``'s outputs to its inputs (same sample time),
            or a static gain ``(m, p)`` (default ``1``: unity feedback).
        sign
            ``-1`` (default, negative feedback) or ``+1``.

        Returns
        -------
        DiscreteLTI
            Explicit, states ``[x_self; x_other]``, ``self``'s names and time unit.

        Raises
        ------
        ValueError
            Wrong sizes, different sample times, or an algebraic loop ``I - sign D_other
            D_self`` that is singular.
        """
        o = self._as_system(other, self.n_outputs, "feedback", rows=self.n_inputs)
        if (o.n_inputs, o.n_outputs) != (self.n_outputs, self.n_inputs):
            raise ValueError(f"feedback: other must have {self.n_outputs} inputs and "
                             f"{self.n_inputs} outputs, has {o.n_inputs} and {o.n_outputs}")
        a1, b1, c1, d1 = _standard_arrays(self)
        a2, b2, c2, d2 = _standard_arrays(o)
        f = np.eye(self.n_inputs) - sign * d2 @ d1
        if np.linalg.cond(f) > 1e12:
            raise ValueError("feedback: the algebraic loop I - sign D_other D_self is singular")
        e = np.linalg.inv(f)
        t1 = np.eye(self.n_outputs) + sign * d1 @ e @ d2
        t2 = np.eye(self.n_inputs) + sign * e @ d2 @ d1
        a = np.block([[a1 + sign * b1 @ e @ d2 @ c1, sign * b1 @ e @ c2],
                      [b2 @ t1 @ c1, a2 + sign * b2 @ d1 @ e @ c2]])
        b = np.vstack([b1 @ t2, b2 @ d1 @ t2])
        c = np.hstack([t1 @ c1, sign * d1 @ e @ c2])
        return DiscreteLTI(a, b, c, d1 @ t2, self.dt, scaling=self.scaling,
                           input_names=self.input_names, output_names=self.output_names)

    def _as_system(self, other: Any, cols: int, where: str, rows: int | None = None
                   ) -> DiscreteLTI:
        if isinstance(other, DiscreteLTI):
            self._check_same_time(other, where)
            return other
        k = np.asarray(other, dtype=float)
        if k.ndim == 0:
            k = float(k) * np.eye(cols if rows is None else rows, cols)
        if k.ndim != 2:
            raise TypeError(f"{where}: other must be a DiscreteLTI or a gain matrix, not "
                            f"{type(other).__name__}")
        return DiscreteLTI(np.zeros((0, 0)), np.zeros((0, k.shape[1])),
                           np.zeros((k.shape[0], 0)), k, self.dt, scaling=self.scaling)


def _standard_arrays(m: DiscreteLTI) -> tuple[np.ndarray, ...]:
    s = m.standard()
    return _dense(s.A), _dense(s.B), _dense(s.C), _dense(s.D)
