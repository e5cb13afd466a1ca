"""The bridge benchmark's matching of setpoints to poses (``nonholo-ctrl bench bridge``), on synthetic times."""

from __future__ import annotations

import numpy as np
import pytest

from nonholo_ctrl.bench.bridge import PoseSource


def test_each_pose_is_answered_by_the_first_setpoint_before_the_next_pose():
    source = PoseSource(50.0)
    try:
        source.pose_times = [0.00, 0.02, 0.04, 0.06, 0.08]
        # pose 0 answered at +1 ms (and again, ignored), pose 1 unanswered, pose 2 at +5 ms, pose 3 at +19 ms
        source.replies = [0.001, 0.002, 0.045, 0.079]
        latency, poses = source.latencies()
    finally:
        source.close()
    assert poses == 4  # the poses up to the last reply
    assert latency == pytest.approx(np.array([0.001, 0.005, 0.019]))


def test_no_reply_means_no_latency():
    source = PoseSource(200.0)
    try:
        source.pose_times = [0.0, 0.005, 0.01]
        latency, poses = source.latencies()
    finally:
        source.close()
    assert latency.size == 0 and poses == 0
