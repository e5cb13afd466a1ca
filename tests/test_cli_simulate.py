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
    (("--law", "circle", "--param", "k=-1", "--start", "0,1,0"), "k must be positive"),
    (("--law", "circle", "--param", "gain=2", "--start", "0,1,0"), "no parameter 'gain'"),
    (("--law", "circle", "--start", "0,1"), "q0"),
    (("--law", "circle", "--start", "0,1,x"), "--start"),
    (("--law", "circle", "--start", "0,1,0", "--dt", "0"), "dt"),
    (("--law", "chained", "--start", "0,1,0"), "q0"),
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
