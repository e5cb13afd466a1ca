"""Parking a car with n trailers: goal frame (4.2), chained form (Theorem 5.1), chained law (6.32)-(6.33), G^-1."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from nonholo_ctrl import chained_form, signals
from nonholo_ctrl._validation import goal_configuration
from nonholo_ctrl.description import STRUCTURAL, CFunction, CModel, Constant, Defaults, LawSpec, names, param_table
from nonholo_ctrl.description import Param as P
from nonholo_ctrl.geometry import to_goal_frame, wrap_angle
from nonholo_ctrl.laws.bounds import bound_commands
from nonholo_ctrl.laws.chained import GAINS, STATE, ChainedStabilizer, c_parts
from nonholo_ctrl.laws.circle import GOAL
from nonholo_ctrl.protocol import Law

if TYPE_CHECKING:
    import sympy as sp

PARAMS = param_table(
    P("lengths", None, "m", "d_1..d_n of (5.1): distance from trailer i's axle to that of unit i-1",
      kind=STRUCTURAL, bounds=(0, None), shape=("n",), required=True),
    GOAL,
    *GAINS,
    P("margin_guard", 0.1, "", "the car stops (nu = 0) where the domain margin falls to this value: G^-1 of "
      "(5.22)-(5.23) is singular at the domain's boundary (margin 0), so the inputs grow without bound before it",
      bounds=(0, 0.999), closed=True),
    P("max_speed", 5.0, "m/s", "bound on |v0|: (v0, omega) is scaled down uniformly (the curvature kept) to meet "
      "max_speed and max_turn_rate", bounds=(0, None)),
    P("max_turn_rate", 10.0, "rad/s", "bound on |omega| (see max_speed)", bounds=(0, None)),
)
D = Defaults(PARAMS)


class TrailerStabilizer(Law):
    """Stabilises a car with n = len(lengths) trailers (5.1) at ``goal`` = (x, y, theta): the rear trailer's axle at
    (x, y) and every unit heading theta.

    The measured q = (x, y, theta_0..theta_n) is taken to the goal frame (4.2) (angles relative to theta, wrapped),
    mapped to chained coordinates xi = F(z) (5.13)-(5.19), fed to ``ChainedStabilizer(n + 3, lambdas, K, kappa,
    period, f, norm)``, and its (u1, u2) mapped back by nu = G^-1(z) u (5.22)-(5.23). The controller state is that
    of the chained law. The law holds only in the validity domain (cos(theta_{i-1} - theta_i) > 0,
    cos(theta_n - theta) > 0): ``initial_state`` refuses a start outside it. Near its boundary the input map G^-1
    is singular and the commands grow without bound (up to |v0| = 206 m/s, |omega| = 2,500 rad/s measured on
    random two-trailer starts that left the domain), so the law has a guard (``margin_guard``) and bounded commands
    (``max_speed``, ``max_turn_rate``; the parking runs of the demo stay below 2 m/s and 5 rad/s and are unchanged).
    Without the bound one sample step can jump past the guard. :func:`~nonholo_ctrl.simulate.simulate` reports such
    runs in ``result.info["domain"]`` and with a :class:`~nonholo_ctrl.analysis.DomainWarning`.

    Parameters
    ----------
    lengths : sequence of float
        d_1..d_n of (5.1): distance from trailer i's axle to that of unit i-1, m; > 0.
    goal : array_like of 3 float, default (0, 0, 0)
        Goal configuration (x, y, theta) in (m, m, rad); the law acts in its frame (4.2).
    lambdas : float or array_like, default 1.0
        lambda_2..lambda_n of the chained law (6.13)-(6.14), 1/s; > 0.
    K : float, default 2.0
        Saturation level K of the switching parameter k (6.57); > 0.
    kappa : float, default 3.0
        kappa of (6.57); > 0.
    period : float, default 6.283185307179586
        Period T of f (6.12) and of the switching times, s (2 pi); > 0.
    f : str or sympy.Expr or sequence of callable, default None
        f of the chained law (see :class:`~nonholo_ctrl.laws.chained.ChainedStabilizer`); None for (6.12).
    norm : {1, 2}, default 1
        The norm of z in (6.58).
    margin_guard : float, default 0.1
        A sample whose domain margin is at or below it gets nu = 0: the car stops inside the domain and stays there
        (G^-1 of (5.22)-(5.23) is singular at the domain's boundary, margin 0); in [0, 0.999].
    max_speed : float, default 5.0
        Bound on |v0|, m/s: (v0, omega) is scaled by one factor s <= 1, which keeps the curvature omega / v0; > 0.
    max_turn_rate : float, default 10.0
        Bound on |omega|, rad/s (with the same factor); > 0.

    Raises
    ------
    ValueError
        On an invalid argument (naming it).
    """

    n_states = 2
    n_inputs = 2
    state_names = names(STATE)
    command_names = names(signals.TRAILER_COMMAND)

    def __init__(self, lengths: npt.ArrayLike, goal: npt.ArrayLike = D.goal, lambdas: npt.ArrayLike = D.lambdas,
                 K: float = D.K, kappa: float = D.kappa, period: float = D.period,
                 f: str | sp.Expr | Sequence[Callable[[float], float]] | None = D.f, norm: int = D.norm,
                 margin_guard: float = D.margin_guard, max_speed: float = D.max_speed,
                 max_turn_rate: float = D.max_turn_rate):
        self.lengths = chained_form.check_lengths(lengths)
        self.n = len(self.lengths)
        self.n_measurements = self.n + 3
        self.measurement_names = names(signals.trailer_state(self.n))
        self.goal = goal_configuration(goal)
        self.margin_guard = PARAMS["margin_guard"].check(margin_guard)
        self.max_speed = PARAMS["max_speed"].check(max_speed)
        self.max_turn_rate = PARAMS["max_turn_rate"].check(max_turn_rate)
        self.chained = ChainedStabilizer(self.n + 3, lambdas=lambdas, K=K, kappa=kappa, period=period, f=f,
                                         norm=norm)

    def goal_frame(self, q: np.ndarray) -> np.ndarray:
        """q in the goal frame: (x_e, y_e) of (4.2) and theta_i - theta_goal wrapped to [-pi, pi)."""
        q = np.asarray(q, dtype=float)
        pos = to_goal_frame(q[..., :3], self.goal)[..., :2]
        return np.concatenate([pos, wrap_angle(q[..., 2:] - self.goal[2])], axis=-1)

    def domain_margin(self, q: np.ndarray) -> np.ndarray:
        """Margin of the validity domain of Theorem 5.1 in the goal frame (> 0 inside)."""
        return chained_form.domain_margin(self.goal_frame(q), self.n)

    def reference(self, xc: np.ndarray) -> np.ndarray:
        """The goal, broadcast over the batch of xc."""
        return np.broadcast_to(self.goal, xc.shape[:-1] + (3,))

    def initial_state(self, q0: npt.ArrayLike) -> np.ndarray:
        """Chained-law state for the start q0; ValueError (with the margin) if q0 is outside the domain."""
        q0 = self.check_measurement(q0, "q0")
        margin = self.domain_margin(q0)
        if np.any(margin <= 0.0):
            raise ValueError(
                f"q0 is outside the validity domain of the chained form (in the goal frame): domain margin "
                f"{float(np.min(margin)):.6g} <= 0"
            )
        return np.zeros(q0.shape[:-1] + (self.n_states,))

    def _check_state(self, xc: np.ndarray) -> None:
        self.chained._check_state(xc)

    def _terms(self, q):
        """One pass: goal frame, guard mask, chained coordinates and input map (tan/sec evaluated once)."""
        q_e = self.goal_frame(q)
        inside = chained_form.domain_margin(q_e, self.n) > self.margin_guard
        q_safe = np.where(inside[..., None], q_e, 0.0)
        return (inside, *chained_form.chained_terms(q_safe, self.lengths))

    def advance(self, t: float, xc: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """((v_0, omega), next state): nu = G^-1(z) u with u the chained law at xi = F(z); zero at or below the
        margin guard."""
        inside, xi, p0, tau1, j22 = self._terms(q)
        u, nxt = self.chained.advance(t, xc, xi)
        v0, omega = u[..., 0] / p0, (u[..., 1] - tau1 * u[..., 0]) / j22
        nu = np.stack(bound_commands(v0, omega, self.max_speed, self.max_turn_rate), axis=-1)
        return np.where(inside[..., None], nu, 0.0), nxt

    def _output(self, t: float, xc, q) -> np.ndarray:
        return self.advance(t, xc, q)[0]

    def _update(self, t: float, xc, q) -> np.ndarray:
        return self.chained._update(t, xc, self._terms(q)[1])


def c_model(law: TrailerStabilizer) -> CModel:
    """The C kernel ``trailer.c``: the chained law's constants and generated C in dimension n + 3 and the
    generated chained form of Theorem 5.1; the chained gains are read from the inner chained law.

    Parameters
    ----------
    law : TrailerStabilizer
        The law.

    Returns
    -------
    CModel
        Its description.
    """
    consts, functions, f_text, init_free = c_parts(law.chained)
    n = law.n
    terms = CFunction("trailer_terms", chained_form.kernel(n), {"Tv": n + 1, "Rv": n + 1, "ev": n}, "out",
                      f"Theorem 5.1 for n = {n} trailers, from chained_form")
    return CModel("trailer.c", f"parking a car with {n} trailer(s): Theorem 5.1 + (6.32)-(6.33){f_text}",
                  signals.trailer_state(n), signals.TRAILER_COMMAND, STATE,
                  constants=(Constant("TRAILER_N", n, "the number of trailers"), *consts),
                  values={p.name: getattr(law.chained, p.name, None) for p in GAINS},
                  functions=(*functions, terms), init_free=init_free)


SPEC = LawSpec("trailer", TrailerStabilizer, PARAMS,
               "parks a car with n trailers: chained form (Theorem 5.1) + chained law (6.32)-(6.33)",
               example={"lengths": (1.0,)}, c_model=c_model, plants=("car_trailers",),
               plant_params=lambda law: {"lengths": law.lengths},
               dt=0.05, has_goal=True)
