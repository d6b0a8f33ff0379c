"""``aeroctrl gust CASE --controller SPEC``: gust-load alleviation runs."""

from __future__ import annotations

import argparse
from typing import Any

from . import text
from .common import case_parser, check_size, emit, native_stdout_silenced


def add_parser(sub: Any) -> None:
    """Register the ``aeroctrl gust`` subcommand.

    Parameters
    ----------
    sub
        The subparsers action of the ``aeroctrl`` parser (from ``add_subparsers``).
    """
    p = case_parser(sub, "gust", "gust-load alleviation: open and closed loop of a controller "
                    "spec on a '1 - cos' gust (peak root strains, flap use, controller time)")
    p.add_argument("--controller", required=True, metavar="SPEC",
                   help="controller specification, e.g. controllers/goland_gla_mpc.toml")
    p.add_argument("--plant", choices=("nonlinear", "linear", "rom"), default="nonlinear",
                   help="plant of the runs (default nonlinear)")
    p.add_argument("--gust-length", type=float, default=None, metavar="L",
                   help="gust length (m); default the case's gust.length")
    p.add_argument("--u-design", type=float, default=None, metavar="U",
                   help="design gust velocity (m/s); default the case's gust.amplitude")
    p.add_argument("--duration", type=float, default=0.9, help="simulated time (s, default 0.9)")
    p.add_argument("--coupling", choices=("strong", "staggered"), default="strong",
                   help="nonlinear plant: converged (strong, default) or staggered (thesis eq "
                   "4.17, for comparison)")
    p.add_argument("--lqr", action="store_true",
                   help="also run the saturated LQR with the spec's weights and limits")
    p.add_argument("--rebuild", action="store_true",
                   help="rebuild the full-order model and the ROM even if their artifacts exist")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Fly the case's '1 - cos' gust open and closed loop and print the results.

    Parameters
    ----------
    args
        Parsed arguments: ``case``, ``set`` (overrides), ``json``, ``controller`` (spec path),
        ``plant``, ``gust_length`` (m), ``u_design`` (m/s), ``duration`` (s), ``lqr``,
        ``rebuild``, ``allow_large``.

    Returns
    -------
    int
        Exit status 0 (errors are raised; :func:`aeroctrl.cli.main` maps them to statuses).
    """
    import math

    from ..case import read_toml
    from ..control.spec import load_controller_spec
    from ..errors import CaseError
    from ..workflows.gla import GlaSettings, check_spec, gust_case, gust_run

    case = gust_case(args.case, args.gust_length, args.u_design, args.set)
    read_toml(args.controller, "controller specification")  # size, type, encoding, nesting
    spec = load_controller_spec(args.controller)
    if not (args.duration > 0 and math.isfinite(args.duration)):
        raise CaseError(f"--duration = {args.duration}: must be a positive number (s)")
    steps = int(round(args.duration / case.aero.time_step)) + 1
    check_size(args, case, ("beam", "linear") + (("nonlinear",) if args.plant == "nonlinear"
                                                  else ()), steps=steps)
    check_spec(case, spec)
    settings = GlaSettings(duration=args.duration, coupling=args.coupling)
    try:
        with native_stdout_silenced():
            result = gust_run(case, spec, args.plant, settings=settings, with_lqr=args.lqr,
                              rebuild=args.rebuild)
    except RuntimeError as exc:  # CasADi reports a plugin that fails on the problem this way
        if spec.mpc.get("backend") != "casadi":
            raise
        solver = spec.backend_options.get("solver", "qpoases")
        first = next((line.strip() for line in str(exc).splitlines() if line.strip()), "")
        raise CaseError(f"{spec.source}: mpc.options.solver = {solver!r}: CasADi's solver "
                        f"failed on this problem ({first[:200]}); choose another solver, e.g. "
                        "qpoases or daqp") from None
    emit(result, args.json, text.gust_text)
    return 0
