"""The C co-simulation master (nonholo_ctrl.native.master): cosimulate(backend="c") and System runs equal the Python
master bit for bit (our FMUs, FMI 2 and 3, both orders, noise, a sampled controller; a pythonfmu plant; Integer,
Boolean, UInt64 signals; the bouncing ball); statuses and non-finite outputs reported like the Python master's;
the backend choice and the fallbacks."""

import ctypes
import logging
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from timing import scaled

from nonholo_ctrl.fmi import Fmu, FmuComponent, System, cosimulate
from nonholo_ctrl.laws.circle import CircleStabilizer
from nonholo_ctrl.native import master as native_master

ROOT = Path(__file__).resolve().parents[1]
HERE = Path(__file__).resolve().parent
Q0 = (-0.05, 1.0, np.pi / 2)
DT = 0.005
FIELDS = ("time", "states", "inputs", "measurements", "controller_states", "references")


@pytest.fixture(scope="module", autouse=True)
def master_cache(tmp_path_factory):
    """The C master is built into a fresh cache folder for this module."""
    old = os.environ.get("XDG_CACHE_HOME")
    os.environ["XDG_CACHE_HOME"] = str(tmp_path_factory.mktemp("xdg-cache"))
    yield
    if old is None:
        del os.environ["XDG_CACHE_HOME"]
    else:
        os.environ["XDG_CACHE_HOME"] = old


def _assert_same(a, b):
    assert a.info["backend"] == "python" and b.info["backend"] == "c"
    for name in FIELDS:
        x, y = getattr(a, name), getattr(b, name)
        assert (x is None) == (y is None), name
        if x is not None:
            assert x.dtype == y.dtype and np.array_equal(x, y), name  # bit for bit (no NaN in these runs)


@pytest.mark.parametrize("version", (2, 3))
@pytest.mark.parametrize("case", [{}, {"order": "jacobi"}, {"noise": 0.01, "seed": 7},
                                  {"order": "jacobi", "noise": (0.01, 0.02, 0.005), "seed": 3}])
def test_equals_the_python_master_bit_for_bit(fmus, version, case):
    """Our circle law FMU driving our unicycle FMU (wheel gains 1.05 / 0.95): every recorded column of the C master
    equals the Python master's, FMI 2 and 3, Gauss-Seidel and Jacobi, with and without measurement noise."""
    with Fmu(fmus["circle", version]) as law, Fmu(fmus["unicycle", version]) as cart:
        a = cosimulate(law, cart, Q0, 4.0, DT, backend="python", **case)
        b = cosimulate(law, cart, Q0, 4.0, DT, backend="c", **case)
    _assert_same(a, b)
    assert np.abs(np.diff(b.inputs, axis=0)).max() > 0.0  # a run that moves (not a constant recording)


def test_sampled_controller_and_paths(fmus):
    """A controller sampled every 4 base steps (a law FMU exported with that step) and FMU paths given directly
    (unzipped by cosimulate): equal bit for bit; "auto" takes the C master for two FMUs."""
    from nonholo_ctrl.fmi.exporter import export

    with Fmu(fmus["unicycle", 2]) as cart:
        law_path = export("circle", Path(cart.unzip_dir).parent / "circle-4dt.fmu", dt=4 * DT)
        try:
            a = cosimulate(law_path, cart, Q0, 2.0, DT, controller_period=4 * DT, backend="python")
            b = cosimulate(law_path, cart, Q0, 2.0, DT, controller_period=4 * DT, backend="auto")
        finally:
            law_path.unlink()
    _assert_same(a, b)
    assert np.array_equal(b.inputs[1:4], np.repeat(b.inputs[:1], 3, axis=0))  # held between the samples


@pytest.fixture(scope="module")
def pythonfmu_cart(tmp_path_factory):
    """The pythonfmu unicycle of tests/third_party (another tool's FMU, other variable names)."""
    from pythonfmu.builder import FmuBuilder

    return FmuBuilder.build_FMU(HERE / "third_party" / "pythonfmu_cart.py", dest=tmp_path_factory.mktemp("pyfmu"))


def test_third_party_plant(fmus, pythonfmu_cart):
    """The pythonfmu cart (names mapped with connections=) driven by our circle law FMU: equal bit for bit."""
    rename = {"speed": "v", "yaw_rate": "omega", "pos_x": "x", "pos_y": "y", "yaw": "theta",
              "x0": "x_start", "y0": "y_start", "yaw0": "theta_start"}
    runs = [cosimulate(fmus["circle_printed", 2], pythonfmu_cart, Q0, 2.0, DT, connections=rename, backend=b)
            for b in ("python", "c")]
    _assert_same(*runs)


@pytest.fixture(scope="module")
def typed_fmus(tmp_path_factory):
    """{(role, version): path} of the typed pythonfmu / pythonfmu3 controller and plant (tests/third_party)."""
    from pythonfmu.builder import FmuBuilder as Builder2
    from pythonfmu3.builder import FmuBuilder as Builder3

    dest = tmp_path_factory.mktemp("typed")
    logic = {HERE / "third_party" / "typed_logic.py"}
    return {(role, v): (Builder2 if v == 2 else Builder3).build_FMU(HERE / "third_party" / f"typed_fmi{v}_{role}.py",
                                                                    dest=dest, project_files=logic)
            for role in ("controller", "plant") for v in (2, 3)}


NUMBERS = {"controller": (("total", "odd", "pos"), ("n", "on", "y")),
           "plant": (("n", "on", "y"), ("total", "odd", "pos"))}


def _typed_system(cf: Fmu, pf: Fmu, order: str, **values) -> System:
    """The typed controller and plant without their String signals (left at their start values)."""
    comps = [f.instantiate(name, *NUMBERS[role]) for f, name, role in ((cf, "ctrl", "controller"),
                                                                        (pf, "plant", "plant"))]
    system = System(comps, {**{f"ctrl.{n}": f"plant.{n}" for n in NUMBERS["controller"][0]},
                            **{f"plant.{n}": f"ctrl.{n}" for n in NUMBERS["plant"][0]}})
    system.initialize(0.0, {"plant": {"pos_start": 0.5}, "ctrl": values}, order)
    return system


@pytest.mark.parametrize("version", (2, 3))
@pytest.mark.parametrize("order", ("gauss-seidel", "jacobi"))
def test_integer_and_boolean_signals(typed_fmus, version, order):
    """System.run of the typed FMUs' number and Boolean signals (FMI 2 Integer / Boolean / Real; FMI 3 Int32 into
    Int64, UInt64, Boolean, Float64): the C master's recording equals the Python master's in value and dtype."""
    cf, pf = Fmu(typed_fmus["controller", version]), Fmu(typed_fmus["plant", version])
    record = [f"plant.{n}" for n in NUMBERS["plant"][1]] + [f"ctrl.{n}" for n in NUMBERS["controller"][1]]
    runs = []
    with cf, pf:
        for run in (lambda s: s.run(0.5, 0.01, record), lambda s: native_master.run(s, 0.5, 0.01, record)):
            with _typed_system(cf, pf, order) as system:
                runs.append(run(system))
    a, b = runs
    assert list(a) == list(b)
    for name in a:
        assert a[name].dtype == b[name].dtype and np.array_equal(a[name], b[name]), name
    assert len(set(b["ctrl.n"].tolist())) > 10 and set(b["plant.odd"].tolist()) == {True, False}
    if version == 3:
        assert b["plant.total"].dtype == np.uint64


@pytest.mark.parametrize("version", (2, 3))
def test_bouncing_ball_system(bouncing_ball, version):
    """Our bouncing-ball FMU alone (Real, Boolean, Integer outputs, no inputs) through System.run: equal."""
    record = ["ball.h", "ball.v", "ball.contact", "ball.bounces"]
    runs = []
    with Fmu(bouncing_ball[version]) as fmu:
        for run in (lambda s: s.run(3.0, 0.01, record), lambda s: native_master.run(s, 3.0, 0.01, record)):
            with System([fmu.instantiate("ball")], {}) as system:
                system.initialize(0.0)
                runs.append(run(system))
    for name in runs[0]:
        assert runs[0][name].dtype == runs[1][name].dtype and np.array_equal(runs[0][name], runs[1][name]), name
    assert runs[1]["ball.bounces"][-1] >= 3 and runs[1]["ball.contact"].dtype == np.bool_


@pytest.mark.parametrize("version", (2, 3))
def test_non_finite_output_is_named_like_the_python_master(typed_fmus, version):
    """A controller output overflowing to inf (scale = 1e308) stops both masters with the same message: the
    producer FMU, the variable and the time."""
    messages = []
    with Fmu(typed_fmus["controller", version]) as cf, Fmu(typed_fmus["plant", version]) as pf:
        for run in (lambda s: s.run(1.0, 0.01, ["plant.pos"]), lambda s: native_master.run(s, 1.0, 0.01)):
            with _typed_system(cf, pf, "gauss-seidel", scale=1e308) as system, \
                    pytest.raises(FloatingPointError) as err:
                run(system)
            messages.append(str(err.value))
    assert messages[0] == messages[1]
    assert messages[1].startswith("'ctrl' (") and "produced a non-finite output at t = 0.02 s: 'y' = inf" in messages[1]


def _stub(real, status_at):
    """A ctypes function of the type of ``real`` that calls it and returns ``status_at(t or None)`` if not None."""
    proto = ctypes.CFUNCTYPE(ctypes.c_int, *real.argtypes)

    def call(*args):
        res = real(*args)
        forced = status_at(args[1] if isinstance(args[1], float) else None)
        return res if forced is None else forced
    return proto(call)


def test_statuses_are_checked_on_every_call(fmus, monkeypatch, caplog):
    """doStep returning Warning from t = 0.5 s is logged once with the count and the first time; Error at
    t = 1 s raises naming the FMU, the function and the time; a setter's Error names its variables; the instances
    are freed on the way out."""
    rules, alive = {}, []
    address = native_master._address

    def patched(comp, function):
        if comp.name == "plant" and function in rules:
            alive.append(_stub(getattr(comp.slave.dll, function), rules[function]))
            return ctypes.cast(alive[-1], ctypes.c_void_p).value
        return address(comp, function)

    monkeypatch.setattr(native_master, "_address", patched)
    closed = []
    close = FmuComponent.close
    monkeypatch.setattr(FmuComponent, "close", lambda self: closed.append(self.name) or close(self))
    with Fmu(fmus["circle", 2]) as law, Fmu(fmus["unicycle", 2]) as cart:
        rules["fmi2DoStep"] = lambda t: 1 if 0.5 <= t < 0.75 else None
        with caplog.at_level(logging.WARNING, logger="nonholo_ctrl.native.master"):
            warned = cosimulate(law, cart, Q0, 1.0, DT, backend="c")
        lines = [r.getMessage() for r in caplog.records if r.name == "nonholo_ctrl.native.master"]
        n_warned = sum(0.5 <= i * DT < 0.75 for i in range(200))
        assert len(lines) == 1 and f"FMU plant: {n_warned} call(s) returned Warning" in lines[0], lines
        assert "fmi2DoStep" in lines[0]
        assert "t = 0.5 s" in lines[0]
        np.testing.assert_array_equal(warned.states, cosimulate(law, cart, Q0, 1.0, DT, backend="python").states)  # the run went on
        rules.clear()
        rules["fmi2DoStep"] = lambda t: 3 if t >= 1.0 else None
        with pytest.raises(RuntimeError, match=r"^FMU 'plant' \(unicycle-fmi2.fmu\): fmi2DoStep returned Error at "
                                               r"t = 1 s: no message logged$"):
            cosimulate(law, cart, Q0, 2.0, DT, backend="c")
        rules.clear()
        calls = []
        rules["fmi2SetReal"] = lambda t: calls.append(1) or (4 if len(calls) > 10 else None)
        with pytest.raises(RuntimeError, match=r"^FMU 'plant' \(unicycle-fmi2.fmu\): fmi2SetReal of 'v', 'omega' "
                                               r"returned Fatal at t = 0.055 s: no message logged$"):
            cosimulate(law, cart, Q0, 2.0, DT, backend="c")
    assert closed == ["plant", "controller"] * 4


def test_backend_choice_and_refusals(fmus, typed_fmus, caplog):
    """"auto" runs the Python master for a Python law or String signals (one logged line each), "c" refuses them in
    one line; an unknown backend is refused."""
    law_fmu, cart_fmu = fmus["circle", 2], fmus["unicycle", 2]
    with caplog.at_level(logging.INFO, logger="nonholo_ctrl.native.master"):
        assert cosimulate(CircleStabilizer(), cart_fmu, Q0, 0.1, DT, backend="auto").info["backend"] == "python"
        typed = cosimulate(typed_fmus["controller", 2], typed_fmus["plant", 2], [0.5], 0.1, 0.01, backend="auto")
    assert typed.info["backend"] == "python"
    lines = [r.getMessage() for r in caplog.records if r.name == "nonholo_ctrl.native.master"]
    assert len(lines) == 2 and "Python LawComponent" in lines[0] and "String variables" in lines[1]
    with pytest.raises(ValueError, match=r"^backend='c' cannot run this system: component 'controller' is "
                                         r"a Python LawComponent") as err:
        cosimulate(CircleStabilizer(), cart_fmu, Q0, 0.1, DT, backend="c")
    assert "\n" not in str(err.value)
    with pytest.raises(ValueError, match="String variables"):
        cosimulate(typed_fmus["controller", 3], typed_fmus["plant", 3], [0.5], 0.1, 0.01, backend="c")
    with pytest.raises(ValueError, match="backend must be one of"):
        cosimulate(law_fmu, cart_fmu, Q0, 0.1, DT, backend="fortran")
    assert cosimulate(law_fmu, cart_fmu, Q0, 0.1, DT).info["backend"] == "c"  # the default: auto, two FMUs


NO_COMPILER = r"""
import logging, sys
from nonholo_ctrl.fmi import cosimulate
from nonholo_ctrl.native import NoCompilerError
logging.basicConfig(level=logging.INFO, format="LOG %(name)s: %(message)s", stream=sys.stdout)
law, cart = sys.argv[1:3]
res = cosimulate(law, cart, (-0.05, 1.0, 1.5708), 0.5, 0.005, backend="auto")
print("AUTO", res.info["backend"])
try:
    cosimulate(law, cart, (-0.05, 1.0, 1.5708), 0.5, 0.005, backend="c")
except NoCompilerError as exc:
    print("REFUSED", str(exc).replace("\n", "<NL>"))
"""


def test_without_a_compiler(fmus, tmp_path):
    """PATH without gcc and CC unset: "auto" runs the Python master with one logged line, "c" refuses in one
    line, nothing is built."""
    env = {k: v for k, v in os.environ.items() if k != "CC"}
    env.update(PATH=str(tmp_path), PYTHONPATH=str(ROOT), XDG_CACHE_HOME=str(tmp_path / "cache"))
    proc = subprocess.run([sys.executable, "-c", NO_COMPILER, str(fmus["circle", 2]), str(fmus["unicycle", 2])],
                          capture_output=True, text=True, env=env, timeout=scaled(120), check=True)
    out = proc.stdout.splitlines()
    logs = [ln for ln in out if ln.startswith("LOG nonholo_ctrl.native")]
    assert len(logs) == 1 and "no C compiler" in logs[0] and "Python master" in logs[0], out
    assert "AUTO python" in out
    refused = [ln for ln in out if ln.startswith("REFUSED")]
    assert len(refused) == 1 and "<NL>" not in refused[0] and "needs a C compiler" in refused[0]
    assert not (tmp_path / "cache").exists()
