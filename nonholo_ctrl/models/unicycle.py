"""The differential-drive cart: kinematics (3.1), wheel map (3.3), wheel-gain error, torque extension (3.4)."""

from __future__ import annotations

import numpy as np

from nonholo_ctrl._validation import as_finite_array, positive
from nonholo_ctrl.models.integrators import rk4_step


class Unicycle:
    """Kinematic cart (3.1): q = (x, y, theta), u = (v, omega).

    ``axle_half_length`` is c_r of (3.1)-(3.3). ``wheel_gains`` = (lambda_1, lambda_2) model unbalanced wheels
    (section 3.4.3): the applied input is M Lambda M^-1 times the computed input, M the wheel map of (3.3).
    """

    n_states = 3
    n_inputs = 2
    state_names = ("x", "y", "theta")
    input_names = ("v", "omega")

    def __init__(self, axle_half_length: float = 1.0, wheel_gains=(1.0, 1.0)):
        self.axle_half_length = positive(axle_half_length, "axle_half_length")
        gains = as_finite_array(wheel_gains, "wheel_gains")
        if gains.shape != (2,) or np.any(gains <= 0.0):
            raise ValueError(f"wheel_gains must be two positive numbers, got {wheel_gains!r}")
        self.wheel_gains = (float(gains[0]), float(gains[1]))
        c = self.axle_half_length
        self.wheel_map = np.array([[0.5, 0.5], [0.5 / c, -0.5 / c]])
        self.input_error = self.wheel_map @ np.diag(gains) @ np.linalg.inv(self.wheel_map)

    def to_wheels(self, u) -> np.ndarray:
        """Wheel speeds (v_1, v_2) = M^-1 (v, omega), the inverse of (3.3)."""
        u = np.asarray(u, dtype=float)
        c = self.axle_half_length
        v, w = u[..., 0], u[..., 1]
        return np.stack([v + c * w, v - c * w], axis=-1)

    def from_wheels(self, wheels) -> np.ndarray:
        """(v, omega) = M (v_1, v_2) of (3.3)."""
        wheels = np.asarray(wheels, dtype=float)
        return wheels @ self.wheel_map.T

    def applied_input(self, u) -> np.ndarray:
        """The input the cart really receives: M Lambda M^-1 u (identity for balanced wheels)."""
        return np.asarray(u, dtype=float) @ self.input_error.T

    def output(self, q) -> np.ndarray:
        """Measured configuration (the whole state)."""
        return q

    def f(self, t: float, q, u) -> np.ndarray:
        """Right-hand side of (3.1) with the applied input."""
        q = np.asarray(q, dtype=float)
        ua = self.applied_input(u)
        v, w = ua[..., 0], ua[..., 1]
        th = q[..., 2]
        return np.stack([np.cos(th) * v, np.sin(th) * v, w], axis=-1)

    def step(self, t: float, q, u, dt: float) -> np.ndarray:
        """Exact zero-order-hold solution of (3.1) for (v, omega) constant over dt (accurate as omega -> 0).

        x+ = x + v dt sinc(omega dt / 2) cos(theta + omega dt / 2), likewise y with sin, theta+ = theta + omega dt.
        """
        q = np.asarray(q, dtype=float)
        ua = self.applied_input(u)
        v, w = ua[..., 0], ua[..., 1]
        half = 0.5 * w * dt
        chord = v * dt * np.sinc(half / np.pi)
        mid = q[..., 2] + half
        return np.stack(
            [q[..., 0] + chord * np.cos(mid), q[..., 1] + chord * np.sin(mid), q[..., 2] + w * dt], axis=-1
        )


class DynamicUnicycle:
    """Torque-input cart of section 3.4.4 with the velocity loop (3.46)-(3.47).

    State (x, y, theta, v_r, omega_r); input the desired (v, omega) of a kinematic law; the plant applies
    u_1 = -k1 (v_r - v), u_2 = -k2 (omega_r - omega). The controller measures (x, y, theta).
    """

    n_states = 5
    n_inputs = 2
    state_names = ("x", "y", "theta", "v_r", "omega_r")
    input_names = ("v", "omega")

    def __init__(self, k1: float = 10.0, k2: float = 10.0, substeps: int = 1):
        self.k1 = positive(k1, "k1")
        self.k2 = positive(k2, "k2")
        if int(substeps) != substeps or substeps < 1:
            raise ValueError(f"substeps must be a positive integer, got {substeps!r}")
        self.substeps = int(substeps)

    def output(self, q) -> np.ndarray:
        """Measured configuration (x, y, theta)."""
        return q[..., :3]

    def torques(self, q, u) -> np.ndarray:
        """(u_1, u_2) of (3.46)-(3.47)."""
        q = np.asarray(q, dtype=float)
        u = np.asarray(u, dtype=float)
        return np.stack([-self.k1 * (q[..., 3] - u[..., 0]), -self.k2 * (q[..., 4] - u[..., 1])], axis=-1)

    def f(self, t: float, q, u) -> np.ndarray:
        """Right-hand side of the dynamic extension of section 3.4.4."""
        q = np.asarray(q, dtype=float)
        tau = self.torques(q, u)
        th = q[..., 2]
        return np.stack(
            [np.cos(th) * q[..., 3], np.sin(th) * q[..., 3], q[..., 4], tau[..., 0], tau[..., 1]], axis=-1
        )

    def step(self, t: float, q, u, dt: float) -> np.ndarray:
        """RK4 over dt in ``substeps`` pieces (no closed form exists)."""
        return rk4_step(self.f, t, np.asarray(q, dtype=float), np.asarray(u, dtype=float), dt, self.substeps)
