"""Controller blocks: the laws of :mod:`nonholo_ctrl.laws` as discrete-time python-control systems.

Every factory takes the sampling period ``dt``, a ``name`` (which also prefixes the block's parameters:
``"<name>.gamma"``) and optional ``inputs``/``outputs`` to rename the signals. Cart laws read ``x``, ``y``,
``theta`` and write ``v``, ``omega``, so they connect by name to :func:`nonholo_ctrl.blocks.unicycle`.
"""

from __future__ import annotations

from collections.abc import Sequence

import control as ct

from nonholo_ctrl.blocks._core import controller_block
from nonholo_ctrl.laws.baselines import PolarStabilizer, PometStabilizer
from nonholo_ctrl.laws.chained import ChainedStabilizer
from nonholo_ctrl.laws.circle import CircleStabilizer
from nonholo_ctrl.laws.path_follower import PathFollower
from nonholo_ctrl.laws.teel_murray_walsh import TeelMurrayWalsh
from nonholo_ctrl.laws.trailer import TrailerStabilizer

CART_MEASUREMENTS = ("x", "y", "theta")
CART_INPUTS = ("v", "omega")
CHAINED_INPUTS = ("u[0]", "u[1]")
TRAILER_INPUTS = ("v0", "omega")
CHAINED_LAW_STATES = ("k", "t_next")


def chained_signals(n: int) -> tuple[str, ...]:
    """Names x[0], ..., x[n-1] of the chained state (x_1..x_n of (6.10))."""
    return tuple(f"x[{i}]" for i in range(n))


def trailer_signals(n_trailers: int) -> tuple[str, ...]:
    """Names x, y, theta0, ..., theta<n> of the car-with-trailers configuration (5.1)."""
    return ("x", "y", *[f"theta{i}" for i in range(n_trailers + 1)])


def circle_stabilizer(dt: float = 0.005, gamma: float = 1.3, k: float = 4.6, goal=(0.0, 0.0, 0.0),
                      deadband: float = 1e-9, goal_inputs: bool = False, name: str = "circle",
                      inputs: Sequence[str] | None = None, outputs: Sequence[str] | None = None
                      ) -> ct.NonlinearIOSystem:
    """The circle law (3.22)-(3.23)/(4.10)-(4.11) as a static discrete block; parameters ``<name>.gamma``,
    ``<name>.k``, ``<name>.deadband``. With ``goal_inputs`` the goal comes in as x_goal, y_goal, theta_goal."""
    goal = (0.0, 0.0, 0.0) if goal_inputs else goal
    return controller_block(
        lambda gamma, k, deadband: CircleStabilizer(gamma, k, goal=goal, deadband=deadband),
        {"gamma": gamma, "k": k, "deadband": deadband}, name=name, dt=dt, measurement_names=CART_MEASUREMENTS,
        output_names=CART_INPUTS, goal_inputs=goal_inputs, inputs=inputs, outputs=outputs)


def pomet_stabilizer(dt: float = 0.005, lam: float = 40.0, a: float = 2.1, name: str = "pomet",
                     inputs: Sequence[str] | None = None, outputs: Sequence[str] | None = None
                     ) -> ct.NonlinearIOSystem:
    """Pomet's time-varying law of section 3.4.5 (origin goal); parameters ``<name>.lam``, ``<name>.a``."""
    return controller_block(PometStabilizer, {"lam": lam, "a": a}, name=name, dt=dt,
                            measurement_names=CART_MEASUREMENTS, output_names=CART_INPUTS, inputs=inputs,
                            outputs=outputs)


def polar_stabilizer(dt: float = 0.005, k_rho: float = 9.0, k_alpha: float = 15.0, k_beta: float = -3.0,
                     goal=(0.0, 0.0, 0.0), reverse: str = "flip", goal_inputs: bool = False, name: str = "polar",
                     inputs: Sequence[str] | None = None, outputs: Sequence[str] | None = None
                     ) -> ct.NonlinearIOSystem:
    """The polar-coordinate baseline law; parameters ``<name>.k_rho``, ``<name>.k_alpha``, ``<name>.k_beta``."""
    goal = (0.0, 0.0, 0.0) if goal_inputs else goal
    return controller_block(
        lambda k_rho, k_alpha, k_beta: PolarStabilizer(k_rho, k_alpha, k_beta, goal=goal, reverse=reverse),
        {"k_rho": k_rho, "k_alpha": k_alpha, "k_beta": k_beta}, name=name, dt=dt,
        measurement_names=CART_MEASUREMENTS, output_names=CART_INPUTS, goal_inputs=goal_inputs, inputs=inputs,
        outputs=outputs)


PATH_FOLLOWER_STATES = ("index", "t_switch", "t_start", "t_correction", "a_correction")


def path_follower(points, speeds, tolerances, dt: float = 0.005, gamma: float = 2.0, k: float = 2.0,
                  lam: float = 1.0, hold_time: float = 1.0, dwell=None, deadband: float = 1e-9,
                  name: str = "path_follower", inputs: Sequence[str] | None = None,
                  outputs: Sequence[str] | None = None) -> ct.NonlinearIOSystem:
    """The path follower of section 4.3; its states are the follower's ``xc`` (index I, switch time, start
    time, stop correction), so a run can be inspected or resumed. Parameters ``<name>.gamma``, ``<name>.k``,
    ``<name>.lam``, ``<name>.hold_time``. A zero initial state means "start at t = 0 towards p_1"."""
    return controller_block(
        lambda gamma, k, lam, hold_time: PathFollower(points, speeds, tolerances, gamma=gamma, k=k, lam=lam,
                                                      hold_time=hold_time, dwell=dwell, deadband=deadband),
        {"gamma": gamma, "k": k, "lam": lam, "hold_time": hold_time}, name=name, dt=dt,
        measurement_names=CART_MEASUREMENTS, output_names=CART_INPUTS, state_names=PATH_FOLLOWER_STATES,
        inputs=inputs, outputs=outputs)


def chained_stabilizer(n: int, dt: float = 0.05, lambdas: float = 1.0, K: float = 2.0, kappa: float = 3.0,
                       period: float = 2 * 3.141592653589793, name: str = "chained",
                       inputs: Sequence[str] | None = None, outputs: Sequence[str] | None = None
                       ) -> ct.NonlinearIOSystem:
    """The K-exponential chained law (6.32)-(6.33); states (k, t_next): the latched k of (6.57) and the next
    switching time. Inputs x[0..n-1], outputs u[0], u[1]; parameters ``<name>.lambdas`` (one value for all
    lambda_j), ``<name>.K``, ``<name>.kappa``."""
    return controller_block(
        lambda lambdas, K, kappa: ChainedStabilizer(n, lambdas=lambdas, K=K, kappa=kappa, period=period),
        {"lambdas": lambdas, "K": K, "kappa": kappa}, name=name, dt=dt, measurement_names=chained_signals(n),
        output_names=CHAINED_INPUTS, state_names=CHAINED_LAW_STATES, inputs=inputs, outputs=outputs)


def teel_murray_walsh(dt: float = 0.05, c1: float = 2.0, c2: float = 2.0, eps: float = 0.5,
                      name: str = "tmw", inputs: Sequence[str] | None = None,
                      outputs: Sequence[str] | None = None) -> ct.NonlinearIOSystem:
    """The smooth time-varying law (6.86)-(6.87) for the chained system of dimension 4."""
    return controller_block(TeelMurrayWalsh, {"c1": c1, "c2": c2, "eps": eps}, name=name, dt=dt,
                            measurement_names=chained_signals(4), output_names=CHAINED_INPUTS, inputs=inputs,
                            outputs=outputs)


def trailer_stabilizer(lengths, goal=(0.0, 0.0, 0.0), dt: float = 0.05, lambdas: float = 1.0, K: float = 2.0,
                       kappa: float = 3.0, period: float = 2 * 3.141592653589793, name: str = "trailer",
                       inputs: Sequence[str] | None = None, outputs: Sequence[str] | None = None
                       ) -> ct.NonlinearIOSystem:
    """Parks a car with len(lengths) trailers at ``goal`` (goal frame, chained form, chained law, inverse input
    map). Inputs x, y, theta0..theta<n>; outputs v0, omega (zero outside the validity domain); states (k, t_next).
    """
    n = len(lengths)
    return controller_block(
        lambda lambdas, K, kappa: TrailerStabilizer(lengths, goal=goal, lambdas=lambdas, K=K, kappa=kappa,
                                                    period=period),
        {"lambdas": lambdas, "K": K, "kappa": kappa}, name=name, dt=dt, measurement_names=trailer_signals(n),
        output_names=TRAILER_INPUTS, state_names=CHAINED_LAW_STATES, inputs=inputs, outputs=outputs)
