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
from nonholo_ctrl.laws.circle import CircleStabilizer
from nonholo_ctrl.laws.path_follower import PathFollower

CART_MEASUREMENTS = ("x", "y", "theta")
CART_INPUTS = ("v", "omega")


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
