"""``aeroctrl build CASE``: the full-order linear model as an artifact."""

from __future__ import annotations

import argparse
from typing import Any

from . import text
from .common import case_parser, check_size, emit, option_names, show_progress


def add_parser(sub: Any) -> None:
    """Register the ``aeroctrl build`` subcommand.

    Parameters
    ----------
    sub
        The subparsers action of the ``aeroctrl`` parser (from ``add_subparsers``).
    """
    p = case_parser(sub, "build", "full-order linear aeroelastic model (flap and gust inputs, "
                    "root strain outputs) -> artifact, loaded instead of rebuilt when unchanged")
    p.add_argument("--model", choices=("physical", "modal"), default="physical",
                   help="physical: monolithic model in beam DOFs (route b, default); modal: "
                   "modal aerodynamics + modal beam (route a)")
    p.add_argument("--modes", type=int, default=4, help="structural modes (default 4)")
    p.add_argument("--rebuild", action="store_true", help="rebuild even if the artifact exists")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Build (or load) the full-order linear model artifact and print its summary.

    Parameters
    ----------
    args
        Parsed arguments: ``case``, ``set`` (overrides), ``json``, ``model`` (``physical`` or
        ``modal``), ``modes``, ``rebuild``, ``allow_large``.

    Returns
    -------
    int
        Exit status 0 (errors are raised; :func:`aeroctrl.cli.main` maps them to statuses).
    """
    from ..case import load_case
    from ..workflows.models import build_report

    case = load_case(args.case, args.set)
    check_size(args, case, ("beam", "linear"))
    with option_names(n_modes="--modes"):
        result = build_report(case, args.model, args.modes, args.rebuild, show_progress(args))
    emit(result, args.json, text.build_text)
    return 0
