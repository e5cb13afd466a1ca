"""Straight-line programs: right values, the same text for Python and C, and bit-equal results once compiled."""

import ctypes
import subprocess

import numpy as np
import pytest
import sympy as sp

from nonholo_ctrl import chained_form, straight_line
from nonholo_ctrl.cmodel.compiler import CFLAGS, find_compiler
from nonholo_ctrl.laws.chained import libm_pow
from nonholo_ctrl.laws.chained_symbolic import chained_law

x, y, z = sp.symbols("x y z")


def _random_polynomial(rng, n_terms: int) -> sp.Expr:
    return sp.Add(*[int(rng.integers(-9, 10)) * x ** int(rng.integers(0, 6)) * y ** int(rng.integers(0, 4))
                    * z ** int(rng.integers(0, 3)) for _ in range(n_terms)])


def test_program_values_equal_exact_evaluation():
    """Polynomials with rational coefficients, evaluated on numpy arrays, agree with sympy's exact rational value
    to 1e-14 relative."""
    rng = np.random.default_rng(1)
    exprs = [_random_polynomial(rng, 30), sp.Rational(3, 7) * x * y - sp.Rational(1, 2), x**7 * z, y, x / (y * y + 1)]
    f = straight_line.program(exprs, (x, y, z)).function()
    pts = rng.uniform(-1.5, 1.5, (50, 3))
    got = np.array([np.broadcast_to(v, (50,)) for v in f(*pts.T)])
    for i, p in enumerate(pts):
        point = dict(zip((x, y, z), (sp.Rational(float(v)) for v in p), strict=True))
        exact = np.array([float(e.subs(point)) for e in exprs])
        np.testing.assert_allclose(got[:, i], exact, rtol=1e-14, atol=1e-14)


def test_long_sums_are_split_and_compile():
    """A 3,375-term sum (beyond what CPython compiles as one expression) runs, in partial sums of CHUNK terms."""
    rng = np.random.default_rng(2)
    expr = sp.Add(*[int(rng.integers(1, 5)) * x**i * y**j * z**k
                    for i in range(15) for j in range(15) for k in range(15)])
    prog = straight_line.program([expr], (x, y, z), cse=False)
    assert len(prog.assignments) == 3375 // straight_line.CHUNK
    point = (0.9, -0.8, 0.7)
    value = prog.function()(*np.array(point)[:, None])[0]
    exact = float(expr.subs(dict(zip((x, y, z), map(sp.Rational, point), strict=True))))
    assert value == pytest.approx(exact, rel=1e-12)


@pytest.mark.parametrize("bad", [sp.sin(x), x ** sp.Rational(1, 3), sp.sqrt(x), sp.Float(0.1) * x, 2**60 * x,
                                 x**129, x**-129])
def test_program_refuses_what_c_and_python_would_evaluate_differently(bad):
    with pytest.raises(ValueError):
        straight_line.program([bad + y], (x, y))


def test_unused_arguments_are_listed_and_names_must_differ():
    prog = straight_line.program([x * x], (x, y))
    assert prog.unused == ("y",)
    assert "(void)y;" in prog.c_function("f", {"a": 2}, "out")
    with pytest.raises(ValueError, match="distinct"):
        straight_line.program([x], (x, sp.Symbol("x")))
    with pytest.raises(ValueError, match="hold"):
        prog.c_function("f", {"a": 3}, "out")


def _compiled(tmp_path, prog: straight_line.Program):
    src = tmp_path / "prog.c"
    src.write_text("#include <math.h>\n" + prog.c_function("prog", {"a": len(prog.args)}, "out")
                   .replace("static void", "void"))
    lib = tmp_path / "prog.so"
    flags = [f for f in CFLAGS if f != "-fvisibility=hidden"]
    subprocess.run([find_compiler(), *flags, "-o", str(lib), str(src), "-lm"], check=True)
    return ctypes.CDLL(str(lib)).prog


PROGRAMS = {  # the programs the FMUs print
    "gamma n=4": lambda: chained_law(4).gamma_program,
    "gamma n=7": lambda: chained_law(7).gamma_program,
    "trailer kernel n=1": lambda: chained_form.kernel(1),
    "trailer kernel n=3": lambda: chained_form.kernel(3),
}


@pytest.mark.parametrize("name", list(PROGRAMS))
def test_c_and_numpy_give_the_same_bits(tmp_path, name):
    """Each program compiled by gcc (the FMU flags) and evaluated by numpy on 10^4 random arguments (arrays):
    every output bit-identical; the C and Python lines are the same text."""
    prog = PROGRAMS[name]()
    c_src = prog.c_function("prog", {"a": len(prog.args)}, "out")
    for target, code in prog.assignments:
        assert f"    {target} = {code}" in prog.python_source()
        assert f"    const double {target} = {code};" in c_src
    func = _compiled(tmp_path, prog)
    n_in, n_out = len(prog.args), len(prog.outputs)
    rng = np.random.default_rng(3)
    args = rng.uniform(-2.0, 2.0, (10_000, n_in))
    py = np.array([np.broadcast_to(v, (len(args),)) for v in prog.function()(*args.T)]).T
    a, out = (ctypes.c_double * n_in)(), (ctypes.c_double * n_out)()
    c = np.empty_like(py)
    for i, row in enumerate(args):
        a[:] = row
        func(a, out)
        c[i] = out[:]
    assert np.array_equal(c, py)


_t = sp.Symbol("t")
SCALAR = {  # name: (f, the functions the program may call, argument range, highest derivative)
    "sin cos exp log": (sp.sin(_t / 2) ** 4 * sp.exp(-sp.cos(sp.pi * _t)) + sp.log(2 + sp.cos(_t)),
                        ("sin", "cos", "exp", "log"), 20.0, 2),
    # sqrt as x**(k/2): sqrt(x) times a product
    "every libm function": (sp.tan(_t / 3) + sp.asin(_t / 2) * sp.acos(_t / 3) + sp.atan(_t) ** 2
                            + sp.atan2(_t, 2 + _t**2) + sp.sinh(_t) * sp.cosh(_t / 2) + sp.tanh(2 * _t)
                            + sp.sqrt(2 + _t) ** 3 + 1 / sp.sqrt(3 - _t) + sp.exp(sp.sin(_t)) * sp.log(2 + sp.cos(_t)),
                            tuple(straight_line.LIBM), 0.99, 3),
}


@pytest.mark.parametrize("name", list(SCALAR))
def test_scalar_program_with_libm_functions_gives_c_bits(tmp_path, name):
    """A program calling libm functions (a custom f and its derivatives): Python (math) and gcc give the same bits
    on 2,000 arguments, and the values of sympy's exact evaluation to 1e-12; every allowed function is called."""
    f, functions, span, order = SCALAR[name]
    derivatives = [sp.diff(f, _t, m) for m in range(order + 1)]
    prog = straight_line.program(derivatives, (_t,), functions=functions)
    for function in functions:
        assert f"{function}(" in prog.python_source(), function
    func, py = _compiled(tmp_path, prog), prog.function()
    a, out = (ctypes.c_double * 1)(), (ctypes.c_double * (order + 1))()
    for x in np.random.default_rng(5).uniform(-span, span, 2000):
        a[0] = x
        func(a, out)
        assert list(out) == py(float(x))
    exact = [float(d.subs(_t, sp.Rational(1, 3)).evalf(30)) for d in derivatives]
    np.testing.assert_allclose(py(1 / 3), exact, rtol=1e-12)


def test_scalar_programs_refuse_unknown_functions_and_half_powers_without_sqrt():
    with pytest.raises(ValueError, match="unknown functions"):
        straight_line.program([_t], (_t,), functions=("abs",))
    with pytest.raises(ValueError, match="only integer powers"):
        straight_line.program([sp.sqrt(_t)], (_t,), functions=("sin",))


def test_libm_pow_is_glibcs_pow():
    """The root of (6.57) is math.pow (glibc) element-wise, for arrays, scalars and 0-d arrays."""
    import math

    z = np.random.default_rng(4).uniform(0, 3, 1000)
    assert np.array_equal(libm_pow(z, 0.25), [math.pow(v, 0.25) for v in z])
    assert libm_pow(np.float64(2.0), 1 / 6) == math.pow(2.0, 1 / 6)
    assert libm_pow(np.array(0.0), 0.25).shape == ()
