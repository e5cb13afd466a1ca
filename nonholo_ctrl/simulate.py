"""Fixed-step closed-loop simulation of a plant and a controller, batched over initial conditions."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from nonholo_ctrl import native
from nonholo_ctrl._validation import integer, positive
from nonholo_ctrl.analysis import domain_report, warn_domain
from nonholo_ctrl.loop import MAX_STEPS, ClosedLoop
from nonholo_ctrl.protocol import Controller, HasDomain, HasReference, Plant
from nonholo_ctrl.result import SimulationResult

#: The most bytes the recorded arrays may take (raise ``record_every`` for longer or larger runs).
MAX_RECORD_BYTES = 4 * 2**30


def schedule(t_final: float, dt: float, max_steps: int = MAX_STEPS) -> tuple[int, float]:
    """(number of steps, length of the last step): steps of dt, the last one shortened so the run ends at t_final.

    A last step within 1e-9 dt of dt counts as a full one.

    Parameters
    ----------
    t_final : float
        End of the run, s.
    dt : float
        Step, s.
    max_steps : int, default MAX_STEPS
        The most steps accepted.

    Returns
    -------
    n_steps : int
        ceil(t_final / dt) (at least 1).
    last : float
        Length of the last step, s, in (0, dt].

    Raises
    ------
    ValueError
        Above ``max_steps`` steps.
    """
    ratio = t_final / dt
    if not np.isfinite(ratio) or ratio > max_steps + 1:
        raise ValueError(f"t_final / dt = {ratio:.3g} steps exceeds max_steps = {max_steps}: raise dt, shorten "
                         f"t_final or pass max_steps")
    n_steps = max(1, math.ceil(ratio - 1e-9))
    last = t_final - (n_steps - 1) * dt
    if abs(last - dt) <= 1e-9 * dt:
        last = dt
    return n_steps, last


def simulate(
    plant: Plant,
    controller: Controller,
    q0: npt.ArrayLike,
    t_final: float,
    dt: float,
    method: str = "exact",
    noise: npt.ArrayLike | None = None,
    seed: int | None = None,
    feedback: str = "sampled",
    record_every: int = 1,
    max_steps: int = MAX_STEPS,
    backend: str = "numpy",
) -> SimulationResult:
    """Run ``controller`` on ``plant`` from ``q0`` over [0, t_final] with the fixed step ``dt``.

    A batch of initial states runs in one vectorised pass of :class:`~nonholo_ctrl.loop.ClosedLoop`. The
    controller is sampled every step and its output held (zero-order hold). The run ends at t_final:
    ceil(t_final / dt) steps, the last one shortened if dt does not divide t_final (so dt > t_final gives one step
    of t_final). More than ``max_steps`` steps, or recorded arrays over :data:`MAX_RECORD_BYTES`, are refused up
    front. For a law valid in a domain only (the trailer law), ``result.info["domain"]`` holds the
    :class:`~nonholo_ctrl.analysis.DomainReport` of the run, and a :class:`~nonholo_ctrl.analysis.DomainWarning`
    is emitted when a run reached the law's margin guard or left the domain.

    Parameters
    ----------
    plant : Plant
        The plant (:class:`~nonholo_ctrl.protocol.Plant`), e.g. :class:`~nonholo_ctrl.models.unicycle.Unicycle`.
    controller : Controller
        The law (:class:`~nonholo_ctrl.protocol.Controller`); it must measure what the plant outputs.
    q0 : array_like, shape (n,) or (..., n)
        Initial plant state(s), e.g. (x, y, theta) in (m, m, rad) for the cart.
    t_final : float
        End of the run, s; > 0.
    dt : float
        Fixed step and sampling period, s; > 0.
    method : {"exact", "euler", "rk4"}, default "exact"
        "exact" uses ``plant.step`` (the exact hold solution where one exists), "euler" and "rk4" integrate
        ``plant.f``.
    noise : float or array_like, optional
        Standard deviation(s) of seeded Gaussian measurement noise added to what the controller sees, in the units
        of the measurements (one value, or one per measurement); None for none. A batch member's noise depends
        only on ``seed`` and its index in the flattened batch.
    seed : int, optional
        Seed of the measurement noise.
    feedback : {"sampled", "continuous"}, default "sampled"
        "sampled": the law's output held over each step (a digital controller). "continuous": a stateless law
        evaluated inside every integrator stage (the setting of the thesis's analysis; needs ``method`` "euler"
        or "rk4").
    record_every : int, default 1
        Keep every r-th sample (and the last).
    max_steps : int, default MAX_STEPS
        The most steps accepted (1,000,000).
    backend : {"numpy", "auto", "c"}, default "numpy"
        "c" runs the loop in the compiled C of the law's and the plant's FMU models (:mod:`nonholo_ctrl.native`;
        method "exact", sampled feedback; refused in one line otherwise or without a C compiler), "auto" runs C
        where it can and numpy otherwise (one logged line says why). ``result.info["backend"]`` says which ran.
        The C results equal numpy's to round-off (libm against numpy's own transcendental functions).

    Returns
    -------
    SimulationResult
        The recorded samples.

    Raises
    ------
    ValueError
        On an invalid argument (naming it), too many steps or too large a record.
    FloatingPointError
        If the run produced non-finite values.

    Examples
    --------
    >>> import numpy as np, nonholo_ctrl as nc
    >>> res = nc.simulate(nc.Unicycle(), nc.CircleStabilizer(), [-0.05, 1.0, np.pi / 2], 10.0, 0.005)
    >>> res.states.shape
    (2001, 3)
    """
    loop = ClosedLoop(plant, controller, dt, method, noise, seed, feedback)
    t_final = positive(t_final, "t_final")
    record_every = integer(record_every, "record_every", minimum=1)
    n_steps, last = schedule(t_final, loop.dt, integer(max_steps, "max_steps", minimum=1))
    loop.reset(q0)
    q = loop.state
    keep = list(range(0, n_steps + 1, record_every))
    if keep[-1] != n_steps:
        keep.append(n_steps)
    n_rec = len(keep)
    first = loop.sample()
    xc = first.xc
    batch = q.shape[:-1]
    width = q.shape[-1] + controller.n_inputs + first.y.shape[-1] + xc.shape[-1] + 3
    n_bytes = 8 * n_rec * int(np.prod(batch, dtype=np.int64)) * width
    if n_bytes > MAX_RECORD_BYTES:
        raise ValueError(f"the recorded run would take {n_bytes / 2**30:.1f} GiB (over {MAX_RECORD_BYTES / 2**30:g} "
                         f"GiB): raise record_every (now {record_every})")
    is_cart = tuple(plant.state_names[:3]) == ("x", "y", "theta")
    reference = controller.reference if isinstance(controller, HasReference) else None

    time = np.empty(n_rec)
    states = np.empty((n_rec,) + q.shape)
    inputs = np.empty((n_rec,) + batch + (controller.n_inputs,))
    meas = np.empty((n_rec,) + first.y.shape)
    cstates = np.empty((n_rec,) + xc.shape)
    refs = np.zeros((n_rec,) + batch + (3,)) if is_cart else None

    kernel = native.select(backend, plant, controller, method, feedback)  # None for numpy
    if kernel is not None:
        time = loop.t0 + np.asarray(keep, dtype=float) * loop.dt  # the stepper's t0 + i dt, operation for operation
        time[-1] = time[-1] + (0.0 + (last - loop.dt))  # plus the shortfall of the shortened last step
        size = int(np.prod(batch, dtype=np.int64))
        xc0 = np.broadcast_to(xc, batch + xc.shape[-1:]).reshape(size, xc.shape[-1])
        recorded = kernel.run(q.reshape(size, q.shape[-1]), xc0, n_steps, loop.dt, last, record_every, n_rec,
                              loop.sigma, loop._entropy, loop.t0)
        for out, rec in zip((states, inputs, meas, cstates), recorded, strict=True):
            out[...] = rec.reshape(out.shape)
        if refs is not None and reference is not None:
            refs[...] = reference(cstates)
    else:
        j = 0
        for i in range(n_steps + 1):
            s = loop.sample()
            if i == keep[j]:
                time[j], states[j], inputs[j], meas[j], cstates[j] = s.t, s.q, s.u, s.y, s.xc
                if refs is not None and reference is not None:
                    refs[j] = reference(s.xc)
                j += 1
            if i < n_steps:
                loop.step(last if i == n_steps - 1 else None)

    if not (np.all(np.isfinite(states)) and np.all(np.isfinite(inputs))):
        raise FloatingPointError("the simulation produced non-finite values; check the plant, law and dt")
    result = SimulationResult(time, states, inputs, meas, cstates, refs, loop.dt,
                              {"method": method, "feedback": feedback,
                               "backend": "numpy" if kernel is None else "c"})
    if isinstance(controller, HasDomain):
        result.info["domain"] = report = domain_report(result, controller)
        warn_domain(report)
    return result
