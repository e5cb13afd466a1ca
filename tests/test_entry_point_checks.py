"""Public entry points refuse what they cannot run, naming the argument (blocks when built, simulate before it runs,
laws on every public call); the run ends at t_final."""

from __future__ import annotations

import numpy as np
import pytest

from nonholo_ctrl import (
    CarTrailers,
    ChainedStabilizer,
    ChainedSystem,
    CircleStabilizer,
    PathFollower,
    TrailerStabilizer,
    Unicycle,
    blocks,
    simulate,
)
from nonholo_ctrl.experiments.chapter4 import corridor_follower


@pytest.mark.parametrize(("factory", "kwargs", "name"), [
    (blocks.circle_stabilizer, {"gamma": -1}, "gamma"),
    (blocks.circle_stabilizer, {"goal": (np.nan, 0, 0)}, "goal"),
    (blocks.circle_stabilizer, {"gain": 1.0}, "gain"),
    (blocks.polar_stabilizer, {"k_beta": 1.0}, "k_beta"),
    (blocks.pomet_stabilizer, {"a": 1.0}, "a"),
    (blocks.teel_murray_walsh, {"eps": 0.0}, "eps"),
    (lambda **kw: blocks.chained_stabilizer(2, **kw), {}, "n"),
    (lambda **kw: blocks.chained_stabilizer(4, **kw), {"K": -1}, "K"),
    (lambda **kw: blocks.trailer_stabilizer([], **kw), {}, "lengths"),
    (lambda **kw: blocks.trailer_stabilizer([1.0], **kw), {"kappa": 0}, "kappa"),
    (lambda **kw: blocks.path_follower([(0, 0, 0)], [], [], **kw), {}, "points"),
    (lambda **kw: blocks.unicycle(0.01, **kw), {"wheel_gains": (1,)}, "wheel_gains"),
    (lambda **kw: blocks.chained_system(2.5, 0.01, **kw), {}, "n"),
    (lambda **kw: blocks.car_trailers([1.0], 0.01, **kw), {"substeps": 0}, "substeps"),
])
def test_blocks_validate_when_built(factory, kwargs, name):
    with pytest.raises((ValueError, TypeError), match=name):
        factory(**kwargs)


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"dt": 1e-12}, "max_steps"),
    ({"t_final": 1e300}, "max_steps"),
    ({"dt": 1e-6, "t_final": 10.0}, "max_steps"),
    ({"seed": "abc"}, "seed"),
    ({"record_every": 0}, "record_every"),
    ({"t_final": -1.0}, "t_final"),
])
def test_simulate_refuses_unbounded_or_bad_runs_up_front(kwargs, match):
    args = {"t_final": 1.0, "dt": 0.01, **kwargs}
    with pytest.raises(ValueError, match=match):
        simulate(Unicycle(), CircleStabilizer(), [0.0, 1.0, 0.0], **args)


def test_a_large_batch_that_would_not_fit_is_refused_with_the_remedy():
    with pytest.raises(ValueError, match="record_every"):
        simulate(Unicycle(), CircleStabilizer(), np.zeros((100_000, 3)), 100.0, 0.001, max_steps=10**6)


@pytest.mark.parametrize(("t_final", "dt", "steps"), [(1.0, 0.3, 4), (0.2, 0.5, 1), (1.0, 0.25, 4), (0.3, 0.1, 3)])
def test_the_run_ends_at_t_final(t_final, dt, steps):
    res = simulate(Unicycle(), CircleStabilizer(), [0.0, 1.0, 0.0], t_final, dt)
    assert len(res.time) == steps + 1 and res.time[-1] == pytest.approx(t_final, rel=0, abs=1e-15)
    np.testing.assert_allclose(np.diff(res.time)[:-1], dt, rtol=0, atol=1e-15)
    # the last (short) step is the plant's exact step over what is left
    last = res.time[-1] - res.time[-2]
    np.testing.assert_allclose(res.states[-1], Unicycle().step(res.time[-2], res.states[-2], res.inputs[-2], last),
                               rtol=0, atol=1e-15)


@pytest.mark.parametrize(("plant", "law"), [(ChainedSystem(4), CircleStabilizer()),
                                            (CarTrailers([1.0]), CircleStabilizer())])
def test_size_mismatch_is_refused(plant, law):
    with pytest.raises(ValueError, match="cannot drive"):
        simulate(plant, law, np.zeros(plant.n_states), 1.0, 0.01)


LAWS = {
    "circle": CircleStabilizer(),
    "chained": ChainedStabilizer(4),
    "trailer": TrailerStabilizer([1.0]),
    "path_follower": corridor_follower(),
}


@pytest.mark.parametrize("name", list(LAWS))
@pytest.mark.parametrize("bad", ["nan", "inf", "wrong size"])
def test_public_output_and_update_reject_bad_measurements(name, bad):
    law = LAWS[name]
    q = np.full(law.n_measurements, 0.1)
    xc = law.initial_state(q)
    q_bad = {"nan": np.where(np.arange(q.size) == 0, np.nan, q), "inf": np.where(np.arange(q.size) == 1, np.inf, q),
             "wrong size": np.append(q, 0.0)}[bad]
    for call in (law.output, law.update):
        with pytest.raises(ValueError, match="q"):
            call(0.0, xc, q_bad)


def test_a_length_5_measurement_cannot_change_the_chained_k():
    law = ChainedStabilizer(4)
    with pytest.raises(ValueError, match=r"shape \(\.\.\., 4\)"):
        law.output(0.0, law.initial_state(np.zeros(4)), [0.0, -0.1, 0.1, 1.0, 5.0])


@pytest.mark.parametrize(("law", "xc", "match"), [
    (corridor_follower(), [99.0, 0, 0, 0, 0], "index"),
    (corridor_follower(), [1.5, 0, 0, 0, 0], "index"),
    (corridor_follower(), [0.0, 0, 0, 0], "xc must have shape"),
    (ChainedStabilizer(4), [7.0, 0.0], "beyond K"),
    (ChainedStabilizer(4), [0.0, np.nan], "xc"),
    (CircleStabilizer(), [0.5], "terminal"),
])
def test_corrupt_controller_states_are_rejected(law, xc, match):
    q = np.array([0.9, 0.9, 0.5]) if law.n_measurements == 3 else np.zeros(law.n_measurements)
    with pytest.raises(ValueError, match=match):
        law.output(0.0, np.asarray(xc, dtype=float), q)


def test_a_good_state_still_works_through_the_public_path():
    law: PathFollower = corridor_follower()
    q = np.array([0.9, 0.9, 0.5])
    xc = law.initial_state(q)
    np.testing.assert_array_equal(law.output(0.0, xc, q), law.advance(0.0, xc, q)[0])
    np.testing.assert_array_equal(law.update(0.0, xc, q), law.advance(0.0, xc, q)[1])
