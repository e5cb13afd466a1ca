"""Issue 9, items 6-7: extreme and mistyped arguments raise at once, naming the argument; documented limits hold."""

from __future__ import annotations

import time
import warnings

import numpy as np
import pytest

from nonholo_ctrl import CarTrailers, ChainedStabilizer, blocks, chained_form, design_gains, paths
from nonholo_ctrl._validation import finite, integer, non_negative, positive
from nonholo_ctrl.laws.chained_symbolic import MAX_N, chained_law
from nonholo_ctrl.laws.circle import CircleStabilizer
from nonholo_ctrl.laws.path_follower import PathFollower
from nonholo_ctrl.laws.path_validation import MAX_HOLD_TIME, check_hold_time, path_parts

PAIR = ((0.0, 0.0, 0.0), (0.0, 1.0, 0.0))


# ---- item 6: overflows and unbounded work --------------------------------------------------------------------
@pytest.mark.parametrize("radius", [1e300, 1e7, 1e-300, 1e-7])
def test_reeds_shepp_turning_radius_range(radius):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(ValueError, match="turning_radius"):
            paths.reeds_shepp(*PAIR, turning_radius=radius, speed=0.5)


def test_reeds_shepp_goal_range():
    with pytest.raises(ValueError, match="goal"):
        paths.reeds_shepp((0, 0, 0), (1e300, 0, 0), turning_radius=1.0, speed=0.5)


@pytest.mark.parametrize("move", [(1e300, 1.0), (1e300, 0.0), (-2e6, 0.0)])
def test_from_waypoints_arc_length_range(move):
    with pytest.raises(ValueError, match=r"moves\[0\]"):
        paths.from_waypoints((0, 0, 0), [move], speed=0.5)


@pytest.mark.parametrize("kwargs", [{"speed": 1e300}, {"tolerance": 1e300}, {"approach_length": 1e300}])
def test_from_waypoints_scale_arguments(kwargs):
    args = {"speed": 0.5, **kwargs}
    with pytest.raises(ValueError, match=next(iter(kwargs))):
        paths.from_waypoints((0, 0, 0), [(1.0, 1.0)], **args)


def test_tiny_max_turn_is_refused_up_front():
    """max_turn = 1e-6 built 2.6 M points in 75 s; now it is refused before any point is built."""
    start = time.perf_counter()
    with pytest.raises(ValueError, match="max_turn"):
        paths.reeds_shepp((0, 0, 0), (0.6, -0.7, 0.0), turning_radius=1.0, speed=0.5, max_turn=1e-6)
    with pytest.raises(ValueError, match="max_turn"):
        paths.from_waypoints((0, 0, 0), [(1.0, 1e300)], speed=0.5)
    assert time.perf_counter() - start < 1.0
    # just inside the limit is accepted: 1 rad of turning cut into MAX_POINTS / 2 pieces
    path = paths.from_waypoints((0, 0, 0), [(1.0, 1.0)], speed=0.5, max_turn=2.0 / paths.MAX_POINTS)
    assert len(path.points) <= paths.MAX_POINTS + 2
    for bad in (0.0, np.pi, "0.1", True, np.nan):
        with pytest.raises(ValueError, match="max_turn"):
            paths.from_waypoints((0, 0, 0), [(1.0, 1.0)], speed=0.5, max_turn=bad)


def test_hold_time_upper_bound():
    assert check_hold_time(1.0) == 1.0
    assert check_hold_time(MAX_HOLD_TIME) == MAX_HOLD_TIME
    for bad in (1e300, MAX_HOLD_TIME * 1.01, 0.0, True, "1"):
        with pytest.raises(ValueError, match="hold_time"):
            check_hold_time(bad)


def test_path_follower_refuses_huge_hold_time():
    with pytest.raises(ValueError, match="hold_time"):
        PathFollower.from_path(paths.reeds_shepp(*PAIR, turning_radius=1.0, speed=0.5), hold_time=1e300)


@pytest.mark.parametrize("lengths", [[1e-300], [1e300], [1.0, 1e-4], [2e3]])
def test_trailer_lengths_range(lengths):
    with pytest.raises(ValueError, match="lengths"):
        chained_form.check_lengths(lengths)
    with pytest.raises(ValueError, match="lengths"):
        CarTrailers(lengths)


def test_trailer_lengths_at_the_limits_round_trip():
    for d in ([chained_form.MIN_LENGTH], [chained_form.MAX_LENGTH], [chained_form.MIN_LENGTH, chained_form.MAX_LENGTH]):
        q = np.zeros(len(d) + 3)
        q[2:] = 0.1 * np.arange(1, len(d) + 2) / len(d)
        xi = chained_form.to_chained(q, d)
        assert np.all(np.isfinite(xi))
        np.testing.assert_allclose(chained_form.from_chained(xi, d), q, atol=1e-9)


@pytest.mark.parametrize("magnitude", [1e150, 1e156, 1e300])
def test_from_chained_one_trailer_far_from_origin(magnitude):
    """One trailer: every finite xi maps back (sec a computed with hypot, no overflow), no NaN, no warning."""
    plant = CarTrailers([1.0])
    for j in range(4):
        xi = np.zeros(4)
        xi[j] = magnitude
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            q = plant.from_chained(xi)
        assert np.all(np.isfinite(q)), (j, q)
        assert np.all(np.abs(np.diff(q[2:])) <= np.pi / 2) and abs(q[-1]) <= np.pi / 2  # pi/2 only by rounding


def test_from_chained_refuses_what_overflows():
    """Up to four trailers, |xi| <= 1e20 maps back; beyond what floats hold: ValueError naming xi, no NaN."""
    for n in (2, 3, 4):
        for j in range(n + 3):
            xi = np.zeros(n + 3)
            xi[j] = 1e20
            assert np.all(np.isfinite(chained_form.from_chained(xi, [1.0] * n)))
    xi = np.zeros(5)
    xi[3] = 1e156
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(ValueError, match="xi"):
            CarTrailers([1.0, 1.0]).from_chained(xi)
        batch = np.zeros((3, 5))
        batch[1, 3] = 1e300
        with pytest.raises(ValueError, match=r"xi .*batch index \(1,\)"):
            chained_form.from_chained(batch, [1.0, 1.0])


def test_chained_dimension_limit_is_immediate():
    start = time.perf_counter()
    for n in (MAX_N + 1, 12, 10**9):
        with pytest.raises(ValueError, match="n must be at most"):
            ChainedStabilizer(n)
        with pytest.raises(ValueError, match="n must"):
            chained_law(n)
    for bad in ("5", None, 2, 4.5, True):
        with pytest.raises(ValueError, match="n must"):
            chained_law(bad)
    assert time.perf_counter() - start < 1.0


# ---- item 7: type errors name the argument ----------------------------------------------------------------------
@pytest.mark.parametrize("helper", [positive, finite, non_negative])
@pytest.mark.parametrize("bad", [True, False, np.True_, "abc", "0.01", None, [1.0]])
def test_scalar_helpers_refuse_non_numbers(helper, bad):
    with pytest.raises(ValueError, match="my_gain"):
        helper(bad, "my_gain")


def test_scalar_helpers_accept_numbers():
    assert positive(np.float32(2.5), "g") == 2.5
    assert finite(-3, "g") == -3.0
    assert non_negative(0, "deadband") == 0.0
    assert non_negative(1e-9, "deadband") == 1e-9
    for bad in (-1e-12, np.inf, np.nan):
        with pytest.raises(ValueError, match="deadband"):
            non_negative(bad, "deadband")
    with pytest.raises(ValueError, match="g must be at most 2"):
        positive(3.0, "g", upper=2.0)


def test_integer_helper():
    assert integer(np.int64(4), "seed", minimum=0) == 4
    assert integer(4.0, "seed") == 4
    for bad in ("abc", True, 2.5, None, np.nan, -1):
        with pytest.raises(ValueError, match="seed"):
            integer(bad, "seed", minimum=0)


def test_gains_given_as_bool_are_refused():
    with pytest.raises(ValueError, match="gamma"):
        CircleStabilizer(gamma=True)
    with pytest.raises(ValueError, match="K"):
        ChainedStabilizer(4, K=True)
    with pytest.raises(ValueError, match="T_a"):
        design_gains(T_a=True, T_alpha=1, n_a=0.01, n_alpha=0.01)


@pytest.mark.parametrize("name", ["n_a", "n_alpha"])
@pytest.mark.parametrize("bad", ["0.01", True, None])
def test_design_gains_names_noise_levels(name, bad):
    args = {"T_a": 5, "T_alpha": 1, "n_a": 0.01, "n_alpha": 0.01, name: bad}
    with pytest.raises(ValueError, match=name):
        design_gains(**args)


def test_signal_blocks_name_integer_arguments():
    with pytest.raises(ValueError, match="seed"):
        blocks.measurement_noise(seed="abc")
    with pytest.raises(ValueError, match="seed"):
        blocks.measurement_noise(seed=True)
    with pytest.raises(ValueError, match="factor"):
        blocks.rate_transition(factor="abc")
    with pytest.raises(ValueError, match="factor"):
        blocks.rate_transition(factor=2.5)
    assert blocks.rate_transition(factor=np.int64(3)) is not None


def test_path_parts_names_the_path():
    with pytest.raises(TypeError, match=r"path must be a nonholo_ctrl\.paths\.Path"):
        path_parts(None)
    path = paths.reeds_shepp(*PAIR, turning_radius=1.0, speed=0.5)
    points, speeds, tolerances, dwell = path_parts(path)
    assert points is path.points and speeds is path.speeds and tolerances is path.tolerances and dwell is None


def test_laws_name_deadband_and_path():
    with pytest.raises(ValueError, match="deadband"):
        CircleStabilizer(deadband="abc")
    path = paths.reeds_shepp(*PAIR, turning_radius=1.0, speed=0.5)
    with pytest.raises(ValueError, match="deadband"):
        PathFollower.from_path(path, deadband="abc")
    with pytest.raises(TypeError, match="path"):
        PathFollower.from_path(None)
