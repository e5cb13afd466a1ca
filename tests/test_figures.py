"""Issue 9 item 11: every demo figure has a title, labelled axes with units, the start marked on every path, and
nothing clipped at the figure's edge (titles, labels, direction arrows)."""

from __future__ import annotations

import re

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.quiver import Quiver

#: Units an axis may carry, in brackets at the end of the label ("[-]": the dimensionless chained coordinates).
UNITS = {"m", "rad", "s", "m/s", "rad/s", "-", "1/s"}
UNIT = re.compile(r"\[([^\]]+)\]")
#: (x, y) label pairs of a path in the plane.
PATH_AXES = {("x [m]", "y [m]"), ("x1 [-]", "x4 [-]")}


@pytest.fixture(scope="module")
def demo_figures(quick_demo):
    """Every Figure object the quick demo (run once per session, conftest.quick_demo) wrote through plots.save."""
    written = sorted(p.name for p in quick_demo.outdir.glob("*.png"))
    assert written == sorted(quick_demo.figures), "every PNG must go through plots.save"
    return quick_demo.figures


def _data_axes(fig):
    return [ax for ax in fig.axes if ax.get_visible() and (ax.lines or ax.collections)]


def test_demo_writes_figures(demo_figures):
    assert len(demo_figures) >= 30


def test_every_axis_has_a_unit(demo_figures):
    bad = []
    for name, fig in demo_figures.items():
        for ax in _data_axes(fig):
            for which, label in (("x", ax.get_xlabel()), ("y", ax.get_ylabel())):
                units = UNIT.findall(label)
                if not units or not set(units) <= UNITS:
                    bad.append(f"{name}: {which} label {label!r}")
    assert not bad, bad


def test_every_figure_has_a_title(demo_figures):
    untitled = [name for name, fig in demo_figures.items()
                if not (fig._suptitle is not None or any(ax.get_title() for ax in fig.axes))]
    assert not untitled


def test_start_marked_on_every_path(demo_figures):
    unmarked, paths = [], 0
    for name, fig in demo_figures.items():
        for ax in _data_axes(fig):
            if (ax.get_xlabel(), ax.get_ylabel()) in PATH_AXES:
                paths += 1
                if not any(line.get_label() == "start" for line in ax.get_lines()):
                    unmarked.append(name)
    assert paths >= 15
    assert not unmarked, unmarked


def test_nothing_clipped_at_the_edges(demo_figures):
    """Titles and axis labels lie inside the figure; direction arrows of the path points inside their axes."""
    clipped = []
    for name, fig in demo_figures.items():
        canvas = FigureCanvasAgg(fig)  # plots.save closed the figure: draw it again as saved
        canvas.draw()
        renderer = canvas.get_renderer()
        box = fig.bbox
        for ax in fig.axes:
            for text in (ax.title, ax.xaxis.label, ax.yaxis.label):
                if text.get_text():
                    ext = text.get_window_extent(renderer)
                    if ext.x0 < box.x0 - 1 or ext.x1 > box.x1 + 1 or ext.y0 < box.y0 - 1 or ext.y1 > box.y1 + 1:
                        clipped.append(f"{name}: {text.get_text()!r}")
            x0, x1 = sorted(ax.get_xlim())
            y0, y1 = sorted(ax.get_ylim())
            for q in (c for c in ax.collections if isinstance(c, Quiver)):
                tips = q.get_offsets() + np.stack([q.U, q.V], axis=-1) / q.scale
                if np.any(tips[:, 0] > x1) or np.any(tips[:, 0] < x0) or np.any(tips[:, 1] > y1) or np.any(
                        tips[:, 1] < y0):
                    clipped.append(f"{name}: arrows outside the axes")
    assert not clipped, clipped
