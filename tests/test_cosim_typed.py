"""Integer, Boolean and String signals through ``System``, ``cosimulate`` and ``blocks.fmu`` on FMUs written with
others' tools (pythonfmu: FMI 2 Integer / Boolean / String; pythonfmu3: FMI 3 Int32, Int64, UInt64, Boolean,
String), against ``fmpy.simulate_fmu``; connections type-checked; non-finite outputs named by their producer;
``blocks.fmu`` parameters and start values against fmpy's ``start_values``; no unzip directory left behind."""

import gc
import os
import tempfile
import zipfile
from pathlib import Path
from types import SimpleNamespace

import control as ct
import numpy as np
import pytest
from fmpy import simulate_fmu
from third_party.typed_logic import START, controller_outputs, plant_step

from nonholo_ctrl import blocks
from nonholo_ctrl.cosim.components import TYPES, converts
from nonholo_ctrl.fmi import Fmu, System, cosimulate

HERE = Path(__file__).resolve().parent / "third_party"
T, DT, POS0 = 1.0, 0.01, 0.5
VERSIONS = (2, 3)


@pytest.fixture(scope="session")
def typed_fmus(tmp_path_factory):
    """{(role, version): path}: the typed controller and plant (tests/third_party/typed_logic.py) built with
    pythonfmu (FMI 2) and pythonfmu3 (FMI 3)."""
    from pythonfmu.builder import FmuBuilder as Builder2
    from pythonfmu3.builder import FmuBuilder as Builder3

    dest = tmp_path_factory.mktemp("typed")
    logic = {HERE / "typed_logic.py"}
    return {(role, v): (Builder2 if v == 2 else Builder3).build_FMU(HERE / f"typed_fmi{v}_{role}.py", dest=dest,
                                                                    project_files=logic)
            for role in ("controller", "plant") for v in VERSIONS}


def _python_loop(steps: int):
    """The loop of the two typed models in Python, Gauss-Seidel as cosimulate steps it: (plant outputs,
    controller outputs) per point."""
    zero = {"total": 0, "odd": False, "seen": "", "pos": 0.0, "n": 0, "on": False, "tag": "", "y": 0.0}
    c, p = SimpleNamespace(**{**zero, **START}), SimpleNamespace(**{**zero, **START, "pos": POS0})

    def feed(dst, src, names):
        for n in names:
            setattr(dst, n, getattr(src, n))

    feed(c, p, ("total", "odd", "seen", "pos"))
    controller_outputs(c, 0)
    rows = []
    for count in range(1, steps + 2):
        feed(c, p, ("total", "odd", "seen", "pos"))
        feed(p, c, ("n", "on", "tag", "y"))
        rows.append(([p.total, p.odd, p.seen, p.pos], [c.n, c.on, c.tag, c.y]))
        controller_outputs(c, count)
        plant_step(p)
    return rows


def _table(time, fmu: Fmu, columns: dict):
    """fmpy's input table: a structured array with each column in its variable's numpy dtype."""
    dtype = [("time", np.float64)] + [(n, fmu.types[n].dtype) for n in columns]
    return np.array(list(zip(time, *(np.array(c.tolist()) for c in columns.values()), strict=True)), dtype=dtype)


def _assert_columns(ours, ref, names):
    for name, col in zip(names, ours, strict=True):
        np.testing.assert_array_equal(np.array(list(col), dtype=ref[name].dtype), ref[name], err_msg=name)


@pytest.mark.parametrize("version", VERSIONS)
def test_typed_loop_equals_fmpy(typed_fmus, version):
    """cosimulate of the typed controller and plant: every column (Integer, Boolean, String, Real) equals the
    models replayed in Python (in either order), and each FMU's non-String outputs equal fmpy.simulate_fmu of that
    FMU alone fed the inputs it received, bit for bit (fmpy records no String and its Input sets none)."""
    ctrl, plant = typed_fmus["controller", version], typed_fmus["plant", version]
    res = cosimulate(ctrl, plant, [POS0], T, DT)
    steps = round(T / DT)
    rows = _python_loop(steps)
    assert res.states.dtype == object and res.states.shape == (steps + 1, 4)
    assert [list(r) for r in res.states] == [r[0] for r in rows]
    assert [list(r) for r in res.inputs] == [r[1] for r in rows]
    # the models' outputs change only in doStep: Jacobi (every input from the point before the steps) is the same run
    jacobi = cosimulate(ctrl, plant, [POS0], T, DT, order="jacobi")
    assert jacobi.states.tolist() == res.states.tolist() and jacobi.inputs.tolist() == res.inputs.tolist()
    assert res.states[-1, 0] > 1000 and res.states[-1, 2] == res.inputs[-2, 2].upper() != res.states[-2, 2]
    assert len({r[1] for r in res.states}) == 2  # odd took both values
    with Fmu(ctrl) as cf, Fmu(plant) as pf:
        given = {n: res.inputs[:, k] for k, n in enumerate(pf.inputs) if pf.types[n].kind != "string"}
        ref = simulate_fmu(str(plant), stop_time=T, output_interval=DT, input=_table(res.time, pf, given),
                           start_values={"pos_start": POS0}, output=["total", "odd", "pos"])
        _assert_columns(res.states[:, [0, 1, 3]].T, ref, ["total", "odd", "pos"])
        given = {n: res.measurements[:, k] for k, n in enumerate(cf.inputs) if cf.types[n].kind != "string"}
        ref = simulate_fmu(str(ctrl), stop_time=T, output_interval=DT, input=_table(res.time, cf, given),
                           output=["n", "on", "y"])
        _assert_columns(res.inputs[:, [0, 1, 3]].T, ref, ["n", "on", "y"])


def _wired(cf: Fmu, pf: Fmu, **change):
    comps = [cf.instantiate("ctrl"), pf.instantiate("plant")]
    links = {**{f"ctrl.{n}": f"plant.{n}" for n in cf.inputs}, **{f"plant.{n}": f"ctrl.{n}" for n in pf.inputs},
             **change}
    try:
        return System(comps, links)
    except Exception:
        for c in comps:
            c.close()
        raise


@pytest.mark.parametrize("version", VERSIONS)
def test_typed_system_records_types_and_refuses_lossy_connections(typed_fmus, version):
    """System records each output in its type's dtype, equal to cosimulate; an Integer output drives a Real input
    exactly (pos integrates float(n)); a Real -> Integer (and FMI 3 UInt64 -> Float64) connection is refused in one
    line naming both ends and their types."""
    ctrl, plant = typed_fmus["controller", version], typed_fmus["plant", version]
    ints = {2: ("int32", "int32"), 3: ("uint64", "int32")}[version]  # plant.total, ctrl.n
    res = cosimulate(ctrl, plant, [POS0], T, DT)
    with Fmu(ctrl) as cf, Fmu(plant) as pf:
        record = [f"plant.{n}" for n in pf.outputs] + [f"ctrl.{n}" for n in cf.outputs]
        with _wired(cf, pf) as system:
            system.initialize(0.0, {"plant": {"pos_start": POS0}})
            out = system.run(T, DT, record=record)
        assert [str(out[r].dtype) for r in record] == [ints[0], "bool", "object", "float64",
                                                       ints[1], "bool", "object", "float64"]
        for k, n in enumerate(pf.outputs):
            assert out[f"plant.{n}"].tolist() == res.states[:, k].tolist()
        with _wired(cf, pf, **{"plant.y": "ctrl.n"}) as system:  # Integer -> Real: converted exactly
            system.initialize(0.0, {"plant": {"pos_start": POS0}})
            out = system.run(T, DT, record=["plant.pos", "ctrl.n"])
        pos, n = out["plant.pos"], out["ctrl.n"]
        np.testing.assert_array_equal(pos[1:], pos[:-1] + 0.01 * n[:-1].astype(float))
        assert pos[-1] > 10
        real = TYPES[version]["Real" if version == 2 else "Float64"].name
        integer = TYPES[version]["Integer" if version == 2 else "Int64"].name
        with pytest.raises(TypeError) as err:
            _wired(cf, pf, **{"plant.n": "ctrl.y"})
        msg = str(err.value)
        assert "\n" not in msg and msg.startswith("connection 'plant.n' <- 'ctrl.y': ")
        assert f"input 'n' of 'plant' ({Path(plant).name}) is {integer}" in msg
        assert f"output 'y' of 'ctrl' ({Path(ctrl).name}) is {real}" in msg
        if version == 3:
            with pytest.raises(TypeError, match=r"'ctrl.pos' <- 'plant.total': .* UInt64 -> Float64 would lose"):
                _wired(cf, pf, **{"ctrl.pos": "plant.total"})


def test_conversion_rules():
    """Widening that keeps every value is accepted, anything lossy or undefined refused."""
    t2, t3 = TYPES[2], TYPES[3]
    ok = [(t2["Integer"], t2["Real"]), (t3["Int16"], t3["Float32"]), (t3["UInt8"], t3["Int16"]),
          (t3["Int32"], t3["Int64"]), (t3["UInt32"], t3["Float64"]), (t3["Float32"], t3["Float64"]),
          (t3["Boolean"], t2["Boolean"]), (t3["String"], t2["String"]), (t2["Enumeration"], t3["Int32"])]
    bad = [(t2["Real"], t2["Integer"]), (t3["Float64"], t3["Float32"]), (t3["Int64"], t3["Float64"]),
           (t3["Int32"], t3["Float32"]), (t3["Int8"], t3["UInt64"]), (t3["UInt16"], t3["Int16"]),
           (t3["Boolean"], t3["Float64"]), (t3["Int32"], t3["Boolean"]), (t3["String"], t3["Float64"])]
    assert [converts(a, b) for a, b in ok] == [True] * len(ok)
    assert [converts(a, b) for a, b in bad] == [False] * len(bad)


@pytest.mark.parametrize("version", VERSIONS)
def test_non_finite_output_is_reported_by_its_producer(typed_fmus, version):
    """A controller output that overflows (scale = 1e308: y = 2e308 after the second step) stops System at
    t = 0.02 s naming the controller FMU and 'y'; in cosimulate a plant position overflowing from 1e308 names
    the plant FMU and 'pos', never the component that would have received the value."""
    ctrl, plant = typed_fmus["controller", version], typed_fmus["plant", version]
    with Fmu(ctrl) as cf, Fmu(plant) as pf, _wired(cf, pf) as system:
        system.initialize(0.0, {"ctrl": {"scale": 1e308}, "plant": {"pos_start": POS0}})
        with pytest.raises(FloatingPointError) as err:
            system.run(T, DT, record=["plant.pos"])
    assert str(err.value).startswith(f"'ctrl' ({Path(ctrl).name}) produced a non-finite output at t = 0.02 s: "
                                     f"'y' = inf")
    with pytest.raises(FloatingPointError) as err:
        cosimulate(ctrl, plant, [1e308], 5.0, DT)
    msg = str(err.value)
    assert msg.startswith(f"'plant' ({Path(plant).name}) produced a non-finite output at t = ") and "'pos' = inf" in msg
    t_bad = float(msg.split("t = ")[1].split(" s")[0])
    assert 2.0 < t_bad < 2.5  # 1e308 * 1.0025**n passes 1.8e308 after ~235 steps


@pytest.mark.parametrize("version", VERSIONS)
def test_fmu_block_typed_params_equal_fmpy_start_values(typed_fmus, version):
    """blocks.fmu of the typed plant: Integer / Boolean signals as floats, the String input held at its start
    value; params={"plant.gain": 5} gives the run of fmpy.simulate_fmu(start_values={"gain": 5}) bit for bit (and
    another run than gain 2); block.params reports the values it runs with (start= included)."""
    ctrl, plant = typed_fmus["controller", version], typed_fmus["plant", version]
    res = cosimulate(ctrl, plant, [POS0], T, DT)
    blk = blocks.fmu(plant, DT, name="plant", start={"pos_start": POS0, "tag": "q"})
    assert blk.input_labels == ["n", "on", "y"] and blk.output_labels == ["total", "odd", "pos"]
    assert blk.params == {"plant.gain": 2} and blk.x0.tolist() == [0.0, 0.0, POS0]
    u = np.array(res.inputs[:, [0, 1, 3]].T.tolist(), dtype=float)
    runs = {g: ct.input_output_response(blk, res.time, u, X0=blk.x0, params={"plant.gain": g}) for g in (2, 5)}
    with Fmu(plant) as pf:
        table = _table(res.time, pf, {n: res.inputs[:, k] for k, n in enumerate(pf.inputs) if n != "tag"})
    for g, run in runs.items():
        ref = simulate_fmu(str(plant), stop_time=T, output_interval=DT, input=table, output=["total", "odd", "pos"],
                           start_values={"pos_start": POS0, "gain": g, "tag": "q"})
        _assert_columns(run.outputs, ref, ["total", "odd", "pos"])
    assert runs[5].outputs[0, -1] == 2.5 * runs[2].outputs[0, -1] > 1000
    assert blocks.fmu(ctrl, DT, name="ctrl", start={"k": 4, "label": "b"}).params == {
        "ctrl.k": 4, "ctrl.label": "b", "ctrl.scale": 0.5, "ctrl.flip": False}
    with pytest.raises(ValueError, match=r"params: 'plant.gains': .* no tunable parameter 'gains'"):
        ct.input_output_response(blk, res.time, u, X0=blk.x0, params={"plant.gains": 5})
    with pytest.raises(ValueError, match=r"input 'n' of FMU block 'plant' is an (Integer|Int64): give an integer"):
        ct.input_output_response(blk, res.time, u + 0.5, X0=blk.x0)


def test_fmu_block_params_equal_fmpy_start_values_on_our_fmu(fmus):
    """Our unicycle FMU as a block with params={"unicycle.wheel_gains[1]": 1.2} (and start= of its start state)
    equals fmpy.simulate_fmu(start_values=...) with the same inputs to 1e-15 (not bit for bit: the FMU integrates
    over the h it is given, fmpy passes t_(i+1) - t_i, which differs from dt by an ulp at most steps, the block
    dt); the parameter moved the run by more than 1e-3."""
    path, dt = fmus["unicycle", 2], 0.005
    time = np.arange(201) * dt
    u = np.stack([0.3 + 0.2 * np.sin(time), 0.5 * np.cos(3 * time)])
    start = {"x_start": 0.1, "y_start": -0.2, "theta_start": 0.3}
    blk = blocks.fmu(path, name="unicycle", start=start)
    run = ct.input_output_response(blk, time, u, X0=blk.x0, params={"unicycle.wheel_gains[1]": 1.2})
    with Fmu(path) as f:
        table = _table(time, f, {"v": u[0], "omega": u[1]})
    ref = simulate_fmu(str(path), stop_time=time[-1], output_interval=dt, input=table, output=["x", "y", "theta"],
                       start_values={**start, "wheel_gains[1]": 1.2})
    np.testing.assert_allclose(run.outputs, np.stack([ref[n] for n in ("x", "y", "theta")]), rtol=0, atol=1e-15)
    plain = ct.input_output_response(blk, time, u, X0=blk.x0)
    assert np.max(np.abs(plain.outputs - run.outputs)) > 1e-3


def test_no_unzip_directory_survives(typed_fmus, fmus, monkeypatch, tmp_path):
    """Every refusal of blocks.fmu (NaN / inf start, unknown or output variable, wrong type, unknown connection
    name) and a garbage-collected block leave no directory in the temp dir fmpy unzips into."""
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    plant = typed_fmus["plant", 2]
    refusals = [({"pos_start": np.nan}, ValueError, "'pos_start' of TypedPlant.fmu must be finite, got nan"),
                ({"pos_start": -np.inf}, ValueError, "must be finite, got -inf"),
                ({"nope": 1.0}, ValueError, "has no variable 'nope'"),
                ({"total": 1}, ValueError, "'total' of TypedPlant.fmu is an output"),
                ({"gain": 2.5}, ValueError, "'gain' of TypedPlant.fmu is an Integer: give an integer, got 2.5"),
                ({"tag": 3}, TypeError, "'tag' of TypedPlant.fmu is a String: give a str, got 3")]
    for start, exc, text in refusals:
        with pytest.raises(exc) as err:
            blocks.fmu(plant, DT, start=start)
        assert text in str(err.value)
        assert os.listdir(tmp_path) == []
    with pytest.raises(ValueError, match=r"connections: TypedPlant.fmu has no variables \['speed'\]"):
        blocks.fmu(plant, DT, connections={"speed": "v"})
    blk = blocks.fmu(plant, DT)
    with pytest.raises(ValueError, match=r"was not produced by FMU block .* has no"):
        blk.output(0.0, [1.0, 0.0, 0.0], [0.0, 0.0, 0.0])
    assert len(os.listdir(tmp_path)) == 1
    del blk
    gc.collect()
    assert os.listdir(tmp_path) == []
    with pytest.raises(ValueError, match=r"connections: no FMU given as a path has the variables \['nope'\]"):
        cosimulate(typed_fmus["controller", 2], plant, [POS0], T, DT, connections={"nope": "x", "pos": "pos"})
    assert os.listdir(tmp_path) == []


def test_truncated_binary_leaves_the_working_directory(fmus, tmp_path, monkeypatch):
    """An FMU whose shared library is cut short (to 16 bytes: "file too short") fails to load with a RuntimeError
    naming it; the working directory is the one before the load and no unzip directory is left."""
    broken = tmp_path / "broken.fmu"
    with zipfile.ZipFile(fmus["unicycle", 2]) as src, zipfile.ZipFile(broken, "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            dst.writestr(item, data[:16] if item.filename.endswith(".so") else data)
    unzip = tmp_path / "unzip"
    unzip.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(unzip))
    cwd = os.getcwd()
    with pytest.raises(RuntimeError, match=r"'plant' \(broken.fmu\): its binary could not be loaded"):
        cosimulate(fmus["circle", 2], broken, (0.1, 0.2, 0.3), 0.1, 0.005)
    assert os.getcwd() == cwd and os.listdir(unzip) == []


def test_unsupported_type_refused_by_name(typed_fmus):
    """A variable of a type the master does not exchange (an FMI 3 Binary, as the model description would give
    it) is refused naming the FMU, the variable, its type and the supported types, before anything is loaded."""
    with Fmu(typed_fmus["plant", 3]) as f:
        f.types["n"], f.type_names["n"] = None, "Binary"
        with pytest.raises(TypeError) as err:
            f.instantiate("plant")
    assert str(err.value).startswith("TypedPlant3.fmu: input 'n' is of type Binary, which the co-simulation master "
                                     "does not exchange (supported: FMI 2 Real, Integer")
