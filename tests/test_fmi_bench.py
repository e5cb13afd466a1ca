"""``nonholo-ctrl bench fmu`` runs (a smoke test of the table, not a timing)."""

from nonholo_ctrl.bench import run_benchmark


def test_fmu_benchmark_table(tmp_path):
    """Quick mode writes fmu.md with the three rows, the numpy single-state call as the baseline (ratio 1)."""
    table = run_benchmark("fmu", tmp_path, quick=True)
    rows = [line for line in table.splitlines() if line.startswith("| ") and "evaluation" not in line]
    assert len(rows) == 3
    assert rows[1].rstrip().endswith("| 1 |")
    assert all(float(r.split("|")[2]) > 0 for r in rows)
    assert (tmp_path / "fmu.md").read_text().startswith("| evaluation")
