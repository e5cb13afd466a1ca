"""Campaign figures: convergence time against the swept parameters, and the starts that did not converge."""

from __future__ import annotations

import io
import itertools
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
from matplotlib.figure import Figure

from nonholo_ctrl.campaign.definition import CampaignSpec
from nonholo_ctrl.campaign.store import write_atomic


def swept_axes(spec: CampaignSpec) -> list[str]:
    """The grid axes with more than one value.

    Parameters
    ----------
    spec : CampaignSpec
        The spec whose ``grid`` is read.

    Returns
    -------
    list of str
        In grid order.
    """
    return [a for a in spec.axes() if len(spec.grid[a]) > 1]


def _figure(nrows: int, ncols: int, width: float, height: float) -> tuple[Figure, np.ndarray]:
    """A figure (matplotlib's object API: no pyplot state, any backend) and its axes, flattened."""
    fig = Figure(figsize=(width, height), layout="constrained")
    return fig, fig.subplots(nrows, ncols, squeeze=False).ravel()


def _save(fig, outdir: Path, name: str) -> Path:
    """Write ``fig`` as PNG ``outdir/name`` atomically (no partial file on a full disk: a WriteError)."""
    path = Path(outdir) / name
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=110)
    write_atomic(path, buffer.getvalue())
    return path


def _label(value) -> str:
    return f"{value:g}" if isinstance(value, (int, float)) else str(value)


def convergence_figure(spec: CampaignSpec, summary: pa.Table, outdir: Path) -> Path | None:
    """Draw ``convergence.png``: the median settling time t50 and the fraction converged against the swept axes.

    One panel per combination of the swept axes not plotted: a line against one axis, a heat map over two
    (``spec.figure_axes`` or the first two swept axes).

    Parameters
    ----------
    spec : CampaignSpec
        The spec (its swept axes and ``figure_axes``).
    summary : pyarrow.Table
        The per-cell summary.
    outdir : Path
        The folder to write into.

    Returns
    -------
    Path or None
        The file; None if nothing is swept.

    Raises
    ------
    WriteError
        If the file cannot be written.
    """
    swept = swept_axes(spec)
    axes = list(spec.figure_axes) or swept[:2]
    axes = [a for a in axes if a in swept][:2] or swept[:2]
    if not axes:
        return None
    shape = [len(spec.grid[a]) for a in spec.axes()]
    pos = [spec.axes().index(a) for a in axes]
    facets = [a for a in swept if a not in axes]
    t50 = np.asarray(summary.column("t50").to_numpy(), dtype=float).reshape(shape)
    frac = np.asarray(summary.column("fraction_converged").to_numpy(), dtype=float).reshape(shape)
    # axes order: plotted axes first, facet axes next, unswept (length 1) last
    rest = [i for i in range(len(shape)) if i not in pos]
    t50 = np.transpose(t50, pos + rest).reshape([shape[i] for i in pos] + [-1])
    frac = np.transpose(frac, pos + rest).reshape([shape[i] for i in pos] + [-1])
    combos = list(itertools.product(*(spec.grid[a] for a in facets))) or [()]
    ncols = min(len(combos), 3)
    nrows = -(-len(combos) // ncols)
    fig, panels = _figure(nrows, ncols, 4.6 * ncols, 3.8 * nrows)
    finite = t50[np.isfinite(t50)]
    vmin, vmax = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
    labels = [[_label(v) for v in spec.grid[a]] for a in axes]
    image = None
    for f, combo in enumerate(combos):
        ax = panels[f]
        title = ", ".join(f"{a} = {_label(v)}" for a, v in zip(facets, combo, strict=True))
        if len(axes) == 1:
            x = np.arange(len(labels[0]))
            ax.plot(x, np.where(np.isfinite(t50[:, f]), t50[:, f], np.nan), "o-", label="t50 [s]")
            ax.set_xticks(x, labels[0])
            ax.set_xlabel(axes[0])
            ax.set_ylabel("t50 [s] (gap: not reached)")
            ax.grid(True, alpha=0.3)
            twin = ax.twinx()
            twin.plot(x, frac[:, f], "s--", color="C1")
            twin.set_ylabel("fraction converged [-]", color="C1")
            twin.set_ylim(-0.05, 1.05)
        else:
            data = np.where(np.isfinite(t50[:, :, f]), t50[:, :, f], np.nan)
            image = ax.imshow(data, origin="lower", aspect="auto", cmap="viridis", vmin=vmin, vmax=vmax)
            for i in range(data.shape[0]):
                for j in range(data.shape[1]):
                    ax.text(j, i, f"{frac[i, j, f]:.0%}", ha="center", va="center", fontsize=8,
                            color="w" if np.isfinite(data[i, j]) else "k")
            ax.set_yticks(range(len(labels[0])), labels[0])
            ax.set_xticks(range(len(labels[1])), labels[1])
            ax.set_ylabel(axes[0])
            ax.set_xlabel(axes[1])
        ax.set_title(title or spec.name, fontsize=9)
    for ax in panels[len(combos):]:
        ax.set_visible(False)
    if image is not None:
        fig.colorbar(image, ax=list(panels[: len(combos)]), label="t50 [s] (blank: under 50 % converged)")
        fig.suptitle(f"{spec.name}: median settling time (colour) and fraction converged (text)")
    return _save(fig, outdir, "convergence.png")


def nonconverged_figure(spec: CampaignSpec, results: pa.Table, summary: pa.Table, outdir: Path) -> Path:
    """Draw ``non_converged.png``: every start in the plane of its first two states ((x, y) for carts), coloured by the
    fraction of grid cells from which it did not converge (grey: converged in every cell), with its initial heading
    as a short line.

    Only the cells where some but not all starts converged count (the others say nothing about where); all if there
    are none.

    Parameters
    ----------
    spec : CampaignSpec
        The spec (the plant's state names label the axes).
    results : pyarrow.Table
        Every start's row: its ``cell``, ``start``, ``q0_*`` columns and ``converged``.
    summary : pyarrow.Table
        The per-cell summary (its ``fraction_converged`` picks the cells that count).
    outdir : Path
        Where ``non_converged.png`` goes.

    Returns
    -------
    Path
        The file.

    Raises
    ------
    WriteError
        If the file cannot be written.
    """
    frac_cell = np.asarray(summary.column("fraction_converged").to_numpy(), dtype=float)
    mixed = np.flatnonzero((frac_cell > 0.0) & (frac_cell < 1.0))
    if mixed.size:
        results = results.filter(pc.is_in(results.column("cell"), value_set=pa.array(mixed)))
    which = f"{mixed.size} cells with 0-100 % converged" if mixed.size else "all cells"
    cols = {n: results.column(n).to_numpy(zero_copy_only=False) for n in ("start", "converged", "in_domain")}
    start_cols = [n for n in results.column_names if n.startswith("q0_")]
    x_name, y_name = start_cols[0], start_cols[1]  # (x, y) for carts, (x1, x2) for chained systems
    x0 = results.column(x_name).to_numpy()
    y0 = results.column(y_name).to_numpy()
    theta_name = next((n for n in results.column_names if n.startswith("q0_theta")), None)
    n = spec.starts.n
    failed = np.zeros(n)
    cells = np.zeros(n)
    np.add.at(failed, cols["start"], (~cols["converged"] & cols["in_domain"]).astype(float))
    np.add.at(cells, cols["start"], cols["in_domain"].astype(float))
    xs, ys = np.zeros(n), np.zeros(n)
    xs[cols["start"]], ys[cols["start"]] = x0, y0
    frac = np.divide(failed, cells, out=np.zeros(n), where=cells > 0)
    fig, (ax,) = _figure(1, 1, 6.5, 5.5)
    ok = frac == 0.0
    ax.plot(xs[ok], ys[ok], ".", color="0.75", ms=4, label="converged in every cell")
    if theta_name is not None:
        th = np.zeros(n)
        th[cols["start"]] = results.column(theta_name).to_numpy()
        scale = 0.04 * max(np.ptp(xs), np.ptp(ys), 1e-9)
        ax.plot(np.stack([xs, xs + scale * np.cos(th)]), np.stack([ys, ys + scale * np.sin(th)]), "-",
                color="0.6", lw=0.5)
    if np.any(~ok):
        sc = ax.scatter(xs[~ok], ys[~ok], c=frac[~ok], cmap="magma_r", vmin=0.0, vmax=1.0, s=14, zorder=3)
        fig.colorbar(sc, ax=ax, label="fraction of cells not converged")
    goal = spec.law_params.get("goal", (0.0, 0.0))
    ax.plot([goal[0]], [goal[1]], "k+", ms=12, label="goal")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel(f"{x_name[3:]}(0)")
    ax.set_ylabel(f"{y_name[3:]}(0)")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title(f"{spec.name}: {int(np.count_nonzero(~ok))} of {n} starts fail in some cell ({which})",
                 fontsize=9)
    return _save(fig, outdir, "non_converged.png")


def write_figures(spec: CampaignSpec, results: pa.Table, summary: pa.Table, outdir: Path) -> list[Path]:
    """Write the campaign's figures into ``outdir``.

    Parameters
    ----------
    spec, results, summary, outdir
        As for :func:`nonconverged_figure` (``summary`` also feeds :func:`convergence_figure`).

    Returns
    -------
    list of Path
        The figures written.
    """
    paths = [convergence_figure(spec, summary, Path(outdir)), nonconverged_figure(spec, results, summary, Path(outdir))]
    return [p for p in paths if p is not None]
