"""fmi.diagram: the flattened reference stepper equals ct.input_output_response; one-line refusals."""

import sys
import warnings
from pathlib import Path

import control as ct
import numpy as np
import pytest

from nonholo_ctrl import blocks
from nonholo_ctrl.fmi.diagram import DiagramError, analyse

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "examples"))
import filtered_parking
from diagram_support import DT, random_diagram

N = 1000
#: Steps of each random diagram (LTI, expression and static blocks under uniform random inputs: every step takes the
#: same paths; python-control's response costs 1-2 ms a step, 20 diagrams at 1,000 steps about 30 s of CPU).
N_RANDOM = 250


def _compare(system, inputs, x0, params=None):
    d = analyse(system)
    n = inputs.shape[1]
    time = d.dt * np.arange(n)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        resp = ct.input_output_response(system, time, inputs, initial_state=x0, params=params)
    ys, xs = d.simulate(n, inputs, x0, params)
    return d, resp, ys, xs


def test_example_controller_with_random_poses_equals_python_control():
    rng = np.random.default_rng(1)
    ctrl = filtered_parking.controller()
    poses = rng.uniform([-2, -2, -np.pi], [2, 2, np.pi], size=(N, 3)).T
    x0 = rng.uniform(-1, 1, ctrl.nstates)
    x0[[i for i, s in enumerate(ctrl.state_labels) if s.startswith("law_")]] = 0.0  # the law's mode flags
    d, resp, ys, xs = _compare(ctrl, poses, x0, {"law.k": 3.0, "rate_limiter.rates": [1.0, 5.0]})
    assert [leaf.kind for leaf in d.leaves] == ["lti", "law", "saturation", "rate_limiter"]
    assert np.max(np.abs(ys - resp.outputs)) <= 1e-12
    assert np.max(np.abs(xs - resp.states)) <= 1e-12
    assert np.max(np.abs(np.diff(ys, axis=1)), axis=1) == pytest.approx([1.0 * DT, 5.0 * DT], abs=1e-15)
    # the filter (no feedthrough) first, then the chain in the order of its feedthrough
    assert [d.leaves[b].name for b in d.order] == ["filter", "law", "saturation", "rate_limiter"]
    assert d.parameters["filter.A[1][1]"] == pytest.approx(np.exp(-DT / 0.03))
    assert d.parameters["law.k"] == 4.6 and d.parameters["saturation.limits[1]"] == 2.0
    assert d.starts[:2] == ("filter.x_lag_start", "filter.y_lag_start")


def test_example_closed_loop_equals_python_control_and_parks():
    loop = filtered_parking.closed_loop()
    x0 = filtered_parking.initial_state()
    d, resp, ys, _ = _compare(loop, np.zeros((0, N)), x0)
    assert d.inputs == () and d.outputs == ("x", "y", "theta", "v", "omega")
    assert [d.leaves[b].name for b in d.order] == ["filter", "unicycle", "law", "saturation", "rate_limiter"]
    assert np.max(np.abs(ys - resp.outputs)) <= 1e-12
    assert np.hypot(*ys[:2, -1]) < 0.05  # parked after 10 s
    gains = [s.gain for s in d.leaves[0].wiring[0]]
    assert gains == [1.0] and d.leaves[0].wiring[0][0].leaf == 4  # filter.x <- unicycle.x


@pytest.mark.parametrize("seed", range(20))
def test_random_diagram_equals_python_control(seed):
    system, ext = random_diagram(seed)
    rng = np.random.default_rng(1000 + seed)
    d = analyse(system)
    params = {f"{leaf.name}.p0": float(rng.uniform(0.5, 1.5)) for leaf in d.leaves if leaf.kind == "expression"}
    inputs = rng.uniform(-1, 1, size=(len(ext), N_RANDOM))
    _, resp, ys, xs = _compare(system, inputs, rng.uniform(-0.5, 0.5, system.nstates), params)
    assert np.max(np.abs(ys - resp.outputs)) <= 1e-12
    assert np.max(np.abs(xs - resp.states)) <= 1e-12
    assert np.max(np.abs(ys)) > 1e-3  # the outputs move


def test_params_change_the_stepper_as_in_python_control_and_lti_entries_tune():
    b = blocks.expression("lag", DT, states=["z"], inputs=["u"], outputs=["y"], update=["a*z + (1 - a)*u"],
                          output=["z"], params={"a": 0.5})
    d = analyse(b)
    ones = np.ones((1, 5))
    ys, _ = d.simulate(5, ones, [0.0], {"lag.a": 0.25})
    np.testing.assert_allclose(ys[0], 1 - 0.25 ** np.arange(5), rtol=0, atol=1e-15)
    gain = ct.ss([[0.5]], [[1.0]], [[1.0]], [[0.0]], DT, name="g")
    ys, _ = analyse(gain).simulate(3, np.ones((1, 3)), [0.0], {"g.A[0][0]": 0.0})
    np.testing.assert_array_equal(ys[0], [0.0, 1.0, 1.0])
    with pytest.raises(ValueError, match=r"'g\.E' is not a tunable parameter"):
        analyse(gain).step(0.0, [0.0], [1.0], {"g.E": 1.0})


def _line(exc: pytest.ExceptionInfo) -> str:
    text = str(exc.value)
    assert "\n" not in text
    return text


def _gain(k: float, inp: str, out: str, name: str) -> ct.StateSpace:
    return ct.ss(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), [[k]], DT, inputs=inp, outputs=out, name=name)


def test_refuses_an_algebraic_loop_naming_its_blocks():
    a = blocks.saturation(DT, limits=[1.0], signals=["ea"], outputs=["ya"], name="amp")
    b = blocks.saturation(DT, limits=[1.0], signals=["eb"], outputs=["yb"], name="att")
    c = ct.ss([[0.5]], [[1.0]], [[1.0]], [[0.0]], DT, inputs="ec", outputs="yc", name="lag")
    loop = ct.interconnect([c, a, b], connections=[["amp.ea", "att.yb"], ["att.eb", "amp.ya"], ["lag.ec", "amp.ya"]],
                           inplist=["amp.ea"], inputs=["r"], outlist=["lag.yc"], outputs=["yc"])
    with pytest.raises(DiagramError) as exc:
        analyse(loop)
    assert _line(exc) == "algebraic loop through blocks amp -> att -> amp"


def test_refuses_a_python_callable_block_naming_it_and_the_kinds():
    user = ct.nlsys(None, lambda t, x, u, p: 2 * u, inputs=["v"], outputs=["v2"], dt=DT, name="mine")
    law = blocks.circle_stabilizer(DT, outputs=["v", "omega"])
    with pytest.raises(DiagramError) as exc:
        analyse(ct.interconnect([law, user], inputs=["x", "y", "theta"], outputs=["v2"], name="top"))
    text = _line(exc)
    assert text.startswith("block 'top.mine' cannot be exported: a ct.nlsys with Python functions (")
    assert ".<lambda>); exportable: nonholo_ctrl.blocks laws and plants" in text
    assert "expression" in text and "ct.StateSpace" in text


def test_refuses_continuous_time_and_mixed_periods():
    cont = ct.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]], inputs="u", outputs="y", name="plant")
    with pytest.raises(DiagramError) as exc:
        analyse(ct.interconnect([cont], inputs=["u"], outputs=["y"]))
    assert _line(exc).startswith("block 'plant' is continuous-time (dt=0)")
    f1 = ct.ss([[0.5]], [[1.0]], [[1.0]], [[0.0]], DT, inputs="u", outputs="y1", name="f1")
    f2 = ct.ss([[0.5]], [[1.0]], [[1.0]], [[0.0]], DT, inputs="y1", outputs="y2", name="f2")
    both = ct.interconnect([f1, f2], inputs=["u"], outputs=["y2"])
    both.syslist[1].dt = 2 * DT  # python-control refuses to build this, so change it afterwards
    with pytest.raises(DiagramError) as exc:
        analyse(both)
    assert _line(exc) == "mixed sample periods: block 'f2' has dt=0.02, the diagram dt=0.01 (use " \
                         "blocks.rate_transition for slower blocks)"


def test_refuses_name_clashes():
    f = ct.ss([[0.5]], [[1.0]], [[1.0]], [[0.0]], DT, inputs="u", outputs="y", name="f")
    g = ct.ss([[0.5]], [[1.0]], [[1.0]], [[0.0]], DT, inputs="y", outputs="z", name="f")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        same = ct.interconnect([f, ct.interconnect([g], inputs=["y"], outputs=["z"], name="inner")],
                               inputs=["u"], outputs=["z"], name="top")
    with pytest.raises(DiagramError) as exc:
        analyse(same)
    assert _line(exc) == "name clash: two blocks are named 'f' (top.f and top.inner.f); give them distinct names"
    echo = ct.interconnect([_gain(1.0, "a", "b", "w")], inputs=["a"],
                           outputs=["a"], outlist=["w.b"], name="top")
    with pytest.raises(DiagramError) as exc:
        analyse(echo)
    assert _line(exc) == "name clash: 'a' is an input of the diagram and an output of the diagram"


def test_example_script_writes_its_figure(tmp_path):
    path = filtered_parking.main(str(tmp_path))
    assert path == tmp_path / "filtered_parking.png" and path.stat().st_size > 10_000


def _every_law_and_plant():
    corridor = dict(points=[(1, 1, np.pi / 2), (1, 2, np.pi / 2), (2, 3, 0)], speeds=[0, 0.5], tolerances=[0.001, 0.01])
    laws = [blocks.circle_stabilizer(DT), blocks.path_follower(**corridor, dt=DT), blocks.chained_stabilizer(4, DT),
            blocks.trailer_stabilizer([1.0], DT), blocks.pomet_stabilizer(DT), blocks.polar_stabilizer(DT),
            blocks.teel_murray_walsh(DT), blocks.circle_stabilizer(DT, goal_inputs=True, name="goal_law")]
    plants = [blocks.unicycle(DT), blocks.dynamic_unicycle(DT), blocks.car_trailers([1.0], DT),
              blocks.chained_system(4, DT, method="rk4")]
    return laws, plants


def test_every_registry_law_and_plant_is_recognised_with_its_parameters():
    laws, plants = _every_law_and_plant()
    for law in laws:
        (leaf,) = analyse(law).leaves
        assert leaf.kind == "law" and leaf.info["spec"].name in law.name.replace("goal_law", "circle")
        assert leaf.feedthrough == tuple(tuple(range(law.ninputs)) for _ in range(law.noutputs))
        assert set(leaf.tunable) == set(law.params) and leaf.info["goal_inputs"] == (law.name == "goal_law")
    for plant in plants:
        (leaf,) = analyse(plant).leaves
        assert leaf.kind == "plant" and leaf.feedthrough == tuple(() for _ in range(plant.noutputs))
        assert leaf.info["structural"] == ({"lengths": [1.0]} if plant.name == "car_trailers" else
                                           {"n": 4} if plant.name == "chained_system" else {})
    assert analyse(laws[3]).leaves[0].info["structural"]["lengths"] == [1.0]


def test_signal_blocks_diagram_equals_python_control():
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "examples"))
    import block_diagram  # cart, noise, circle law, rate transition, saturation, summing junction

    loop = block_diagram.build(DT, hold=3)
    rng = np.random.default_rng(5)
    x0 = np.zeros(loop.nstates)
    x0[:3] = [-0.05, 1.0, np.pi / 2]
    d, resp, ys, xs = _compare(loop, rng.uniform(-0.5, 0.5, (1, N)), x0)
    assert sorted(leaf.kind for leaf in d.leaves) == ["law", "lti", "measurement_noise", "plant", "rate_transition",
                                                      "saturation"]
    assert np.max(np.abs(ys - resp.outputs)) <= 1e-12 and np.max(np.abs(xs - resp.states)) <= 1e-12
    assert d.dependencies == ((), (), (), (), (0,))  # omega = omega_sat + omega_gust; the rest through the cart
    params = d.parameters
    assert params["hold.factor"] == 3 and params["noise.sigma[2]"] == 0.002 and params["noise.seed"] == 7
    assert params["gust.D[0][1]"] == 1.0


def test_refuses_one_block_object_used_twice_and_accepts_a_transfer_function():
    law = blocks.circle_stabilizer(DT)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        twice = ct.interconnect([law, law], inputs=["x", "y", "theta"], outputs=["v", "omega"], name="top")
    with pytest.raises(DiagramError) as exc:
        analyse(twice)
    assert _line(exc) == "name clash: block 'circle' is one object used twice (top.circle); build it once per " \
                         "use, with distinct names"
    tf = ct.tf([0.2, 0.1], [1.0, -0.7], DT, inputs="u", outputs="y", name="lag")
    d = analyse(tf)
    assert d.leaves[0].kind == "lti" and d.leaves[0].feedthrough == ((0,),)
    ys, _ = d.simulate(50, np.ones((1, 50)))
    resp = ct.forced_response(tf, DT * np.arange(50), np.ones(50))
    np.testing.assert_allclose(ys[0], resp.outputs, rtol=0, atol=1e-14)


@pytest.mark.parametrize("seed", range(20))
def test_declared_dependencies_cover_every_input_an_output_reads_within_a_sample(seed):
    system, ext = random_diagram(seed)
    d = analyse(system)
    rng = np.random.default_rng(seed)
    seen = np.zeros((len(d.outputs), len(ext)), dtype=bool)
    for _ in range(20):
        x, u = rng.uniform(-0.1, 0.1, d.nstates), rng.uniform(-0.1, 0.1, len(ext))
        y0, _ = d.step(0.0, x, u)
        for j in range(len(ext)):
            du = u.copy()
            du[j] += 1e-3
            seen[:, j] |= d.step(0.0, x, du)[0] != y0
    declared = np.zeros_like(seen)
    for i, deps in enumerate(d.dependencies):
        declared[i, list(deps)] = True
    assert not (seen & ~declared).any()  # no output reads an input it does not declare
    # declared ones are read (structurally: two paths may cancel, e.g. -w0 + w0 in seed 8)
    if declared.any():
        assert seen[declared].mean() >= 0.8


def test_refuses_a_diagram_without_a_sample_period():
    adder = ct.summing_junction(["a", "b"], "c", name="sum")  # static, dt=None
    with pytest.raises(DiagramError) as exc:
        analyse(adder)
    assert _line(exc) == "the diagram has no sample period (dt=None): build its blocks with dt > 0"
    timed = ct.ss(np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((1, 0)), [[1.0, -1.0]], DT, inputs=["a", "b"],
                  outputs="c", name="sum")  # python-control's summing_junction ignores dt
    assert analyse(timed).dependencies == ((0, 1),)
