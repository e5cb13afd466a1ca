"""One component contract (issue 22): every co-simulation component meets ``protocol.Component``; FMU instances are
one class per FMI version with a public FMU-state API; the master, ``blocks.fmu`` and the FMU plant use only that
contract (no probing, no private members, no FMI-version branches); fmi and mavlink do not import each other, and the
layers from the C tree up to the FMU front import nothing above them."""

from __future__ import annotations

import ast
import os
from pathlib import Path

import numpy as np
import pytest
from fmi_support import VERSIONS, python_model

from nonholo_ctrl.cosim import components as comps
from nonholo_ctrl.cosim.components import FLOAT64
from nonholo_ctrl.fmi import (
    Fmi2Component,
    Fmi3Component,
    Fmu,
    FmuComponent,
    FmuPlant,
    LawComponent,
    NoiseComponent,
    PlantComponent,
    System,
    all_fmus,
    cosimulate,
)
from nonholo_ctrl.protocol import Closable, Component, Plant

PACKAGE = Path(__file__).resolve().parents[1] / "nonholo_ctrl"
XYT, VW = ("x", "y", "theta"), ("v", "omega")
Q0, DT = (0.3, 0.8, 2.2), 0.005


def _imports(path: Path) -> set[str]:
    """Every module a file imports (also inside functions), as written."""
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            found.add(node.module)
            found.update(f"{node.module}.{a.name}" for a in node.names)
    return found


#: the co-simulation and C layers, which the MAVLink layer never imports, nor they it
FMU_SIDE = ("fmi", "cosim", "cmodel")


@pytest.mark.parametrize(("layers", "others"), [(FMU_SIDE, ("mavlink",)), (("mavlink",), FMU_SIDE)])
def test_no_sibling_layer_crossing_between_fmi_and_mavlink(layers, others):
    files = sorted(f for layer in layers for f in (PACKAGE / layer).rglob("*.py"))
    assert len(files) >= 5
    crossing = {str(f.relative_to(PACKAGE)): sorted(m for m in _imports(f) for other in others
                                                    if m.startswith(f"nonholo_ctrl.{other}.")
                                                    or m == f"nonholo_ctrl.{other}")
                for f in files}
    assert {k: v for k, v in crossing.items() if v} == {}
    assert not (PACKAGE / "mavlink" / "fmu_plant.py").exists()  # the FMU-as-plant adapter lives in fmi/


#: the layers from the C tree up to the FMU front, lowest first: a layer imports none above it (not even inside a
#: function), so the C of the models and the co-simulation components sit below both masters, the native kernels
#: below simulate, and the exporters and ``cosimulate`` on top
LAYERS = (("cmodel", "cosim"), ("native",), ("simulate.py",), ("blocks",), ("fmi",))


def _layer_files(name: str) -> list[Path]:
    path = PACKAGE / name
    return [path] if path.suffix == ".py" else sorted(path.rglob("*.py"))


@pytest.mark.parametrize("level", range(len(LAYERS) - 1))
def test_the_layers_below_the_fmu_front_import_nothing_above_them(level):
    above = {f"nonholo_ctrl.{name.removesuffix('.py')}" for layer in LAYERS[level + 1:] for name in layer}
    files = [f for name in LAYERS[level] for f in _layer_files(name)]
    assert files
    upward = {str(f.relative_to(PACKAGE)): sorted(m for m in _imports(f) for a in above
                                                  if m == a or m.startswith(f"{a}."))
              for f in files}
    assert {k: v for k, v in upward.items() if v} == {}


#: what the contract names: a component is never probed for them
MEMBERS = {"feedthrough", "needs_inputs", "enter", "exit", "input_types", "output_types", "label", "fmu",
           "initialize", "close", "do_step", "outputs", "set_inputs"}
USERS = ("fmi/master.py", "blocks/fmu.py", "fmi/plant.py")


@pytest.mark.parametrize("user", USERS)
def test_the_contract_users_neither_probe_nor_reach_into_privates_nor_branch_on_the_fmi_version(user):
    tree = ast.parse((PACKAGE / user).read_text())
    probes, privates, branches = [], [], []
    for node in ast.walk(tree):
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id in ("getattr", "hasattr") \
                and len(node.args) >= 2 and isinstance(node.args[1], ast.Constant) and node.args[1].value in MEMBERS:
            probes.append(ast.unparse(node))
        if isinstance(node, ast.Attribute) and (node.attr in ("slave", "_call") or (
                node.attr.startswith("_") and not node.attr.startswith("__")
                and ast.unparse(node.value).split(".")[-1] in ("inst", "comp", "component", "_instance"))):
            privates.append(ast.unparse(node))
        if isinstance(node, ast.Compare) and "version" in ast.unparse(node.left) \
                and any(isinstance(c, ast.Constant) and c.value in (2, 3) for c in node.comparators):
            branches.append(ast.unparse(node))
    assert (probes, privates, branches) == ([], [], [])


def test_fmi_version_branches_live_only_in_the_two_instance_classes():
    """components.py compares no FMI version with 2 or 3: the versions differ by class (and by table)."""
    tree = ast.parse((PACKAGE / "cosim" / "components.py").read_text())
    branches = [ast.unparse(n) for n in ast.walk(tree) if isinstance(n, ast.Compare)
                and any(isinstance(c, ast.Constant) and c.value in (2, 3) for c in n.comparators)
                and "version" in ast.unparse(n)]
    assert branches == []
    assert issubclass(Fmi2Component, FmuComponent) and issubclass(Fmi3Component, FmuComponent)
    assert (Fmi2Component.version, Fmi3Component.version) == (2, 3)


@pytest.mark.parametrize("version", VERSIONS)
def test_every_component_meets_the_contract(fmus, version):
    law, cart = python_model("circle"), python_model("unicycle")
    python = [LawComponent(law), PlantComponent(cart), NoiseComponent(XYT, 0.01, 1, "noise", DT)]
    for comp in python:
        assert isinstance(comp, Component)
        assert comp.input_types == (FLOAT64,) * len(comp.input_names)
        assert comp.output_types == (FLOAT64,) * len(comp.output_names)
        assert comp.label == repr(comp.name)
    assert [c.feedthrough for c in python] == [True, False, True]
    assert [c.needs_inputs for c in python] == [True, False, False]
    with Fmu(fmus["circle", version]) as law_fmu, Fmu(fmus["unicycle", version]) as cart_fmu:
        a, b = law_fmu.instantiate("law"), cart_fmu.instantiate("cart", inputs=VW, outputs=("theta", "x"))
        try:
            for inst in (a, b):
                assert isinstance(inst, Component)
                assert type(inst) is {2: Fmi2Component, 3: Fmi3Component}[version]
                assert inst.label == f"{inst.name!r} ({inst.fmu.path.name})" and not inst.needs_inputs
            assert (a.feedthrough, b.feedthrough) == (True, False)  # from the FMUs' ModelStructure
            assert b.output_names == ("theta", "x")
            b.initialize(0.0, {"x_start": 1.5, "theta_start": -0.25})
            np.testing.assert_array_equal(b.outputs(), [-0.25, 1.5])
        finally:
            a.close(), b.close()  # type: ignore[func-returns-value]  # both close
            assert a.closed and b.closed
        with pytest.raises(TypeError, match=r"make an instance with Fmu\(path\).instantiate\(name\)"):
            FmuComponent(cart_fmu, "base")
        wrong = {2: Fmi3Component, 3: Fmi2Component}[version]
        with pytest.raises(ValueError, match=f"is an FMI {version} FMU, not FMI {5 - version}"):
            wrong(cart_fmu, "wrong")


def test_a_component_written_to_the_contract_alone_joins_a_system(fmus):
    """A component of the test's own (a pass-through: feedthrough, Float64 signals), written only from the
    protocol, sits between the law and the plant FMU: the run is the direct one bit for bit."""

    class Relay:
        name, label, needs_inputs, feedthrough = "relay", "'relay'", False, True
        input_names = output_names = VW
        input_types = output_types = (FLOAT64, FLOAT64)

        def __init__(self):
            self.u, self.closed = np.zeros(2), False

        def enter(self, t0=0.0, values=None):
            self.u = np.zeros(2)

        def exit(self):
            pass

        def set_inputs(self, values):
            self.u = np.array(values, dtype=float)

        def outputs(self):
            return self.u.copy()

        def do_step(self, t, h):
            pass

        def close(self):
            self.closed = True

    relay = Relay()
    assert isinstance(relay, Component)
    law = python_model("circle")
    direct = cosimulate(law, fmus["unicycle", 2], Q0, 1.0, DT)
    with Fmu(fmus["unicycle", 2]) as cart:
        links = {**{f"controller.{n}": f"plant.{n}" for n in XYT}, **{f"relay.{n}": f"controller.{n}" for n in VW},
                 **{f"plant.{n}": f"relay.{n}" for n in VW}}
        with System([LawComponent(law), relay, cart.instantiate("plant")], links) as system:
            system.initialize(0.0, {"plant": dict(zip(cart.starts, Q0, strict=True))})
            run = system.run(1.0, DT, ["plant.x", "plant.y", "plant.theta", "relay.v"])
    assert relay.closed
    np.testing.assert_array_equal(np.column_stack([run["plant.x"], run["plant.y"], run["plant.theta"]]),
                                  direct.states)
    np.testing.assert_array_equal(run["relay.v"], direct.inputs[:, 0])


def test_a_system_refuses_what_does_not_meet_the_contract(fmus):
    class Half:
        name, input_names, output_names = "half", (), ("x",)

    with pytest.raises(TypeError, match=r"component 'half' does not meet nonholo_ctrl.protocol.Component: it lacks "
                                        r"\['close', 'do_step', 'enter', 'exit', 'feedthrough'"):
        System([Half()], {})


def test_all_fmus_recognises_a_system_without_python_components(fmus):
    with Fmu(fmus["unicycle", 2]) as cart:
        assert all_fmus([fmus["circle", 2], cart])
        assert all_fmus([str(fmus["circle", 3]), fmus["unicycle", 3]])
        assert not all_fmus([python_model("circle"), cart])
        assert not all_fmus([fmus["circle", 2], python_model("unicycle")])


def test_fmu_plant_is_a_closable_plant_stepped_through_the_contract(fmus, monkeypatch):
    """The FMU plant is a Plant and Closable, and steps as the Python plant does (its instance driven by
    set_inputs / do_step / outputs); closing it frees the instance and the unzip directory."""
    cart = python_model("unicycle")
    made = []
    extract = comps.extract
    monkeypatch.setattr(comps, "extract", lambda path: made.append(extract(path)) or made[-1])
    with FmuPlant(fmus["unicycle", 3]) as plant:
        assert isinstance(plant, Plant) and isinstance(plant, Closable)
        q = q_ref = np.array(Q0)
        for k in range(40):
            u = np.array([0.9, 0.6 - 0.03 * k])
            q = plant.step(k * plant.dt, q, u, plant.dt)
            q_ref = cart.step(k * plant.dt, q_ref, u, plant.dt)
        np.testing.assert_allclose(q, q_ref, rtol=0, atol=1e-12)
        assert np.abs(q - np.array(Q0)).max() > 0.05
        assert len(made) == 1 and os.path.isdir(made[0])  # unzipped once
    assert not os.path.exists(made[0])  # and removed
