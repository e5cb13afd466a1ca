"""The test-suite sharder (tests/shards.py): files dealt by measured seconds, the fixed-port files kept together."""

import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import shards


def test_files_are_dealt_largest_first_to_the_least_loaded_process():
    seconds = {"test_a.py": 100.0, "test_b.py": 60.0, "test_c.py": 50.0, "test_d.py": 10.0}
    dealt = shards.deal(sorted(seconds), seconds, 2)
    loads = sorted(sum(seconds[f] for f in d) for d in dealt)
    assert loads == [110.0, 110.0]
    assert sorted(f for d in dealt for f in d) == sorted(seconds)


def test_fixed_port_files_stay_in_one_process_and_unknown_files_get_the_default():
    files = ["test_x.py", *shards.TOGETHER, "test_y.py"]
    dealt = shards.deal(files, {}, 3)
    holding = [d for d in dealt if set(shards.TOGETHER) & set(d)]
    assert len(holding) == 1 and set(shards.TOGETHER) <= set(holding[0])
    assert len(dealt) == 3 and sorted(f for d in dealt for f in d) == sorted(files)


def test_more_shards_than_files_drops_the_empty_ones():
    assert shards.deal(["test_a.py"], {"test_a.py": 1.0}, 4) == [["test_a.py"]]


def test_per_file_seconds_are_summed_from_the_durations_section(tmp_path):
    log = tmp_path / "shard-0.log"
    log.write_text("12.50s call     tests/test_a.py::test_one\n 0.50s setup    tests/test_a.py::test_one\n"
                   "3.00s call     tests/test_b.py::test_two[x-1]\nnot a duration line\n")
    assert shards.file_seconds([log]) == {"test_a.py": 13.0, "test_b.py": 3.0}


def test_every_group_stays_in_one_process():
    files = sorted({*shards.TOGETHER, *shards.QUICK_DEMO, "test_x.py", "test_y.py"})
    dealt = shards.deal(files, {f: 50.0 for f in files}, 4)
    for group in shards.GROUPS:
        assert sum(bool(set(group) & set(d)) for d in dealt) == 1
    assert sorted(f for d in dealt for f in d) == files


def test_processes_sharing_the_fmu_folder_compile_each_fmu_once(tmp_path, monkeypatch):
    """Two sessions' caches on one folder (two shards), asking for the same FMU at once: one export, one file."""
    from conftest import _FmuCache

    from nonholo_ctrl import fmi

    calls = []

    def slow_export(model, path, fmi_version, **kwargs):
        calls.append((model, fmi_version))
        time.sleep(0.3)  # the other cache asks meanwhile and must wait for this file, not compile its own
        Path(path).write_bytes(b"fmu")
        return Path(path)

    monkeypatch.setattr(fmi, "export", slow_export)
    caches = [_FmuCache(tmp_path), _FmuCache(tmp_path)]
    with ThreadPoolExecutor(2) as pool:
        paths = list(pool.map(lambda cache: cache["circle", 2], caches))
    assert calls == [("circle", 2)]
    assert paths[0] == paths[1] and paths[0].read_bytes() == b"fmu"
    assert sorted(p.name for p in tmp_path.glob("*.fmu")) == ["circle-fmi2.fmu"]


def test_a_shards_cpu_counts_the_processes_it_waited_for():
    """The CPU of a shard includes its tests' subprocesses: a child busy for 0.4 s CPU shows in the parent's."""
    busy = "import time\nwhile time.process_time() < 0.4: pass"
    code = f"import subprocess, sys; subprocess.run([sys.executable, '-c', {busy!r}]); sys.exit(3)"
    proc = subprocess.Popen([sys.executable, "-c", code])
    rc, cpu = shards.wait_with_cpu(proc)
    assert rc == 3 and proc.poll() == 3
    assert cpu >= 0.4
