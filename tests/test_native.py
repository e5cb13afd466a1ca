"""Native closed loops (nonholo_ctrl.native): simulate(backend="c") against numpy; noise, cache, no compiler."""

import logging
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from timing import scaled

import nonholo_ctrl as nc
from nonholo_ctrl import native
from nonholo_ctrl.bench.kernels import starts
from nonholo_ctrl.experiments import chapter3, chapter4, chapter6
from nonholo_ctrl.loop import measurement_noise, noise_entropy
from nonholo_ctrl.paths import reeds_shepp
from nonholo_ctrl.registry import LAWS, plant_for

ROOT = Path(__file__).resolve().parents[1]
#: a switching law (path index, latched k, terminal mode) may take the other branch where the two backends differ by
#: a last bit on the switching surface; at most this many of 1,000 starts may end more than TOL apart
MAX_OTHER_BRANCH = 2
TOL = 1e-10


@pytest.fixture(scope="module", autouse=True)
def kernel_cache(tmp_path_factory):
    """Every kernel of this module is built into a fresh cache folder (removed by pytest)."""
    old = os.environ.get("XDG_CACHE_HOME")
    os.environ["XDG_CACHE_HOME"] = str(tmp_path_factory.mktemp("xdg-cache"))
    yield Path(os.environ["XDG_CACHE_HOME"])
    if old is None:
        del os.environ["XDG_CACHE_HOME"]
    else:
        os.environ["XDG_CACHE_HOME"] = old


def _random_starts(law, plant, n: int, seed: int) -> np.ndarray:
    """n starts of the kernel benchmark: carts in [-1, 1]^2 x [-pi, pi) (velocities 0), chained states in
    [-0.5, 0.5]^n, a car with trailers within 0.5 m and 0.3 rad of the goal (inside the law's domain)."""
    return starts(plant, law, n, seed)


PAIRS = [(name, plant) for name, spec in LAWS.items() for plant in spec.plants]


def _compare(a, b) -> np.ndarray:
    """Per batch member: the largest |numpy - C| over the recorded states, inputs and controller states."""
    batch = a.states.shape[1]
    pairs = ((a.states, b.states), (a.inputs, b.inputs), (a.controller_states, b.controller_states))
    diffs = [np.abs(x - y).reshape(x.shape[0], batch, -1).max(axis=(0, 2), initial=0.0) for x, y in pairs]
    return np.max(diffs, axis=0)


@pytest.mark.parametrize(("name", "plant_name"), PAIRS)
def test_random_starts_agree_with_numpy(name, plant_name):
    """1,000 random starts per law (100 on its other plants), 10 s (chained laws 20 s): C and numpy agree to 1e-10
    at every recorded sample; members that differ more took another branch on a last-bit difference: at most
    MAX_OTHER_BRANCH of them (measured: none on this machine, the C and numpy runs are equal bit for bit)."""
    spec = LAWS[name]
    law = spec.build()
    plant = plant_for(law, plant_name)
    n = 1000 if plant_name == spec.plants[0] else 100
    q0 = _random_starts(law, plant, n, seed=len(name))
    t_final = 10.0 if plant.n_states <= 5 and "x" in plant.state_names else 20.0
    a = nc.simulate(plant, law, q0, t_final, spec.dt, record_every=50)
    b = nc.simulate(plant, law, q0, t_final, spec.dt, record_every=50, backend="c")
    assert a.info["backend"] == "numpy" and b.info["backend"] == "c"
    assert np.array_equal(a.time, b.time)
    diff = _compare(a, b)
    assert np.sum(diff > TOL) <= MAX_OTHER_BRANCH * n // 1000, np.sort(diff)[-5:]
    same = diff <= TOL
    np.testing.assert_allclose(b.final()[same], a.final()[same], rtol=0, atol=TOL)
    assert np.max(np.abs(a.states[0] - a.states[-1])) > 0.01  # the runs moved


def _thesis_runs():
    law = nc.CircleStabilizer()
    start = chapter3.THESIS_START
    path = reeds_shepp(chapter4.PARKING_START, chapter4.PARKING_GOAL, turning_radius=1.0, speed=0.5, tolerance=0.001)
    trailer = nc.TrailerStabilizer((1.0,))
    trailers2 = nc.TrailerStabilizer((1.0, 1.0))
    return {  # the thesis's runs with the exact hold (the native loop steps the plants' own step)
        "circle 3.7": (nc.Unicycle(), law, start, 20.0, chapter3.DT),
        "circle unbalanced 3.10": (nc.Unicycle(wheel_gains=chapter3.WHEEL_GAINS), law, start, 20.0, chapter3.DT),
        "circle torque 3.12": (nc.DynamicUnicycle(), law, [*start, 0.0, 0.0], 20.0, chapter3.DT),
        "pomet 3.4.5": (nc.Unicycle(), LAWS["pomet"].build(), start, 40.0, chapter3.DT),
        "corridor 4.3": (nc.Unicycle(), chapter4.corridor_follower(), chapter4.CORRIDOR_Q0, 40.0, chapter4.DT),
        "parking 4.3": (nc.Unicycle(), nc.PathFollower.from_path(path, terminal_tolerance=0.0),
                        chapter4.PARKING_START, 40.0, chapter4.DT),
        "chained 6.7": (nc.ChainedSystem(4), nc.ChainedStabilizer(4), chapter6.THESIS_X0, 60.0, chapter6.THESIS_DT),
        "tmw 6.7": (nc.ChainedSystem(4), nc.TeelMurrayWalsh(), chapter6.THESIS_X0, 100.0, chapter6.THESIS_DT),
        "1 trailer 6.11": (plant_for(trailer), trailer, [0, 1.0, 0, 0], 60.0, 0.05),
        "2 trailers 6.12": (plant_for(trailers2), trailers2, [0, 0.5, 0, 0, 0], 120.0, 0.05),
    }


@pytest.mark.parametrize("run", list(_thesis_runs()))
def test_thesis_runs_agree_with_numpy(run):
    """The thesis's runs (exact hold): every recorded state, input and controller state to 1e-10, the same
    switching samples."""
    plant, law, q0, t_final, dt = _thesis_runs()[run]
    a = nc.simulate(plant, law, q0, t_final, dt)
    b = nc.simulate(plant, law, q0, t_final, dt, backend="c")
    for x, y in ((a.states, b.states), (a.inputs, b.inputs), (a.controller_states, b.controller_states),
                 (a.measurements, b.measurements), (a.references, b.references)):
        if x is not None:
            np.testing.assert_allclose(y, x, rtol=0, atol=TOL)
    if law.n_states:
        assert np.array_equal(np.diff(a.controller_states, axis=0) != 0, np.diff(b.controller_states, axis=0) != 0)
    assert b.info["backend"] == "c" and ("domain" in b.info) == ("domain" in a.info)


@pytest.mark.parametrize("name", ["circle", "path_follower", "trailer"])
def test_noise_is_bit_identical(name):
    """A noisy batch (noise per (seed, sample, member)): C measures y + sigma z with numpy's draws z bit for bit,
    and the run is numpy's (here equal bit for bit too, as the noise-free runs)."""
    spec = LAWS[name]
    law = spec.build()
    plant = plant_for(law)
    q0 = _random_starts(law, plant, 7, seed=3).reshape(7, 1, -1)  # a (7, 1) batch: members in flattened order
    sigma = np.linspace(0.001, 0.003, plant.n_states)[: len(plant.output_names)]
    a = nc.simulate(plant, law, q0, 3.0, spec.dt, noise=sigma, seed=11)
    b = nc.simulate(plant, law, q0, 3.0, spec.dt, noise=sigma, seed=11, backend="c")
    entropy = noise_entropy(11)
    for i in (0, 1, len(b.time) // 2, len(b.time) - 1):
        z = measurement_noise(entropy, i, (7, len(plant.output_names))).reshape(7, 1, -1)
        assert np.array_equal(b.measurements[i], plant.output(b.states[i]) + sigma * z)
    np.testing.assert_allclose(b.states, a.states, rtol=0, atol=TOL)
    assert np.array_equal(b.measurements[0], a.measurements[0])  # the same start, the same draws: equal bits
    quiet = nc.simulate(plant, law, q0, 3.0, spec.dt, backend="c")
    assert np.max(np.abs(quiet.measurements - b.measurements)) > 1e-4  # the noise is there


def test_noise_chunks_join(monkeypatch):
    """Noise drawn ahead in chunks of a few samples gives the run drawn in one chunk, bit for bit."""
    law = nc.CircleStabilizer()
    q0 = _random_starts(law, nc.Unicycle(), 5, seed=2)
    whole = nc.simulate(nc.Unicycle(), law, q0, 1.0, 0.005, noise=0.01, seed=5, backend="c", record_every=7)
    monkeypatch.setattr(native.kernel, "NOISE_CHUNK_BYTES", 8 * 5 * 3 * 13)  # 13 samples per chunk
    parts = nc.simulate(nc.Unicycle(), law, q0, 1.0, 0.005, noise=0.01, seed=5, backend="c", record_every=7)
    assert np.array_equal(whole.states, parts.states) and np.array_equal(whole.measurements, parts.measurements)


def test_schedule_batch_shape_and_records():
    """A (2, 3) batch, record_every 7 and a shortened last step: the numpy result's times and shapes, values to
    1e-10; a single run equals member 0 of the batch."""
    law = nc.PathFollower(points=[(0, 0, 0), (1, 0, 0), (1, 1, np.pi / 2)], speeds=[0.3, 0.3],
                         tolerances=[0.01, 0.01])
    q0 = _random_starts(law, nc.Unicycle(), 6, seed=4).reshape(2, 3, 3)
    a = nc.simulate(nc.Unicycle(), law, q0, 2.0123, 0.01, record_every=7)
    b = nc.simulate(nc.Unicycle(), law, q0, 2.0123, 0.01, record_every=7, backend="c")
    assert b.states.shape == a.states.shape and b.inputs.shape == a.inputs.shape
    assert np.array_equal(b.time, a.time) and b.time[-1] == pytest.approx(2.0123, abs=1e-12)
    np.testing.assert_allclose(b.states, a.states, rtol=0, atol=TOL)
    np.testing.assert_allclose(b.references, a.references, rtol=0, atol=TOL)
    single = nc.simulate(nc.Unicycle(), law, q0[0, 0], 2.0123, 0.01, record_every=7, backend="c")
    assert np.array_equal(single.states, b.states[:, 0, 0])


def test_tunable_parameters_are_run_time_values(kernel_cache):
    """Two gains, one library: the kernel cache holds one file for both, and each run follows its own gain."""
    before = set((kernel_cache / "nonholo-ctrl" / "kernels").glob("*.so"))
    runs = [nc.simulate(nc.Unicycle(), nc.CircleStabilizer(k=k, gamma=0.7), chapter3.THESIS_START, 2.0, 0.005,
                        backend="c") for k in (1.5, 4.0)]
    after = set((kernel_cache / "nonholo-ctrl" / "kernels").glob("*.so"))
    assert len(after - before) <= 1
    for k, r in zip((1.5, 4.0), runs, strict=True):
        ref = nc.simulate(nc.Unicycle(), nc.CircleStabilizer(k=k, gamma=0.7), chapter3.THESIS_START, 2.0, 0.005)
        np.testing.assert_allclose(r.states, ref.states, rtol=0, atol=TOL)
    assert np.max(np.abs(runs[0].final() - runs[1].final())) > 1e-3


def test_backend_choices_and_refusals(caplog):
    """auto picks C for a native pair and numpy (one logged line) for Euler; "c" refuses Euler, continuous
    feedback and an unknown backend in one line each."""
    law, cart, q0 = nc.CircleStabilizer(), nc.Unicycle(), chapter3.THESIS_START
    assert nc.simulate(cart, law, q0, 0.1, 0.005, backend="auto").info["backend"] == "c"
    assert nc.simulate(cart, law, q0, 0.1, 0.005).info["backend"] == "numpy"  # the default stays numpy
    with caplog.at_level(logging.INFO, logger="nonholo_ctrl.native"):
        res = nc.simulate(cart, law, q0, 0.1, 0.005, method="euler", backend="auto")
    assert res.info["backend"] == "numpy"
    lines = [r.getMessage() for r in caplog.records if r.name == "nonholo_ctrl.native"]
    assert len(lines) == 1 and "method='euler'" in lines[0]
    pomet = LAWS["pomet"].build()
    for refused, kwargs, match in ((law, {"method": "euler"}, "method='euler'"),
                                   (pomet, {"method": "rk4", "feedback": "continuous"}, "method='rk4'")):
        with pytest.raises(ValueError, match=match) as err:
            nc.simulate(cart, refused, q0, 0.1, 0.005, backend="c", **kwargs)
        assert "\n" not in str(err.value)
    with pytest.raises(ValueError, match="backend must be one of"):
        nc.simulate(cart, law, q0, 0.1, 0.005, backend="fortran")

    class Tuned(nc.CircleStabilizer):  # a subclass may change any method: it has no C model
        pass

    assert nc.simulate(cart, Tuned(), q0, 0.1, 0.005, backend="auto").info["backend"] == "numpy"
    with pytest.raises(ValueError, match="no C model for Tuned driving Unicycle"):
        nc.simulate(cart, Tuned(), q0, 0.1, 0.005, backend="c")


NO_COMPILER = r"""
import logging, sys
import numpy as np
import nonholo_ctrl as nc
from nonholo_ctrl.native import NoCompilerError
logging.basicConfig(level=logging.INFO, format="LOG %(name)s: %(message)s", stream=sys.stdout)
res = nc.simulate(nc.Unicycle(), nc.CircleStabilizer(), (-0.05, 1.0, 1.5708), 0.5, 0.005, backend="auto")
print("AUTO", res.info["backend"])
try:
    nc.simulate(nc.Unicycle(), nc.CircleStabilizer(), (-0.05, 1.0, 1.5708), 0.5, 0.005, backend="c")
except NoCompilerError as exc:
    print("REFUSED", str(exc).replace("\n", "<NL>"))
"""


def test_without_a_compiler(tmp_path):
    """PATH without gcc and CC unset: auto runs numpy with one logged line, "c" refuses in one line."""
    env = {k: v for k, v in os.environ.items() if k != "CC"}
    env.update(PATH=str(tmp_path), PYTHONPATH=str(ROOT), XDG_CACHE_HOME=str(tmp_path / "cache"))
    proc = subprocess.run([sys.executable, "-c", NO_COMPILER], capture_output=True, text=True, env=env,
                          timeout=scaled(120), check=True)
    out = proc.stdout.splitlines()
    logs = [ln for ln in out if ln.startswith("LOG nonholo_ctrl.native")]
    assert len(logs) == 1 and "no C compiler" in logs[0], out
    assert "AUTO numpy" in out
    refused = [ln for ln in out if ln.startswith("REFUSED")]
    assert len(refused) == 1 and "<NL>" not in refused[0] and "needs a C compiler" in refused[0]
    assert not (tmp_path / "cache").exists()  # nothing was built


BUILD = r"""
import logging, sys
from nonholo_ctrl.registry import LAWS, plant_for
from nonholo_ctrl.native import Kernel
logging.basicConfig(level=logging.INFO, format="LOG %(name)s: %(message)s", stream=sys.stdout)
law = LAWS["teel_murray_walsh"].build(eps=float(sys.argv[1]))
Kernel.of(plant_for(law), law)
print("LOADED")
"""


def test_built_once_by_concurrent_processes(tmp_path):
    """Two processes asking at once for the same new kernel (different tunable values): one builds it (file lock),
    both load it; a third finds it cached."""
    env = dict(os.environ, PYTHONPATH=str(ROOT), XDG_CACHE_HOME=str(tmp_path))
    procs = [subprocess.Popen([sys.executable, "-c", BUILD, eps], stdout=subprocess.PIPE, text=True, env=env)
             for eps in ("0.5", "0.25")]
    try:
        outs = [p.communicate(timeout=scaled(300))[0] for p in procs]
    finally:
        for p in procs:
            p.kill()
            p.wait()
    third = subprocess.run([sys.executable, "-c", BUILD, "0.125"], capture_output=True, text=True, env=env,
                           timeout=scaled(120), check=True).stdout
    builds = [ln for out in (*outs, third) for ln in out.splitlines() if "building native kernel" in ln]
    assert len(builds) == 1, builds
    assert all("LOADED" in out for out in (*outs, third))
    assert len(list((tmp_path / "nonholo-ctrl" / "kernels").glob("*.so"))) == 1


def test_bench_kernels_quick(tmp_path):
    """``bench kernels --quick``: a row per registered law with positive costs; each law's bare loop of the same
    model units ends where its C batch ends, bit for bit (it is the same loop without the host's extras), and the
    hand-written circle loop equals the native kernel of the same law to 1e-12 on the same starts."""
    from nonholo_ctrl.bench import kernels

    cost = kernels.measure(steps=20, batch_steps=20, batch=20, control_steps=5, repeats=1)
    assert set(cost["laws"]) == set(LAWS)
    for row in cost["laws"].values():
        assert row.pop("bare difference") == 0.0
        assert all(v > 0.0 for v in row.values())
    assert cost["baseline"]["max difference"] <= 1e-12
    assert cost["baseline"]["hand-written"] > 0.0 and cost["baseline"]["bare loop"] > 0.0
    table = kernels.run(tmp_path, quick=True)
    assert len([ln for ln in table.splitlines() if ln.startswith("| ") and "law" not in ln]) == len(LAWS)
    assert (tmp_path / "kernels.md").read_text().startswith("| law")


CAMPAIGN = {
    "name": "native", "law": "circle", "horizon": 3.0, "dt": 0.01, "method": "exact", "seed": 5, "chunk": 20,
    "grid": {"noise": [0.0, 0.01], "law": {"k": [2.0, 4.0]}},
    "starts": {"kind": "box", "n": 40, "low": [-1.0, -1.0, -3.0], "high": [1.0, 1.0, 3.0]},
}


def test_campaign_backend_c(tmp_path):
    """A campaign with backend "c" (noisy cells included) gives the numpy campaign's final states and metrics to
    1e-10 under its own spec hash; backend "c" with Euler and an unknown backend are refused."""
    from nonholo_ctrl.campaign import SERIAL, SpecError, from_dict, run_campaign
    from nonholo_ctrl.campaign.provenance import spec_hash
    from nonholo_ctrl.campaign.runner import campaign_starts

    specs = {b: from_dict({**CAMPAIGN, "backend": b}) for b in ("numpy", "c")}
    runs = {b: run_campaign(s, tmp_path / b, scheduler=SERIAL) for b, s in specs.items()}
    a, b = runs["numpy"].results, runs["c"].results
    assert a.num_rows == b.num_rows == 4 * 40
    for name in ("qf_x", "qf_y", "qf_theta", "settle_time"):
        x, y = a.column(name).to_numpy(), b.column(name).to_numpy()
        np.testing.assert_allclose(y, x, rtol=0, atol=TOL)
    assert np.array_equal(a.column("start").to_numpy(), b.column("start").to_numpy())
    starts = campaign_starts(specs["c"])
    assert spec_hash(specs["c"], starts) != spec_hash(specs["numpy"], starts)
    assert spec_hash(specs["numpy"], starts) == spec_hash(from_dict(CAMPAIGN), starts)
    with pytest.raises(SpecError, match="backend 'c' runs method 'exact' only"):
        from_dict({**CAMPAIGN, "method": "euler", "backend": "c"})
    with pytest.raises(SpecError, match="backend must be one of"):
        from_dict({**CAMPAIGN, "backend": "gpu"})


def test_auto_falls_back_when_the_cache_cannot_be_written(tmp_path, monkeypatch, caplog):
    """A cache folder that cannot be created (a file stands in its way): auto runs numpy with one logged line,
    "c" raises the OSError."""
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    monkeypatch.setenv("XDG_CACHE_HOME", str(blocker))
    law = nc.PolarStabilizer(reverse="reflect")  # a structure no other test runs: its kernel is not loaded yet
    with caplog.at_level(logging.INFO, logger="nonholo_ctrl.native"):
        res = nc.simulate(nc.Unicycle(), law, chapter3.THESIS_START, 0.1, 0.005, backend="auto")
    assert res.info["backend"] == "numpy"
    lines = [r.getMessage() for r in caplog.records if r.name == "nonholo_ctrl.native"]
    assert len(lines) == 1 and "could not be built or loaded" in lines[0]
    with pytest.raises(OSError):
        nc.simulate(nc.Unicycle(), law, chapter3.THESIS_START, 0.1, 0.005, backend="c")
