"""The differential-drive cart: kinematics (3.1), wheel map (3.3), wheel-gain error, torque extension (3.4)."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from nonholo_ctrl import signals
from nonholo_ctrl._validation import as_finite_array
from nonholo_ctrl.description import STRUCTURAL, CModel, Constant, Defaults, PlantSpec, names, param_table
from nonholo_ctrl.description import Param as P
from nonholo_ctrl.models.integrators import rk4_step

PARAMS = param_table(
    P("axle_half_length", 1.0, "m", "half the distance between the wheels, c_r of (3.1)-(3.3)", bounds=(0, None)),
    P("wheel_gains", (1.0, 1.0), "", "wheel gains (lambda_1, lambda_2) of the model error of 3.4.3",
      bounds=(0, None), shape=(2,)),
)
DYNAMIC_PARAMS = param_table(
    P("k1", 10.0, "1/s", "velocity-loop gain k_1 of (3.46)", bounds=(0, None)),
    P("k2", 10.0, "1/s", "turning-rate-loop gain k_2 of (3.47)", bounds=(0, None)),
    P("substeps", 1, "", "RK4 pieces per step", kind=STRUCTURAL, bounds=(1, None), closed=True, integer=True),
)
D = Defaults(PARAMS)
DD = Defaults(DYNAMIC_PARAMS)


class _Cart:
    """What both carts share: the measured configuration (x, y, theta) and the input (v, omega)."""

    n_inputs = 2
    n_states: int  # set by each cart
    input_names = names(signals.CART_COMMAND)
    output_names = names(signals.CART_STATE)

    def output(self, q) -> np.ndarray:
        """Measured configuration (x, y, theta)."""
        return q[..., :3]

    def validate_state(self, q, name: str = "q") -> np.ndarray:
        """q as a finite array of shape (..., n_states)."""
        return as_finite_array(q, name, last_dim=self.n_states)


class Unicycle(_Cart):
    """Kinematic cart (3.1): q = (x, y, theta), u = (v, omega).

    ``wheel_gains`` = (lambda_1, lambda_2) model unbalanced wheels (section 3.4.3): the applied input is
    M Lambda M^-1 times the computed input, M the wheel map of (3.3).

    Parameters
    ----------
    axle_half_length : float, default 1.0
        c_r of (3.1)-(3.3): half the distance between the wheels, m; > 0.
    wheel_gains : tuple of 2 float, default (1.0, 1.0)
        Wheel gains (lambda_1, lambda_2) of the model error of 3.4.3; both > 0.

    Raises
    ------
    ValueError
        If ``axle_half_length`` is not positive or ``wheel_gains`` is not two positive numbers.
    """

    n_states = 3
    state_names = names(signals.CART_STATE)

    def __init__(self, axle_half_length: float = D.axle_half_length, wheel_gains: npt.ArrayLike = D.wheel_gains):
        self.axle_half_length = PARAMS["axle_half_length"].check(axle_half_length)
        gains = as_finite_array(wheel_gains, "wheel_gains")
        if gains.shape != (2,) or np.any(gains <= 0.0):
            raise ValueError(f"wheel_gains must be two positive numbers, got {wheel_gains!r}")
        self.wheel_gains = (float(gains[0]), float(gains[1]))
        c = self.axle_half_length
        self.wheel_map = np.array([[0.5, 0.5], [0.5 / c, -0.5 / c]])
        self.input_error = self.wheel_map @ np.diag(gains) @ np.linalg.inv(self.wheel_map)

    def to_wheels(self, u: np.ndarray) -> np.ndarray:
        """Wheel speeds (v_1, v_2) = M^-1 (v, omega), the inverse of (3.3)."""
        u = np.asarray(u, dtype=float)
        c = self.axle_half_length
        v, w = u[..., 0], u[..., 1]
        return np.stack([v + c * w, v - c * w], axis=-1)

    def from_wheels(self, wheels: np.ndarray) -> np.ndarray:
        """(v, omega) = M (v_1, v_2) of (3.3)."""
        wheels = np.asarray(wheels, dtype=float)
        return wheels @ self.wheel_map.T

    def applied_input(self, u: np.ndarray) -> np.ndarray:
        """The input the cart really receives: M Lambda M^-1 u (identity for balanced wheels)."""
        return np.asarray(u, dtype=float) @ self.input_error.T

    def f(self, t: float, q: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Right-hand side of (3.1) with the applied input."""
        q = np.asarray(q, dtype=float)
        ua = self.applied_input(u)
        v, w = ua[..., 0], ua[..., 1]
        th = q[..., 2]
        return np.stack([np.cos(th) * v, np.sin(th) * v, w], axis=-1)

    def step(self, t: float, q: np.ndarray, u: np.ndarray, dt: float) -> np.ndarray:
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


class DynamicUnicycle(_Cart):
    """Torque-input cart of section 3.4.4 with the velocity loop (3.46)-(3.47).

    State (x, y, theta, v_r, omega_r); input the desired (v, omega) of a kinematic law; the plant applies
    u_1 = -k1 (v_r - v), u_2 = -k2 (omega_r - omega). The controller measures (x, y, theta).

    Parameters
    ----------
    k1 : float, default 10.0
        Velocity-loop gain k_1 of (3.46), 1/s; > 0.
    k2 : float, default 10.0
        Turning-rate-loop gain k_2 of (3.47), 1/s; > 0.
    substeps : int, default 1
        RK4 pieces per ``step``; >= 1.
    """

    n_states = 5
    state_names = names(signals.CART_STATE + signals.CART_VELOCITIES)

    def __init__(self, k1: float = DD.k1, k2: float = DD.k2, substeps: int = DD.substeps):
        self.k1 = DYNAMIC_PARAMS["k1"].check(k1)
        self.k2 = DYNAMIC_PARAMS["k2"].check(k2)
        self.substeps = DYNAMIC_PARAMS["substeps"].check_integer(substeps)

    def torques(self, q: np.ndarray, u: np.ndarray) -> np.ndarray:
        """(u_1, u_2) of (3.46)-(3.47)."""
        q = np.asarray(q, dtype=float)
        u = np.asarray(u, dtype=float)
        return np.stack([-self.k1 * (q[..., 3] - u[..., 0]), -self.k2 * (q[..., 4] - u[..., 1])], axis=-1)

    def f(self, t: float, q: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Right-hand side of the dynamic extension of section 3.4.4."""
        q = np.asarray(q, dtype=float)
        tau = self.torques(q, u)
        th = q[..., 2]
        return np.stack(
            [np.cos(th) * q[..., 3], np.sin(th) * q[..., 3], q[..., 4], tau[..., 0], tau[..., 1]], axis=-1
        )

    def step(self, t: float, q: np.ndarray, u: np.ndarray, dt: float) -> np.ndarray:
        """RK4 over dt in ``substeps`` pieces (no closed form exists)."""
        return rk4_step(self.f, t, np.asarray(q, dtype=float), np.asarray(u, dtype=float), dt, self.substeps)


def c_model(plant: Unicycle) -> CModel:
    """The C kernel ``unicycle.c`` (exact hold).

    Parameters
    ----------
    plant : Unicycle
        The plant.

    Returns
    -------
    CModel
        Its description.
    """
    return CModel("unicycle.c", "kinematic cart (3.1), exact zero-order-hold step", signals.CART_COMMAND,
                  signals.CART_STATE, signals.CART_STATE)


def dynamic_c_model(plant: DynamicUnicycle) -> CModel:
    """The C kernel ``dynamic_unicycle.c`` (RK4 in SUBSTEPS pieces).

    Parameters
    ----------
    plant : DynamicUnicycle
        The plant.

    Returns
    -------
    CModel
        Its description.
    """
    return CModel("dynamic_unicycle.c", "torque-input cart with velocity loop (3.46)-(3.47), RK4",
                  signals.CART_COMMAND, signals.CART_STATE, signals.CART_STATE + signals.CART_VELOCITIES,
                  constants=(Constant("SUBSTEPS", plant.substeps, "RK4 pieces per step"),))


SPEC = PlantSpec("unicycle", Unicycle, PARAMS, "kinematic differential-drive cart (3.1), exact zero-order-hold step",
                 c_model=c_model)
DYNAMIC_SPEC = PlantSpec("dynamic_unicycle", DynamicUnicycle, DYNAMIC_PARAMS,
                         "torque-input cart with the velocity loop (3.46)-(3.47), RK4 steps", c_model=dynamic_c_model)
