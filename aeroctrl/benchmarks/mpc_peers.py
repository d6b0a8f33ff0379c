"""Peer MPC implementations for the timing benchmark (other projects' code, ``peer: true``).

Each peer solves the same condensed QP as aeroctrl's backends -- the 8-state model, unit state
and input weights, terminal weight from the DARE, ``|u| <= 10 deg`` over the horizon -- and is
used the way its documentation shows, set up once and updated per step:

* ``OSQPPlain``: OSQP on the condensed QP with its default settings (eps 1e-3, no polishing,
  its own warm start), ``update(q=...)`` per step;
* ``CvxpyOSQP``: cvxpy with the state as a ``Parameter`` (DPP: compiled once), solved by OSQP
  with cvxpy's defaults and ``warm_start=True``;
* ``DAQPCondensed``: DAQP's ``Model`` (set up once, ``update(f=...)``, warm-started from the
  previous active set), simple bounds;
* ``DoMPC``: do-mpc's discrete-time MPC with the same stage and terminal costs and bounds
  (IPOPT through CasADi, as do-mpc builds it).

Every ``step(x) -> u`` is one Python call, like ``MPC.step``. Never imported by the library.
Each class names its peer (``name``, the key of the benchmark's ``peers`` record) and the
package it imports (``package``); :data:`PEER_CLASSES` lists them.
"""

from __future__ import annotations

import warnings
from abc import ABC, abstractmethod
from typing import Any

import numpy as np
import scipy.sparse as sp

from .common import failed, not_installed


class _Peer(ABC):
    """A peer controller: ``step(x) -> u``, one Python call like ``MPC.step``."""

    name = ""
    package = ""

    def step(self, x: np.ndarray) -> np.ndarray:
        """The first move of the QP at state ``x``.

        Parameters
        ----------
        x
            ``(n,)`` the state.

        Returns
        -------
        numpy.ndarray
            ``(1,)`` the move (rad).
        """
        return self._move(x)

    @abstractmethod
    def _move(self, x: np.ndarray) -> np.ndarray:
        """The move of :meth:`step`."""


class _CondensedPeer(_Peer):
    """A peer on the condensed QP's rows (:func:`_rows`; the parameters of its subclasses)
    that updates the linear term, and the first rate row's bounds, per step; the first move is
    limited as aeroctrl's controllers limit theirs."""

    def __init__(self, hess: np.ndarray, gx: np.ndarray, u_max: float,
                 du: float | None = None) -> None:
        self.gx = gx
        self.u_max = u_max
        self.a, self.lo, self.hi = _rows(hess.shape[0], u_max, du)
        self.du = du
        self.u_prev = 0.0

    def reset(self) -> None:
        """Back to the first step: the previous command is zero (the solver's own warm start
        is kept, as in the box-only case)."""
        self.u_prev = 0.0

    @abstractmethod
    def _solve(self, q: np.ndarray, rate: bool) -> np.ndarray:
        """Update the solver's linear term ``q`` (and, if ``rate``, the bounds ``lo, hi``),
        solve, and return the plan's first entry ``(1,)``."""

    def _move(self, x: np.ndarray) -> np.ndarray:
        if self.du is not None:
            _rate_bounds(self.lo, self.hi, self.u_max, self.du, self.u_prev)
        u = _limit(self._solve(self.gx @ x, self.du is not None), self.u_max, self.du,
                   self.u_prev)
        self.u_prev = float(u[0])
        return u


class OSQPPlain(_CondensedPeer):
    """OSQP on the condensed QP, default settings.

    Parameters
    ----------
    hess
        ``(nv, nv)`` Hessian of the condensed QP (nondimensional).
    gx
        ``(nv, n)`` linear-term gain: the QP's linear term is ``gx @ x``.
    u_max
        Bound on every move (rad).
    du
        Bound on every change of the move per step (rad), ``|u_i - u_(i-1)| <= du`` with
        ``u_(-1)`` the previous command, as rows ``D u`` below the box rows; ``None``: none.
    """

    name = "OSQP (plain, defaults)"
    package = "osqp"

    def __init__(self, hess: np.ndarray, gx: np.ndarray, u_max: float,
                 du: float | None = None) -> None:
        import osqp

        super().__init__(hess, gx, u_max, du)
        self.solver = osqp.OSQP()
        self.solver.setup(sp.triu(sp.csc_matrix(hess), format="csc"), np.zeros(hess.shape[0]),
                          sp.csc_matrix(self.a), self.lo, self.hi, verbose=False)
        self.version = osqp.__version__

    def _solve(self, q: np.ndarray, rate: bool) -> np.ndarray:
        if rate:
            self.solver.update(q=q, l=self.lo, u=self.hi)
        else:
            self.solver.update(q=q)
        return self.solver.solve(raise_error=False).x[:1]


class CvxpyOSQP(_Peer):
    """cvxpy, parametrised in the state, solved by OSQP.

    Parameters
    ----------
    hess
        ``(nv, nv)`` Hessian of the condensed QP (nondimensional).
    gx
        ``(nv, n)`` linear-term gain: the QP's linear term is ``gx @ x``.
    u_max
        Bound on every move (rad).
    """

    name = "cvxpy (parametrised, OSQP)"
    package = "cvxpy"

    def __init__(self, hess: np.ndarray, gx: np.ndarray, u_max: float) -> None:
        import cvxpy as cp

        nv, n = gx.shape
        self.x0 = cp.Parameter(n)
        self.u = cp.Variable(nv)
        cost = 0.5 * cp.quad_form(self.u, cp.psd_wrap(hess)) + (gx @ self.x0) @ self.u
        self.problem = cp.Problem(cp.Minimize(cost), [self.u <= u_max, self.u >= -u_max])
        assert self.problem.is_dpp()
        self.u_max = u_max
        self.version = cp.__version__
        self._cp = cp

    def _move(self, x: np.ndarray) -> np.ndarray:
        self.x0.value = x
        self.problem.solve(solver=self._cp.OSQP, warm_start=True)
        return np.clip(self.u.value[:1], -self.u_max, self.u_max)


class DAQPCondensed(_CondensedPeer):
    """DAQP's workspace on the condensed QP (simple bounds), warm-started.

    Parameters
    ----------
    hess
        ``(nv, nv)`` Hessian of the condensed QP (nondimensional).
    gx
        ``(nv, n)`` linear-term gain: the QP's linear term is ``gx @ x``.
    u_max
        Bound on every move (rad).
    du
        Bound on every change of the move per step (rad), as general rows ``D u`` after the
        simple bounds (DAQP's layout); ``None``: none.
    """

    name = "DAQP (condensed)"
    package = "daqp"

    def __init__(self, hess: np.ndarray, gx: np.ndarray, u_max: float,
                 du: float | None = None) -> None:
        import daqp

        super().__init__(hess, gx, u_max, du)
        nv = hess.shape[0]
        self.model = daqp.Model()
        exit_flag, _ = self.model.setup(np.ascontiguousarray(hess), np.zeros(nv),
                                        np.ascontiguousarray(self.a[nv:]), self.hi, self.lo,
                                        np.zeros(self.lo.size, dtype=np.int32))
        if exit_flag < 0:
            raise RuntimeError(f"DAQP setup failed ({exit_flag})")
        self.version = _version("daqp")

    def _solve(self, q: np.ndarray, rate: bool) -> np.ndarray:
        if rate:
            self.model.update(f=q, bupper=self.hi, blower=self.lo)
        else:
            self.model.update(f=q)
        return self.model.solve()[0][:1]


class DoMPC(_Peer):
    """do-mpc on the same discrete-time model, costs and bounds (IPOPT).

    Parameters
    ----------
    a, b
        ``(n, n)`` and ``(n, 1)`` state-space matrices of the control input.
    q
        ``(n, n)`` stage state weight.
    r
        Stage input weight.
    p
        ``(n, n)`` terminal weight.
    horizon
        Prediction horizon (steps).
    dt
        Sample time (as the model's).
    u_max
        Input bound (rad).
    """

    name = "do-mpc (IPOPT)"
    package = "do_mpc"

    def __init__(self, a: np.ndarray, b: np.ndarray, q: np.ndarray, r: float, p: np.ndarray,
                 horizon: int, dt: float, u_max: float) -> None:
        import casadi as ca

        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            import do_mpc

        n = a.shape[0]
        model = do_mpc.model.Model("discrete")
        xs = model.set_variable("_x", "x", (n, 1))
        us = model.set_variable("_u", "u", (1, 1))
        model.set_rhs("x", ca.DM(a) @ xs + ca.DM(b) @ us)
        model.setup()
        ctl = do_mpc.controller.MPC(model)
        ctl.settings.n_horizon = horizon
        ctl.settings.t_step = dt
        ctl.settings.store_full_solution = False
        ctl.settings.supress_ipopt_output()
        ctl.set_objective(lterm=ca.mtimes([xs.T, ca.DM(q), xs]) + r * us**2,
                          mterm=ca.mtimes([xs.T, ca.DM(p), xs]))
        ctl.set_rterm(u=0.0)
        ctl.bounds["lower", "_u", "u"] = -u_max
        ctl.bounds["upper", "_u", "u"] = u_max
        ctl.setup()
        ctl.x0 = np.zeros((n, 1))
        ctl.set_initial_guess()
        self.controller = ctl
        self.version = do_mpc.__version__

    def _move(self, x: np.ndarray) -> np.ndarray:
        return np.asarray(self.controller.make_step(x.reshape(-1, 1))).ravel()


def _rows(nv: int, u_max: float, du: float | None) -> tuple[np.ndarray, np.ndarray,
                                                               np.ndarray]:
    """The constraint rows of the condensed QP (one input): the box ``I`` and, with a rate
    bound, the differences ``D`` (``(D u)_0 = u_0``, about ``u_prev`` through the bounds), with
    their lower and upper bounds (rate bounds at ``u_prev = 0``)."""
    a = np.eye(nv)
    lo, hi = np.full(nv, -u_max), np.full(nv, u_max)
    if du is not None:
        a = np.vstack([a, np.eye(nv) - np.eye(nv, k=-1)])
        lo, hi = np.concatenate([lo, np.full(nv, -du)]), np.concatenate([hi, np.full(nv, du)])
    return a, lo, hi


def _rate_bounds(lo: np.ndarray, hi: np.ndarray, u_max: float, du: float,
                 u_prev: float) -> None:
    """The first rate row's bounds about the previous command (in place)."""
    nv = lo.size // 2
    lo[nv], hi[nv] = u_prev - du, u_prev + du


def _limit(u: np.ndarray, u_max: float, du: float | None, u_prev: float) -> np.ndarray:
    """The first move within the rate bound about ``u_prev`` and the magnitude bound (as
    aeroctrl's controllers limit theirs)."""
    if du is not None:
        u = np.clip(u, u_prev - du, u_prev + du)
    return np.clip(u, -u_max, u_max)


def _version(name: str) -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version(name)
    except PackageNotFoundError:
        return "unknown"


PEER_CLASSES = (OSQPPlain, CvxpyOSQP, DAQPCondensed, DoMPC)
"""Every peer, in the order they run."""


def make_peers(mpc: Any, include_dompc: bool) -> tuple[list[Any], dict[str, str]]:
    """The peers on the QP of an aeroctrl ``MPC`` (one input; box bounds, and rate bounds if
    the MPC has them: then only OSQP and DAQP, which take them as general rows).

    Parameters
    ----------
    mpc
        An :class:`aeroctrl.control.MPC` with ``|u| <= u_max`` bounds and optionally
        ``|du| <= rate_max dt``.
    include_dompc
        Also build do-mpc (slow to set up).

    Returns
    -------
    peers, statuses
        The peers that could be built, and ``{name: status}`` of those that could not
        (``"not installed: ..."`` or ``"failed: ..."``, :mod:`.common`).
    """
    qp, lay = mpc.qp, mpc.problem.layout
    hess = np.asarray(qp.P)
    gx = np.asarray(qp.Q)[:, lay.x]
    u_max = float(mpc.u_max[0])
    du = None if mpc.du_max is None else float(mpc.du_max[0])
    cm = mpc.model
    out, missing = [], {}
    for cls in PEER_CLASSES:
        if (cls is DoMPC and not include_dompc) or (du is not None
                                                    and cls not in (OSQPPlain, DAQPCondensed)):
            continue
        try:
            if du is not None:
                out.append(cls(hess, gx, u_max, du))
            elif cls is DoMPC:
                out.append(DoMPC(cm.A, cm.B, mpc.Q, float(mpc.R[0, 0]), mpc.P, mpc.horizon,
                                 cm.dt, u_max))
            else:
                out.append(cls(hess, gx, u_max))
        except ImportError as exc:
            missing[cls.name] = not_installed(exc)
        except Exception as exc:  # recorded in the result; the other peers still run
            missing[cls.name] = failed(exc)
    return out, missing
