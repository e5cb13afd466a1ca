"""A car pulling n trailers, model (5.1), referenced at the rear trailer's axle centre (chapter 5)."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from nonholo_ctrl import chained_form, signals
from nonholo_ctrl._validation import as_finite_array
from nonholo_ctrl.description import STRUCTURAL, CModel, Constant, Defaults, Param, PlantSpec, names, param_table
from nonholo_ctrl.models.integrators import rk4_step

PARAMS = param_table(
    Param("lengths", None, "m", "d_1..d_n: distance from trailer i's axle to that of unit i-1 (5.1)",
          kind=STRUCTURAL, bounds=(0, None), shape=("n",), required=True),
    Param("substeps", 1, "", "RK4 pieces per step", kind=STRUCTURAL, bounds=(1, None), closed=True, integer=True),
)
D = Defaults(PARAMS)


class CarTrailers:
    """Kinematic car with n = len(lengths) trailers (5.1).

    State q = (x, y, theta_0, theta_1, ..., theta_n): (x, y) the centre of the rear trailer's axle, theta_0 the
    car's heading, theta_i trailer i's heading. Input nu = (v_0, omega): the car's speed and turning rate.

    Parameters
    ----------
    lengths : sequence of float
        (d_1, ..., d_n): d_i the distance from trailer i's axle to that of unit i-1 (the car for i = 1), m;
        n >= 1, each in [MIN_LENGTH, MAX_LENGTH] of :mod:`nonholo_ctrl.chained_form`.
    substeps : int, default 1
        RK4 pieces per ``step`` (no closed form exists); >= 1.
    """

    n_inputs = 2
    input_names = names(signals.TRAILER_COMMAND)

    def __init__(self, lengths: npt.ArrayLike, substeps: int = D.substeps):
        self.lengths = chained_form.check_lengths(lengths)
        self.n = len(self.lengths)
        self.n_states = self.n + 3
        self.state_names = self.output_names = names(signals.trailer_state(self.n))
        self.substeps = PARAMS["substeps"].check_integer(substeps)
        self._d = np.asarray(self.lengths)

    def output(self, q: np.ndarray) -> np.ndarray:
        """Measured configuration (the whole state)."""
        return q

    def validate_state(self, q: np.ndarray, name: str = "q") -> np.ndarray:
        """Check shape (..., n+3) and finiteness (the model itself holds everywhere)."""
        return as_finite_array(q, name, last_dim=self.n_states)

    def unit_speeds(self, q: np.ndarray, v0: np.ndarray) -> np.ndarray:
        """(v_0, ..., v_n) of (5.2): v_i = cos(theta_{i-1} - theta_i) v_{i-1}, shape (..., n+1)."""
        q = np.asarray(q, dtype=float)
        th = q[..., 2:]
        factors = np.cos(th[..., :-1] - th[..., 1:])
        v0 = np.asarray(v0, dtype=float)
        cum = np.cumprod(factors, axis=-1)
        return np.concatenate([v0[..., None] * np.ones_like(th[..., :1]), v0[..., None] * cum], axis=-1)

    def axle_positions(self, q: np.ndarray) -> np.ndarray:
        """Axle centres (x_i, y_i) of every unit, i = 0 (car) .. n (rear trailer), shape (..., n+1, 2).

        x_i = x + sum_{j=i+1}^n d_j cos theta_j, y_i likewise with sin (section 5.2).
        """
        q = np.asarray(q, dtype=float)
        th = q[..., 3:]  # theta_1..theta_n
        step = np.stack([self._d * np.cos(th), self._d * np.sin(th)], axis=-1)  # (..., n, 2), unit j offset
        # offset of unit i = sum_{j > i} step_j: reverse cumulative sum, then a zero for the rear trailer
        rev = np.cumsum(step[..., ::-1, :], axis=-2)[..., ::-1, :]
        offsets = np.concatenate([rev, np.zeros_like(step[..., :1, :])], axis=-2)
        return q[..., None, :2] + offsets

    def domain_margin(self, q: np.ndarray) -> np.ndarray:
        """min(cos(theta_{i-1} - theta_i), cos theta_n): the validity domain of Theorem 5.1 is margin > 0."""
        return chained_form.domain_margin(q, self.n)

    def in_domain(self, q: np.ndarray) -> np.ndarray:
        """True where the chained transformation of Theorem 5.1 is valid (domain_margin > 0)."""
        return self.domain_margin(q) > 0.0

    def f(self, t: float, q: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Right-hand side of (5.1)."""
        q = np.asarray(q, dtype=float)
        u = np.asarray(u, dtype=float)
        th = q[..., 2:]
        v = self.unit_speeds(q, u[..., 0])
        rel = np.sin(th[..., :-1] - th[..., 1:])
        theta_dot = np.concatenate([u[..., 1:2], rel * v[..., :-1] / self._d], axis=-1)
        vn = v[..., -1]
        return np.concatenate(
            [np.stack([np.cos(th[..., -1]) * vn, np.sin(th[..., -1]) * vn], axis=-1), theta_dot], axis=-1
        )

    def step(self, t: float, q: np.ndarray, u: np.ndarray, dt: float) -> np.ndarray:
        """RK4 over dt (``substeps`` pieces) with nu held."""
        return rk4_step(self.f, t, np.asarray(q, dtype=float), np.asarray(u, dtype=float), dt, self.substeps)

    def to_chained(self, q: np.ndarray) -> np.ndarray:
        """xi = F(z) of Theorem 5.1 (5.13)-(5.19); ValueError with the margin outside the domain."""
        return chained_form.to_chained(q, self.lengths)

    def from_chained(self, xi: np.ndarray) -> np.ndarray:
        """q = F^-1(xi), solved through the triangular Jacobian."""
        return chained_form.from_chained(xi, self.lengths)

    def inputs_to_chained(self, q: np.ndarray, nu: np.ndarray) -> np.ndarray:
        """u = G(z) nu of (5.22)-(5.23)."""
        return chained_form.inputs_to_chained(q, nu, self.lengths)

    def inputs_from_chained(self, q: np.ndarray, u: np.ndarray) -> np.ndarray:
        """nu = G^-1(z) u."""
        return chained_form.inputs_from_chained(q, u, self.lengths)


def c_model(plant: CarTrailers) -> CModel:
    """The C kernel ``car_trailers.c`` (RK4 in SUBSTEPS pieces) for the plant's trailers.

    Parameters
    ----------
    plant : CarTrailers
        The plant.

    Returns
    -------
    CModel
        Its description.
    """
    state = signals.trailer_state(plant.n)
    return CModel("car_trailers.c", f"car with {plant.n} trailer(s), model (5.1), RK4", signals.TRAILER_COMMAND,
                  state, state, constants=(Constant("TRAILER_N", plant.n, "the number of trailers"),
                                           Constant("SUBSTEPS", plant.substeps, "RK4 pieces per step")))


SPEC = PlantSpec("car_trailers", CarTrailers, PARAMS, "car with n trailers (5.1), RK4 steps",
                 example={"lengths": (1.0,)}, c_model=c_model)
