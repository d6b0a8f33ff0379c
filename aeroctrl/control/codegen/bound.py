"""Bounded solve time of an exported controller: what is proven and what is measured.

Proven, by the structure of the generated code (``controller.c.in``), for any measurement:

* **bounded work**: one step runs at most two attempts (warm-started, then cold) of at most
  ``cap`` dual active-set iterations; each iteration is one LDL' solve of the working set
  (``<= nv`` rows, ``O(nv^2)``), one Gram-matrix product (``O(nc nv)``) and at most ``nv``
  factor updates (``O(nv^2)`` each), so the time of a step is bounded by a constant of the
  design, whatever the state;
* **hard bounds always**: every command, solved or fallen back (shifted plan, LQR), is limited
  to the hard rate and input bounds before it leaves ``step`` and is finite;
* **exactness when the cap is not reached**: a solve ends as ``SOLVED`` only on the KKT
  certificate (multipliers non-negative, every constraint within the primal tolerance), and
  the iteration is deterministic, so a run in which no step needs more than ``cap``
  iterations gives *bit-identical* commands with and without the cap. A step that does reach
  it is flagged at run time (status ``MAX_ITERATIONS``, the fallback named).

Measured, by :func:`iteration_study`: the largest iteration count of the design over
closed-loop gust runs (the controller's own model as the plant, its C code in the loop); the
cap chosen from the design runs with a margin; and held-out runs (other gust lengths and
amplitudes) flown with the cap, whose commands are compared with the uncapped ones. No bound
on the number of active-set iterations as a function of the problem size is claimed: the dual
active-set method terminates finitely, but its worst case over all states is combinatorial.
A state outside what the runs covered may need more iterations than the cap; the step then
falls back (flagged), within the hard bounds, and the closed loop is no longer the exact one.

What this does and does not give:

* the iteration count: **measured**, not proven. The cap is a measured worst case times a
  margin; what is proven is that a step which reaches it falls back (flagged) within the hard
  bounds, and that runs which stay under it are exact. This is the "cap with a certified
  fallback" form of the bound; no a-priori iteration bound is claimed;
* the time of a step: the bounded work above is a bound in operations (``2 cap`` iterations of
  ``O(nv^2 + nc nv)``), not in microseconds. Measured at H = 60 (``mpc_c`` benchmark,
  ``studies/benchmarks/results/mpc_c_tail.json``): a step costs about 5 us per iteration at its
  fastest, so the steps with 4 or more iterations exceed 30 us whatever the load, and the p99
  of a gust run with a saturated stretch is set by the iteration count; preemption on a
  loaded machine adds the millisecond outliers (p99.9, max);
* the float32 build: its first move differs from the float64 one by the rounding of the data
  and of the solve, amplified by the conditioning of the working set, and by its looser primal
  tolerance (``1e-3``); no bound is proven.
  :func:`float32_tolerance` measures one per command row on design loops (10 x the largest
  difference, floored at 4 float32 spacings of the row's largest command) and checks it on
  held-out loops.

Use::

    exp = export_c(mpc, tmp)                       # default cap 4 (nv + nc) per attempt
    nat = NativeController(exp, compile_shared(exp))
    r = iteration_study(nat, mpc.model, design_gusts, held_out_gusts)
    export_c(mpc, "out/", max_iterations=r["cap"])   # the deployed pair with the measured cap

Measured (``studies/results/codegen_bound.json``, thesis-size Goland ROM, GLA design): worst
9-20 iterations at H = 10-100, cap 18-40, no held-out step at the cap.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np


@dataclass(frozen=True)
class LoopRecord:
    """One closed loop of an exported controller.

    Attributes
    ----------
    commands
        ``(steps, nu)`` commands.
    iterations
        ``(steps,)`` active-set iterations per step (both attempts).
    status, fallback
        ``(steps,)`` the C status and fallback codes.
    active
        ``(steps,)`` constraint rows in the optimal working set.
    shadow
        ``(steps, nu)`` commands of a shadow controller stepped with the same measurements
        (``None``: none flown).
    """

    commands: np.ndarray
    iterations: np.ndarray
    status: np.ndarray
    fallback: np.ndarray
    active: np.ndarray
    shadow: np.ndarray | None = None


def one_minus_cos(steps: int, length: int, amplitude: float, start: int = 0) -> np.ndarray:
    """A discrete '1 - cos' gust: ``(steps,)`` samples, ``length`` samples long.

    Parameters
    ----------
    steps
        Samples of the series.
    length
        Gust length in samples (>= 1).
    amplitude
        Peak value (the model's gust input units).
    start
        First sample of the gust.
    """
    k = np.arange(steps) - start
    inside = (k >= 0) & (k < length)
    return np.where(inside, 0.5 * amplitude * (1 - np.cos(2 * np.pi * k / length)), 0.0)


def closed_loop(native: Any, model: Any, gust: np.ndarray, x0: np.ndarray | None = None,
                cap: int | None = None, shadow: Any = None) -> LoopRecord:
    """The exported controller closing the loop on a linear model.

    Parameters
    ----------
    native
        A :class:`~aeroctrl.control.codegen.native.NativeController`.
    model
        The plant: anything with ``A, B, Bw, C, D, Dw, n`` (the MPC's
        :class:`~aeroctrl.control.model.ControlModel`).
    gust
        ``(steps,)`` the single disturbance input per sample.
    x0
        Initial state (default zero).
    cap
        Iteration cap per attempt (``None``: the exported one).
    shadow
        Another compiled export of the same controller (e.g. its float32 build), stepped with
        the same measurements and previews so that both see the same states; its commands
        are recorded, not applied.
    """
    s = native.export.sizes
    native.set_max_iterations(0 if cap is None else int(cap))
    native.init()
    if shadow is not None:
        shadow.init()
    x = np.zeros(model.n) if x0 is None else np.array(x0, float)
    u_prev = np.zeros(model.m)
    w = np.asarray(gust, float)
    h, state_fb = s["horizon"], s["nmeas"] == model.n and native.export.estimator in (
        "state", "prediction_enhancement")
    preview = bool(native.export.extra.get("preview", False))
    pad = np.concatenate([w, np.zeros(h)])
    cmds, its, st, fb, act, sh = [], [], [], [], [], []
    for k in range(w.size):
        w_prev = pad[k - 1:k] if k else np.zeros(1)
        meas = x if state_fb else model.C @ x + model.D @ u_prev + model.Dw @ w_prev
        pv = pad[k:k + h, None] if preview else pad[k:k + 1, None]
        u = native.step(meas, pv)
        if shadow is not None:
            sh.append(np.array(shadow.step(meas, pv), float))
        cmds.append(u)
        its.append(native.iterations)
        st.append(native.status)
        fb.append(native.fallback)
        act.append(native.active)
        x = model.A @ x + model.B @ u + model.Bw @ pad[k:k + 1]
        u_prev = u
    native.set_max_iterations(0)
    return LoopRecord(np.array(cmds), np.array(its), np.array(st), np.array(fb),
                      np.array(act), np.array(sh) if shadow is not None else None)


def on_hard_bound(native: Any, commands: np.ndarray, rtol: float = 1e-9) -> np.ndarray:
    """``(steps,)`` whether a command is on a hard input or rate bound of the export.

    Parameters
    ----------
    native
        The compiled export (its ``export.extra`` bounds).
    commands
        ``(steps, nu)`` commands of a run from rest.
    rtol
        Relative closeness to the bound.
    """
    ex = native.export.extra
    lo, hi = np.array(ex["u_min"]), np.array(ex["u_max"])
    on = np.zeros(len(commands), bool)
    with np.errstate(invalid="ignore"):
        on |= np.any(commands >= hi * (1 - rtol), axis=1) & np.all(np.isfinite(hi))
        on |= np.any(commands <= lo * (1 - rtol), axis=1) & np.all(np.isfinite(lo))
    if ex.get("du_max") is not None:
        du = np.abs(np.diff(commands, axis=0, prepend=np.zeros((1, commands.shape[1]))))
        on |= np.any(du >= np.array(ex["du_max"]) * (1 - rtol), axis=1)
    return on


FLOAT32_MARGIN = 10.0
"""Margin of the float32 tolerance over the largest difference measured on the design loops."""
FLOAT32_ULPS = 4.0
"""Floor of the float32 tolerance: this many float32 spacings of the row's largest command."""


def float32_tolerance(native: Any, single: Any, model: Any, design: Sequence[np.ndarray],
                      held_out: Sequence[np.ndarray], margin: float = FLOAT32_MARGIN,
                      ulps: float = FLOAT32_ULPS) -> dict[str, Any]:
    """The float32 build's first-move tolerance per command row, measured and checked.

    Measured, not proven: the float32 export (constants rounded to 9 digits, float32
    arithmetic, primal tolerance ``1e-3``) is stepped along the float64 export's closed loops
    (:func:`closed_loop` with ``shadow``); per command row ``i``

        tol_i = max(margin * max_k |u32_i - u64_i| over the design loops,
                    ulps * spacing_float32(max_k |u64_i|)),

    i.e. the largest difference seen on the design gusts times ``margin`` (default 10), but
    never below a few float32 spacings of the row's largest command (the rounding of the
    command itself). The held-out gusts (not used to set it) are then flown and their largest
    difference per row compared with ``tol``. A difference comes from the float32 rounding
    of the data and of the solve, amplified by the conditioning of the active working set, and
    from the float32 build's looser primal tolerance (a plan accepted up to ``1e-3`` off an
    output bound moves the first move with it); a state whose working set is worse
    conditioned, or closer to degenerate, than any the design loops met may exceed it.

    Parameters
    ----------
    native
        The float64 (``precision="double"``) build, which flies the loops.
    single
        The float32 (``precision="float"``) build of the same controller.
    model
        The plant (the MPC's own model).
    design, held_out
        Gust series that set the tolerance, and that check it.
    margin
        Factor over the largest design difference.
    ulps
        Floor in float32 spacings of the row's largest command.

    Returns
    -------
    dict
        ``tolerance`` (per row, command units), ``design_max`` and ``held_out_max`` (per row),
        ``held_out_ratio`` (per row, held-out max / tolerance; <= 1 where it holds),
        ``within`` (every row), ``margin``, ``ulps``, ``command_scale`` (per row, largest
        |u64| over all loops).
    """
    d = [closed_loop(native, model, w, shadow=single) for w in design]
    h = [closed_loop(native, model, w, shadow=single) for w in held_out]

    def worst(runs: Sequence[LoopRecord]) -> np.ndarray:
        return np.max([np.abs(r.shadow - r.commands).max(axis=0) for r in runs], axis=0)

    d_max, h_max = worst(d), worst(h)
    scale = np.max([np.abs(r.commands).max(axis=0) for r in d + h], axis=0)
    floor = ulps * np.spacing(scale.astype(np.float32)).astype(float)
    tol = np.maximum(margin * d_max, floor)
    ratio = h_max / tol
    return {"tolerance": tol.tolist(), "design_max": d_max.tolist(),
            "held_out_max": h_max.tolist(), "held_out_ratio": ratio.tolist(),
            "within": bool(np.all(h_max <= tol)), "margin": margin, "ulps": ulps,
            "command_scale": scale.tolist()}


def _largest_difference(a: Sequence[LoopRecord], b: Sequence[LoopRecord]) -> float:
    return max(float(np.abs(x.commands - y.commands).max()) for x, y in zip(a, b, strict=True))


def iteration_study(native: Any, model: Any, design: Sequence[np.ndarray],
                    held_out: Sequence[np.ndarray], margin: float = 2.0) -> dict[str, Any]:
    """Measure the worst iteration count, choose a cap, check the capped closed loop.

    Parameters
    ----------
    native
        The compiled export.
    model
        The plant (the MPC's own model: the closed loop the design predicts).
    design
        Gust series the cap is chosen on.
    held_out
        Other gust series flown with the cap (not used to choose it).
    margin
        ``cap = ceil(margin * worst)`` with ``worst`` the largest count on ``design``.

    Returns
    -------
    dict
        ``worst_design``, ``cap``, ``worst_held_out`` (uncapped), ``steps_at_cap`` (held-out
        steps whose capped solve failed), ``max_abs_command_difference`` (capped vs uncapped
        over the held-out runs, command units), ``active_fraction`` (share of the steps whose
        plan has an active constraint, over all runs), ``hard_bounds_active`` (share of the
        steps whose command is on a hard input or rate bound), and the same difference at
        ``cap // 4`` (``undercap``), where the fallback is exercised.
    """
    exact = [closed_loop(native, model, w) for w in design]
    worst = int(max(r.iterations.max() for r in exact))
    cap = max(1, math.ceil(margin * worst))
    plain = [closed_loop(native, model, w) for w in held_out]
    capped = [closed_loop(native, model, w, cap=cap) for w in held_out]
    small = max(1, cap // 4)
    under = [closed_loop(native, model, w, cap=small) for w in held_out]
    diff = _largest_difference(plain, capped)
    diff_u = _largest_difference(plain, under)
    every = exact + plain
    its = np.concatenate([r.iterations for r in every])
    act = np.concatenate([r.active for r in every])
    hard = np.concatenate([on_hard_bound(native, r.commands) for r in every])
    return {
        "worst_design": worst, "margin": margin, "cap": cap,
        "worst_held_out": int(max(r.iterations.max() for r in plain)),
        "median_iterations": float(np.median(its)),
        "multi_iteration_fraction": float(np.mean(its > 1)),
        "active_fraction": float(np.mean(act > 0)), "max_active": int(act.max()),
        "hard_bounds_active": float(np.mean(hard)),
        "steps_at_cap": int(sum(int(np.sum(r.status != 0)) for r in capped)),
        "max_abs_command_difference": diff,
        "undercap": {"cap": small, "steps_at_cap": int(sum(int(np.sum(r.status != 0))
                                                           for r in under)),
                     "max_abs_command_difference": diff_u},
        "unsolved_uncapped": int(sum(int(np.sum(r.status != 0)) for r in every)),
        "steps": int(its.size),
    }
