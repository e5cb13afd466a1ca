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

# Public names without a numpydoc Parameters and/or Returns section, in the modules being rewritten elsewhere
# (cli*, spec, straight_line, laws.chained, laws.trailer, blocks.fmu, mavlink, campaign, fmi) and in those not yet
# converted (bench, experiments, signals, laws.chained_symbolic). This list may only shrink: a name that gains its
# sections must be deleted here (test_allow_list_is_current fails otherwise), and a new public name must come
# with its sections (test_public_names_have_numpydoc_sections).
KNOWN_MISSING: dict[str, tuple[str, ...]] = {
    "nonholo_ctrl.bench": ("run_benchmark",),
    "nonholo_ctrl.bench.blocks": ("measure", "run",),
    "nonholo_ctrl.bench.bridge": ("law_sample_cost", "measure", "run",),
    "nonholo_ctrl.bench.campaign": ("run",),
    "nonholo_ctrl.bench.cosim": ("measure", "run",),
    "nonholo_ctrl.bench.fmu": ("measure", "run",),
    "nonholo_ctrl.bench.kernels_python": ("baseline_tree", "run", "time_way",),
    "nonholo_ctrl.bench.posture": ("PostureMetrics", "evaluate", "laws", "markdown", "metrics", "run",
        "sign_changes", "suite",),
    "nonholo_ctrl.bench.rover": ("measure", "run",),
    "nonholo_ctrl.bench.terminal": ("NoiseRow", "markdown", "noise_study", "run",),
    "nonholo_ctrl.bench.timing": ("best_time",),
    "nonholo_ctrl.blocks.fmu": ("fmu",),
    "nonholo_ctrl.campaign.cli": ("ProgressBar", "add_subcommands",),
    "nonholo_ctrl.campaign.components": ("bounds_error", "build_law", "build_plant", "law_names", "law_params",
        "law_plants", "plant_names", "plant_params",),
    "nonholo_ctrl.campaign.figures": ("convergence_figure", "nonconverged_figure", "swept_axes", "write_figures",),
    "nonholo_ctrl.campaign.runner": ("CampaignResult", "campaign_starts", "dask_client", "run_campaign",),
    "nonholo_ctrl.campaign.seeds": ("starts_rng", "task_seed",),
    "nonholo_ctrl.campaign.spec": ("CampaignSpec", "cell_parts", "from_dict", "load_spec", "validate",),
    "nonholo_ctrl.campaign.starts": ("StartSpec", "check_starts", "draw_starts",),
    "nonholo_ctrl.campaign.store": ("done_tasks", "prepare", "read_results", "to_table", "write_atomic",
        "write_task",),
    "nonholo_ctrl.campaign.summary": ("axis_value", "markdown", "summarize",),
    "nonholo_ctrl.campaign.tasks": ("Task", "build", "build_cell", "make_tasks", "run_task", "simulate_task",
        "task_key",),
    "nonholo_ctrl.cli": ("attach_negative_values", "build_parser", "main",),
    "nonholo_ctrl.cli_drive": ("add_subcommands", "law_factory", "read_path_file", "run_drive", "run_plot_log",),
    "nonholo_ctrl.cli_simulate": ("add_subcommands", "describe_registry", "final_error", "numbers", "parse_param",
        "run", "write_csv", "write_plot",),
    "nonholo_ctrl.experiments": ("run_all",),
    "nonholo_ctrl.experiments.chapter3": ("run", "unit_circle_starts",),
    "nonholo_ctrl.experiments.chapter4": ("config_error", "corridor_follower", "run",),
    "nonholo_ctrl.experiments.chapter6": ("draw_car_trailers", "envelope_rate", "parking_figure", "parking_run",
        "run", "switching_rates", "thesis_run", "tmw_run",),
    "nonholo_ctrl.fmi.cli": ("add_subcommands", "parse_param",),
    "nonholo_ctrl.fmi.components": ("Fmu", "FmuComponent", "LawComponent", "NoiseComponent", "PlantComponent",),
    "nonholo_ctrl.fmi.exporter": ("compile_binary", "export", "find_compiler", "write_sources",),
    "nonholo_ctrl.fmi.host": ("FmuInstance",),
    "nonholo_ctrl.fmi.master": ("System", "cosimulate", "n_steps", "periods_in_steps",),
    "nonholo_ctrl.fmi.ssp": ("export_system", "system_structure",),
    "nonholo_ctrl.laws.chained": ("ChainedStabilizer", "default_f", "eta_default", "libm_pow", "p4_constants",
        "symbolic_f",),
    "nonholo_ctrl.laws.chained_symbolic": ("ChainedLaw", "ChainedLawLiteral",),
    "nonholo_ctrl.laws.trailer": ("TrailerStabilizer",),
    "nonholo_ctrl.mavlink.autopilot": ("ArduPilotRover", "PX4Rover", "RoverAutopilot", "Target", "make_autopilot",
        "px4_custom_mode",),
    "nonholo_ctrl.mavlink.bridge": ("Bridge", "DriveLog", "DriveResult", "final_goal", "px4_velocity", "saturate",),
    "nonholo_ctrl.mavlink.cli": ("add_subcommands", "build_rover",),
    "nonholo_ctrl.mavlink.fmu_plant": ("FmuPlant",),
    "nonholo_ctrl.mavlink.frames": ("body_setpoint_from_command", "command_from_body_setpoint",
        "global_from_local", "local_from_global", "ned_from_pose", "ned_velocity", "omega_from_yaw_rate",
        "pose_from_ned", "theta_from_yaw", "yaw_from_theta", "yaw_rate_from_omega",),
    "nonholo_ctrl.mavlink.link": ("link_address", "mavutil", "read_signing_key",),
    "nonholo_ctrl.mavlink.params": ("ParamStore", "RoverParam", "read_param_file", "table_names",),
    "nonholo_ctrl.mavlink.sim_rover": ("SimRover", "make_plant",),
    "nonholo_ctrl.signals": ("chained_state", "trailer_state",),
    "nonholo_ctrl.spec": ("Defaults", "LawSpec", "Param", "PlantSpec", "Signal", "names", "param_table",),
    "nonholo_ctrl.straight_line": ("Program", "program",),
}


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


# The modules mypy checks clean ([tool.mypy] in pyproject.toml); this list may only grow. The rest of the package
# (mavlink, fmi, campaign, cli*, bench, laws.chained/trailer/chained_symbolic, _validation, blocks.fmu) still has
# errors: `mypy` with no arguments reports them all.
MYPY_CLEAN = (
    "geometry.py", "models", "laws/circle.py", "laws/path_follower.py", "laws/path_validation.py", "laws/bounds.py",
    "laws/baselines.py", "laws/design.py", "laws/teel_murray_walsh.py", "simulate.py", "analysis.py", "metrics.py",
    "paths.py", "loop.py", "protocol.py", "registry.py", "plots.py", "blocks/_core.py", "blocks/controllers.py",
    "blocks/plants.py", "blocks/signals.py", "chained_form.py", "spec.py", "signals.py", "straight_line.py",
)


def test_mypy_clean_on_typed_modules():
    pytest.importorskip("mypy", reason="the docs extra is not installed: pip install -e '.[docs]'")
    files = [str(ROOT / "nonholo_ctrl" / f) for f in MYPY_CLEAN]
    proc = subprocess.run([sys.executable, "-m", "mypy", "--follow-imports=silent", *files], cwd=ROOT,
                          capture_output=True, text=True, timeout=scaled(600))
    assert proc.returncode == 0, proc.stdout[-4000:]
    assert proc.stdout.startswith("Success: no issues found in ")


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
