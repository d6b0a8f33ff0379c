"""``aeroctrl static CASE``: static aeroelastic equilibrium, or the level-flight trim of a
free-flying case (``beam.boundary = "free_flying"``; with gravity, ``flight.gravity_acceleration``,
whatever ``flight.gravity`` says): JSON keys ``alpha_deg``,
``elevator_deg``, ``thrust_N``, ``tip_deflection`` (m), ``iterations`` and more
(:func:`aeroctrl.coupling.trim.trim_summary`)."""

from __future__ import annotations

import argparse
from typing import Any

from . import text
from .common import case_parser, check_size, emit, show_progress


def add_parser(sub: Any) -> None:
    """Register the ``aeroctrl static`` subcommand.

    Parameters
    ----------
    sub
        The subparsers action of the ``aeroctrl`` parser (from ``add_subparsers``).
    """
    p = case_parser(sub, "static", "static aeroelastic equilibrium (tip displacement, twist, "
                    "root loads); a free-flying case: its level-flight trim (alpha, elevator, "
                    "thrust, tip deflection)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Solve the static aeroelastic equilibrium and print its summary.

    Parameters
    ----------
    args
        Parsed arguments: ``case``, ``set`` (overrides), ``json``, ``allow_large``.

    Returns
    -------
    int
        Exit status 0 (errors are raised; :func:`aeroctrl.cli.main` maps them to statuses).
    """
    from ..case import load_case
    from ..workflows.reports import static_report

    case = load_case(args.case, args.set)
    check_size(args, case, ("beam", "nonlinear"))
    if case.beam is not None and case.beam.boundary == "free_flying":
        from ..coupling.model import build_aeroelastic
        from ..coupling.trim import solve_trim, trim_summary

        system = build_aeroelastic(case, gravity=True)  # a trim balances the weight
        emit(trim_summary(system, solve_trim(system)), args.json, trim_text)
        return 0
    result = static_report(case, progress=show_progress(args))
    emit(result, args.json, text.static_text)
    return 0


def trim_text(r: dict[str, Any]) -> str:
    """The text of a level-flight trim.

    Parameters
    ----------
    r
        The result of :func:`aeroctrl.coupling.trim.trim_summary`.
    """
    res = r["resultant"]
    return "\n".join([
        f"level-flight trim of {r['case']} at {r['velocity']:g} m/s, rho = {r['density']:g} "
        "kg/m^3:",
        f"  alpha (= pitch attitude): {r['alpha_deg']:+.4f} deg",
        f"  elevator ({', '.join(r['elevator_surfaces'])}): {r['elevator_deg']:+.4f} deg "
        "(trailing edge down)",
        f"  thrust: {r['thrust_N']:.4g} N (forward)",
        f"  weight {r['weight_N']:.5g} N, lift {r['lift_N']:.5g} N, drag {r['drag_N']:.4g} N",
        f"  tip deflection: {r['tip_deflection']:+.4f} m (z_A, elastic)",
        "  resultant on the body [N; N m, A]: "
        + ", ".join(f"{v:+.2e}" for v in res["force"] + res["moment"]),
        f"  Newton iterations: {r['iterations']} (final measure {r['final_measure']:.2e})",
    ])
