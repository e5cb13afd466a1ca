"""Every complete Python snippet of the README (a ```python block) runs as written: a user copies them.

Fragments that need files or a cluster the reader has (```py blocks) are not run here; their calls are tested in
the test files of their parts. The ```bash commands that run here in seconds (FMU export, simulate) run too.
"""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"
SNIPPETS = re.findall(r"```python\n(.*?)```", README.read_text(), re.S)


@pytest.mark.parametrize("index", range(len(SNIPPETS)))
def test_readme_snippet_runs(index, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    exec(compile(SNIPPETS[index], f"README.md snippet {index + 1}", "exec"), {"__name__": "readme_snippet"})


def test_there_are_snippets():
    assert len(SNIPPETS) >= 4


def _shell_commands(prefixes: tuple[str, ...]) -> list[str]:
    """The README's ```bash lines (continuations joined, comments dropped) that start with one of ``prefixes``."""
    commands = []
    for block in re.findall(r"```bash\n(.*?)```", README.read_text(), re.S):
        for line in block.replace("\\\n", " ").splitlines():
            line = line.split("  #")[0].strip()
            if line.startswith(prefixes):
                commands.append(line)
    return commands


#: The shell commands that run here in seconds, in a scratch folder (the rest need a cluster, a vehicle or a port).
RUNNABLE = ("nonholo-ctrl fmu export ", "nonholo-ctrl simulate ")
SHELL = _shell_commands(RUNNABLE)


def test_there_are_shell_commands():
    assert len(SHELL) >= 9


#: The first command of each kind runs as the console script in its own process, as a user types it; the others
#: call the script's entry point (``nonholo_ctrl.cli.main``) in this process, which spares an interpreter start-up
#: each (about 1.5 s).
AS_A_PROCESS = {next(c for c in SHELL if c.startswith(prefix)) for prefix in RUNNABLE}


@pytest.mark.parametrize("command", SHELL)
def test_readme_shell_command_runs(command, tmp_path, monkeypatch, capsys):
    argv = shlex.split(command)
    if command in AS_A_PROCESS:
        script = Path(sys.executable).with_name("nonholo-ctrl")
        done = subprocess.run([str(script), *argv[1:]], cwd=tmp_path, capture_output=True, text=True, timeout=300,
                              env={**os.environ, "MPLBACKEND": "Agg"})
        code, err = done.returncode, done.stderr
    else:
        from nonholo_ctrl.cli import main

        monkeypatch.chdir(tmp_path)
        try:
            code = main(argv[1:])
        except SystemExit as exc:
            code = exc.code
        err = capsys.readouterr().err
    assert code == 0, err
    for flag in ("-o", "--csv", "--plot"):
        if flag in argv:
            out = tmp_path / argv[argv.index(flag) + 1]
            assert out.is_file() and out.stat().st_size > 0, out
