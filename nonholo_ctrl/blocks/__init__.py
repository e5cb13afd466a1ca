"""python-control blocks: every registered law and plant as a discrete-time ``NonlinearIOSystem`` with named signals.

``fmu(path, dt)`` wraps any Co-Simulation FMU (ours or a third party's) as such a block.
``law_block(name, dt, **params)`` and ``plant_block(name, dt, method, **params)`` build any entry of
:mod:`nonholo_ctrl.registry`; the named factories (``circle_stabilizer``, ``unicycle``, ...) are aliases.

Parameters live under block-prefixed keys ("<name>.<parameter>") because python-control merges the
parameters of all subsystems of an interconnection into one namespace. Output functions are pure and finite
for any input (python-control first evaluates them with every interconnection input at zero). python-control
refuses to connect systems with different sampling periods: build all blocks with the fastest period and use
:func:`rate_transition` for slower controllers.

One block per thread: python-control stores the parameters of the simulation in progress on the system object
(``input_output_response(sys, ..., params=...)`` sets them on ``sys`` and its subsystems), so two threads that
simulate the same block or diagram at the same time overwrite each other's parameters. Call the factory once per
thread (or process) instead of sharing a block.
"""

from nonholo_ctrl.blocks._core import law_block, plant_block
from nonholo_ctrl.blocks.conditioning import measurement_noise, rate_transition, saturation, wheel_gain_error
from nonholo_ctrl.blocks.controllers import (
    chained_stabilizer,
    circle_stabilizer,
    path_follower,
    polar_stabilizer,
    pomet_stabilizer,
    teel_murray_walsh,
    trailer_stabilizer,
)
from nonholo_ctrl.blocks.expression import expression
from nonholo_ctrl.blocks.fmu import fmu
from nonholo_ctrl.blocks.plants import car_trailers, chained_system, dynamic_unicycle, unicycle
from nonholo_ctrl.blocks.rate_limiter import rate_limiter

__all__ = [
    "car_trailers",
    "chained_stabilizer",
    "chained_system",
    "circle_stabilizer",
    "dynamic_unicycle",
    "expression",
    "fmu",
    "law_block",
    "measurement_noise",
    "path_follower",
    "plant_block",
    "polar_stabilizer",
    "pomet_stabilizer",
    "rate_limiter",
    "rate_transition",
    "saturation",
    "teel_murray_walsh",
    "trailer_stabilizer",
    "unicycle",
    "wheel_gain_error",
]
