"""Plant blocks: thin aliases of :func:`~nonholo_ctrl.blocks.plant_block` for each registered plant.

Each takes the sampling period ``dt``, ``method`` ("exact": the model's own step; "euler", "rk4"), the model's
parameters as keywords, a ``name`` and optional ``inputs``/``outputs``/``states`` to rename the signals.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import control as ct

from nonholo_ctrl.blocks._core import plant_block


def unicycle(dt: float, method: str = "exact", **kwargs: Any) -> ct.NonlinearIOSystem:
    """The cart (3.1) (registry name ``unicycle``).

    Inputs v, omega; states and outputs x, y, theta; parameters ``<name>.axle_half_length`` and
    ``<name>.wheel_gains`` (section 3.4.3).

    Parameters
    ----------
    dt : float
        Step and sampling period, s.
    method : {"exact", "euler", "rk4"}, default "exact"
        "exact": the model's own step; "euler", "rk4" integrate its ``f`` with the input held.
    **kwargs
        The model's parameters and ``name``, ``inputs``, ``outputs``, ``states`` as for
        :func:`~nonholo_ctrl.blocks.plant_block`.

    Returns
    -------
    control.NonlinearIOSystem
        The discrete-time block.
    """
    return plant_block("unicycle", dt, method, **kwargs)


def dynamic_unicycle(dt: float, method: str = "exact", **kwargs: Any) -> ct.NonlinearIOSystem:
    """The torque-input cart of section 3.4.4 (``dynamic_unicycle``).

    Inputs the desired v, omega; outputs x, y, theta; states x, y, theta, v_r, omega_r; parameters
    ``<name>.k1``, ``<name>.k2``.

    Parameters
    ----------
    dt : float
        Step and sampling period, s.
    method : {"exact", "euler", "rk4"}, default "exact"
        "exact": the model's own step; "euler", "rk4" integrate its ``f`` with the input held.
    **kwargs
        The model's parameters and ``name``, ``inputs``, ``outputs``, ``states`` as for
        :func:`~nonholo_ctrl.blocks.plant_block`.

    Returns
    -------
    control.NonlinearIOSystem
        The discrete-time block.
    """
    return plant_block("dynamic_unicycle", dt, method, **kwargs)


def chained_system(n: int, dt: float, method: str = "exact", **kwargs: Any) -> ct.NonlinearIOSystem:
    """The chained system (6.10) of dimension n (``chained_system``); inputs u1, u2; states and outputs x1..xn.

    Parameters
    ----------
    n : int
        The dimension; >= 2.
    dt : float
        Step and sampling period, s.
    method : {"exact", "euler", "rk4"}, default "exact"
        "exact": the model's own step; "euler", "rk4" integrate its ``f`` with the input held.
    **kwargs
        The model's parameters and ``name``, ``inputs``, ``outputs``, ``states`` as for
        :func:`~nonholo_ctrl.blocks.plant_block`.

    Returns
    -------
    control.NonlinearIOSystem
        The discrete-time block.
    """
    return plant_block("chained_system", dt, method, n=n, **kwargs)


def car_trailers(lengths: Sequence[float], dt: float, method: str = "exact", **kwargs: Any) -> ct.NonlinearIOSystem:
    """The car with len(lengths) trailers (5.1), RK4 with ``substeps`` pieces per sample (``car_trailers``).

    Inputs v0, omega; states and outputs x, y, theta0..theta<n>.

    Parameters
    ----------
    lengths : sequence of float
        Trailer lengths d_1..d_n, m.
    dt : float
        Step and sampling period, s.
    method : {"exact", "euler", "rk4"}, default "exact"
        "exact": the model's own step; "euler", "rk4" integrate its ``f`` with the input held.
    **kwargs
        The model's parameters and ``name``, ``inputs``, ``outputs``, ``states`` as for
        :func:`~nonholo_ctrl.blocks.plant_block`.

    Returns
    -------
    control.NonlinearIOSystem
        The discrete-time block.
    """
    return plant_block("car_trailers", dt, method, lengths=lengths, **kwargs)
