"""Cost of one law evaluation in the circle-law FMU (raw FMI 2.0 calls through ctypes) against the numpy law, and
of one step of the exported example diagram (examples/filtered_parking.py's controller) against its python-control
step.

One FMU evaluation is fmi2SetReal (x, y, theta) + fmi2GetReal (v, omega) + fmi2DoStep; the numpy law is
``CircleStabilizer.output`` on one state and on a batch (cost per state); the python-control diagram step is the
interconnection's ``output`` and ``dynamics`` at one sample (what ``ct.input_output_response`` calls per step).
All figures are measured in the same run, best of ``repeats``; the tables report ratios against the numpy
single-state call and against the python-control diagram step.
"""

from __future__ import annotations

import ctypes
import tempfile
from collections.abc import Callable
from pathlib import Path

import numpy as np

from nonholo_ctrl.bench.timing import best_time
from nonholo_ctrl.fmi import export
from nonholo_ctrl.fmi.host import FmuInstance
from nonholo_ctrl.laws.circle import CircleStabilizer

DT = 0.005


def _fmu_cost(path: Path, calls: int, repeats: int) -> float:
    """Seconds per fmi2SetReal (x, y, theta) + fmi2GetReal (v, omega) + fmi2DoStep of an FMI 2.0 FMU."""
    inst = FmuInstance(path)
    try:
        lib = inst.fmu.dll
        comp = inst.fmu.component
        set_real, get_real, do_step = lib.fmi2SetReal, lib.fmi2GetReal, lib.fmi2DoStep
        vr_in = (ctypes.c_uint * 3)(*[inst.vr[n] for n in ("x", "y", "theta")])
        vr_out = (ctypes.c_uint * 2)(inst.vr["v"], inst.vr["omega"])
        q = (ctypes.c_double * 3)(0.3, -0.4, 0.5)
        u = (ctypes.c_double * 2)()
        do_step.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int]
        dt = float(inst.dt)  # type: ignore[arg-type]  # our FMUs declare their step
        state = {"i": 0}

        def fmu_calls() -> None:
            i = state["i"]
            for _ in range(calls):
                set_real(comp, vr_in, 3, q)
                get_real(comp, vr_out, 2, u)
                do_step(comp, i * dt, dt, 1)
                i += 1
            state["i"] = i

        return best_time(fmu_calls, repeats) / calls
    finally:
        inst.free()


def _example_controller():
    """The controller diagram of examples/filtered_parking.py (the file beside the package's source tree)."""
    import importlib.util

    file = Path(__file__).resolve().parents[2] / "examples" / "filtered_parking.py"
    spec = importlib.util.spec_from_file_location("_bench_filtered_parking", file)
    if spec is None or spec.loader is None or not file.is_file():
        raise FileNotFoundError(f"{file}: the example diagram is not there (run from a source checkout)")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.controller()


def measure_diagram(calls: int = 20_000, steps: int = 200, repeats: int = 3) -> dict[str, float]:
    """Seconds per sample of the example's controller diagram: its FMU through ctypes and python-control's step.

    Parameters
    ----------
    calls : int, default 20_000
        FMU steps timed.
    steps : int, default 200
        python-control steps timed (each ``output`` + ``dynamics`` of the interconnection).
    repeats : int, default 3
        Timings per way (the best is kept).

    Returns
    -------
    dict of str to float
        Way -> seconds per sample.
    """
    system = _example_controller()
    x = np.zeros(system.nstates)
    q = np.array([0.3, -0.4, 0.5])

    def python_steps() -> None:
        for k in range(steps):
            system.output(k * system.dt, x, q)
            system.dynamics(k * system.dt, x, q)

    with tempfile.TemporaryDirectory() as tmp:
        path = export(system, Path(tmp) / "controller.fmu", fmi_version=2)
        fmu_cost = _fmu_cost(path, calls, repeats)
    return {"diagram FMU doStep via ctypes": fmu_cost,
            "python-control diagram step (output + dynamics)": best_time(python_steps, repeats) / steps}


def measure(calls: int = 20_000, batch: int = 10_000, repeats: int = 3) -> dict[str, float]:
    """Seconds per evaluation of the circle law three ways: its FMU through ctypes, the numpy law on one state, and the
    numpy law on a batch (per state).

    Parameters
    ----------
    calls : int, default 20_000
        Single evaluations timed.
    batch : int, default 10_000
        States of the batched evaluation.
    repeats : int, default 3
        Timings per way (the best is kept).

    Returns
    -------
    dict of str to float
        Way -> seconds per law evaluation.
    """
    law = CircleStabilizer()
    rng = np.random.default_rng(0)
    with tempfile.TemporaryDirectory() as tmp:
        fmu_cost = _fmu_cost(export("circle", Path(tmp) / "circle.fmu", fmi_version=2, dt=DT), calls, repeats)
    one = np.array([0.3, -0.4, 0.5])
    xc1 = law.initial_state(one)
    n_one = max(calls // 10, 100)

    def numpy_one() -> None:
        for _ in range(n_one):
            law.output(0.0, xc1, one)

    qb = rng.uniform(-1, 1, (batch, 3))
    xcb = law.initial_state(qb)
    return {
        "FMU doStep via ctypes (1 state)": fmu_cost,
        "numpy law, 1 state": best_time(numpy_one, repeats) / n_one,
        f"numpy law, batch of {batch} (per state)": best_time(lambda: law.output(0.0, xcb, qb), repeats) / batch,
    }


def run(outdir: Path, quick: bool = False, progress: Callable[[str], None] = lambda msg: None) -> str:
    """Time the circle-law FMU against the numpy law and the example diagram's FMU against python-control, write
    ``fmu.md`` into ``outdir`` and return the tables.

    Parameters
    ----------
    outdir : Path
        The folder to write into.
    quick : bool, default False
        2,000 calls, a batch of 1,000 and one repeat instead of 20,000, 10,000 and three.
    progress : callable, optional
        ``progress(message)`` before the timing.

    Returns
    -------
    str
        The markdown table.
    """
    progress("[fmu] timing the circle-law FMU against the numpy law")
    cost = measure(calls=2_000 if quick else 20_000, batch=1_000 if quick else 10_000, repeats=1 if quick else 3)
    base = cost["numpy law, 1 state"]
    lines = ["| evaluation | µs per state | relative to numpy on 1 state |", "|---|---|---|"]
    for label, sec in cost.items():
        lines.append(f"| {label} | {sec * 1e6:.3g} | {sec / base:.3g} |")
    lines.append("")
    lines.append("An FMU evaluation is fmi2SetReal (3 inputs) + fmi2GetReal (2 outputs) + fmi2DoStep, called from "
                 "Python through ctypes, so it includes three foreign-function calls.")
    progress("[fmu] timing the example diagram's FMU against its python-control step")
    steps = measure_diagram(calls=2_000 if quick else 20_000, steps=20 if quick else 200, repeats=1 if quick else 3)
    ref = steps["python-control diagram step (output + dynamics)"]
    lines += ["", "| diagram step (examples/filtered_parking.py controller) | µs per sample | relative to "
              "python-control |", "|---|---|---|"]
    lines += [f"| {label} | {sec * 1e6:.3g} | {sec / ref:.3g} |" for label, sec in steps.items()]
    table = "\n".join(lines)
    (Path(outdir) / "fmu.md").write_text(table + "\n")
    return table
