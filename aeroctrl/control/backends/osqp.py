"""OSQP backends: the condensed and the sparse QP, factorised once, vector updates only.

Both set up OSQP once with the fixed ``P`` and ``A`` (so the KKT factorisation is reused) and per
step only ``update(q=, l=, u=)`` the vectors. The warm start is the previous primal and dual
solution shifted one step along the horizon (:attr:`ParametricQP.var_shift`/``con_shift``).

OSQP's default tolerances (1e-3) are far too loose for lightly damped aeroelastic models: the
defaults here are ``eps_abs = eps_rel = 1e-7`` with solution polishing. A polished solve is the
exact active-set solution (first move within 1e-12 rad of the reference on the seeded test
problems). OSQP skips polishing when no constraint is active; the condensed backend then takes
the exact unconstrained minimiser ``-P^-1 q`` (factorised once) if it satisfies the constraints
to ``eps_abs``. When polishing fails -- nearly always on the sparse QP -- the answer is the ADMM
iterate, whose first move was up to 6e-5 rad off at 1e-7 in closed loop: the sparse backend's
default is therefore 1e-8 (within 1e-6 rad up to H = 60, 4.2e-6 rad at H = 100); 1e-9 runs out
of iterations on a seeded problem with a terminal set. The tests check every backend against
the reference QP, cold and warm-started in closed loop.
"""

from __future__ import annotations

import os
import sys
from typing import Any

import numpy as np
import scipy.sparse as sp

from ..qp import MPCProblem, ParametricQP
from .base import Backend, Status

_BIG = 1.0e20
_POLISH_NO_ACTIVE_SET = 2  # OSQP 1.x info.status_polish: polishing skipped, no active set

try:
    import ctypes
    import ctypes.util

    _LIBC = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
    _LIBC.fflush.argtypes = [ctypes.c_void_p]
except (OSError, AttributeError):  # pragma: no cover - no C library to flush
    _LIBC = None

DEFAULT_SETTINGS: dict[str, Any] = {
    "eps_abs": 1e-7, "eps_rel": 1e-7, "max_iter": 50000, "polishing": True,
    "polish_refine_iter": 5, "warm_starting": True, "verbose": False, "adaptive_rho": True,
}


def _finite(v: np.ndarray) -> np.ndarray:
    return np.clip(v, -_BIG, _BIG)


class _QuietStdout:
    """Silence file descriptor 1 during a call: OSQP's C code prints "Polishing not needed"
    whenever a polished solution has no active constraint, whatever ``verbose`` says."""

    def __init__(self) -> None:
        self._null = os.open(os.devnull, os.O_WRONLY)
        self._saved = -1

    def __enter__(self) -> None:
        try:
            sys.stdout.flush()
        except (AttributeError, ValueError):
            pass
        self._saved = os.dup(1)
        os.dup2(self._null, 1)

    def __exit__(self, *exc: object) -> None:
        if _LIBC is not None:  # C stdio buffers what it printed: flush it into the null device
            _LIBC.fflush(None)
        os.dup2(self._saved, 1)
        os.close(self._saved)

    def __del__(self) -> None:
        try:
            os.close(self._null)
        except OSError:
            pass


class OSQPBackend(Backend):
    """OSQP on the condensed QP.

    Parameters
    ----------
    qp, problem
        The parametric QP and its problem.
    shift_warm_start
        Warm start from the shifted previous solution (otherwise OSQP's own warm start from the
        unshifted one).
    **settings
        OSQP settings overriding :data:`DEFAULT_SETTINGS` (e.g. ``eps_abs``).
    """

    name = "osqp"
    formulation = "condensed"
    extra_defaults: dict[str, Any] = {}

    def __init__(self, qp: ParametricQP, problem: MPCProblem, shift_warm_start: bool = True,
                 **settings: Any) -> None:
        import osqp

        super().__init__(qp, problem)
        self.settings = {**DEFAULT_SETTINGS, **self.extra_defaults, **settings}
        self._P = sp.triu(sp.csc_matrix(qp.P), format="csc")
        self._A = sp.csc_matrix(qp.A)
        self._Q = sp.csr_matrix(qp.Q)
        self._L = sp.csr_matrix(qp.L)
        self._U = sp.csr_matrix(qp.U)
        self._solver = osqp.OSQP()
        self._solver.setup(self._P, qp.q0.copy(), self._A, _finite(qp.l0), _finite(qp.u0),
                           **self.settings)
        self.shift_warm_start = bool(shift_warm_start)
        self._y = np.zeros(qp.n_constraints)
        self._have = False
        self.polished = False
        self._quiet = _QuietStdout() if self.settings.get("polishing") else None
        # OSQP skips its polishing when no constraint is active (status_polish 2); the exact
        # solution is then the unconstrained minimiser -P^-1 q (condensed: P dense, factorised
        # once here), accepted when it satisfies every constraint to eps_abs
        self._chol = None
        if self.formulation == "condensed" and self.settings.get("polishing"):
            import scipy.linalg as sla

            self._chol = sla.cho_factor(np.asarray(qp.P, float), lower=True,
                                        check_finite=False)
            self._Ad = np.asarray(qp.A, float)

    def solve(self, theta: np.ndarray, advance: bool = True) -> int:
        qp = self.qp
        q = qp.q0 + self._Q @ theta
        lo = _finite(qp.l0 + self._L @ theta)
        hi = _finite(qp.u0 + self._U @ theta)
        s = self._solver
        s.update(q=q, l=lo, u=hi)
        if self._have and self.shift_warm_start and advance:
            x = self.x[qp.var_shift]
            y = np.where(qp.con_shift >= 0, self._y[np.maximum(qp.con_shift, 0)], 0.0)
            s.warm_start(x=x, y=y)
        if self._quiet is not None:
            with self._quiet:
                res = s.solve(raise_error=False)
        else:
            res = s.solve(raise_error=False)
        self.iterations = int(res.info.iter)
        self.polished = int(res.info.status_polish) == 1
        st = _status(int(res.info.status_val))
        if st == Status.SOLVED and res.x is not None:
            self.x[:] = res.x
            if self._chol is not None and int(res.info.status_polish) == _POLISH_NO_ACTIVE_SET:
                self._polish_unconstrained(q, lo, hi)
            self._y[:] = res.y
            self._have = True
        self.status = st
        return int(st)

    def _polish_unconstrained(self, q: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> None:
        import scipy.linalg as sla

        v = -sla.cho_solve(self._chol, q, check_finite=False)
        tol = float(self.settings["eps_abs"])
        av = self._Ad @ v
        if np.all(av >= lo - tol) and np.all(av <= hi + tol):
            self.x[:] = v
            self.polished = True

    def reset(self) -> None:
        self._have = False
        self._solver.warm_start(x=np.zeros(self.qp.n_variables),
                                y=np.zeros(self.qp.n_constraints))


class OSQPSparseBackend(OSQPBackend):
    """OSQP on the sparse QP (states kept as variables, dynamics as equality rows).

    OSQP's polishing rarely succeeds on this formulation (1 solve in 260 along the benchmark's
    closed loop at H = 60), so the ADMM iterate is the answer: at eps 1e-7 its first move was
    up to 6e-5 rad off the exact one (benchmark, H = 100), at the default here, eps 1e-8, at
    most 8.6e-7 rad for H <= 60 but 2.5e-6 and 4.2e-6 rad at H = 80 and 100 (benchmark,
    1653 closed-loop steps each; about 1.25 times the iterations). At 1e-9 a seeded problem
    with a terminal set runs out of iterations; set ``eps_abs``/``eps_rel`` = 1e-9 for long
    horizons without one."""

    name = "osqp_sparse"
    formulation = "sparse"
    extra_defaults: dict[str, Any] = {"eps_abs": 1e-8, "eps_rel": 1e-8}


def _status(val: int) -> Status:
    # OSQP 1.x: 1 solved, 2 solved inaccurate, 3/4 primal infeasible (inaccurate), 5/6 dual
    # infeasible, 7 max iterations, 8 time limit, 9 non-convex, 10 interrupted, 11 unsolved
    if val == 1:
        return Status.SOLVED
    if val in (7, 8):
        return Status.MAX_ITERATIONS
    if val in (3, 4):
        return Status.INFEASIBLE
    if val == 2:
        return Status.NUMERICAL
    return Status.FAILED
