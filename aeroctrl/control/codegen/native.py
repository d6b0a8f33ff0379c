"""Compile an exported controller with the system C compiler and call it through ctypes.

For verification and timing on the host; the generated code itself needs neither.
:func:`find_compiler` names the compiler (``$CC``, else ``cc``, ``gcc``, ``clang``), or
``None``; :func:`compile_shared` builds a shared library of the ``.c`` (strict C99,
``-Wall -Wextra -pedantic``, no ``-lm``); :class:`NativeController` loads it and steps it like
an :class:`~aeroctrl.control.mpc.MPC`.

The compiler's warnings are shown (a :class:`CompilerWarning`) but do not fail the build: a
newer compiler that adds a warning must not stop a user's export. The generated code is
warning-free with these flags on the supported compilers; ``warnings_as_errors=True`` adds
``-Werror``, which the test suite uses in one dedicated test.
"""

from __future__ import annotations

import ctypes
import os
import shutil
import subprocess
import tempfile
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ...errors import SetupError
from .export import CExport

C_FLAGS = ("-std=c99", "-O2", "-Wall", "-Wextra", "-pedantic", "-fPIC", "-fno-fast-math")
"""Flags of every host build (strict C99, warnings shown; IEEE semantics kept for the infinite
bounds)."""


class CompilerWarning(UserWarning):
    """The C compiler warned about an exported controller's build (which succeeded)."""


def find_compiler() -> str | None:
    """The host C compiler: ``$CC`` if set, else the first of ``cc``, ``gcc``, ``clang`` on
    the ``PATH``; ``None`` when there is none."""
    env = os.environ.get("CC")
    if env:
        return shutil.which(env) or None
    for cand in ("cc", "gcc", "clang"):
        path = shutil.which(cand)
        if path:
            return path
    return None


def compile_shared(export: CExport, out: str | Path | None = None,
                   extra_sources: Sequence[str | Path] = (),
                   extra_flags: Sequence[str] = (), *,
                   warnings_as_errors: bool = False) -> Path:
    """Compile the exported source (and any extra sources) into a shared library.

    Parameters
    ----------
    export
        The result of :func:`~aeroctrl.control.codegen.export.export_c`.
    out
        The library path; default ``NAME.so`` next to the source.
    extra_sources
        More C files linked in (e.g. a timing driver).
    extra_flags
        More compiler flags.
    warnings_as_errors
        Add ``-Werror``: any compiler warning fails the build. Otherwise the compiler's
        warnings are issued as one :class:`CompilerWarning` and the library is built.

    Raises
    ------
    SetupError
        No C compiler on this machine (one line: set ``CC`` or install one).
    RuntimeError
        The compilation failed (with the compiler's message).
    """
    cc = find_compiler()
    if cc is None:
        raise SetupError("no C compiler found (set CC, or install cc/gcc/clang)")
    lib = Path(out) if out is not None else export.source.with_suffix(".so")
    lib.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=lib.parent, prefix=f".{lib.name}.", suffix=".tmp")
    os.close(fd)
    strict = ("-Werror",) if warnings_as_errors else ()
    cmd = [cc, *C_FLAGS, *strict, *extra_flags, "-shared", "-I", str(export.source.parent),
           "-o", tmp, str(export.source), *map(str, extra_sources)]
    res = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if res.returncode != 0:
        Path(tmp).unlink(missing_ok=True)
        raise RuntimeError(f"C compilation failed ({' '.join(cmd)}):\n{res.stderr}")
    os.replace(tmp, lib)
    if res.stderr.strip():
        warnings.warn(f"the C compiler warned building {lib.name} ({' '.join(cmd)}):\n"
                      f"{res.stderr.rstrip()}", CompilerWarning, stacklevel=2)
    return lib


class NativeController:
    """An exported controller loaded from its shared library.

    Parameters
    ----------
    export
        The export (names, sizes, precision).
    library
        The shared library of :func:`compile_shared`.
    model
        The controller's model (optional): with it the object is a control law for
        :func:`aeroctrl.sim.run_closed_loop` and ``Setup.closed_loop`` of
        :mod:`aeroctrl.workflows.gla` (sample-time check, ROM-state measurement), which also
        use :meth:`reset`, :attr:`horizon` and :attr:`preview`.

    Attributes
    ----------
    status, iterations, fallback
        Of the last :meth:`step` (``NAME_status``, ``NAME_iterations``, ``NAME_fallback``).
    """

    def __init__(self, export: CExport, library: str | Path, model: Any = None) -> None:
        self.export = export
        self.model = model
        self.lib = ctypes.CDLL(str(Path(library).resolve()))
        self.dtype = np.float64 if export.precision == "double" else np.float32
        real = ctypes.c_double if export.precision == "double" else ctypes.c_float
        self._real_p = ctypes.POINTER(real)
        pre = export.name
        self._init = getattr(self.lib, f"{pre}_init")
        self._init.restype = None
        self._step = getattr(self.lib, f"{pre}_step")
        self._step.restype = ctypes.c_int
        self._step.argtypes = [self._real_p, self._real_p, self._real_p]
        for what in ("status", "iterations", "fallback", "active"):
            fn = getattr(self.lib, f"{pre}_{what}")
            fn.restype = ctypes.c_int
            setattr(self, f"_{what}", fn)
        self._plan = getattr(self.lib, f"{pre}_plan")
        self._plan.restype = self._real_p
        self._cap = getattr(self.lib, f"{pre}_set_max_iterations")
        self._cap.argtypes = [ctypes.c_int]
        self._cap.restype = None
        s = export.sizes
        self._meas = np.zeros(s["nmeas"], self.dtype)
        self._prev = np.zeros(max(s["preview_len"], 1), self.dtype)
        self._u = np.zeros(s["nu"], self.dtype)
        self._p_meas = self._meas.ctypes.data_as(self._real_p)
        self._p_prev = self._prev.ctypes.data_as(self._real_p)
        self._p_u = self._u.ctypes.data_as(self._real_p)
        self.init()

    def init(self) -> None:
        """``NAME_init()``: clear the controller's state."""
        self._init()

    def reset(self) -> None:
        """The control-law name of :meth:`init`."""
        self._init()

    @property
    def horizon(self) -> int:
        """Prediction horizon (samples)."""
        return int(self.export.sizes["horizon"])

    @property
    def preview(self) -> bool:
        """Whether the export takes the disturbance over the horizon."""
        return bool(self.export.extra.get("preview", False))

    def set_max_iterations(self, cap: int) -> None:
        """Override the iteration cap per attempt (``<= 0`` restores the exported one).

        Parameters
        ----------
        cap
            Iterations.
        """
        self._cap(int(cap))

    def step(self, measurement: np.ndarray, preview: np.ndarray | None = None) -> np.ndarray:
        """The command ``(nu,)`` (float64) for one sample.

        Parameters
        ----------
        measurement
            ``(nmeas,)`` state or measured outputs, as the export's header says.
        preview
            Disturbance ``(k, nw)`` from this step on (zero-padded or cut to the export's
            preview length), or ``None``.
        """
        self._meas[:] = measurement
        p = None
        if preview is not None:
            flat = np.asarray(preview, float).ravel()
            n = self.export.sizes["preview_len"]
            self._prev[:] = 0.0
            self._prev[:min(n, flat.size)] = flat[:n]
            p = self._p_prev
        self._step(self._p_meas, p, self._p_u)
        return self._u.astype(float)

    @property
    def status(self) -> int:
        return int(self._status())

    @property
    def iterations(self) -> int:
        return int(self._iterations())

    @property
    def fallback(self) -> int:
        return int(self._fallback())

    @property
    def active(self) -> int:
        """Constraint rows in the optimal working set of the last solve."""
        return int(self._active())

    @property
    def plan(self) -> np.ndarray:
        """``(nv,)`` the last optimal decision vector (plan then slacks), a copy."""
        nv = self.export.sizes["nv"]
        return np.ctypeslib.as_array(self._plan(), shape=(nv,)).astype(float)
