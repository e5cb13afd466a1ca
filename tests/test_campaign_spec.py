"""Campaign specs fail early with one clear line; seeds, starts and the shared vectorised metrics."""

from __future__ import annotations

import numpy as np
import pytest

from nonholo_ctrl import CircleStabilizer, PometStabilizer, Unicycle, simulate
from nonholo_ctrl.campaign import CampaignSpec, SpecError, StartSpec, from_dict, run_campaign, task_seed
from nonholo_ctrl.campaign.errors import FolderError
from nonholo_ctrl.campaign.runner import campaign_starts
from nonholo_ctrl.campaign.tasks import make_tasks, run_task
from nonholo_ctrl.metrics import posture_metrics, sign_change_counts

GOOD = {"law": "circle", "horizon": 2.0, "dt": 0.01, "grid": {"law": {"k": [2.0, 4.6]}},
        "starts": {"kind": "ring", "n": 10}}


def _with(**changes) -> dict:
    return {**GOOD, **changes}


@pytest.mark.parametrize(("data", "message"), [
    (_with(law="spiral"), "unknown law 'spiral'"),
    (_with(grid={"law": {"kk": [1.0]}}), "unknown law parameter 'kk'"),
    (_with(law_params={"gama": 1.0}), "unknown law parameter 'gama'"),
    (_with(grid={"plant": {"wheel_gain": [[1, 1]]}}), "unknown plant parameter 'wheel_gain'"),
    (_with(dt=-0.01), "dt must be positive"),
    (_with(horizon=0.0), "horizon must be positive"),
    (_with(grid={"law": {"k": []}}), "grid axis 'law.k' is empty"),
    (_with(grid={"noise": []}), "grid axis 'noise' is empty"),
    (_with(grid={"noise": [-0.1]}), "grid.noise must be >= 0"),
    (_with(grid={"gain": [1.0]}), "unknown grid axis 'gain'"),
    (_with(grid={"law": {"k": [-1.0]}}), "law.k must be > 0, got -1.0"),  # registry bounds
    (_with(plant="chained_system"), "plant 'chained_system' is not driven by law 'circle'"),
    (_with(method="heun"), "method must be one of"),
    (_with(chunk=0), "chunk must be a positive integer"),
    (_with(starts={"kind": "box", "n": 5, "low": [0, 0]}), "starts.low must list 3 numbers"),
    (_with(starts={"kind": "file", "n": 5, "path": "/nonexistent/starts.npy"}), "is not a file"),
    (_with(starts={"kind": "cone", "n": 5}), "starts.kind must be one of"),
    (_with(tolerance="small"), "tolerance must be a finite number"),
    (_with(horizn=3.0), "unknown spec entry 'horizn'"),
])
def test_bad_spec_fails_with_one_line(data, message):
    with pytest.raises(SpecError) as info:
        from_dict(data)
    text = str(info.value)
    assert message in text and "\n" not in text


def test_bad_spec_fails_before_any_task_runs(tmp_path):
    bad = CampaignSpec(law="circle", grid={"law.k": ()}, starts=StartSpec(n=10))
    with pytest.raises(SpecError, match="empty"):
        run_campaign(bad, tmp_path / "out")
    assert not (tmp_path / "out").exists()


def test_cli_bad_spec_exits_2_with_one_line(tmp_path, capsys):
    from nonholo_ctrl.cli import main

    spec = tmp_path / "bad.toml"
    spec.write_text('law = "circle"\ndt = -0.005\n[starts]\nn = 10\n')
    assert main(["campaign", str(spec), "-o", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "dt must be positive" in err
    assert not (tmp_path / "out").exists()
    spec.write_text('law = "circle"\n[grid.law]\nk = [1.0, 2.0\n')
    assert main(["campaign", str(spec), "-o", str(tmp_path / "out")]) == 2
    assert "not valid TOML" in capsys.readouterr().err


def test_grid_cells_and_tasks():
    spec = from_dict({**GOOD, "grid": {"noise": [0.0, 0.1], "law": {"k": [1.0, 2.0, 3.0]}},
                      "starts": {"kind": "ring", "n": 25}, "chunk": 10})
    cells = spec.cells()
    assert len(cells) == 6 and cells[1] == {"noise": 0.0, "law.k": 2.0} and cells[3]["noise"] == 0.1
    tasks = make_tasks(spec, campaign_starts(spec))
    assert len(tasks) == 6 * 3 and [len(t.q0) for t in tasks[:3]] == [10, 10, 5]
    assert len({t.seed for t in tasks}) == len(tasks)
    assert tasks[4].seed == task_seed(spec.seed, 1, 1)
    assert task_seed(3, 2, 1) == task_seed(3, 2, 1) != task_seed(3, 1, 2)


def test_starts_are_deterministic_and_in_their_distribution(tmp_path):
    ring = from_dict(_with(starts={"kind": "ring", "n": 500, "radius": [0.5, 1.0], "heading": [0.0, 1.0]}))
    q = campaign_starts(ring)
    assert np.array_equal(q, campaign_starts(ring))
    r = np.hypot(q[:, 0], q[:, 1])
    assert r.min() >= 0.5 and r.max() <= 1.0 and q[:, 2].min() >= 0.0 and q[:, 2].max() <= 1.0
    box = from_dict(_with(starts={"kind": "box", "n": 200, "low": [-1, 0, -3], "high": [1, 2, 3]}))
    q = campaign_starts(box)
    assert np.all(q >= [-1, 0, -3]) and np.all(q <= [1, 2, 3])
    np.save(tmp_path / "q.npy", q[:7])
    from_file = from_dict(_with(starts={"kind": "file", "n": 7, "path": "q.npy"}), base=tmp_path)
    assert np.array_equal(campaign_starts(from_file), q[:7])
    trailer = from_dict({"law": "trailer", "law_params": {"lengths": [1.0]}, "horizon": 1.0, "dt": 0.05,
                         "starts": {"kind": "ring", "n": 4, "heading": [0.2, 0.2]}})
    assert np.allclose(campaign_starts(trailer)[:, 2:], 0.2)  # the trailer straight behind the car


def test_trailer_task_flags_starts_outside_the_domain():
    spec = from_dict({"law": "trailer", "law_params": {"lengths": [1.0]}, "horizon": 2.0, "dt": 0.05,
                      "starts": {"kind": "box", "n": 2, "low": [0, 0.5, 0, 0], "high": [0, 0.5, 0, 0]}})
    task = make_tasks(spec, np.array([[0.0, 0.5, 0.0, 0.0], [0.0, 0.5, 0.0, 2.0]]))[0]
    cols = run_task(task)
    assert list(cols["in_domain"]) == [True, False]  # |theta1 - theta0| = 2 > pi/2: outside
    assert np.isfinite(cols["final_position_error"][0]) and np.isnan(cols["final_position_error"][1])
    assert cols["min_domain_margin"][0] > 0 and not cols["left_domain"][0]


def _naive_sign_changes(t, v, window):
    nz = [(ti, np.sign(vi)) for ti, vi in zip(t, v, strict=True) if vi != 0]
    times = [nz[i][0] for i in range(1, len(nz)) if nz[i][1] != nz[i - 1][1]]
    close = [any(abs(times[i] - times[j]) < window for j in (i - 1, i + 1) if 0 <= j < len(times))
             for i in range(len(times))]
    return close.count(False), close.count(True)


def test_vectorised_sign_changes_match_a_loop():
    rng = np.random.default_rng(5)
    t = np.arange(300) * 0.01
    v = np.repeat(rng.choice([-1.0, 0.0, 1.0], size=(60, 8), p=[0.3, 0.3, 0.4]), 5, axis=0)
    v[:, 0] = 0.0
    cusps, chatter = sign_change_counts(t, v, 0.1)
    for j in range(8):
        assert (cusps[j], chatter[j]) == _naive_sign_changes(t, v[:, j], 0.1)
    assert sign_change_counts(t, v[:, 0])[0] == 0


def test_batched_metrics_equal_single_runs():
    q0 = np.array([[0.0, 1.0, 0.0], [-0.05, 1.0, np.pi / 2], [1.0, 0.0, np.pi]])
    for law in (CircleStabilizer(terminal_tolerance=0.0), PometStabilizer()):
        batch = posture_metrics(simulate(Unicycle(), law, q0, 8.0, 0.01), Unicycle.state_names)
        for j in range(3):
            single = posture_metrics(simulate(Unicycle(), law, q0[j:j + 1], 8.0, 0.01), Unicycle.state_names)
            for name, values in batch.items():
                np.testing.assert_allclose(values[j], single[name][0], rtol=1e-12, atol=1e-15, err_msg=name)
    circle = posture_metrics(simulate(Unicycle(), CircleStabilizer(terminal_tolerance=0.0), q0[:1], 20.0, 0.01),
                             Unicycle.state_names)
    assert 5.0 < circle["settle_time"][0] < 10.0 and circle["final_position_error"][0] < 1e-3


def test_resume_refuses_a_directory_of_another_campaign(tmp_path):
    spec = from_dict({**GOOD, "grid": {}, "horizon": 0.5, "starts": {"kind": "ring", "n": 4}})
    first = run_campaign(spec, tmp_path, scheduler="serial")
    assert (first.computed, first.skipped) == (1, 0)
    renamed = from_dict({**GOOD, "grid": {}, "horizon": 0.5, "starts": {"kind": "ring", "n": 4}, "name": "other",
                         "retries": 5})
    assert run_campaign(renamed, tmp_path, scheduler="serial").skipped == 1  # name and retries change no result
    longer = from_dict({**GOOD, "grid": {}, "horizon": 0.6, "starts": {"kind": "ring", "n": 4}})
    with pytest.raises(FolderError, match="horizon differ"):
        run_campaign(longer, tmp_path, scheduler="serial")


def test_seed_replicates_and_per_signal_noise(tmp_path):
    spec = from_dict({**GOOD, "horizon": 0.5, "grid": {"noise": [[0.01, 0.01, 0.0]], "seed": [0, 1]},
                      "starts": {"kind": "ring", "n": 4}})
    res = run_campaign(spec, tmp_path, scheduler="serial").results.to_pydict()
    x = np.array(res["qf_x"]).reshape(2, 4)
    assert not np.array_equal(x[0], x[1])  # the replicates see different noise
    assert np.all(np.isfinite(x))


def test_figures_for_a_chained_system_and_a_cart_goal(tmp_path):
    from nonholo_ctrl.campaign.figures import write_figures

    chained = from_dict({"law": "chained", "horizon": 2.0, "dt": 0.05, "method": "euler", "chunk": 5,
                         "grid": {"law": {"K": [1.0, 2.0]}},
                         "starts": {"kind": "box", "n": 5, "low": [-0.2] * 4, "high": [0.2] * 4}})
    res = run_campaign(chained, tmp_path / "chained", scheduler="serial")
    assert "qf_x4" in res.results.column_names
    paths = write_figures(chained, res.results, res.summary, tmp_path / "chained")
    assert [p.name for p in paths] == ["convergence.png", "non_converged.png"]
    goal = from_dict({**GOOD, "law_params": {"goal": [1.0, -1.0, 0.5], "gamma": 2.6, "terminal_tolerance": 0.0},
                      "horizon": 8.0,
                      "grid": {}, "starts": {"kind": "ring", "n": 4}})
    res = run_campaign(goal, tmp_path / "goal", scheduler="serial")
    assert all(p.stat().st_size > 0 for p in write_figures(goal, res.results, res.summary, tmp_path / "goal"))
    # errors are measured from the goal (1.4 m from the origin): every start parks there
    assert np.max(res.results.column("final_position_error").to_numpy()) < 1e-3
    assert np.allclose(res.results.column("qf_x").to_numpy(), 1.0, atol=1e-3)


def test_progress_bar_counts_resumed_tasks_and_ends_with_a_newline():
    import io

    from nonholo_ctrl.cli.campaign import ProgressBar

    out = io.StringIO()
    bar = ProgressBar(out, width=10)
    for done in (4, 5, 6, 10):
        bar(done, 10)
    text = out.getvalue()
    assert "[####......] 4/10 tasks (4 already written)  ETA --" in text
    assert "5/10 tasks (4 already written)  ETA --" in text  # the rate is timed from the first task of this run
    assert "6/10 tasks (4 already written)  ETA 0 s" in text  # 4 left at (almost) no time per task
    assert "[##########] 10/10 tasks (4 already written)  done in" in text and text.endswith("\n")
    assert text.count("\n") == 1


def test_progress_bar_writes_to_the_stderr_current_when_it_is_made(monkeypatch):
    """The default stream is sys.stderr at construction (pytest's capture, a redirect), not at import."""
    import io
    import sys

    from nonholo_ctrl.cli.campaign import ProgressBar

    out = io.StringIO()
    monkeypatch.setattr(sys, "stderr", out)
    ProgressBar(width=4)(2, 4)
    assert "[##..] 2/4 tasks" in out.getvalue()
