"""Controller blocks: thin aliases of :func:`~nonholo_ctrl.blocks.law_block` for each registered law.

Every factory takes the sampling period ``dt`` (default: the law's period in the registry), the law's
parameters as keywords, a ``name`` (default: the registry name, which also prefixes the block's parameters:
``"<name>.gamma"``) and optional ``inputs``/``outputs`` to rename the signals. Cart laws read ``x``, ``y``,
``theta`` and write ``v``, ``omega``; chained laws read ``x1..xn`` and write ``u1``, ``u2``; the trailer law reads
``x, y, theta0..theta<n>`` and writes ``v0``, ``omega``: they connect by name to the plant blocks.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import control as ct
import numpy.typing as npt

from nonholo_ctrl.blocks._core import law_block


def circle_stabilizer(dt: float | None = None, **kwargs: Any) -> ct.NonlinearIOSystem:
    """The circle law (3.22)-(3.23)/(4.10)-(4.11) as a static block (registry name ``circle``).

    With ``goal_inputs=True`` the goal comes in as x_goal, y_goal, theta_goal.

    Parameters
    ----------
    dt : float, optional
        Sampling period, s; default: the law's period in the registry.
    **kwargs
        The law's parameters and ``name``, ``inputs``, ``outputs`` as for
        :func:`~nonholo_ctrl.blocks.law_block`.

    Returns
    -------
    control.NonlinearIOSystem
        The discrete-time block.
    """
    return law_block("circle", dt, **kwargs)


def pomet_stabilizer(dt: float | None = None, **kwargs: Any) -> ct.NonlinearIOSystem:
    """Pomet's time-varying law of section 3.4.5 (registry name ``pomet``).

    Parameters
    ----------
    dt : float, optional
        Sampling period, s; default: the law's period in the registry.
    **kwargs
        The law's parameters and ``name``, ``inputs``, ``outputs`` as for
        :func:`~nonholo_ctrl.blocks.law_block`.

    Returns
    -------
    control.NonlinearIOSystem
        The discrete-time block.
    """
    return law_block("pomet", dt, **kwargs)


def polar_stabilizer(dt: float | None = None, **kwargs: Any) -> ct.NonlinearIOSystem:
    """The polar-coordinate baseline law (registry name ``polar``).

    Parameters
    ----------
    dt : float, optional
        Sampling period, s; default: the law's period in the registry.
    **kwargs
        The law's parameters and ``name``, ``inputs``, ``outputs`` as for
        :func:`~nonholo_ctrl.blocks.law_block`.

    Returns
    -------
    control.NonlinearIOSystem
        The discrete-time block.
    """
    return law_block("polar", dt, **kwargs)


def path_follower(points: npt.ArrayLike, speeds: npt.ArrayLike, tolerances: npt.ArrayLike, dt: float | None = None,
                  **kwargs: Any) -> ct.NonlinearIOSystem:
    """The path follower of section 4.3 (registry name ``path_follower``).

    Its states are the follower's ``xc`` (index I, switch time, start time, stop correction), so a run can be
    inspected or resumed. A zero initial state means "start at t = 0 towards p_1".

    Parameters
    ----------
    points : array_like, shape (n, 3)
        The configurations p_1..p_n.
    speeds : array_like, shape (n - 1,)
        The speeds v_1..v_{n-1}, m/s.
    tolerances : array_like, shape (n - 1,)
        The switching tolerances eps_1..eps_{n-1}, m.
    dt : float, optional
        Sampling period, s; default: the law's period in the registry.
    **kwargs
        The law's parameters and ``name``, ``inputs``, ``outputs`` as for
        :func:`~nonholo_ctrl.blocks.law_block`.

    Returns
    -------
    control.NonlinearIOSystem
        The discrete-time block.
    """
    return law_block("path_follower", dt, points=points, speeds=speeds, tolerances=tolerances, **kwargs)


def chained_stabilizer(n: int, dt: float | None = None, **kwargs: Any) -> ct.NonlinearIOSystem:
    """The K-exponential chained law (6.32)-(6.33) of dimension n (registry name ``chained``).

    States (k, t_next): the latched k of (6.57) and the next switching time.

    Parameters
    ----------
    n : int
        The chained dimension; >= 2.
    dt : float, optional
        Sampling period, s; default: the law's period in the registry.
    **kwargs
        The law's parameters and ``name``, ``inputs``, ``outputs`` as for
        :func:`~nonholo_ctrl.blocks.law_block`.

    Returns
    -------
    control.NonlinearIOSystem
        The discrete-time block.
    """
    return law_block("chained", dt, n=n, **kwargs)


def teel_murray_walsh(dt: float | None = None, **kwargs: Any) -> ct.NonlinearIOSystem:
    """The smooth time-varying law (6.86)-(6.87) for the chained system of dimension 4 (``teel_murray_walsh``).

    Parameters
    ----------
    dt : float, optional
        Sampling period, s; default: the law's period in the registry.
    **kwargs
        The law's parameters and ``name``, ``inputs``, ``outputs`` as for
        :func:`~nonholo_ctrl.blocks.law_block`.

    Returns
    -------
    control.NonlinearIOSystem
        The discrete-time block.
    """
    return law_block("teel_murray_walsh", dt, **kwargs)


def trailer_stabilizer(lengths: Sequence[float], dt: float | None = None, **kwargs: Any) -> ct.NonlinearIOSystem:
    """Parks a car with len(lengths) trailers at ``goal`` (registry name ``trailer``).

    Goal frame, chained form, chained law, inverse input map; outputs v0, omega (zero outside the validity
    domain); states (k, t_next).

    Parameters
    ----------
    lengths : sequence of float
        Trailer lengths d_1..d_n, m.
    dt : float, optional
        Sampling period, s; default: the law's period in the registry.
    **kwargs
        The law's parameters and ``name``, ``inputs``, ``outputs`` as for
        :func:`~nonholo_ctrl.blocks.law_block`.

    Returns
    -------
    control.NonlinearIOSystem
        The discrete-time block.
    """
    return law_block("trailer", dt, lengths=lengths, **kwargs)
