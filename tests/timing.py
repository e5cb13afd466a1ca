"""One setting for every timing-sensitive wait in the tests.

``NONHOLO_TEST_TIME_SCALE`` (default 1.0) multiplies every network wait and every staleness window the tests give
the bridge, the rover and the campaign runner, so a slow or loaded machine can run the suite as it is
(e.g. ``NONHOLO_TEST_TIME_SCALE=3 bash run.sh test``). The defaults are sized for a loaded 2-core CI machine.
No test asserts on wall time.
"""

from __future__ import annotations

import os


def time_scale() -> float:
    """The factor of ``NONHOLO_TEST_TIME_SCALE`` (a positive finite number; 1.0 when unset)."""
    text = os.environ.get("NONHOLO_TEST_TIME_SCALE", "1")
    try:
        value = float(text)
    except ValueError:
        raise ValueError(f"NONHOLO_TEST_TIME_SCALE must be a positive number, got {text!r}") from None
    if not (0 < value < 1e3):
        raise ValueError(f"NONHOLO_TEST_TIME_SCALE must be in (0, 1000), got {text!r}")
    return value


def scaled(seconds: float) -> float:
    """``seconds`` times the test time scale: use for every timeout and staleness window in a test."""
    return seconds * time_scale()
