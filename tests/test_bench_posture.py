"""The posture benchmark table."""

import numpy as np
import pytest

from nonholo_ctrl.bench.posture import evaluate, sign_changes, suite


def test_sign_changes_split_cusps_from_chatter():
    t = np.arange(0, 10, 0.01)
    v = np.where(t < 5, 1.0, -1.0)
    assert sign_changes(t, v) == (1, 0)
    v2 = v.copy()
    v2[700:705] = [1, -1, 1, -1, 1]
    assert sign_changes(t, v2)[1] >= 4


@pytest.mark.parametrize("horizon", [10.0, pytest.param(20.0, marks=pytest.mark.slow)])
def test_circle_law_fastest_from_parallel_start(horizon):
    """From (0, 1, 0): the speed-matched circle law settles before the polar law at no higher peak speed, the
    thesis's gains within 10 s with at most one cusp; Pomet's law does not settle within the horizon (10 s in the
    default run, 20 s with -m slow) and reverses again and again."""
    starts = {"parallel (0, 1, 0)": suite()["parallel (0, 1, 0)"]}
    rows = {r.law: r for r in evaluate(horizon=horizon, starts=starts)}
    matched = rows["circle, speed-matched (gamma 3.9, k 15)"]
    thesis = rows["circle (gamma 1.3, k 4.6)"]
    polar = rows["polar (9, 15, -3), flip"]
    pomet = rows["Pomet (lambda 40, a 2.1)"]
    assert matched.peak_v <= polar.peak_v
    assert matched.settle_time < polar.settle_time
    assert np.isnan(pomet.settle_time)  # Pomet's law does not reach 1e-3 within the horizon
    assert thesis.settle_time < 10.0
    assert pomet.cusps > 5 and thesis.cusps <= 1


def test_blocks_benchmark_runs_and_reports_ratios(tmp_path):
    from nonholo_ctrl.bench import run_benchmark

    table = run_benchmark("blocks", tmp_path, quick=True)
    assert "control.input_output_response" in table and "batch of 100" in table and "x faster" in table
    assert (tmp_path / "blocks.md").read_text().strip() == table.strip()
