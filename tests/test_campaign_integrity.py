"""A campaign folder cannot mislabel or lose results: provenance in every task file, damaged and foreign files
recomputed (bit for bit as a clean run), another spec's folder refused, one run per folder (a lock), a full disk
or an unwritable folder in one line with every finished task kept, tasks that fail on every retry recorded."""

from __future__ import annotations

import errno
import json
import logging
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
from campaign_support import assert_bit_identical
from timing import scaled

from nonholo_ctrl import __version__
from nonholo_ctrl.campaign import SERIAL, from_dict, make_tasks, run_campaign
from nonholo_ctrl.campaign import store as store_module
from nonholo_ctrl.campaign.errors import FolderError, WriteError
from nonholo_ctrl.campaign.provenance import KEY, data_hash, spec_hash, task_hash
from nonholo_ctrl.campaign.runner import campaign_starts
from nonholo_ctrl.campaign.store import LOCK_FILE, SPEC_FILE, TASK_DIR

SPEC = {"law": "circle", "horizon": 0.5, "dt": 0.01, "method": "euler", "chunk": 10, "seed": 5,
        "law_params": {"terminal_tolerance": 0.0}, "grid": {"law": {"k": [2.3, 4.6, 9.2]}},
        "starts": {"kind": "ring", "n": 20, "radius": [0.5, 1.0]}}
N_TASKS = 3 * 2
REPO = Path(__file__).resolve().parents[1]


def spec_with(**changes):
    return from_dict({**SPEC, **changes})


@pytest.fixture(scope="module")
def clean(tmp_path_factory):
    """The reference: a clean serial run into a fresh folder."""
    return run_campaign(spec_with(), tmp_path_factory.mktemp("clean"), scheduler=SERIAL)


def files(outdir: Path) -> list[Path]:
    return sorted((outdir / TASK_DIR).glob("*.parquet"))


def temporaries(outdir: Path) -> list[Path]:
    return [p for p in Path(outdir).rglob("*") if p.name.endswith(".tmp")]


def test_every_task_file_carries_its_provenance_and_a_data_checksum(clean):
    spec = clean.spec
    starts = campaign_starts(spec)
    digest = spec_hash(spec, starts)
    tasks = make_tasks(spec, starts)
    assert [p.name for p in files(clean.outdir)] == [f"{t.key}.parquet" for t in tasks]
    for task, path in zip(tasks, files(clean.outdir), strict=True):
        table = pq.read_table(path)
        record = json.loads(table.schema.metadata[KEY])
        assert record == {"key": task.key, "task_hash": task_hash(task, digest), "spec_hash": digest,
                          "version": __version__, "data_sha256": data_hash(table)}
    hashes = {json.loads(pq.read_schema(p).metadata[KEY])["task_hash"] for p in files(clean.outdir)}
    assert len(hashes) == N_TASKS
    recorded = json.loads((clean.outdir / SPEC_FILE).read_text())
    assert recorded["spec_hash"] == digest and recorded["spec"]["law"] == "circle"
    # what enters the hashes: a parameter, a start, the seed each change them
    other = spec_with(law_params={"terminal_tolerance": 1e-9})
    assert spec_hash(other, campaign_starts(other)) != digest
    assert spec_hash(spec, starts + np.array([0.0, 0.0, 1e-15])) != digest
    assert task_hash(tasks[0], digest) != task_hash(make_tasks(spec_with(seed=6), starts)[0], digest)
    # numpy values (the Python API) hash as their plain values
    as_numpy = replace(tasks[0], law_params={k: np.float64(v) for k, v in tasks[0].law_params.items()},
                       noise=np.array(tasks[0].noise))
    assert task_hash(as_numpy, digest) == task_hash(tasks[0], digest)
    assert not temporaries(clean.outdir) and not (clean.outdir / LOCK_FILE).exists()


def _flip(path: Path, at: float) -> None:
    data = bytearray(path.read_bytes())
    i = int(len(data) * at)
    data[i: i + 8] = bytes(b ^ 0xFF for b in data[i: i + 8])
    path.write_bytes(bytes(data))


def test_damaged_and_swapped_files_are_counted_logged_and_recomputed_bit_for_bit(clean, tmp_path, caplog):
    first = run_campaign(spec_with(), tmp_path, scheduler=SERIAL)
    assert (first.computed, first.skipped, first.damaged) == (N_TASKS, 0, 0)
    paths = files(tmp_path)
    _flip(paths[0], 0.3)                                 # flipped bytes in the data pages
    shutil.copyfile(paths[2], paths[1])                  # a task file replaced by a copy of another
    paths[3].write_bytes(paths[3].read_bytes()[:-100])   # truncated (the footer is gone)
    table = pq.read_table(paths[4])                      # data changed, metadata kept: the checksum says so
    qf = table.column("qf_x").to_numpy().copy()
    qf[3] += 1e-12
    pq.write_table(table.set_column(table.column_names.index("qf_x"), "qf_x", [qf]), paths[4])
    untouched = [paths[i].stat().st_mtime_ns for i in (2, 5)]
    with caplog.at_level(logging.WARNING, logger="nonholo_ctrl.campaign"):
        again = run_campaign(spec_with(), tmp_path, scheduler=SERIAL)
    assert (again.computed, again.skipped, again.damaged) == (4, 2, 4)
    lines = [r.getMessage() for r in caplog.records if "recomputed" in r.getMessage()]
    assert len(lines) == 4 and all("\n" not in line for line in lines)
    assert lines[0].startswith(f"{paths[0]}: unreadable (OSError: could not verify page integrity")
    assert lines[1] == f"{paths[1]}: made for another task (c00001-k00000): recomputed"
    assert lines[2].startswith(f"{paths[3]}: unreadable (ArrowInvalid:")
    assert lines[3] == f"{paths[4]}: its data fail their checksum: recomputed"
    assert [paths[i].stat().st_mtime_ns for i in (2, 5)] == untouched   # the intact files were reused as they were
    assert_bit_identical(again.results, clean.results)
    assert_bit_identical(again.summary, clean.summary)
    assert not temporaries(tmp_path)


def test_mislabel_scenario_another_spec_into_a_folder_without_its_record(clean, tmp_path):
    """The probe's case: spec k = 2.3 / 4.6 / 9.2 run, campaign.json removed, spec k = 1 / 2 / 3 run into it."""
    run_campaign(spec_with(), tmp_path, scheduler=SERIAL)
    (tmp_path / SPEC_FILE).unlink()
    other = spec_with(grid={"law": {"k": [1.0, 2.0, 3.0]}})
    before = {p.name: p.read_bytes() for p in files(tmp_path)}
    with pytest.raises(FolderError, match=r"no campaign.json and holds another campaign's results "
                                          r"\(tasks/c00000-k00000.parquet was made by spec") as info:
        run_campaign(other, tmp_path, scheduler=SERIAL)
    assert "\n" not in str(info.value)
    assert {p.name: p.read_bytes() for p in files(tmp_path)} == before   # nothing touched
    with pytest.raises(FolderError, match="no_overwrite forbids replacing it; 5 more"):
        run_campaign(other, tmp_path, scheduler=SERIAL, force=True, no_overwrite=True)
    forced = run_campaign(other, tmp_path, scheduler=SERIAL, force=True)
    assert (forced.computed, forced.skipped, forced.damaged) == (N_TASKS, 0, N_TASKS)
    reference = run_campaign(other, tmp_path / "fresh", scheduler=SERIAL)
    assert_bit_identical(forced.results, reference.results)
    assert forced.summary.column("law.k").to_pylist() == [1.0, 2.0, 3.0]
    # the old k = 2.3 ... results are not what is reported for k = 1 ...
    old = clean.summary.column("median_effort").to_numpy()
    assert not np.array_equal(forced.summary.column("median_effort").to_numpy(), old)
    # and the folder now records the new spec: the old one is refused in turn
    with pytest.raises(FolderError, match=r"law_params|grid"):
        run_campaign(spec_with(), tmp_path, scheduler=SERIAL)


def test_files_of_another_spec_under_a_matching_record_are_recomputed_or_refused(clean, tmp_path):
    other = spec_with(grid={"law": {"k": [1.0, 2.0, 3.0]}})
    run_campaign(other, tmp_path, scheduler=SERIAL)
    shutil.copyfile(files(clean.outdir)[0], files(tmp_path)[0])   # a copy from another campaign's folder
    with pytest.raises(FolderError, match=r"c00000-k00000.parquet cannot be reused \(made by another spec"):
        run_campaign(other, tmp_path, scheduler=SERIAL, no_overwrite=True)
    again = run_campaign(other, tmp_path, scheduler=SERIAL)
    assert (again.computed, again.damaged) == (1, 1)
    assert_bit_identical(again.results, run_campaign(other, tmp_path / "fresh", scheduler=SERIAL).results)


def test_a_second_run_into_the_folder_is_refused_while_the_first_holds_the_lock(tmp_path):
    seen = {}

    def second_run(done: int, total: int) -> None:
        if done == 2 and not seen:
            lock = (tmp_path / LOCK_FILE).read_text()
            with pytest.raises(FolderError, match=rf"in use by another campaign \(pid {os.getpid()} on ") as info:
                run_campaign(spec_with(), tmp_path, scheduler=SERIAL)
            seen.update(lock=lock, message=str(info.value))

    result = run_campaign(spec_with(), tmp_path, scheduler=SERIAL, progress=second_run)
    assert result.computed == N_TASKS and seen["lock"].startswith(f"{os.getpid()} on ")
    assert "\n" not in seen["message"] and not (tmp_path / LOCK_FILE).exists()


def test_the_lock_is_released_on_an_exception_and_a_dead_holder_s_lock_is_taken_over(clean, tmp_path):
    def boom(done: int, total: int) -> None:
        if done == 3:
            raise RuntimeError("boom")

    with pytest.raises(RuntimeError, match="boom"):
        run_campaign(spec_with(), tmp_path, scheduler=SERIAL, progress=boom)
    assert not (tmp_path / LOCK_FILE).exists() and len(files(tmp_path)) == 3
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait(timeout=scaled(30))
    (tmp_path / LOCK_FILE).write_text(f"{dead.pid} on this host\n")   # left by a process that was killed
    resumed = run_campaign(spec_with(), tmp_path, scheduler=SERIAL)
    assert (resumed.computed, resumed.skipped) == (N_TASKS - 3, 3)
    assert_bit_identical(resumed.results, clean.results)
    assert not (tmp_path / LOCK_FILE).exists()


def _cli(*args: str, preexec=None, ready: bool = False) -> subprocess.Popen:
    """``nonholo-ctrl campaign ARGS`` in a subprocess; with ``ready`` it imports everything first and starts the
    command when a line arrives on its stdin."""
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    start = (["-c", "import sys, distributed; from nonholo_ctrl.cli import main; print('ready', flush=True); "
                    "sys.stdin.readline(); sys.exit(main(sys.argv[1:]))"] if ready else ["-m", "nonholo_ctrl.cli"])
    return subprocess.Popen([sys.executable, *start, "campaign", *args], env=env, stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=preexec)


def _spec_file(tmp_path: Path, **changes) -> Path:
    path = tmp_path / "spec.json.toml"
    data = {**SPEC, **changes}
    lines = [f"{k} = {json.dumps(v)}" for k, v in data.items() if not isinstance(v, dict)]
    lines += ["[law_params]", *(f"{k} = {json.dumps(v)}" for k, v in data["law_params"].items())]
    lines += ["[grid.law]", *(f"{k} = {json.dumps(v)}" for k, v in data["grid"]["law"].items())]
    lines += ["[starts]", *(f"{k} = {json.dumps(v)}" for k, v in data["starts"].items())]
    path.write_text("\n".join(lines) + "\n")
    return path


def test_cli_second_run_refused_and_sigterm_ends_the_first_releasing_the_lock(clean, tmp_path):
    spec_file = _spec_file(tmp_path, horizon=60.0, chunk=2)   # 30 tasks of 6,000 steps, 0.3 s each when idle
    out = tmp_path / "out"
    second = _cli(str(spec_file), "-o", str(out), "--scheduler", "serial", ready=True)
    assert second.stdout.readline() == "ready\n"   # imported: it starts at once when told
    proc = _cli(str(spec_file), "-o", str(out), "--scheduler", "serial")
    try:
        deadline = time.monotonic() + scaled(60)
        while len(files(out)) < 2 and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.02)
        assert proc.poll() is None and (out / LOCK_FILE).exists()
        _, second_err = second.communicate("go\n", timeout=scaled(60))   # a second process, same folder
        assert second.returncode == 3 and proc.poll() is None
        assert second_err == (f"nonholo-ctrl campaign: -o {out}: {out} is in use by another campaign (pid "
                              f"{proc.pid} on {socket.gethostname()} holds {out / LOCK_FILE}): wait for it to end or "
                              f"use another folder\n")
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=scaled(60))
    finally:
        for p in (proc, second):
            if p.poll() is None:
                p.kill()
                p.communicate()
    assert proc.returncode == 128 + signal.SIGTERM
    assert "interrupted: finished tasks are kept" in err
    kept = len(files(out))
    assert 2 <= kept < 30 and not (out / LOCK_FILE).exists() and not temporaries(out)
    spec = from_dict({**SPEC, "horizon": 60.0, "chunk": 2})   # what a rerun would reuse: every file kept, intact
    starts = campaign_starts(spec)
    usable, unusable = store_module.inspect(out, make_tasks(spec, starts), spec_hash(spec, starts))
    assert (len(usable), unusable) == (kept, [])


def test_a_full_disk_ends_in_one_line_keeping_every_finished_task(clean, tmp_path, monkeypatch):
    real_fsync, calls = os.fsync, []

    def full_after_four(fd: int) -> None:   # campaign.json, then three task files, then ENOSPC
        calls.append(fd)
        if len(calls) > 4:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        real_fsync(fd)

    monkeypatch.setattr(store_module.os, "fsync", full_after_four)
    with pytest.raises(WriteError) as info:
        run_campaign(spec_with(), tmp_path, scheduler=SERIAL)
    monkeypatch.setattr(store_module.os, "fsync", real_fsync)
    message = str(info.value)
    assert info.value.errno == errno.ENOSPC and "\n" not in message
    assert message.startswith(f"cannot write {tmp_path / TASK_DIR / 'c00001-k00001.parquet'}: No space left")
    assert len(files(tmp_path)) == 3 and not temporaries(tmp_path) and not (tmp_path / LOCK_FILE).exists()
    resumed = run_campaign(spec_with(), tmp_path, scheduler=SERIAL)
    assert (resumed.computed, resumed.skipped, resumed.damaged) == (N_TASKS - 3, 3, 0)
    assert_bit_identical(resumed.results, clean.results)


def _file_size_limit(limit: int):
    def apply() -> None:
        import resource

        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)   # a write over the limit fails with EFBIG instead
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
    return apply


def test_cli_file_size_limit_and_unwritable_folder_end_in_one_line(clean, tmp_path):
    spec_file = _spec_file(tmp_path)
    biggest_task = max(p.stat().st_size for p in files(clean.outdir))
    limit = biggest_task + 4096   # every task file fits, the figures (PNG, > 30 KB) do not
    out = tmp_path / "out"
    proc = _cli(str(spec_file), "-o", str(out), "--scheduler", "serial", preexec=_file_size_limit(limit))
    _, err = proc.communicate(timeout=scaled(120))
    assert proc.returncode == 5, err
    assert "Traceback" not in err
    last = err.strip().splitlines()[-1]
    assert last.startswith("nonholo-ctrl campaign: cannot write ") and "File too large" in last
    assert "every task written before is kept" in last
    assert len(files(out)) == N_TASKS and not temporaries(out) and not (out / LOCK_FILE).exists()
    assert_bit_identical(run_campaign(spec_with(), out, scheduler=SERIAL).results, clean.results)
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    proc = _cli(str(spec_file), "-o", str(blocker / "out"), "--scheduler", "serial")
    _, err = proc.communicate(timeout=scaled(120))
    assert proc.returncode == 5
    assert err.strip() == (f"nonholo-ctrl campaign: cannot write {blocker / 'out'}: Not a directory; every task "
                           f"written before is kept in {blocker / 'out'}")


FAILING = {"law": "polar", "horizon": 1000.0, "dt": 1.0, "method": "euler", "chunk": 3, "retries": 1,
           "grid": {"law": {"k_rho": [1.0, 3.0]}}, "starts": {"kind": "ring", "n": 6}}


@pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning", "ignore:invalid value:RuntimeWarning")
def test_a_task_failing_on_every_retry_is_recorded_and_the_others_finish(tmp_path, caplog):
    """Polar law, Euler, dt = 1 s: k_rho = 3 diverges (FloatingPointError), k_rho = 1 converges."""
    with caplog.at_level(logging.WARNING, logger="nonholo_ctrl.campaign"):
        result = run_campaign(from_dict(FAILING), tmp_path, scheduler=SERIAL)
    assert result.failed == 2 and result.computed == 4
    assert result.failures.column("cell").to_pylist() == [1, 1]
    assert result.failures.column("first_start").to_pylist() == [0, 3]
    assert all(e.startswith("FloatingPointError: the simulation produced non-finite values")
               for e in result.failures.column("error").to_pylist())
    assert pq.read_table(tmp_path / "failures.parquet").equals(result.failures)
    summary = result.summary.to_pydict()
    assert summary["failed"] == [0, 6] and summary["simulated"] == [6, 0]
    assert summary["median_final_position_error"][0] < 1e-100 and np.isnan(summary["fraction_converged"][1])
    assert result.results.num_rows == 6 and set(result.results.column("cell").to_pylist()) == {0}
    md = result.markdown()
    assert "| law.k_rho [1/s] | failed [starts] | converged [fraction] |" in md
    assert "- cell 1 (law.k_rho = 3), starts 0-2: FloatingPointError: the simulation produced" in md
    lines = [r.getMessage() for r in caplog.records if "failed on every retry" in r.getMessage()]
    assert len(lines) == 2 and "c00001-k00000 (cell 1)" in lines[0]


def test_cli_exit_code_says_some_tasks_failed(tmp_path):
    spec_file = tmp_path / "failing.toml"
    spec_file.write_text('law = "polar"\nhorizon = 1000.0\ndt = 1.0\nmethod = "euler"\nchunk = 3\nretries = 0\n'
                         '[grid.law]\nk_rho = [1.0, 3.0]\n[starts]\nkind = "ring"\nn = 6\n')
    proc = _cli(str(spec_file), "-o", str(tmp_path / "out"), "--scheduler", "serial")
    out, err = proc.communicate(timeout=scaled(120))
    assert proc.returncode == 4 and "Traceback" not in err
    assert err.strip().splitlines()[-1] == ("nonholo-ctrl campaign: 2 of 4 tasks failed on every retry (listed "
                                            "under the table and in failures.parquet); the others finished")
    assert "| 3 | 6 | – |" in out and (tmp_path / "out" / "convergence.png").stat().st_size > 0


def test_cli_mislabel_scenario_refuses_in_one_line_then_force_recomputes(tmp_path, capsys):
    from nonholo_ctrl.cli import main

    out = tmp_path / "out"
    assert main(["campaign", str(_spec_file(tmp_path)), "-o", str(out), "--scheduler", "serial"]) == 0
    (out / SPEC_FILE).unlink()
    other = _spec_file(tmp_path, grid={"law": {"k": [1.0, 2.0, 3.0]}})
    capsys.readouterr()
    assert main(["campaign", str(other), "-o", str(out), "--scheduler", "serial"]) == 3
    err = capsys.readouterr().err
    assert err.splitlines()[-1].startswith(f"nonholo-ctrl campaign: -o {out}: {out} has no campaign.json and holds "
                                           f"another campaign's results (tasks/c00000-k00000.parquet was made by")
    assert "Traceback" not in err
    assert main(["campaign", str(other), "-o", str(out), "--scheduler", "serial", "--force"]) == 0
    captured = capsys.readouterr()
    assert f"{N_TASKS} tasks computed, 0 already written, {N_TASKS} task files could not be reused" in captured.err
    rows = [line for line in captured.out.splitlines() if line.startswith("| ") and "[" not in line]
    assert [row.split(" | ")[0] for row in rows] == ["| 1", "| 2", "| 3"]


def test_a_start_file_counts_by_content_not_by_path(tmp_path):
    starts = campaign_starts(spec_with())
    np.save(tmp_path / "a.npy", starts)
    np.save(tmp_path / "b.npy", starts)                 # the same starts under another name
    np.save(tmp_path / "c.npy", starts * 1.001)         # other starts
    by_file = {name: {**SPEC, "starts": {"kind": "file", "n": 20, "path": str(tmp_path / name)}}
               for name in ("a.npy", "b.npy", "c.npy")}
    first = run_campaign(from_dict(by_file["a.npy"]), tmp_path / "out", scheduler=SERIAL)
    same = run_campaign(from_dict(by_file["b.npy"]), tmp_path / "out", scheduler=SERIAL)
    assert (first.computed, same.computed, same.skipped) == (N_TASKS, 0, N_TASKS)
    with pytest.raises(FolderError, match=r"holds a different campaign \(the starts differ"):
        run_campaign(from_dict(by_file["c.npy"]), tmp_path / "out", scheduler=SERIAL)
