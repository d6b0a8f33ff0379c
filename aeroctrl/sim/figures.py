"""The standard closed-loop figure: outputs, flap deflection and rate, controller time.

matplotlib is imported when a figure is made (not at ``import aeroctrl.sim``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .runner import ClosedLoopResult


def plot_closed_loop(results: Mapping[str, ClosedLoopResult] | Sequence[ClosedLoopResult],
                     path: str | Path | None = None, outputs: Sequence[int] | None = None,
                     degrees: bool = True, title: str = "") -> Any:
    """One column of panels: each output, the command (deg), its rate (deg/s) and the
    controller time per step (us, log scale) against time, one line per run.

    Parameters
    ----------
    results
        Runs by label (or a sequence, labelled by their ``label``).
    path
        Save the figure there (PNG/PDF by suffix) when given.
    outputs
        Output indices to show (default all).
    degrees
        Show the command in degrees (inputs in rad).
    title
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib

    if path is not None:
        matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    runs = dict(results) if isinstance(results, Mapping) else {r.label: r for r in results}
    first = next(iter(runs.values()))
    outs = list(range(first.outputs.shape[1])) if outputs is None else list(outputs)
    names = list(first.output_names) or [f"y{i}" for i in range(first.outputs.shape[1])]
    rows = len(outs) + 3
    fig, axes = plt.subplots(rows, 1, figsize=(7.0, 1.9 * rows), sharex=True)
    scale = np.degrees(1.0) if degrees else 1.0
    unit = "deg" if degrees else "rad"
    for label, r in runs.items():
        for ax, i in zip(axes, outs, strict=False):
            ax.plot(r.time, r.outputs[:, i], label=label, lw=1.1)
        axes[len(outs)].plot(r.time, r.inputs * scale, lw=1.1)
        rate = np.diff(r.inputs, axis=0, prepend=r.inputs[:1] * 0) / r.dt
        axes[len(outs) + 1].plot(r.time, rate * scale, lw=1.0)
        ct = np.maximum(r.controller_time * 1e6, 1e-3)
        axes[len(outs) + 2].semilogy(r.time, ct, lw=0.6)
    for ax, i in zip(axes, outs, strict=False):
        ax.set_ylabel(names[i])
    hi = first.limits.get("u_max")
    if hi is not None and np.all(np.isfinite(hi)):
        for b in np.atleast_1d(hi):
            axes[len(outs)].axhline(b * scale, color="k", ls=":", lw=0.8)
            axes[len(outs)].axhline(-b * scale, color="k", ls=":", lw=0.8)
    axes[len(outs)].set_ylabel(f"command [{unit}]")
    axes[len(outs) + 1].set_ylabel(f"rate [{unit}/s]")
    axes[len(outs) + 2].set_ylabel("controller [us]")
    axes[len(outs) + 2].axhline(first.dt * 1e6, color="r", ls="--", lw=0.8)
    axes[-1].set_xlabel("time [s]")
    axes[0].legend(fontsize=8, loc="best")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    if path is not None:
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(path, dpi=130)
    return fig
