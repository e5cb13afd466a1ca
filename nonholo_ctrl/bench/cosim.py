"""Closed-loop steps per second of the circle law driving the unicycle, co-simulated and simulated, in one run.

Rows: ``simulate`` of the Python law and plant (the baseline); the bare FMU <-> FMU loop (set, get, doStep of both
FMUs in Gauss-Seidel order, no recording) through fmpy's high-level API, through the fast path (the raw ctypes
functions, buffers reused) and in C (:func:`nonholo_ctrl.native.master.bare_loop`); ``cosimulate`` of the same FMUs
with instances calling fmpy's wrapper functions (``Fmu(fast=False)``), the fast path (``Fmu(fast=True)``, the
default) and the C master (``backend="c"``). Best of ``repeats``; ratios against ``simulate`` measured in the same
run.
"""

from __future__ import annotations

import tempfile
from collections.abc import Callable
from pathlib import Path

from nonholo_ctrl.bench.timing import best_time
from nonholo_ctrl.cosim.components import Fmu
from nonholo_ctrl.fmi.exporter import export
from nonholo_ctrl.fmi.master import cosimulate
from nonholo_ctrl.laws.circle import CircleStabilizer
from nonholo_ctrl.models.unicycle import Unicycle
from nonholo_ctrl.native.master import bare_loop
from nonholo_ctrl.simulate import simulate

DT = 0.005
Q0 = (-0.05, 1.0, 1.5707963267948966)  # the thesis start


def _bare_loop(law: Fmu, cart: Fmu, steps: int) -> Callable[[], None]:
    """The two FMUs stepped by raw ctypes calls with reused buffers (no master, no checks beyond the status)."""

    def run() -> None:
        a, b = law.instantiate("law"), cart.instantiate("cart")
        try:
            a.initialize(0.0)
            b.initialize(0.0, dict(zip(cart.starts, Q0, strict=True)))
            (_, get_a), (_, set_a), (_, step_a) = a._get_fn, a._set_fn, a._step_fn
            (_, get_b), (_, set_b), (_, step_b) = b._get_fn, b._set_fn, b._step_fn
            ha, hb = a.handle, b.handle
            q, u = b._out_buf, a._out_buf
            vq_in, vq_out, vu_in, vu_out = a._in_vr, b._out_vr, b._in_vr, a._out_vr
            for i in range(steps):
                t = i * DT
                if get_b(hb, vq_out, 3, q) or set_a(ha, vq_in, 3, q) or get_a(ha, vu_out, 2, u) \
                        or set_b(hb, vu_in, 2, u) or step_a(ha, t, DT, 1) or step_b(hb, t, DT, 1):
                    raise RuntimeError(f"an FMU call failed at step {i}")  # a non-zero status
        finally:
            # both close (a tuple of two calls, its value unused)
            a.close(), b.close()  # type: ignore[func-returns-value]

    return run


def _c_loop(law: Fmu, cart: Fmu, steps: int) -> Callable[[], None]:
    """The bare loop of :func:`_bare_loop` in C: the same six calls per step through the FMUs' function pointers."""

    def run() -> None:
        a, b = law.instantiate("law"), cart.instantiate("cart")
        try:
            a.initialize(0.0)
            b.initialize(0.0, dict(zip(cart.starts, Q0, strict=True)))
            bare_loop(a, b, ("x", "y", "theta"), ("v", "omega"), steps, DT)
        finally:
            a.close(), b.close()  # type: ignore[func-returns-value]  # as in _bare_loop

    return run


def _fmpy_loop(law: Fmu, cart: Fmu, steps: int) -> Callable[[], None]:
    """The same loop through fmpy's high-level API (getReal/setReal with Python lists, doStep), as a script using
    fmpy would write it."""

    def run() -> None:
        a, b = law.instantiate("law"), cart.instantiate("cart")
        try:
            a.initialize(0.0)
            b.initialize(0.0, dict(zip(cart.starts, Q0, strict=True)))
            sa, sb = a.slave, b.slave
            vq_in, vq_out = [law.vr[n] for n in ("x", "y", "theta")], [cart.vr[n] for n in ("x", "y", "theta")]
            vu_in, vu_out = [cart.vr[n] for n in ("v", "omega")], [law.vr[n] for n in ("v", "omega")]
            for i in range(steps):
                t = i * DT
                sa.setReal(vq_in, sb.getReal(vq_out))
                sb.setReal(vu_in, sa.getReal(vu_out))
                sa.doStep(currentCommunicationPoint=t, communicationStepSize=DT)
                sb.doStep(currentCommunicationPoint=t, communicationStepSize=DT)
        finally:
            a.close(), b.close()  # type: ignore[func-returns-value]  # as in _bare_loop

    return run


def measure(steps: int = 20_000, repeats: int = 3) -> dict[str, float]:
    """Closed-loop steps per second of each way of running the circle law on the unicycle: ``simulate``,
    ``cosimulate`` (fmpy's wrappers, the fast path, the C master) and the two FMUs stepped by bare ctypes calls and
    by a bare C loop.

    Parameters
    ----------
    steps : int, default 20_000
        Steps of each run.
    repeats : int, default 3
        Timings per way (the best is kept).

    Returns
    -------
    dict of str to float
        Way -> steps per second.
    """
    law, cart = CircleStabilizer(), Unicycle()
    t_final = steps * DT
    with tempfile.TemporaryDirectory(prefix="nonholo-bench-") as tmp:
        law_path = export("circle", Path(tmp) / "circle.fmu", dt=DT)
        cart_path = export("unicycle", Path(tmp) / "unicycle.fmu", dt=DT)
        with Fmu(law_path, fast=False) as lw, Fmu(cart_path, fast=False) as cw, \
                Fmu(law_path) as lf, Fmu(cart_path) as cf:
            seconds = {
                "simulate (Python law and plant)": best_time(lambda: simulate(cart, law, Q0, t_final, DT), repeats),
                "FMU <-> FMU loop, fmpy's getReal/setReal/doStep": best_time(_fmpy_loop(lw, cw, steps), repeats),
                "FMU <-> FMU loop, fast path (ctypes, reused buffers)": best_time(_bare_loop(lf, cf, steps), repeats),
                "FMU <-> FMU loop in C (the same calls, no master)": best_time(_c_loop(lf, cf, steps), repeats),
                "cosimulate FMU <-> FMU, fmpy's wrapper functions": best_time(
                    lambda: cosimulate(lw, cw, Q0, t_final, DT), repeats),
                "cosimulate FMU <-> FMU, fast path (default)": best_time(
                    lambda: cosimulate(lf, cf, Q0, t_final, DT), repeats),
                "cosimulate FMU <-> FMU, C master (backend='c')": best_time(
                    lambda: cosimulate(lf, cf, Q0, t_final, DT, backend="c"), repeats),
            }
    return {label: steps / sec for label, sec in seconds.items()}


def run(outdir: Path, quick: bool = False, progress: Callable[[str], None] = lambda msg: None) -> str:
    """Time the co-simulation of the circle loop, write ``cosim.md`` into ``outdir`` and return the table.

    Parameters
    ----------
    outdir : Path
        The folder to write into.
    quick : bool, default False
        2,000 steps and one repeat instead of 20,000 and three.
    progress : callable, optional
        ``progress(message)``, called once before the four ways are timed.

    Returns
    -------
    str
        The markdown table.

    Raises
    ------
    NoCompilerError
        If the FMUs cannot be exported (no C compiler).
    """
    progress("[cosim] timing the circle loop: simulate, cosimulate (fmpy wrappers, fast path, C master), bare FMU "
             "loops (ctypes, C)")
    rate = measure(steps=2_000 if quick else 20_000, repeats=1 if quick else 3)
    base = rate["simulate (Python law and plant)"]
    lines = ["| run | closed-loop steps/s | relative to simulate |", "|---|---|---|"]
    lines += [f"| {label} | {r:.3g} | {r / base:.3g} |" for label, r in rate.items()]
    loop = rate["FMU <-> FMU loop, fast path (ctypes, reused buffers)"] / rate[
        "FMU <-> FMU loop, fmpy's getReal/setReal/doStep"]
    master = rate["cosimulate FMU <-> FMU, fast path (default)"] / rate[
        "cosimulate FMU <-> FMU, fmpy's wrapper functions"]
    c_master = rate["cosimulate FMU <-> FMU, C master (backend='c')"]
    python_master = rate["cosimulate FMU <-> FMU, fast path (default)"]
    bare = rate["FMU <-> FMU loop, fast path (ctypes, reused buffers)"]
    bare_c = rate["FMU <-> FMU loop in C (the same calls, no master)"]
    lines += ["", f"Fast path / fmpy: {loop:.3g} for the bare loop, {master:.3g} inside cosimulate (whose own "
              "bookkeeping, recording and status checks then dominate). The circle law (with its terminal mode) "
              "from the thesis start, dt = 0.005 s, Gauss-Seidel.",
              "", f"C master: {100 * c_master / bare:.0f} % of the bare ctypes loop's steps/s, "
              f"{100 * c_master / bare_c:.0f} % of the bare C loop's (the master's start-up and recording included), "
              f"{c_master / python_master:.3g}x the Python master (the fallback for Python components)."]
    table = "\n".join(lines)
    (Path(outdir) / "cosim.md").write_text(table + "\n")
    return table
