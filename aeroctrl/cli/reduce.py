"""``aeroctrl reduce CASE --order R``: a balanced ROM and its Hankel singular values."""

from __future__ import annotations

import argparse
from typing import Any

from . import text
from .common import case_parser, check_size, emit, option_names, show_progress


def add_parser(sub: Any) -> None:
    """Register the ``aeroctrl reduce`` subcommand.

    Parameters
    ----------
    sub
        The subparsers action of the ``aeroctrl`` parser (from ``add_subparsers``).
    """
    from ..workflows.reduction import MODELS

    p = case_parser(sub, "reduce", "balanced reduction (residualisation or truncation) of the "
                    "case's modal aerodynamics, coupled model or gust-alleviation model -> ROM "
                    "artifact, Hankel singular values")
    p.add_argument("--order", type=int, required=True, help="ROM order r (0: static gain)")
    p.add_argument("--method", choices=("residualise", "truncate"), default="residualise",
                   help="balanced residualisation (keeps the steady gain, default) or truncation")
    p.add_argument("--algorithm", choices=("auto", "dense", "lowrank"), default="auto",
                   help="dense (Schur + Hammarling) or low-rank (large models); auto by size")
    p.add_argument("--model", choices=MODELS, default="aero",
                   help="aero: modal aerodynamics (eq 5.7; linear UVLM without a beam), "
                   "aeroelastic: coupled modal model (route a), physical: the full-order model "
                   "'aeroctrl gust' flies, flap -> root strains (its ROM artifact is shared)")
    p.add_argument("--modes", type=int, default=4, help="structural modes (default 4)")
    p.add_argument("--no-plot", action="store_true", help="do not write the HSV figure")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Reduce the chosen model to a balanced ROM artifact and print its Hankel singular
    values.

    Parameters
    ----------
    args
        Parsed arguments: ``case``, ``set`` (overrides), ``json``, ``order``, ``method``,
        ``algorithm``, ``model``, ``modes``, ``no_plot``, ``allow_large``.

    Returns
    -------
    int
        Exit status 0 (errors are raised; :func:`aeroctrl.cli.main` maps them to statuses).
    """
    from ..case import load_case
    from ..workflows.reduction import reduce_report

    case = load_case(args.case, args.set)
    check_size(args, case, ("beam", "linear"))
    with option_names(n_modes="--modes"):
        result = reduce_report(case, args.order, args.method, args.algorithm, args.model,
                               args.modes, figure=not args.no_plot, progress=show_progress(args))
    emit(result, args.json, text.reduce_text)
    return 0
