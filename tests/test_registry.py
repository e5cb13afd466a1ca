"""The registry is the one place of every law's and plant's facts: walk it and hold each adapter against it."""

from __future__ import annotations

import ast
import dataclasses
import inspect
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from nonholo_ctrl import blocks
from nonholo_ctrl.cli import main as cli_main
from nonholo_ctrl.description import param_table
from nonholo_ctrl.protocol import Controller, Plant
from nonholo_ctrl.registry import LAWS, PLANTS, law_spec, plant_for, plant_spec, spec_of
from nonholo_ctrl.simulate import simulate

PACKAGE = Path(__file__).resolve().parents[1] / "nonholo_ctrl"
#: A start inside every law's domain, per plant.
STARTS = {"unicycle": [-0.5, 0.4, 0.3], "dynamic_unicycle": [-0.5, 0.4, 0.3, 0.0, 0.0],
          "chained_system": [0.0, -0.1, 0.1, 1.0], "car_trailers": [0.0, 0.5, 0.0, 0.0]}
ALL = [*LAWS.items(), *PLANTS.items()]


def signature_defaults(cls) -> dict[str, object]:
    params = list(inspect.signature(cls.__init__).parameters.values())[1:]
    return {p.name: (inspect.Parameter.empty if p.default is inspect.Parameter.empty else p.default) for p in params}


@pytest.mark.parametrize(("name", "spec"), ALL, ids=[n for n, _ in ALL])
def test_spec_matches_its_class(name, spec):
    assert spec.name == name
    sig = signature_defaults(spec.cls)
    assert list(sig) == list(spec.params), "the spec lists exactly the constructor's parameters, in order"
    for pname, param in spec.params.items():
        if param.required:
            assert sig[pname] is inspect.Parameter.empty, f"{name}.{pname} is required in the spec only"
        else:
            assert sig[pname] == param.default, f"{name}.{pname}: class default {sig[pname]!r} != spec"
        assert param.unit is not None and param.description
    obj = spec.build()
    for pname, value in spec.defaults().items():  # the instance holds the default it was built with
        held = getattr(obj, pname, None)
        if value is not None and isinstance(held, (int, float, tuple, np.ndarray)):
            if isinstance(held, tuple) and np.ndim(value) == 0:
                held = held[0]  # a scalar lambdas is held per component
            np.testing.assert_allclose(np.asarray(held, dtype=float), np.asarray(value, dtype=float))


@pytest.mark.parametrize(("name", "spec"), ALL, ids=[n for n, _ in ALL])
def test_bounds_are_enforced_by_the_class(name, spec):
    """A value just outside a declared bound is refused with an error naming the parameter."""
    for pname, p in spec.params.items():
        if p.shape or p.choices or p.integer:
            continue
        lo, hi = p.bounds
        for edge, step in ((lo, -1e-3), (hi, 1e-3)):
            if edge is None:
                continue
            outside = edge + step
            with pytest.raises(ValueError, match=pname):
                spec.build(**{pname: outside})
            if not p.closed:
                with pytest.raises(ValueError, match=pname):
                    spec.build(**{pname: float(edge)})


#: numeric rows a constructor still checks with a function of its own: the hold time is also bounded above
#: (``path_validation.MAX_HOLD_TIME``), which its row does not say
OWN_CHECKS = {("path_follower", "hold_time")}


def _tables_holding(row):
    """(module, attribute, table) of every registered table that holds this very row (the trailer law shares the
    chained law's gains)."""
    for _, spec in ALL:
        if spec.params.get(row.name) is row:
            module = sys.modules[spec.cls.__module__]
            (attr,) = [k for k, v in vars(module).items() if v is spec.params]
            yield module, attr, spec.params


@pytest.mark.parametrize(("name", "spec"), ALL, ids=[n for n, _ in ALL])
def test_the_class_reads_its_bounds_from_its_param_table(name, spec, monkeypatch):
    """Every numeric row with bounds is checked from the table itself: a table whose bound is moved past the default
    makes the class refuse that default, naming the parameter and the moved bound."""
    rows = [p for p in spec.params.values() if not (p.shape or p.choices or p.text or p.required)
            and isinstance(p.default, int | float) and p.bounds != (None, None) and (name, p.name) not in OWN_CHECKS]
    assert rows or name == "chained_system"  # its only number, n, is required
    for p in rows:
        moved = dataclasses.replace(p, bounds=(p.default, None), closed=False)  # the default itself is now outside
        holders = list(_tables_holding(p))
        for module, attr, table in holders:
            monkeypatch.setattr(module, attr, param_table(*(moved if q is p else q for q in table.values())))
        with pytest.raises(ValueError, match=rf"^{p.name} must be > {p.default:g}"):
            spec.build()
        for module, attr, table in holders:
            monkeypatch.setattr(module, attr, table)
    spec.build()


@pytest.mark.parametrize("name", list(LAWS))
def test_every_law_builds_a_block_steps_and_runs_from_the_cli(name, tmp_path, capsys):
    spec = law_spec(name)
    law = spec.build()
    assert isinstance(law, Controller) and spec_of(law) is spec
    plant = plant_for(law)
    assert isinstance(plant, Plant) and type(plant) is PLANTS[spec.plants[0]].cls
    assert law.measurement_names == plant.output_names and law.command_names == plant.input_names
    assert (law.n_measurements, law.n_inputs, law.n_states) == (
        len(law.measurement_names), len(law.command_names), len(law.state_names))
    assert spec.sizes() == {"n_states": law.n_states, "n_inputs": law.n_inputs, "n_measurements": law.n_measurements}
    block = blocks.law_block(name)
    assert block.dt == spec.dt
    assert block.input_labels == list(law.measurement_names) and block.output_labels == list(law.command_names)
    assert block.state_labels == list(law.state_names)
    assert set(block.params) == {f"{name}.{p}" for p in spec.tunable()}
    q0 = STARTS[spec.plants[0]]
    res = simulate(plant, law, q0, spec.dt, spec.dt)
    assert res.states.shape == (2, plant.n_states) and np.all(np.isfinite(res.inputs))
    u = block.output(0.0, np.zeros(block.nstates), q0)
    np.testing.assert_array_equal(u, res.inputs[0])  # the block is the law
    csv = tmp_path / "run.csv"
    start = ",".join(str(v) for v in q0)
    assert cli_main(["simulate", "--law", name, "--start", start, "--t-final", str(4 * spec.dt),
                     "--csv", str(csv)]) == 0
    out = capsys.readouterr().out
    assert "final" in out and name in out
    data = np.loadtxt(csv, delimiter=",", skiprows=1)
    assert data.shape == (5, 1 + plant.n_states + law.n_inputs)
    np.testing.assert_allclose(data[0, 1:1 + plant.n_states], q0)


@pytest.mark.parametrize("name", list(LAWS))
def test_public_output_and_update_are_the_fused_advance(name):
    """Along a closed-loop run with noise (switches, the terminal mode), output and update, each computed on its
    own, equal advance's two parts bit for bit (update skips the input where a law can)."""
    spec = law_spec(name)
    law = spec.build()
    t_final = max(400 * spec.dt, 10.0)
    res = simulate(plant_for(law), law, STARTS[spec.plants[0]], t_final, spec.dt, noise=0.01, seed=1)
    for i in range(len(res.time) - 1):  # as batches of one, as simulate evaluates a single run
        t, xc, y = res.time[i], res.controller_states[i][None], res.measurements[i][None]
        u, nxt = law.advance(t, xc, y)
        np.testing.assert_array_equal(law.output(t, xc, y), u)
        np.testing.assert_array_equal(law.update(t, xc, y), nxt)
        np.testing.assert_array_equal(u[0], res.inputs[i])
    if name == "circle":  # the run enters the terminal mode, so update's distance-only path decided a switch
        assert np.any(np.diff(res.controller_states[:, 0]) != 0)


@pytest.mark.parametrize("name", list(PLANTS))
def test_every_plant_builds_a_block_with_the_registry_names(name):
    spec = plant_spec(name)
    plant = spec.build()
    assert isinstance(plant, Plant)
    block = blocks.plant_block(name, 0.01)
    assert block.state_labels == list(plant.state_names) and block.input_labels == list(plant.input_names)
    assert block.output_labels == list(plant.output_names)
    assert set(block.params) == {f"{name}.{p}" for p in spec.tunable()}
    assert spec.sizes() == {"n_states": plant.n_states, "n_inputs": plant.n_inputs,
                            "n_outputs": len(plant.output_names)}


def test_unknown_names_are_refused():
    with pytest.raises(ValueError, match=r"nosuch.*circle"):
        law_spec("nosuch")
    with pytest.raises(ValueError, match="registered plants"):
        plant_spec("cart")
    with pytest.raises(ValueError, match="no parameter 'gain'"):
        law_spec("circle").build(gain=2.0)
    with pytest.raises(ValueError, match="drives"):
        plant_for(law_spec("circle").build(), "car_trailers")


# ---- each default is written once -----------------------------------------------------------------------------
def _registered_defaults() -> dict[str, set[float]]:
    """param name -> numeric defaults (over all specs) of the tunable scalar parameters (the gains) of that name."""
    out: dict[str, set[float]] = {}
    for _, spec in ALL:
        for p in spec.params.values():
            if p.kind == "tunable" and not p.shape and isinstance(p.default, (int, float)) \
                    and not isinstance(p.default, bool):
                out.setdefault(p.name, set()).add(float(p.default))
    return out


def _literal(node) -> float | None:
    if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)) and not isinstance(node.value, bool):
        return float(node.value)
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub):
        inner = _literal(node.operand)
        return None if inner is None else -inner
    if isinstance(node, (ast.Tuple, ast.List)) and node.elts and all(_literal(e) is not None for e in node.elts):
        return _literal(node.elts[0])
    return None


def default_literals(tree: ast.AST, defaults: dict[str, set[float]], classes: dict[str, list[str]]) -> list[str]:
    """Places where a registered default is written as a literal: a keyword default of a function parameter of
    that name, a keyword or positional argument of that name to a registered class or block factory, or an
    assignment to a variable of that name (any case)."""
    found = []

    def hit(name: str, node) -> bool:
        value = _literal(node)
        return value is not None and any(math.isclose(value, d) for d in defaults.get(name, ()))

    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.Lambda)):
            args = node.args
            positional = args.posonlyargs + args.args
            for arg, default in zip(positional[len(positional) - len(args.defaults):], args.defaults, strict=True):
                if hit(arg.arg, default):
                    found.append(f"line {node.lineno}: default {arg.arg}={ast.unparse(default)}")
            for arg, default in zip(args.kwonlyargs, args.kw_defaults, strict=True):
                if default is not None and hit(arg.arg, default):
                    found.append(f"line {node.lineno}: default {arg.arg}={ast.unparse(default)}")
        elif isinstance(node, ast.Call):
            func = node.func.attr if isinstance(node.func, ast.Attribute) else getattr(node.func, "id", "")
            for kw in node.keywords:
                if kw.arg is not None and func in classes and hit(kw.arg, kw.value):
                    found.append(f"line {node.lineno}: {func}({kw.arg}={ast.unparse(kw.value)})")
            for pname, arg in zip(classes.get(func, ()), node.args, strict=False):
                if hit(pname, arg):
                    found.append(f"line {node.lineno}: {func}(... {ast.unparse(arg)} as {pname})")
        elif isinstance(node, ast.Dict):
            for key, value in zip(node.keys, node.values, strict=True):
                if isinstance(key, ast.Constant) and isinstance(key.value, str) and hit(key.value, value):
                    found.append(f"line {node.lineno}: {{{key.value!r}: {ast.unparse(value)}}}")
        elif isinstance(node, ast.Assign):
            for target in node.targets:
                pairs = (zip(target.elts, node.value.elts, strict=False)
                         if isinstance(target, ast.Tuple) and isinstance(node.value, ast.Tuple)
                         else [(target, node.value)])
                for t, v in pairs:
                    if isinstance(t, ast.Name):
                        for pname in defaults:
                            if t.id.lower() == pname.lower() and hit(pname, v):
                                found.append(f"line {node.lineno}: {t.id} = {ast.unparse(v)}")
    return found


def _callables() -> dict[str, list[str]]:
    classes = {spec.cls.__name__: list(spec.params) for _, spec in ALL}
    for fname in blocks.__all__:  # the block factories take the law's parameters as keywords
        classes[fname] = []
    return classes


def test_no_default_is_written_twice():
    defaults, classes = _registered_defaults(), _callables()
    offenders = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        found = default_literals(ast.parse(path.read_text()), defaults, classes)
        if found:
            offenders[str(path.relative_to(PACKAGE))] = found
    assert not offenders, f"registered defaults written as literals outside their spec: {offenders}"


def test_the_literal_check_catches_copies():
    """The checker itself: each way of copying a default is found (so the test above can fail)."""
    defaults, classes = _registered_defaults(), _callables()
    source = "\n".join([
        "def f(gamma=1.3): pass",
        "law = CircleStabilizer(1.3, 4.6)",
        "b = circle_stabilizer(0.005, k=4.6)",
        "GAMMA, K = 1.3, 4.6",
        "p = PometStabilizer(lam=40.0)",
        "ok = CircleStabilizer(3.9, 15.0)",
        "gains = {'gamma': 2.0, 'k': 2.0}",
    ])
    found = default_literals(ast.parse(source), defaults, classes)
    assert len(found) == 9, found
    assert not any("3.9" in f for f in found)
