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


def plot_path(ax, states: np.ndarray, label: str | None = None, **kwargs) -> None:
    """Draw the (x, y) path of ``states`` (M, ..., n>=2) with equal axis scaling, start and end marked."""
    xy = np.asarray(states)[..., :2].reshape(len(states), -1, 2)
    lines = ax.plot(xy[:, :, 0], xy[:, :, 1], **kwargs)  # one line per batch member
    if label is not None:
        lines[0].set_label(label)
    ax.plot(xy[0, :, 0], xy[0, :, 1], "o", ms=3, color="k", ls="none")
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)


def plot_time(ax, time: np.ndarray, values: np.ndarray, ylabel: str, label: str | None = None, **kwargs) -> None:
    """Plot a time history with a labelled, gridded axis."""
    ax.plot(time, values, label=label, **kwargs)
    ax.set_xlabel("t")
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
