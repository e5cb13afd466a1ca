"""The FMU is generated from the law's and plant's own description: units, descriptions and min/max in the XML and
the C parameter checks come from the Param tables (a changed bound changes both), each law's signals carry its own
texts, and the C state layout is the Python ``state_names`` (generated indices, checked by the compiler)."""

import dataclasses
import re
import zipfile

import pytest
from fmi_support import LAWS, PLANTS, python_model
from fmpy import read_model_description

from nonholo_ctrl import registry
from nonholo_ctrl.cmodel import _models
from nonholo_ctrl.description import Param, param_table
from nonholo_ctrl.fmi import export
from nonholo_ctrl.fmi.exporter import write_sources
from nonholo_ctrl.fmi.host import FmuInstance


def _variables(path):
    return {v.name: v for v in read_model_description(str(path)).modelVariables}


def _source(path, name):
    with zipfile.ZipFile(path) as z:
        return z.read(f"sources/{name}").decode()


def _with_bound(monkeypatch, law, param, **changes):
    """The registry's spec of ``law`` with a copy of its Param table in which ``param`` has ``changes``."""
    spec = registry.LAWS[law]
    table = param_table(*(dataclasses.replace(p, **changes) if p.name == param else p for p in spec.params.values()))
    monkeypatch.setitem(registry._LAWS, law, dataclasses.replace(spec, params=table))


@pytest.mark.parametrize("version", (2, 3))
def test_a_bound_changed_in_the_param_table_changes_the_xml_and_the_c_check(monkeypatch, tmp_path, version):
    before = export("circle", tmp_path / "before.fmu", fmi_version=version, k=6.0)
    assert float(_variables(before)["k"].min) == 0.0
    assert "m->v[VR_k] > 0.0, VR_k" in _source(before, "params.h")
    _with_bound(monkeypatch, "circle", "k", bounds=(5.0, 8.0), closed=False)
    after = export("circle", tmp_path / "after.fmu", fmi_version=version, k=6.0)
    k = _variables(after)["k"]
    assert (float(k.min), float(k.max)) == (5.0, 8.0)
    checks = _source(after, "params.h")
    assert "m->v[VR_k] > 5.0 && m->v[VR_k] < 8.0, VR_k, \"must be (5, 8)\"" in checks
    assert _variables(after)["gamma"].min == _variables(before)["gamma"].min  # the other rows unchanged
    # k = 5 lies within the XML's (inclusive) min/max but not within the open bound: the generated check refuses it
    inst = FmuInstance(after, initialize=False)
    with pytest.raises(RuntimeError, match="ExitInitializationMode returned Error"):
        inst.initialize(k=5.0)
    assert any("invalid parameter k = 5: must be (5, 8)" in m for m in inst.messages), inst.messages
    inst.free()
    ok = FmuInstance(after, initialize=False)
    ok.initialize(k=7.5)
    ok.free()


def test_integer_and_choice_rows_generate_their_checks():
    model, _ = _models.describe("chained", n=4)
    checks = model.generated["params.h"]
    assert "(m->v[VR_norm] == 1.0 || m->v[VR_norm] == 2.0), VR_norm, \"must be one of 1, 2\"" in checks
    assert all(f"m->v[VR_lambdas_{j}] > 0.0" in checks for j in (1, 2, 3))
    row = Param("substeps", 1, "", "pieces", bounds=(1, None), closed=True, integer=True)
    var = _models.Variable("substeps", _models.TUNABLE, 1.0)
    (line,) = _models.check_lines([(var, row)])
    assert "m->v[VR_substeps] >= 1.0 && m->v[VR_substeps] == rint(m->v[VR_substeps])" in line


@pytest.mark.parametrize("name", ["car_trailers", "trailer"])
def test_the_car_with_trailers_describes_x_as_the_rear_trailers_axle(fmus, name):
    variables = _variables(fmus[name, 2])
    for label in ("x", "y"):
        assert "rear trailer" in variables[label].description, variables[label].description
        assert variables[label].unit == "m"
    assert "the car's" in variables["omega"].description
    cart = _variables(fmus["circle", 2])
    assert "rear trailer" not in cart["x"].description and "x-axis" in cart["x"].description


@pytest.mark.parametrize("name", LAWS + PLANTS)
def test_the_c_state_layout_is_the_python_state_names(tmp_path, name):
    """config.h's XC_<name> (law) / VR_Q (plant) layout is generated from state_names, and the compiler checks that
    the value references are contiguous in that order."""
    obj = python_model(name)
    model = _models.model_of(obj)
    write_sources(model, 2, "{t}", 0.01, tmp_path)
    config = (tmp_path / "config.h").read_text()
    vr = {m[1]: int(m[2]) for m in re.finditer(r"#define VR_(\w+) (\d+)u", config)}
    states = [re.sub(r"\W+", "_", s) for s in obj.state_names]
    if model.is_law:
        xc = dict(re.findall(r"#define XC_(\w+) (\d+)", config))
        assert list(xc) == states and [int(i) for i in xc.values()] == list(range(len(states)))
        assert f"#define N_XC {len(states)}" in config
    else:
        assert f"#define N_Q {len(states)}" in config
        assert [vr[s] for s in states] == list(range(vr[states[0]], vr[states[0]] + len(states)))
        assert [vr[f"{s}_start"] for s in states] == list(range(vr[f"{states[0]}_start"],
                                                                vr[f"{states[0]}_start"] + len(states)))
    for s in states if model.is_law else []:
        assert vr[s] == vr[states[0]] + states.index(s)
    assert len(re.findall(r"typedef char nh_layout_", config)) >= len(states)


def test_a_state_layout_that_differs_from_state_names_is_refused(monkeypatch):
    law = python_model("circle")
    spec = registry.LAWS["circle"]

    def swapped(obj):
        c = spec.c_model(obj)
        return dataclasses.replace(c, states=c.states[::-1])

    monkeypatch.setitem(registry._LAWS, "circle", dataclasses.replace(spec, c_model=swapped))
    with pytest.raises(ValueError, match=r"lists states \['t_inside', 'terminal'\], the instance \['terminal', "
                                         r"'t_inside'\]"):
        _models.model_of(law)


def test_a_broken_layout_does_not_compile(tmp_path):
    """The generated compile-time checks: a config.h whose value references are not in state order fails."""
    from nonholo_ctrl.fmi.exporter import compile_binary

    model = _models.model_of(python_model("path_follower"))
    names = write_sources(model, 2, "{t}", 0.01, tmp_path)
    config = tmp_path / "config.h"
    text = config.read_text()
    a, b = (re.search(rf"#define VR_{s} (\d+)u", text)[1] for s in ("t_switch", "t_start"))
    text = text.replace(f"#define VR_t_switch {a}u", f"#define VR_t_switch {b}u")
    config.write_text(text.replace(f"#define VR_t_start {b}u", f"#define VR_t_start {a}u", 1))
    with pytest.raises(RuntimeError, match="nh_layout_XC"):
        compile_binary(tmp_path, names, tmp_path / "broken.so")


def test_law_constants_are_the_python_ones():
    from nonholo_ctrl.laws import chained, circle, path_follower

    pf = _models.model_of(python_model("path_follower")).defines
    assert f"#define ENTER_FRACTION {circle.ENTER_FRACTION!r}" in " ".join(pf)
    assert f"#define EPS_T {path_follower.EPS_T!r}" in " ".join(pf)
    for kind in ("APPROACH", "PROFILE", "STOP", "TERMINAL"):
        assert f"#define {kind} {getattr(path_follower, kind)} " in " ".join(pf)
    ch = " ".join(_models.model_of(python_model("chained")).defines)
    assert f"#define K_FLOOR {chained.K_FLOOR!r}" in ch
    assert f"#define SWITCH_TOLERANCE {chained.SWITCH_TOLERANCE!r}" in ch
