"""The expression language (nonholo_ctrl.expressions): hostile text refused in one line through every entry point
(the parser, the laws, `simulate`, `fmu export`, a campaign spec, a campaign on a LocalCluster) with a sentinel file
proving nothing ran; random valid text parses to the values sympy's own parser gives; the package never hands
text to sympy's parser."""

from __future__ import annotations

import json
import logging
import random
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import sympy as sp
from timing import scaled

from nonholo_ctrl import expressions
from nonholo_ctrl.campaign import SpecError, from_dict
from nonholo_ctrl.cli import main
from nonholo_ctrl.expressions import MAX_BITS, MAX_DEPTH, MAX_EXPONENT, MAX_LENGTH, ExpressionError, parse
from nonholo_ctrl.laws.chained import ChainedStabilizer
from nonholo_ctrl.laws.trailer import TrailerStabilizer

PACKAGE = Path(expressions.__file__).parent
T = sp.Symbol("t")
RUN = "__import__('os').system('touch SENTINEL')"

#: Classic Python sandbox escapes and size attacks; SENTINEL is replaced by the path of a file that must never
#: appear. Each is refused by the parser itself.
HOSTILE = [
    RUN, f"{RUN} or (1-cos(t))/2", f"{RUN} + t", f"(1-cos(t))/2 + 0*{RUN}",
    "().__class__.__bases__[0].__subclasses__()", "().__class__.__base__.__subclasses__()[0]",
    "''.__class__.__mro__[1].__subclasses__()",
    "[c for c in ().__class__.__base__.__subclasses__() if c.__name__ == 'catch_warnings'][0]()._module"
    ".__builtins__['__import__']('os').system('touch SENTINEL')",
    "getattr(__builtins__, '__import__')('os').system('touch SENTINEL')",
    "eval(\"__import__('os').system('touch SENTINEL')\")", "exec(\"open('SENTINEL', 'w').write('x')\")",
    "open('SENTINEL', 'w').write('x')", "compile('1', 'x', 'eval')", "globals()", "locals()['t']", "vars()",
    "dir()", "breakpoint()", "input()", "__builtins__", "__import__", "_",
    f"(lambda: {RUN})()", "lambda t: t", f"f\"{{{RUN}}}\"", f"[{RUN} for _ in 'a']", "{x: 1 for x in 'ab'}",
    "(x for x in ())", "{1, 2}", "{'a': 1}", "(t, t)", "[t]",
    "t.__class__", "sin.__globals__", "sin(t).func.__module__", "pi.__class__.__mro__", "E.evalf()",
    "t.subs(t, 1)", "Symbol('x')", "sympify('x')", "S('x')", "Integer(2)", "t[0]", "t[1:2]",
    "9**9**9", "2**10**100", "10**(10**10) + t", "(9**100)**100", "t**10**9", "9.0**9.0**9.0", "2**(9**9/2)",
    "2**1025", "-" * 500 + "t", "sin(" * (MAX_DEPTH + 1) + "t" + ")" * (MAX_DEPTH + 1),
    "(" * 300 + "t" + ")" * 300, "t+" * 600 + "t", "1" * 2000,
    "__\uff49\uff4d\uff50\uff4f\uff52\uff54__('os').system('touch SENTINEL')", "\uff53\uff49\uff4e(t)",
    "t\u200b+1", "t\x00", f"t\n+ {RUN}", "t\\\n+1",
    "(t := 1)", "t if t else 1", f"t and {RUN}", f"t or {RUN}", "t < 1", "not t", "~t", "t @ t", "t // 1",
    "t % 1", "t ^ 2", "t << 1", "'touch SENTINEL'", "b'x'", "...", "None", "True + t", "1j * t", "1e999 * t",
    "sin(x=t)", "sin(*[t])", "sin(**{'x': t})", "await t", "yield t", "import os", f"t; {RUN}",
    "u", "x + t", "t(0)", "pi(1)", "sin(t, t)", "atan2(t)", "", "   ", "sin(t) )", "1/0", "sqrt(-1) + t",
    "log(0)", f"(1-cos(t))/2 # {RUN}",
]
#: A few for the LocalCluster run (each costs a task round trip).
CLUSTER = [RUN, f"{RUN} or (1-cos(t))/2", "().__class__.__bases__[0].__subclasses__()", "9**9**9",
           "getattr(__builtins__, '__import__')('os').system('touch SENTINEL')"]


def _hostile(sentinel: Path) -> list[str]:
    return [h.replace("SENTINEL", str(sentinel)) for h in HOSTILE]


def _one_line(text: str) -> str:
    lines = text.strip().splitlines()
    assert len(lines) == 1, text
    return lines[0]


@pytest.fixture
def sentinel(tmp_path, monkeypatch):
    """The file a hostile expression would create; the test runs in tmp_path (a relative 'touch' lands there
    too) and fails if it, or anything else, appears."""
    monkeypatch.chdir(tmp_path)
    path = tmp_path / "SENTINEL"
    before = set(tmp_path.iterdir())
    yield path
    assert not path.exists()
    assert set(tmp_path.iterdir()) - before <= {tmp_path / "out", tmp_path / "spec.toml"}


def test_the_corpus_is_hostile_under_sympys_parser(tmp_path, monkeypatch):
    """Control: sympy's string parser (what the package used before) runs the first entries, creating the
    sentinel; so its absence in the other tests means something."""
    monkeypatch.chdir(tmp_path)
    sentinel = tmp_path / "SENTINEL"
    assert len(HOSTILE) >= 50 and len(set(HOSTILE)) == len(HOSTILE)
    for text in _hostile(sentinel)[:3]:
        sentinel.unlink(missing_ok=True)
        try:
            sp.sympify(text, locals={"t": T})
        except (sp.SympifyError, TypeError):
            pass
        assert sentinel.exists(), text


@pytest.mark.parametrize(("text", "column", "message"), [
    (RUN, 1, "function '__import__' cannot be called"),
    ("().__class__", 1, "tuple '()' is not allowed"),
    ("sin(t).func", 7, "attribute access '.func' is not allowed"),
    ("2*t[0]", 4, "subscript '[' is not allowed"),
    ("t + foo", 5, "name 'foo' is not allowed"),
    ("  t + foo", 7, "name 'foo' is not allowed"),
    ("t < 1", 3, "comparison '<' is not allowed"),
    ("t and 1", 3, "boolean operator 'and' is not allowed"),
    ("t ^ 2", 3, "operator '^' is not allowed (use ** for powers)"),
    ("sin(x=t)", 5, "keyword argument 'x=t' is not allowed"),
    ("sin(*t)", 5, "starred argument '*t' is not allowed"),
    ("9**9**9", 4, f"the exponent '9**9' is larger than {MAX_EXPONENT}"),
    ("t**1001", 4, f"the exponent '1001' is larger than {MAX_EXPONENT}"),
    ("(9**100)**100", 1, f"'(9**100)**100' gives a number beyond 2**{MAX_BITS}"),
    ("1 + \uff53in(t)", 5, "character '\uff53' is not allowed"),
    ("t # comment", 3, "character '#' is not allowed"),
    ("t + (lambda: 1)", 6, "lambda 'lambda: 1' is not allowed"),
    ("sin(t/2", 4, "'(' was never closed"),
    ("1/0", 1, "'1/0' is not a finite real number"),
])
def test_the_first_offending_token_and_its_column_are_named(text, column, message):
    with pytest.raises(ExpressionError) as info:
        parse(text, ("t",), what="f")
    line = _one_line(str(info.value))
    assert line.startswith(f"f: column {column}: {message}"), line


def test_size_limits():
    assert parse("t" + "+t" * ((MAX_LENGTH - 1) // 2)) == sp.Integer((MAX_LENGTH + 1) // 2) * T
    with pytest.raises(ExpressionError, match=f"f: {MAX_LENGTH + 1} characters, more than the {MAX_LENGTH}"):
        parse("t" * (MAX_LENGTH + 1), what="f")
    assert parse("-" * (MAX_DEPTH - 1) + "t") == (-1) ** (MAX_DEPTH - 1) * T
    with pytest.raises(ExpressionError, match=f"nesting deeper than {MAX_DEPTH}"):
        parse("-" * MAX_DEPTH + "t")
    assert parse(f"t**{MAX_EXPONENT}") == T**MAX_EXPONENT
    assert parse("2**1000") == sp.Integer(2) ** 1000 and parse("(1/2)**1000") == sp.Rational(1, 2**1000)
    with pytest.raises(ExpressionError, match="beyond 2\\*\\*1024"):
        parse("2**1000*2**100")
    with pytest.raises(ExpressionError, match="beyond 2\\*\\*1024"):
        parse(str(2**1024))


def test_variables_functions_and_constants_are_arguments():
    x, u = sp.symbols("x u")
    assert parse("atan2(x, u) + tanh(u) - abs(x)", {"x": x, "u": u}) == sp.atan2(x, u) + sp.tanh(u) - sp.Abs(x)
    assert parse("k*x1 + E**2 - pi", ("k", "x1")) == sp.Symbol("k") * sp.Symbol("x1") + sp.E**2 - sp.pi
    with pytest.raises(ExpressionError, match="name 't' is not allowed"):
        parse("x + t", ("x",))
    with pytest.raises(ExpressionError, match="function 'tan' cannot be called"):
        parse("tan(t)", functions=("sin",))
    for bad in ("sin", "__x", "pi", "a b"):
        with pytest.raises(ValueError, match="variables must"):
            parse("1", (bad,))
    with pytest.raises(TypeError, match="expression must be a string, got bytes"):
        parse(b"t")


def test_hostile_corpus_is_refused_by_the_parser_and_the_laws(sentinel):
    for text in _hostile(sentinel):
        with pytest.raises(ExpressionError) as info:
            parse(text, ("t",), what="f")
        assert re.match(r"f: (column \d+: |\d+ characters|empty)", _one_line(str(info.value))), text
        for build in (lambda f: ChainedStabilizer(3, f=f), lambda f: TrailerStabilizer((1.0,), f=f)):
            with pytest.raises(ExpressionError) as info:
                build(text)
            assert _one_line(str(info.value)).startswith("f: "), text


def test_hostile_corpus_is_refused_by_simulate_and_fmu_export(sentinel, capsys):
    for text in _hostile(sentinel):
        for args, prefix in [
            (["simulate", "--law", "chained", "--param", "n=3", "--start", "0,0.1,0.1", "--t-final", "1"],
             "nonholo-ctrl: error: --param: f: "),
            (["simulate", "--law", "trailer", "--start", "0.5,0.5,0,0", "--t-final", "1"],
             "nonholo-ctrl: error: --param: f: "),
            (["fmu", "export", "chained", "--param", "n=3", "-o", str(sentinel.parent / "x.fmu")],
             "nonholo-ctrl: error: --param: f: "),
        ]:
            with pytest.raises(SystemExit) as info:
                main([*args, "--param", f"f={text}"])
            err = capsys.readouterr().err
            assert info.value.code == 2 and _one_line(err).startswith(prefix), (text, err)
    assert not (sentinel.parent / "x.fmu").exists()


def _spec(f: str) -> dict:
    return {"name": "hostile", "law": "chained", "horizon": 1.0, "dt": 0.1, "chunk": 2,
            "law_params": {"n": 3, "f": f},
            "starts": {"kind": "box", "n": 2, "low": [-1.0, -1.0, -1.0], "high": [1.0, 1.0, 1.0]}}


def _toml(f: str) -> str:
    """The spec of :func:`_spec` as TOML (a JSON string is a TOML basic string)."""
    return (f'name = "hostile"\nlaw = "chained"\nhorizon = 1.0\ndt = 0.1\nchunk = 2\n[law_params]\nn = 3\n'
            f'f = {json.dumps(f)}\n[starts]\nkind = "box"\nn = 2\nlow = [-1.0, -1.0, -1.0]\nhigh = [1.0, 1.0, 1.0]\n')


def test_hostile_corpus_is_refused_by_a_campaign_spec(sentinel, capsys):
    path = sentinel.parent / "spec.toml"
    for text in _hostile(sentinel):
        with pytest.raises(SpecError, match="f: "):
            from_dict(_spec(text))
        path.write_text(_toml(text))
        rc = main(["campaign", str(path), "-o", str(sentinel.parent / "out"), "--scheduler", "serial"])
        err = capsys.readouterr().err
        assert rc == 2 and _one_line(err).startswith(f"nonholo-ctrl campaign: bad spec {path}: grid cell 0 {{}}: f: ")
    assert not (sentinel.parent / "out").exists()


def test_the_issues_reproducer_in_a_subprocess(tmp_path):
    cmd = [sys.executable, "-m", "nonholo_ctrl.cli", "simulate", "--law", "chained", "--param", "n=4", "--param",
           "f=__import__('os').system('touch SOMEFILE') or (1-cos(t))/2", "--start", "0,-0.1,0.1,1"]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=scaled(120), cwd=tmp_path)
    assert proc.returncode == 2 and proc.stdout == ""
    assert _one_line(proc.stderr).startswith("nonholo-ctrl: error: --param: f: column 1: function '__import__' "
                                             "cannot be called")
    assert list(tmp_path.iterdir()) == []


def test_hostile_specs_on_a_local_cluster(sentinel):
    """A campaign spec handed to a LocalCluster is refused before any task; a task carrying the text anyway
    (built past the spec check) is refused on the worker, which parses it with the same whitelist."""
    distributed = pytest.importorskip("distributed")
    from nonholo_ctrl.campaign import run_campaign
    from nonholo_ctrl.campaign.tasks import make_tasks, run_task

    good = from_dict(_spec("sin(t/2)**4"))
    cluster = distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True, host="127.0.0.1",
                                       dashboard_address=None, silence_logs=logging.ERROR)
    try:
        with distributed.Client(cluster) as client:
            client.wait_for_workers(1, timeout=scaled(60))
            for text in [h.replace("SENTINEL", str(sentinel)) for h in CLUSTER]:
                with pytest.raises(SpecError, match="f: column"):
                    run_campaign(_unvalidated(good, text), sentinel.parent / "out", client=client)
                task = make_tasks(_unvalidated(good, text), np.zeros((2, 3)))[0]
                future = client.submit(run_task, task, pure=False)
                with pytest.raises(ExpressionError, match="f: column"):
                    future.result(timeout=scaled(60))
            assert client.submit(run_task, make_tasks(good, np.zeros((2, 3)))[0]).result(
                timeout=scaled(60))["cell"].tolist() == [0, 0]
    finally:
        cluster.close()
    assert not (sentinel.parent / "out").exists()


def _unvalidated(spec, f: str):
    """``spec`` with law parameter f replaced, without the spec check (what a tampered spec would carry)."""
    from dataclasses import replace

    return replace(spec, law_params={**spec.law_params, "f": f})


# --- valid expressions: the same values as sympy's own parser -------------------------------------------------

_UNARY = ("sin", "cos", "tan", "exp", "log", "sqrt", "abs", "tanh", "atan", "sinh", "cosh")


def _random_expression(rng: random.Random, depth: int) -> str:
    """Text of a random expression in t (numbers, pi, E, + - * / **, unary minus, calls)."""
    if depth == 0 or rng.random() < 0.25:
        return rng.choice(["t", "t", str(rng.randint(1, 9)), f"{rng.randint(1, 40) / 8}", "pi", "E", "(-t)"])
    kind = rng.random()
    a = _random_expression(rng, depth - 1)
    if kind < 0.3:
        name = rng.choice(_UNARY)
        return f"{name}({a}{'' if 't' in a or name not in ('log', 'sqrt') else ' + t'})"
    if kind < 0.35:
        return f"atan2({a}, {_random_expression(rng, depth - 1)})"
    if kind < 0.45:
        return f"({a})**{rng.choice(['2', '3', '-1', '(1/2)', '0.5', '-2'])}"
    if kind < 0.5:
        return f"-({a})"
    op = rng.choice([" + ", "-", "*", " / ", "+"])
    return f"({a}){op}({_random_expression(rng, depth - 1)})"


def _values(expr: sp.Expr, points) -> np.ndarray:
    return np.array([complex(sp.N(expr.subs(T, v), 20)) for v in points])


def test_200_random_valid_expressions_match_sympys_parser():
    """Texts are drawn until 200 distinct ones parse; the language refuses only constants that are not finite
    reals (log(-6), 1/(t - t)), and each such refusal is checked against sympy's value of the named token."""
    rng = random.Random(19)
    points = (-0.9, 0.3, 1.1, 2.7)
    texts: dict[str, sp.Expr] = {}
    refused = 0
    while len(texts) < 200:
        text = _random_expression(rng, 4)
        try:
            texts[text] = parse(text, ("t",))
        except ExpressionError as exc:
            token = re.search(r"column \d+: '(.*)' is not a finite real number", str(exc))
            assert token, str(exc)
            value = sp.sympify(token.group(1), locals={"t": T})
            assert value.has(sp.zoo, sp.nan) or value.is_real is False, (text, value)
            refused += 1
    assert refused < 20
    finite = 0
    for text, mine in texts.items():
        reference = sp.sympify(text, locals={"t": T})  # generated, known-safe text: the test only
        a, b = _values(mine, points), _values(reference, points)
        ok = np.isfinite(a) & np.isfinite(b)
        np.testing.assert_array_equal(np.isfinite(a), np.isfinite(b), err_msg=text)
        np.testing.assert_allclose(a[ok], b[ok], rtol=1e-12, atol=1e-300, err_msg=text)
        finite += int(ok.sum())
    assert finite > 0.8 * 200 * len(points)


def test_a_custom_f_whose_derivatives_grow_is_refused():
    from nonholo_ctrl.laws.chained import MAX_DERIVATIVE_OPS, symbolic_f

    assert sp.count_ops(sp.diff(symbolic_f("sin(sin(sin(t)))", 8)[0], T, 8)) < MAX_DERIVATIVE_OPS
    with pytest.raises(ValueError, match=f"order 5 has more than {MAX_DERIVATIVE_OPS} operations"):
        symbolic_f("sin(sin(sin(sin(sin(t)))))", 8)


# --- the package never gives text to sympy's parser or to eval --------------------------------------------------

_FORBIDDEN = re.compile(r"\b(sympify|parse_expr|eval|lambdify|literal_eval)\s*\(|\bS\(|\b(sp|sympy)\.S\b"
                        r"|\bsympify\b|\bparse_expr\b")
#: exec/compile only where generated code (straight_line's printed programs) becomes a function.
_EXEC = re.compile(r"\b(exec|compile)\s*\(")


def test_no_sympify_parse_expr_or_eval_in_the_package():
    offenders, execs = [], []
    for path in sorted(PACKAGE.rglob("*.py")):
        for number, line in enumerate(path.read_text().splitlines(), 1):
            code = line.split("#", 1)[0]
            where = f"{path.relative_to(PACKAGE.parent)}:{number}: {line.strip()}"
            if _FORBIDDEN.search(code):
                offenders.append(where)
            if _EXEC.search(code) and not re.search(r"re\.compile\(", code):
                execs.append(where)
    assert offenders == []
    assert [e.split(":")[0] for e in execs] == ["nonholo_ctrl/straight_line.py"], execs
    assert _FORBIDDEN.search("x = sp.sympify(text)") and _FORBIDDEN.search("sympy.S('1')")
