"""Baseline posture laws with the same protocol: Pomet's time-varying law (3.4.5) and the polar-coordinate law."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from nonholo_ctrl import geometry as geo
from nonholo_ctrl import signals
from nonholo_ctrl._validation import goal_configuration
from nonholo_ctrl.description import STRUCTURAL, CModel, Constant, Defaults, LawSpec, param_table
from nonholo_ctrl.description import Param as P
from nonholo_ctrl.laws.circle import GOAL
from nonholo_ctrl.protocol import StatelessLaw

POMET_PARAMS = param_table(
    P("lam", 40.0, "", "gain lambda of Pomet's law (3.4.5)", bounds=(0, None)),
    P("a", 2.1, "", "the constant a > 2 of Pomet's law (3.4.5), not the arc length", bounds=(2, None)),
    GOAL,
)
POLAR_PARAMS = param_table(
    P("k_rho", 9.0, "1/s", "distance gain: v = k_rho rho", bounds=(0, None)),
    P("k_alpha", 15.0, "1/s", "bearing gain (> k_rho)", bounds=(0, None)),
    P("k_beta", -3.0, "1/s", "goal-heading gain (< 0)", bounds=(None, 0)),
    GOAL,
    P("reverse", "flip", "", "reverse branch: 'flip' (common code) or 'reflect' (Astolfi's form)",
      choices=("flip", "reflect")),
)
DP = Defaults(POMET_PARAMS)
DQ = Defaults(POLAR_PARAMS)


class _GoalLaw(StatelessLaw):
    """A static cart law with a goal configuration: its reference is the goal."""

    goal: np.ndarray

    def reference(self, xc: np.ndarray) -> np.ndarray:
        """The goal, broadcast over the batch of xc."""
        return np.broadcast_to(self.goal, xc.shape[:-1] + (3,))


class PometStabilizer(_GoalLaw):
    """The smooth time-varying law of Pomet et al. (1992) as printed in section 3.4.5, in the goal frame (4.2).

    ::

        u1 = -y sin(theta) - x cos(theta),
        u2 = -a cos(theta/a) sin(theta/a)
             + a lam cos^2(theta/a) [-y (sin t - cos t) - (y sin(theta) + x cos(theta)) cos(t) sin(theta)]

    The law is not 2 pi-periodic in theta: it steers theta to 0 itself, not to 2 pi n. (x, y, theta) are those of
    the goal frame (4.2), with the heading error theta - theta_goal not wrapped.

    Parameters
    ----------
    lam : float, default 40.0
        Gain lambda (40 in the thesis); > 0.
    a : float, default 2.1
        The constant a > 2 of the law (not the arc length of (3.11)).
    goal : array_like of 3 float, default (0, 0, 0)
        Goal configuration (x, y, theta) in (m, m, rad).

    Raises
    ------
    ValueError
        If ``lam`` is not positive, ``a`` <= 2 or ``goal`` is not three finite numbers.
    """

    def __init__(self, lam: float = DP.lam, a: float = DP.a, goal: npt.ArrayLike = DP.goal):
        self.lam = POMET_PARAMS["lam"].check(lam)
        self.a = POMET_PARAMS["a"].check(a)
        self.goal = goal_configuration(goal)

    def _evaluate(self, t: float, q: np.ndarray) -> np.ndarray:
        q_e = geo.to_goal_frame(q, self.goal)
        x, y, th = q_e[..., 0], q_e[..., 1], q_e[..., 2]
        s, c = np.sin(th), np.cos(th)
        u1 = -y * s - x * c
        ca, sa = np.cos(th / self.a), np.sin(th / self.a)
        bracket = -y * (np.sin(t) - np.cos(t)) - (y * s + x * c) * np.cos(t) * s
        u2 = -self.a * ca * sa + self.a * self.lam * ca**2 * bracket
        return np.stack([u1, u2], axis=-1)


class PolarStabilizer(_GoalLaw):
    """The polar-coordinate posture law of Astolfi (1996) in the form used by Corke's robotics toolbox.

    With the goal g = (x_g, y_g, theta_g), rho = ||g - p||, alpha = wrap(atan2(y_g - y, x_g - x) - theta) the
    bearing of the goal relative to the heading, beta = wrap(theta_g - theta - alpha):
    v = k_rho rho, omega = k_alpha alpha + k_beta beta. Sign convention: alpha, beta measured
    counter-clockwise, k_rho > 0, k_beta < 0, k_alpha > k_rho (local stability of the linearisation).
    Reverse branch: when abs(alpha) > pi/2 the goal lies behind the cart, which then drives backwards.

    Parameters
    ----------
    k_rho : float, default 9.0
        Distance gain (v = k_rho rho), 1/s; > 0.
    k_alpha : float, default 15.0
        Bearing gain, 1/s; > k_rho.
    k_beta : float, default -3.0
        Goal-heading gain, 1/s; < 0.
    goal : array_like of 3 float, default (0, 0, 0)
        Goal configuration (x, y, theta) in (m, m, rad).
    reverse : {"flip", "reflect"}, default "flip"
        The reverse branch. "flip" is what common robotics code does (e.g. the widely copied "move to pose"
        example whose gains 9, 15, -3 are the defaults here): v is negated and alpha, beta are kept. "reflect"
        applies the law to the reversed cart instead (heading theta + pi, goal heading theta_g + pi:
        alpha -> wrap(alpha - pi), beta recomputed), the consistent form of Astolfi's branch.

    Raises
    ------
    ValueError
        If a gain violates its sign or order condition, ``reverse`` is not one of the two, or ``goal`` is invalid.
    """

    def __init__(self, k_rho: float = DQ.k_rho, k_alpha: float = DQ.k_alpha, k_beta: float = DQ.k_beta,
                 goal: npt.ArrayLike = DQ.goal, reverse: str = DQ.reverse):
        if reverse not in ("flip", "reflect"):
            raise ValueError(f"reverse must be 'flip' or 'reflect', got {reverse!r}")
        self.reverse = reverse
        self.k_rho = POLAR_PARAMS["k_rho"].check(k_rho)
        self.k_alpha = POLAR_PARAMS["k_alpha"].check(k_alpha)
        self.k_beta = POLAR_PARAMS["k_beta"].check(k_beta)
        if self.k_alpha <= self.k_rho:
            raise ValueError(f"k_alpha must exceed k_rho, got k_alpha={k_alpha!r}, k_rho={k_rho!r}")
        self.goal = goal_configuration(goal)

    def _evaluate(self, t: float, q: np.ndarray) -> np.ndarray:
        dx = self.goal[0] - q[..., 0]
        dy = self.goal[1] - q[..., 1]
        th = q[..., 2]
        rho = np.hypot(dx, dy)
        alpha = geo.wrap_angle(np.arctan2(dy, dx) - th)
        backwards = np.abs(alpha) > 0.5 * np.pi
        if self.reverse == "reflect":
            alpha = np.where(backwards, geo.wrap_angle(alpha - np.pi), alpha)
        beta = geo.wrap_angle(self.goal[2] - th - alpha)
        v = np.where(backwards, -1.0, 1.0) * self.k_rho * rho
        omega = self.k_alpha * alpha + self.k_beta * beta
        return np.stack([v, omega], axis=-1)


def pomet_c_model(law: PometStabilizer) -> CModel:
    """The C kernel ``pomet.c`` (stateless).

    Parameters
    ----------
    law : PometStabilizer
        The law.

    Returns
    -------
    CModel
        Its description.
    """
    return CModel("pomet.c", "time-varying law of Pomet et al. (1992), section 3.4.5", signals.CART_STATE,
                  signals.CART_COMMAND, (), unread={"v": ("a", "lam")})  # u1 = -y sin(theta) - x cos(theta)


#: the reverse branch compiled into the polar law's C (a constant of its FMU)
REVERSE_REFLECT = P("reverse_reflect", 0.0, "", "reverse branch: 0 flip, 1 reflect (fixed)", kind=STRUCTURAL,
                    bounds=(0, 1), closed=True, integer=True)


def polar_c_model(law: PolarStabilizer) -> CModel:
    """The C kernel ``polar.c``: the text parameter ``reverse`` is compiled in (REVERSE_REFLECT).

    Parameters
    ----------
    law : PolarStabilizer
        The law.

    Returns
    -------
    CModel
        Its description.
    """
    reflect = int(law.reverse == "reflect")
    return CModel("polar.c", "polar-coordinate posture law (Astolfi 1996)", signals.CART_STATE, signals.CART_COMMAND,
                  (), constants=(Constant("REVERSE_REFLECT", reflect, "1: Astolfi's reflected branch"),),
                  extra=((REVERSE_REFLECT, float(reflect)),),
                  unread={"v": ("goal_theta", "k_alpha", "k_beta"), "omega": ("k_rho",)})  # v = +-k_rho rho


POMET_SPEC = LawSpec("pomet", PometStabilizer, POMET_PARAMS, "Pomet's smooth time-varying posture law (3.4.5)",
                     c_model=pomet_c_model, plants=("unicycle", "dynamic_unicycle"), dt=0.005, has_goal=True)
POLAR_SPEC = LawSpec("polar", PolarStabilizer, POLAR_PARAMS, "polar-coordinate posture law (Astolfi 1996)",
                     c_model=polar_c_model, plants=("unicycle", "dynamic_unicycle"), dt=0.005, has_goal=True)
