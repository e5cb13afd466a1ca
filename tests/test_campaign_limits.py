"""Campaign sizes are checked before any work (grid, tasks, starts, steps, trajectory-steps, memory), each refusal
one line naming the spec key; the summary table's header carries units."""

from __future__ import annotations

import time

import pytest
from timing import scaled

from nonholo_ctrl.campaign import SERIAL, catalogue, from_dict, run_campaign
from nonholo_ctrl.campaign import starts as starts_module
from nonholo_ctrl.campaign.errors import SpecError
from nonholo_ctrl.campaign.limits import LIMITS, Limits, task_bytes

BASE = {"law": "circle", "horizon": 1.0, "dt": 0.01, "starts": {"kind": "ring", "n": 10}}


@pytest.fixture
def nothing_built(monkeypatch):
    """Fail the test if a law is built or a start drawn: a refusal on size must come from arithmetic alone."""
    def forbidden(*args, **kwargs):
        raise AssertionError("work started before the size check")

    monkeypatch.setattr(catalogue, "build_law", forbidden)
    monkeypatch.setattr(starts_module, "starts_rng", forbidden)


@pytest.mark.parametrize(("changes", "message"), [
    ({"grid": {"law": {"k": [1.0 + i for i in range(100)], "gamma": [1.0 + i for i in range(100)]},
               "noise": [0.001 * i for i in range(100)]}},
     "grid has 1,000,000 cells (law.k 100 x law.gamma 100 x noise 100), over the limit of 100,000 cells"),
    ({"starts": {"kind": "ring", "n": 10**9}}, "starts.n = 1,000,000,000 is over the limit of 10,000,000 starts"),
    ({"horizon": 1e9}, "horizon / dt = 1e+11 steps per run (horizon = 1e+09 s, dt = 0.01 s), over the limit of "
                       "1,000,000 steps"),
    ({"starts": {"kind": "ring", "n": 10**7}, "chunk": 1},
     "grid cells x ceil(starts.n / chunk) = 10,000,000 tasks (1 cells, starts.n = 10,000,000, chunk = 1), over "
     "the limit of 1,000,000: raise chunk"),
    ({"grid": {"law": {"k": [1.0 + i for i in range(1000)]}}, "starts": {"kind": "ring", "n": 10**7},
      "horizon": 1000.0, "chunk": 100_000}, "grid cells x starts.n x horizon / dt = 1e+15 trajectory-steps"),
])
def test_oversized_campaigns_are_refused_at_once_in_one_line(changes, message, nothing_built):
    start = time.perf_counter()
    with pytest.raises(SpecError) as info:
        from_dict({**BASE, **changes})
    elapsed = time.perf_counter() - start
    assert str(info.value).startswith(message) and "\n" not in str(info.value)
    assert elapsed < scaled(1.0)   # arithmetic only (the fixture proves no cell was built): well under a second


def test_memory_estimate_names_the_spec_keys():
    # 400 starts x 100,001 samples x (2*3 + 2 + 18) values x 8 bytes = 8.3 GB for one task
    assert task_bytes(400, 100_001, 3, 2) == 8 * 400 * 100_001 * 26
    with pytest.raises(SpecError, match=r"^a task would hold about 7.75 GiB \(chunk = 400 starts x 100,001 "
                                        r"recorded samples\), over the limit of 2 GiB: lower chunk or horizon, "
                                        r"or raise dt or record_every$"):
        from_dict({**BASE, "horizon": 1000.0, "starts": {"kind": "ring", "n": 400}})
    fine = from_dict({**BASE, "horizon": 1000.0, "record_every": 10, "starts": {"kind": "ring", "n": 400}})
    assert fine.record_every == 10
    with pytest.raises(SpecError, match=r"^the results would take about .* GiB \(200 cells x starts.n = "
                                        r"10,000,000\), over the limit of 8 GiB"):
        from_dict({**BASE, "horizon": 0.01, "chunk": 100_000, "grid": {"law": {"k": [1.0 + i for i in range(200)]}},
                   "starts": {"kind": "ring", "n": 10**7}})


def test_limits_are_a_parameter_of_the_run(tmp_path):
    tight = Limits(max_cells=2)
    spec = {**BASE, "grid": {"law": {"k": [1.0, 2.0, 3.0]}}}
    with pytest.raises(SpecError, match="grid has 3 cells"):
        run_campaign(from_dict(spec), tmp_path / "out", scheduler=SERIAL, limits=tight)
    assert not (tmp_path / "out").exists()
    with pytest.raises(SpecError, match="over the limit of 2 cells"):
        from_dict(spec, limits=tight)
    assert LIMITS.max_cells == 100_000 and from_dict(spec).cells()[2] == {"law.k": 3.0}


def test_cli_refuses_a_1e9_s_horizon_in_one_line(tmp_path, capsys):
    from nonholo_ctrl.cli import main

    spec = tmp_path / "long.toml"
    spec.write_text('law = "circle"\nhorizon = 1e9\n[starts]\nn = 10\n')
    assert main(["campaign", str(spec), "-o", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "horizon / dt = 2e+11 steps per run (horizon = 1e+09 s, dt = 0.005 s)" in err
    assert not (tmp_path / "out").exists()


def test_summary_header_has_units(tmp_path):
    cart = run_campaign(from_dict({**BASE, "horizon": 0.2, "grid": {"law": {"k": [4.6]}, "noise": [0.0]}}),
                        tmp_path / "cart", scheduler=SERIAL)
    header = cart.markdown().splitlines()[0]
    assert header == ("| law.k [1/s] | noise [m, rad] | converged [fraction] | t50 [s] | t90 [s] | median final "
                      "pos. err. [m] | median final heading err. [rad] | median effort [m²/s + rad²/s] | "
                      "max abs(v) [m/s] | max abs(omega) [rad/s] |")
    chained = run_campaign(from_dict({"law": "chained", "horizon": 0.2, "dt": 0.05, "method": "euler",
                                      "grid": {"law": {"K": [1.0]}},
                                      "starts": {"kind": "box", "n": 2, "low": [-0.1] * 4, "high": [0.1] * 4}}),
                           tmp_path / "chained", scheduler=SERIAL)
    assert chained.markdown().splitlines()[0] == (
        "| law.K | converged [fraction] | t50 [s] | t90 [s] | median final norm(x) [-] | median effort [-] | "
        "max abs(u1) [-] | max abs(u2) [-] |")
