"""``aeroctrl export-controller CASE --controller SPEC --c OUTDIR``: the designed MPC as
library-free C99 (:mod:`aeroctrl.control.codegen`)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from .common import case_parser, check_size, emit, overwrite_flag


def add_parser(sub: Any) -> None:
    """Register the ``aeroctrl export-controller`` subcommand.

    Parameters
    ----------
    sub
        The subparsers action of the ``aeroctrl`` parser (from ``add_subparsers``).
    """
    p = case_parser(sub, "export-controller", "export the MPC of a controller spec, designed on "
                    "the case's balanced ROM, as a library-free C99 .h/.c pair")
    p.add_argument("--controller", required=True, metavar="SPEC",
                   help="controller specification, e.g. controllers/goland_gla_mpc.toml")
    p.add_argument("--c", required=True, metavar="OUTDIR", dest="outdir",
                   help="directory of the generated NAME.h and NAME.c")
    p.add_argument("--name", default="aeroctrl_mpc",
                   help="C prefix of every symbol and of the file names (default aeroctrl_mpc)")
    p.add_argument("--precision", choices=("double", "float"), default="double",
                   help="C floating-point type (default double)")
    p.add_argument("--max-iterations", type=int, default=None, metavar="N",
                   help="active-set iteration cap per attempt (default 4 (nv + nc))")
    overwrite_flag(p)
    p.set_defaults(func=run)


def export_text(r: dict[str, Any]) -> str:
    """The text of an export result.

    Parameters
    ----------
    r
        The result of :func:`run`.
    """
    s, mem = r["sizes"], r["memory"]
    return "\n".join([
        f"{r['controller']}: MPC on the {s['nx']}-state ROM of {r['case']}, H = {s['horizon']}, "
        f"estimator {r['estimator']}, {r['precision']}",
        f"  wrote {r['header']}", f"  wrote {r['source']}",
        f"  QP: {s['nv']} variables, {s['nc']} constraint rows, at most {s['max_iterations']} "
        "iterations per attempt (warm, then cold)",
        f"  static memory: {mem['constants']} bytes of constants, {mem['work']} bytes of work"])


def run(args: argparse.Namespace) -> int:
    """Design the spec's MPC on the case's ROM and write its C code.

    Parameters
    ----------
    args
        Parsed arguments: ``case``, ``set``, ``json``, ``controller``, ``outdir``, ``name``,
        ``precision``, ``max_iterations``, ``overwrite``, ``allow_large``.

    Returns
    -------
    int
        Exit status 0 (errors are raised; :func:`aeroctrl.cli.main` maps them to statuses).
    """
    from ..control.codegen.export import check_name
    from ..control.mpc import MPC
    from ..control.spec import build_controller, load_controller_spec
    from ..errors import CaseError
    from ..io import check_output
    from ..workflows.gla import check_spec, gust_case, spec_models

    if args.max_iterations is not None and args.max_iterations < 1:
        raise CaseError(f"--max-iterations = {args.max_iterations}: must be a positive integer")
    spec = load_controller_spec(args.controller)
    if spec.kind == "lqr":
        raise CaseError(f"{args.controller}: an LQR spec; export-controller exports an MPC "
                        "(kind = \"mpc\")")
    try:
        check_name(args.name)
    except ValueError as exc:
        raise CaseError(f"--{exc}") from None
    for suffix in (".h", ".c"):
        check_output(Path(args.outdir) / f"{args.name}{suffix}",
                     overwrite=getattr(args, "overwrite", False), what="generated C file")
    case = gust_case(args.case, None, None, args.set)
    check_size(args, case, ("beam", "linear"))
    check_spec(case, spec)
    rom = spec_models(case, spec)[1]
    law = build_controller(spec, rom.model)
    if not isinstance(law, MPC):  # pragma: no cover - kind checked above
        raise CaseError(f"{args.controller}: not an MPC spec")
    try:
        exp = law.to_c(args.outdir, name=args.name, precision=args.precision,
                       max_iterations=args.max_iterations)
    except (ValueError, TypeError) as exc:
        raise CaseError(f"export-controller: {exc}") from None
    result = {"case": case.name, "controller": spec.name, "header": str(exp.header),
              "source": str(exp.source), "name": exp.name, "precision": exp.precision,
              "estimator": exp.estimator, "sizes": exp.sizes, "memory": exp.memory}
    emit(result, args.json, export_text)
    return 0
