"""``nonholo-ctrl drive`` mistakes (issue 20): each is one line on stderr that names the option the user gave, with
exit status 2, before anything is sent to a vehicle."""

from __future__ import annotations

import pytest
from mavlink_rig import free_udp_port

from nonholo_ctrl import cli
from nonholo_ctrl.mavlink import SimRover

KEY = bytes(range(32))
OTHER_KEY = bytes(range(1, 33))
UDP = f"udpout:127.0.0.1:{free_udp_port()}"  # nothing listens: none of these may get that far

CASES = [
    (["--log", "/proc/nope", "--dry-run", "--start", "0,1,0", "--goal", "0,0,0"],
     "nonholo-ctrl: error: --log /proc/nope: cannot write there (No such file or directory)"),
    (["--connect", "foo:bar", "--goal", "0,0,0"],
     "nonholo-ctrl: error: --connect: connection 'foo:bar': expected udpin:HOST:PORT, udpout:HOST:PORT, "
     "tcp:HOST:PORT, tcpin:HOST:PORT or a serial device[,BAUD]"),
    (["--connect", "udpin:127.0.0.1:99999", "--goal", "0,0,0"],
     "nonholo-ctrl: error: --connect: connection 'udpin:127.0.0.1:99999': expected udpin:HOST:PORT with a port "
     "number in 0..65535"),
    (["--connect", UDP, "--goal", "1,2"], "nonholo-ctrl: error: --goal: expected x,y,theta, got '1,2'"),
    (["--dry-run", "--goal", "0,0,0"],
     "nonholo-ctrl: error: --dry-run needs --start X,Y,THETA: where the simulated rover starts"),
    (["--connect", UDP, "--start", "0,1,0"],
     "nonholo-ctrl: error: --start is the --dry-run simulator's start; a real vehicle starts where it is"),
    (["--connect", UDP, "--max-speed", "-1"], "nonholo-ctrl: error: --max-speed must be a positive number, got -1.0"),
    (["--connect", UDP, "--max-turn-rate", "nan"],
     "nonholo-ctrl: error: --max-turn-rate must be a positive number, got nan"),
    (["--connect", UDP, "--command-tries", "0"], "nonholo-ctrl: error: --command-tries must be in 1..20, got 0"),
    (["--connect", UDP, "--target-system", "300"],
     "nonholo-ctrl: error: --target-system must be in 1..255, got 300"),
    (["--connect", UDP, "--on-exit", "park"],
     "nonholo-ctrl drive: error: argument --on-exit: invalid choice: 'park' (choose from 'hold', 'none')"),
]


def _run(args: list[str], capsys) -> tuple[int, list[str]]:
    try:
        code = cli.main(["drive", *args])
    except SystemExit as exc:
        code = exc.code
    return code, capsys.readouterr().err.strip().splitlines()


@pytest.mark.parametrize(("args", "line"), CASES, ids=[" ".join(a)[:40] for a, _ in CASES])
def test_drive_mistake_is_one_line_naming_the_option(args, line, capsys):
    code, err = _run(args, capsys)
    assert code == 2
    assert err == [line]


def test_wrong_signing_key_is_one_line_naming_the_option(tmp_path, capsys):
    """The vehicle signs with another key: no "sig mismatch" per packet, one line blaming --signing-key, exit 2."""
    key = tmp_path / "key.hex"
    key.write_text(OTHER_KEY.hex())
    rover = SimRover("udpin:127.0.0.1:0", signing_key=KEY).start()
    try:
        code, err = _run(["--connect", f"udpout:127.0.0.1:{rover.address[1]}", "--goal", "0,0,0", "--timeout", "2",
                          "--signing-key", str(key)], capsys)
    finally:
        rover.stop()
    assert code == 2
    assert len(err) == 1 and err[0].startswith(f"nonholo-ctrl drive: error: --signing-key {key}: no HEARTBEAT from a "
                                               "ArduPilot ground rover (MAV_TYPE_GROUND_ROVER) within 2 s (")
    assert err[0].endswith(" packets signed with another key: not the vehicle's key)")
    assert int(err[0].rsplit("(", 1)[1].split()[0]) >= 1


def test_help_lists_every_exit_code(capsys):
    """``drive --help`` documents each cause's exit code (the table of nonholo_ctrl.mavlink.safety)."""
    from nonholo_ctrl.mavlink.safety import EXIT_CODES

    with pytest.raises(SystemExit) as caught:
        cli.main(["drive", "--help"])
    assert caught.value.code == 0
    text = capsys.readouterr().out
    for code, meaning in EXIT_CODES.values():
        assert f"  {code:3d}  {meaning.split()[0]}" in text
    assert "128+N  signal N (SIGINT 130, SIGTERM 143)" in text
    assert [int(c) for c, _ in EXIT_CODES.values()] == sorted({c for c, _ in EXIT_CODES.values()})  # distinct
