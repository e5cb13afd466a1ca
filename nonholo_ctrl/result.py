"""The record of one closed-loop run (:func:`nonholo_ctrl.simulate.simulate`): sample times, states, inputs,
measurements, controller states and the run's information, with the arc coordinates (3.8)-(3.12) of the states."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from nonholo_ctrl.geometry import ArcCoordinates, arc_coordinates


@dataclass
class SimulationResult:
    """Samples of a closed-loop run (returned by :func:`simulate`).

    Index i runs over the M recorded samples; ``...`` in a shape stands for the batch shape of the initial states.

    Attributes
    ----------
    time : numpy.ndarray, shape (M,)
        Sample times, s.
    states : numpy.ndarray, shape (M, ..., n)
        Plant states at the sample times.
    inputs : numpy.ndarray, shape (M, ..., m)
        inputs[i] is held over [time[i], time[i+1]).
    measurements : numpy.ndarray, shape (M, ..., p)
        What the controller saw (noise included).
    controller_states : numpy.ndarray, shape (M, ..., n_c)
        The state xc_i the controller held when sample i arrived (before the switch that sample may trigger;
        inputs[i] is computed from the switched state, which is controller_states[i + 1]).
    references : numpy.ndarray, shape (M, ..., 3), or None
        The configuration the arc coordinates refer to (the controller's ``reference``, else the origin) when the
        plant is a cart; None otherwise.
    dt : float, default 0.0
        The step, s.
    info : dict
        ``method``, ``feedback`` and, for a law valid in a domain only, ``domain`` (a
        :class:`~nonholo_ctrl.analysis.DomainReport`).
    """

    time: np.ndarray
    states: np.ndarray
    inputs: np.ndarray
    measurements: np.ndarray
    controller_states: np.ndarray
    references: np.ndarray | None = None
    dt: float = 0.0
    info: dict = field(default_factory=dict)

    @cached_property
    def arc(self) -> ArcCoordinates:
        """(a, alpha, theta_d) of (3.8)-(3.12) at every sample, in the frame of ``references``."""
        if self.references is None:
            raise AttributeError("arc coordinates are defined for cart plants (states starting x, y, theta) only")
        return arc_coordinates(self.states[..., :3], self.references)

    @property
    def a(self) -> np.ndarray:
        """Arc length a(t) of (3.11), shape (M, *batch)."""
        return self.arc.a

    @property
    def alpha(self) -> np.ndarray:
        """Orientation error alpha(t) of (3.12), shape (M, *batch)."""
        return self.arc.alpha

    @property
    def theta_d(self) -> np.ndarray:
        """Desired orientation theta_d(t) of (3.8), shape (M, *batch)."""
        return self.arc.theta_d

    def final(self) -> np.ndarray:
        """The last recorded state.

        Returns
        -------
        numpy.ndarray
            ``states[-1]``, shape ``(*batch, n)``.
        """
        return self.states[-1]


