"""fmi.diagram_c: the C of an LTI and of an expression leaf, compiled by gcc, equals the Python leaf bit for bit."""

import ctypes
import shutil
import subprocess
import sys
from pathlib import Path

import control as ct
import numpy as np
import pytest

from nonholo_ctrl import blocks
from nonholo_ctrl.fmi.diagram import analyse
from nonholo_ctrl.fmi.diagram_c import c_prefix, diagram_step_c, leaf_c

sys.path.insert(0, str(Path(__file__).resolve().parent))
from diagram_support import random_diagram

DT = 0.01
pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="gcc not found")


def _leaves():
    rng = np.random.default_rng(3)
    a = rng.normal(size=(4, 4)) * 0.3
    lti = ct.ss(a, rng.normal(size=(4, 2)), rng.normal(size=(3, 4)), rng.normal(size=(3, 2)), DT, name="filter")
    expr = blocks.expression("ex", DT, states=["p", "q"], inputs=["a", "b"], outputs=["y", "z"],
                             update=["0.9*p + 0.1*sin(a*q) - k*atan2(b, 1 + p**2)", "0.7*q + tanh(p - b)/3"],
                             output=["sqrt(1 + p**2) * exp(-b**2) + k", "log(1 + q**2) - cos(a)**3"],
                             params={"k": 0.37})
    return [analyse(lti).leaves[0], analyse(expr).leaves[0]]


ARR = ctypes.POINTER(ctypes.c_double)


def _compile(tmp_path, code: str) -> ctypes.CDLL:
    src, lib = tmp_path / "gen.c", tmp_path / "gen.so"
    src.write_text(code)
    subprocess.run(["gcc", "-std=c99", "-O2", "-ffp-contract=off", "-Wall", "-Werror", "-shared", "-fPIC",
                    str(src), "-o", str(lib), "-lm"], check=True, timeout=120)
    return ctypes.CDLL(str(lib))


@pytest.mark.parametrize("index", [0, 1])
def test_generated_leaf_equals_python_bit_for_bit(tmp_path, index):
    leaf = _leaves()[index]
    pre = c_prefix(leaf.name)
    so = _compile(tmp_path, leaf_c(leaf) + f"""
void out(const double *x, const double *u, const double *p, double *y) {{ {pre}_output(x, u, p, y); }}
void upd(const double *x, const double *u, const double *p, double *xn) {{ {pre}_update(x, u, p, xn); }}
""")
    arr = ARR
    for fn in (so.out, so.upd):
        fn.argtypes = [arr, arr, arr, arr]
    names = list(leaf.params)
    rng = np.random.default_rng(10 + index)
    n_x, n_u, n_y = len(leaf.states), len(leaf.inputs), len(leaf.outputs)
    mismatches = 0
    for _ in range(2000):
        x, u = rng.uniform(-3, 3, n_x), rng.uniform(-3, 3, n_u)
        values = {k: float(v) * rng.uniform(0.5, 1.5) for k, v in leaf.params.items()}
        tuned = {k: values[k] for k in names}
        p = np.array([tuned[k] for k in names], dtype=float)
        y_c, xn_c = np.zeros(n_y), np.zeros(n_x)
        ptr = [np.ascontiguousarray(v).ctypes.data_as(arr) for v in (x, u, p)]
        so.out(*ptr, y_c.ctypes.data_as(arr))
        so.upd(*ptr, xn_c.ctypes.data_as(arr))
        y_py = leaf.output(0.0, x, u, tuned)
        xn_py = leaf.update(0.0, x, u, tuned)
        mismatches += int(y_c.tobytes() != y_py.tobytes()) + int(xn_c.tobytes() != xn_py.tobytes())
    assert mismatches == 0


def _chain():
    """filter -> expression -> saturation -> rate limiter, with a feedback of the expression's state output."""
    lp = ct.ss([[0.8]], [[0.2]], [[1.0]], [[0.0]], DT, inputs="r", outputs="rf", name="lp")
    ex = blocks.expression("shape", DT, states=["m"], inputs=["rf", "fb"], outputs=["c", "fb"],
                           update=["0.5*m + 0.5*rf"], output=["3*rf - m", "tanh(m)"], params={})
    sat = blocks.saturation(DT, limits=[0.8], signals=["c"], outputs=["c_sat"])
    rl = blocks.rate_limiter(DT, rates=[5.0], signals=["c_sat"], outputs=["c_out"])
    return ct.interconnect([lp, ex, sat, rl], inputs=["r"], outputs=["c_out", "fb"], name="chain")


def _timed_chain():
    """The chain behind a rate transition of factor 3."""
    hold = blocks.rate_transition(DT, factor=3, signals=["c_out", "fb"], outputs=["v_held", "w_held"])
    return ct.interconnect([_chain(), hold], inputs=["r"], outputs=["v_held", "w_held", "fb"], name="timed")


@pytest.mark.parametrize("seed", [*range(6), "chain", "timed"])
def test_generated_diagram_step_equals_the_reference_stepper_bit_for_bit(tmp_path, seed):
    system = {"chain": _chain, "timed": _timed_chain}.get(seed, lambda: random_diagram(seed)[0])()
    d = analyse(system)
    so = _compile(tmp_path, diagram_step_c(d).replace("static void diagram_step", "void diagram_step"))
    so.diagram_step.argtypes = [ctypes.c_double] + [ARR] * 5
    rng = np.random.default_rng(7)
    p = np.array(list(d.parameters.values()))
    x = rng.uniform(-0.5, 0.5, d.nstates)
    mismatches, n_y, largest = 0, len(d.outputs), 0.0
    for k in range(1000):
        u = rng.uniform(-1, 1, len(d.inputs))
        y_py, xn_py = d.step(k * DT, x, u)
        y_c, xn_c = np.zeros(n_y), np.zeros(d.nstates)
        so.diagram_step(k * DT, *(np.ascontiguousarray(v).ctypes.data_as(ARR) for v in (x, u, p, y_c, xn_c)))
        mismatches += int(y_c.tobytes() != y_py.tobytes()) + int(xn_c.tobytes() != xn_py.tobytes())
        x, largest = xn_py, max(largest, float(np.max(np.abs(y_py))))
    assert mismatches == 0
    assert largest > 1e-3  # the outputs move
