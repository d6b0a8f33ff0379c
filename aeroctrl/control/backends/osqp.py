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

Determinism and the exact fallback
----------------------------------
ADMM's iteration count on these QPs is not a smooth function of the data. On the seeded random
problems of the tests (inputs of 1e-2 rad against multipliers of 1e2, whole horizons on a rate
limit) a cold solve takes 1e3-2e4 iterations, and a change of one unit in the last place of a
single entry of ``q`` -- what a different BLAS kernel or summation order gives -- moved one
solve from 14 000 to 22 450 to more than 50 000 iterations (OSQP 1.1.3). Whether such a solve
ends within ``max_iter`` therefore depends on the machine, and since OSQP keeps the adapted
``rho`` from one solve to the next, also on the previous solves. The backends make the outcome
independent of both:

* rho adaptation is iteration-based at a fixed interval (``adaptive_rho = 1``, every 50
  iterations, OSQP 1.x's ``OSQP_ADAPTIVE_RHO_UPDATE_ITERATIONS``); the time-based rule
  (``adaptive_rho = 2``; ``adaptive_rho_interval = 0`` in OSQP 0.6), whose updates depend on
  the machine's speed, is refused;
* :meth:`OSQPBackend.reset` (every cold solve, e.g. ``MPC.solve_plan``) restores the initial
  ``rho``, so that a cold solve does the same iterations as a freshly set-up solver;
* a solve that OSQP ends without a solution to its tolerance (maximum iterations, solved or
  infeasible "inaccurate", time limit) is solved again exactly, by the package's dual
  active-set solver of the condensed QP (:class:`~aeroctrl.control.backends.fast.FastBackend`,
  cold, from the empty working set; its result carries a KKT certificate), built at the first
  such solve -- for the sparse backend on the condensed form of the same problem, the states of
  the sparse variable vector then simulated from the plan. The status is the exact solver's
  (``SOLVED``, or ``INFEASIBLE`` when it certifies infeasibility; OSQP's own when the exact
  solver fails as well); :attr:`OSQPBackend.solution` says which method produced the answer,
  :attr:`OSQPBackend.osqp_status` what OSQP reported, :attr:`OSQPBackend.exact_fallbacks` how
  often it happened. ``exact_fallback=False`` reports OSQP's status unchanged.

Tried and measured worse on the seeded problems (12 seeds, 57 feasible cold solves of each
formulation): 25 Ruiz scaling iterations instead of 10 (2 and 1 failures at 50 000 iterations
instead of 0 and 1), ``alpha = 1`` (5 and 3), ``adaptive_rho_tolerance = 2`` (10 and 10), the
KKT-error rho rule (5 and 8), an adaptation interval of 25 (0 and 2).
"""

from __future__ import annotations

import os
import sys
from typing import Any

import numpy as np
import scipy.sparse as sp

from ..qp import MPCProblem, ParametricQP, condense
from .base import Backend, Status

_BIG = 1.0e20
_POLISH_NO_ACTIVE_SET = 2  # OSQP 1.x info.status_polish: polishing skipped, no active set
_ADAPTIVE_RHO_TIME = 2  # OSQP 1.x OSQP_ADAPTIVE_RHO_UPDATE_TIME
# OSQP 1.x status_val: 2 solved inaccurate, 4 primal infeasible inaccurate, 7 maximum
# iterations, 8 time limit -- no answer to the tolerance: solved again exactly
_RETRY = frozenset((2, 4, 7, 8))

try:
    import ctypes
    import ctypes.util

    _LIBC = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
    _LIBC.fflush.argtypes = [ctypes.c_void_p]
except (OSError, AttributeError):  # pragma: no cover - no C library to flush
    _LIBC = None

DEFAULT_SETTINGS: dict[str, Any] = {
    "eps_abs": 1e-7, "eps_rel": 1e-7, "max_iter": 50000, "polishing": True,
    "polish_refine_iter": 5, "warm_starting": True, "verbose": False,
    # rho adapted every 50 iterations (iteration-based, never on solve time)
    "adaptive_rho": 1, "adaptive_rho_interval": 50,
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
    exact_fallback
        Solve again with the exact active-set solver of the condensed QP when OSQP ends
        without a solution to its tolerance (see the module docstring); ``False`` reports
        OSQP's status as it is.
    **settings
        OSQP settings overriding :data:`DEFAULT_SETTINGS` (e.g. ``eps_abs``); time-based rho
        adaptation (``adaptive_rho = 2``) is refused.

    Attributes
    ----------
    polished
        The last answer is exact: OSQP's polished solution or the unconstrained minimiser.
    solution
        What produced the last answer: ``"admm"`` (OSQP's iterate), ``"polished"``,
        ``"unconstrained"`` (``-P^-1 q``, condensed only), ``"active_set"`` (the exact
        fallback) or ``"none"`` (no solution).
    osqp_status
        OSQP's own status of the last solve (e.g. ``"maximum iterations reached"``).
    exact_fallbacks
        Solves answered by the exact fallback since construction.
    """

    name = "osqp"
    formulation = "condensed"
    extra_defaults: dict[str, Any] = {}

    def __init__(self, qp: ParametricQP, problem: MPCProblem, shift_warm_start: bool = True,
                 exact_fallback: bool = True, **settings: Any) -> None:
        import osqp

        super().__init__(qp, problem)
        self.settings = {**DEFAULT_SETTINGS, **self.extra_defaults, **settings}
        if int(self.settings.get("adaptive_rho", 1)) == _ADAPTIVE_RHO_TIME:
            raise ValueError("adaptive_rho = 2 (time-based): rho updates would depend on the "
                             "machine's speed; use 1 (every adaptive_rho_interval iterations)")
        self._P = sp.triu(sp.csc_matrix(qp.P), format="csc")
        self._A = sp.csc_matrix(qp.A)
        self._Q = sp.csr_matrix(qp.Q)
        self._L = sp.csr_matrix(qp.L)
        self._U = sp.csr_matrix(qp.U)
        self._solver = osqp.OSQP()
        try:
            with _QuietStdout():  # OSQP prints its reasons for refusing settings on C stdout
                self._solver.setup(self._P, qp.q0.copy(), self._A, _finite(qp.l0),
                                   _finite(qp.u0), **self.settings)
        except (osqp.OSQPException, TypeError, ValueError) as exc:
            why = f"{type(exc).__name__} {str(exc).splitlines()[0] if str(exc) else ''}"
            raise ValueError(f"backend_options = {dict(settings)}: OSQP refused these settings "
                             f"({why.strip()}); allowed: OSQP's settings within their ranges "
                             "(e.g. rho > 0, 0 < alpha < 2)") from None
        self._rho0 = float(self._solver.settings.rho)
        self._rho_moved = False
        self.shift_warm_start = bool(shift_warm_start)
        self.exact_fallback = bool(exact_fallback)
        self._exact: Backend | None = None
        self._y = np.zeros(qp.n_constraints)
        self._have = False
        self.polished = False
        self.solution = "none"
        self.osqp_status = "unsolved"
        self.exact_fallbacks = 0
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
        """Solve the QP at ``theta`` (OSQP, then the exact fallback if OSQP stops short).

        Parameters
        ----------
        theta
            ``(ntheta,)`` parameter vector of the QP.
        advance
            The problem moved one step since the last solve: warm start from the shifted
            previous solution (``False``: OSQP's own warm start, e.g. after :meth:`reset`).

        Returns
        -------
        int
            The :class:`~aeroctrl.control.backends.base.Status` (see the class attributes for
            what produced the answer).
        """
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
        self._rho_moved |= int(res.info.rho_updates) > 0
        self.osqp_status = str(res.info.status)
        self.polished = int(res.info.status_polish) == 1
        self.solution = "none"
        val = int(res.info.status_val)
        st = _status(val)
        if st == Status.SOLVED and res.x is not None:
            self.x[:] = res.x
            self.solution = "polished" if self.polished else "admm"
            if self._chol is not None and int(res.info.status_polish) == _POLISH_NO_ACTIVE_SET:
                self._polish_unconstrained(q, lo, hi)
            self._y[:] = res.y
            self._have = True
        elif val in _RETRY and self.exact_fallback:
            st = self._solve_exact(theta, st)
            if st == Status.SOLVED:
                y = res.y
                # OSQP's last dual iterate stays the dual warm start of the next solve
                self._y[:] = y if y is not None and np.all(np.isfinite(y)) else 0.0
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
            self.solution = "unconstrained"

    def _solve_exact(self, theta: np.ndarray, osqp_status: Status) -> Status:
        """The exact solution by the dual active-set solver of the condensed QP (cold start),
        written to :attr:`x` when it is certified; returns the status to report."""
        from .fast import FastBackend

        if self._exact is None:
            cqp = self.qp if self.formulation == "condensed" else condense(self.problem)
            self._exact = FastBackend(cqp, self.problem)
        exact = self._exact
        exact.reset()
        st = Status(exact.solve(np.array(theta, float), False))
        if st == Status.SOLVED:
            self._store_condensed(exact.x, theta)
            self.exact_fallbacks += 1
            self.solution = "active_set"
            self.polished = True
            return st
        return Status.INFEASIBLE if st == Status.INFEASIBLE else osqp_status

    def _store_condensed(self, v: np.ndarray, theta: np.ndarray) -> None:
        """Write a solution ``[U, s]`` of the condensed QP as this backend's solution."""
        self.x[:] = v

    def reset(self) -> None:
        """Forget the warm start and restore the initial ``rho`` (a cold solve then does what
        a freshly set-up solver does)."""
        self._have = False
        self._solver.warm_start(x=np.zeros(self.qp.n_variables),
                                y=np.zeros(self.qp.n_constraints))
        if self._rho_moved:  # a cold solve starts from the initial rho, as after setup
            self._solver.update_settings(rho=self._rho0)
            self._rho_moved = False


class OSQPSparseBackend(OSQPBackend):
    """OSQP on the sparse QP (states kept as variables, dynamics as equality rows).

    OSQP's polishing rarely succeeds on this formulation (1 solve in 260 along the benchmark's
    closed loop at H = 60), so the ADMM iterate is the answer: at eps 1e-7 its first move was
    up to 6e-5 rad off the exact one (benchmark, H = 100), at the default here, eps 1e-8, at
    most 8.6e-7 rad for H <= 60 but 2.5e-6 and 4.2e-6 rad at H = 80 and 100 (benchmark,
    1653 closed-loop steps each; about 1.25 times the iterations). At 1e-9 a seeded problem
    with a terminal set runs out of iterations; set ``eps_abs``/``eps_rel`` = 1e-9 for long
    horizons without one. The exact fallback solves the condensed form of the same problem
    (condensed at its first use) and fills the states ``x_1 .. x_H`` by simulating the plan."""

    name = "osqp_sparse"
    formulation = "sparse"
    extra_defaults: dict[str, Any] = {"eps_abs": 1e-8, "eps_rel": 1e-8}

    def _store_condensed(self, v: np.ndarray, theta: np.ndarray) -> None:
        pr = self.problem
        nu = self.qp.n_plan
        plan = v[:nu].reshape(pr.horizon, pr.m)
        states, _ = pr.simulate(plan, np.asarray(theta, float))
        nx = pr.horizon * pr.n
        self.x[:nu] = v[:nu]
        self.x[nu:nu + nx] = states[1:].ravel()
        self.x[nu + nx:] = v[nu:]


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
