"""Campaigns on a real Dask LocalCluster: identical to a serial run and to direct simulate calls, survive a killed
worker, resume after an interrupt; the CLI against a running scheduler."""

from __future__ import annotations

import logging
import multiprocessing
import os
import signal
import time

import numpy as np
import pyarrow.parquet as pq
import pytest
from campaign_support import assert_bit_identical
from timing import scaled

from nonholo_ctrl import CircleStabilizer, Unicycle, simulate
from nonholo_ctrl.campaign import SERIAL, from_dict, run_campaign, task_seed
from nonholo_ctrl.campaign.runner import campaign_starts
from nonholo_ctrl.campaign.store import TASK_DIR

distributed = pytest.importorskip("distributed")

SPEC = {
    "name": "small",
    "law": "circle",
    "horizon": 5.0,
    "law_params": {"gamma": 2.6, "terminal_tolerance": 0.0},  # the law as printed: it converges to 1e-3
    "dt": 0.01,
    "method": "euler",
    "seed": 11,
    "chunk": 15,
    "grid": {"noise": [0.0, 0.02], "law": {"k": [2.0, 4.6]}, "plant": {"wheel_gains": [[1.0, 1.0], [1.2, 1.0]]}},
    "starts": {"kind": "box", "n": 45, "low": [-1.0, -1.0, -3.0], "high": [1.0, 1.0, 3.0]},
}
N_TASKS = 8 * 3


@pytest.fixture(scope="module")
def client():
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0",
                                       scheduler_kwargs={"dashboard": False}, silence_logs=logging.ERROR)
    try:
        with distributed.Client(cluster) as c:
            c.wait_for_workers(2, timeout=scaled(60))
            yield c
    finally:
        cluster.close()


@pytest.fixture(scope="module")
def spec():
    return from_dict(SPEC)


@pytest.fixture(scope="module")
def serial(spec, tmp_path_factory):
    return run_campaign(spec, tmp_path_factory.mktemp("serial"), scheduler=SERIAL)


def task_files(outdir) -> list[str]:
    return sorted(p.name for p in (outdir / TASK_DIR).iterdir())


def test_serial_run_is_complete_and_meaningful(serial, spec):
    assert serial.computed == N_TASKS and serial.skipped == 0
    assert len(task_files(serial.outdir)) == N_TASKS
    summary = serial.summary.to_pydict()
    # no noise, balanced wheels: the circle law (gamma 2.6, k 4.6) parks every start within 1e-3 in 5 s
    cell = next(i for i in range(8) if summary["noise"][i] == 0 and summary["law.k"][i] == 4.6
                and summary["plant.wheel_gains"][i] == "(1.0, 1.0)")
    assert summary["fraction_converged"][cell] == 1.0
    # noise 0.02 >> tolerance 1e-3: nothing settles (the heading wanders near the goal, section 3.4.2)
    assert all(summary["fraction_converged"][i] == 0.0 for i in range(8) if summary["noise"][i] > 0)
    md = serial.markdown()
    assert sum(line.startswith("| ") for line in md.splitlines()) == 1 + 8 and "law.k" in md


def test_two_workers_bit_identical_to_serial_and_to_direct_simulate(client, spec, serial, tmp_path):
    dist = run_campaign(spec, tmp_path, client=client)
    assert dist.computed == N_TASKS
    assert_bit_identical(dist.results, serial.results)
    assert_bit_identical(dist.summary, serial.summary)
    # two cells (one noisy, one with unbalanced wheels) by hand: batched simulate per chunk with the task's seed
    starts = campaign_starts(spec)
    cells = spec.cells()
    res = dist.results.to_pydict()
    for c in (1, 6):
        law_k, gains, noise = cells[c]["law.k"], cells[c]["plant.wheel_gains"], cells[c]["noise"]
        for k in range(3):
            q0 = starts[15 * k: 15 * (k + 1)]
            law = CircleStabilizer(2.6, law_k, terminal_tolerance=0.0)
            run = simulate(Unicycle(wheel_gains=gains), law, q0, 5.0, 0.01,
                           method="euler", noise=noise or None, seed=task_seed(11, c, k))
            rows = [i for i in range(len(res["cell"])) if res["cell"][i] == c and res["chunk"][i] == k]
            final = np.array([[res[f"qf_{s}"][i] for s in ("x", "y", "theta")] for i in rows])
            assert np.array_equal(final, run.states[-1])
            assert np.array_equal([res["q0_x"][i] for i in rows], q0[:, 0])
    assert cells[1]["noise"] == 0.0 and cells[6]["noise"] == 0.02


def test_killed_worker_is_retried_and_every_task_present_once(client, spec, serial, tmp_path):
    killed = {}

    def kill_one(done: int, total: int) -> None:
        if done == 2 and not killed:
            busy = {w: keys for w, keys in client.processing().items() if keys}
            addr = next(iter(busy))
            pid = client.run(os.getpid, workers=[addr])[addr]
            killed.update(addr=addr, pid=pid, in_flight=len(busy[addr]))
            os.kill(pid, signal.SIGKILL)

    result = run_campaign(spec, tmp_path, client=client, progress=kill_one)
    assert killed and killed["in_flight"] >= 1  # the worker died with a task of this campaign running
    with pytest.raises(ProcessLookupError):
        os.kill(killed["pid"], 0)
    assert result.computed == N_TASKS
    names = task_files(tmp_path)
    assert len(names) == N_TASKS == len(set(names)) and not [n for n in names if n.endswith(".tmp")]
    ids = list(zip(result.results.column("cell").to_pylist(), result.results.column("start").to_pylist(),
                   strict=True))
    assert len(ids) == len(set(ids)) == 8 * 45
    assert_bit_identical(result.results, serial.results)
    client.wait_for_workers(2, timeout=scaled(60))  # the nanny restarted it (the fixture stays usable)


def test_interrupted_run_resumes_only_missing_tasks(client, spec, serial, tmp_path):
    def interrupt(done: int, total: int) -> None:
        if done == 5:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_campaign(spec, tmp_path, client=client, progress=interrupt)
    first = {p.name: (p.stat().st_ino, p.stat().st_mtime_ns) for p in (tmp_path / TASK_DIR).iterdir()}
    assert len(first) == 5 and not (tmp_path / "summary.parquet").exists()
    time.sleep(0.01)
    seen = []
    resumed = run_campaign(spec, tmp_path, client=client, progress=lambda done, total: seen.append(done))
    assert (resumed.computed, resumed.skipped) == (N_TASKS - 5, 5)
    assert seen[0] == 5 and seen[-1] == N_TASKS and len(seen) == 1 + N_TASKS - 5
    for p in (tmp_path / TASK_DIR).iterdir():  # the tasks of the first run were not rewritten
        if p.name in first:
            assert (p.stat().st_ino, p.stat().st_mtime_ns) == first[p.name]
    assert_bit_identical(resumed.results, serial.results)
    assert_bit_identical(resumed.summary, serial.summary)
    assert_bit_identical(pq.read_table(tmp_path / "summary.parquet"), serial.summary)
    again = run_campaign(spec, tmp_path, scheduler=SERIAL)  # nothing left to do
    assert (again.computed, again.skipped) == (0, N_TASKS)


def test_cli_against_a_running_scheduler(client, tmp_path, capsys):
    from nonholo_ctrl.cli import main

    spec_file = tmp_path / "small.toml"
    spec_file.write_text(
        'law = "circle"\nhorizon = 3.0\ndt = 0.01\nmethod = "euler"\nchunk = 10\n'
        '[grid.law]\nk = [2.0, 4.6]\ngamma = [1.0, 1.3]\n'
        '[starts]\nkind = "ring"\nn = 20\nradius = [0.5, 1.0]\n'
    )
    out = tmp_path / "out"
    assert main(["campaign", str(spec_file), "-o", str(out), "--scheduler", client.scheduler_info()["address"]]) == 0
    captured = capsys.readouterr()
    assert "8/8 tasks" in captured.err and "| law.k [1/s] | law.gamma [1/s] | converged [fraction] |" in captured.out
    assert sum(line.startswith("| ") for line in captured.out.splitlines()) == 1 + 4
    for name in ("summary.md", "summary.parquet", "convergence.png", "non_converged.png", "campaign.json"):
        assert (out / name).stat().st_size > 0
    assert len(task_files(out)) == 8


def test_default_local_cluster_is_started_and_closed(tmp_path):
    spec = from_dict({**SPEC, "grid": {"law": {"k": [4.6]}}, "starts": {**SPEC["starts"], "n": 10},
                      "chunk": 5, "horizon": 1.0})
    before = {p.pid for p in multiprocessing.active_children()}  # the module's cluster
    result = run_campaign(spec, tmp_path, n_workers=1)
    assert result.computed == 2
    deadline = time.monotonic() + 10
    while {p.pid for p in multiprocessing.active_children()} - before and time.monotonic() < deadline:
        time.sleep(0.1)
    assert {p.pid for p in multiprocessing.active_children()} <= before

