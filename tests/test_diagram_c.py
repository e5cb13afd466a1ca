"""fmi.diagram_c: the C of an LTI and of an expression leaf, compiled by gcc, equals the Python leaf bit for bit."""

import ctypes
import shutil
import subprocess

import control as ct
import numpy as np
import pytest

from nonholo_ctrl import blocks
from nonholo_ctrl.fmi.diagram import analyse
from nonholo_ctrl.fmi.diagram_c import c_prefix, leaf_c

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


@pytest.mark.parametrize("index", [0, 1])
def test_generated_leaf_equals_python_bit_for_bit(tmp_path, index):
    leaf = _leaves()[index]
    pre = c_prefix(leaf.name)
    src = tmp_path / "leaf.c"
    src.write_text(leaf_c(leaf) + f"""
void out(const double *x, const double *u, const double *p, double *y) {{ {pre}_output(x, u, p, y); }}
void upd(const double *x, const double *u, const double *p, double *xn) {{ {pre}_update(x, u, p, xn); }}
""")
    lib = tmp_path / "leaf.so"
    subprocess.run(["gcc", "-std=c99", "-O2", "-ffp-contract=off", "-Wall", "-Werror", "-shared", "-fPIC",
                    str(src), "-o", str(lib), "-lm"], check=True, timeout=120)
    so = ctypes.CDLL(str(lib))
    arr = ctypes.POINTER(ctypes.c_double)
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
