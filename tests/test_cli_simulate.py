"""`nonholo-ctrl simulate` run as a user would: the console script in a subprocess."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from nonholo_ctrl import CircleStabilizer, Unicycle, __version__, simulate
from nonholo_ctrl.cli import main
from nonholo_ctrl.registry import LAWS

SCRIPT = Path(sys.executable).parent / "nonholo-ctrl"


def cli(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    cmd = [str(SCRIPT)] if SCRIPT.exists() else [sys.executable, "-m", "nonholo_ctrl.cli"]
    return subprocess.run([*cmd, *args], capture_output=True, text=True, timeout=120, cwd=cwd)


def test_circle_run_writes_csv_and_plot_and_reports_the_error(tmp_path):
    proc = cli("simulate", "--law", "circle", "--start", "-0.05,1,1.5708", "--t-final", "10", "--csv", "out.csv",
               "--plot", "out.png", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    match = re.search(r"final position error ([0-9.e+-]+) m, heading error ([0-9.e+-]+) rad", proc.stdout)
    assert match, proc.stdout
    data = np.loadtxt(tmp_path / "out.csv", delimiter=",", skiprows=1)
    header = (tmp_path / "out.csv").read_text().splitlines()[0]
    assert header == "time,x,y,theta,v,omega"
    ref = simulate(Unicycle(), CircleStabilizer(), [-0.05, 1.0, 1.5708], 10.0, 0.005)
    np.testing.assert_array_equal(data[:, 0], ref.time)
    np.testing.assert_allclose(data[:, 1:4], ref.states, rtol=0, atol=1e-15)
    assert float(match.group(1)) == pytest.approx(float(np.hypot(*ref.final()[:2])), rel=1e-3)
    png = (tmp_path / "out.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000


@pytest.mark.parametrize(("args", "needle"), [
    (("--law", "nosuch", "--start", "0,0,0"), "nosuch"),
    (("--law", "circle", "--param", "k=-1", "--start", "0,1,0"),
     "--param: k: expected a number > 0 [1/s], got '-1'"),
    (("--law", "circle", "--param", "gain=2", "--start", "0,1,0"), "no parameter 'gain'"),
    (("--law", "circle", "--start", "0,1"), "--start 0,1: Unicycle takes 3 numbers x,y,theta, got 2"),
    (("--law", "circle", "--start", "0,1,x"), "--start"),
    (("--law", "circle", "--start", "0,1,0", "--dt", "0"), "dt"),
    (("--law", "chained", "--start", "0,1,0"), "--start 0,1,0: ChainedSystem takes 4 numbers"),
    (("--law", "chained", "--goal", "1,1,0", "--start", "0,0,0,0"), "--goal"),
    (("--law", "circle", "--start", "0,1,0", "--method", "heun"), "method"),
    (("--law", "chained", "--param", "n=4", "--param", "f=sin(t)", "--start", "0,-0.1,0.1,1"), "P2"),
])
def test_bad_values_fail_with_one_line_and_status_2(args, needle, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["simulate", *args])
    assert exc.value.code == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], lines


@pytest.mark.parametrize("args", [("--law", "nosuch"), ("--law", "circle", "--param", "k=-1")])
def test_bad_values_from_the_console_script(args):
    proc = cli("simulate", *args, "--start", "0,1,0")
    assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    assert "Traceback" not in proc.stderr


def test_list_and_version(capsys):
    assert main(["simulate", "--list"]) == 0
    out = capsys.readouterr().out
    for name, spec in LAWS.items():
        assert f"  {name}: " in out
        for p in spec.params:
            assert f"      {p} = " in out
    assert "k = 4.6 [1/s]" in out  # the default and unit, from the registry
    version = cli("--version")
    assert version.returncode == 0 and version.stdout.strip() == f"nonholo-ctrl {__version__}"


def final_position_error(out: str) -> float:
    return float(re.search(r"final position error ([0-9.e+-]+)", out).group(1))


def test_f_as_an_expression(capsys):
    """The chained law's f given as text on the command line: the run equals the Python law built with it."""
    from nonholo_ctrl import ChainedStabilizer
    from nonholo_ctrl.models import ChainedSystem

    assert main(["simulate", "--law", "chained", "--param", "n=4", "--param", "f=sin(t/2)**4", "--start",
                 "0,-0.1,0.1,1", "--t-final", "30"]) == 0
    out = capsys.readouterr().out
    ref = simulate(ChainedSystem(4), ChainedStabilizer(4, f="sin(t/2)**4"), [0, -0.1, 0.1, 1], 30.0, 0.05)
    assert f"final state norm {np.linalg.norm(ref.states[-1]):.3e}" in out


def test_structural_and_goal_options(capsys):
    assert main(["simulate", "--law", "chained", "--param", "n=5", "--start", "0,-0.1,0.1,0.2,0",
                 "--t-final", "1"]) == 0
    assert "final state norm" in capsys.readouterr().out
    assert main(["simulate", "--law", "path_follower", "--param", "points=-2,0,0;-1,0,0;0,0,0", "--param",
                 "speeds=0.5,0.5", "--param", "tolerances=0.01,0.01", "--start", "-3,0.5,0", "--t-final", "20"]) == 0
    assert final_position_error(capsys.readouterr().out) < 0.05 / 8  # parked by the terminal mode
    assert main(["simulate", "--law", "circle", "--goal", "1,-1,0.5", "--start", "0,1,0", "--t-final", "20"]) == 0
    out = capsys.readouterr().out
    assert "to (1, -1, 0.5)" in out and final_position_error(out) < 0.05 / 8


def _outputs(tmp_path: Path) -> list[tuple[tuple[str, ...], str]]:
    """(arguments, expected line) of output paths the run cannot write, all known before it starts."""
    (tmp_path / "file.txt").write_text("x")
    (tmp_path / "folder").mkdir()
    missing, under_file = tmp_path / "nope" / "out.csv", tmp_path / "file.txt" / "out.png"
    return [
        (("--csv", str(missing)), f"--csv {missing}: the folder '{missing.parent}' does not exist"),
        (("--plot", str(missing.with_suffix(".png"))), f"--plot {missing.with_suffix('.png')}: the folder"),
        (("--plot", str(under_file)), f"--plot {under_file}: the folder '{under_file.parent}' is not a folder"),
        (("--csv", str(tmp_path / "folder")), f"--csv {tmp_path / 'folder'}: is a folder, not a file"),
        (("--csv", "/proc/nonholo-ctrl.csv"), "--csv /proc/nonholo-ctrl.csv: cannot write there: No such file"),
        (("--csv", "/proc/version"), "--csv /proc/version: cannot write there: "),  # EINVAL as root
        (("--plot", str(tmp_path / "out.xyz")), f"--plot {tmp_path / 'out.xyz'}: format 'xyz' is not supported"),
        (("--start", "1e308,0,0"), "--start 1e308,0,0: x = 1e+308 is outside the accepted range [-1e+06, 1e+06]"),
        (("--start", "0,nan,0"), "--start 0,nan,0: y = nan is outside the accepted range"),
        (("--start", "0,0,-inf"), "--start 0,0,-inf: theta = -inf is outside the accepted range"),
        (("--start", "0,1000000.5,0"), "--start 0,1000000.5,0: y = 1e+06 is outside the accepted range"),
    ]


def test_unwritable_outputs_and_starts_out_of_range_are_refused_before_the_run(tmp_path, capsys, monkeypatch):
    import nonholo_ctrl.cli.simulate as cli_simulate

    runs = []
    monkeypatch.setattr(cli_simulate, "simulate", lambda *a, **k: runs.append(a))
    for args, line in _outputs(tmp_path):
        start = () if "--start" in args else ("--start", "0,1,0")
        with pytest.raises(SystemExit) as exc:
            main(["simulate", "--law", "circle", *start, *args, "--t-final", "0.01"])
        lines = capsys.readouterr().err.strip().splitlines()
        assert exc.value.code == 2 and len(lines) == 1 and lines[0].startswith(f"nonholo-ctrl: error: {line}"), lines
    assert runs == []
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file.txt", "folder"]


def test_start_range_boundary_runs_and_a_failed_write_is_one_line(tmp_path, capsys, monkeypatch):
    out = tmp_path / "out.csv"
    assert main(["simulate", "--law", "circle", "--start", "1e6,-1e6,0", "--t-final", "0.01", "--csv", str(out)]) == 0
    assert np.loadtxt(out, delimiter=",", skiprows=1)[0, 1:3].tolist() == [1e6, -1e6]
    capsys.readouterr()

    def full(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(np, "savetxt", full)
    with pytest.raises(SystemExit) as exc:
        main(["simulate", "--law", "circle", "--start", "0,1,0", "--t-final", "0.01", "--csv", str(out)])
    lines = capsys.readouterr().err.strip().splitlines()
    assert exc.value.code == 2 and lines == [f"nonholo-ctrl: error: --csv {out}: cannot write: No space left on device"]
    with pytest.raises(ValueError, match="q0"):
        simulate(Unicycle(), CircleStabilizer(), [np.nan, 0.0, 0.0], 0.01, 0.005)
