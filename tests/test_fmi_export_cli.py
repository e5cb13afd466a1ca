"""``nonholo-ctrl fmu export`` refusals: one line naming the option, exit 2, no traceback, nothing half-written."""

import os
import subprocess
import sys

import pytest
from timing import scaled

from nonholo_ctrl.fmi import exporter


def _cli(args, cwd, env=None):
    proc = subprocess.run([sys.executable, "-m", "nonholo_ctrl.cli", "fmu", "export", "circle", *args],
                          capture_output=True, text=True, cwd=cwd, env={**os.environ, **(env or {})},
                          timeout=scaled(120))
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    return proc.returncode, lines, proc.stdout


def _tree(folder):
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))


@pytest.mark.parametrize(("case", "expected"), [
    ("under_file", "regular is a regular file, not a folder"),
    ("onto_dir", "is an existing directory"),
    ("proc", "-o /proc/nonholo-test.fmu: cannot write it"),
    ("proc_subfolder", "-o /proc/nonholo-none/x.fmu: cannot write it"),
    ("read_only", "is not writable"),
])
def test_unwritable_output_is_one_line_and_exit_2(tmp_path, case, expected):
    """-o under a regular file, onto an existing directory, into /proc (no files can be made there) or a folder
    without write permission: exit 2, one stderr line naming -o, no traceback, the folder unchanged."""
    (tmp_path / "regular").write_text("keep")
    (tmp_path / "dir").mkdir()
    (tmp_path / "dir" / "inside").write_text("keep")
    locked = tmp_path / "locked"
    locked.mkdir()
    target = {"under_file": "regular/x.fmu", "onto_dir": "dir", "proc": "/proc/nonholo-test.fmu",
              "proc_subfolder": "/proc/nonholo-none/x.fmu", "read_only": "locked/x.fmu"}[case]
    if case == "read_only":
        if os.geteuid() == 0:
            pytest.skip("root writes into a folder without write permission")
        locked.chmod(0o555)
    before = _tree(tmp_path)
    try:
        rc, lines, out = _cli(["-o", target], tmp_path)
    finally:
        locked.chmod(0o755)
    assert rc == 2 and out == ""
    assert len(lines) == 1 and "-o" in lines[0] and expected in lines[0], lines
    assert "Traceback" not in lines[0]
    assert _tree(tmp_path) == before and (tmp_path / "regular").read_text() == "keep"


def test_tiny_dt_is_refused(tmp_path):
    """--dt 1e-300 (and anything below 1e-6 s): exit 2, one line naming --dt; nothing written."""
    rc, lines, _ = _cli(["-o", "x.fmu", "--dt", "1e-300"], tmp_path)
    assert rc == 2 and len(lines) == 1 and "argument --dt: --dt must be at least 1e-06 s" in lines[0], lines
    assert _tree(tmp_path) == []
    with pytest.raises(ValueError, match="dt must be at least 1e-06 s"):
        exporter.export("circle", tmp_path / "x.fmu", dt=5e-7)


def test_missing_compiler_is_one_line_and_exit_2(tmp_path):
    """PATH without gcc (and no CC): exit 2 (not 1), one line saying what is missing; nothing written."""
    env = {"PATH": str(tmp_path / "empty-bin"), "CC": ""}
    rc, lines, _ = _cli(["-o", "x.fmu"], tmp_path, env)
    assert rc == 2 and lines == ["nonholo-ctrl fmu export: no C compiler: FMU export needs gcc on PATH (or CC set "
                                 "to a C compiler)"]
    assert _tree(tmp_path) == []


def test_a_failed_write_leaves_nothing(tmp_path, monkeypatch):
    """The .fmu is written to a temporary file beside it and renamed: when the rename fails, neither the FMU nor
    the temporary file remains; an existing FMU of that name stays as it was."""
    old = tmp_path / "circle.fmu"
    old.write_bytes(b"previous")

    def fail(src, dst):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(exporter.os, "replace", fail)
    with pytest.raises(OSError, match="No space left"):
        exporter.export("circle", old)
    assert _tree(tmp_path) == ["circle.fmu"] and old.read_bytes() == b"previous"
