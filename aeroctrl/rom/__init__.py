"""Balanced model reduction of discrete-time models (thesis sections 6.1-6.2).

Hankel singular values, square-root balancing, balanced truncation and balanced
residualisation (eqs 6.2-6.3: the steady-state gain is kept exactly), dense
(:mod:`~aeroctrl.rom.dense`: Schur + Hammarling with Slycot ``dico='D'``) and large-scale
(:mod:`~aeroctrl.rom.lowrank`: low-rank Smith factors on the descriptor form, square root on
the Hankel matrix of Markov parameters). Unstable models: the stable part is reduced and the
unstable poles are kept exactly (dense: ordered Schur + Sylvester; low-rank: Arnoldi +
spectral projection, :mod:`~aeroctrl.rom.unstable`), with a :class:`RomWarning` saying so.

This package knows LTI models only (:mod:`aeroctrl.lti`); a linearised UVLM contributes its
structured solves through the :class:`~aeroctrl.rom.lowrank.DescriptorSolves` protocol.

Entry point: :func:`reduce` ``(model, order, method) -> (rom, projection, hsv)``.
"""

from .api import hankel_singular_values, order_for_tolerance, reduce, reduce_orders, summary
from .core import Projection, ReductionError, ReductionResult, RomWarning
from .dense import balanced_realisation, dense_reduce, dense_reduce_orders, slycot_reduce
from .lowrank import DescriptorSolves, MatrixSolves, lowrank_reduce, lowrank_reduce_orders

__all__ = [
    "DescriptorSolves",
    "MatrixSolves",
    "Projection",
    "ReductionError",
    "ReductionResult",
    "RomWarning",
    "balanced_realisation",
    "dense_reduce",
    "dense_reduce_orders",
    "hankel_singular_values",
    "lowrank_reduce",
    "lowrank_reduce_orders",
    "order_for_tolerance",
    "reduce",
    "reduce_orders",
    "slycot_reduce",
    "summary",
]
