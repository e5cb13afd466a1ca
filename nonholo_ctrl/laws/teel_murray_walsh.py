"""Baseline: the smooth time-varying law of Teel, Murray & Walsh (1992) for the chained system (6.10), n = 4."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from nonholo_ctrl import signals
from nonholo_ctrl.description import CModel, Defaults, LawSpec, names, param_table
from nonholo_ctrl.description import Param as P
from nonholo_ctrl.protocol import StatelessLaw

PARAMS = param_table(
    P("c1", 2.0, "", "gain c_1 of (6.87)", bounds=(0, None)),
    P("c2", 2.0, "", "gain c_2 of (6.87)", bounds=(0, None)),
    P("eps", 0.5, "", "saturation level epsilon of (6.86)-(6.87)", bounds=(0, None)),
)
D = Defaults(PARAMS)


def sat(q: npt.ArrayLike, limit: float) -> np.ndarray:
    """sat(q, K) of (6.57): q for abs(q) < K, K sgn(q) otherwise.

    Parameters
    ----------
    q : array_like
        Values to saturate.
    limit : float
        The level K (> 0).

    Returns
    -------
    numpy.ndarray
        The saturated values.
    """
    return np.clip(np.asarray(q, dtype=float), -limit, limit)


class TeelMurrayWalsh(StatelessLaw):
    """The smooth time-varying law (6.86)-(6.87) of Teel, Murray & Walsh for the chained system of dimension 4.

    u1 = -x1 - sat(||(xi3, xi4)||, eps)^2 (sin t - cos t),
    u2 = -x2 - c1 sat(xi3, eps) cos t - c2 sat(xi4, eps) cos 2t,
    with xi3 = -x3 + x1 x2 and xi4 = x4 - x1 x3 + x1^2 x2 / 2.

    Parameters
    ----------
    c1 : float, default 2.0
        Gain c_1 of (6.87); > 0.
    c2 : float, default 2.0
        Gain c_2 of (6.87); > 0.
    eps : float, default 0.5
        Saturation level epsilon of (6.86)-(6.87); > 0.
    """

    n_inputs = 2
    n_measurements = 4
    measurement_names = names(signals.chained_state(4))
    command_names = names(signals.CHAINED_COMMAND)

    def __init__(self, c1: float = D.c1, c2: float = D.c2, eps: float = D.eps):
        self.c1 = PARAMS["c1"].check(c1)
        self.c2 = PARAMS["c2"].check(c2)
        self.eps = PARAMS["eps"].check(eps)

    def _evaluate(self, t: float, q: np.ndarray) -> np.ndarray:
        x1, x2, x3, x4 = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
        xi3 = -x3 + x1 * x2
        xi4 = x4 - x1 * x3 + 0.5 * x1**2 * x2
        u1 = -x1 - sat(np.hypot(xi3, xi4), self.eps) ** 2 * (np.sin(t) - np.cos(t))
        u2 = -x2 - self.c1 * sat(xi3, self.eps) * np.cos(t) - self.c2 * sat(xi4, self.eps) * np.cos(2.0 * t)
        return np.stack([u1, u2], axis=-1)


def c_model(law: TeelMurrayWalsh) -> CModel:
    """The C kernel ``teel_murray_walsh.c`` (stateless, chained dimension 4).

    Parameters
    ----------
    law : TeelMurrayWalsh
        The law.

    Returns
    -------
    CModel
        Its description.
    """
    return CModel("teel_murray_walsh.c", "Teel-Murray-Walsh law (6.86)-(6.87)", signals.chained_state(4),
                  signals.CHAINED_COMMAND, (), unread={"u1": ("c1", "c2")})  # (6.86): u1 reads eps only


SPEC = LawSpec("teel_murray_walsh", TeelMurrayWalsh, PARAMS,
               "smooth time-varying chained law of Teel, Murray & Walsh (6.86)-(6.87), n = 4", c_model=c_model,
               plants=("chained_system",), plant_params=lambda law: {"n": 4}, dt=0.05)
