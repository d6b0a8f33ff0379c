"""The impulse-response snapshots of the low-rank method and their stopping rule.

:class:`Snapshots` holds the impulse responses ``A^k B``, ``(A^T)^k C^T`` of a standard form
(or only their Markov parameters) and forms the bases ``L_c Z``, ``L_o U`` from them;
:func:`decayed` is the stop and growth test of the iterations and :func:`tail_estimates` their
truncation diagnostics (the accuracy notes of :mod:`aeroctrl.rom.lowrank`). Shared by the
operator iteration (:func:`aeroctrl.rom.lowrank.impulse_snapshots`) and the linear UVLM's
recurrence (:mod:`aeroctrl.rom.wake_snapshots`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .core import ReductionError


class UnstableResponseError(ReductionError):
    """The impulse response grows: the model has poles on or outside the unit circle."""


class Snapshots:
    """Impulse responses of a standard form and of its adjoint, and their Markov parameters.

    Attributes
    ----------
    x, y
        Lists of ``N`` blocks ``A^k B`` ``(n, m)`` and ``(A^T)^k C^T`` ``(n, p)``, or empty
        when the responses were not stored (``op`` is then kept to recompute them).
    markov
        ``(2N, p, m)`` ``C A^k B``.
    info
        ``steps``, decay ratios, tail and norm estimates, ``hsv_error_estimate`` (absolute),
        ``stored`` (whether the snapshots are kept).
    op
        The operator that produced them (used to recompute unstored snapshots).

    Parameters
    ----------
    x, y, markov, info, op
        The attributes, as listed above.
    """

    def __init__(self, x: list[np.ndarray], y: list[np.ndarray], markov: np.ndarray,
                 info: dict[str, Any], op: Any = None) -> None:
        self.x, self.y, self.markov, self.info, self.op = x, y, markov, info, op

    @property
    def steps(self) -> int:
        return int(self.info["steps"])

    def hankel(self) -> np.ndarray:
        """``(p N, m N)`` block Hankel matrix ``[C A^(i+j) B]`` ``= L_o^T L_c``."""
        n_b = self.steps
        _, p, m = self.markov.shape
        idx = np.arange(n_b)[:, None] + np.arange(n_b)[None, :]
        return self.markov[idx].transpose(0, 2, 1, 3).reshape(p * n_b, m * n_b)

    def combine(self, coef_x: np.ndarray, coef_y: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray]:
        """``(L_c coef_x, L_o coef_y)``, each ``(n, k)``: from the stored blocks, or by
        running the two iterations again (the same operations in the same order, so the same
        snapshots).

        Parameters
        ----------
        coef_x
            ``(m N, k)`` coefficients of the controllability factor's columns.
        coef_y
            ``(p N, k)`` coefficients of the observability factor's columns.
        """
        m, p = self.markov.shape[2], self.markov.shape[1]
        if self.x:
            n = self.x[0].shape[0]
            out_x, out_y = np.zeros((n, coef_x.shape[1])), np.zeros((n, coef_y.shape[1]))
            for k, (bx, by) in enumerate(zip(self.x, self.y, strict=True)):
                out_x += bx @ coef_x[k * m:(k + 1) * m]
                out_y += by @ coef_y[k * p:(k + 1) * p]
            return out_x, out_y
        op = self.op
        x, y = op.b.copy(), op.c.T.copy()
        out_x, out_y = np.zeros((op.n, coef_x.shape[1])), np.zeros((op.n, coef_y.shape[1]))
        for k in range(self.steps):
            out_x += x @ coef_x[k * m:(k + 1) * m]
            out_y += y @ coef_y[k * p:(k + 1) * p]
            if k + 1 < self.steps:
                x = op.apply(x)
                y = op.apply_transpose(y)
        return out_x, out_y


MAX_STEPS = 100_000  # without stored snapshots: the step limit of a non-decaying response


def decayed(nx: list[float], ny: list[float], tol: float, max_steps: int, advice: str) -> bool:
    """Whether both impulse responses have decayed by ``tol`` relative to their largest
    snapshot norm (``nx``, ``ny``: the norms so far, one per step).

    Parameters
    ----------
    nx, ny
        Norms of the forward and adjoint snapshots so far.
    tol
        Relative decay at which to stop.
    max_steps
        Step limit.
    advice
        What the step-limit error suggests.

    Raises
    ------
    UnstableResponseError
        Growth by 1e6 over the first half of the run (after 20 steps), or no decay at the
        step limit.
    ReductionError
        Decay too slow to reach ``tol`` within ``max_steps``.
    """
    k = len(nx)
    peak_x, peak_y = max(nx), max(ny)
    if nx[-1] <= tol * peak_x and ny[-1] <= tol * peak_y:
        return True
    if k >= 20 and (nx[-1] > 1e6 * max(nx[:k // 2]) or ny[-1] > 1e6 * max(ny[:k // 2])):
        raise UnstableResponseError(
            f"low-rank reduction: the impulse response grew by more than 1e6 in {k} "
            "steps -- the model is unstable")
    if k >= max_steps:
        rate = (nx[-1] / nx[-1 - k // 4]) ** (1.0 / max(k // 4, 1))
        error = UnstableResponseError if rate >= 1.0 else ReductionError
        raise error(
            f"low-rank reduction: the impulse response decayed only to "
            f"{nx[-1] / peak_x:.2e} (tol {tol:g}) in {k} steps (decay per step "
            f"~{rate:.6f}{', i.e. unstable or marginally stable' * (rate >= 1)}); {advice}")
    return False


def tail_estimates(nx: list[float], ny: list[float], x_next: float, y_next: float
                   ) -> dict[str, float]:
    """The truncation diagnostics of the module notes: decay rates over the last eighth of the
    run, tails (the next snapshot's norm continued geometrically), factor norms and the
    HSV error estimate (absolute).

    Parameters
    ----------
    nx, ny
        Snapshot norms of the ``N`` steps run.
    x_next, y_next
        Norms of the snapshots ``N`` (the first ones left out).
    """
    steps = len(nx)
    lag = max(steps // 8, 1)
    info, tails = {}, []
    for norms, nxt, name in ((nx, x_next, "controllability"), (ny, y_next, "observability")):
        rate = (norms[-1] / norms[-1 - lag]) ** (1.0 / lag) if steps > lag and norms[-1 - lag] \
            else 0.0
        rate = float(min(rate, 0.999999))
        tail = float(nxt / np.sqrt(1.0 - rate**2))
        fro = float(np.sqrt(np.sum(np.square(norms))))
        info[f"{name}_decay_per_step"] = rate
        info[f"{name}_tail_estimate"] = tail
        info[f"{name}_factor_norm"] = fro
        tails.append((tail, fro))
    (tc, lc), (to, lo) = tails
    info["hsv_error_estimate"] = float(to * (lc + tc) + lo * tc)
    return info


__all__ = ["MAX_STEPS", "Snapshots", "UnstableResponseError", "decayed", "tail_estimates"]
