"""Native closed loops against the numpy loop, a bare C loop of the same model units, a hand-written C loop and
python-control, per law, in one run.

For every registered law on its default plant (registry defaults, method "exact"): ``simulate`` single run and
batch with ``backend="numpy"`` and ``backend="c"`` (:mod:`nonholo_ctrl.native`), python-control's
``input_output_response`` of the law and plant blocks, and the baseline of each law: the bare loop of the kernel's
own model units (``nonholo_ctrl/native/c/bare.c``, :meth:`~nonholo_ctrl.native.Kernel.bare`: measurement -> law
-> command -> plant step, no noise, no recording, no status checks), the floor of any host around that law and
plant, run on the C batch's starts (the largest difference of the final states is printed). Beside it the circle
law (4.10)-(4.11) on the cart (3.1) with the exact hold written by hand and compiled with gcc -O2 on the same
starts as the C batch of the circle law without terminal mode: what the model units cost against a hand-coded
law. The batches of a law (numpy, C, bare loop) are timed in turns, best of ``repeats`` each; ratios are measured
in the same run (the goals: C single run <= 5 µs per step, C batch <= 1.3x the bare loop; reported, not
asserted).
"""

from __future__ import annotations

import ctypes
import os
import subprocess
import tempfile
from collections.abc import Callable
from pathlib import Path

import control as ct
import numpy as np

from nonholo_ctrl import blocks
from nonholo_ctrl.bench.timing import best_time
from nonholo_ctrl.fmi.exporter import find_compiler
from nonholo_ctrl.laws.circle import CircleStabilizer
from nonholo_ctrl.models.unicycle import Unicycle
from nonholo_ctrl.native import Kernel
from nonholo_ctrl.protocol import Controller, Plant
from nonholo_ctrl.registry import LAWS, plant_for
from nonholo_ctrl.result import SimulationResult
from nonholo_ctrl.simulate import schedule, simulate

#: The baseline: circle law in the origin's frame (deadband, no terminal mode) and the exact cart step, by hand.
BASELINE_C = r"""
#include <math.h>
static const double PI = 3.141592653589793;
static double wrap(double a) {
    double w = fmod(a + PI, 2.0 * PI);
    if (w < 0.0) w += 2.0 * PI;
    w -= PI;
    return w >= PI ? w - 2.0 * PI : w;
}
static double sinc(double z) { return z == 0.0 ? 1.0 : sin(z) / z; }
void baseline(long long batch, double *q, long long steps, double dt, double gamma, double k, double deadband) {
    for (long long j = 0; j < batch; j++) {
        double x = q[3 * j], y = q[3 * j + 1], th = q[3 * j + 2];
        for (long long i = 0; i < steps; i++) {
            double sg = (x > 0.0 || (x == 0.0 && y < 0.0)) ? 1.0 : -1.0, r = hypot(x, y), v, w;
            if (r < deadband) {
                v = 0.0;
                w = -k * wrap(th);
            } else {
                double h = atan2(y * sg, fabs(x)), s = sinc(h), a = sg * r / s;
                double alpha = wrap(th - wrap(2.0 * h)), sh = sin(h);
                double big_b = fabs(h) < 0.1 ? -h * (2.0 / 3.0 + h * h * (4.0 / 45.0 + h * h * (4.0 / 315.0
                                             + h * h * (8.0 / 4725.0 + h * h * (4.0 / 18711.0)))))
                                             : (sh * cos(h) - h) / (sh * sh);
                double b1 = cos(alpha) + big_b * sin(alpha);
                v = -gamma * b1 * a;
                w = gamma * b1 * 2.0 * sin(h - th) / s - k * alpha;
            }
            double half = 0.5 * w * dt, chord = v * dt * sinc(half);
            x += chord * cos(th + half);
            y += chord * sin(th + half);
            th += w * dt;
        }
        q[3 * j] = x, q[3 * j + 1] = y, q[3 * j + 2] = th;
    }
}
"""


def baseline_library(folder: Path) -> ctypes.CDLL:
    """The hand-written loop compiled with ``gcc -O2`` into ``folder``.

    Parameters
    ----------
    folder : pathlib.Path
        Where the source and the library are written.

    Returns
    -------
    ctypes.CDLL
        The library; ``baseline(batch, q, steps, dt, gamma, k, deadband)`` advances ``q`` (batch, 3) in place.
    """
    src, lib = folder / "baseline.c", folder / "baseline.so"
    src.write_text(BASELINE_C)
    subprocess.run([find_compiler(), "-std=c99", "-O2", "-ffp-contract=off", "-fPIC", "-shared", "-o", str(lib),
                    str(src), "-lm"], check=True, capture_output=True, timeout=120)
    dll = ctypes.CDLL(str(lib))
    d = ctypes.c_double
    dll.baseline.argtypes = [ctypes.c_longlong, ctypes.POINTER(d), ctypes.c_longlong, d, d, d, d]
    return dll


def starts(plant: Plant, law: Controller, batch: int, seed: int = 0) -> np.ndarray:
    """``batch`` starts: carts in [-1, 1]^2 x [-pi, pi), chained states in [-0.5, 0.5]^n, a car with trailers within
    0.5 m and 0.3 rad of the goal.

    Parameters
    ----------
    plant : Plant
        The plant.
    law : Controller
        The law (its goal for the trailer law).
    batch : int
        Number of starts.
    seed : int, default 0
        Seed of the draws.

    Returns
    -------
    numpy.ndarray
        Shape (batch, plant.n_states).
    """
    rng = np.random.default_rng(seed)
    q = np.zeros((batch, plant.n_states))
    goal = np.asarray(getattr(law, "goal", np.zeros(3)), dtype=float)
    if type(law).__name__ == "TrailerStabilizer":
        q[:, :2] = goal[:2] + rng.uniform(-0.5, 0.5, (batch, 2))
        q[:, 2:] = goal[2] + rng.uniform(-0.3, 0.3, (batch, plant.n_states - 2))
    elif tuple(plant.state_names[:3]) == ("x", "y", "theta"):
        q[:, :2] = rng.uniform(-1.0, 1.0, (batch, 2))
        q[:, 2] = rng.uniform(-np.pi, np.pi, batch)
    else:
        q[:] = rng.uniform(-0.5, 0.5, (batch, plant.n_states))
    return q


def _control_loop(name: str, law, plant, dt: float):
    spec = LAWS[name]
    plant_name = spec.plants[0]
    loop = ct.interconnect([blocks.law_block(name, dt), blocks.plant_block(plant_name, dt, **spec.plant_params(law))],
                           inputs=[], outputs=list(plant.state_names))
    return loop


def best_times(fns: dict[str, Callable[[], object]], repeats: int) -> dict[str, float]:
    """The shortest wall time of each of ``fns``, called in turns ``repeats`` times (a burst of load on the shared
    machine then hits every way alike, not the one that happened to run during it).

    Parameters
    ----------
    fns : dict
        Name -> what to time (no arguments).
    repeats : int
        Rounds.

    Returns
    -------
    dict
        Name -> seconds.
    """
    best = dict.fromkeys(fns, float("inf"))
    for _ in range(repeats):
        for name, fn in fns.items():
            best[name] = min(best[name], best_time(fn, 1))
    return best


def _native(plant: Plant, law: Controller, qb: np.ndarray, batch_steps: int,
            dt: float) -> tuple[SimulationResult, Callable[[], np.ndarray]]:
    """The C batch of ``law`` on ``plant`` from ``qb`` (building or loading the kernel) and its bare loop (the final
    states of the same batch from the same controller states)."""
    native = simulate(plant, law, qb, batch_steps * dt, dt, record_every=batch_steps, backend="c")
    kernel = Kernel.of(plant, law)
    if kernel is None:
        raise ValueError(f"no native kernel for {type(law).__name__} driving {type(plant).__name__}")
    n_steps, last = schedule(batch_steps * dt, dt)
    xc0 = np.ascontiguousarray(native.controller_states[0])
    return native, lambda: kernel.bare(qb, xc0, n_steps, dt, last)


def _law_costs(name: str, steps: int, batch_steps: int, batch: int, control_steps: int,
               repeats: int) -> dict[str, float]:
    """Seconds per step of the six ways for law ``name`` (batches: per trajectory-step) and the largest
    difference of the bare loop's final states from the C batch's."""
    spec = LAWS[name]
    law = spec.build()
    plant = plant_for(law)
    dt = spec.dt
    q0 = starts(plant, law, 1, seed=1)[0]
    qb = starts(plant, law, batch, seed=2)
    native, bare = _native(plant, law, qb, batch_steps, dt)
    loop = _control_loop(name, law, plant, dt)
    timepts = np.arange(control_steps + 1) * dt
    x0 = np.concatenate([law.initial_state(plant.output(q0)), q0])
    per_traj_step = 1.0 / (batch_steps * batch)
    batches = best_times({
        "numpy batch": lambda: simulate(plant, law, qb, batch_steps * dt, dt, record_every=batch_steps),
        "C batch": lambda: simulate(plant, law, qb, batch_steps * dt, dt, record_every=batch_steps, backend="c"),
        "bare loop": bare}, repeats)
    return {
        "numpy 1 run": best_time(lambda: simulate(plant, law, q0, steps * dt, dt), repeats) / steps,
        "C 1 run": best_time(lambda: simulate(plant, law, q0, steps * dt, dt, backend="c"), repeats) / steps,
        **{way: seconds * per_traj_step for way, seconds in batches.items()},
        "python-control 1 run": best_time(lambda: ct.input_output_response(loop, timepts, 0.0, initial_state=x0),
                                          1) / control_steps,
        "bare difference": float(np.max(np.abs(bare() - native.final()))),
    }


def measure(steps: int = 2000, batch_steps: int = 500, batch: int = 1000, control_steps: int = 200,
            repeats: int = 5, progress: Callable[[str], None] = lambda msg: None) -> dict:
    """Seconds per step of each way, per law, and the baseline comparison.

    Parameters
    ----------
    steps : int, default 2000
        Steps of a single run.
    batch_steps : int, default 500
        Steps of a batch run.
    batch : int, default 1000
        Starts of a batch run.
    control_steps : int, default 200
        Steps of the python-control run.
    repeats : int, default 5
        Best of this many.
    progress : callable, optional
        Called with a line per law.

    Returns
    -------
    dict
        ``{"laws": {name: {way: seconds per step (batches: per trajectory-step), "bare difference": largest
        difference of the bare loop's final states from the C batch's}}, "baseline": {...}}`` (the hand-written
        circle loop: "hand-written", "bare loop", "C batch" per trajectory-step, "max difference").
    """
    out: dict = {"laws": {}}
    for name in LAWS:
        progress(f"[kernels] {name}")
        out["laws"][name] = _law_costs(name, steps, batch_steps, batch, control_steps, repeats)
    progress("[kernels] hand-written C loop")
    law, cart, dt = CircleStabilizer(terminal_tolerance=0.0), Unicycle(), LAWS["circle"].dt
    qb = starts(cart, law, batch, seed=2)
    with tempfile.TemporaryDirectory(prefix="nonholo-bench-") as tmp:
        dll = baseline_library(Path(tmp))

        def hand() -> np.ndarray:
            q = np.ascontiguousarray(qb.copy())
            dll.baseline(batch, q.ctypes.data_as(ctypes.POINTER(ctypes.c_double)), batch_steps, dt, law.gamma,
                         law.k, law.deadband)
            return q

        native, bare = _native(cart, law, qb, batch_steps, dt)
        times = best_times({"hand-written": hand, "bare loop": bare,
                            "C batch": lambda: simulate(cart, law, qb, batch_steps * dt, dt,
                                                        record_every=batch_steps, backend="c")}, repeats)
        out["baseline"] = {way: seconds / (batch_steps * batch) for way, seconds in times.items()}
        out["baseline"]["max difference"] = float(np.max(np.abs(hand() - native.final())))
    return out


def run(outdir: Path, quick: bool = False, progress: Callable[[str], None] = lambda msg: None) -> str:
    """Measure every law, write ``kernels.md`` into ``outdir`` and return the table.

    Parameters
    ----------
    outdir : pathlib.Path
        Output folder.
    quick : bool, default False
        Fewer steps, starts and repeats.
    progress : callable, optional
        Called with a line per stage.

    Returns
    -------
    str
        The markdown table.
    """
    sizes = dict(steps=400, batch_steps=100, batch=200, control_steps=50, repeats=1) if quick else {}
    cost = measure(progress=progress, **sizes)
    base = cost["baseline"]
    lines = ["| law | numpy 1 run [µs/step] | C 1 run [µs/step] | numpy / C | numpy batch [ns/traj-step] | "
             "C batch [ns/traj-step] | numpy / C | bare loop [ns/traj-step] | C batch / bare loop | "
             "python-control [µs/step] | python-control / C |", "|---|" + "---|" * 10]
    for name, row in cost["laws"].items():
        lines.append(
            f"| {name} | {row['numpy 1 run'] * 1e6:.1f} | {row['C 1 run'] * 1e6:.2f} | "
            f"{row['numpy 1 run'] / row['C 1 run']:.0f} | {row['numpy batch'] * 1e9:.0f} | {row['C batch'] * 1e9:.0f} "
            f"| {row['numpy batch'] / row['C batch']:.1f} | {row['bare loop'] * 1e9:.0f} | "
            f"{row['C batch'] / row['bare loop']:.2f} | {row['python-control 1 run'] * 1e6:.0f} | "
            f"{row['python-control 1 run'] / row['C 1 run']:.0f} |")
    load = os.getloadavg()[0]
    worst = max(row["bare difference"] for row in cost["laws"].values())
    lines += ["", f"The bare loop runs the kernel's own model units over the batch with nothing else (no noise, no "
              f"recording, no status checks): the floor of any host around that law and plant (goal: C batch <= "
              f"1.3x it); its final states differ from the C batch's by {worst:.1e} at most. The hand-written C loop "
              f"(circle law without terminal mode + exact cart step, gcc -O2) ran {base['hand-written'] * 1e9:.0f} ns "
              f"per trajectory-step, the bare loop of the same law's units {base['bare loop'] * 1e9:.0f} ns "
              f"({base['bare loop'] / base['hand-written']:.2f}x) and its C batch {base['C batch'] * 1e9:.0f} ns "
              f"({base['C batch'] / base['hand-written']:.2f}x the hand-written loop) on the same starts; largest "
              f"difference of the final states {base['max difference']:.1e}. Goal of the C single run: <= 5 µs per "
              f"step.",
              f"Registry defaults, default plant, method exact; single runs include simulate's set-up; batches "
              f"timed in turns, best of repeats; load average {load:.1f} on {os.cpu_count()} cores at the end of "
              f"the run."]
    table = "\n".join(lines)
    (Path(outdir) / "kernels.md").write_text(table + "\n")
    return table
