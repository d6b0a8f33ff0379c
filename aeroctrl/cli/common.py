"""What every subcommand shares: the one-line-error parser, output and progress rules."""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
from collections.abc import Callable, Iterator
from typing import Any, NoReturn

from ..io import dumps_json, json_safe

EXIT_BAD_INPUT = 2
"""Exit status for bad input (case file, spec, argument)."""
EXIT_FAILURE = 1
"""Exit status for a failure of the computation (e.g. a solver that did not converge)."""


class Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line (no usage dump), exit status 2."""

    def error(self, message: str) -> NoReturn:
        """Exit with status 2 and one line ``prog: error: message (see prog --help)``.

        Parameters
        ----------
        message
            What argparse found wrong.
        """
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def emit(result: dict[str, Any], as_json: bool, text: Callable[[dict[str, Any]], str]) -> None:
    """Print ``result`` as one JSON line (``--json``) or as the command's text.

    JSON output is strict: a value that is not finite (``NaN``, ``Infinity``) is written as
    ``null``, its key is listed under ``"non_finite"`` and a note on stderr says so.

    Parameters
    ----------
    result
        The command's JSON-ready result.
    as_json
        Print JSON (numpy values converted) instead of text.
    text
        The command's text function (:mod:`aeroctrl.cli.text`).
    """
    if as_json:
        clean, replaced = json_safe(result)
        if replaced:
            clean["non_finite"] = replaced
            print(f"aeroctrl: note: {', '.join(replaced[:5])}"
                  f"{' ...' if len(replaced) > 5 else ''}: not finite, written as null",
                  file=sys.stderr)
        print(dumps_json(clean))
    else:
        print(text(result))


def show_progress(args: argparse.Namespace) -> bool:
    """Progress bars only on a terminal and never with ``--json``.

    Parameters
    ----------
    args
        Parsed arguments (their ``json`` flag, if any).
    """
    return sys.stderr.isatty() and not getattr(args, "json", False)


def case_parser(sub: Any, name: str, help_text: str) -> argparse.ArgumentParser:
    """A subcommand taking ``CASE``, repeated ``--set KEY=VALUE`` and ``--json``.

    Parameters
    ----------
    sub
        The subparsers action of the ``aeroctrl`` parser.
    name
        Subcommand name.
    help_text
        Its one-line help, also its description.
    """
    p = sub.add_parser(name, help=help_text, description=help_text)
    p.add_argument("case", metavar="CASE", help="case file (TOML), e.g. models/goland.toml")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a case key, e.g. --set aero.chordwise_panels=8 (repeatable)")
    p.add_argument("--json", action="store_true", help="print one JSON object as the last line")
    p.add_argument("--allow-large", action="store_true",
                   help="run even if the memory or time estimated from the case's sizes "
                   "exceeds the machine's (refused by default)")
    return p


def check_size(args: argparse.Namespace, case: Any, stages: tuple[str, ...],
               steps: int = 0) -> None:
    """Refuse, before anything is allocated, a case whose estimated memory or run time exceeds
    the machine's (:func:`aeroctrl.case.budget.check_budget`), unless ``--allow-large``.

    Parameters
    ----------
    args
        Parsed arguments (their ``allow_large`` flag).
    case
        The validated case.
    stages
        What the command runs (:data:`aeroctrl.case.budget.STAGES`).
    steps
        Time steps of a run (0: none).
    """
    from ..case.budget import check_budget

    check_budget(case, stages, steps, allow_large=getattr(args, "allow_large", False))


@contextlib.contextmanager
def option_names(**names: str) -> Iterator[None]:
    """Name the command-line option in a library's one-line error about the parameter it set:
    within the block, a :class:`~aeroctrl.errors.CaseError` reading ``n_modes = 9: ...`` is
    raised again as ``--modes = 9: ...`` for ``option_names(n_modes="--modes")``.

    Parameters
    ----------
    **names
        Library parameter -> the option that sets it.
    """
    from ..errors import CaseError

    try:
        yield
    except CaseError as exc:
        text = str(exc)
        for param, option in names.items():
            if text.startswith(f"{param} = "):
                raise CaseError(option + text[len(param):]) from None
        raise


@contextlib.contextmanager
def native_stdout_silenced() -> Iterator[None]:
    """Send what native libraries write to file descriptor 1 (CasADi's solver plugins print
    their matrices there when they fail) to ``/dev/null`` for the duration, so that it never
    reaches the terminal or corrupts ``--json`` output; Python's own ``sys.stdout`` is flushed
    before and after (print results after the block)."""
    try:
        fd = sys.__stdout__.fileno() if sys.__stdout__ is not None else 1
        saved = os.dup(fd)
    except (OSError, ValueError, AttributeError):  # no real stdout (embedded, captured)
        yield
        return
    sys.stdout.flush()
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, fd)
        yield
    finally:
        try:
            sys.stdout.flush()
        except ValueError:  # pragma: no cover - a closed stdout
            pass
        os.dup2(saved, fd)
        os.close(saved)
        os.close(devnull)


def overwrite_flag(p: argparse.ArgumentParser) -> None:
    """Add ``--overwrite`` (replace existing output files) to a subcommand.

    Parameters
    ----------
    p
        The subcommand's parser.
    """
    p.add_argument("--overwrite", action="store_true",
                   help="replace existing output files (refused by default)")


def json_flag(p: argparse.ArgumentParser) -> None:
    """Add ``--json`` to a subcommand without a case.

    Parameters
    ----------
    p
        The subcommand's parser.
    """
    p.add_argument("--json", action="store_true", help="print one JSON object as the last line")
