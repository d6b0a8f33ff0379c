"""Control of (reduced) discrete-time LTI models: MPC, LQR and estimation (thesis 6.3).

Imports only :mod:`aeroctrl.lti` of the rest of the project (DESIGN.md).
"""

from .backends.base import Status
from .estimation import (
    DisturbanceModel,
    DisturbanceObserver,
    Estimate,
    KalmanFilter,
    PredictionEnhancement,
    SteadyStateTarget,
)
from .lqr import LQR, dare
from .model import ControlModel
from .mpc import BACKENDS, MPC, Fallback, SolveInfo

__all__ = [
    "BACKENDS",
    "LQR",
    "MPC",
    "ControlModel",
    "DisturbanceModel",
    "DisturbanceObserver",
    "Estimate",
    "Fallback",
    "KalmanFilter",
    "PredictionEnhancement",
    "SolveInfo",
    "Status",
    "SteadyStateTarget",
    "dare",
]
