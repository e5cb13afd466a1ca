"""One ``--param`` grammar: every command that takes ``--param`` accepts the same forms and refuses the same
mistakes with the same one-line message and exit status 2.

Acceptance is checked at the boundary where each command hands its parameters on (the law's builder, the FMU
exporter, the SSP writer, the simulated rover), so no FMU is compiled and nothing connects.
"""

from __future__ import annotations

import functools
import os
import subprocess
import sys

import pytest
from timing import scaled

from nonholo_ctrl.cli import main
from nonholo_ctrl.cli.params import expected, parse_value
from nonholo_ctrl.cli.sim_rover import rover_params
from nonholo_ctrl.description import LawSpec
from nonholo_ctrl.mavlink.params import ARDUPILOT_PARAMS
from nonholo_ctrl.registry import LAWS


class Captured(Exception):
    """Raised by the patched boundary with the keywords it received."""

    def __init__(self, params: dict):
        super().__init__("captured")
        self.params = params


def _capture(**kwargs):
    raise Captured(kwargs)


@pytest.fixture
def boundaries(monkeypatch):
    """Replace what each command calls with its parsed parameters by a recorder."""
    import nonholo_ctrl.fmi.exporter as exporter
    import nonholo_ctrl.fmi.ssp as ssp
    import nonholo_ctrl.mavlink.sim_rover as sim_rover

    def export(name, path, fmi_version, dt, **params):
        _capture(**params)

    def export_system(law, plant, path, start, dt, fmi_version, stop_time, **params):
        _capture(**params)

    # wrapped: the parsers read the defaults of the originals' signatures
    monkeypatch.setattr(LawSpec, "build", lambda self, **params: _capture(**params))
    monkeypatch.setattr(exporter, "export", functools.wraps(exporter.export)(export))
    monkeypatch.setattr(ssp, "export_system", functools.wraps(ssp.export_system)(export_system))
    monkeypatch.setattr(sim_rover, "SimRover", lambda *a, params, **kw: _capture(**params))


def _simulate(law, tmp_path):
    return ["simulate", "--law", law, "--start", "0,0,0"]


def _drive(law, tmp_path):
    return ["drive", "--law", law, "--connect", "udpout:127.0.0.1:9"]


def _fmu_export(law, tmp_path):
    return ["fmu", "export", law, "-o", str(tmp_path / "x.fmu")]


def _export_system(law, tmp_path):
    return ["fmu", "export-system", "--law", law, "-o", str(tmp_path / "x.ssp")]


def _sim_rover(law, tmp_path):
    return ["sim-rover", "--listen", "udpin:127.0.0.1:0"]


COMMANDS = {"simulate": _simulate, "drive": _drive, "fmu export": _fmu_export, "fmu export-system": _export_system,
            "sim-rover": _sim_rover}
#: The laws each command runs (drive: the cart laws; sim-rover: the rover's own table, no law).
RUNS = {"simulate": set(LAWS), "fmu export": set(LAWS), "fmu export-system": set(LAWS),
        "drive": {n for n, s in LAWS.items() if "unicycle" in s.plants}, "sim-rover": {"rover"}}

PATH = ("points=-2,0,0;-1,0,0;0,0,0", "speeds=0.5,0.5", "tolerances=0.01,0.01")
PATH_VALUE = {"points": ((-2.0, 0.0, 0.0), (-1.0, 0.0, 0.0), (0.0, 0.0, 0.0)), "speeds": (0.5, 0.5),
              "tolerances": (0.01, 0.01)}
#: form -> (law, --param items, the values handed on)
FORMS = {
    "scalar": ("circle", ("k=3",), {"k": 3.0}),
    "scalar (rover)": ("rover", ("WP_SPEED=1.5",), {"WP_SPEED": 1.5}),
    "negative scalar": ("polar", ("k_beta=-2",), {"k_beta": -2.0}),
    "integer": ("chained", ("n=5",), {"n": 5}),
    "choice": ("polar", ("reverse=reflect",), {"reverse": "reflect"}),
    "vector": ("circle", ("goal=1,-1,0.5",), {"goal": (1.0, -1.0, 0.5)}),
    "vector as JSON": ("circle", ("goal=[1,-1,0.5]",), {"goal": (1.0, -1.0, 0.5)}),
    "vector of size n": ("trailer", ("lengths=1,0.8",), {"lengths": (1.0, 0.8)}),
    "scalar for a vector": ("chained", ("n=4", "lambdas=2"), {"n": 4, "lambdas": 2.0}),
    "point list": ("path_follower", PATH, PATH_VALUE),
    "point list as JSON": ("path_follower", ("points=[[-2,0,0],[-1,0,0],[0,0,0]]", *PATH[1:]), PATH_VALUE),
    "expression": ("chained", ("n=4", "f=sin(t/2)**4"), {"n": 4, "f": "sin(t/2)**4"}),
}
ACCEPTED = [(command, form) for command in COMMANDS for form, (law, _, _) in FORMS.items() if law in RUNS[command]]


@pytest.mark.parametrize(("command", "form"), ACCEPTED, ids=[f"{c}: {f}" for c, f in ACCEPTED])
def test_every_command_accepts_the_same_forms(command, form, boundaries, tmp_path):
    law, items, values = FORMS[form]
    argv = COMMANDS[command](law, tmp_path) + [a for item in items for a in ("--param", item)]
    with pytest.raises(Captured) as caught:
        main(argv)
    handed = {k: v for k, v in caught.value.params.items() if k in values}
    assert handed == values
    for name, value in values.items():
        assert type(handed[name]) is type(value), name


#: mistake -> (law, --param items, the message after "error: ")
MISTAKES = {
    "no =": ("circle", ("k",), "--param: expected NAME=VALUE, got 'k'"),
    "unknown": ("circle", ("gain=2",), "--param: gain: circle has no parameter 'gain'; expected one of "
                + ", ".join(LAWS["circle"].params)),
    "twice": ("circle", ("k=2", "k=3"), "--param: k: given twice"),
    "not a number": ("circle", ("k=fast",), f"--param: k: expected {expected(LAWS['circle'].params['k'])}, "
                                            "got 'fast'"),
    "below bounds": ("circle", ("k=-1",), "--param: k: expected a number > 0 [1/s], got '-1'"),
    "not finite": ("circle", ("k=nan",), "--param: k: expected a number > 0 [1/s], got 'nan'"),
    "rover below bounds": ("rover", ("WP_SPEED=-2",), "--param: WP_SPEED: expected a number >= 0 [m/s], got '-2'"),
    "rover above bounds": ("rover", ("ATC_STR_ANG_P=11",),
                           "--param: ATC_STR_ANG_P: expected a number in [0, 10] [1/s], got '11'"),
    "rover no =": ("rover", ("WP_SPEED",), "--param: expected NAME=VALUE, got 'WP_SPEED'"),
    "rover twice": ("rover", ("WP_SPEED=1", "WP_SPEED=2"), "--param: WP_SPEED: given twice"),
    "rover not finite": ("rover", ("WP_RADIUS=inf",), "--param: WP_RADIUS: expected a number >= 0 [m], got 'inf'"),
    "rover unknown": ("rover", ("RO_SPEED_LIM=1",), "--param: RO_SPEED_LIM: the ardupilot rover has no parameter "
                      "'RO_SPEED_LIM'; expected one of " + ", ".join(p.name for p in ARDUPILOT_PARAMS)),
    "short vector": ("circle", ("goal=1,2",), "--param: goal: expected 3 comma-separated numbers [m, m, rad], "
                                              "got '1,2'"),
    "not an integer": ("chained", ("n=4.5",), "--param: n: expected an integer >= 3, got '4.5'"),
    "not a choice": ("polar", ("reverse=back",), "--param: reverse: expected one of flip, reflect, got 'back'"),
    "ragged point list": ("path_follower", ("points=0,0,0;1,0", *PATH[1:]),
                          "--param: points: expected a point list of 3 numbers per point, the points separated by "
                          "';' [m, m, rad], got '0,0,0;1,0'"),
    "expression outside the language": ("chained", ("n=4", "f=__import__('os')"),
                                        "--param: f: column 1: function '__import__' cannot be called"),
}
REFUSED = [(command, m) for command in COMMANDS for m, (law, _, _) in MISTAKES.items() if law in RUNS[command]]


def _run(argv, capsys) -> tuple[int, list[str]]:
    try:
        code = main(argv)
    except SystemExit as exc:
        code = exc.code
    return code, capsys.readouterr().err.strip().splitlines()


@pytest.mark.parametrize(("command", "mistake"), REFUSED, ids=[f"{c}: {m}" for c, m in REFUSED])
def test_every_command_refuses_the_same_mistakes_with_the_same_line(command, mistake, boundaries, tmp_path,
                                                                     capsys):
    law, items, message = MISTAKES[mistake]
    argv = COMMANDS[command](law, tmp_path) + [a for item in items for a in ("--param", item)]
    code, lines = _run(argv, capsys)  # a Captured exception here: the mistake was handed on
    assert code == 2 and len(lines) == 1, lines
    prefix, _, text = lines[0].partition(": error: ")
    assert prefix in ("nonholo-ctrl", f"nonholo-ctrl {command}")
    assert text.startswith(message), text
    assert list(tmp_path.iterdir()) == []


def test_the_message_follows_the_table(monkeypatch):
    """What a refusal says it expected is read from the Param row: change the row, the message changes."""
    from dataclasses import replace

    k = LAWS["circle"].params["k"]
    tighter = replace(k, bounds=(1.0, 5.0), closed=True, unit="rad/s")
    with pytest.raises(ValueError, match=r"^--param: k: expected a number in \[1, 5\] \[rad/s\], got '0.5'$"):
        parse_value(tighter, "0.5")
    assert parse_value(tighter, "5") == 5.0
    with pytest.raises(ValueError, match="expected a number > 0"):
        parse_value(k, "0")


def test_the_rover_table_is_the_rovers():
    """sim-rover's --param table is the rover's own (names, defaults, units, PARAM_SET bounds), per autopilot."""
    from nonholo_ctrl.mavlink.params import PX4_PARAMS, ParamStore

    for autopilot, table in (("ardupilot", ARDUPILOT_PARAMS), ("px4", PX4_PARAMS)):
        params = rover_params(autopilot)
        assert list(params) == [p.name for p in table]
        store = ParamStore(table)
        for p in table:
            row = params[p.name]
            assert (row.default, row.unit, row.description) == (p.default, p.unit, p.description)
            for value in (p.low, p.low - 1e-3, p.high + 1.0, p.low + 1.0):
                try:
                    parse_value(row, repr(value))
                    cli_ok = True
                except ValueError:
                    cli_ok = False
                try:
                    store.set(p.name, value)
                    store_ok = True
                except ValueError:
                    store_ok = False
                assert cli_ok == store_ok, (p.name, value)


def test_defaults_are_not_restated(boundaries, tmp_path):
    """What is not given is not handed on: the law's own table fills it."""
    with pytest.raises(Captured) as caught:
        main(["simulate", "--law", "circle", "--start", "0,0,0", "--param", "k=3"])
    assert caught.value.params == {"k": 3.0}
    with pytest.raises(Captured) as caught:
        main(["fmu", "export", "chained", "-o", str(tmp_path / "x.fmu")])
    assert caught.value.params == {}


def test_a_plants_initial_state_for_fmu_export(boundaries, tmp_path, capsys):
    """``fmu export`` of a plant also takes ``<state>_start``, one per state of the plant its structure makes."""
    with pytest.raises(Captured) as caught:
        main(["fmu", "export", "chained_system", "-o", str(tmp_path / "x.fmu"), "--param", "n=5",
              "--param", "x5_start=0.5"])
    assert caught.value.params == {"n": 5, "x5_start": 0.5}
    code, lines = _run(["fmu", "export", "chained_system", "-o", str(tmp_path / "x.fmu"), "--param", "n=3",
                        "--param", "x5_start=0.5"], capsys)
    assert code == 2 and lines == ["nonholo-ctrl: error: --param: x5_start: the chained_system FMU has no "
                                   "parameter 'x5_start'; expected one of x1_start, x2_start, x3_start"]


def test_drive_does_not_import_simulate():
    """drive reads its shared helpers from cli.common and cli.params, not from the simulate command."""
    code = "import sys, nonholo_ctrl.cli.drive; print('nonholo_ctrl.cli.simulate' in sys.modules)"
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=scaled(60),
                          env=os.environ.copy())
    assert proc.returncode == 0 and proc.stdout.strip() == "False", proc.stderr


@pytest.mark.parametrize("command", list(COMMANDS))
def test_a_real_process_refuses_in_one_line(command, tmp_path):
    """The console entry in a subprocess: exit 2, one line, no traceback, nothing written."""
    law, items, message = MISTAKES["rover below bounds" if command == "sim-rover" else "below bounds"]
    argv = COMMANDS[command](law, tmp_path) + [a for item in items for a in ("--param", item)]
    proc = subprocess.run([sys.executable, "-m", "nonholo_ctrl.cli", *argv], capture_output=True, text=True,
                          timeout=scaled(120), cwd=tmp_path)
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(lines) == 1 and lines[0].endswith(message), proc.stderr
    assert list(tmp_path.iterdir()) == []
