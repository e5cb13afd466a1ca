"""Per-cell summary of a campaign's results: quantiles of the settling time, fraction converged, costs."""

from __future__ import annotations

import numpy as np
import pyarrow as pa

from nonholo_ctrl.campaign.spec import CampaignSpec

#: Quantiles of the settling time reported per cell (non-converged starts count as +inf).
QUANTILES = (0.5, 0.9, 1.0)


def axis_value(value) -> float | str:
    """A grid value as a table entry: a number stays a float, anything else becomes its text."""
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return float(value)
    return str(value)


def _quantile(x: np.ndarray, q: float) -> float:
    return float(np.quantile(x, q, method="inverted_cdf")) if x.size else float("nan")


def summarize(spec: CampaignSpec, results: pa.Table) -> pa.Table:
    """One row per cell: the grid values, starts simulated, fraction converged (settled below the tolerance within
    the horizon), settling-time quantiles ``t50``/``t90``/``t100`` (inf where not reached), medians of the final
    errors, path length, cusps and effort, the peak |v| and |omega| over the cell, fraction that left the domain."""
    cells = spec.cells()
    cols = {name: results.column(name).to_numpy(zero_copy_only=False) for name in results.column_names}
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
                 "starts": int(sel.size), "simulated": int(s.size),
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


def markdown(spec: CampaignSpec, summary: pa.Table) -> str:
    """The summary as a markdown table (one row per cell) with a line on what was run."""
    data = summary.to_pydict()
    shown = [*spec.axes(), "fraction_converged", "t50", "t90", "median_final_position_error",
             "median_final_heading_error", "median_effort", "max_peak_v", "max_peak_omega"]
    if spec.law == "trailer":
        shown.append("fraction_left_domain")
    heads = {"fraction_converged": "converged", "t50": "t50 [s]", "t90": "t90 [s]",
             "median_final_position_error": "median final pos. err.", "median_final_heading_error":
             "median final heading err.", "median_effort": "median effort", "max_peak_v": "max abs(v)",
             "max_peak_omega": "max abs(omega)", "fraction_left_domain": "left domain"}
    lines = ["| " + " | ".join(heads.get(h, h) for h in shown) + " |", "|" + "---|" * len(shown)]
    for i in range(summary.num_rows):
        lines.append("| " + " | ".join(_fmt(data[h][i]) for h in shown) + " |")
    lines.append("")
    lines.append(f"Law {spec.law!r} on plant {spec.plant!r}, {spec.starts.n} starts ({spec.starts.kind}) per cell, "
                 f"horizon {spec.horizon:g} s, dt = {spec.dt:g} s ({spec.method}). Converged: position and heading "
                 f"errors stay below {spec.tolerance:g} from some time on; t50 / t90: time by which 50 % / 90 % "
                 f"of the starts had settled.")
    return "\n".join(lines)
