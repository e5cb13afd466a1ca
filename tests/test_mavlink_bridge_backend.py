"""The bridge's law step in C (``drive --backend c``, :class:`nonholo_ctrl.native.step.LawStep`) against the numpy
law (``ClosedLoop.step_measured``): the same commands and controller states sample for sample, the same setpoints
in a drive, and the backend choice ("auto" falls back to numpy in one line, "c" refuses in one line)."""

from __future__ import annotations

import json
import logging
import os
import subprocess

import numpy as np
import pytest
from bridge_rig import CLI, read_csv
from mavlink_rig import free_udp_port

from nonholo_ctrl.loop import ClosedLoop
from nonholo_ctrl.mavlink.bridge import Bridge
from nonholo_ctrl.native.step import LawStep, select_step
from nonholo_ctrl.paths import reeds_shepp
from nonholo_ctrl.registry import LAWS, plant_for
from nonholo_ctrl.simulate import simulate

TOL = 1e-12


def _laws():
    path = reeds_shepp(np.array([0.0, 0.5, 0.0]), (0.0, 0.0, 0.0), 0.5, 0.5, 0.01)
    return {"circle": LAWS["circle"].build(goal=(0.2, -0.1, 0.3), k=2.5),
            "polar": LAWS["polar"].build(goal=(0.0, 0.0, 0.0)),
            "pomet": LAWS["pomet"].build(goal=(0.1, 0.1, 0.0)),
            "path_follower": LAWS["path_follower"].build(points=path.points, speeds=path.speeds,
                                                         tolerances=path.tolerances, deadband=1e-6)}


@pytest.mark.parametrize("name", ["circle", "polar", "pomet", "path_follower"])
def test_c_step_equals_the_numpy_law(name):
    """Along the law's own closed-loop path, perturbed (noise, skipped samples), the C step gives numpy's commands
    and controller state to 1e-12 at every sample."""
    law = _laws()[name]
    plant, dt = plant_for(law, "unicycle"), 0.02
    q0 = np.array([0.0, 0.5, 0.0]) if name == "path_follower" else np.array([0.3, 1.0, 0.4])
    path = simulate(plant, law, q0, 8.0, dt).states
    rng = np.random.default_rng(7)
    loop = ClosedLoop(plant, law, dt)
    loop.reset(path[0])
    c = LawStep.of(law)
    c.reset(loop.xc[0])
    i, switched, moved = 0, 0, 0.0
    for q in path + rng.normal(0.0, 0.01, path.shape):
        i += int(rng.integers(0, 2))  # some samples skipped, as a vehicle's clock does
        xc = loop.xc[0].copy()
        s = loop.step_measured(q, i)
        i = loop.i
        u = np.array(c.step(s.t, dt, tuple(q)))
        assert np.all(np.abs(u - s.u) <= TOL), (i, u, s.u)
        assert np.all(np.abs(c.state - loop.xc[0]) <= TOL), (i, c.state, loop.xc)
        switched += int(not np.array_equal(xc, loop.xc[0]))
        moved = max(moved, float(np.abs(s.u).max()))
    assert moved > 0.1  # the law commanded something
    if law.n_states:
        assert switched > 0  # and its controller state changed along the way


@pytest.mark.parametrize("args", [["--goal", "0,0,0", "--param", "k=2"],
                                  ["--reeds-shepp", "0,0,0", "--turning-radius", "0.4", "--path-speed", "1"]],
                         ids=["circle", "reeds_shepp"])
def test_a_drive_on_c_sends_the_numpy_laws_setpoints(tmp_path, args):
    """``drive --backend c`` against the simulated rover: replaying each sample's pose (the pose the law was given,
    its sample index) through the numpy law gives the logged law commands to 1e-12; the setpoints sent are those
    commands within the limits. A start-dependent law (a Reeds-Shepp path) builds its C step at the first pose."""
    log = tmp_path / "c"
    proc = subprocess.run([CLI, "drive", "--dry-run", "--start", "0,0.5,0", "--backend", "c", "--log", str(log),
                           "--position-tolerance", "0.05", "--heading-tolerance", "0.05", *args],
                          capture_output=True, text=True, timeout=120, stdin=subprocess.DEVNULL)
    assert proc.returncode == 0, proc.stderr
    meta = json.loads((log / "drive.json").read_text())
    assert meta["backend"] == "c"
    sp = read_csv(log / "setpoints.csv")
    assert sp["sample"].size > 20
    law = LAWS[meta["law"]].build(**meta["law_params"])
    loop = ClosedLoop(plant_for(law, "unicycle"), law, 1.0 / meta["rate"])
    q_law = np.column_stack([sp["x_law"], sp["y_law"], sp["theta_law"]])
    loop.reset(q_law[0])
    for k, (i, q) in enumerate(zip(sp["sample"].astype(int), q_law, strict=True)):
        s = loop.step_measured(q, i)
        assert s.t == pytest.approx(sp["t"][k], abs=1e-6)
        assert abs(s.u[0] - sp["v_law"][k]) <= TOL and abs(s.u[1] - sp["omega_law"][k]) <= TOL, k
    assert np.all(np.abs(sp["v"]) <= np.abs(sp["v_law"]) + TOL)
    assert np.abs(sp["v_law"]).max() > 0.1


def _env(**extra: str) -> dict[str, str]:
    return {**os.environ, **extra}


def test_auto_without_a_compiler_runs_numpy_and_says_so(tmp_path, caplog, monkeypatch):
    """"auto" without a C compiler: the numpy law, one logged line saying why; "numpy" never builds; "c" refuses
    in one line (before anything is sent: the Bridge is not made)."""
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    law = LAWS["circle"].build()
    port = free_udp_port()
    with caplog.at_level(logging.INFO):
        b = Bridge(f"udpout:127.0.0.1:{port}", law, backend="auto")
    b.close()
    assert b.drive.native is None
    lines = [r.getMessage() for r in caplog.records if "backend='auto'" in r.getMessage()]
    assert lines == ["backend='auto' runs the numpy law: no C compiler: FMU export needs gcc on PATH (or CC set to a "
                     "C compiler)"]
    assert select_step("numpy", law) is None
    with pytest.raises(RuntimeError, match="backend='c' needs a C compiler"):
        Bridge(f"udpout:127.0.0.1:{port}", law, backend="c")
    with pytest.raises(ValueError, match="backend must be one of"):
        select_step("fortran", law)


def test_cli_backend_without_a_compiler(tmp_path):
    """``drive --backend c`` without a compiler: exit 2 and one line; ``--backend auto``: the drive runs on numpy,
    says so in one line and records it in drive.json."""
    env = _env(CC=str(tmp_path / "no-such-cc"))
    base = [CLI, "drive", "--dry-run", "--start", "0,0.3,0", "--goal", "0,0,0", "--position-tolerance", "0.05",
            "--heading-tolerance", "0.05"]
    refused = subprocess.run([*base, "--backend", "c"], capture_output=True, text=True, timeout=120, env=env,
                             stdin=subprocess.DEVNULL)
    assert refused.returncode == 2
    assert refused.stderr.strip().splitlines() == [
        "nonholo-ctrl: error: --backend c: backend='c' needs a C compiler: no C compiler: FMU export needs gcc on "
        "PATH (or CC set to a C compiler)"]
    log = tmp_path / "auto"
    ran = subprocess.run([*base, "--log", str(log)], capture_output=True, text=True, timeout=120, env=env,
                         stdin=subprocess.DEVNULL)
    assert ran.returncode == 0, ran.stderr
    said = [ln for ln in (ran.stdout + ran.stderr).splitlines() if "backend='auto'" in ln]
    assert said == ["backend='auto' runs the numpy law: no C compiler: FMU export needs gcc on PATH (or CC set to a "
                    "C compiler)"]
    assert json.loads((log / "drive.json").read_text())["backend"] == "numpy"
