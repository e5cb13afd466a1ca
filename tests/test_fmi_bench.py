"""``nonholo-ctrl bench fmu`` runs (a smoke test of the table, not a timing)."""

from nonholo_ctrl.bench import run_benchmark


def test_fmu_benchmark_table(tmp_path):
    """Quick mode writes fmu.md with the three rows, the numpy single-state call as the baseline (ratio 1), and the
    example diagram's FMU step against its python-control step (the baseline of the second table)."""
    table = run_benchmark("fmu", tmp_path, quick=True)
    first, second = table.split("\n\n| diagram step")
    rows = [line for line in first.splitlines() if line.startswith("| ") and "evaluation" not in line]
    assert len(rows) == 3
    steps = [line for line in second.splitlines() if line.startswith("| ")]
    assert len(steps) == 2 and steps[1].rstrip().endswith("| 1 |")
    assert float(steps[0].split("|")[3]) < 1  # the C step is cheaper than python-control's
    assert rows[1].rstrip().endswith("| 1 |")
    assert all(float(r.split("|")[2]) > 0 for r in rows)
    assert (tmp_path / "fmu.md").read_text().startswith("| evaluation")
