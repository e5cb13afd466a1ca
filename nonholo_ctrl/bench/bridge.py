"""Real-time behaviour of the MAVLink bridge at 50 Hz over loopback UDP: pose-in -> setpoint-out latency and the
setpoint stream's period jitter.

The vehicle is the simulated rover in its own process (``nonholo-ctrl sim-rover``, limits opened, start (-1, 0.5,
0)), the bridge runs the circle law in this process with goal tolerances it never meets, so it streams until the
benchmark stops it (``request_stop``: zero setpoints, HOLD). Latency: from the bridge reading the message that
completes a pose (the later of LOCAL_POSITION_NED and ATTITUDE) off its socket to the return of the send of the
setpoint computed from it. Jitter: |interval - 20 ms| between consecutive setpoints sent; the baseline is the same
statistic of the pose arrivals (the vehicle's telemetry as the bridge sees it), measured in the same run. The
cost of one law sample (``ClosedLoop.step_measured``) is timed in the same run as the latency's floor.
"""

from __future__ import annotations

import csv
import math
import selectors
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from nonholo_ctrl.loop import ClosedLoop
from nonholo_ctrl.mavlink.bridge import Bridge
from nonholo_ctrl.registry import LAWS, plant_for

RATE = 50.0


def _start_simulator() -> tuple[subprocess.Popen, int]:
    proc = subprocess.Popen([sys.executable, "-m", "nonholo_ctrl.cli", "sim-rover", "--listen", "udpin:127.0.0.1:0",
                             "--start", "-1,0.5,0", "--param", "WP_SPEED=10", "--param", "ATC_STR_RAT_MAX=0",
                             "--param", "ATC_TURN_MAX_G=0"], stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
                            stdin=subprocess.DEVNULL, text=True)
    sel = selectors.DefaultSelector()
    sel.register(proc.stdout, selectors.EVENT_READ)
    try:
        if not sel.select(30.0):
            raise RuntimeError("the simulator did not start within 30 s")
        line = proc.stdout.readline()
    finally:
        sel.close()
    if "listening on udpin:127.0.0.1:" not in line:
        raise RuntimeError(f"unexpected simulator output {line!r}")
    return proc, int(line.split(":")[2].split()[0])


def law_sample_cost(n: int = 2000) -> float:
    """Seconds per ``ClosedLoop.step_measured`` of the circle law (the median of 5 runs of n samples)."""
    law = LAWS["circle"].build()
    loop = ClosedLoop(plant_for(law), law, 1.0 / RATE)
    q = np.array([-1.0, 0.5, 0.0])
    runs = []
    for _ in range(5):
        loop.reset(q)
        t0 = time.perf_counter()
        for _ in range(n):
            loop.step_measured(q)
        runs.append((time.perf_counter() - t0) / n)
    return float(np.median(runs))


def measure(seconds: float = 30.0) -> dict[str, np.ndarray]:
    """Stream ``seconds`` at 50 Hz; return latencies, setpoint intervals and pose-arrival intervals (s)."""
    proc, port = _start_simulator()
    bridge = None
    try:
        bridge = Bridge(f"udpout:127.0.0.1:{port}", LAWS["circle"].build(), rate=RATE, position_tolerance=1e-12,
                        heading_tolerance=1e-12, clock=time.perf_counter)
        bridge.start_up()
        timer = threading.Timer(seconds, bridge.request_stop, args=("benchmark end",))
        timer.start()
        try:
            bridge.drive()
        finally:
            timer.cancel()
        timing = np.array(bridge.timing)
        sends = np.array(bridge.send_times)
    finally:
        if bridge is not None:
            bridge.close()
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=10)
    arrivals = np.unique(timing[:, 0])
    return {"latency": timing[:, 1] - timing[:, 0], "send_interval": np.diff(sends[:-3]),  # without the stop's zeros
            "arrival_interval": np.diff(arrivals), "resent": np.array([bridge.resent])}


def run(outdir: Path, quick: bool = False, progress: Callable[[str], None] = lambda msg: None) -> str:
    """Measure, write ``bridge.md`` and ``bridge.csv`` into ``outdir``, return the table."""
    seconds = 5.0 if quick else 30.0
    progress(f"[bridge] circle law at {RATE:g} Hz for {seconds:g} s against the simulator in its own process")
    cost = law_sample_cost()
    result = measure(seconds)
    period = 1.0 / RATE
    ms = {"latency": result["latency"] * 1e3,
          "stream jitter": np.abs(result["send_interval"] - period) * 1e3,
          "pose arrival jitter (baseline)": np.abs(result["arrival_interval"] - period) * 1e3}

    def row(name: str, values: np.ndarray) -> str:
        p50, p99 = np.percentile(values, [50, 99]) if values.size else (math.nan, math.nan)
        return f"| {name} | {values.size} | {p50:.3f} | {p99:.3f} | {values.max() if values.size else math.nan:.3f} |"

    lines = ["| quantity (ms) | samples | p50 | p99 | max |", "|---|---|---|---|---|",
             row("pose-in -> setpoint-out latency", ms["latency"]),
             row(f"setpoint stream jitter \\|interval - {period * 1e3:g} ms\\|", ms["stream jitter"]),
             row("pose arrival jitter \\|interval - 20 ms\\| (baseline)", ms["pose arrival jitter (baseline)"]), ""]
    lat50, lat99 = np.percentile(ms["latency"], [50, 99])
    jit99 = np.percentile(ms["stream jitter"], 99)
    base99 = np.percentile(ms["pose arrival jitter (baseline)"], 99)
    lines.append(f"latency median {lat50:.3f} ms (goal <= 1 ms), p99 {lat99:.3f} ms; one law sample "
                 f"{cost * 1e3:.3f} ms (median latency / law sample: {lat50 / (cost * 1e3):.2f}); stream jitter p99 "
                 f"{jit99:.3f} ms (goal <= 5 ms), pose arrival jitter p99 {base99:.3f} ms (ratio "
                 f"{jit99 / base99:.2f}); {int(result['resent'][0])} setpoints repeated ({seconds:g} s at {RATE:g} Hz)")
    table = "\n".join(lines)
    outdir = Path(outdir)
    (outdir / "bridge.md").write_text(table + "\n")
    with (outdir / "bridge.csv").open("w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(["quantity", "value_ms"])
        for key, values in ms.items():
            writer.writerows([key, f"{v:.6f}"] for v in values)
    return table
