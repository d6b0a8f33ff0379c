"""Infinite-horizon LQR (thesis eq 6.10), saturated and rate-limited like the MPC.

``u = u_s - K (x - x_s)`` with ``K`` from the discrete algebraic Riccati equation of the same
stage cost as the MPC (state weights ``Q``, output weights ``Qy`` with their cross term, input
weight ``R``), then limited to the input-rate bounds about the previous command and saturated at
the input bounds: the benchmark every MPC is compared with. With prediction enhancement or an
observer, ``x_s, u_s`` are the steady-state targets (:mod:`aeroctrl.control.estimation`), else
zero (or the given references).
"""

from __future__ import annotations

from collections.abc import Sequence
from time import perf_counter

import numpy as np
import scipy.linalg as sla
from numba import njit

from .._kernel_cache import activate as _keyed_kernel_cache
from ..lti import DiscreteLTI
from .law import ControlLaw
from .model import ControlModel, _names, weight

_keyed_kernel_cache()  # Numba imported: its keyed cache locator installed (even past import hooks)


def stage_cost(cm: ControlModel, Q: np.ndarray | None, Qy: np.ndarray | None, R: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``Qxx, S, Ruu`` of the stage cost ``x'Qxx x + 2 x'S u + u'Ruu u`` (state weights plus
    output weights ``y = C x + D u``).

    Parameters
    ----------
    cm
        The controller's model (its ``C``, ``D`` for the output weights).
    Q
        ``(n, n)`` state weight, or ``None``.
    Qy
        ``(p, p)`` output weight, or ``None``.
    R
        ``(m, m)`` input weight.
    """
    n, m = cm.n, cm.m
    qxx = np.zeros((n, n)) if Q is None else Q.copy()
    s = np.zeros((n, m))
    ruu = R.copy()
    if Qy is not None:
        qxx += cm.C.T @ Qy @ cm.C
        s += cm.C.T @ Qy @ cm.D
        ruu += cm.D.T @ Qy @ cm.D
    return qxx, s, ruu


def dare(cm: ControlModel, Q: np.ndarray | None, Qy: np.ndarray | None, R: np.ndarray
         ) -> tuple[np.ndarray, np.ndarray]:
    """The stabilising DARE solution ``P`` ``(n, n)`` and the LQR gain ``K`` ``(m, n)``
    (``u = -K x``) of the stage cost of :func:`stage_cost`.

    Parameters
    ----------
    cm, Q, Qy, R
        As :func:`stage_cost`.

    Raises
    ------
    ValueError
        If the model is not stabilisable or the cost not detectable.
    """
    qxx, s, ruu = stage_cost(cm, Q, Qy, R)
    try:
        p = sla.solve_discrete_are(cm.A, cm.B, qxx, ruu, s=s)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise ValueError(f"DARE has no stabilising solution ({exc}): check that the model is "
                         "stabilisable, the weighted outputs detectable and the weights Q, Qy, "
                         "R of sensible relative size") from None
    p = 0.5 * (p + p.T)
    with np.errstate(all="ignore"):
        k = np.linalg.solve(ruu + cm.B.T @ p @ cm.B, cm.B.T @ p @ cm.A + s.T)
    if not (np.all(np.isfinite(p)) and np.all(np.isfinite(k))):
        raise ValueError("DARE: the Riccati solution or the gain is not finite: the weights "
                         "Q, Qy, R are too far apart for double precision (allowed: weights "
                         "whose ratio keeps the cost finite, e.g. scale Q and R together)")
    return p, k


class LQR(ControlLaw):
    """Saturated (and rate-limited) infinite-horizon LQR on a model.

    Parameters
    ----------
    model
        The (reduced) model (:class:`~aeroctrl.lti.DiscreteLTI`).
    Q, R, Qy
        State weight (scalar, diagonal or ``(n, n)``; ``None`` for none), input weight
        (``(m, m)``, positive definite) and output weight (``(p, p)`` or ``None``).
    u_max, u_min
        Input bounds (model units, rad for a flap; scalar or ``(m,)``); ``u_min`` defaults to
        ``-u_max``.
    rate_max
        Input-rate bound (units per second), or ``None``.
    disturbance_inputs
        Indices (or names) of the model inputs that are disturbances (the gust), never
        commanded (:meth:`~aeroctrl.control.model.ControlModel.of`: a gust-named input must
        be listed).
    prediction_enhancement, estimator, tracked_outputs
        As in :class:`~aeroctrl.control.law.ControlLaw`.

    Attributes
    ----------
    K
        ``(m, n)`` gain, ``u = -K x``.
    P
        ``(n, n)`` DARE solution.
    """

    def __init__(self, model: DiscreteLTI | ControlModel, Q: object = None, R: object = 1.0,
                 *, Qy: object = None, u_max: object = None, u_min: object = None,
                 rate_max: object = None, disturbance_inputs: Sequence[int | str] | None = None,
                 prediction_enhancement: bool = False, estimator: object = None,
                 tracked_outputs: Sequence[int] | None = None) -> None:
        cm = ControlModel.of(model, disturbance_inputs)
        q = None if Q is None else weight(Q, cm.n, "Q")
        qy = None if Qy is None else weight(Qy, cm.p, "Qy")
        if q is None and qy is None:
            raise ValueError("LQR: give state weights Q or output weights Qy")
        r = weight(R, cm.m, "R")
        if np.linalg.eigvalsh(r).min() <= 0:
            raise ValueError("R: must be positive definite (allowed values: a scalar > 0, "
                             f"({cm.m},) positive diagonal or positive definite matrix)")
        super().__init__(cm, q, qy, r, u_max=u_max, u_min=u_min, rate_max=rate_max,
                         prediction_enhancement=prediction_enhancement, estimator=estimator,
                         tracked_outputs=tracked_outputs)
        self.P, self.K = dare(cm, q, qy, r)
        # plain state feedback (no estimator, no targets): one compiled call per step
        m = cm.m
        self._lean = self._pe is None and self.estimator is None and self.target is None
        self._lo = np.full(m, -np.inf) if self.u_min is None else self.u_min.astype(float)
        self._hi = np.full(m, np.inf) if self.u_max is None else self.u_max.astype(float)
        self._du = np.full(m, np.inf) if self.du_max is None else self.du_max.astype(float)
        self._u_out = np.zeros(m)
        self._kc = np.ascontiguousarray(self.K, dtype=float)
        # compile (or load from Numba's cache) now, not in the first step's timing
        from .._progress import compile_notice

        with compile_notice("LQR"):
            _saturated_gain(self._kc, np.zeros(cm.n), np.zeros(m), self._lo, self._hi,
                            self._du, np.zeros(m))

    def __repr__(self) -> str:
        cm = self.model
        lim = "" if self.u_max is None else \
            f", |u| <= {np.array2string(self.u_max, precision=4)}"
        rate = "" if self.rate_max is None else \
            f", rate <= {np.array2string(self.rate_max, precision=4)}/s"
        est = "state feedback" if self.estimator is None else type(self.estimator).__name__
        if self.prediction_enhancement:
            est = "prediction enhancement"
        return (f"LQR({cm.n} states, inputs {_names(cm.input_names)}, disturbances "
                f"{_names(cm.disturbance_names) if cm.nw else 'none'}, dt = {cm.dt * 1e3:.4g} "
                f"ms{lim}{rate}, {est})")

    def step(self, measurement: np.ndarray, preview: np.ndarray | None = None, *,
             x_ref: np.ndarray | None = None, u_ref: np.ndarray | None = None,
             y_ref: np.ndarray | None = None) -> np.ndarray:
        """``u = -K x`` limited to the rate bound about the previous command and to the input
        bounds; plain state feedback takes one compiled call.

        Parameters
        ----------
        measurement, preview, x_ref, u_ref, y_ref
            As :meth:`~aeroctrl.control.law.ControlLaw.step` (``preview`` only feeds the
            estimators: the LQR does not look ahead).
        """
        if self._lean and x_ref is None and u_ref is None and y_ref is None:
            t0 = perf_counter()
            try:
                x = np.asarray(measurement, dtype=float)
            except (TypeError, ValueError):  # the general path says what was expected
                x = None
            if x is not None and x.shape == (self.model.n,):
                if preview is not None and self.model.nw:
                    preview = self.check_preview(preview)
                sat = _saturated_gain(self._kc, x, self._u_prev, self._lo, self._hi, self._du,
                                      self._u_out)
                if sat >= 0:  # else a non-finite measurement: the general path holds u
                    c = self.counters
                    c.steps += 1
                    if sat:
                        self._count_limits(self._u_out)
                    else:
                        self.saturated = False
                    u = self._u_out.copy()
                    self._remember(u, preview)
                    self.last_time = perf_counter() - t0
                    return u
        return super().step(measurement, preview, x_ref=x_ref, u_ref=u_ref, y_ref=y_ref)

    def _command(self, x: np.ndarray, offset: np.ndarray | None, x_ref: np.ndarray | None,
                 u_ref: np.ndarray | None, preview: np.ndarray | None,
                 y_ref: np.ndarray | None = None) -> np.ndarray:
        dx = x if x_ref is None else x - x_ref
        u = -(self.K @ dx)
        if u_ref is not None:
            u = u + u_ref
        return u


@njit(cache=True)
def _saturated_gain(k, x, u_prev, lo, hi, du, out):  # pragma: no cover - compiled
    """``out = -K x`` limited to ``[u_prev - du, u_prev + du]``, then to ``[lo, hi]`` (the
    magnitude bounds win should the two conflict); returns 1 if a command lies on a limit
    (within 1e-9 relative), 0 if none, -1 for a non-finite one (``out`` then unchanged)."""
    m, n = k.shape
    for i in range(m):
        s = 0.0
        for j in range(n):
            s -= k[i, j] * x[j]
        if not np.isfinite(s):
            return -1
    sat = 0
    for i in range(m):
        s = 0.0
        for j in range(n):
            s -= k[i, j] * x[j]
        tol = 1e-9 * (1.0 + abs(s))
        rlo = u_prev[i] - du[i]
        rhi = u_prev[i] + du[i]
        if (s >= rhi - tol or s <= rlo + tol or s >= hi[i] - tol or s <= lo[i] + tol):
            sat = 1
        v = min(max(s, rlo), rhi)
        out[i] = min(max(v, lo[i]), hi[i])
    return sat
