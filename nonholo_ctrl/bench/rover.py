"""Real-time behaviour of the simulated rover: step-rate jitter at 50 Hz and command-to-telemetry latency.

The simulator runs in its thread (paced on ``time.monotonic``) on loopback UDP, driven by a pymavlink client in
this thread: GUIDED, armed, LOCAL_POSITION_NED at 50 Hz, a BODY_NED setpoint every 0.1 s whose speed alternates
between 0.5 and 1.0 m/s. Jitter is each tick's lateness against its schedule (k / 50 s after the start) and the
error of each tick interval against 20 ms; the baseline is a bare loop paced the same way doing nothing, measured
in the same run. Latency is the wall time from sending a setpoint with a new speed to receiving the first
LOCAL_POSITION_NED that reports it.
"""

from __future__ import annotations

import csv
import math
import threading
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from nonholo_ctrl.mavlink.link import mavutil
from nonholo_ctrl.mavlink.sim_rover import SimRover
from nonholo_ctrl.mavlink.vehicles import ARDUPILOT

RATE = 50.0


def _bare_loop(seconds: float, rate: float = RATE) -> np.ndarray:
    """Lateness of a paced loop with no work (the scheduler's own jitter), seconds."""
    late = []
    origin = time.monotonic()
    k = 0
    while k < seconds * rate:
        wait = origin + k / rate - time.monotonic()
        if wait > 0:
            time.sleep(min(wait, 0.05))
            continue
        late.append(-wait)
        k += 1
    return np.array(late)


def measure(seconds: float = 60.0, baseline_seconds: float = 10.0) -> dict[str, np.ndarray]:
    """Run the simulated rover in real time under a pymavlink client.

    Parameters
    ----------
    seconds : float, default 60.0
        How long the rover runs, s.
    baseline_seconds : float, default 10.0
        How long the bare paced loop (the scheduler's own jitter) runs first, s.

    Returns
    -------
    dict of str to ndarray
        "baseline_lateness" (the bare loop's), "lateness" of the rover's ticks, "interval_error" between ticks and
        "latency" of command round trips, s; "errors": the rover's handler errors (one count).

    Raises
    ------
    RuntimeError
        If the rover sends no heartbeat within 5 s.
    """
    base = _bare_loop(baseline_seconds)
    mu = mavutil()
    sim = SimRover("udpin:127.0.0.1:0", rate=RATE)
    conn = None
    latencies: list[float] = []
    try:
        sim.start()
        host, port = sim.address  # type: ignore[misc]  # a started UDP rover has its address
        conn = mu.mavlink_connection(f"udpout:{host}:{port}", source_system=255, source_component=190)
        conn.mav.heartbeat_send(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, mavlink.MAV_STATE_UNINIT)
        if conn.recv_match(type="HEARTBEAT", blocking=True, timeout=5) is None:
            raise RuntimeError("no heartbeat from the simulator")
        commands = ((mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED, 20_000),
                    (mavlink.MAV_CMD_DO_SET_MODE, mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
                     ARDUPILOT.drive_custom_mode),
                    (mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1, 0))
        for cmd, p1, p2 in commands:
            conn.mav.command_long_send(1, 1, cmd, 0, p1, p2, 0, 0, 0, 0, 0)
            if conn.recv_match(type="COMMAND_ACK", blocking=True, timeout=5) is None:
                raise RuntimeError(f"no COMMAND_ACK for command {cmd}")
        end = time.monotonic() + seconds
        speed, sent_at, next_send = 0.5, None, time.monotonic()
        while time.monotonic() < end:
            now = time.monotonic()
            if now >= next_send:
                if sent_at is None:
                    speed = 1.5 - speed  # a new speed: time it
                    sent_at = time.perf_counter()
                conn.mav.set_position_target_local_ned_send(0, 1, 1, ARDUPILOT.setpoint_frame, ARDUPILOT.setpoint_mask,
                                                            0, 0, 0, speed, 0, 0, 0, 0, 0, 0, 0)
                next_send = now + 0.1
            m = conn.recv_match(type="LOCAL_POSITION_NED", blocking=True, timeout=max(0.001, next_send - now))
            if m is not None and sent_at is not None and abs(math.hypot(m.vx, m.vy) - speed) < 1e-4:
                latencies.append(time.perf_counter() - sent_at)
                sent_at = None
    finally:
        sim.stop()
        if conn is not None:
            conn.close()
    late = np.array(sim.tick_lateness)
    return {"baseline_lateness": base, "lateness": late, "interval_error": np.abs(np.diff(late)),
            "latency": np.array(latencies), "errors": np.array([sim.counts["errors"]])}


def run(outdir: Path, quick: bool = False, progress: Callable[[str], None] = lambda msg: None) -> str:
    """Measure the rover's timing, write ``rover.md`` and ``rover.csv`` into ``outdir`` and return the table.

    Parameters
    ----------
    outdir : Path
        The folder to write into.
    quick : bool, default False
        5 s (and a 2 s baseline) instead of 60 s (and 10 s).
    progress : callable, optional
        ``progress(message)`` before the run.

    Returns
    -------
    str
        The markdown table.
    """
    seconds = 5.0 if quick else 60.0
    progress(f"[rover] simulator at {RATE:g} Hz for {seconds:g} s under a pymavlink client")
    result: dict[str, np.ndarray] = {}
    worker = threading.Thread(target=lambda: result.update(measure(seconds, 2.0 if quick else 10.0)))
    worker.start()
    worker.join()
    if not result:
        raise RuntimeError("the rover benchmark failed (see the log)")
    ms = {k: v * 1e3 for k, v in result.items() if k != "errors"}
    period = 1e3 / RATE

    def row(name: str, values: np.ndarray) -> str:
        p50, p99 = np.percentile(values, [50, 99]) if values.size else (math.nan, math.nan)
        return f"| {name} | {values.size} | {p50:.3f} | {p99:.3f} | {values.max() if values.size else math.nan:.3f} |"

    lines = ["| quantity (ms) | samples | p50 | p99 | max |", "|---|---|---|---|---|",
             row("tick lateness, simulator", ms["lateness"]),
             row("tick lateness, bare paced loop (baseline)", ms["baseline_lateness"]),
             row(f"tick interval error \\|interval - {period:g} ms\\|", ms["interval_error"]),
             row("setpoint -> LOCAL_POSITION_NED latency", ms["latency"]), ""]
    base99 = np.percentile(ms["baseline_lateness"], 99)
    sim99 = np.percentile(ms["lateness"], 99)
    lat50 = np.percentile(ms["latency"], 50) if ms["latency"].size else math.nan
    lines.append(f"p99 lateness, simulator / baseline: {sim99 / base99:.2f}; median latency / tick period: "
                 f"{lat50 / period:.2f} ({seconds:g} s at {RATE:g} Hz, {int(result['errors'][0])} tick errors)")
    table = "\n".join(lines)
    outdir = Path(outdir)
    (outdir / "rover.md").write_text(table + "\n")
    with (outdir / "rover.csv").open("w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(["quantity", "value_ms"])
        for key in ("lateness", "baseline_lateness", "latency"):
            writer.writerows([key, f"{v:.6f}"] for v in ms[key])
    return table
