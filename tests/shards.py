"""Run the default test suite as a few pytest processes side by side (what ``bash run.sh test`` runs).

Much of the suite waits on real time (MAVLink drives at real speed, peers' sessions, subprocesses starting), so
two cores run three or four pytest processes in less wall time than one. The test files are dealt to
``--shards`` processes by their measured seconds (``tests/durations.json``, largest first to the least loaded
process); files that use fixed ports or shared files (``TOGETHER``) stay in one process, and so do the files of
the session's quick demo run (``QUICK_DEMO``). The processes share one folder of compiled FMUs
(``$NONHOLO_TEST_FMU_DIR``, fresh per run): each FMU is compiled once per run. Every process gets its
own ``--basetemp``; each one's output goes to ``<log-dir>/shard-K.log`` and its last lines are printed when it
fails. The exit status is 0 when every process passed (a process that selected no test counts as passed unless
all did: 5), else the first failing process's status.

    python tests/shards.py [--shards N] [--log-dir DIR] [--write-durations] [-- PYTEST ARGS]

``--write-durations`` rewrites ``tests/durations.json`` from this run's per-test durations (run it after adding
or changing a heavy test so the next runs stay balanced).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
DURATIONS = HERE / "durations.json"
#: Files that must not run at the same time as each other (fixed loopback ports 14550/14551/14560 of the README's
#: and the hil scripts' commands): dealt to one process together.
TOGETHER = ("test_readme_snippets.py", "test_mavlink_hil.py", "test_mavlink_cli.py", "test_readme_numbers.py")
#: Files sharing the session's quick demo run (conftest.quick_demo, Figure objects in memory): one process, one run.
QUICK_DEMO = ("test_figures.py", "test_chapter4_demo.py", "test_chapter6_demo.py", "test_demo_chapter3.py")
#: Groups of files dealt to one process each.
GROUPS = (TOGETHER, QUICK_DEMO)
#: Seconds assumed for a file not in durations.json yet.
DEFAULT_SECONDS = 5.0
#: pytest's exit status when a process selected no test.
NO_TESTS = 5
_DURATION = re.compile(r"^\s*([0-9.]+)s (?:call|setup|teardown)\s+(tests/[^:]+)::")


def deal(files: list[str], seconds: dict[str, float], shards: int) -> list[list[str]]:
    """The files dealt to ``shards`` processes: each of :data:`GROUPS` as one item, then largest first to the
    process with the fewest seconds so far.

    Parameters
    ----------
    files : list of str
        Test file names (``test_x.py``).
    seconds : dict
        Measured seconds per file name; missing files count :data:`DEFAULT_SECONDS`.
    shards : int
        The number of processes (at least 1).

    Returns
    -------
    list of list of str
        One list of file names per process (empty lists dropped).
    """
    grouped = {f for group in GROUPS for f in group}
    items = [([f], seconds.get(f, DEFAULT_SECONDS)) for f in files if f not in grouped]
    for group in GROUPS:
        members = [f for f in files if f in group]
        if members:
            items.append((members, sum(seconds.get(f, DEFAULT_SECONDS) for f in members)))
    items.sort(key=lambda item: -item[1])
    loads = [0.0] * shards
    dealt: list[list[str]] = [[] for _ in range(shards)]
    for names, cost in items:
        k = loads.index(min(loads))
        dealt[k].extend(names)
        loads[k] += cost
    return [d for d in dealt if d]


def file_seconds(logs: list[Path]) -> dict[str, float]:
    """Per-file seconds summed from the ``--durations=0`` sections of the logs.

    Parameters
    ----------
    logs : list of Path
        The shards' logs.

    Returns
    -------
    dict
        File name -> seconds (rounded to 0.1 s).
    """
    total: dict[str, float] = {}
    for log in logs:
        for line in log.read_text(errors="replace").splitlines():
            m = _DURATION.match(line)
            if m:
                name = Path(m.group(2)).name
                total[name] = total.get(name, 0.0) + float(m.group(1))
    return {k: round(v, 1) for k, v in sorted(total.items())}


def wait_with_cpu(proc: subprocess.Popen) -> tuple[int, float]:
    """Wait for ``proc`` and tell how much CPU it used.

    Parameters
    ----------
    proc : subprocess.Popen
        A started process (its ``returncode`` is set here).

    Returns
    -------
    tuple
        (exit status, CPU seconds, user + system, of the process and of every process it waited for: its tests'
        subprocesses, compilers and cluster workers).
    """
    _, status, usage = os.wait4(proc.pid, 0)
    proc.returncode = os.waitstatus_to_exitcode(status)
    return proc.returncode, usage.ru_utime + usage.ru_stime


def main(argv: list[str] | None = None) -> int:
    """Run the shards and report.

    Parameters
    ----------
    argv : list of str, optional
        The arguments (default ``sys.argv[1:]``); everything after ``--`` goes to every pytest process.

    Returns
    -------
    int
        0 when every process passed, else the first failing status.
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    extra: list[str] = []
    if "--" in argv:
        i = argv.index("--")
        argv, extra = argv[:i], argv[i + 1:]
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--shards", type=int, default=int(os.environ.get("NONHOLO_TEST_SHARDS", "3")),
                        help="pytest processes side by side (default 3, or $NONHOLO_TEST_SHARDS)")
    parser.add_argument("--log-dir", type=Path, default=None, help="where shard-K.log go (default a temp folder)")
    parser.add_argument("--write-durations", action="store_true", help="rewrite tests/durations.json from this run")
    args = parser.parse_args(argv)
    if args.shards < 1:
        parser.error(f"--shards must be at least 1, got {args.shards}")
    seconds = json.loads(DURATIONS.read_text()) if DURATIONS.exists() else {}
    files = sorted(p.name for p in HERE.glob("test_*.py"))
    dealt = deal(files, seconds, args.shards)
    log_dir = args.log_dir or Path(tempfile.mkdtemp(prefix="nonholo-shards-"))
    log_dir.mkdir(parents=True, exist_ok=True)
    durations = ["--durations=0"] if args.write_durations else []
    # the processes share one folder of compiled FMUs (conftest.fmus): each FMU is compiled once per run
    env = {**os.environ, "NONHOLO_TEST_FMU_DIR": tempfile.mkdtemp(prefix="fmus-", dir=log_dir)}
    start = time.perf_counter()
    procs = []
    for k, names in enumerate(dealt):
        log = log_dir / f"shard-{k}.log"
        cmd = [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", f"--basetemp={log_dir / f'tmp-{k}'}",
               *durations, *extra, *(str(HERE / n) for n in names)]
        out = log.open("w")
        procs.append((k, names, log, out, subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT,
                                                          cwd=HERE.parent, env=env)))
        planned = sum(seconds.get(n, DEFAULT_SECONDS) for n in names)
        print(f"shard {k}: {len(names)} files, about {planned:.0f} s measured alone -> {log}", flush=True)
    status, empty, cpu = 0, 0, 0.0
    for k, _names, log, out, proc in procs:
        rc, used = wait_with_cpu(proc)
        cpu += used
        out.close()
        lines = log.read_text(errors="replace").splitlines()
        summary = next((line for line in reversed(lines) if re.search(r"\b(passed|failed|error)", line)), "")
        print(f"shard {k}: exit {rc}: {summary.strip('= ')}; {used:.0f} s CPU", flush=True)
        if rc == NO_TESTS:  # a -k or -m that selects nothing in this shard's files
            empty += 1
        elif rc != 0:
            print("\n".join(lines[-40:]), flush=True)
            status = status or rc
    if empty == len(procs):
        status = NO_TESTS
    wall = time.perf_counter() - start
    # CPU / wall below the core count: the shards spent that share of the run waiting (sockets, sleeps, peers)
    print(f"all shards: {wall:.1f} s wall, {cpu:.0f} s CPU ({cpu / wall:.2f} cores busy on average of "
          f"{os.cpu_count()})", flush=True)
    if args.write_durations and status == 0:
        DURATIONS.write_text(json.dumps(file_seconds([p[2] for p in procs]), indent=1) + "\n")
        print(f"wrote {DURATIONS}", flush=True)
    return status


if __name__ == "__main__":
    raise SystemExit(main())
