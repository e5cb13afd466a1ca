"""Shared data of the FMU tests: the export arguments of every tested FMU and the random states."""

import numpy as np

from nonholo_ctrl.geometry import arc_coordinates

#: export keywords per FMU (what the session fixture ``fmus`` compiles)
EXPORTS = {
    "circle": {"dt": 0.005, "goal": (0.3, -0.2, 0.7)},
    "polar": {"dt": 0.005, "goal": (0.3, -0.2, 0.7)},
    "pomet": {"dt": 0.01},
    "unicycle": {"dt": 0.005, "wheel_gains": (1.05, 0.95), "axle_half_length": 0.3},
}
CART_LAWS = ("circle", "polar", "pomet")
PLANTS = ("unicycle",)
VERSIONS = (2, 3)


def cart_states(goal, n: int = 10_000, seed: int = 0) -> np.ndarray:
    """n random configurations incl. x_e = 0, alpha = -pi, the goal itself and points 1e-15 from it."""
    rng = np.random.default_rng(seed)
    goal = np.asarray(goal, dtype=float)
    q = rng.uniform(-2.0, 2.0, (n, 3))
    q[:, 2] *= np.pi / 2
    c, s = np.cos(goal[2]), np.sin(goal[2])
    # x_e = 0 in the goal frame: q = goal + y_e (-s, c)
    ye = rng.uniform(-2, 2, 500)
    q[:500, 0], q[:500, 1] = goal[0] - s * ye, goal[1] + c * ye
    q[250:500, 1] = goal[1] + c * ye[250:] + 0.0
    # alpha = -pi exactly: theta = theta_d - pi (+ goal heading)
    th_d = arc_coordinates(q[500:1000], goal).theta_d
    q[500:1000, 2] = th_d + goal[2] - np.pi
    q[1000] = goal
    q[1001:1100] = goal + rng.choice([-1e-15, 0.0, 1e-15], (99, 3))
    q[1100:1200] = goal + rng.uniform(-1e-9, 1e-9, (100, 3))
    return q
