"""QP backends of the MPC: ``fast`` (Numba dual active set), ``osqp`` / ``osqp_sparse``,
``casadi`` (conic function) and ``reference`` (cvxpy + Clarabel), behind
:class:`~aeroctrl.control.backends.base.Backend`."""

from .base import Backend, Status

__all__ = ["Backend", "Status"]
