"""
A filtered, rate-limited parking diagram
========================================

A user's diagram around the circle law: low-pass on the measured pose, saturation and rate limit after the law.

    unicycle (x, y, theta) -> filter (first-order low-pass from ct.c2d, x_f, y_f, theta_f)
    -> circle law (v_cmd, omega_cmd) -> saturation (v_sat, omega_sat) -> rate limiter (v, omega) -> unicycle

Simulated with python-control here; ``controller()`` (the part an FMU holds) is exported as one standalone C FMU
by :func:`nonholo_ctrl.fmi.export` (FMI 2.0 and 3.0), co-simulated against the unicycle plant FMU with
:func:`~nonholo_ctrl.fmi.cosimulate`, and packed with it into an SSP archive that libcosim runs
(``closed_loop()`` is the all-Python loop both must equal). The controller has no direct feedthrough (the filter
comes first), so libcosim's Jacobi master gives the same run as python-control.
Run: ``python examples/filtered_parking.py [OUTDIR]``; writes filtered_parking.png, the FMUs and the SSP.
"""

from __future__ import annotations

import sys
from pathlib import Path

import control as ct
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from nonholo_ctrl import blocks, plots
from nonholo_ctrl.experiments.chapter3 import THESIS_START

DT = 0.01
POSE = ("x", "y", "theta")


def low_pass(dt: float = DT, tau: float = 0.03) -> ct.StateSpace:
    """1 / (tau s + 1) on each of x, y, theta, discretised by ct.c2d (zero-order hold)."""
    lag = ct.c2d(ct.tf([1.0], [tau, 1.0]), dt)
    per_signal = ct.ss(lag)
    eye = np.eye(3)
    return ct.ss(np.kron(eye, per_signal.A), np.kron(eye, per_signal.B), np.kron(eye, per_signal.C),
                 np.kron(eye, per_signal.D), dt, inputs=list(POSE), outputs=[f"{s}_f" for s in POSE],
                 states=[f"{s}_lag" for s in POSE], name="filter")


def controller(dt: float = DT) -> ct.InterconnectedSystem:
    """filter -> circle law -> saturation -> rate limiter: inputs x, y, theta; outputs v, omega."""
    law = blocks.circle_stabilizer(dt, deadband=0.01, inputs=[f"{s}_f" for s in POSE],
                                   outputs=["v_cmd", "omega_cmd"], name="law")
    sat = blocks.saturation(dt, limits=[1.0, 2.0], signals=["v_cmd", "omega_cmd"], outputs=["v_sat", "omega_sat"])
    limit = blocks.rate_limiter(dt, rates=[2.0, 8.0], signals=["v_sat", "omega_sat"], outputs=["v", "omega"])
    return ct.interconnect([low_pass(dt), law, sat, limit], inputs=list(POSE), outputs=["v", "omega"],
                           name="controller")


def closed_loop(dt: float = DT) -> ct.InterconnectedSystem:
    """The controller closed through blocks.unicycle; outputs the pose and (v, omega)."""
    return ct.interconnect([controller(dt), blocks.unicycle(dt)], inputs=[],
                           outputs=[*POSE, "v", "omega"], name="filtered_parking")


def initial_state(dt: float = DT) -> np.ndarray:
    """The thesis start; the filter at rest on the measured pose, the law's and rate limiter's states zero."""
    loop = closed_loop(dt)
    lag = low_pass(dt)
    at_rest = float(lag.B[0, 0] / (1.0 - lag.A[0, 0]))  # filter state whose output equals a constant input
    labels = list(loop.state_labels)
    x0 = np.zeros(loop.nstates)
    for s, value in zip(POSE, THESIS_START, strict=True):
        x0[labels.index(f"unicycle_{s}")] = value
        x0[labels.index(f"controller_filter_{s}_lag")] = value * at_rest
    return x0


def simulate(t_final: float = 8.0, dt: float = DT) -> ct.TimeResponseData:
    """Park from :func:`initial_state` with python-control."""
    time = dt * np.arange(round(t_final / dt) + 1)
    return ct.input_output_response(closed_loop(dt), time, 0.0, initial_state=initial_state(dt))


def fmu_starts(dt: float = DT) -> dict[str, float]:
    """The controller FMU's state starts ``<block>.<state>_start`` from :func:`initial_state`."""
    from nonholo_ctrl.fmi.diagram import analyse

    labels = list(closed_loop(dt).state_labels)
    x0 = initial_state(dt)
    return {f"{s}_start": float(x0[labels.index("controller_" + s.replace(".", "_"))])
            for s in analyse(controller(dt)).states}


def plant_start(dt: float = DT) -> list[float]:
    """The cart's initial pose (x, y, theta) of :func:`initial_state`."""
    labels = list(closed_loop(dt).state_labels)
    x0 = initial_state(dt)
    return [float(x0[labels.index(f"unicycle_{s}")]) for s in POSE]


def export_fmus(outdir: str | Path = ".", fmi_version: int = 2, dt: float = DT) -> tuple[Path, Path]:
    """(controller FMU, unicycle FMU) written to ``outdir``: the diagram as one FMU, its starts set."""
    from nonholo_ctrl import fmi

    out = Path(outdir)
    return (fmi.export(controller(dt), out / f"filtered_parking_controller-fmi{fmi_version}.fmu",
                       fmi_version=fmi_version, values=fmu_starts(dt)),
            fmi.export("unicycle", out / f"unicycle-fmi{fmi_version}.fmu", fmi_version=fmi_version, dt=dt))


def cosimulated(ctrl_fmu: Path, plant_fmu: Path, t_final: float = 8.0, dt: float = DT) -> np.ndarray:
    """The closed loop of the two FMUs in :func:`~nonholo_ctrl.fmi.cosimulate`: (pose, v, omega) rows per step."""
    from nonholo_ctrl.fmi import cosimulate

    res = cosimulate(ctrl_fmu, plant_fmu, plant_start(dt), t_final, dt)
    return np.hstack([res.states, res.inputs])


def libcosim_run(ssp: Path, n_steps: int) -> np.ndarray:
    """The cart's pose over ``n_steps`` of libcosim running the SSP archive (rows per step, from t = 0)."""
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    log_output_level(CosimLogLevel.WARNING)
    execution = CosimExecution.from_ssp_file(str(ssp))
    cart = execution.slave_index_from_instance_name("plant")
    refs = {v.name.decode(): v.reference for v in execution.slave_variables(cart)}
    observer = CosimObserver.create_time_series()
    execution.add_observer(observer)
    for label in POSE:
        observer.start_time_series(cart, refs[label], CosimVariableType.REAL)
    if not execution.step(n_steps):
        raise RuntimeError("libcosim failed to step the filtered-parking SSP")
    return np.stack([observer.time_series_real_samples(cart, refs[label], from_step=0, sample_count=n_steps + 1)[2]
                     for label in POSE], axis=-1)


def main(outdir: str = ".") -> Path:
    """Simulate with python-control, export and co-simulate the FMUs and the SSP, print the largest differences,
    and save the path and the inputs as filtered_parking.png."""
    from nonholo_ctrl.fmi.ssp import export_system

    resp = simulate()
    python = np.vstack(resp.outputs).T
    fmus = {version: export_fmus(outdir, version) for version in (2, 3)}
    for version, (ctrl_fmu, plant_fmu) in fmus.items():
        print(f"FMI {version}: cosimulate vs python-control, largest difference "
              f"{np.max(np.abs(cosimulated(ctrl_fmu, plant_fmu) - python)):.3g}")
    ssp = export_system(*fmus[2], Path(outdir) / "filtered_parking.ssp", start=plant_start())  # libcosim: FMI 2
    poses = libcosim_run(ssp, len(resp.time) - 1)
    print(f"libcosim (SSP) vs python-control, largest difference {np.max(np.abs(poses - python[:len(poses), :3])):.3g}")
    x, y, _theta, v, omega = resp.outputs
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 4))
    ax1.plot(x, y)
    ax1.set(xlabel="x [m]", ylabel="y [m]", title="path", aspect="equal")
    ax2.plot(resp.time, v, label="v [m/s]")
    ax2.plot(resp.time, omega, label="omega [rad/s]")
    ax2.set(xlabel="t [s]", title="saturated, rate-limited inputs")
    ax2.legend()
    return plots.save(fig, outdir, "filtered_parking.png")


if __name__ == "__main__":
    print(main(*sys.argv[1:]))
