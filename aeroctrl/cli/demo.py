"""``aeroctrl demo``: the main job end to end."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from . import text
from .common import emit, json_flag, overwrite_flag, show_progress


def add_parser(sub: Any) -> None:
    """Register the ``aeroctrl demo`` subcommand.

    Parameters
    ----------
    sub
        The subparsers action of the ``aeroctrl`` parser (from ``add_subparsers``).
    """
    p = sub.add_parser("demo", help="the main job end to end: Goland gust-load alleviation "
                       "(open loop, LQR, MPC against the nonlinear plant) with a table and a "
                       "figure; --aerofoil: UVLM loads against Theodorsen, Wagner and Garrick",
                       description="Run the demonstration.")
    p.add_argument("--out", default="demo_output", help="directory for figures and results JSON "
                   "(created; existing demo files in it are refused without --overwrite)")
    p.add_argument("--quick", action="store_true", help="coarser, faster version")
    p.add_argument("--aerofoil", action="store_true",
                   help="the aerofoil demo (UVLM against Theodorsen, Wagner, Garrick)")
    overwrite_flag(p)
    json_flag(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the gust-load-alleviation demo (or, with ``--aerofoil``, the aerofoil demo).

    Parameters
    ----------
    args
        Parsed arguments: ``out`` (directory), ``quick``, ``aerofoil``, ``overwrite``,
        ``json``.

    Returns
    -------
    int
        Exit status 0 (errors are raised; :func:`aeroctrl.cli.main` maps them to statuses).
    """
    from ..io import check_writable
    from ..workflows.demos import (
        AEROFOIL_DEMO_FILES,
        GLA_DEMO_FILES,
        check_demo_output,
        compile_text,
        run_aerofoil_demo,
        run_gla_demo,
    )

    out = check_demo_output(args.out, AEROFOIL_DEMO_FILES if args.aerofoil else GLA_DEMO_FILES,
                            args.overwrite)
    check_writable(out)
    if args.aerofoil:
        result = run_aerofoil_demo(Path(args.out), quick=args.quick,
                                   progress=show_progress(args))
        emit(result, args.json, text.aerofoil_demo_text)
    else:
        result = run_gla_demo(Path(args.out), quick=args.quick, progress=show_progress(args))
        emit(result, args.json, lambda r: f"{text.gla_demo_text(r)}\n{compile_text(r)}")
    return 0
