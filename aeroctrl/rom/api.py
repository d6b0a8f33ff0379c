"""The entry points the CLI, the flutter analysis and notebooks call.

``reduce(model, order)`` picks the dense method for small models and the low-rank method for
large ones; both return ``(rom, projection, hsv)``. The model is any
:class:`~aeroctrl.lti.DiscreteLTI` -- the modal aerodynamics of eq 5.7, a coupled aeroelastic
model, an aerofoil -- and, for the linearised UVLM, the structured solves of the
:class:`~aeroctrl.aero.linear.LinearUVLM` it came from (passed as ``solves``; this package
never imports the UVLM)::

    lm = LinearUVLM.from_case(case)
    model = lm.lti(inputs, outputs, sparse=True)          # e.g. [q'; q] -> Q (eq 5.7)
    rom, proj, hsv = reduce(model, 12, solves=lm)          # 9600 -> 12 states
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..lti import DiscreteLTI
from .core import ReductionError, ReductionResult, RomWarning, check_method
from .dense import dense_reduce_orders, hankel_singular_values_dense
from .frequency import check_band, check_band_method
from .frequency_lowrank import lowrank_band_reduce_orders
from .lowrank import DescriptorSolves, lowrank_hankel_singular_values, lowrank_reduce_orders
from .weights import check_scale, scale_model, unscale_result

ALGORITHMS = ("auto", "dense", "lowrank")
DENSE_LIMIT = 1000  # "auto": dense up to this many states (exact for unstable models too)
DENSE_FALLBACK_LIMIT = 4000  # "auto": an unstable model this small falls back to dense


def _check_algorithm(algorithm: str) -> str:
    if algorithm not in ALGORITHMS:
        raise ValueError(f"algorithm = {algorithm!r}: allowed values are "
                         + ", ".join(repr(a) for a in ALGORITHMS))
    return algorithm


def _check_tolerances(tol: object, margin: object) -> None:
    """``tol`` finite and ``> 0``, ``margin`` finite in ``[0, 1)``, else a one-line
    ``ValueError`` (a negative margin counts poles outside the unit circle as stable, which
    the Lyapunov solvers then refuse in many lines)."""
    def real(v: object) -> bool:
        return not isinstance(v, bool) and isinstance(v, int | float | np.integer | np.floating)

    if not (real(tol) and 0 < tol < np.inf):
        raise ValueError(f"tol = {tol!r}: allowed values are finite numbers > 0 (the low-rank "
                         "iterations' relative tolerance)")
    if not (real(margin) and 0 <= margin < 1):
        raise ValueError(f"margin = {margin!r}: allowed values are numbers in [0, 1) (poles "
                         "with |z| >= 1 - margin are unstable and kept exactly)")


def reduce(model: DiscreteLTI, order: int, method: str = "residualise", *,
           algorithm: str = "auto", solves: DescriptorSolves | None = None,
           tol: float = 1e-10, margin: float = 1e-8, hsv_count: int | None = None,
           memory_gb: float = 2.0, progress: bool = False,
           store: bool | str = "auto", band: tuple[float, float] | None = None,
           band_method: str = "exact", input_scale: Sequence[float] | None = None,
           output_scale: Sequence[float] | None = None,
           iteration: str = "auto") -> ReductionResult:
    """Balanced reduction of a discrete-time model to ``order`` states.

    Parameters
    ----------
    model
        The full model, explicit or descriptor, inputs at the current or next step, dense or
        sparse. It is reduced in its standard form (:mod:`aeroctrl.rom.core`); the ROM is
        explicit with inputs at the current step, with the model's ``dt``, scaling and names.
    order
        ROM order ``r`` (``0``: the static-gain model of residualisation). Unstable poles,
        kept exactly, count towards it.
    method
        ``"residualise"`` (balanced singular perturbation, thesis eqs 6.2-6.3: steady-state gain
        exact) or ``"truncate"`` (``||G - G_r||_inf <= 2 sum of the discarded HSVs``).
    algorithm
        ``"dense"`` (Schur + Hammarling, ``O(n^3)``) or ``"lowrank"`` (low-rank Smith + Hankel
        square root, never ``n x n``; unstable poles found by Arnoldi and deflated) or
        ``"auto"``: dense up to ``DENSE_LIMIT`` states, else low-rank, falling back to dense
        (with a warning) if the low-rank method gives up on a model of at most
        ``DENSE_FALLBACK_LIMIT`` states.
    solves
        Structured descriptor solves for the low-rank method (``LinearUVLM`` for its own
        model); default sparse LU of the model's matrices.
    tol
        Low-rank: relative decay of the impulse responses at which to stop.
    margin
        Poles with ``|z| >= 1 - margin`` are unstable and kept exactly (``0 <= margin < 1``).
    hsv_count
        Low-rank: number of leading HSVs to compute (default ``max(order + 10, 50)``).
    memory_gb
        Low-rank: budget of the stored snapshots.
    progress
        Progress bar (``tqdm.auto``: in a notebook too): the low-rank iteration's steps, or
        the dense method's stage with its elapsed time.
    store
        Low-rank: keep the snapshots (``True``), recompute them in a second pass (``False``,
        ``O(n (m + p))`` memory) or keep them while they fit in ``memory_gb`` (``"auto"``).
    band
        ``(omega1, omega2)``: balance on the frequency-limited Gramians of this band
        (:mod:`aeroctrl.rom.frequency`), angular frequencies in the model's time unit (the
        reduced frequency ``k = omega c/(2V)`` for the nondimensional aeroelastic models),
        ``0 <= omega1 < omega2 <= pi/dt``; ``None``: the whole circle (ordinary balancing).
        ``algorithm="lowrank"`` computes the band Gramians' square root from the impulse
        responses (stable models only; :mod:`aeroctrl.rom.frequency_lowrank`), ``"dense"``
        from the Schur form (:mod:`aeroctrl.rom.frequency`), and ``"auto"`` chooses as for
        ordinary balancing (at 442 states the dense method was 10 times faster, at 2172 the
        low-rank one 2.5 times). The ROM's stability is not guaranteed and is checked
        (``RomWarning``).
    band_method
        ``"exact"``: the frequency-limited Gramians (Gawronski & Juang 1990); ``"modified"``:
        their positive semi-definite modification (Gugercin & Antoulas 2004), which keeps the
        stability of ordinary balancing at the price of a looser fit in the band; ``"auto"``:
        exact, and modified for any order whose exact ROM is unstable (``RomWarning``).
    input_scale
        ``(m,)`` expected range of each input in its own units (e.g. rad for a flap, w/V for a
        gust): the balanced model is ``diag(1/output_scale) G diag(input_scale)``
        (:mod:`aeroctrl.rom.weights`); ``None``: ones.
    output_scale
        ``(p,)`` allowable value of each output in its own units (e.g. strain, 1/m); ``None``:
        ones. The ROM is returned in physical units; ``hsv`` are the scaled model's.
    iteration
        Low-rank: the impulse responses by the linear UVLM's trailing-edge recurrence
        (``"wake"``), by the standard-form operator (``"operator"``), or ``"auto"``: the first
        when ``solves`` is the linear UVLM the model was built from
        (:func:`~aeroctrl.rom.lowrank.lowrank_reduce`).

    Returns
    -------
    ReductionResult
        ``(rom, projection, hsv)``: the ROM, the :class:`~aeroctrl.rom.core.Projection`
        (``x_r = W^T xi``, ``xi ~ V x_r + V_u u``, diagnostics in ``projection.info``) and the
        HSVs (all of the stable part for dense, the leading ``hsv_count`` for low-rank).

    Raises
    ------
    ReductionError
        Order below the number of unstable poles; a low-rank iteration that cannot finish
        (no decay within the memory budget, unstable poles that Arnoldi cannot separate).

    Warns
    -----
    RomWarning
        Unstable poles kept exactly; order capped at the numerically minimal order; the
        automatic choice falling back to dense.
    """
    return reduce_orders(model, [order], method, algorithm=algorithm, solves=solves, tol=tol,
                         margin=margin, hsv_count=hsv_count, memory_gb=memory_gb,
                         progress=progress, store=store, band=band, band_method=band_method,
                         input_scale=input_scale, output_scale=output_scale,
                         iteration=iteration)[0]


def reduce_orders(model: DiscreteLTI, orders: Sequence[int], method: str = "residualise", *,
                  algorithm: str = "auto", solves: DescriptorSolves | None = None,
                  tol: float = 1e-10, margin: float = 1e-8, hsv_count: int | None = None,
                  memory_gb: float = 2.0, progress: bool = False,
                  store: bool | str = "auto", band: tuple[float, float] | None = None,
                  band_method: str = "exact", input_scale: Sequence[float] | None = None,
                  output_scale: Sequence[float] | None = None,
                  iteration: str = "auto") -> list[ReductionResult]:
    """:func:`reduce` for several orders at the cost of one (one Gramian computation; e.g. the
    orders of thesis table 6.1).

    Parameters
    ----------
    model, method, algorithm, solves, tol, margin, hsv_count, memory_gb, progress, store, band,
    band_method, input_scale, output_scale, iteration
        As for :func:`reduce`.
    orders
        ROM orders, each as the ``order`` of :func:`reduce`.

    Returns
    -------
    list of ReductionResult
        One per order, in the order given.
    """
    check_method(method)
    _check_algorithm(algorithm)
    _check_tolerances(tol, margin)
    su = check_scale(input_scale, model.n_inputs, "input_scale")
    sy = check_scale(output_scale, model.n_outputs, "output_scale")
    if su is not None or sy is not None:
        results = reduce_orders(scale_model(model, su, sy), orders, method,
                                algorithm=algorithm, solves=solves, tol=tol, margin=margin,
                                hsv_count=hsv_count, memory_gb=memory_gb, progress=progress,
                                store=store, band=band, band_method=band_method,
                                iteration=iteration)
        return [unscale_result(res, model, su, sy) for res in results]
    if band is not None:
        check_band(band, model.dt)
        check_band_method(band_method)
    n = model.n_states
    if algorithm == "dense" or (algorithm == "auto" and n <= DENSE_LIMIT):
        with _dense_bar(model, progress):
            return dense_reduce_orders(model, orders, method, margin, band=band,
                                       band_method=band_method)
    try:
        if band is not None:
            return lowrank_band_reduce_orders(model, orders, method, band=band,
                                              band_method=band_method, solves=solves,
                                              tol=tol, hsv_count=hsv_count,
                                              memory_gb=memory_gb, progress=progress,
                                              store=store)
        return lowrank_reduce_orders(model, orders, method, solves=solves, tol=tol,
                                     hsv_count=hsv_count, memory_gb=memory_gb,
                                     progress=progress, margin=margin, store=store,
                                     iteration=iteration)
    except ReductionError as exc:
        if algorithm == "lowrank" or n > DENSE_FALLBACK_LIMIT:
            raise
        warnings.warn(f"{exc} -- falling back to the dense method ({n} states)", RomWarning,
                      stacklevel=3)
        return dense_reduce_orders(model, orders, method, margin, band=band,
                                   band_method=band_method)


def _dense_bar(model: DiscreteLTI, progress: bool) -> Any:
    from .._progress import stages

    return stages([f"dense balancing, {model.n_states} states"], progress, "reduce")


def hankel_singular_values(model: DiscreteLTI, *, algorithm: str = "auto",
                           count: int | None = None, solves: DescriptorSolves | None = None,
                           tol: float = 1e-10, margin: float = 1e-8, memory_gb: float = 2.0,
                           progress: bool = False, iteration: str = "auto") -> np.ndarray:
    """Hankel singular values of the (stable part of a) discrete-time model, decreasing.

    Parameters
    ----------
    model
        As for :func:`reduce`.
    algorithm
        ``"dense"``, ``"lowrank"`` or ``"auto"`` (as for :func:`reduce`).
    count
        How many to return (default: all for dense, 50 for low-rank).
    solves, tol, margin, memory_gb, progress, iteration
        As for :func:`reduce`.

    Returns
    -------
    numpy.ndarray
        ``(count,)`` HSVs of the standard form (thesis fig 6.1 plots them over ``sigma_1``).
    """
    _check_algorithm(algorithm)
    _check_tolerances(tol, margin)
    if algorithm == "dense" or (algorithm == "auto" and model.n_states <= DENSE_LIMIT):
        hsv = hankel_singular_values_dense(model, margin)
        return hsv if count is None else hsv[:count]
    hsv, _ = lowrank_hankel_singular_values(model, 50 if count is None else count, solves,
                                            tol, memory_gb, progress, margin, iteration)
    return hsv


def order_for_tolerance(hsv: np.ndarray, tol: float, relative: bool = True) -> int:
    """Smallest order whose discarded HSVs sum (twice: the truncation bound) to at most
    ``tol`` (times ``sigma_1`` if ``relative``). Only meaningful for all the HSVs (dense).

    Parameters
    ----------
    hsv
        All Hankel singular values, decreasing.
    tol
        Bound on ``2 sum`` of the discarded HSVs (an ``H_inf`` error bound of truncation).
    relative
        ``tol`` is relative to ``sigma_1`` (default) rather than absolute.
    """
    hsv = np.asarray(hsv, dtype=float)
    scale = hsv[0] if relative and hsv.size else 1.0
    tail = 2.0 * np.concatenate([np.cumsum(hsv[::-1])[::-1], [0.0]])
    return int(np.argmax(tail <= tol * scale))


def summary(result: ReductionResult) -> dict[str, Any]:
    """JSON-ready summary of a reduction (``aeroctrl reduce --json`` keys included:
    ``order``, ``hankel_singular_values``).

    Parameters
    ----------
    result
        ``(rom, projection, hsv)`` of :func:`reduce`; the projection's scalar diagnostics
        are included.
    """
    rom, proj, hsv = result
    out = {"order": rom.n_states, "method": proj.method, "algorithm": proj.algorithm,
           "states": proj.n_states, "n_unstable": proj.n_unstable,
           "hankel_singular_values": [float(s) for s in hsv]}
    out.update({k: v for k, v in proj.info.items() if isinstance(v, int | float | str)})
    return out


__all__ = ["ReductionError", "RomWarning", "hankel_singular_values", "order_for_tolerance",
           "reduce", "reduce_orders", "summary"]
