"""Per-cell summary of a campaign's results: quantiles of the settling time, fraction converged, costs, failed
tasks; its markdown table with units in the header."""

from __future__ import annotations

from typing import Any

import numpy as np
import pyarrow as pa

from nonholo_ctrl import signals
from nonholo_ctrl.campaign import catalogue
from nonholo_ctrl.campaign.definition import CampaignSpec
from nonholo_ctrl.campaign.tasks import build_cell

#: Quantiles of the settling time reported per cell (non-converged starts count as +inf).
QUANTILES = (0.5, 0.9, 1.0)
#: Columns of the failed-task table: grid cell, chunk, index of its first start, its starts, the last error.
FAILURE_COLUMNS = ("cell", "chunk", "first_start", "starts", "error")
#: Failed tasks listed under the markdown table (the rest are in failures.parquet).
LISTED_FAILURES = 10
_UNITS = {s.name: s.unit for s in (*signals.CART_STATE, *signals.CART_COMMAND, *signals.TRAILER_COMMAND,
                                   *signals.CHAINED_COMMAND)}


def axis_value(value: object) -> float | str:
    """A grid value as a table entry.

    Parameters
    ----------
    value : object
        The grid value.

    Returns
    -------
    float or str
        A number (not a bool) as a float, anything else as its text.
    """
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return float(value)
    return str(value)


def failures_table(failures: list[dict[str, Any]]) -> pa.Table:
    """The tasks that failed on every retry, one row each.

    Parameters
    ----------
    failures : list of dict
        One record per failed task, with the keys :data:`FAILURE_COLUMNS`.

    Returns
    -------
    pyarrow.Table
        Columns :data:`FAILURE_COLUMNS` (int64, the error a string).
    """
    types = {"cell": pa.int64(), "chunk": pa.int64(), "first_start": pa.int64(), "starts": pa.int64(),
             "error": pa.string()}
    return pa.table({name: pa.array([f[name] for f in failures], type=types[name]) for name in FAILURE_COLUMNS})


def _quantile(x: np.ndarray, q: float) -> float:
    return float(np.quantile(x, q, method="inverted_cdf")) if x.size else float("nan")


def summarize(spec: CampaignSpec, results: pa.Table | None, failures: pa.Table | None = None) -> pa.Table:
    """One row per cell of a campaign's results.

    A row holds the grid values, starts simulated, starts lost to failed tasks (``failed``), fraction converged
    (settled below the tolerance within the horizon), settling-time quantiles ``t50``/``t90``/``t100`` (inf where
    not reached), medians of the final errors, path length, cusps and effort, the peak |v| and |omega| over the
    cell, fraction that left the domain; statistics over the starts of the tasks that finished.

    Parameters
    ----------
    spec : CampaignSpec
        The spec.
    results : pyarrow.Table or None
        Every start's row (None: no task finished).
    failures : pyarrow.Table, optional
        The failed tasks (:func:`failures_table`).

    Returns
    -------
    pyarrow.Table
        The summary, one row per cell.
    """
    cells = spec.cells()
    names = ("cell", "start", "in_domain", "converged", "settle_time", "final_position_error",
             "final_heading_error", "path_length", "cusps", "effort", "peak_v", "peak_omega", "left_domain")
    if results is None:
        cols = {name: np.zeros(0, dtype=bool if name in ("in_domain", "converged", "left_domain") else float)
                for name in names}
        cols["cell"] = np.zeros(0, dtype=np.int64)
    else:
        cols = {name: results.column(name).to_numpy(zero_copy_only=False) for name in names}
    lost = np.zeros(len(cells), dtype=np.int64)
    if failures is not None and failures.num_rows:
        np.add.at(lost, failures.column("cell").to_numpy(), failures.column("starts").to_numpy())
    order = np.argsort(cols["cell"], kind="stable")
    cell_ids = cols["cell"][order]
    bounds = np.searchsorted(cell_ids, np.arange(len(cells) + 1))
    rows: dict[str, list] = {"cell": []}
    for axis in spec.axes():
        rows[axis] = []
    for c, cell in enumerate(cells):
        sel = order[bounds[c]: bounds[c + 1]]
        inside = cols["in_domain"][sel]
        s = sel[inside]
        settle = np.where(cols["converged"][s], cols["settle_time"][s], np.inf)
        entry = {"cell": c, **{axis: axis_value(cell[axis]) for axis in spec.axes()},
                 "starts": int(sel.size), "simulated": int(s.size), "failed": int(lost[c]),
                 "fraction_converged": float(np.mean(cols["converged"][s])) if s.size else float("nan")}
        for q in QUANTILES:
            entry[f"t{round(100 * q)}"] = _quantile(settle, q)
        for name in ("final_position_error", "final_heading_error", "path_length", "cusps", "effort"):
            entry[f"median_{name}"] = float(np.median(cols[name][s])) if s.size else float("nan")
        for name in ("peak_v", "peak_omega"):
            entry[f"max_{name}"] = float(np.max(cols[name][s])) if s.size else float("nan")
        entry["fraction_left_domain"] = float(np.mean(cols["left_domain"][s])) if s.size else float("nan")
        for key, value in entry.items():
            rows.setdefault(key, []).append(value)
    return pa.table(rows)


def _fmt(value) -> str:
    if isinstance(value, str):
        return value
    if np.isinf(value):
        return "not reached"
    if np.isnan(value):
        return "–"
    return f"{value:.3g}"


def _with_unit(text: str, unit: str) -> str:
    return f"{text} [{unit or '-'}]"


def _integral_unit(unit: str) -> str:
    """Unit of the time integral of a squared signal of ``unit`` ((m/s)^2 s = m²/s)."""
    return f"{unit[:-2]}²/s" if unit.endswith("/s") else (f"({unit})²·s" if unit else "-")


def headers(spec: CampaignSpec) -> dict[str, str]:
    """The markdown header of every summary column, with its unit.

    Grid parameters' units come from the registry, errors and peaks from the plant's signals; ``-`` marks no
    physical unit (the chained coordinates).

    Parameters
    ----------
    spec : CampaignSpec
        The spec (its grid axes, law and plant).

    Returns
    -------
    dict of str to str
        Column -> header.
    """
    _, plant = build_cell(spec, 0)
    state_unit = _UNITS.get(plant.state_names[0], "")
    u1, u2 = plant.input_names[:2]
    is_cart = tuple(plant.state_names[:2]) == ("x", "y")
    out = {}
    for axis in spec.axes():
        group, _, name = axis.partition(".")
        known = catalogue.law_params(spec.law) if group == "law" else (
            catalogue.plant_params(spec.plant) if group == "plant" else {})
        if axis == "noise":
            unit = "m, rad" if is_cart else "-"  # sigma of the measured signals
        else:
            unit = known[name].unit if name in known else ""
        out[axis] = f"{axis} [{unit}]" if unit else axis
    effort = " + ".join(dict.fromkeys(_integral_unit(_UNITS.get(u, "")) for u in (u1, u2)))
    out.update({
        "failed": "failed [starts]", "fraction_converged": "converged [fraction]", "t50": "t50 [s]",
        "t90": "t90 [s]",
        "median_final_position_error": _with_unit("median final pos. err." if is_cart else "median final norm(x)",
                                                  state_unit),
        "median_final_heading_error": "median final heading err. [rad]",
        "median_effort": f"median effort [{effort}]",
        "max_peak_v": _with_unit(f"max abs({u1})", _UNITS.get(u1, "")),
        "max_peak_omega": _with_unit(f"max abs({u2})", _UNITS.get(u2, "")),
        "fraction_left_domain": "left domain [fraction]",
    })
    return out


def markdown(spec: CampaignSpec, summary: pa.Table, failures: pa.Table | None = None) -> str:
    """The summary as a markdown table (one row per cell, units in the header) with a line on what was run and one per
    failed task (the first :data:`LISTED_FAILURES`).

    Parameters
    ----------
    spec : CampaignSpec
        The spec.
    summary : pyarrow.Table
        :func:`summarize`'s table.
    failures : pyarrow.Table, optional
        The failed tasks.

    Returns
    -------
    str
        The markdown.
    """
    data = summary.to_pydict()
    failed = failures is not None and failures.num_rows > 0
    _, plant = build_cell(spec, 0)
    shown = [*spec.axes(), *(["failed"] if failed else []), "fraction_converged", "t50", "t90",
             "median_final_position_error",
             *(["median_final_heading_error"] if tuple(plant.state_names[:2]) == ("x", "y") else []),
             "median_effort", "max_peak_v", "max_peak_omega"]
    if spec.law == "trailer":
        shown.append("fraction_left_domain")
    heads = headers(spec)
    lines = ["| " + " | ".join(heads.get(h, h) for h in shown) + " |", "|" + "---|" * len(shown)]
    for i in range(summary.num_rows):
        lines.append("| " + " | ".join(_fmt(data[h][i]) for h in shown) + " |")
    lines.append("")
    lines.append(f"Law {spec.law!r} on plant {spec.plant!r}, {spec.starts.n} starts ({spec.starts.kind}) per cell, "
                 f"horizon {spec.horizon:g} s, dt = {spec.dt:g} s ({spec.method}). Converged: position and heading "
                 f"errors stay below {spec.tolerance:g} from some time on; t50 / t90: time by which 50 % / 90 % "
                 f"of the starts had settled; effort: the integral of the squared inputs over the run.")
    if failed:
        rows = failures.to_pylist()  # type: ignore[union-attr]  # failed implies failures is not None
        lines.append("")
        lines.append(f"{len(rows)} task(s) failed on every retry (their starts are left out of the statistics; "
                     f"all in failures.parquet):")
        for f in rows[:LISTED_FAILURES]:
            cell = spec.cells()[f["cell"]]
            values = ", ".join(f"{a} = {_fmt(axis_value(v))}" for a, v in cell.items()) or "the only cell"
            lines.append(f"- cell {f['cell']} ({values}), starts {f['first_start']}-"
                         f"{f['first_start'] + f['starts'] - 1}: {f['error']}")
        if len(rows) > LISTED_FAILURES:
            lines.append(f"- ... and {len(rows) - LISTED_FAILURES} more")
    return "\n".join(lines)
