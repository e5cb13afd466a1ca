"""Matplotlib helpers shared by the experiments (headless: the Agg backend is forced)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np


def new_figure(nrows: int = 1, ncols: int = 1, width: float = 6.0, height: float = 4.5, **kwargs):
    """A figure with an nrows x ncols grid of axes (returned as a flat array when there are several)."""
    fig, axes = plt.subplots(nrows, ncols, figsize=(width, height), squeeze=False, **kwargs)
    flat = axes.ravel()
    return fig, (flat[0] if flat.size == 1 else flat)


def save(fig, outdir: Path, name: str) -> Path:
    """Write ``fig`` as ``outdir/name`` (PNG), close it and return the path."""
    path = Path(outdir) / name
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def mark_start(ax, x, y, **kwargs) -> None:
    """Mark the start (x, y) (scalars or one per batch member) with open circles labelled "start" (once per axes)."""
    labelled = any(line.get_label() == "start" for line in ax.get_lines())
    style = {"marker": "o", "ms": 7, "mfc": "none", "mew": 1.5, "color": "k", "ls": "none", "zorder": 4, **kwargs}
    ax.plot(np.atleast_1d(x), np.atleast_1d(y), label="_nolegend_" if labelled else "start", **style)


def plot_path(ax, states: np.ndarray, label: str | None = None, **kwargs) -> None:
    """Draw the (x, y) path of ``states`` (M, ..., n>=2) in metres with equal axis scaling and the start marked."""
    xy = np.asarray(states)[..., :2].reshape(len(states), -1, 2)
    lines = ax.plot(xy[:, :, 0], xy[:, :, 1], **kwargs)  # one line per batch member
    if label is not None:
        lines[0].set_label(label)
    mark_start(ax, xy[0, :, 0], xy[0, :, 1])
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)


def plot_time(ax, time: np.ndarray, values: np.ndarray, ylabel: str, label: str | None = None, **kwargs) -> None:
    """Plot a time history against t [s]; ``ylabel`` names the quantity with its unit, e.g. "v [m/s]"."""
    ax.plot(time, values, label=label, **kwargs)
    ax.set_xlabel("t [s]")
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
