"""The keyword options of the QP backends, checked the same way whether they come from a
controller specification's ``[mpc.options]`` table or from :class:`~aeroctrl.control.mpc.MPC`'s
``backend_options`` (its own module so that :mod:`~aeroctrl.control.mpc` and
:mod:`~aeroctrl.control.spec` both use it without importing each other)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from ..case.schema import Field, parse_table
from ..errors import CaseError

BACKEND_OPTIONS: dict[str, dict[str, Field]] = {
    "fast": {"max_iterations": Field("int", 0, nonnegative=True,
                                     doc="active-set iterations per attempt (0: 4 (nv + nc))"),
             "primal_tol": Field("float", 1e-9, positive=True,
                                 doc="accepted constraint violation (rad)"),
             "warm_start": Field("bool", True, doc="start from the shifted active set")},
    "osqp": {"eps_abs": Field("float", 1e-7, positive=True, doc="absolute tolerance"),
             "eps_rel": Field("float", 1e-7, positive=True, doc="relative tolerance"),
             "max_iter": Field("int", 50000, positive=True, doc="iteration limit"),
             "polishing": Field("bool", True, doc="polish the solution (exact active set)"),
             "shift_warm_start": Field("bool", True, doc="warm start from the shifted solution"),
             "exact_fallback": Field("bool", True, doc="when OSQP stops without a solution to "
                                     "its tolerance, solve the condensed QP with the exact "
                                     "active-set solver")},
    "casadi": {"solver": Field("str", "qpoases", choices=("qpoases", "daqp", "osqp", "proxqp",
                                                          "piqp", "qrqp", "hpipm"),
                               doc="CasADi conic plugin"),
               "warm_start": Field("bool", True, doc="shifted plan as initial guess")},
    "reference": {"tol": Field("float", 1e-12, positive=True, doc="Clarabel tolerances")},
}
BACKEND_OPTIONS["osqp_sparse"] = {
    **BACKEND_OPTIONS["osqp"],
    "eps_abs": Field("float", 1e-8, positive=True, doc="absolute tolerance (polishing rarely "
                     "succeeds on the sparse QP: the ADMM iterate must be accurate itself)"),
    "eps_rel": Field("float", 1e-8, positive=True, doc="relative tolerance")}

API_ONLY_OPTIONS: dict[str, dict[str, Field]] = {
    "fast": {"dual_tol": Field("float", 1e-12, positive=True,
                               doc="relative tolerance on negative multipliers"),
             "structured_rows": Field("bool", True, doc="certify pair (rate) rows in the "
                                      "primal warm-start check")},
    "casadi": {"options": Field("table", {}, doc="options of the CasADi conic plugin")},
}
"""Backend keywords the Python API accepts besides :data:`BACKEND_OPTIONS` (not in a spec file);
the OSQP backends also take any other OSQP setting by name (checked by OSQP itself)."""


def _osqp_settings() -> tuple[str, ...]:
    """Names of OSQP's settings (``osqp.OSQP().update_settings`` keywords)."""
    from osqp import ext_builtin

    return tuple(k for k in vars(ext_builtin.OSQPSettings) if not k.startswith("_"))


def check_backend_options(backend: str, options: object, source: str = "MPC") -> dict[str, Any]:
    """Validate the keyword options of a named QP backend (:class:`~aeroctrl.control.mpc.MPC`
    ``backend_options``) against the spec's tables.

    Keys of :data:`BACKEND_OPTIONS` (the ``[mpc.options]`` keys of a spec file) are checked for
    type and range like the file's; :data:`API_ONLY_OPTIONS` likewise; the OSQP backends also
    pass any other OSQP setting through by name, and the CasADi backend any conic plugin of the
    installed CasADi (``casadi.has_conic``). The fast backend's ``max_iterations = 0`` or
    ``None`` means its default ``4 (nv + nc)`` and is dropped.

    Parameters
    ----------
    backend
        A name of :data:`~aeroctrl.control.mpc.BACKENDS`.
    options
        Mapping of option name to value (NumPy scalars are taken as Python numbers).
    source
        Prefix of error messages.

    Returns
    -------
    dict
        The given options, converted (floats for float keys).

    Raises
    ------
    CaseError
        One line naming ``backend_options.<key>``, the value and what is allowed.
    """
    if options is None:
        return {}
    if not isinstance(options, Mapping):
        raise CaseError(f"{source}: backend_options = {options!r}: must be a mapping of "
                        "option names to values (or None)")
    if any(not isinstance(k, str) for k in options):
        bad = next(k for k in options if not isinstance(k, str))
        raise CaseError(f"{source}: backend_options key {bad!r}: option names are strings")
    fields = {**BACKEND_OPTIONS.get(backend, {}), **API_ONLY_OPTIONS.get(backend, {})}
    passed: dict[str, Any] = {}
    if backend in ("osqp", "osqp_sparse"):
        names = _osqp_settings()
        passed = {k: v for k, v in options.items() if k not in fields and k in names}
    elif backend == "casadi" and isinstance(options.get("solver"), str):
        import casadi

        # any conic plugin of the installed CasADi (a spec file lists those it was tested with)
        if options["solver"] not in fields["solver"].choices and casadi.has_conic(
                options["solver"]):
            passed = {"solver": options["solver"]}
    table = {k: (v.item() if isinstance(v, np.generic) else v)
             for k, v in options.items() if k not in passed}
    if backend == "fast" and "max_iterations" in table and table["max_iterations"] is None:
        table.pop("max_iterations")  # the backend's own default, as 0
    given = parse_table(table, fields, "backend_options", source)
    out = {k: given[k] for k in table}
    if backend == "fast" and out.get("max_iterations") == 0:
        out.pop("max_iterations")
    return {**out, **passed}
