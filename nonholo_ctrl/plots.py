"""Matplotlib helpers shared by the experiments (headless: the Agg backend is forced)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import numpy.typing as npt

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure


def new_figure(nrows: int = 1, ncols: int = 1, width: float = 6.0, height: float = 4.5,
               **kwargs: Any) -> tuple[Figure, Any]:
    """A figure with an nrows x ncols grid of axes (returned as a flat array when there are several).

    Parameters
    ----------
    nrows, ncols : int, default 1
        Grid of axes.
    width, height : float, default 6.0, 4.5
        Figure size, inches.
    **kwargs
        Passed to :func:`matplotlib.pyplot.subplots`.

    Returns
    -------
    fig : matplotlib.figure.Figure
        The figure.
    axes : matplotlib.axes.Axes or numpy.ndarray of Axes
        One axes, or a flat array of them.
    """
    fig, axes = plt.subplots(nrows, ncols, figsize=(width, height), squeeze=False, **kwargs)
    flat = axes.ravel()
    return fig, (flat[0] if flat.size == 1 else flat)


def save(fig: Figure, outdir: str | Path, name: str) -> Path:
    """Write ``fig`` as ``outdir/name`` (PNG), close it and return the path.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.
    outdir : str or pathlib.Path
        Existing folder.
    name : str
        File name, e.g. "paths.png".

    Returns
    -------
    pathlib.Path
        The written file.
    """
    path = Path(outdir) / name
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def mark_start(ax: Axes, x: npt.ArrayLike, y: npt.ArrayLike, **kwargs: Any) -> None:
    """Mark the start (x, y) with open circles labelled "start" (once per axes).

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        The axes.
    x, y : float or array_like
        Start positions, m (scalars or one per batch member).
    **kwargs
        Line style overrides.
    """
    labelled = any(line.get_label() == "start" for line in ax.get_lines())
    style = {"marker": "o", "ms": 7, "mfc": "none", "mew": 1.5, "color": "k", "ls": "none", "zorder": 4, **kwargs}
    ax.plot(np.atleast_1d(x), np.atleast_1d(y), label="_nolegend_" if labelled else "start", **style)


def plot_path(ax: Axes, states: np.ndarray, label: str | None = None, **kwargs: Any) -> None:
    """Draw the (x, y) path of ``states`` in metres with equal axis scaling and the start marked.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        The axes.
    states : numpy.ndarray, shape (M, ..., n)
        States whose first two components are x, y (n >= 2); one line per batch member.
    label : str, optional
        Legend label of the first line.
    **kwargs
        Passed to ``ax.plot``.
    """
    xy = np.asarray(states)[..., :2].reshape(len(states), -1, 2)
    lines = ax.plot(xy[:, :, 0], xy[:, :, 1], **kwargs)  # one line per batch member
    if label is not None:
        lines[0].set_label(label)
    mark_start(ax, xy[0, :, 0], xy[0, :, 1])
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)


def plot_time(ax: Axes, time: np.ndarray, values: np.ndarray, ylabel: str, label: str | None = None,
              **kwargs: Any) -> None:
    """Plot a time history against t [s].

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        The axes.
    time : numpy.ndarray, shape (M,)
        Times, s.
    values : numpy.ndarray, shape (M, ...)
        The quantity.
    ylabel : str
        The quantity with its unit, e.g. "v [m/s]".
    label : str, optional
        Legend label.
    **kwargs
        Passed to ``ax.plot``.
    """
    ax.plot(time, values, label=label, **kwargs)
    ax.set_xlabel("t [s]")
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
