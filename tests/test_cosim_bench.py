"""``nonholo-ctrl bench cosim`` runs (a smoke test of the table, not a timing)."""

from nonholo_ctrl.bench import run_benchmark


def test_cosim_benchmark_table(tmp_path):
    """Quick mode writes cosim.md with the seven rows, simulate as the baseline (ratio 1), and the ratios."""
    table = run_benchmark("cosim", tmp_path, quick=True)
    rows = [line for line in table.splitlines() if line.startswith("| ") and "steps/s" not in line]
    assert len(rows) == 7
    assert rows[0].startswith("| simulate") and rows[0].endswith("| 1 |")
    assert "Fast path / fmpy:" in table and "inside cosimulate" in table
    assert "C master:" in table and "of the bare C loop's" in table
    assert (tmp_path / "cosim.md").read_text().startswith("| run")
