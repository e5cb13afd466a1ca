"""The circle law's terminal mode (issue 9 item 1): noise at the goal no longer turns the heading."""

from __future__ import annotations

import numpy as np
import pytest

from nonholo_ctrl import CircleStabilizer, PathFollower, Unicycle, simulate
from nonholo_ctrl.bench.terminal import HEADING_GOAL, noise_study
from nonholo_ctrl.geometry import wrap_angle
from nonholo_ctrl.laws.circle import ENTER_FRACTION, terminal_mode


def test_hysteresis_of_the_terminal_mode_in_distance_and_time():
    tol, exit_time, dt = 0.05, 0.25, 0.05
    r = [0.01, 0.006, 0.04, 0.051, 0.04, 0.06, 0.06, 0.06, 0.06, 0.06, 0.06, 0.04]
    state, out = np.zeros(2), []
    for i, ri in enumerate(r):
        state = terminal_mode(state, i * dt, ri, tol, exit_time)
        out.append(int(state[0]))
    # enters below tol/8; excursions beyond tol (0.051, then 0.06 for 0.2 s) do not leave it; 0.25 s beyond it
    # does; once left it is not re-entered at 0.04
    assert out == [0, 1, 1, 1, 1, 1, 1, 1, 1, 0, 0, 0]
    assert ENTER_FRACTION == 0.125


def test_outside_the_tolerance_the_law_is_the_printed_one():
    law, printed = CircleStabilizer(), CircleStabilizer.as_printed()
    q0 = np.random.default_rng(1).uniform([-1, -1, -np.pi], [1, 1, np.pi], (200, 3))
    a, b = simulate(Unicycle(), law, q0, 3.0, 0.005), simulate(Unicycle(), printed, q0, 3.0, 0.005)
    far = np.hypot(b.states[..., 0], b.states[..., 1]) > law.terminal_tolerance
    before = np.cumprod(far, axis=0).astype(bool)  # until the run first comes within the tolerance
    np.testing.assert_array_equal(a.states[before], b.states[before])
    np.testing.assert_array_equal(a.inputs[before], b.inputs[before])


def test_noise_free_parking_stops_within_an_eighth_and_aligns_the_heading():
    law = CircleStabilizer()
    res = simulate(Unicycle(), law, [-0.05, 1.0, np.pi / 2], 20.0, 0.005)
    q = res.final()
    assert np.hypot(q[0], q[1]) < ENTER_FRACTION * law.terminal_tolerance
    assert abs(wrap_angle(q[2])) < 1e-9
    assert res.controller_states[-1, 0] == 1.0 and res.inputs[-1, 0] == 0.0  # parked: v = 0


def test_noise_at_the_goal_no_longer_turns_the_heading_1000_starts():
    """The default run's version of the slow 10,000-start study (same code, fewer starts)."""
    printed = noise_study(CircleStabilizer.as_printed(), 0.01, n_starts=1000)
    terminal = noise_study(CircleStabilizer(), 0.01, n_starts=1000)
    print(f"\nsigma 0.01, 1000 starts: printed heading p50 {printed.heading_p50:.3g} p99 {printed.heading_p99:.3g}; "
          f"terminal heading p50 {terminal.heading_p50:.3g} p99 {terminal.heading_p99:.3g}, position p99 "
          f"{terminal.position_p99:.3g}, converged {terminal.converged:.4f}")
    assert printed.heading_p50 > 0.5  # the failure the probe found: the heading is not regulated
    assert terminal.heading_p99 <= HEADING_GOAL and terminal.position_p99 <= 0.05 and terminal.converged == 1.0


@pytest.mark.slow
def test_noise_study_10000_starts_sigma_001():
    row = noise_study(CircleStabilizer(), 0.01, n_starts=10_000)
    print(f"\nsigma 0.01, 10,000 starts, terminal tolerance 0.05 m: heading error p50 {row.heading_p50:.3g} "
          f"p99 {row.heading_p99:.3g} max {row.heading_max:.3g} rad; position error p50 {row.position_p50:.3g} "
          f"p99 {row.position_p99:.3g} max {row.position_max:.3g} m; converged {100 * row.converged:.2f} %; "
          f"max toggles {row.max_toggles}")
    assert row.heading_p99 <= HEADING_GOAL
    assert row.position_p99 <= 0.05
    assert row.converged == 1.0


def test_the_path_follower_parks_at_its_last_point_under_noise():
    pts = [(-2.0, 0.0, 0.0), (-1.0, 0.0, 0.0), (0.0, 0.0, 0.0)]
    args = (pts, (0.5, 0.5), (0.02, 0.02))
    rng = np.random.default_rng(3)
    q0 = np.column_stack([rng.uniform(-2.6, -2.4, 50), rng.uniform(-0.1, 0.1, 50), rng.uniform(-0.2, 0.2, 50)])
    printed = simulate(Unicycle(), PathFollower(*args, terminal_tolerance=0.0), q0, 40.0, 0.005, noise=0.01, seed=2)
    terminal = simulate(Unicycle(), PathFollower(*args), q0, 40.0, 0.005, noise=0.01, seed=2)
    head_printed = np.abs(wrap_angle(printed.final()[:, 2]))
    head_terminal = np.abs(wrap_angle(terminal.final()[:, 2]))
    assert np.median(head_printed) > 0.2
    assert np.quantile(head_terminal, 0.99) <= HEADING_GOAL
    assert np.all(np.hypot(terminal.final()[:, 0], terminal.final()[:, 1]) <= 0.05)
    assert np.all(terminal.controller_states[-1, :, 5] == 1.0)
    assert PathFollower(*args).state_names[5:] == ("terminal", "t_inside")
