"""The circle-based exponential stabiliser of the cart, (3.22)-(3.23) and (4.10)-(4.11)."""

from __future__ import annotations

import numpy as np

from nonholo_ctrl import geometry as geo
from nonholo_ctrl._validation import goal_configuration, non_negative, positive
from nonholo_ctrl.protocol import StatelessLaw
from nonholo_ctrl.spec import Defaults, LawSpec, param_table
from nonholo_ctrl.spec import Param as P

#: (x, y, theta) of a goal: the frame change (4.2).
GOAL = P("goal", (0.0, 0.0, 0.0), "m, m, rad", "goal configuration (x, y, theta); the law acts in its frame (4.2)",
         shape=(3,))
DEADBAND = P("deadband", 1e-9, "m", "position deadband at the goal (theta_d is ill-conditioned there, 3.4.2)",
             bounds=(0, None), closed=True)
PARAMS = param_table(
    P("gamma", 1.3, "1/s", "gain gamma of (3.22): a(t) = a(0) exp(-gamma kappa(t)) (3.26)", bounds=(0, None)),
    P("k", 4.6, "1/s", "gain k of (3.23): alpha(t) = alpha(0) exp(-k t) (3.26)", bounds=(0, None)),
    GOAL,
    DEADBAND,
)
D = Defaults(PARAMS)


def circle_law(q, goal, gamma: float, k: float, deadband: float = 0.0) -> np.ndarray:
    """(v, omega) of (4.10)-(4.11): v = -gamma b1 a, omega = -b2 v - k alpha = gamma b1 (b2 a) - k alpha.

    Everything is evaluated in the goal frame (4.2) with b1 and b2 a in their bounded forms (Lemma 3.2).
    Inside the position deadband ``||(x_e, y_e)|| < deadband`` the position counts as reached: v = 0 and
    omega = -k wrap(theta_e), i.e. theta_d is taken as 0 there (see :class:`CircleStabilizer`).
    Returns an array of shape (..., 2).
    """
    q_e, h, a, r, sinc_h, _, alpha = geo.goal_frame_terms(q, goal)
    th_e = q_e[..., 2]
    b1 = geo.b1(alpha, h)
    v = -gamma * b1 * a
    omega = gamma * b1 * geo.b2a(th_e, h, sinc_h) - k * alpha
    inside = r < deadband
    v = np.where(inside, 0.0, v)
    omega = np.where(inside, -k * geo.wrap_angle(th_e), omega)
    return np.stack([v, omega], axis=-1)


class CircleStabilizer(StatelessLaw):
    """Piecewise analytic posture stabiliser (3.22)-(3.23), in the goal's frame as (4.10)-(4.11).

    The cart converges along the circles (3.7) through the goal: a(t) = a(0) exp(-gamma kappa(t)) and
    alpha(t) = alpha(0) exp(-k t) (3.26). ``deadband`` (metres, default 1e-9) is a position deadband at the
    goal: near the goal theta_d = 2 atan(y_e / x_e) is ill-conditioned (section 3.4.2) and, for a goal away
    from the origin, the round-off left in (x_e, y_e) after convergence would otherwise keep moving theta_d
    and with it the heading. Inside the deadband v = 0 and the heading alone is regulated. Set it to 0 for
    the law exactly as printed.
    """

    def __init__(self, gamma: float = D.gamma, k: float = D.k, goal=D.goal, deadband: float = D.deadband):
        self.gamma = positive(gamma, "gamma")
        self.k = positive(k, "k")
        self.goal = goal_configuration(goal)
        self.deadband = non_negative(deadband, "deadband")

    def _evaluate(self, t: float, q: np.ndarray) -> np.ndarray:
        return circle_law(q, self.goal, self.gamma, self.k, self.deadband)

    def reference(self, xc: np.ndarray) -> np.ndarray:
        """The goal, broadcast over the batch of xc."""
        return np.broadcast_to(self.goal, xc.shape[:-1] + (3,))


SPEC = LawSpec("circle", CircleStabilizer, PARAMS, "circle-based posture stabiliser (3.22)-(3.23), (4.10)-(4.11)",
               plants=("unicycle", "dynamic_unicycle"), dt=0.005, has_goal=True)
