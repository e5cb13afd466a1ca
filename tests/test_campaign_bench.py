"""The campaign benchmark (not a timed test): it runs and reports its ratios."""

from __future__ import annotations


def test_campaign_benchmark_reports_ratios(tmp_path, monkeypatch):
    from nonholo_ctrl.bench import run_benchmark

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))  # the C backend's kernel is built in here

    table = run_benchmark("campaign", tmp_path, quick=True)
    rows = [line for line in table.splitlines() if line.startswith("| ")]
    assert rows[1].startswith("| serial (no Dask) |") and rows[1].endswith("| 1.00x |")
    assert rows[2].startswith("| 1 worker(s)") and rows[3].startswith("| 2 worker(s)")
    assert "Overhead under 5 % needs a task that computes at least" in table
    backends = [line for line in rows if line.startswith(("| numpy |", "| c |"))]
    assert len(backends) == 2 and backends[0].endswith("| 1.00x |")
    assert all(float(line.split("|")[2]) > 0.0 for line in backends)
    assert (tmp_path / "campaign.md").read_text().strip() == table.strip()
