"""The nonholonomic chained system (6.10): x1' = u1, x2' = u2, x_j' = x_{j-1} u1 (j = 3..n)."""

from __future__ import annotations

import math

import numpy as np

from nonholo_ctrl import signals
from nonholo_ctrl._validation import as_finite_array, integer
from nonholo_ctrl.description import STRUCTURAL, CModel, Constant, Param, PlantSpec, names, param_table

PARAMS = param_table(Param("n", None, "", "chained dimension n of (6.10)", kind=STRUCTURAL, bounds=(2, None),
                           closed=True, integer=True, required=True))


class ChainedSystem:
    """Chained system (6.10) of dimension n >= 2 with input u = (u1, u2); the state is measured exactly.

    Parameters
    ----------
    n : int
        The dimension n of (6.10); >= 2.
    """

    n_inputs = 2
    input_names = names(signals.CHAINED_COMMAND)

    def __init__(self, n: int):
        self.n = integer(n, "n", minimum=2)
        self.n_states = self.n
        self.state_names = self.output_names = names(signals.chained_state(self.n))

    def output(self, q: np.ndarray) -> np.ndarray:
        """Measured state (all of it)."""
        return q

    def validate_state(self, q: np.ndarray, name: str = "q") -> np.ndarray:
        """Check shape (..., n) and finiteness."""
        return as_finite_array(q, name, last_dim=self.n)

    def f(self, t: float, q: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Right-hand side of (6.10)."""
        q = np.asarray(q, dtype=float)
        u = np.asarray(u, dtype=float)
        u1, u2 = u[..., :1], u[..., 1:2]
        return np.concatenate([u1, u2, q[..., 1:-1] * u1], axis=-1)

    def step(self, t: float, q: np.ndarray, u: np.ndarray, dt: float) -> np.ndarray:
        """Exact zero-order-hold solution of (6.10) over dt.

        x_j(dt) = sum_{m=0}^{j-2} x_{j-m} (u1 dt)^m / m! + u2 u1^(j-2) dt^(j-1) / (j-1)!  (j >= 2).
        """
        q = np.asarray(q, dtype=float)
        u = np.asarray(u, dtype=float)
        u1, u2 = u[..., 0], u[..., 1]
        a = u1 * dt
        out = [q[..., 0] + a]
        for j in range(2, self.n + 1):
            xj = u2 * u1 ** (j - 2) * dt ** (j - 1) / math.factorial(j - 1)
            for m in range(j - 1):
                xj = xj + q[..., j - 1 - m] * a**m / math.factorial(m)
            out.append(xj)
        return np.stack(out, axis=-1)


def c_model(plant: ChainedSystem) -> CModel:
    """The C kernel ``chained_system.c`` (exact hold) for the plant's dimension.

    Parameters
    ----------
    plant : ChainedSystem
        The plant.

    Returns
    -------
    CModel
        Its description.
    """
    state = signals.chained_state(plant.n)
    return CModel("chained_system.c", f"chained system (6.10), n = {plant.n}, exact hold", signals.CHAINED_COMMAND,
                  state, state, constants=(Constant("CHAINED_N", plant.n, "the chained dimension"),))


SPEC = PlantSpec("chained_system", ChainedSystem, PARAMS, "the chained system (6.10), exact zero-order-hold step",
                 example={"n": 4}, c_model=c_model)
