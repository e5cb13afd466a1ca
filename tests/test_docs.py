"""The documentation: the Sphinx site builds without a warning, its generated pages match the code, and every public
name has a numpydoc Parameters/Returns section (or is on the shrinking allow-list below)."""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from timing import scaled

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
sys.path.insert(0, str(DOCS / "_ext"))

pytest.importorskip("sphinx", reason="the docs extra is not installed: pip install -e '.[docs]'")
pytest.importorskip("numpydoc", reason="the docs extra is not installed: pip install -e '.[docs]'")

import nonholo_docs  # noqa: E402
import nonholo_docs_audit  # noqa: E402

# Public names without a numpydoc Parameters and/or Returns section (none left). This list may only shrink: a name that
# gains its sections must be deleted here (test_allow_list_is_current fails otherwise), and a new public name must
# come with its sections (test_public_names_have_numpydoc_sections).
KNOWN_MISSING: dict[str, tuple[str, ...]] = {}


def _missing() -> dict[str, list[str]]:
    return dict(nonholo_docs_audit.audit())


def _allowed() -> set[str]:
    return {f"{mod}.{name}" for mod, names in KNOWN_MISSING.items() for name in names}


def test_public_names_have_numpydoc_sections():
    audited = list(nonholo_docs_audit.public_modules())
    assert len(audited) > 50  # every public module is walked (nonholo_ctrl has ~90)
    lacking = {k: v for k, v in _missing().items() if k not in _allowed()}
    assert lacking == {}, "public names without a numpydoc Parameters/Returns section: " + ", ".join(
        f"{k} ({'/'.join(v)})" for k, v in sorted(lacking.items()))


def test_allow_list_is_current():
    stale = sorted(_allowed() - set(_missing()))
    assert stale == [], f"these names have their sections now (or are gone): delete them from KNOWN_MISSING: {stale}"


def test_audit_flags_a_prose_docstring():
    def prose(q, k: float = 1.0) -> float:
        """Just prose, no sections."""
        return k

    def documented(q, k: float = 1.0) -> float:
        """Documented.

        Parameters
        ----------
        q : array_like
            A configuration.
        k : float, default 1.0
            A gain.

        Returns
        -------
        float
            The gain.
        """
        return k

    def nothing() -> None:
        """Nothing to document: no parameters, no value."""

    assert nonholo_docs_audit.missing_sections(prose) == ["Parameters", "Returns"]
    assert nonholo_docs_audit.missing_sections(documented) == []
    assert nonholo_docs_audit.missing_sections(nothing) == []


def _parameter_mismatch(obj) -> tuple[list[str], list[str]] | None:
    """(signature parameters not documented, documented names not in the signature) of a function or a class's
    constructor written in the package; None if it has no Parameters section (the audit above reports that)."""
    import inspect
    import warnings

    from numpydoc.docscrape import ClassDoc, FunctionDoc

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        if inspect.isclass(obj):
            if not (getattr(obj.__init__, "__module__", None) or "").startswith("nonholo_ctrl"):
                return None
            doc = ClassDoc(obj, config={"show_class_members": False})
            entries, func = doc["Parameters"] or doc["Attributes"], obj.__init__
        else:
            entries, func = FunctionDoc(obj, config={})["Parameters"], obj
    if not entries:
        return None
    documented = {n.strip().lstrip("*") for p in entries for n in p.name.split(",")}
    params = list(inspect.signature(func).parameters)
    if inspect.isclass(obj):
        params = params[1:]  # self
    missing = [n for n in params if n not in documented]
    extra = sorted(documented - set(params))
    return (missing, extra) if missing or extra else None


def test_documented_parameters_are_the_signatures():
    """Every numpydoc Parameters section names exactly the parameters of its function or constructor."""
    import inspect

    seen, wrong = set(), {}
    for module in nonholo_docs_audit.public_modules():
        for name in nonholo_docs_audit.public_names(module):
            obj = getattr(module, name)
            if not (inspect.isfunction(obj) or inspect.isclass(obj)) or not obj.__module__.startswith("nonholo_ctrl"):
                continue
            key = f"{obj.__module__}.{obj.__qualname__}"
            seen.add(key)
            mismatch = _parameter_mismatch(obj)
            if mismatch:
                wrong[key] = mismatch
    assert len(seen) > 300  # every public function and class, each once (345 when written)
    assert wrong == {}, f"(undocumented, not in the signature) per name: {wrong}"

    def stale(q, gain: float = 1.0) -> float:
        """A renamed parameter.

        Parameters
        ----------
        q : array_like
            A configuration.
        k : float, default 1.0
            The gain's old name.

        Returns
        -------
        float
            The gain.
        """
        return gain

    assert _parameter_mismatch(stale) == (["gain"], ["k"])


def _walk(parser: argparse.ArgumentParser, path: tuple[str, ...]) -> dict[tuple[str, ...], argparse.ArgumentParser]:
    out = {path: parser}
    for name, _, sub in nonholo_docs._subparsers(parser):
        out.update(_walk(sub, (*path, name)))
    return out


def test_cli_reference_rows_are_the_parsers_arguments():
    from nonholo_ctrl.cli import build_parser

    commands = _walk(build_parser(), ("nonholo-ctrl",))
    assert {c[1] for c in commands if len(c) > 1} >= {"simulate", "demo", "bench", "campaign", "fmu", "sim-rover",
                                                     "drive", "plot-log"}
    for path, parser in commands.items():
        rows = nonholo_docs.argument_rows(parser)
        expected = [a for a in parser._actions
                    if not isinstance(a, (argparse._SubParsersAction, argparse._HelpAction))]
        assert len(rows) == len(expected), path
        for row, action in zip(rows, expected, strict=True):
            assert row[0].astext().split(" ")[0].rstrip(",") == (action.option_strings or [action.dest])[0], path


def test_param_tables_are_the_registry():
    from nonholo_ctrl.registry import LAWS, PLANTS

    for spec in (*LAWS.values(), *PLANTS.values()):
        rows = nonholo_docs.param_rows(spec)
        assert [r[0].astext() for r in rows] == list(spec.params), spec.name
        for row, p in zip(rows, spec.params.values(), strict=True):
            assert row[1].astext() == ("required" if p.required else nonholo_docs._format_default(p.default))
            assert row[4] == p.kind and row[5] == p.description
    circle = {r[0].astext(): r for r in nonholo_docs.param_rows(LAWS["circle"])}
    assert circle["k"][1].astext() == repr(LAWS["circle"].params["k"].default) and circle["k"][2] == "1/s"


def test_bars_escaped_outside_literals():
    lines = ["|v| <= v_max and ``|x|`` stays", "no bars", "`a|b` then ||q||", "shape (*batch, n), (M, *batch)",
             "**params", "a * b and ``(*batch, 3)``"]
    nonholo_docs.escape_bars(None, "function", "f", None, {}, lines)
    assert lines == ["\\|v\\| <= v_max and ``|x|`` stays", "no bars", "`a|b` then \\|\\|q\\|\\|",
                     "shape (\\*batch, n), (M, \\*batch)", "**params", "a * b and ``(*batch, 3)``"]


def _sphinx(tmp_path: Path, builder: str, *extra: str, timeout: float) -> subprocess.CompletedProcess:
    """Build a copy of docs/ (generated sources stay in tmp_path) with warnings as errors."""
    src = tmp_path / "docs"
    shutil.copytree(DOCS, src, ignore=shutil.ignore_patterns("_build", "api", "gallery", "sg_execution_times.rst"))
    for name in ("README.md", "examples", "nonholo_ctrl"):
        (tmp_path / name).symlink_to(ROOT / name)
    env = {**os.environ, "MPLBACKEND": "Agg", "PYTHONPATH": str(tmp_path)}
    return subprocess.run([sys.executable, "-m", "sphinx", "-b", builder, "-W", "--keep-going", "-q", *extra,
                           str(src), str(src / "_build" / builder)], capture_output=True, text=True, env=env,
                          timeout=timeout)


def test_docs_build_without_warnings_dummy(tmp_path):
    """Every page and docstring parses without a warning (the dummy builder, gallery scripts not run)."""
    proc = _sphinx(tmp_path, "dummy", "-D", "plot_gallery=0", timeout=scaled(900))
    assert proc.returncode == 0, proc.stderr[-4000:]
    assert "WARNING" not in proc.stderr and "ERROR" not in proc.stderr, proc.stderr[-4000:]
    generated = {p.stem for p in (tmp_path / "docs" / "api").glob("*.rst")}
    assert {"nonholo_ctrl.simulate.simulate", "nonholo_ctrl.fmi.master.cosimulate", "nonholo_ctrl.blocks.fmu",
            "nonholo_ctrl.fmi.exporter.export", "nonholo_ctrl.mavlink.bridge.Bridge",
            "nonholo_ctrl.campaign.runner.run_campaign"} <= generated
    examples = {p.stem for p in (ROOT / "examples").glob("*.py")}
    assert {p.stem for p in (tmp_path / "docs" / "gallery").glob("*.rst")} >= examples


@pytest.mark.slow
def test_docs_html_build(tmp_path):
    """The full site (what ``bash run.sh docs`` builds): gallery executed, figures on the pages."""
    proc = _sphinx(tmp_path, "html", timeout=scaled(1800))
    assert proc.returncode == 0, proc.stderr[-4000:]
    html = tmp_path / "docs" / "_build" / "html"
    page = (html / "api" / "nonholo_ctrl.simulate.simulate.html").read_text()
    assert "Parameters" in page and "Returns" in page and "t_final" in page
    law = (html / "api" / "nonholo_ctrl.laws.circle.CircleStabilizer.html").read_text()
    assert "Registry parameters" in law and "terminal_tolerance" in law
    cli = (html / "cli.html").read_text()
    assert "nonholo-ctrl simulate" in cli and "nonholo-ctrl fmu export" in cli
    drawn = ("posture_stabilization", "block_diagram", "chained_n4", "trailer_parking", "corridor", "parallel_parking")
    for stem in drawn:  # every example but the MAVLink session draws a figure
        text = (html / "gallery" / f"{stem}.html").read_text()
        assert text.count("sphx_glr_" + stem + "_001.png") >= 1, stem


@pytest.fixture(scope="module", autouse=True)
def mypy_run():
    """mypy on the whole package, started when this module's first test starts: it type-checks while the docs
    build (both are subprocesses, on two cores side by side); ``test_mypy_clean_on_the_package`` takes its output.
    None without the docs extra."""
    try:
        import mypy  # noqa: F401
    except ImportError:
        yield None
        return
    proc = subprocess.Popen([sys.executable, "-m", "mypy"], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, stdin=subprocess.DEVNULL, text=True)
    try:
        yield proc
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.communicate()


def test_mypy_clean_on_the_package(mypy_run):
    """mypy ([tool.mypy] in pyproject.toml: the whole package) reports nothing."""
    pytest.importorskip("mypy", reason="the docs extra is not installed: pip install -e '.[docs]'")
    stdout, _stderr = mypy_run.communicate(timeout=scaled(600))
    assert mypy_run.returncode == 0, stdout[-4000:]
    assert stdout.startswith("Success: no issues found in ")
    assert int(stdout.split(" in ")[1].split()[0]) >= 100  # every module of the package was checked


# Files not held to this yet; this set may only shrink (it is empty: every public function is hinted).
UNHINTED_FILES: set[str] = set()


def _unhinted(source: str) -> list[str]:
    """Public functions and methods of ``source`` (module-level, or in a public class) with a parameter (other than
    self / cls) or a return (other than __init__'s) without an annotation."""
    import ast

    out = []

    def walk(body, cls=None):
        for node in body:
            if isinstance(node, ast.ClassDef) and not node.name.startswith("_"):
                walk(node.body, node.name)
            elif isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                if node.name.startswith("_") and node.name != "__init__":
                    continue
                a = node.args
                args = [*a.posonlyargs, *a.args, *a.kwonlyargs, *filter(None, (a.vararg, a.kwarg))]
                if cls is not None and args and args[0].arg in ("self", "cls"):
                    args = args[1:]
                if any(x.annotation is None for x in args) or (node.returns is None and node.name != "__init__"):
                    out.append(f"{cls}.{node.name}" if cls else node.name)

    walk(ast.parse(source).body)
    return out


def test_public_functions_have_type_hints():
    package = ROOT / "nonholo_ctrl"
    lacking = {}
    for path in sorted(package.rglob("*.py")):
        rel = path.relative_to(package)
        if rel.as_posix() in UNHINTED_FILES or any(p.startswith("_") and p != "__init__.py" for p in rel.parts):
            continue
        names = _unhinted(path.read_text())
        if names:
            lacking[rel.as_posix()] = names
    assert lacking == {}, f"public functions without full type hints: {lacking}"
    assert _unhinted("def f(x, y: int) -> int: ...\nclass C:\n    def m(self, q: float): ...\n") == ["f", "C.m"]


def _documented_defaults(cls) -> dict[str, str | None]:
    """name -> the text after 'default' in the class's numpydoc Parameters section (None: no default given)."""
    import re

    from numpydoc.docscrape import ClassDoc

    out = {}
    for p in ClassDoc(cls, config={"show_class_members": False})["Parameters"]:
        m = re.search(r"default (.+)$", p.type)
        for name in p.name.split(", "):
            out[name] = m.group(1) if m else None
    return out


def test_docstring_defaults_are_the_registry_defaults():
    """The defaults written in the law and plant docstrings (in the files converted so far) equal the Param tables."""
    import ast

    import numpy as np

    from nonholo_ctrl.registry import LAWS, PLANTS

    checked = 0
    for spec in (*LAWS.values(), *PLANTS.values()):
        documented = _documented_defaults(spec.cls)
        if not documented:  # a class not converted to numpydoc yet (see KNOWN_MISSING)
            continue
        assert set(documented) == set(spec.params), spec.name
        for name, text in documented.items():
            param = spec.params[name]
            if text is None:
                assert param.required or param.default is None, (spec.name, name)
                continue
            expected = param.default
            if text.startswith('"') or text == "None":
                assert ast.literal_eval(text) == expected, (spec.name, name, text, expected)
            else:
                value = np.pi / 2 if text == "pi/2" else ast.literal_eval(text)
                assert np.allclose(np.asarray(value, dtype=float), np.asarray(expected, dtype=float)), (
                    spec.name, name, text, expected)
            checked += 1
    assert checked >= 25  # circle 6, path follower 10, pomet 3, polar 5, TMW 3, the plants
