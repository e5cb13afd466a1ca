"""Plant blocks: the models of :mod:`nonholo_ctrl.models` as discrete-time python-control systems."""

from __future__ import annotations

from collections.abc import Sequence

import control as ct

from nonholo_ctrl.blocks._core import plant_block
from nonholo_ctrl.blocks.controllers import CHAINED_INPUTS, TRAILER_INPUTS, chained_signals, trailer_signals
from nonholo_ctrl.models.car_trailers import CarTrailers
from nonholo_ctrl.models.chained import ChainedSystem
from nonholo_ctrl.models.unicycle import DynamicUnicycle, Unicycle


def unicycle(dt: float = 0.005, axle_half_length: float = 1.0, wheel_gains=(1.0, 1.0), method: str = "exact",
             name: str = "unicycle", inputs: Sequence[str] | None = None, outputs: Sequence[str] | None = None
             ) -> ct.NonlinearIOSystem:
    """The cart (3.1) with the exact zero-order-hold step; inputs v, omega; states and outputs x, y, theta.

    Parameters ``<name>.axle_half_length``, ``<name>.wheel_gain_1``, ``<name>.wheel_gain_2`` (section 3.4.3).
    """
    return plant_block(
        lambda axle_half_length, wheel_gain_1, wheel_gain_2: Unicycle(axle_half_length, (wheel_gain_1, wheel_gain_2)),
        {"axle_half_length": axle_half_length, "wheel_gain_1": wheel_gains[0], "wheel_gain_2": wheel_gains[1]},
        name=name, dt=dt, method=method, inputs=inputs, outputs=outputs)


def dynamic_unicycle(dt: float = 0.005, k1: float = 10.0, k2: float = 10.0, substeps: int = 1,
                     method: str = "exact", name: str = "dynamic_unicycle", inputs: Sequence[str] | None = None,
                     outputs: Sequence[str] | None = None) -> ct.NonlinearIOSystem:
    """The torque-input cart of section 3.4.4; inputs the desired v, omega; outputs x, y, theta.

    States x, y, theta, v_r, omega_r; parameters ``<name>.k1``, ``<name>.k2``.
    """
    return plant_block(lambda k1, k2: DynamicUnicycle(k1, k2, substeps), {"k1": k1, "k2": k2}, name=name, dt=dt,
                       method=method, inputs=inputs, outputs=outputs)


def chained_system(n: int, dt: float = 0.05, method: str = "exact", name: str = "chained_system",
                   inputs: Sequence[str] | None = None, outputs: Sequence[str] | None = None
                   ) -> ct.NonlinearIOSystem:
    """The chained system (6.10) of dimension n (exact hold step, or "euler"/"rk4"); inputs u[0], u[1];
    states and outputs x[0..n-1]."""
    names = chained_signals(n)
    return plant_block(lambda: ChainedSystem(n), {}, name=name, dt=dt, method=method,
                       inputs=inputs if inputs is not None else CHAINED_INPUTS,
                       outputs=outputs if outputs is not None else names, states=names)


def car_trailers(lengths, dt: float = 0.05, substeps: int = 1, method: str = "exact", name: str = "car_trailers",
                 inputs: Sequence[str] | None = None, outputs: Sequence[str] | None = None
                 ) -> ct.NonlinearIOSystem:
    """The car with len(lengths) trailers (5.1), RK4 with ``substeps`` pieces per sample; inputs v0, omega;
    states and outputs x, y, theta0..theta<n>."""
    names = trailer_signals(len(lengths))
    return plant_block(lambda: CarTrailers(lengths, substeps), {}, name=name, dt=dt, method=method,
                       inputs=inputs if inputs is not None else TRAILER_INPUTS,
                       outputs=outputs if outputs is not None else names, states=names)
