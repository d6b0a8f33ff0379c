"""``aeroctrl flutter CASE --speeds A:B:S``: flutter speed and frequency."""

from __future__ import annotations

import argparse
from typing import Any

from . import text
from .common import case_parser, check_size, emit, option_names, overwrite_flag, show_progress


def add_parser(sub: Any) -> None:
    """Register the ``aeroctrl flutter`` subcommand.

    Parameters
    ----------
    sub
        The subparsers action of the ``aeroctrl`` parser (from ``add_subparsers``).
    """
    p = case_parser(sub, "flutter", "flutter speed and frequency by a speed sweep at the case's "
                    "density, with a root-locus figure")
    p.add_argument("--speeds", required=True, metavar="A:B:S",
                   help="speeds A to B in steps of S (m/s), e.g. 80:180:5, or a list 80,90,100")
    p.add_argument("--rom", type=int, default=None, metavar="R",
                   help="reduce the modal aerodynamics to R balanced states first")
    p.add_argument("--modes", type=int, default=4, help="structural modes (default 4)")
    p.add_argument("--method", choices=("auto", "sparse", "dense"), default="auto",
                   help="eigen-solves: shift-and-invert (sparse), all eigenvalues (dense) or "
                   "by size (auto)")
    p.add_argument("--no-refine", action="store_true",
                   help="linear interpolation of the crossings only (no regula-falsi refinement)")
    p.add_argument("--converge", nargs="?", type=float, const=1.5, default=None,
                   metavar="FACTOR", help="also sweep a lattice FACTOR (default 1.5) times finer "
                   "in the chordwise and spanwise panels and report the change of the flutter and "
                   "divergence speeds (coarse lattices under-predict flutter)")
    p.add_argument("--threshold", type=float, default=0.01, metavar="FRACTION",
                   help="relative change on the finer lattice above which --converge warns "
                   "(default 0.01)")
    p.add_argument("--static-check", action="store_true",
                   help="cross-check a divergence point in the range with the nonlinear static "
                   "aeroelastic solver")
    p.add_argument("--no-symmetry", action="store_true",
                   help="do not split a mirrored wing into its symmetric and antisymmetric halves")
    p.add_argument("--figure", metavar="PATH", help="root-locus figure, its format from the "
                   "suffix (.png, .pdf, .svg...; checked before the sweep); an existing file is "
                   "refused without --overwrite (default: the cache's "
                   "flutter_<case slug>_<key>.png, replaced freely)")
    p.add_argument("--no-plot", action="store_true", help="do not write the figure")
    overwrite_flag(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Sweep the speeds, print the flutter point and write the root-locus figure.

    Parameters
    ----------
    args
        Parsed arguments: ``case``, ``set`` (overrides), ``json``, ``speeds`` (``A:B:S`` or a list,
        m/s), ``rom``, ``modes``, ``method``, ``no_refine``, ``converge``, ``threshold``,
        ``static_check``, ``no_symmetry``, ``figure``, ``no_plot``, ``overwrite``,
        ``allow_large``.

    Returns
    -------
    int
        Exit status 0 (errors are raised; :func:`aeroctrl.cli.main` maps them to statuses).
    """
    from ..analysis.flutter import parse_speeds
    from ..case import load_case
    from ..errors import CaseError
    from ..io import artifact_key, cache_file, check_output, check_writable, safe_name
    from ..plotting import figure_formats
    from ..workflows.flutter import flutter_report

    case = load_case(args.case, args.set)
    try:
        speeds = parse_speeds(args.speeds)
    except ValueError as exc:
        raise CaseError(str(exc)) from None
    check_speeds(args.speeds, speeds)
    if not args.threshold > 0:
        raise CaseError(f"--threshold = {args.threshold}: must be positive")
    check_size(args, case, ("beam", "linear"))
    if args.converge is not None:
        from ..workflows.flutter import finer_case

        if not 1.0 < args.converge < 100.0:
            raise CaseError(f"--converge = {args.converge}: the refinement factor must exceed 1 "
                            "(and be below 100)")
        check_size(args, finer_case(case, args.converge), ("beam", "linear"))
    figure = None
    if args.no_plot:
        pass
    elif args.figure:
        figure = check_output(args.figure, overwrite=args.overwrite, what="figure",
                              suffixes=figure_formats())
    else:
        key = artifact_key("flutter", case.digest(), args.rom, args.modes)
        rom = "" if args.rom is None else f"_rom{args.rom}"
        figure = cache_file(f"flutter_{safe_name(case.name)}{rom}_{key}.png")
        check_writable(figure.parent)
    with option_names(n_modes="--modes"):
        result = flutter_report(case, speeds, args.modes, args.rom, args.method,
                                not args.no_refine, figure, show_progress(args),
                                symmetry=not args.no_symmetry, converge=args.converge,
                                threshold=args.threshold, static_check=args.static_check)
    emit(result, args.json, text.flutter_text)
    return 0


def check_speeds(text: str, speeds: Any) -> None:
    """Refuse sweep speeds outside the range a case's ``flight.velocity`` allows
    (:data:`aeroctrl.case.sections.FLIGHT_FIELDS`): every speed of the sweep is a flight
    condition of the case.

    Parameters
    ----------
    text
        The ``--speeds`` argument, for the message.
    speeds
        ``(n,)`` the speeds it gives (m/s).

    Raises
    ------
    CaseError
        One line naming ``--speeds``, the first speed out of range and the range.
    """
    from ..case.sections import FLIGHT_FIELDS
    from ..errors import CaseError

    f = FLIGHT_FIELDS["velocity"]
    for v in speeds:
        if not f.low <= v <= f.high:
            raise CaseError(f"--speeds {text!r}: speed {v:.6g} m/s: every speed must lie in "
                            f"[{f.low:g}, {f.high:g}] m/s (the range of flight.velocity)")
