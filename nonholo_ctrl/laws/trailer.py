"""Parking a car with n trailers: goal frame (4.2), chained form (Theorem 5.1), chained law (6.32)-(6.33), G^-1."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from nonholo_ctrl import chained_form
from nonholo_ctrl._validation import as_finite_array
from nonholo_ctrl.geometry import to_goal_frame, wrap_angle
from nonholo_ctrl.laws.chained import ChainedStabilizer
from nonholo_ctrl.models.car_trailers import CarTrailers


class TrailerStabilizer:
    """Stabilises a car with n = len(lengths) trailers (5.1) at ``goal`` = (x, y, theta): the rear trailer's axle at
    (x, y) and every unit heading theta.

    The measured q = (x, y, theta_0..theta_n) is taken to the goal frame (4.2) (angles relative to theta, wrapped),
    mapped to chained coordinates xi = F(z) (5.13)-(5.19), fed to ``ChainedStabilizer(n + 3, **chained_gains)``,
    and its (u1, u2) mapped back by nu = G^-1(z) u (5.22)-(5.23). The controller state is that of the chained law.
    The law holds only in the validity domain (cos(theta_{i-1} - theta_i) > 0, cos(theta_n - theta) > 0):
    ``initial_state`` refuses a start outside it; a sample outside it during a run gets nu = 0 (the car stops)
    and are flagged afterwards by :func:`domain_report` / :func:`flag_domain` on the run's result.
    """

    n_states = 2
    n_inputs = 2

    def __init__(self, lengths, goal=(0.0, 0.0, 0.0), **chained_gains):
        self.lengths = chained_form.check_lengths(lengths)
        self.n = len(self.lengths)
        self.n_measurements = self.n + 3
        goal = as_finite_array(goal, "goal")
        if goal.shape != (3,):
            raise ValueError(f"goal must be (x, y, theta), got {goal.tolist()!r}")
        self.goal = goal
        self.chained = ChainedStabilizer(self.n + 3, **chained_gains)
        self.plant = CarTrailers(self.lengths)

    def goal_frame(self, q) -> np.ndarray:
        """q in the goal frame: (x_e, y_e) of (4.2) and theta_i - theta_goal wrapped to [-pi, pi)."""
        q = np.asarray(q, dtype=float)
        pos = to_goal_frame(np.concatenate([q[..., :2], q[..., 2:3]], axis=-1), self.goal)[..., :2]
        return np.concatenate([pos, wrap_angle(q[..., 2:] - self.goal[2])], axis=-1)

    def domain_margin(self, q) -> np.ndarray:
        """Margin of the validity domain of Theorem 5.1 in the goal frame (> 0 inside)."""
        return chained_form.domain_margin(self.goal_frame(q), self.n)

    def _safe(self, q) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        q_e = self.goal_frame(q)
        inside = chained_form.domain_margin(q_e, self.n) > 0.0
        q_safe = np.where(inside[..., None], q_e, 0.0)
        return q_safe, chained_form.to_chained(q_safe, self.lengths), inside

    def initial_state(self, q0) -> np.ndarray:
        """Chained-law state for the start q0; ValueError (with the margin) if q0 is outside the domain."""
        q0 = as_finite_array(q0, "q0", last_dim=self.n + 3)
        margin = self.domain_margin(q0)
        if np.any(margin <= 0.0):
            raise ValueError(
                f"q0 is outside the validity domain of the chained form (in the goal frame): domain margin "
                f"{float(np.min(margin)):.6g} <= 0"
            )
        return self.chained.initial_state(chained_form.to_chained(self.goal_frame(q0), self.lengths))

    def output(self, t: float, xc, q) -> np.ndarray:
        """(v_0, omega) = G^-1(z) u with u the chained law at xi = F(z); zero outside the domain."""
        q_safe, xi, inside = self._safe(q)
        u = self.chained.output(t, xc, xi)
        nu = chained_form.inputs_from_chained(q_safe, u, self.lengths)
        return np.where(inside[..., None], nu, 0.0)

    def update(self, t: float, xc, q) -> np.ndarray:
        """The chained law's state after the sample (t, q)."""
        return self.chained.update(t, xc, self._safe(q)[1])


class DomainReport(NamedTuple):
    """Validity-domain check of a run: ``margin`` and ``outside`` have shape (M, *batch)."""

    margin: np.ndarray
    outside: np.ndarray
    left_domain: bool
    min_margin: float
    first_exit_time: float | None


def domain_report(result, stabilizer: TrailerStabilizer) -> DomainReport:
    """Flag every recorded sample of ``result`` (a SimulationResult) outside the validity domain of ``stabilizer``."""
    margin = stabilizer.domain_margin(result.states)
    outside = margin <= 0.0
    idx = np.flatnonzero(outside.reshape(len(margin), -1).any(axis=1))
    first = float(result.time[idx[0]]) if idx.size else None
    return DomainReport(margin, outside, bool(idx.size), float(np.min(margin)), first)


def flag_domain(result, stabilizer: TrailerStabilizer):
    """Attach :func:`domain_report` to a :class:`~nonholo_ctrl.simulate.SimulationResult` as
    ``result.info["domain"]`` and return the result."""
    result.info["domain"] = domain_report(result, stabilizer)
    return result
