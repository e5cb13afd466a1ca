"""Where a campaign runs: the default LocalCluster opens sockets on loopback only (no dashboard unless asked),
failed tasks on Dask are recorded like serial ones, bad --workers and an unreachable --scheduler end in one line."""

from __future__ import annotations

import socket

import psutil
import pytest
from timing import scaled

from nonholo_ctrl.campaign import from_dict, run_campaign
from nonholo_ctrl.campaign.store import LOCK_FILE

distributed = pytest.importorskip("distributed")

LOOPBACK = ("127.0.0.1", "::1")
FAILING = {"law": "polar", "horizon": 1000.0, "dt": 1.0, "method": "euler", "chunk": 3, "retries": 1,
           "grid": {"law": {"k_rho": [1.0, 3.0]}}, "starts": {"kind": "ring", "n": 6}}


def _sockets() -> set[tuple]:
    """(pid, status, local address) of every inet socket of this process and its descendants."""
    me = psutil.Process()
    found = set()
    for proc in [me, *me.children(recursive=True)]:
        try:
            for conn in proc.net_connections(kind="inet"):
                found.add((proc.pid, conn.status, conn.laddr.ip, conn.laddr.port))
        except psutil.NoSuchProcess:
            continue
    return found


@pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning", "ignore:invalid value:RuntimeWarning")
def test_default_local_cluster_listens_on_loopback_only_and_records_failed_tasks(tmp_path):
    before = _sockets()
    seen: dict[str, set] = {}

    def sample(done: int, total: int) -> None:
        if done == 1:  # the cluster is up and has run a task
            seen["during"] = _sockets() - before

    result = run_campaign(from_dict(FAILING), tmp_path, n_workers=1, progress=sample)
    opened = seen["during"]
    listening = {s for s in opened if s[1] == psutil.CONN_LISTEN}
    # in this process the scheduler, its HTTP server (health, metrics) and the nanny; in the worker process the
    # worker and its HTTP server: five listening sockets, every socket on loopback
    assert len(listening) == 5, listening
    assert len({s for s in listening if s[0] == psutil.Process().pid}) == 3
    assert {s[2] for s in opened} <= set(LOOPBACK), opened
    # on Dask, as serially: the k_rho = 3 tasks fail on every retry, the k_rho = 1 tasks finish
    assert result.failed == 2 and result.failures.column("cell").to_pylist() == [1, 1]
    assert result.summary.column("failed").to_pylist() == [0, 6] and result.results.num_rows == 6
    assert all(e.startswith("FloatingPointError") for e in result.failures.column("error").to_pylist())


def test_no_dashboard_unless_asked_and_then_on_loopback():
    import urllib.error
    import urllib.request

    from nonholo_ctrl.campaign import dask_client

    status = {}
    for dashboard in (False, True):
        with dask_client(n_workers=1, dashboard=dashboard) as client:
            host, port = client.dashboard_link.split("//")[1].split("/")[0].split(":")
            assert host == "127.0.0.1"
            try:
                with urllib.request.urlopen(f"http://127.0.0.1:{port}/status", timeout=scaled(10)) as reply:
                    status[dashboard] = reply.status
            except urllib.error.HTTPError as exc:
                status[dashboard] = exc.code
    assert status == {False: 404, True: 200}   # (200: the dashboard page, or its "needs bokeh" page)


@pytest.mark.parametrize("value", ["-1", "0", "two"])
def test_cli_bad_workers_is_one_line_naming_the_option(value, tmp_path, capsys):
    from nonholo_ctrl.cli import main

    spec = tmp_path / "s.toml"
    spec.write_text('law = "circle"\nhorizon = 0.1\n[starts]\nn = 2\n')
    with pytest.raises(SystemExit) as info:
        main(["campaign", str(spec), "-o", str(tmp_path / "out"), "--workers", value])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert err == f"nonholo-ctrl campaign: error: argument --workers: must be a positive integer, got '{value}'\n"
    assert not (tmp_path / "out").exists()
    with pytest.raises(ValueError, match="n_workers must be a positive integer, got 0"):
        run_campaign(from_dict({"law": "circle", "horizon": 0.1, "starts": {"n": 2}}), tmp_path / "out",
                     n_workers=0)
    assert not (tmp_path / "out").exists()


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_cli_unreachable_or_malformed_scheduler_is_one_line(tmp_path, capsys):
    from nonholo_ctrl.cli import main

    spec = tmp_path / "s.toml"
    spec.write_text('law = "circle"\nhorizon = 0.1\n[starts]\nn = 2\n')
    address = f"tcp://127.0.0.1:{_free_port()}"   # nothing listens there
    timeout = scaled(1.0)
    out = tmp_path / "out"
    code = main(["campaign", str(spec), "-o", str(out), "--scheduler", address, "--scheduler-timeout", str(timeout)])
    err = capsys.readouterr().err
    assert code == 6
    assert err.splitlines()[-1] == (f"nonholo-ctrl campaign: --scheduler: cannot reach the Dask scheduler "
                                    f"{address!r} within {timeout:g} s (OSError) (--scheduler-timeout {timeout:g})")
    assert "Traceback" not in err and not (out / LOCK_FILE).exists()
    assert main(["campaign", str(spec), "-o", str(out), "--scheduler", "foo:bar"]) == 2
    err = capsys.readouterr().err
    assert err.splitlines()[-1].startswith("nonholo-ctrl campaign: scheduler (--scheduler) 'foo:bar' is not a "
                                           "Dask scheduler address (tcp://HOST:PORT)")
    with pytest.raises(SystemExit):
        main(["campaign", str(spec), "-o", str(out), "--scheduler-timeout", "0"])
    assert "argument --scheduler-timeout: must be a positive number of seconds, got '0'" in capsys.readouterr().err


def test_full_disk_during_a_dask_run_keeps_the_finished_tasks_and_closes_the_cluster(tmp_path, monkeypatch):
    import errno
    import multiprocessing
    import os
    import time

    from nonholo_ctrl.campaign import store

    spec = from_dict({"law": "circle", "horizon": 0.5, "dt": 0.01, "chunk": 2, "starts": {"kind": "ring", "n": 12}})
    real_fsync, calls = os.fsync, []

    def full_after_three(fd: int) -> None:   # campaign.json, then two task files
        calls.append(fd)
        if len(calls) > 3:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        real_fsync(fd)

    before = {p.pid for p in multiprocessing.active_children()}
    monkeypatch.setattr(store.os, "fsync", full_after_three)
    with pytest.raises(store.WriteError, match=r"^cannot write .*\.parquet: No space left on device$"):
        run_campaign(spec, tmp_path, n_workers=1)
    monkeypatch.setattr(store.os, "fsync", real_fsync)
    assert len(store.task_files(tmp_path)) == 2 and not (tmp_path / LOCK_FILE).exists()
    assert not [p for p in tmp_path.rglob("*") if p.name.endswith(".tmp")]
    deadline = time.monotonic() + scaled(10)
    while {p.pid for p in multiprocessing.active_children()} - before and time.monotonic() < deadline:
        time.sleep(0.1)
    assert {p.pid for p in multiprocessing.active_children()} <= before   # the LocalCluster is closed
    resumed = run_campaign(spec, tmp_path, scheduler="serial")
    assert (resumed.computed, resumed.skipped) == (4, 2)


def test_local_cluster_with_backend_c_equals_serial_numpy(tmp_path, monkeypatch):
    """A campaign with backend "c" on a LocalCluster of two worker processes (noisy cells included): the final
    states and metrics of the serial numpy campaign to 1e-10, and the native kernel built once for the machine
    (one library in the shared cache, whichever worker built it)."""
    import numpy as np

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))  # the workers inherit it
    base = {"law": "circle", "horizon": 2.0, "dt": 0.01, "method": "exact", "seed": 9, "chunk": 10,
            "grid": {"noise": [0.0, 0.01], "law": {"k": [2.0, 4.6]}},
            "starts": {"kind": "box", "n": 30, "low": [-1.0, -1.0, -3.0], "high": [1.0, 1.0, 3.0]}}
    numpy_run = run_campaign(from_dict({**base, "backend": "numpy"}), tmp_path / "numpy", scheduler="serial")
    c_run = run_campaign(from_dict({**base, "backend": "c"}), tmp_path / "c", n_workers=2)
    assert c_run.computed == 12 and c_run.failed == 0
    a, b = numpy_run.results.sort_by([("cell", "ascending"), ("start", "ascending")]), \
        c_run.results.sort_by([("cell", "ascending"), ("start", "ascending")])
    assert a.num_rows == b.num_rows == 4 * 30
    for name in ("qf_x", "qf_y", "qf_theta", "settle_time"):
        np.testing.assert_allclose(b.column(name).to_numpy(), a.column(name).to_numpy(), rtol=0, atol=1e-10)
    assert len(list((tmp_path / "cache" / "nonholo-ctrl" / "kernels").glob("*.so"))) == 1
