"""Figures of the gust-load alleviation studies and demo (matplotlib, Agg), written atomically."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Any


def save_figure(fig: Any, path: str | Path, dpi: int = 120) -> Path:
    """Save a matplotlib figure through a temporary file and an atomic rename (mode 644)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=path.suffix)
    os.close(fd)
    try:
        fig.savefig(tmp, dpi=dpi)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def time_histories(runs: dict[str, dict[str, Any]], path: str | Path, title: str) -> Path:
    """Root torsion and bending strains and the flap of several runs (thesis figs 6.10-6.11).

    ``runs`` maps a label to ``{"time": (N,), "outputs": (N, >=2) [torsion, bending, ...],
    "flap": (N,) rad}``.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    fig, axes = plt.subplots(3, 1, figsize=(8, 8.5), sharex=True)
    for label, r in runs.items():
        t, y = np.asarray(r["time"]), np.asarray(r["outputs"])
        axes[0].plot(t, y[:, 0], label=label)
        axes[1].plot(t, y[:, 1], label=label)
        axes[2].plot(t, np.degrees(np.asarray(r["flap"])), label=label)
    axes[0].set_ylabel("root strain (torsion) [1/m]")
    axes[1].set_ylabel("root strain (bending) [1/m]")
    axes[2].set_ylabel("flap beta [deg]")
    axes[2].set_xlabel("time [s]")
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    import textwrap

    fig.suptitle(textwrap.fill(title, 95), fontsize=9)
    fig.tight_layout()
    out = save_figure(fig, path)
    plt.close(fig)
    return out
