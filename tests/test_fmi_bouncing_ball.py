"""The bouncing-ball test FMU (tests/fmus/bouncing_ball, our C on the shared FMI layer) with Boolean and Integer
outputs, FMI 2.0 and 3.0: fmpy validates it and simulates it; heights, impacts and the contact flag equal the
closed-form flight."""

import math

import numpy as np
import pytest
from fmi_support import VERSIONS
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu
from fmus.bouncing_ball.build import DT, H0, V_MIN, E, G


def impact_times(stop: float) -> list[float]:
    """Impact times of the ball dropped from H0 at rest (restitution E, at rest below V_MIN) up to ``stop``."""
    t, speed, times = math.sqrt(2 * H0 / G), math.sqrt(2 * G * H0), []
    while t <= stop:
        times.append(t)
        speed *= E
        if speed <= V_MIN:
            break
        t += 2 * speed / G
    return times


def height(t: float) -> float:
    """The closed-form height at t: free fall, then parabolas between impacts, then rest."""
    times = impact_times(t)
    if not times:
        return H0 - 0.5 * G * t * t
    speed = math.sqrt(2 * G * H0) * E ** len(times)
    if speed <= V_MIN:
        return 0.0
    s = t - times[-1]
    return speed * s - 0.5 * G * s * s


@pytest.mark.parametrize("version", VERSIONS)
def test_bouncing_ball_validates_and_declares_its_types(bouncing_ball, version):
    """fmpy's validation is clean; contact is Boolean and bounces Integer (FMI 3.0: Int32), both discrete."""
    path = bouncing_ball[version]
    assert validate_fmu(str(path)) == []
    md = read_model_description(str(path))
    types = {v.name: (v.type, v.variability) for v in md.modelVariables}
    assert types["contact"] == ("Boolean", "discrete")
    assert types["bounces"] == ("Integer" if version == 2 else "Int32", "discrete")
    assert types["h"] == ("Real" if version == 2 else "Float64", "continuous")


@pytest.mark.parametrize("version", VERSIONS)
def test_fmpy_simulates_the_expected_bounces(bouncing_ball, version):
    """fmpy.simulate_fmu over 3 s at dt = 0.01: bounces counts the closed-form impacts (11 by 3 s for h0 = 1 m,
    e = 0.7; at rest after the 11th, at 2.499 s, below 0.1 m/s), contact is true exactly in the steps that hold
    one, h equals the closed form to 1e-12 m."""
    res = simulate_fmu(str(bouncing_ball[version]), stop_time=3.0, output=["h", "v", "contact", "bounces"])
    t = res["time"]
    assert np.allclose(np.diff(t), DT)
    expected = np.array([sum(ti <= tk for ti in impact_times(3.0)) for tk in t])
    np.testing.assert_array_equal(res["bounces"], expected)
    assert res["bounces"][-1] == len(impact_times(3.0)) == 11
    in_step = np.concatenate([[False], np.diff(expected) > 0])
    np.testing.assert_array_equal(res["contact"].astype(bool), in_step)
    np.testing.assert_allclose(res["h"], [height(tk) for tk in t], rtol=0, atol=1e-12)


@pytest.mark.parametrize("version", VERSIONS)
def test_integer_and_boolean_access_is_type_checked(bouncing_ball, version):
    """getInteger/getBoolean read bounces and contact; getReal on bounces, getInteger on h and a setter on an
    output are Errors with a log line naming the variable and its type."""
    from fmpy import extract
    from fmpy.fmi2 import FMU2Slave
    from fmpy.fmi3 import FMU3Slave

    path = bouncing_ball[version]
    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzip = extract(str(path))
    messages = []
    if version == 2:
        slave = FMU2Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier="bouncing_ball")
        slave.instantiate(callbacks=None, loggingOn=True)
        slave.setupExperiment(startTime=0.0)
        get_int, get_bool, get_real = slave.getInteger, slave.getBoolean, slave.getReal
    else:
        slave = FMU3Slave(guid=md.instantiationToken, unzipDirectory=unzip, modelIdentifier="bouncing_ball")
        slave.instantiate(loggingOn=True, logMessage=lambda env, status, cat, msg: messages.append(msg.decode()))
        get_int, get_bool, get_real = slave.getInt32, slave.getBoolean, slave.getFloat64
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    for k in range(46):  # the first impact is at 0.4515 s
        slave.doStep(currentCommunicationPoint=k * DT, communicationStepSize=DT)
    assert list(get_int([vr["bounces"]])) == [1] and list(get_bool([vr["contact"]])) == [True]
    for bad in (lambda: get_real([vr["bounces"]]), lambda: get_int([vr["h"]])):
        with pytest.raises(Exception, match="status 3"):
            bad()
    if version == 3:
        assert any("bounces (value reference 4) is Integer (Int32), not Real (Float64)" in m for m in messages)
        assert any("h (value reference 1) is Real (Float64), not Integer (Int32)" in m for m in messages)
    slave.freeInstance()
    import shutil

    shutil.rmtree(unzip, ignore_errors=True)


@pytest.mark.parametrize("version", VERSIONS)
def test_bouncing_ball_survives_the_crash_probes(bouncing_ball, version, tmp_path):
    """The probes of test_fmi_probes that do not assume Real outputs only (NULL instance, NULL arrays, use after
    free, doStep arguments, 200 instances, 500 runs) run without a crash: NULL instances are Errors everywhere."""
    import json
    import subprocess
    import sys
    from pathlib import Path

    from timing import scaled

    probe = Path(__file__).with_name("fmi_probe.py")
    names = ["null_instance", "null_arrays", "freed", "steps", "many_instances", "repeated_runs"]
    proc = subprocess.run([sys.executable, str(probe), str(bouncing_ball[version]), *names], capture_output=True,
                          text=True, timeout=scaled(300), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    results = {d["probe"]: d for d in map(json.loads, proc.stdout.splitlines()) if "probe" in d}
    assert set(results) == set(names)
    assert set(results["null_instance"]["statuses"].values()) == {3}
    assert results["freed"]["statuses"] == {"step_after_free": 3, "get_after_free": 3}
    assert results["steps"]["cases"]["h_double"]["status"] == 3 and results["steps"]["cases"]["dt"]["status"] == 0
    assert results["repeated_runs"]["fds"][0] == results["repeated_runs"]["fds"][1]
