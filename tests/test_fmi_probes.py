"""Crash and semantics probes of every exported FMU through its C API (tests/fmi_probe.py, a ctypes host run in a
subprocess per FMU so that a crash fails a test instead of killing pytest): NULL and freed instances, NULL arrays,
corrupt FMU states, calls out of order, bad communication points and steps, NaN/inf/1e308 through every setter,
200 live instances, 500 runs without growth of RSS, file descriptors or the C heap."""

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest
from fmi_support import EXPORTS, VERSIONS
from timing import scaled

ALL = sorted(EXPORTS)
PROBE = Path(__file__).with_name("fmi_probe.py")
ERROR = 3


@pytest.fixture(scope="module")
def probes(fmus, tmp_path_factory):
    cache = {}

    def get(name, version):
        if (name, version) not in cache:
            cwd = tmp_path_factory.mktemp("probe")
            proc = subprocess.run([sys.executable, str(PROBE), str(fmus[name, version])], capture_output=True,
                                  text=True, timeout=scaled(300), cwd=cwd)
            lines = [json.loads(line) for line in proc.stdout.splitlines() if line.startswith("{")]
            started = [d["start"] for d in lines if "start" in d]
            results = {d["probe"]: d for d in lines if "probe" in d}
            cache[name, version] = (proc.returncode, started, results, proc.stderr[-2000:])
        return cache[name, version]

    return get


def _run(probes, name, version, probe):
    rc, started, results, stderr = probes(name, version)
    assert rc == 0, f"the probe process died (return code {rc}) in probe {started[-1] if started else '?'}: {stderr}"
    return results[probe]


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("name", ALL)
def test_no_probe_crashes(probes, name, version):
    """All ten probes run to their end in one process (return code 0: no SIGSEGV, no abort)."""
    rc, started, results, stderr = probes(name, version)
    assert rc == 0, (started, stderr)
    assert len(results) == 10 and set(started) == set(results)


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("name", ALL)
def test_null_instance_is_an_error_in_every_function(probes, name, version):
    """Every exported function that takes an instance returns Error for NULL (70 in FMI 3.0, 30 in 2.0)."""
    statuses = _run(probes, name, version, "null_instance")["statuses"]
    assert len(statuses) == (30 if version == 2 else 70)
    assert set(statuses.values()) == {ERROR}, {k: v for k, v in statuses.items() if v != ERROR}


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("name", ALL)
def test_null_arrays_are_logged_errors(probes, name, version):
    """NULL value-reference or value arrays with n = 2, NULL output pointers: Error, one log line each naming
    the function and the argument."""
    res = _run(probes, name, version, "null_arrays")
    assert set(res["statuses"].values()) == {ERROR}
    assert res["logged"] == len(res["statuses"]) == 9
    assert all("NULL" in m for m in res["messages"])


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("name", ALL)
def test_use_after_free_and_double_free_are_detected(probes, name, version):
    """A second free is ignored and doStep / get on the freed instance return Error: the magic field is cleared
    at free (detected while the memory is not reused by another allocation: the documented limit)."""
    res = _run(probes, name, version, "freed")
    assert res["statuses"] == {"step_after_free": ERROR, "get_after_free": ERROR}


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("name", ALL)
def test_corrupt_fmu_state_is_refused_or_harmless(probes, name, version):
    """Each controller / plant state NaN or inf in a restored FMU state (deserialized, and written into a live
    state): both setFMUState and deserialize return Error naming the variable; 1e9 (finite: a path index far out
    of range) is clamped; the next step and read return OK with finite outputs."""
    res = _run(probes, name, version, "corrupt_state")
    assert res["cases"]
    for case, r in res["cases"].items():
        value = float(case.split("=")[-1])
        if math.isfinite(value):
            assert r["deserialize"] == 0 and r["set"] == 0, case
        else:
            assert r["deserialize"] == ERROR and r["set"] == ERROR, case
        assert r["step"] == 0 and r["get"] == 0 and r["finite"], case
    assert any("not finite" in m for m in res["messages"])


EXPECTED_ORDER = {"get_before_init": ERROR, "step_before_init": ERROR, "exit_before_enter": ERROR,
                  "enter_twice": ERROR, "terminate": 0, "get_after_terminate": 0, "set_after_terminate": ERROR,
                  "step_after_terminate": ERROR}


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("name", ALL)
def test_wrong_call_order(probes, name, version):
    """Outputs before enterInitializationMode, doStep before initialisation or after terminate, set after
    terminate: Error, each with a log line; get after terminate is allowed (FMI)."""
    cases = _run(probes, name, version, "call_order")["cases"]
    assert {k: c["status"] for k, c in cases.items()} == EXPECTED_ORDER
    assert all(c["logged"] for c in cases.values() if c["status"] == ERROR)


@pytest.mark.parametrize("case", ["t_nan", "t_inf", "h_nan", "h_inf", "h_huge", "h_zero", "h_negative", "h_double",
                                  "h_half", "t_wrong", "h_within_tolerance", "dt"])
@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("name", ALL)
def test_do_step_arguments(probes, name, version, case):
    """doStep at t = NaN/inf, h NaN/inf/1e308/0/-dt, h = 2 dt or dt/2 (canHandleVariableCommunicationStepSize =
    false) and at a wrong t: Error with a log line naming the argument; h = dt (1 + 1e-12) (within the 1e-9
    relative tolerance) and dt: OK."""
    r = _run(probes, name, version, "steps")["cases"][case]
    if case in ("h_within_tolerance", "dt"):
        assert r["status"] == 0 and not r["messages"]
    else:
        assert r["status"] == ERROR and r["logged"]
        word = {"t": "communication point", "h": "step size"}[case[0]] if case != "t_wrong" else "the FMU is at"
        assert any(word in m for m in r["messages"]), r["messages"]


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("name", ALL)
def test_bad_values_through_every_setter(probes, name, version):
    """NaN, +-inf, +-1e308 into every input and parameter (initialization and step mode): no OK read returns a
    non-finite output; every Error or Discard carries a log line; NaN and inf are always refused; 1e308 in a goal
    or a plant start is refused naming it, elsewhere it is refused or gives finite outputs."""
    cases = _run(probes, name, version, "bad_values")["cases"]
    assert len(cases) >= 25
    bad = {k: c for k, c in cases.items() if c["non_finite_ok"] or not c["all_logged"]}
    assert not bad, bad
    for case, c in cases.items():
        variable, value = case.split(":", 1)[1].rsplit("=", 1)
        if not math.isfinite(float(value)):
            assert c["refused"], case
            assert any(variable in m for m in c["messages"]), (case, c["messages"])
        if variable.startswith("goal_") and c["refused"]:
            assert any(f"invalid parameter {variable} = {float(value):.17g}" in m for m in c["messages"]), case
    if name in ("circle", "polar", "pomet", "trailer"):
        assert all(cases[f"{p}:goal_x={v}"]["refused"] for p in ("init", "step") for v in (1e308, -1e308))


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("name", ["unicycle", "dynamic_unicycle", "car_trailers", "chained_system"])
def test_plants_refuse_non_finite_starts(probes, name, version):
    """A NaN or inf <state>_start: exitInitializationMode returns Error, 'invalid parameter x_start = nan: must
    be finite' logged."""
    cases = _run(probes, name, version, "bad_values")["cases"]
    starts = [k for k in cases if k.startswith("init:") and "_start=" in k and ("nan" in k or "inf" in k)]
    assert len(starts) >= 9
    for case in starts:
        assert cases[case]["statuses"][:2] == [0, ERROR], case
        start = case.split(":")[1].split("=")[0]
        assert any(f"invalid parameter {start} = " in m and "must be finite" in m for m in cases[case]["messages"])


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("name", ["unicycle", "dynamic_unicycle", "car_trailers", "chained_system"])
def test_a_step_that_overflows_is_discarded(probes, name, version):
    """A plant at 1.795e308 driven by inputs of 1e308: doStep returns Discard with a log line naming the state that
    would overflow and leaves the state at t (the chained system: x1 + u1 h = 1.845e308 overflows), or stays
    finite with OK; the outputs read after it are finite."""
    res = _run(probes, name, version, "overflow")
    assert res["init"] == 0 and res["step"] in (0, 2) and res["get"] == 0
    assert all(math.isfinite(v) for v in res["outputs"].values())
    if name == "chained_system":
        assert res["step"] == 2
    if res["step"] == 2:
        assert any("doStep discarded at t = 0" in m and "would be" in m for m in res["messages"]), res["messages"]
        state = res["start_parameter"].removesuffix("_start")
        assert res["outputs"][state] == 1.795e308  # not advanced
        if version == 2:
            assert res["last_successful_time"] == 0.0


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("name", ["circle", "unicycle", "trailer"])
def test_many_instances_are_independent(probes, name, version):
    """200 instances live at once in one process, each initialised and stepped once: all OK, each at t = dt."""
    res = _run(probes, name, version, "many_instances")
    assert res["statuses"] == [0] and res["n"] == 200
    if version == 3:
        assert res["times"] == [EXPORTS[name]["dt"]]


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("name", ALL)
def test_repeated_runs_do_not_grow(probes, name, version):
    """500 instantiate/initialise/20 steps/FMU state/terminate/free runs after 50 warm-up runs: the same open
    file descriptors, the C heap in use within 64 KiB (a leak of 131 bytes a run would exceed it), RSS within
    1 MiB."""
    res = _run(probes, name, version, "repeated_runs")
    assert res["runs"] == 500
    assert res["fds"][1] == res["fds"][0]
    assert res["heap"][1] - res["heap"][0] < 64 * 1024, res["heap"]
    assert res["rss"][1] - res["rss"][0] < 1024 * 1024, res["rss"]
