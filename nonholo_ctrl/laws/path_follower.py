"""Following a sequence of configurations with stops and reversals: the controller of section 4.3, (4.13)-(4.22).

The cart is attracted to one point p_I at a time along the circles (4.5) of that point's frame; the index I
advances when |a| <= eps_I (a in the frame of p_I). omega is (4.13) in the frame of p_I, so alpha obeys (4.14).
v is (4.18) on the way to p_1, the cubic profile (4.15)-(4.16) from v_{I-1} to v_I between points, held at v_I
for ``hold_time`` and then -gamma b1 a (4.17) if p_I is late, and the terminal law (4.20) at p_n.

Refinements of the printed switching rule (docs/thesis-notes-ch4.md):

* at a zero-speed point (a stop or a cusp) the follower does not switch before the profile has reached zero
  (tau >= tau_f); if the cart then lies outside the tolerance it re-approaches with the smooth stop-to-stop
  bump v = -a_c 6 s (T - s) / T^3 over T = hold_time instead of the hold/fallback of (4.17), whose first sample
  would make v jump by gamma |a|. The speed is therefore continuous through every stop and cusp;
* arrived within eps_I of a zero-speed point while the profile runs out, the follower regulates the heading alone,
  omega = -k wrap(theta - theta_I), as at p_n: theta_d is ill-conditioned that close to p_I, and (4.13) gave turn
  rates of 5.1 rad/s just before each cusp of the demo's parallel parking (now below 1.5 rad/s);
* at a moving point the follower also switches when the sample passed the point (a changed sign with respect
  to d_{I-1} while |a| <= |d_{I-1}| / 2), because one sample step |v| dt can exceed the window 2 eps_I;
* a dwell T_i at a zero-speed point p_i holds v at 0 for T_i after the cart has arrived (the v_i(t) variant at
  the end of 4.3); a last segment that starts from rest uses v = -gamma b1 a (1 - exp(-lam tau)), the form of
  (4.18), since (4.20) degenerates there (delta = 1, lambda = 0);
* inside a position deadband at p_n (default 1e-9) v = 0 and only the heading is regulated, as in
  :class:`~nonholo_ctrl.laws.circle.CircleStabilizer` (theta_d is ill-conditioned at the goal, section 3.4.2);
* |omega| is bounded by ``max_turn_rate`` (default 20 rad/s) by scaling (v, omega) with one factor, which keeps
  the curvature: b2 of (4.13) grows like 1 / |q - p_I|, and with measurement noise samples land a few
  millimetres from a point passed at speed, or just outside the window of a stop (measured on a Reeds-Shepp path
  with sigma = 1e-3: 278-535 rad/s in six seeds); Theorem 4.1's bound pi max|v_i| / min eps_i (3,142 rad/s for
  eps = 1e-3) is no practical limit;
* at p_n the terminal mode of :class:`~nonholo_ctrl.laws.circle.CircleStabilizer` (``terminal_tolerance``, with
  hysteresis in distance and time) keeps measurement noise from turning the heading once the cart has arrived;
  its (terminal, t_inside) are the sixth and seventh states when the tolerance is positive.

Controller state xc (float, shape ``(*batch, 5)``, or ``(*batch, 7)`` with the terminal mode last): the index I
(0-based: I = 0 is p_1), the time t^I of the last switch (tau = t - t^I), the start time t_0 (4.18), and the
start time and arc length of a running stop correction (arc length 0: none). Event times rather than elapsed
times are stored because ``update`` does not know the next sample time; :meth:`PathFollower.tau` returns tau.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from nonholo_ctrl import geometry as geo
from nonholo_ctrl import signals
from nonholo_ctrl._validation import as_finite_array
from nonholo_ctrl.description import STRUCTURAL, CModel, Constant, Defaults, LawSpec, Signal, names, param_table
from nonholo_ctrl.description import Param as P
from nonholo_ctrl.laws.bounds import bound_commands
from nonholo_ctrl.laws.circle import (
    DEADBAND,
    EXIT_TIME,
    TERMINAL,
    TERMINAL_STATE,
    heading_only,
    terminal_constants,
    terminal_mode,
)
from nonholo_ctrl.laws.path_validation import PathLike, arc_lengths, check_hold_time, path_parts, validate_sequence
from nonholo_ctrl.protocol import Law

PARAMS = param_table(
    P("points", None, "m, m, rad", "the configurations p_1..p_n, shape (n, 3)", kind=STRUCTURAL, shape=("n", 3),
      required=True),
    P("speeds", None, "m/s", "the speeds v_1..v_(n-1) at p_1..p_(n-1)", kind=STRUCTURAL, shape=("n-1",),
      required=True),
    P("tolerances", None, "m", "the switching tolerances eps_1..eps_(n-1)", kind=STRUCTURAL, bounds=(0, None),
      shape=("n-1",), required=True),
    P("gamma", 2.0, "1/s", "gain gamma of (4.10)/(4.17)", bounds=(0, None)),
    P("k", 2.0, "1/s", "gain k of (4.13): alpha decays as exp(-k t) (4.14)", bounds=(0, None)),
    P("lam", 1.0, "1/s", "lambda of the start-up factor (4.18)", bounds=(0, None)),
    P("hold_time", 1.0, "s", "T of (4.17): how long v_I is held before the feedback fallback", bounds=(0, None)),
    P("dwell", None, "s", "stand-still times at zero-speed points (n - 1 values), None for none", kind=STRUCTURAL,
      shape=("n-1",)),
    DEADBAND,
    TERMINAL,
    EXIT_TIME,
    P("max_turn_rate", 20.0, "rad/s", "bound on |omega|: (v, omega) is scaled down by one factor, which keeps the "
      "curvature (the circle (4.5) followed). b2 of (4.13) grows like 1 / |q - p_I| near the point of attraction: "
      "with measurement noise (sigma = 1e-3) the unbounded law commanded up to 535 rad/s", bounds=(0, None)),
)
D = Defaults(PARAMS)
#: The controller state xc.
STATE = (Signal("index", "", "0-based index I of the point of attraction (I = 0 is p_1)"),
         Signal("t_switch", "s", "time t^I of the last switch"),
         Signal("t_start", "s", "start time t_0 of (4.18)"),
         Signal("t_correction", "s", "start time of a running stop correction"),
         Signal("a_correction", "m", "arc length of a running stop correction (0: none)"))

# kinds of the point of attraction
APPROACH, PROFILE, STOP, TERMINAL = 0, 1, 2, 3  # type: ignore[assignment]  # rebinds circle's TERMINAL Param
#: phase codes returned by :meth:`PathFollower.phase`
PHASES = {0: "approach (4.18)", 1: "profile (4.15)", 2: "hold (4.17)", 3: "fallback (4.17)",
          4: "stop correction", 5: "terminal (4.20)", 6: "dwell"}
EPS_T = 1e-9  # slack on time comparisons between samples, s
#: the C constants of the kinds and the time slack (path_follower.c)
CONSTANTS = (Constant("APPROACH", APPROACH, "kind: the approach to p_1 (4.18)"),
             Constant("PROFILE", PROFILE, "kind: a moving point, the profile (4.15)"),
             Constant("STOP", STOP, "kind: a zero-speed point (a stop or a cusp)"),
             Constant("TERMINAL", TERMINAL, "kind: the last point p_n (4.20)"),
             Constant("EPS_T", EPS_T, "slack on time comparisons between samples, s"))


class PathFollower(Law):
    """Path follower of section 4.3 through points p_1..p_n with speeds v_1..v_{n-1} and tolerances eps_i.

    The sequence is checked by :func:`~nonholo_ctrl.laws.path_validation.validate_sequence`; nothing is modified
    silently. :meth:`from_path` builds one from a :class:`nonholo_ctrl.paths.Path`.

    Parameters
    ----------
    points : array_like, shape (n, 3)
        The configurations p_1..p_n, (x, y, theta) in (m, m, rad).
    speeds : array_like, shape (n - 1,)
        The speeds v_1..v_{n-1} at p_1..p_{n-1}, m/s (0 for a stop or a cusp).
    tolerances : array_like, shape (n - 1,)
        The switching tolerances eps_1..eps_{n-1}, m; > 0.
    gamma : float, default 2.0
        Gain gamma of (4.10)/(4.17), 1/s.
    k : float, default 2.0
        Gain k of (4.13), 1/s: alpha decays as exp(-k t) (4.14).
    lam : float, default 1.0
        lambda of the start-up factor (4.18), 1/s.
    hold_time : float, default 1.0
        T of (4.17), s: how long v_I is held before the feedback fallback.
    dwell : array_like of n - 1 float or None, default None
        Stand-still times at zero-speed points, s; None for none.
    deadband : float, default 1e-9
        Position deadband at p_n, m.
    terminal_tolerance : float, default 0.05
        The terminal mode at p_n, m, as in :class:`~nonholo_ctrl.laws.circle.CircleStabilizer`; 0 turns it off.
    terminal_exit_time : float, default 0.25
        How long the measured distance must stay beyond ``terminal_tolerance`` before the mode is left, s.
    max_turn_rate : float, default 20.0
        Bound on abs(omega), rad/s, met by scaling (v, omega) by one factor (the curvature kept); above every run
        of the thesis's experiments (peak 13.3 rad/s).

    Raises
    ------
    ValueError
        If the sequence is inconsistent (see ``validate_sequence``) or a gain, time or bound is out of range.
    """

    n_inputs = 2
    n_measurements = 3

    def __init__(self, points: npt.ArrayLike, speeds: npt.ArrayLike, tolerances: npt.ArrayLike, gamma: float = D.gamma,
                 k: float = D.k, lam: float = D.lam,
                 hold_time: float = D.hold_time, dwell: npt.ArrayLike = D.dwell, deadband: float = D.deadband,
                 terminal_tolerance: float = D.terminal_tolerance, terminal_exit_time: float = D.terminal_exit_time,
                 max_turn_rate: float = D.max_turn_rate):
        self.gamma = PARAMS["gamma"].check(gamma)
        self.max_turn_rate = PARAMS["max_turn_rate"].check(max_turn_rate)
        self.k = PARAMS["k"].check(k)
        self.lam = PARAMS["lam"].check(lam)
        self.hold_time = check_hold_time(hold_time)
        self.deadband = PARAMS["deadband"].check(deadband)
        self.terminal_tolerance = PARAMS["terminal_tolerance"].check(terminal_tolerance)
        self.terminal_exit_time = PARAMS["terminal_exit_time"].check(terminal_exit_time)
        self.state_names = names(STATE + (TERMINAL_STATE if self.terminal_tolerance > 0.0 else ()))
        self.n_states = len(self.state_names)
        pts, v, eps = validate_sequence(points, speeds, tolerances, gamma=self.gamma, dwell=dwell)
        n = pts.shape[0]
        self.points, self.speeds, self.tolerances = pts, v, eps
        self.dwell = np.zeros(n - 1) if dwell is None else as_finite_array(dwell, "dwell").reshape(-1).copy()
        self.arc_lengths = arc_lengths(pts)  # d_i of (4.7)
        d = self.arc_lengths
        # per point of attraction I = 0..n-1
        self._kind = np.full(n, PROFILE)
        self._kind[0] = APPROACH
        self._kind[-1] = TERMINAL
        self._eps = np.append(eps, np.inf)
        self._va = np.concatenate([[0.0], v])
        self._vb = np.concatenate([[0.0], v[1:], [0.0]])
        self._d = np.concatenate([[1.0], d])
        self._dwell = np.concatenate([[0.0], self.dwell])
        inner = np.arange(1, n - 1)
        self._kind[inner[self._vb[inner] == 0.0]] = STOP
        self._tauf = np.ones(n)
        self._tauf[inner] = -2.0 * d[inner - 1] / (self._va[inner] + self._vb[inner])  # (4.16)
        v_last, d_last = v[-1], d[-1]
        if v_last != 0.0:  # (4.20): v(0) = v_{n-1}, dv/dt(0) = 0 when b1 = 1
            self.delta = 1.0 + v_last / (d_last * self.gamma)
            self.lambda_n = v_last**2 / ((d_last * self.gamma + v_last) * d_last)
        else:
            self.delta, self.lambda_n = 0.0, self.lam

    @classmethod
    def from_path(cls, path: PathLike, **gains: Any) -> PathFollower:
        """Follower of a :class:`nonholo_ctrl.paths.Path` (points, speeds, tolerances, dwell).

        Parameters
        ----------
        path : nonholo_ctrl.paths.Path
            The path to follow.
        **gains
            Any other constructor parameter (``gamma``, ``k``, ...).

        Returns
        -------
        PathFollower
            The follower of ``path``.
        """
        points, speeds, tolerances, dwell = path_parts(path)
        return cls(points, speeds, tolerances, dwell=dwell, **gains)

    @property
    def n_points(self) -> int:
        """Number n of points."""
        return self.points.shape[0]

    def theorem_4_1_bound(self) -> float:
        """pi max|v_i| / min eps_i: the bound of |b2 v| in the profile phases (Theorem 4.1, constant corrected)."""
        return float(np.pi * np.max(np.abs(self.speeds)) / np.min(self.tolerances))

    # ---- protocol ---------------------------------------------------------------------------------------
    def initial_state(self, q0: npt.ArrayLike, t0: float = 0.0) -> np.ndarray:
        """xc = (I = 0, t^I = t0, t_0 = t0, t_c = t0, a_c = 0) for every member of the batch of q0."""
        q0 = self.check_measurement(q0, "q0")
        xc = np.zeros(q0.shape[:-1] + (self.n_states,))
        xc[..., 1:4] = float(t0)
        return xc

    def _check_state(self, xc: np.ndarray) -> None:
        index = xc[..., 0]
        if np.any((index != np.rint(index)) | (index < 0) | (index > self.n_points - 1)):
            raise ValueError(f"xc[..., 0] is the point index I and must be an integer in [0, {self.n_points - 1}], "
                             f"got {np.unique(index)[:5].tolist()}")
        if self.n_states > 5 and np.any((xc[..., 5] != 0.0) & (xc[..., 5] != 1.0)):
            raise ValueError("xc[..., 5] is the terminal-mode flag and must be 0 or 1")

    def _output(self, t: float, xc: np.ndarray, q: np.ndarray) -> np.ndarray:
        return self.advance(t, xc, q)[0]

    def _update(self, t: float, xc: np.ndarray, q: np.ndarray) -> np.ndarray:
        return self._next(t, xc, q)[0]

    def advance(self, t: float, xc: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """((v, omega), next state): the goal-frame terms are evaluated once, again only for a sample that switches."""
        nxt, i, terms, at_goal = self._next(t, xc, q)
        return self._law(t, nxt, i, terms, at_goal), nxt

    def _next(self, t: float, xc: np.ndarray, q: np.ndarray) -> tuple:
        """(next state, its point index, the goal-frame terms at that point, at_goal) after the sample (t, q)."""
        i, terms = self._coords(xc, q)
        nxt, switch = self._switched(t, xc, i, terms)
        if np.any(switch):
            i, terms = self._coords(nxt, q)
        at_goal = (self._kind[i] == TERMINAL) & (terms.r < self.deadband)
        if self.n_states > 5:
            mode = terminal_mode(xc[..., 5:7], t, terms.r, self.terminal_tolerance, self.terminal_exit_time)
            nxt[..., 5] = np.where(self._kind[i] == TERMINAL, mode[..., 0], 0.0)
            nxt[..., 6] = mode[..., 1]
            at_goal = at_goal | (nxt[..., 5] > 0.5)
        return nxt, i, terms, at_goal

    def reference(self, xc: np.ndarray) -> np.ndarray:
        """The current point of attraction p_I, shape (*batch, 3)."""
        return self.points[self.index(xc)]

    # ---- helpers ----------------------------------------------------------------------------------------
    def index(self, xc: np.ndarray) -> np.ndarray:
        """0-based index I of the point of attraction."""
        return np.rint(np.asarray(xc)[..., 0]).astype(int)

    def tau(self, t: float, xc: np.ndarray) -> np.ndarray:
        """tau = t - t^I, the time since the last switch (4.15)."""
        return t - np.asarray(xc)[..., 1]

    def _coords(self, xc, q):
        i = self.index(xc)
        return i, geo.goal_frame_terms(q, self.points[i])

    def _switched(self, t: float, xc: np.ndarray, i, terms) -> tuple[np.ndarray, np.ndarray]:
        a = terms.a
        kind = self._kind[i]
        d_prev = self._d[i]
        inside = np.abs(a) <= self._eps[i]
        passed = (a * d_prev < 0.0) & (np.abs(a) <= 0.5 * np.abs(d_prev))
        taup = t - xc[..., 1] - self._dwell[i]
        no_corr = (xc[..., 4] == 0.0) | (t - xc[..., 3] >= self.hold_time - EPS_T)
        ready = (taup >= self._tauf[i] - EPS_T) & no_corr
        switch = np.where(kind == APPROACH, inside,
                          np.where(kind == PROFILE, inside | passed,
                                   np.where(kind == STOP, ready & inside, False)))
        correct = (kind == STOP) & ready & ~inside
        out = np.array(xc, dtype=float, copy=True)
        out[..., 0] = np.where(switch, i + 1, i)
        out[..., 1] = np.where(switch, t, xc[..., 1])
        out[..., 3] = np.where(correct, t, xc[..., 3])
        out[..., 4] = np.where(switch, 0.0, np.where(correct, a, xc[..., 4]))
        return out, switch

    def phase(self, t: float, xc: np.ndarray) -> np.ndarray:
        """Phase code of :data:`PHASES` for the (already switched) state xc at time t."""
        xc = np.asarray(xc, dtype=float)
        i = self.index(xc)
        kind = self._kind[i]
        taup = t - xc[..., 1] - self._dwell[i]
        tauf = self._tauf[i]
        prof = np.where(taup < 0.0, 6, np.where(taup <= tauf + EPS_T, 1,
                                                 np.where(taup <= tauf + self.hold_time, 2, 3)))
        stop = np.where(taup < 0.0, 6, np.where(taup <= tauf + EPS_T, 1, 4))
        term = np.where((self._va[i] == 0.0) & (taup < 0.0), 6, 5)
        return np.select([kind == APPROACH, kind == PROFILE, kind == STOP], [0, prof, stop], term)

    def _law(self, t: float, xc: np.ndarray, i, terms, at_goal) -> np.ndarray:
        q_e, h, a, _, sinc_h, _, alpha = terms
        th_e = q_e[..., 2]
        kind = self._kind[i]
        b1 = geo.b1(alpha, h)
        b2a = geo.b2a(th_e, h, sinc_h)
        b2 = geo.b2(q_e)
        g = self.gamma
        tau = t - xc[..., 1]
        taup = tau - self._dwell[i]
        va, vb, tauf = self._va[i], self._vb[i], self._tauf[i]
        # v = -gamma b1 a f for the feedback phases: b2 v = -gamma b1 f (b2 a), in the bounded form
        f_app = 1.0 - np.exp(-self.lam * np.maximum(t - xc[..., 2], 0.0))  # (4.18)
        if self.speeds[-1] != 0.0:
            f_term = 1.0 - self.delta * np.exp(-self.lambda_n * np.maximum(tau, 0.0))  # (4.20)
        else:
            f_term = 1.0 - np.exp(-self.lam * np.maximum(taup, 0.0))
        r = np.clip(taup / tauf, 0.0, 1.0)
        cubic = va + (vb - va) * r * r * (3.0 - 2.0 * r)  # (4.15)
        s = t - xc[..., 3]
        T = self.hold_time
        sc = np.clip(s, 0.0, T)
        bump = np.where((xc[..., 4] != 0.0) & (s < T), -xc[..., 4] * 6.0 * sc * (T - sc) / T**3, 0.0)
        late = taup > tauf + T
        f_fb = np.select([kind == APPROACH, kind == TERMINAL, (kind == PROFILE) & late], [f_app, f_term, 1.0], 0.0)
        feedback = (kind == APPROACH) | (kind == TERMINAL) | ((kind == PROFILE) & late)
        v_open = np.where(kind == STOP, np.where(taup <= tauf, cubic, bump),
                          np.where(taup <= tauf, cubic, vb))  # (4.15), hold of (4.17)
        v = np.where(feedback, -g * b1 * a * f_fb, v_open)
        b2v = np.where(feedback, -g * b1 * f_fb * b2a, b2 * v_open)
        omega = -b2v - self.k * alpha  # (4.13)
        # arrived at a zero-speed point (|a| <= eps_I) while the profile runs out: theta_d is ill-conditioned there,
        # so the heading alone is regulated to p_I's (as at p_n)
        waiting = (kind == STOP) & (np.abs(a) <= self._eps[i])
        omega = np.where(at_goal | waiting, heading_only(th_e, self.k), omega)
        v = np.where(at_goal, 0.0, v)
        return np.stack(bound_commands(v, omega, np.inf, self.max_turn_rate), axis=-1)


def c_model(law: PathFollower) -> CModel:
    """The C kernel ``path_follower.c``: the per-point tables (kind, eps, v_a, v_b, d, dwell, tau_f), the points and
    the kinds as constants of config.h; the state xc and, with the terminal mode, its two states.

    Parameters
    ----------
    law : PathFollower
        The law.

    Returns
    -------
    CModel
        Its description.
    """
    eps = np.where(np.isinf(law._eps), 1e308, law._eps)  # the last point's (never used: it is the goal)
    tables = (Constant("PF_N", law.n_points, "number of points"), Constant("PF_POINTS", law.points, "p_1..p_n"),
              Constant("PF_KIND", law._kind, "kind of each point of attraction"),
              Constant("PF_EPS", eps, "switching tolerance of each point, m"),
              Constant("PF_VA", law._va, "profile start speed, m/s"), Constant("PF_VB", law._vb, "profile end speed"),
              Constant("PF_D", law._d, "arc length to the point, m"), Constant("PF_DWELL", law._dwell, "dwell, s"),
              Constant("PF_TAUF", law._tauf, "profile duration tau_f (4.16), s"),
              Constant("PF_V_LAST", float(law.speeds[-1]), "v_(n-1), m/s"),
              Constant("PF_D_LAST", float(law.arc_lengths[-1]), "d_(n-1), m"))
    return CModel("path_follower.c", "path follower with stops and reversals, section 4.3 of Sordalen (1993)",
                  signals.CART_STATE, signals.CART_COMMAND, STATE + (TERMINAL_STATE if law.n_states > 5 else ()),
                  constants=(*CONSTANTS, *tables, *terminal_constants(law.terminal_tolerance)),
                  # at the start no correction runs (hold_time) and the terminal mode is off (its exit time)
                  init_free=("hold_time", "terminal_exit_time"))


SPEC = LawSpec("path_follower", PathFollower, PARAMS,
               "follows configurations with stops and reversals (section 4.3, (4.13)-(4.22))",
               example={"points": ((-2.0, 0.0, 0.0), (-1.0, 0.0, 0.0), (0.0, 0.0, 0.0)), "speeds": (0.5, 0.5),
                        "tolerances": (0.01, 0.01)},
               c_model=c_model, plants=("unicycle", "dynamic_unicycle"), dt=0.005)
