"""``aeroctrl bench NAME``: timing benchmarks (min/median/p99/max), ours and peers'."""

from __future__ import annotations

import argparse
import importlib
import inspect
from pathlib import Path
from typing import Any

from ..errors import CaseError
from .common import emit, json_flag, overwrite_flag, show_progress

BENCHMARKS = ("uvlm", "linear", "beam", "beam_step", "plant", "free_flight", "rom", "rom_band",
              "flutter", "mpc", "mpc_c", "scaling")
"""The benchmarks: every module of :mod:`aeroctrl.benchmarks` with a ``main(argv)`` (a test
checks the two agree). ``beam_step`` is the beam's Newton step in the GLA plant, compiled
against the Python loop (:mod:`aeroctrl.benchmarks.beam_step`); ``rom_band`` is
frequency-limited balancing of the GLA demo's model, low-rank against dense
(:mod:`aeroctrl.benchmarks.rom_band`); ``mpc_c`` is the exported C MPC against the generated
code of its peers (:mod:`aeroctrl.benchmarks.mpc_c`); ``scaling`` is the scaling laws of the
others (cost vs size, fitted exponents: :mod:`aeroctrl.benchmarks.scaling`)."""


def add_parser(sub: Any) -> None:
    """Add the ``bench`` subcommand.

    Parameters
    ----------
    sub
        The subparsers of the ``aeroctrl`` parser.
    """
    p = sub.add_parser("bench", help="timing benchmarks (min/median/p99/max), ours and peers'",
                       description="Run a timing benchmark (aeroctrl.benchmarks); the results "
                                   "are printed, and written only to --output.")
    p.add_argument("name", choices=BENCHMARKS, help="which benchmark ('scaling': every "
                   "benchmark's cost at several sizes and its fitted power law)")
    size = p.add_mutually_exclusive_group()
    size.add_argument("--quick", action="store_true", help="fewer steps and repeats (smoke run)")
    size.add_argument("--smoke", action="store_true",
                      help="the smallest cases, seconds (what the tests run)")
    p.add_argument("--no-peers", action="store_true", help="skip the other projects' codes")
    p.add_argument("--output", metavar="PATH", help="also write the JSON results to PATH "
                   "(checked before the run; an existing file is refused without --overwrite)")
    overwrite_flag(p)
    json_flag(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the benchmark ``args.name`` and print its table or JSON.

    Parameters
    ----------
    args
        The parsed options (``name``, ``quick``, ``smoke``, ``no_peers``, ``output``,
        ``overwrite``, ``json``).

    Returns
    -------
    int
        The exit status (0).
    """
    from ..benchmarks.common import write_results
    from ..io import check_output, check_writable

    if args.output:
        if Path(args.output).suffix.lower() != ".json":
            raise CaseError(f"--output {args.output}: the results are JSON: give a path ending "
                            "in .json")
        out = check_output(args.output, overwrite=args.overwrite, what="results")
        check_writable(out.parent if str(out.parent) else Path("."))
    module = importlib.import_module(f"aeroctrl.benchmarks.{args.name}")
    kwargs = {}
    if args.smoke:
        if "smoke" not in inspect.signature(module.run).parameters:
            raise CaseError(f"--smoke: benchmark {args.name!r} has no smoke size; use --quick")
        kwargs["smoke"] = True
    result = module.run(quick=args.quick, peers=not args.no_peers,
                        progress=show_progress(args), **kwargs)
    if args.output:
        write_results(result, Path(args.output))
    emit(result, args.json, module.format_table)
    return 0
