"""The circle-based exponential stabiliser of the cart, (3.22)-(3.23) and (4.10)-(4.11)."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from nonholo_ctrl import geometry as geo
from nonholo_ctrl import signals
from nonholo_ctrl._validation import goal_configuration
from nonholo_ctrl.description import STRUCTURAL, CModel, Constant, Defaults, LawSpec, Signal, names, param_table
from nonholo_ctrl.description import Param as P
from nonholo_ctrl.protocol import Law

#: (x, y, theta) of a goal: the frame change (4.2).
GOAL = P("goal", (0.0, 0.0, 0.0), "m, m, rad", "goal configuration (x, y, theta); the law acts in its frame (4.2)",
         shape=(3,))
DEADBAND = P("deadband", 1e-9, "m", "position deadband at the goal (theta_d is ill-conditioned there, 3.4.2)",
             bounds=(0, None), closed=True)
#: The terminal mode is entered below this fraction of the terminal tolerance (1/4 let noise of sigma = 0.01 m stop
#: 6 of 10,000 carts beyond a 0.05 m tolerance; 1/8 none: ``nonholo-ctrl bench terminal``).
ENTER_FRACTION = 0.125
#: Slack on the exit time of the terminal mode (samples land on multiples of dt up to round-off), s.
EXIT_SLACK = 1e-9
TERMINAL = P("terminal_tolerance", 0.05, "m",
             "terminal mode: entered within an eighth of this distance of the goal, left when the measured distance "
             "stays beyond it for terminal_exit_time; inside, v = 0 and only the heading is regulated; 0 for the law "
             "as printed", kind=STRUCTURAL, bounds=(0, None), closed=True)
EXIT_TIME = P("terminal_exit_time", 0.25, "s",
              "how long the measured distance must stay beyond terminal_tolerance before the terminal mode is left "
              "(a noise spike never lasts that long; a real displacement does)", bounds=(0, None), closed=True)
#: The terminal mode's controller state.
TERMINAL_STATE = (Signal("terminal", "", "1 in the terminal mode (position reached, heading regulated alone)"),
                  Signal("t_inside", "s", "the last sample time within the terminal tolerance"))
PARAMS = param_table(
    P("gamma", 1.3, "1/s", "gain gamma of (3.22): a(t) = a(0) exp(-gamma kappa(t)) (3.26)", bounds=(0, None)),
    P("k", 4.6, "1/s", "gain k of (3.23): alpha(t) = alpha(0) exp(-k t) (3.26)", bounds=(0, None)),
    GOAL,
    DEADBAND,
    TERMINAL,
    EXIT_TIME,
)
D = Defaults(PARAMS)


def terminal_mode(state: np.ndarray, t: float, r: np.ndarray, tolerance: float, exit_time: float) -> np.ndarray:
    """The terminal mode (flag, t_inside) after the sample (t, r), r the measured distance to the goal.

    Hysteresis in distance and in time: the mode is entered when r < ENTER_FRACTION * tolerance and left only when
    r has stayed beyond ``tolerance`` for ``exit_time`` (t_inside is the last sample time with r <= tolerance), so
    that noise cannot toggle it.

    Parameters
    ----------
    state : numpy.ndarray
        The mode before the sample, (flag, t_inside), shape ``(..., 2)``.
    t : float
        Sample time, s.
    r : array_like
        Measured distance to the goal, m, shape ``(...)``.
    tolerance : float
        The terminal tolerance, m.
    exit_time : float
        How long r must stay beyond ``tolerance`` before the mode is left, s.

    Returns
    -------
    numpy.ndarray
        The mode after the sample, shape ``(..., 2)``.
    """
    flag, t_in = state[..., 0] > 0.5, state[..., 1]
    within = r <= tolerance
    entered = ~flag & (r < ENTER_FRACTION * tolerance)
    stays = flag & (within | (t - t_in < exit_time - EXIT_SLACK))
    on = entered | stays
    return np.stack([on.astype(float), np.where(within | entered, t, t_in)], axis=-1)


def terminal_constants(tolerance: float) -> tuple[Constant, ...]:
    """The C constants of the terminal mode (``nh_terminal.h``) for a law with this terminal tolerance.

    Parameters
    ----------
    tolerance : float
        The law's ``terminal_tolerance``, m (0: no terminal mode).

    Returns
    -------
    tuple of Constant
        ENTER_FRACTION, EXIT_SLACK, HAS_TERMINAL (0 or 1) and TERMINAL_TOL.
    """
    return (Constant("ENTER_FRACTION", ENTER_FRACTION, "the mode is entered below this fraction of TERMINAL_TOL"),
            Constant("EXIT_SLACK", EXIT_SLACK, "slack on the exit time, s"),
            Constant("HAS_TERMINAL", int(tolerance > 0.0), "whether the law has the terminal mode"),
            Constant("TERMINAL_TOL", float(tolerance), "the terminal tolerance, m"))


def heading_only(theta_e: npt.ArrayLike, k: float) -> np.ndarray:
    """omega = -k wrap(theta_e): the heading regulated alone, at the rate of (3.26), once the position is reached.

    Parameters
    ----------
    theta_e : array_like
        Heading error in the goal frame, rad.
    k : float
        The gain k of (3.23), 1/s.

    Returns
    -------
    numpy.ndarray
        omega in rad/s.
    """
    return -k * geo.wrap_angle(theta_e)


def circle_terms_law(terms: geo.GoalFrameTerms, gamma: float, k: float, reached: np.ndarray) -> np.ndarray:
    """(v, omega) of (4.10)-(4.11) from the goal-frame terms; where ``reached`` is true, v = 0 and the heading alone
    is regulated.

    Parameters
    ----------
    terms : GoalFrameTerms
        The goal-frame terms of :func:`nonholo_ctrl.geometry.goal_frame_terms`.
    gamma, k : float
        The gains of (3.22)-(3.23), 1/s.
    reached : array_like of bool
        Where the position counts as reached, shape ``(...)``.

    Returns
    -------
    numpy.ndarray
        (v, omega) in (m/s, rad/s), shape ``(..., 2)``.
    """
    q_e, h, a, _, sinc_h, _, alpha = terms
    th_e = q_e[..., 2]
    b1 = geo.b1(alpha, h)
    v = np.where(reached, 0.0, -gamma * b1 * a)
    omega = np.where(reached, heading_only(th_e, k), gamma * b1 * geo.b2a(th_e, h, sinc_h) - k * alpha)
    return np.stack([v, omega], axis=-1)


def circle_law(q: npt.ArrayLike, goal: npt.ArrayLike, gamma: float, k: float, deadband: float = 0.0) -> np.ndarray:
    """(v, omega) of (4.10)-(4.11): v = -gamma b1 a, omega = -b2 v - k alpha = gamma b1 (b2 a) - k alpha.

    Everything is evaluated in the goal frame (4.2) with b1 and b2 a in their bounded forms (Lemma 3.2).
    Inside the position deadband ``||(x_e, y_e)|| < deadband`` the position counts as reached: v = 0 and
    omega = -k wrap(theta_e), i.e. theta_d is taken as 0 there (see :class:`CircleStabilizer`).

    Parameters
    ----------
    q : array_like
        Configurations (x, y, theta) in (m, m, rad), shape ``(..., 3)``.
    goal : array_like
        Goal configuration (x, y, theta), shape ``(3,)`` or ``(..., 3)``.
    gamma : float
        Gain gamma of (3.22), 1/s.
    k : float
        Gain k of (3.23), 1/s.
    deadband : float, default 0.0
        Position deadband at the goal, m.

    Returns
    -------
    numpy.ndarray
        (v, omega) in (m/s, rad/s), shape ``(..., 2)``.
    """
    terms = geo.goal_frame_terms(q, goal)
    return circle_terms_law(terms, gamma, k, terms.r < deadband)


class CircleStabilizer(Law):
    """Piecewise analytic posture stabiliser (3.22)-(3.23), in the goal's frame as (4.10)-(4.11).

    The cart converges along the circles (3.7) through the goal: a(t) = a(0) exp(-gamma kappa(t)) and
    alpha(t) = alpha(0) exp(-k t) (3.26).

    Near the goal theta_d = 2 atan(y_e / x_e) is ill-conditioned (section 3.4.2): measurement noise there turns
    theta_d, and with it the heading, at random. ``terminal_tolerance`` and ``deadband`` handle it.
    :meth:`as_printed` gives the law exactly as printed (no terminal mode, no deadband): the thesis reproductions
    use it. A law is callable: ``v, omega = law(q)`` evaluates it at the first sample.

    Parameters
    ----------
    gamma : float, default 1.3
        Gain gamma of (3.22), 1/s: a(t) = a(0) exp(-gamma kappa(t)); > 0.
    k : float, default 4.6
        Gain k of (3.23), 1/s: alpha(t) = alpha(0) exp(-k t); > 0.
    goal : array_like of 3 float, default (0, 0, 0)
        Goal configuration (x, y, theta) in (m, m, rad); the law acts in its frame (4.2).
    deadband : float, default 1e-9
        Position deadband at the goal, m, for noise-free runs: for a goal away from the origin the round-off left
        in (x_e, y_e) after convergence would otherwise keep moving theta_d. 0 for the law as printed.
    terminal_tolerance : float, default 0.05
        A terminal mode with hysteresis, m, the law's state (terminal, t_inside). It is entered when the measured
        distance to the goal falls below an eighth of the tolerance and left only when the measured distance has
        stayed beyond the tolerance for ``terminal_exit_time``; inside, v = 0 and omega = -k wrap(theta_e), so the
        heading converges as exp(-k t) while the position stays where it was reached. Outside it the law and its
        exponential rates (3.26) are unchanged. The tolerance should exceed about 5 standard deviations of the
        position noise, or the cart waits long before it enters. 0 turns it off (the law is then stateless).
    terminal_exit_time : float, default 0.25
        How long the measured distance must stay beyond ``terminal_tolerance`` before the terminal mode is left, s.

    Raises
    ------
    ValueError
        If a gain is not positive, a tolerance or time is negative, or ``goal`` is not three finite numbers.
    """

    def __init__(self, gamma: float = D.gamma, k: float = D.k, goal: npt.ArrayLike = D.goal,
                 deadband: float = D.deadband, terminal_tolerance: float = D.terminal_tolerance,
                 terminal_exit_time: float = D.terminal_exit_time):
        self.gamma = PARAMS["gamma"].check(gamma)
        self.k = PARAMS["k"].check(k)
        self.goal = goal_configuration(goal)
        self.deadband = PARAMS["deadband"].check(deadband)
        self.terminal_tolerance = PARAMS["terminal_tolerance"].check(terminal_tolerance)
        self.terminal_exit_time = PARAMS["terminal_exit_time"].check(terminal_exit_time)
        self.state_names = names(TERMINAL_STATE) if self.terminal_tolerance > 0.0 else ()
        self.n_states = len(self.state_names)

    @classmethod
    def as_printed(cls, gamma: float = D.gamma, k: float = D.k, goal: npt.ArrayLike = D.goal) -> CircleStabilizer:
        """The law exactly as printed (3.22)-(3.23)/(4.10)-(4.11): no terminal mode, no deadband.

        Parameters
        ----------
        gamma : float, default 1.3
            Gain gamma of (3.22), 1/s.
        k : float, default 4.6
            Gain k of (3.23), 1/s.
        goal : array_like of 3 float, default (0, 0, 0)
            Goal configuration (x, y, theta).

        Returns
        -------
        CircleStabilizer
            The stateless law with ``deadband=0`` and ``terminal_tolerance=0``.
        """
        return cls(gamma, k, goal, deadband=0.0, terminal_tolerance=0.0)

    def _check_state(self, xc: np.ndarray) -> None:
        if self.n_states and np.any((xc[..., 0] != 0.0) & (xc[..., 0] != 1.0)):
            raise ValueError("xc[..., 0] is the terminal-mode flag and must be 0 or 1")

    def _next(self, t: float, xc, r) -> np.ndarray:
        """The next state (the terminal mode) for the distance r to the goal."""
        if self.n_states:
            return terminal_mode(xc, t, r, self.terminal_tolerance, self.terminal_exit_time)
        return xc

    def advance(self, t: float, xc: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """((v, omega), next state): the goal-frame terms are evaluated once per sample."""
        terms = geo.goal_frame_terms(q, self.goal)
        reached = terms.r < self.deadband
        nxt = self._next(t, xc, terms.r)
        if self.n_states:
            reached = reached | (nxt[..., 0] > 0.5)
        return circle_terms_law(terms, self.gamma, self.k, reached), nxt

    def _output(self, t: float, xc, q) -> np.ndarray:
        return self.advance(t, xc, q)[0]

    def _update(self, t: float, xc, q) -> np.ndarray:
        """The next state alone: only the distance to the goal is computed."""
        if not self.n_states:
            return xc
        return self._next(t, xc, geo.goal_distance(q, self.goal))

    def reference(self, xc: np.ndarray) -> np.ndarray:
        """The goal, broadcast over the batch of xc."""
        return np.broadcast_to(self.goal, xc.shape[:-1] + (3,))


def c_model(law: CircleStabilizer) -> CModel:
    """The C kernel ``circle.c`` of a circle law: the terminal mode's constants and state.

    Parameters
    ----------
    law : CircleStabilizer
        The law.

    Returns
    -------
    CModel
        Its description.
    """
    return CModel("circle.c", "circle-based posture stabiliser (4.10)-(4.11) of Sordalen (1993)", signals.CART_STATE,
                  signals.CART_COMMAND, TERMINAL_STATE if law.n_states else (),
                  constants=terminal_constants(law.terminal_tolerance),
                  init_free=("terminal_exit_time",),  # read only to leave the terminal mode, off at the start
                  unread={"v": ("k",)})  # v = -gamma b1 a (4.10), 0 once reached


SPEC = LawSpec("circle", CircleStabilizer, PARAMS, "circle-based posture stabiliser (3.22)-(3.23), (4.10)-(4.11)",
               c_model=c_model, plants=("unicycle", "dynamic_unicycle"), dt=0.005, has_goal=True)
