"""Fixed-step closed-loop simulation of a plant and a controller, batched over initial conditions."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from nonholo_ctrl._validation import as_finite_array, positive
from nonholo_ctrl.geometry import ArcCoordinates, arc_coordinates
from nonholo_ctrl.models.integrators import euler_step, rk4_step

METHODS = ("exact", "euler", "rk4")
FEEDBACK = ("sampled", "continuous")


@dataclass
class SimulationResult:
    """Samples of a closed-loop run.

    ``time`` (M,); ``states`` (M, *batch, n); ``inputs`` (M, *batch, m), where inputs[i] is held over
    [time[i], time[i+1]); ``measurements`` (M, *batch, p), what the controller saw (noise included);
    ``controller_states`` (M, *batch, n_c), the state xc_i the controller held when sample i arrived (before
    the switch that sample may trigger; inputs[i] is computed from the switched state, which is
    controller_states[i + 1]); ``references`` (M, *batch, 3) the configuration the arc
    coordinates refer to (the controller's ``reference``, else the origin) when the plant is a cart.
    """

    time: np.ndarray
    states: np.ndarray
    inputs: np.ndarray
    measurements: np.ndarray
    controller_states: np.ndarray
    references: np.ndarray | None = None
    dt: float = 0.0
    info: dict = field(default_factory=dict)

    @cached_property
    def arc(self) -> ArcCoordinates:
        """(a, alpha, theta_d) of (3.8)-(3.12) at every sample, in the frame of ``references``."""
        if self.references is None:
            raise AttributeError("arc coordinates are defined for cart plants (states starting x, y, theta) only")
        return arc_coordinates(self.states[..., :3], self.references)

    @property
    def a(self) -> np.ndarray:
        """Arc length a(t) of (3.11), shape (M, *batch)."""
        return self.arc.a

    @property
    def alpha(self) -> np.ndarray:
        """Orientation error alpha(t) of (3.12), shape (M, *batch)."""
        return self.arc.alpha

    @property
    def theta_d(self) -> np.ndarray:
        """Desired orientation theta_d(t) of (3.8), shape (M, *batch)."""
        return self.arc.theta_d

    def final(self) -> np.ndarray:
        """The last recorded state, shape (*batch, n)."""
        return self.states[-1]


def _noise_sigma(noise, n_measured: int) -> np.ndarray | None:
    if noise is None:
        return None
    sigma = as_finite_array(noise, "noise")
    if sigma.ndim == 0:
        sigma = np.full(n_measured, float(sigma))
    if sigma.shape != (n_measured,) or np.any(sigma < 0.0):
        raise ValueError(f"noise must be a non-negative scalar or {n_measured} standard deviations, got {noise!r}")
    return sigma


def simulate(
    plant,
    controller,
    q0,
    t_final: float,
    dt: float,
    method: str = "exact",
    noise=None,
    seed: int | None = None,
    feedback: str = "sampled",
    record_every: int = 1,
) -> SimulationResult:
    """Run ``controller`` on ``plant`` from ``q0`` over [0, t_final] with the fixed step ``dt``.

    ``q0`` has shape (n,) or (*batch, n): a batch runs in one vectorised pass. The controller is sampled every
    step and its output held (zero-order hold, ``feedback="sampled"``); ``feedback="continuous"`` evaluates a
    stateless law inside every integrator stage instead (the setting of the thesis's analysis, needs
    ``method`` "euler" or "rk4"). ``method`` "exact" uses ``plant.step`` (the exact hold solution where one
    exists), "euler" and "rk4" integrate ``plant.f``. ``noise`` adds seeded Gaussian measurement noise with the
    given standard deviation(s) to what the controller sees. The run has ceil(t_final / dt) steps;
    ``record_every`` keeps every r-th sample (and the last).
    """
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    if feedback not in FEEDBACK:
        raise ValueError(f"feedback must be one of {FEEDBACK}, got {feedback!r}")
    dt = positive(dt, "dt")
    t_final = positive(t_final, "t_final")
    if int(record_every) != record_every or record_every < 1:
        raise ValueError(f"record_every must be a positive integer, got {record_every!r}")
    q = as_finite_array(q0, "q0", last_dim=plant.n_states).copy()
    check = getattr(plant, "validate_state", None)
    if check is not None:
        check(q, "q0")
    if feedback == "continuous":
        if controller.n_states != 0:
            raise ValueError("feedback='continuous' needs a stateless law (controller.n_states == 0)")
        if method == "exact":
            raise ValueError("feedback='continuous' needs method 'euler' or 'rk4'")

    n_steps = max(1, math.ceil(t_final / dt - 1e-9))
    keep = list(range(0, n_steps + 1, int(record_every)))
    if keep[-1] != n_steps:
        keep.append(n_steps)
    n_rec = len(keep)
    rng = np.random.default_rng(seed)
    y = plant.output(q)
    sigma = _noise_sigma(noise, y.shape[-1])
    xc = np.asarray(controller.initial_state(y), dtype=float)
    reference = getattr(controller, "reference", None)
    is_cart = tuple(getattr(plant, "state_names", ()))[:3] == ("x", "y", "theta")

    batch = q.shape[:-1]
    states = np.empty((n_rec,) + q.shape)
    inputs = np.empty((n_rec,) + batch + (controller.n_inputs,))
    meas = np.empty((n_rec,) + y.shape)
    cstates = np.empty((n_rec,) + xc.shape)
    refs = np.zeros((n_rec,) + batch + (3,)) if is_cart else None

    def closed_loop(t, qq, _u):
        return plant.f(t, qq, controller.output(t, xc, plant.output(qq)))

    j = 0
    for i in range(n_steps + 1):
        t = i * dt
        y = plant.output(q)
        if sigma is not None:
            y = y + sigma * rng.standard_normal(y.shape)
        u = controller.output(t, xc, y)
        if i == keep[j]:
            states[j], inputs[j], meas[j], cstates[j] = q, u, y, xc
            if refs is not None and reference is not None:
                refs[j] = reference(xc)
            j += 1
        if i == n_steps:
            break
        xc_next = controller.update(t, xc, y)
        if feedback == "continuous":
            stepper = rk4_step if method == "rk4" else euler_step
            q = stepper(closed_loop, t, q, u, dt)
        elif method == "exact":
            q = plant.step(t, q, u, dt)
        elif method == "euler":
            q = euler_step(plant.f, t, q, u, dt)
        else:
            q = rk4_step(plant.f, t, q, u, dt)
        xc = xc_next

    if not (np.all(np.isfinite(states)) and np.all(np.isfinite(inputs))):
        raise FloatingPointError("the simulation produced non-finite values; check the plant, law and dt")
    time = np.asarray(keep, dtype=float) * dt
    return SimulationResult(time, states, inputs, meas, cstates, refs, dt, {"method": method, "feedback": feedback})
