"""The closed-loop stepper: one schedule of measure -> switch -> output -> hold -> integrate for every front end.

:func:`nonholo_ctrl.simulate` records it, the python-control blocks split it into a controller and a plant, the
FMU master runs it one sample at a time, and the MAVLink bridge, whose plant is the vehicle, feeds it one measured
sample at a time (:meth:`ClosedLoop.step_measured`)::

    loop = ClosedLoop(Unicycle(), CircleStabilizer(), dt=0.005)
    loop.reset([-0.05, 1.0, 1.5708])
    for _ in range(2000):
        sample = loop.step()          # the sample at loop.t before the step: t, q, y, xc, u

At sample i (t_i = t0 + i dt, counted, never accumulated) the plant's output is measured (plus noise), the
controller applies the switch the sample triggers and computes the input u_i, which is held over [t_i, t_i+1)
while the plant is integrated by the method of :data:`~nonholo_ctrl.models.integrators.METHODS`; then the
controller state becomes the switched one. Arguments are validated once, in the constructor and ``reset``;
each sample runs the law's unchecked kernel (``advance``).

Noise: sample i of batch member j (its index in the flattened batch) draws its noise from a generator seeded by
``(seed, i)`` and takes the j-th block of draws, so a member's noise depends only on the seed, the sample and
its index, never on the batch size: a single run with seed s sees the noise of member 0 of a batch with seed s.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from nonholo_ctrl._validation import as_finite_array, finite, integer, positive
from nonholo_ctrl.models.integrators import euler_step, rk4_step
from nonholo_ctrl.models.integrators import method as integration_method
from nonholo_ctrl.protocol import Controller, Law, Plant

FEEDBACK = ("sampled", "continuous")
#: The most steps a run takes unless its ``max_steps`` says otherwise (:func:`~nonholo_ctrl.simulate.simulate`,
#: :func:`~nonholo_ctrl.fmi.cosimulate`; about a minute for one cart).
MAX_STEPS = 1_000_000


class Sample(NamedTuple):
    """One sample of the loop: time, plant state, measurement (noise included), controller state held when the
    sample arrived (before the switch it triggers) and the input held from it."""

    t: float
    q: np.ndarray
    y: np.ndarray
    xc: np.ndarray
    u: np.ndarray


def check_seed(seed: int | None) -> int | None:
    """A noise seed: None or a non-negative integer.

    Parameters
    ----------
    seed : int or None
        The seed.

    Returns
    -------
    int or None
        ``seed`` as an int (None stays None).

    Raises
    ------
    ValueError
        If ``seed`` is negative or not an integer.
    """
    return None if seed is None else integer(seed, "seed", minimum=0)


def noise_sigma(noise: npt.ArrayLike | None, n_measured: int) -> np.ndarray | None:
    """Standard deviations of the measurement noise: None, a scalar for all, or one per measured signal.

    Parameters
    ----------
    noise : float or array_like or None
        One standard deviation for every measured signal, or ``n_measured`` of them, in the signals' units.
    n_measured : int
        Number of measured signals.

    Returns
    -------
    numpy.ndarray or None
        Shape ``(n_measured,)``; None for no noise.

    Raises
    ------
    ValueError
        If a value is negative or the count is wrong.
    """
    if noise is None:
        return None
    sigma = as_finite_array(noise, "noise")
    if sigma.ndim == 0:
        sigma = np.full(n_measured, float(sigma))
    if sigma.shape != (n_measured,) or np.any(sigma < 0.0):
        raise ValueError(f"noise must be a non-negative scalar or {n_measured} standard deviations, got {noise!r}")
    return sigma


def check_pair(plant: Plant, controller: Controller) -> None:
    """Check that a plant and a controller can be connected.

    Parameters
    ----------
    plant : Plant
        The plant.
    controller : Controller
        The law.

    Raises
    ------
    TypeError
        Unless both meet the protocols.
    ValueError
        Unless the law measures what the plant outputs and commands what the plant takes (names, hence sizes).
    """
    if not isinstance(plant, Plant):
        raise TypeError(f"plant must meet the Plant protocol (nonholo_ctrl.protocol), got {type(plant).__name__}")
    if not isinstance(controller, Controller):
        raise TypeError(f"controller must meet the Controller protocol (nonholo_ctrl.protocol), got "
                        f"{type(controller).__name__}")
    law, model = type(controller).__name__, type(plant).__name__
    if tuple(controller.measurement_names) != tuple(plant.output_names):
        raise ValueError(f"{law} measures {list(controller.measurement_names)} but {model} outputs "
                         f"{list(plant.output_names)}: the law cannot drive this plant")
    if tuple(controller.command_names) != tuple(plant.input_names):
        raise ValueError(f"{law} commands {list(controller.command_names)} but {model} takes "
                         f"{list(plant.input_names)}: the law cannot drive this plant")


def kernel(controller: Controller) -> Callable[[float, np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]:
    """The per-sample kernel ``(t, xc, y) -> (u, xc_next)`` of a controller.

    A :class:`~nonholo_ctrl.protocol.Law`'s unchecked ``advance``, else the public ``output`` and ``update`` (what
    every front end steps a controller with).

    Parameters
    ----------
    controller : Controller
        The law.

    Returns
    -------
    callable
        ``kernel(t, xc, y) -> (u, xc_next)``.
    """
    if isinstance(controller, Law):
        return controller.advance
    return lambda t, xc, y: (controller.output(t, xc, y), controller.update(t, xc, y))


def measurement_noise(entropy: int, i: int, shape: tuple) -> np.ndarray:
    """Standard normal draws of sample ``i`` from the generator seeded by ``(entropy, i)``.

    The flattened batch comes first, so member j's draws do not depend on the batch size.

    Parameters
    ----------
    entropy : int
        The run's entropy (:func:`noise_entropy`).
    i : int
        Sample index.
    shape : tuple of int
        Shape of the draws.

    Returns
    -------
    numpy.ndarray
        Standard normal values of shape ``shape``.
    """
    seq = np.random.SeedSequence(entropy, spawn_key=(i,))
    return np.random.Generator(np.random.PCG64(seq)).standard_normal(shape)


def noise_entropy(seed: int | None) -> int:
    """The entropy the noise generators of a run with ``seed`` (None: fresh) derive from.

    Parameters
    ----------
    seed : int or None
        The run's seed.

    Returns
    -------
    int
        The entropy of ``numpy.random.SeedSequence(seed)``.
    """
    return np.random.SeedSequence(check_seed(seed)).entropy  # type: ignore[return-value]  # an int for an int seed


class ClosedLoop:
    """A plant and a controller sampled every ``dt`` with the input held (zero-order hold).

    Each :meth:`step` runs measure -> switch -> output -> hold -> integrate; :func:`~nonholo_ctrl.simulate.simulate`
    records such a loop, and stepped by hand it reproduces ``simulate`` bit for bit.

    Parameters
    ----------
    plant : Plant
        The plant.
    controller : Controller
        The law; it must measure what the plant outputs and command what it takes.
    dt : float
        Sampling period and step, s; > 0.
    method : {"exact", "euler", "rk4"}, default "exact"
        "exact" is the plant's own step; "euler" and "rk4" integrate ``plant.f``.
    noise : float or array_like, optional
        Standard deviation(s) of Gaussian noise added to the measurement (one, or one per measured signal).
    seed : int, optional
        Seed of the noise (None: fresh entropy).
    feedback : {"sampled", "continuous"}, default "sampled"
        "continuous" evaluates a stateless law inside every integrator stage instead of holding it (the thesis's
        analysis setting; "euler" or "rk4" only).

    Raises
    ------
    TypeError
        If the plant or the controller does not meet its protocol.
    ValueError
        On an invalid argument, naming it.
    """

    def __init__(self, plant: Plant, controller: Controller, dt: float, method: str = "exact",
                 noise: npt.ArrayLike | None = None, seed: int | None = None,
                 feedback: str = "sampled"):
        check_pair(plant, controller)
        self.plant, self.controller = plant, controller
        self.dt = positive(dt, "dt")
        self.method = method
        self._integrate = integration_method(method)
        if feedback not in FEEDBACK:
            raise ValueError(f"feedback must be one of {FEEDBACK}, got {feedback!r}")
        if feedback == "continuous":
            if controller.n_states != 0:
                raise ValueError("feedback='continuous' needs a stateless law (controller.n_states == 0)")
            if method == "exact":
                raise ValueError("feedback='continuous' needs method 'euler' or 'rk4'")
        self.feedback = feedback
        self.sigma = noise_sigma(noise, len(plant.output_names))
        self._entropy = noise_entropy(seed)
        self._advance = kernel(controller)
        self._law_output = controller._output if isinstance(controller, Law) else controller.output
        self.q: np.ndarray | None = None

    def reset(self, q0: npt.ArrayLike, t0: float = 0.0) -> None:
        """Start (again) from the plant state ``q0`` at time ``t0``.

        Parameters
        ----------
        q0 : array_like, shape (n,) or (..., n)
            Initial plant state(s).
        t0 : float, default 0.0
            Time of the first sample, s.
        """
        q = self.plant.validate_state(as_finite_array(q0, "q0", last_dim=self.plant.n_states).copy(), "q0")
        # A single run is evaluated as a batch of one: numpy's scalar and array code paths round differently
        # (powers, transcendental functions), and a batch member must equal its single run to the last bit.
        self._single = q.ndim == 1
        self.q = q[None] if self._single else q
        self.xc = np.asarray(self.controller.initial_state(self.plant.output(self.q)), dtype=float)
        self.t0 = finite(t0, "t0")
        self.i = 0
        self._offset = 0.0
        self._pending: tuple[Sample, Sample, np.ndarray] | None = None  # as evaluated, as returned, next xc

    @property
    def t(self) -> float:
        """Time of the current sample: t0 + i dt (plus the shortfall of shortened steps)."""
        return self.t0 + self.i * self.dt + self._offset

    @property
    def state(self) -> np.ndarray:
        """The plant state of the current sample, shape (n,) or (*batch, n) as given to :meth:`reset`."""
        return self.q[0] if self._single else self.q  # type: ignore[index,return-value]  # set by reset

    def _noise(self, shape: tuple) -> np.ndarray:
        return measurement_noise(self._entropy, self.i, shape)

    def sample(self) -> Sample:
        """The current sample (measured once: calling again before :meth:`step` returns the same).

        Returns
        -------
        Sample
            (t, q, y, xc, u) of the current sample.
        """
        if self.q is None:
            raise RuntimeError("call reset(q0) before sample() or step()")
        if self._pending is None:
            t = self.t
            y = self.plant.output(self.q)
            if self.sigma is not None:
                y = y + self.sigma * self._noise(y.shape)
            u, xc_next = self._advance(t, self.xc, y)
            s = Sample(t, self.q, y, self.xc, u)
            self._pending = (s, Sample(t, *(v[0] for v in s[1:])) if self._single else s, xc_next)
        return self._pending[1]

    def step(self, h: float | None = None) -> Sample:
        """Advance one sample: the input of :meth:`sample` is held over [t, t + h).

        Parameters
        ----------
        h : float, optional
            Length of the step, s (default ``dt``; a shorter h ends a run exactly at its final time).

        Returns
        -------
        Sample
            The sample the step started from.
        """
        self.sample()
        s, returned, xc_next = self._pending  # type: ignore[misc]  # set by sample()
        h = self.dt if h is None else positive(h, "h")
        if self.feedback == "continuous":
            stepper = rk4_step if self.method == "rk4" else euler_step
            out, plant = self._law_output, self.plant
            q = stepper(lambda t, qq, _u: plant.f(t, qq, out(t, s.xc, plant.output(qq))), s.t, s.q, s.u, h)
        else:
            q = self._integrate(self.plant, s.t, s.q, s.u, h)
        self.q, self.xc = q, xc_next
        self.i += 1
        self._offset += h - self.dt
        self._pending = None
        return returned

    def _move_to(self, i: int | None) -> float:
        """Move to sample ``i`` of the schedule (None: the current one; at least the current index); its time."""
        if i is not None:
            self.i = integer(i, "i", minimum=self.i)
        return self.t

    def claim(self, i: int | None = None) -> float:
        """Take a sample of the schedule for a law step computed outside this loop (the law's C step,
        :class:`~nonholo_ctrl.native.step.LawStep`): the index moves past it, as :meth:`step_measured` moves it.

        Parameters
        ----------
        i : int, optional
            The sample's index (default the current one; at least the current index).

        Returns
        -------
        float
            The sample's time t0 + i dt.
        """
        if self.q is None:
            raise RuntimeError("call reset(q0) before claim()")
        t = self._move_to(i)
        self.i += 1
        return t

    def step_measured(self, y: npt.ArrayLike, i: int | None = None) -> Sample:
        """Advance one sample of the same schedule with the plant outside this process (a vehicle).

        No noise is added and nothing is integrated. The controller applies the switch the sample triggers and
        computes the input, which the caller holds until the next sample; the returned sample carries ``y`` as its
        plant state. Call :meth:`reset` with the first measurement first.

        Parameters
        ----------
        y : array_like
            The measurement at :attr:`t`.
        i : int, optional
            The index of the sample on the schedule t0 + i dt when the measurement belongs to a later one (samples the
            vehicle's clock skipped); at least the current index.

        Returns
        -------
        Sample
            The sample, with the input to hold.
        """
        if self.q is None:
            raise RuntimeError("call reset(q0) before step_measured()")
        t = self._move_to(i)
        y = as_finite_array(y, "y", last_dim=len(self.plant.output_names))
        yb = y[None] if self._single and y.ndim == 1 else y
        u, xc_next = self._advance(t, self.xc, yb)
        s = Sample(t, yb, yb, self.xc, u)
        if yb.shape == self.q.shape:  # a plant whose state is what it outputs (the cart): keep it current
            self.q = yb
        self.xc = xc_next
        self.i += 1
        self._pending = None
        return Sample(t, *(v[0] for v in s[1:])) if self._single else s
