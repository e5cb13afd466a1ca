"""Shared data of the FMU tests: the export arguments of every tested FMU and the random states."""

import numpy as np

from nonholo_ctrl.geometry import arc_coordinates


def _reeds_shepp():
    from nonholo_ctrl.paths import reeds_shepp

    path = reeds_shepp(start=(0, 0, 0), goal=(0, 1, 0), turning_radius=1.0, speed=0.5, tolerance=0.001)
    return {"points": path.points, "speeds": path.speeds, "tolerances": path.tolerances, "dwell": path.dwell}


#: export keywords per FMU (what the session fixture ``fmus`` compiles)
EXPORTS = {
    "circle": {"dt": 0.005, "goal": (0.3, -0.2, 0.7)},
    "polar": {"dt": 0.005, "goal": (0.3, -0.2, 0.7)},
    "pomet": {"dt": 0.01},
    "path_follower": {"dt": 0.01, **_reeds_shepp()},
    "chained": {"dt": 0.05, "n": 4},
    "trailer": {"dt": 0.05, "lengths": (1.0,), "goal": (0.5, -0.3, 0.2)},
    "teel_murray_walsh": {"dt": 0.05},
    "unicycle": {"dt": 0.005, "wheel_gains": (1.05, 0.95), "axle_half_length": 0.3},
    "dynamic_unicycle": {"dt": 0.01, "k1": 8.0, "substeps": 3},
    "car_trailers": {"dt": 0.05, "lengths": (1.0, 0.8), "substeps": 2},
    "chained_system": {"dt": 0.05, "n": 5},
}


def _corridor():
    from nonholo_ctrl.experiments import chapter4

    return {"dt": chapter4.DT, "points": chapter4.CORRIDOR, "speeds": chapter4.CORRIDOR_SPEEDS,
            "tolerances": chapter4.CORRIDOR_TOLERANCES, "terminal_tolerance": 0.0}


#: other exports of a model: variant name -> (model, export keywords) (the co-simulation tests' loops)
VARIANTS = {
    "corridor": ("path_follower", _corridor()),
    "unicycle_nominal": ("unicycle", {"dt": 0.005}),
    "chained_system4": ("chained_system", {"dt": 0.05, "n": 4}),
    "trailer2": ("trailer", {"dt": 0.05, "lengths": (1.0, 0.8)}),
    "circle_slow": ("circle", {"dt": 0.05, "goal": (0.3, -0.2, 0.7)}),
    "circle_printed": ("circle", {"dt": 0.005, "goal": (0.3, -0.2, 0.7), "terminal_tolerance": 0.0}),
    # f of (6.11) given as an expression in t (P1-P4 with period 2 pi; beta = 4 / (3 pi))
    "chained_f": ("chained", {"dt": 0.05, "n": 4, "f": "sin(t/2)**4"}),
    "trailer_f": ("trailer", {"dt": 0.05, "lengths": (1.0,), "goal": (0.5, -0.3, 0.2), "f": "sin(t/2)**4"}),
    # an f calling tanh and sqrt (libm in C, math in Python), P1-P4 with period 2 pi
    "chained_f_libm": ("chained", {"dt": 0.05, "n": 4, "f": "(tanh(2*sin(t/2)**2)/tanh(2) + "
                                                           "(sqrt(1 + sin(t/2)**2) - 1)/(sqrt(2) - 1))/2"}),
}
CART_LAWS = ("circle", "polar", "pomet", "path_follower")
CHAINED_LAWS = ("chained", "trailer", "teel_murray_walsh")
LAWS = CART_LAWS + CHAINED_LAWS
PLANTS = ("unicycle", "dynamic_unicycle", "car_trailers", "chained_system")
VERSIONS = (2, 3)


def python_model(name):
    """The Python law or plant the FMU ``name`` was exported from."""
    from nonholo_ctrl import registry

    specs = registry.LAWS if name in registry.LAWS else registry.PLANTS
    return specs[name].build(**{k: v for k, v in EXPORTS[name].items() if k != "dt"})


def fmu_inputs(obj) -> tuple[str, ...]:
    """What the FMU of a law or plant instance reads: a law's measurements, a plant's inputs."""
    return tuple(obj.measurement_names if hasattr(obj, "measurement_names") else obj.input_names)


def fmu_outputs(obj) -> tuple[str, ...]:
    """What the FMU of a law or plant instance writes: a law's commands, a plant's outputs."""
    return tuple(obj.command_names if hasattr(obj, "command_names") else obj.output_names)


def chained_states(n: int, n_samples: int = 10_000, seed: int = 0) -> np.ndarray:
    """Random chained states in [-1, 1]^n plus 0, 1e-15 and tiny z (k near 0 and the k = 0 branch)."""
    rng = np.random.default_rng(seed)
    q = rng.uniform(-1, 1, (n_samples, n))
    q[0] = 0.0
    q[1:100] = rng.choice([-1e-15, 0.0, 1e-15], (99, n))
    q[100:200, 1:] *= 1e-6
    q[200:300, 0] = 0.0
    return q


def trailer_states(n_trailers: int, goal, n_samples: int = 10_000, seed: int = 0) -> np.ndarray:
    """Random car-with-trailers configurations near the goal, incl. the goal, 1e-15 from it, outside the domain."""
    rng = np.random.default_rng(seed)
    goal = np.asarray(goal, dtype=float)
    q = np.empty((n_samples, n_trailers + 3))
    q[:, :2] = goal[:2] + rng.uniform(-1, 1, (n_samples, 2))
    q[:, 2:] = goal[2] + rng.uniform(-0.6, 0.6, (n_samples, n_trailers + 1))
    q[0] = np.concatenate([goal[:2], np.full(n_trailers + 1, goal[2])])
    q[1:100] = q[0] + rng.choice([-1e-15, 0.0, 1e-15], (99, n_trailers + 3))
    q[100:200, 2:] = goal[2]
    q[100:200, 2] = goal[2] + rng.uniform(1.7, 2.5, 100)  # theta0 - theta1 > pi/2: outside, nu = 0
    # inside the domain but at or below the margin guard (margin 0.01..0.1): nu = 0
    q[200:300, 2:] = goal[2]
    q[200:300, 2] = goal[2] + rng.choice([-1, 1], 100) * np.arccos(rng.uniform(0.01, 0.1, 100))
    # far from the goal with a large hitch angle: the speed / turn-rate bound is active
    q[300:400, :2] = goal[:2] + rng.uniform(-4, 4, (100, 2))
    q[300:400, 2:] = goal[2]
    q[300:400, 2] = goal[2] + rng.choice([-1, 1], 100) * rng.uniform(1.2, 1.4, 100)
    return q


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
    # alpha = -pi where atan2 is exact in every implementation: on the goal's x_e axis with theta_e = -pi, and
    # on its y_e axis (theta_d = -pi) with theta_e = 0
    xe = rng.uniform(0.1, 2, 50)
    q[950:1000] = np.stack([goal[0] + c * xe, goal[1] + s * xe, np.full(50, goal[2] - np.pi)], axis=-1)
    q[900:950] = np.stack([goal[0] - s * ye[:50], goal[1] + c * ye[:50], np.full(50, goal[2])], axis=-1)
    q[1000] = goal
    q[1001:1100] = goal + rng.choice([-1e-15, 0.0, 1e-15], (99, 3))
    q[1100:1200] = goal + rng.uniform(-1e-9, 1e-9, (100, 3))
    return q
