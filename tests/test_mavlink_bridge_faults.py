"""The bridge (``nonholo-ctrl drive`` in its own process) against the simulated rover (in this process) through a
lossy UDP proxy: every fault ends in a safe stop, and for each the test asserts what the vehicle received last,
its final mode, the exit code and the one line.

Loopback only, OS-assigned ports; the rover, the proxy and the bridge are stopped in ``finally``. Waits are
scaled by ``NONHOLO_TEST_TIME_SCALE`` (tests/timing.py); nothing asserts on wall time except through the
bridge's own reports.
"""

from __future__ import annotations

import math
import re
import time
from contextlib import contextmanager
from functools import partial
from pathlib import Path

import numpy as np
import pytest
from bridge_rig import OPEN_LIMITS, drive_process, read_csv, stop_process
from lossy_proxy import TO_BRIDGE, TO_VEHICLE, Faults, LossyProxy, pack, packer
from mavlink_rig import MAV, client_for, wait_for
from scenarios import Scenarios, selected, side_by_side
from timing import scaled

from nonholo_ctrl.mavlink import SimRover

GUIDED, HOLD, MANUAL = 15, 4, 0


@contextmanager
def rig(start=(0.0, 1.0, 0.0), params=None, seed: int = 0, to_vehicle: Faults | None = None,
        to_bridge: Faults | None = None):
    """A simulated rover and a lossy proxy in front of it; yields (rover, proxy)."""
    rover = SimRover("udpin:127.0.0.1:0", start=start, params=params).start()
    try:
        with LossyProxy(rover.address[1], seed=seed, to_vehicle=to_vehicle, to_bridge=to_bridge) as proxy:
            yield rover, proxy
    finally:
        rover.stop()


#: The staleness window of drives whose test is not about staleness: the rover and the proxy are threads of the test
#: process (side by side with other scenarios, beside other test processes), so a pose may wait longer than the
#: bridge's 0.5 s default for its turn; 2 s (scaled) keeps those tests about what they test.
STALE_AFTER = scaled(2.0)


def run_drive(proxy: LossyProxy, *args: str, timeout: float = 60.0, during=None,
              stale_after: float | None = STALE_AFTER) -> tuple[int, str, str]:
    """``drive --connect`` through the proxy to completion: (exit code, stdout, stderr); ``during(proc)`` runs
    while it drives; ``--stale-after stale_after`` unless the args give one (None: the bridge's default)."""
    if stale_after is not None and "--stale-after" not in args:
        args = (*args, "--stale-after", f"{stale_after:g}")
    proc = drive_process("--connect", f"udpout:127.0.0.1:{proxy.port}", *args)
    try:
        if during is not None:
            during(proc)
        out, err = proc.communicate(timeout=scaled(timeout))
    finally:
        stop_process(proc)
    return proc.returncode, out, err


def last_line(err: str) -> str:
    """The bridge's one line (the last of stderr)."""
    return err.strip().splitlines()[-1]


def setpoints_received(proxy: LossyProxy) -> list[tuple[float, float, float]]:
    """(time, vx, yaw_rate) of every setpoint the proxy delivered to the vehicle."""
    return [(t, m.vx, m.yaw_rate) for t, m in proxy.messages(TO_VEHICLE, "SET_POSITION_TARGET_LOCAL_NED")]


def assert_stopped_in(rover: SimRover, proxy: LossyProxy, mode: int) -> None:
    """The vehicle's last setpoint was zero and it ends in ``mode``."""
    last = setpoints_received(proxy)[-1]
    assert last[1:] == (0.0, 0.0)
    assert rover.command == (0.0, 0.0)
    assert wait_for(lambda: rover.autopilot.mode == mode, scaled(2.0)), rover.autopilot.mode


def ignored_counts(out: str) -> dict[str, int]:
    """The ``ignored {...}`` counts of the bridge's closing line."""
    found = re.search(r"ignored (\{.*\})", out)
    assert found, out
    return {k: int(v) for k, v in re.findall(r"'(\w+)': (\d+)", found.group(1))}


FAST = ["--goal", "0,0,0", "--position-tolerance", "0.05", "--heading-tolerance", "0.05"]


# -- bad data from the vehicle's address ----------------------------------------------------------------------
def _spoofed_park(bad: float) -> None:
    vehicle = packer(1, 1)
    with rig() as (rover, proxy):
        proxy.every(TO_BRIDGE, 0.05, lambda: pack(vehicle, vehicle.local_position_ned_encode(
            round(rover.time * 1000) + 1, bad, 0.0, 0.0, 0.0, 0.0, 0.0)))
        proxy.every(TO_BRIDGE, 0.05, lambda: pack(vehicle, vehicle.attitude_encode(
            round(rover.time * 1000) + 1, 0.0, 0.0, bad, 0.0, 0.0, 0.0)))
        code, out, err = run_drive(proxy, *FAST)
        assert code == 0, err
        assert "drive stopped (goal)" in out
        assert_stopped_in(rover, proxy, HOLD)
    counts = ignored_counts(out)
    assert counts["non_finite"] >= 20


spoofed_parks = side_by_side("spoofed_parks", "test_spoofed_non_finite_poses_are_rejected_and_the_park_ends_in_hold",
                             "bad", _spoofed_park)


@pytest.mark.parametrize("bad", [math.nan, math.inf])
def test_spoofed_non_finite_poses_are_rejected_and_the_park_ends_in_hold(spoofed_parks, bad):
    """NaN / inf poses injected as the vehicle (sysid 1) at 20 Hz, each kind: never used (counted as
    non_finite), the park reaches the goal, zero setpoints, HOLD, exit 0 (the two parks run side by side)."""
    spoofed_parks.result(bad)


def test_future_timestamped_poses_are_rejected():
    """Poses stamped 1000 s ahead (and far away) injected as the vehicle: counted as future, never used."""
    vehicle = packer(1, 1)
    with rig() as (rover, proxy):
        proxy.every(TO_BRIDGE, 0.05, lambda: pack(vehicle, vehicle.local_position_ned_encode(
            round(rover.time * 1000) + 1_000_000, 50.0, 50.0, 0.0, 0.0, 0.0, 0.0)))
        code, out, err = run_drive(proxy, *FAST)
        assert code == 0, err
        assert_stopped_in(rover, proxy, HOLD)
        assert math.hypot(*rover.pose[:2]) <= 0.05
    assert ignored_counts(out)["future"] >= 10


def _limits_fallback(log: Path, value: float) -> None:
    vehicle = packer(1, 1)

    def spoil(m):
        if m.get_type() == "PARAM_VALUE" and m.param_id in ("WP_SPEED", "ATC_STR_RAT_MAX"):
            return pack(vehicle, vehicle.param_value_encode(m.param_id.encode(), value, m.param_type,
                                                            m.param_count, m.param_index))
        return None

    with rig(start=(0.0, 3.0, 0.0), params={"WP_SPEED": 10.0, "ATC_STR_RAT_MAX": 0.0}) as (rover, proxy):
        proxy.rewrite(TO_BRIDGE, spoil)
        code, _out, err = run_drive(proxy, "--goal", "0,0,0", "--max-duration", "3", "--log", str(log))
        assert code == 7, err
        assert last_line(err) == "nonholo-ctrl drive: error: goal not reached within 3 s"
        assert_stopped_in(rover, proxy, HOLD)
    assert "limits: |v| <= 1 m/s, |omega| <= 2.5 rad/s" in err
    sp = read_csv(log / "setpoints.csv")
    assert np.isfinite(sp["v"]).all() and np.isfinite(sp["omega"]).all()
    assert np.abs(sp["v"]).max() == pytest.approx(1.0) and np.abs(sp["omega"]).max() <= 2.5
    sent = setpoints_received(proxy)
    assert max(abs(vx) for _, vx, _ in sent) <= np.float32(1.0)
    assert max(abs(w) for _, _, w in sent) <= np.float32(2.5)


@pytest.fixture(scope="module")
def limits_fallbacks(request, tmp_path_factory):
    """The drives of every spoilt limit ``value``, run side by side (each logging into a folder of its own)."""
    values = selected(request, "test_unknown_vehicle_limits_fall_back_to_the_defaults", "value")
    with Scenarios({v: partial(_limits_fallback, tmp_path_factory.mktemp("limits") / "log", v)
                    for v in values}) as runs:
        yield runs


@pytest.mark.parametrize("value", [0.0, math.nan, -3.0, 1e30])
def test_unknown_vehicle_limits_fall_back_to_the_defaults(limits_fallbacks, value):
    """WP_SPEED and ATC_STR_RAT_MAX read as 0 / NaN / negative / absurd (rewritten by the proxy): the limits in
    force are --max-speed and --max-turn-rate's defaults (1 m/s, 2.5 rad/s); from 3 m away every setpoint sent
    is finite and within them, and the speed limit is reached (the four drives run side by side)."""
    limits_fallbacks.result(value)


# -- other parties on the link --------------------------------------------------------------------------------
def test_pilot_switching_to_manual_is_not_overridden():
    """A second ground station switches the rover to MANUAL mid-drive: the bridge stops sending at once,
    commands nothing, exits 6 with "pilot took over: mode MANUAL"; the rover stays in MANUAL."""
    with rig(start=(0.0, 2.0, 0.0)) as (rover, proxy):
        switched = []

        def pilot(proc):
            assert wait_for(lambda: rover.autopilot.armed and setpoints_received(proxy), scaled(20.0))
            gcs = client_for(rover, sysid=254)
            try:
                gcs.mav.heartbeat_send(MAV.MAV_TYPE_GCS, MAV.MAV_AUTOPILOT_INVALID, 0, 0, 0)
                gcs.mav.command_long_send(1, 1, MAV.MAV_CMD_DO_SET_MODE, 0, 1, MANUAL, 0, 0, 0, 0, 0)
                assert wait_for(lambda: rover.autopilot.mode == MANUAL, scaled(2.0))
                switched.append(time.monotonic())
            finally:
                gcs.close()

        code, _out, err = run_drive(proxy, "--goal", "0,0,0", during=pilot)
        assert code == 6, err
        assert last_line(err) == "nonholo-ctrl drive: error: pilot took over: mode MANUAL"
        assert rover.autopilot.mode == MANUAL
        commands = [m for _, m in proxy.messages(TO_VEHICLE, "COMMAND_LONG") if m.command == MAV.MAV_CMD_DO_SET_MODE]
        assert [m.param2 for m in commands] == [GUIDED] * len(commands)  # no HOLD over the pilot's MANUAL
        # nothing after the first rover heartbeat showing MANUAL (1 Hz) reached the bridge
        hb = [t for t, m in proxy.messages(TO_BRIDGE, "HEARTBEAT")
              if m.get_srcSystem() == 1 and m.custom_mode == MANUAL and t > switched[0]]
        late = [t for t, _, _ in setpoints_received(proxy) if t > hb[0] + scaled(0.1)]
        assert late == []


def test_a_second_vehicle_is_refused_unless_named():
    """Heartbeats of a second rover (sysid 2) on the link, heard first: without --target-system the bridge asks
    and commands nothing and exits 3 with the two system ids; with --target-system 1 it parks vehicle 1,
    ignoring vehicle 2's poses."""
    other = packer(2, 1)

    def heartbeat() -> bytes:
        return pack(other, other.heartbeat_encode(MAV.MAV_TYPE_GROUND_ROVER, MAV.MAV_AUTOPILOT_ARDUPILOTMEGA,
                                                  1, 0, 3))

    with rig() as (rover, proxy):
        proxy.every(TO_BRIDGE, 0.05, heartbeat)  # 20 Hz: vehicle 2 is heard first (the rover beats at 1 Hz)
        code, _, err = run_drive(proxy, "--goal", "0,0,0")
        assert code == 3, err
        assert last_line(err) == ("nonholo-ctrl drive: error: two vehicles on this link: sysid 1, 2; "
                                  "name one with --target-system")
        assert not proxy.messages(TO_VEHICLE, "COMMAND_LONG") and not proxy.messages(TO_VEHICLE, "PARAM_REQUEST_READ")
        assert not rover.autopilot.armed
        proxy.every(TO_BRIDGE, 0.02, lambda: pack(other, other.local_position_ned_encode(
            round(rover.time * 1000) + 1, 9.0, 9.0, 0.0, 0.0, 0.0, 0.0)))
        code, out, err = run_drive(proxy, "--target-system", "1", *FAST)
        assert code == 0, err
        assert_stopped_in(rover, proxy, HOLD)
    assert ignored_counts(out)["foreign"] >= 50


def test_someone_else_commanding_warns_once_and_exclusive_stops():
    """A second ground station streams 1.5 m/s setpoints while the bridge parks slowly (--max-speed 0.3): the
    vehicle's POSITION_TARGET_LOCAL_NED (injected through the proxy as the vehicle's, 1.5 m/s) is none the
    bridge sent: one warning; with --exclusive a safe stop, exit 9."""
    vehicle = packer(1, 1)

    def foreign_target() -> bytes:
        return pack(vehicle, vehicle.position_target_local_ned_encode(
            round(rover.time * 1000), 1, 0b0000_0101_1100_0111, 0, 0, 0, 1.5, 0.0, 0.0, 0, 0, 0, 0, 0))

    with rig(start=(0.0, 3.0, 0.0)) as (rover, proxy):
        proxy.every(TO_BRIDGE, 0.1, foreign_target)
        code, _, err = run_drive(proxy, "--goal", "0,0,0", "--max-speed", "0.3", "--max-duration", "4")
        assert code == 7, err
        assert err.count("someone else is commanding the vehicle") == 1
        code, _out, err = run_drive(proxy, "--goal", "0,0,0", "--max-speed", "0.3", "--exclusive")
        assert code == 9, err
        assert last_line(err).startswith("nonholo-ctrl drive: error: someone else is commanding the vehicle: "
                                         "the vehicle's target (1.50 m/s")
        assert_stopped_in(rover, proxy, HOLD)


# -- the link itself ------------------------------------------------------------------------------------------
def test_truncated_and_corrupt_datagrams_cost_only_themselves(tmp_path):
    """20 % of the datagrams to the bridge truncated and 10 % corrupted: every intact LOCAL_POSITION_NED the
    proxy delivered is in poses.csv (the bridge's parser starts afresh at each datagram)."""
    log = tmp_path / "log"
    with rig(to_bridge=Faults(truncate=0.2, corrupt=0.1), seed=3) as (rover, proxy):
        # 30 % of the 1 Hz heartbeats spoilt as well: 3 in a row 1 time in 37, so 5 s here
        code, _, err = run_drive(proxy, *FAST, "--log", str(log), "--heartbeat-timeout", f"{scaled(5.0):g}")
        assert code == 0, err
        assert_stopped_in(rover, proxy, HOLD)
        delivered = proxy.messages(TO_BRIDGE, "LOCAL_POSITION_NED")
        first_heartbeat = proxy.messages(TO_BRIDGE, "HEARTBEAT")[0][0]
    poses = read_csv(log / "poses.csv")
    got = {int(ms) for ms, kind in zip(poses["time_boot_ms"], poses["kind"], strict=True)
           if kind == "LOCAL_POSITION_NED"}
    # (one clock: CLOCK_MONOTONIC is the machine's) every intact one delivered while the bridge was reading
    # from the vehicle's first heartbeat (before it, nothing is the vehicle's)
    read_from, read_until = first_heartbeat + scaled(0.1), poses["wall_s"].max() - scaled(0.1)
    intact = {m.time_boot_ms for t, m in delivered if read_from <= t <= read_until}
    assert len(intact) > 100 and intact <= got <= {m.time_boot_ms for _, m in delivered}
    lost = sum(1 for msgs in proxy.dropped[TO_BRIDGE] for m in msgs if m.get_type() == "LOCAL_POSITION_NED")
    assert lost == 0  # truncation and corruption only: the losses are the bridge's parser's, none here


def test_junk_at_2500_datagrams_per_second_keeps_the_setpoint_stream(tmp_path):
    """Junk datagrams (random bytes, truncated and bit-flipped MAVLink) at 2,500 /s towards the bridge for a 4 s
    drive: the bridge sends >= 95 % of its 50 Hz setpoints over the drive."""
    log = tmp_path / "log"
    rng = np.random.default_rng(5)
    vehicle = packer(1, 1)
    sample = pack(vehicle, vehicle.local_position_ned_encode(1, 1.0, 2.0, 0.0, 0.0, 0.0, 0.0))
    junk = [bytes(rng.integers(0, 256, int(n)).astype(np.uint8)) for n in rng.integers(1, 280, 50)]
    junk += [sample[:int(k)] for k in rng.integers(1, len(sample) - 1, 25)]
    junk += [sample[:int(k)] + bytes([sample[int(k)] ^ 0x10]) + sample[int(k) + 1:]
             for k in rng.integers(10, len(sample) - 2, 25)]
    state = {"i": 0}

    def burst() -> bytes:
        state["i"] += 1
        return junk[state["i"] % len(junk)]

    with rig(start=(0.0, 3.0, 0.0)) as (_rover, proxy):
        for _ in range(25):  # 25 streams at 100 Hz each
            proxy.every(TO_BRIDGE, 0.01, burst)
        code, _, err = run_drive(proxy, "--goal", "0,0,0", "--max-duration", "4", "--log", str(log))
        assert code == 7, err
        junk_sent = sum(1 for t, msgs in proxy.delivered[TO_BRIDGE] if not msgs)
        sent = setpoints_received(proxy)
    sp = read_csv(log / "setpoints.csv")
    span = sp["wall_s"][-1] - sp["wall_s"][0]
    assert junk_sent / span >= 2000  # what the proxy thread managed (2,500 asked for)
    moving = [t for t, vx, w in sent if (vx, w) != (0.0, 0.0)]
    assert len(moving) >= 0.95 * 50.0 * span


# -- loss and the command protocol ----------------------------------------------------------------------------
LOSSY = Faults(loss=0.2, duplicate=0.05, reorder=0.05, jitter=0.005)
#: with 20 % loss each way the 1 Hz vehicle heartbeat misses 3 s in a row 1 time in 125: the lossy runs give it 5 s;
#: the staleness window is STALE_AFTER (a 1 s window once ended 1 of 20 lossy parks "pose stale ... 1.00 s": a late
#: duplicate ACK of one SET_MESSAGE_INTERVAL passed for the other's, lost, one; the bridge now checks both pose
#: streams' rates after start-up and asks again, tests/test_mavlink_bridge_streams.py)
LOSSY_ARGS = [*FAST, "--heartbeat-timeout", f"{scaled(5.0):g}", "--stale-after", f"{STALE_AFTER:g}", "--timeout",
              f"{scaled(20.0):g}", *OPEN_LIMITS[:2]]


def _lossy_park(seed: int) -> None:
    with rig(seed=seed, to_vehicle=LOSSY, to_bridge=LOSSY) as (rover, proxy):
        code, out, err = run_drive(proxy, *LOSSY_ARGS, timeout=90.0)
        assert code == 0, err
        assert "drive stopped (goal)" in out
        assert wait_for(lambda: rover.autopilot.mode == HOLD, scaled(2.0))
        assert rover.command == (0.0, 0.0) and math.hypot(*rover.pose[:2]) <= 0.05 + 0.05


lossy_parks = side_by_side("lossy_parks", "test_start_up_and_park_at_20_percent_loss",
                           "seed", _lossy_park)


@pytest.mark.parametrize("seed", range(3))
def test_start_up_and_park_at_20_percent_loss(lossy_parks, seed):
    """20 % loss, 5 % duplicates, 5 % reordered, 5 ms jitter each way: arms, drives, parks, HOLD, exit 0
    (three seeds here, side by side; the twenty of ``test_twenty_parks_at_20_percent_loss`` run with -m slow)."""
    lossy_parks.result(seed)


@pytest.mark.slow
def test_twenty_parks_at_20_percent_loss():
    """20 of 20 start-ups and parks at 20 % loss each way end in HOLD with exit 0."""
    for seed in range(100, 120):
        _lossy_park(seed)


def test_one_lost_ack_of_each_kind_costs_at_most_one_retry():
    """The first COMMAND_ACK of each command (both SET_MESSAGE_INTERVALs, GUIDED, arming, the HOLD at the goal)
    is dropped: each COMMAND_LONG is sent at most twice (confirmation 0, 1), the park exits 0 in HOLD."""
    with rig() as (rover, proxy):
        for command in (511, 176, 400):
            proxy.drop(TO_BRIDGE, lambda m, c=command: m.get_type() == "COMMAND_ACK" and m.command == c,
                       2 if command == 511 else 1)
        proxy.drop(TO_BRIDGE, lambda m: rover.autopilot.armed and m.get_type() == "COMMAND_ACK" and m.command == 176)
        code, _out, err = run_drive(proxy, *FAST)
        assert code == 0, err
        assert_stopped_in(rover, proxy, HOLD)
        sent = [(m.command, m.param1 if m.command == 511 else m.param2, m.confirmation)
                for _, m in proxy.messages(TO_VEHICLE, "COMMAND_LONG")]
    lost = sum(1 for msgs in proxy.dropped[TO_BRIDGE] for m in msgs if m.get_type() == "COMMAND_ACK")
    assert lost == 5
    for key in {(c, p) for c, p, _ in sent}:
        confirmations = [k for c, p, k in sent if (c, p) == key]
        assert confirmations == list(range(len(confirmations))) and len(confirmations) <= 2, (key, sent)


def test_every_ack_lost_the_park_still_exits_0_in_hold():
    """No COMMAND_ACK ever reaches the bridge: the message intervals are confirmed by the pose stream's rate, the
    modes and arming by HEARTBEATs, and the park ends in HOLD with exit 0."""
    with rig() as (rover, proxy):
        proxy.drop(TO_BRIDGE, lambda m: m.get_type() == "COMMAND_ACK", 10_000)
        code, out, err = run_drive(proxy, *FAST)
        assert code == 0, err
        assert "drive stopped (goal)" in out
        assert_stopped_in(rover, proxy, HOLD)
    assert not proxy.messages(TO_BRIDGE, "COMMAND_ACK")


def test_lost_hold_command_is_retried_until_the_heartbeat_shows_it():
    """The first two HOLD commands are lost on the way to the vehicle: the bridge retries (confirmation 1, 2)
    and exits 0 once a HEARTBEAT shows HOLD."""
    with rig() as (rover, proxy):
        proxy.drop(TO_VEHICLE, lambda m: m.get_type() == "COMMAND_LONG" and m.command == 176 and m.param2 == HOLD, 2)
        code, _out, err = run_drive(proxy, *FAST)
        assert code == 0, err
        assert_stopped_in(rover, proxy, HOLD)
        holds = [m.confirmation for _, m in proxy.messages(TO_VEHICLE, "COMMAND_LONG") if m.param2 == HOLD]
    assert holds == [2]  # 0 and 1 were dropped


# -- faults of the bridge's own ---------------------------------------------------------------------------------
@pytest.mark.parametrize(("on_exit", "mode"), [("hold", HOLD), ("none", GUIDED)])
def test_stale_pose_stops_safely_and_on_exit_chooses_hold(on_exit, mode):
    """The vehicle's poses stop reaching the bridge (heartbeats still do): zero setpoints, then HOLD
    (--on-exit hold) or nothing more (--on-exit none); exit 5."""
    with rig(start=(0.0, 2.0, 0.0)) as (rover, proxy):
        def cut(proc):
            assert wait_for(lambda: len(setpoints_received(proxy)) > 20, scaled(20.0))
            proxy.drop(TO_BRIDGE, lambda m: m.get_type() in ("LOCAL_POSITION_NED", "ATTITUDE"), 10 ** 9)

        code, _, err = run_drive(proxy, "--goal", "0,0,0", "--on-exit", on_exit, during=cut, stale_after=None)
        assert code == 5, err
        assert re.fullmatch(r"nonholo-ctrl drive: error: pose stale: no LOCAL_POSITION_NED/ATTITUDE for 0\.5\d s "
                            r"\(limit 0\.5 s\)", last_line(err)), err
        assert_stopped_in(rover, proxy, mode)


@pytest.mark.parametrize("backend", ["numpy", "c"])
@pytest.mark.parametrize("failure", ["raise", "nan"])
def test_a_fault_in_the_law_stops_safely(failure, backend):
    """The law's sample (numpy's ``step_measured`` or the C step) raises (or returns NaN) at its 20th call, the
    bridge in this process: zero setpoints, HOLD, BridgeError with cause "fault" (exit 8) and the exception's name
    in its line."""
    from nonholo_ctrl.mavlink.bridge import Bridge, BridgeError
    from nonholo_ctrl.registry import LAWS

    with rig(start=(0.0, 2.0, 0.0)) as (rover, proxy):
        bridge = Bridge(f"udpout:127.0.0.1:{proxy.port}", LAWS["circle"].build(), timeout=scaled(10.0),
                        backend=backend)
        owner = bridge.loop if backend == "numpy" else bridge.drive.native
        name = "step_measured" if backend == "numpy" else "step"
        real = getattr(owner, name)
        calls = []

        def faulty(*args):
            calls.append(args)
            s = real(*args)
            if len(calls) < 20:
                return s
            if failure == "raise":
                raise RuntimeError("plant model diverged")
            if backend == "c":
                return (math.nan, math.nan)
            s.u[:] = math.nan
            return s

        setattr(owner, name, faulty)
        with pytest.raises(BridgeError) as caught:
            bridge.run()
        assert caught.value.code == 8 and caught.value.cause == "fault"
        expected = ("internal fault: RuntimeError: plant model diverged" if failure == "raise"
                    else "internal fault: the law commanded (nan, nan) at sample")
        assert str(caught.value).startswith(expected)
        sent = setpoints_received(proxy)
        moving = {(vx, w) for _, vx, w in sent if (vx, w) != (0.0, 0.0)}
        assert 10 <= len(moving) <= 19  # the good samples' (some repeated while a pose was late), none after
        assert_stopped_in(rover, proxy, HOLD)


def test_a_faster_second_sender_is_seen_in_the_vehicle_motion():
    """A second ground station streams 1.5 m/s at 50 Hz while the bridge commands at most 0.3 m/s: the rover obeys
    both in turn, its measured speed exceeds the commanded by more than 0.25 m/s again and again, and with
    --exclusive the bridge stops safely after the 1 s window (exit 9); the rover ends in HOLD at zero."""
    with rig(start=(0.0, 3.0, 0.0)) as (rover, proxy):
        def intruder(proc):
            assert wait_for(lambda: rover.autopilot.armed and setpoints_received(proxy), scaled(20.0))
            gcs = client_for(rover, sysid=254)
            try:
                while proc.poll() is None:
                    gcs.mav.set_position_target_local_ned_send(0, 1, 1, 8, 1479, 0, 0, 0, 1.5, 0, 0, 0, 0, 0, 0, 0)
                    time.sleep(0.02)
            finally:
                gcs.close()

        code, _, err = run_drive(proxy, "--goal", "0,0,0", "--max-speed", "0.3", "--exclusive", during=intruder)
        assert code == 9, err
        assert re.fullmatch(r"nonholo-ctrl drive: error: someone else is commanding the vehicle: the vehicle moves "
                            r"at 1\.50 m/s, above the 0\.30 m/s commanded for 1\.\d s", last_line(err)), err
        assert rover.command == (0.0, 0.0) and rover.autopilot.mode == HOLD


def _park_over_tcp(rover: SimRover, port: int) -> str:
    """``drive --connect tcp:127.0.0.1:PORT`` parks ``rover``: exit 0, HOLD, zero command; returns stdout."""
    proc = drive_process("--connect", f"tcp:127.0.0.1:{port}", *FAST)
    try:
        out, err = proc.communicate(timeout=scaled(60.0))
    finally:
        stop_process(proc)
    assert proc.returncode == 0, err
    assert "drive stopped (goal)" in out
    assert wait_for(lambda: rover.autopilot.mode == HOLD, scaled(2.0)) and rover.command == (0.0, 0.0)
    return out


def test_park_over_tcp_with_the_stream_parser():
    """On TCP (a byte stream) the bridge cuts frames from the stream: a park to HOLD, exit 0."""
    rover = SimRover("tcpin:127.0.0.1:0", start=(0.0, 1.0, 0.0)).start()
    try:
        _park_over_tcp(rover, rover.address[1])
    finally:
        rover.stop()


def test_tcp_stream_resynchronises_after_junk_bytes(tmp_path):
    """Junk bytes (random, and a cut MAVLink frame) spliced into the TCP byte stream towards the bridge before the
    rover's data 50 times a second: the bridge resynchronises at the next intact frame (pymavlink's parser alone
    lost every heartbeat here: a cut frame swallowed the one after it), the park ends in HOLD with exit 0 and the
    junk is counted."""
    import selectors
    import socket
    import threading

    rover = SimRover("tcpin:127.0.0.1:0", start=(0.0, 1.0, 0.0)).start()
    listener = socket.create_server(("127.0.0.1", 0))
    stop = threading.Event()
    rng = np.random.default_rng(7)
    vehicle = packer(1, 1)
    frame = pack(vehicle, vehicle.attitude_encode(1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0))

    def forward() -> None:
        client, _ = listener.accept()
        upstream = socket.create_connection(rover.address)
        sel = selectors.DefaultSelector()
        sel.register(client, selectors.EVENT_READ, upstream)
        sel.register(upstream, selectors.EVENT_READ, client)
        next_junk = time.monotonic()
        try:
            while not stop.is_set():
                for key, _ in sel.select(0.01):
                    data = key.fileobj.recv(65536)
                    if not data:
                        return
                    if key.fileobj is upstream and time.monotonic() >= next_junk:
                        cut = frame[:int(rng.integers(1, len(frame) - 1))]
                        data = bytes(rng.integers(0, 256, 20).astype(np.uint8)) + cut + data
                        next_junk = time.monotonic() + 0.02
                    key.data.sendall(data)
        except OSError:
            return
        finally:
            sel.close()
            client.close()
            upstream.close()

    thread = threading.Thread(target=forward, daemon=True)
    thread.start()
    try:
        out = _park_over_tcp(rover, listener.getsockname()[1])
        assert ignored_counts(out)["bad_datagrams"] >= 50
    finally:
        stop.set()
        thread.join(timeout=5)
        listener.close()
        rover.stop()
