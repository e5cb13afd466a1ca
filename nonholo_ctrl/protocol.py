"""The contract every law and every plant meets (the design section of the README).

A **controller** is a discrete-time system with an explicit, possibly empty, state ``xc``:

* ``initial_state(q0)`` -> array of shape ``(*batch, n_states)``;
* ``output(t, xc, q)`` -> input held over [t, t + dt), shape ``(*batch, n_inputs)``;
* ``update(t, xc, q)`` -> controller state for the next sample.

Both are pure and vectorised over leading batch axes. Switching logic (path index, latched gains, switching
times) lives in ``xc``; ``output`` applies a switch that the sample ``(t, q)`` triggers before computing the
input, and ``update`` returns the switched state, so the pair maps one-to-one onto python-control's
``outfcn``/``updfcn``, an FMU's discrete state and a MAVLink control loop. A law with a goal offers
``reference(xc)``, the configuration its arc coordinates are measured against.

Laws of this package derive from :class:`Law`: the public ``output``/``update`` validate their arguments (finite
values, sizes, a consistent controller state) and then call the unchecked kernels ``_output``/``_update``, or
the fused ``advance`` (input and next state from one evaluation), which the closed-loop stepper calls after it
has validated the start once. The kernels are what the C FMUs mirror.

A **plant** meets :class:`Plant`: ``f(t, q, u)`` (continuous dynamics), ``step(t, q, u, dt)`` (exact where a
closed form exists), ``output(q)`` (what is measured) and ``validate_state(q, name)``. A plant that holds a
resource (an FMU instance) is also :class:`Closable`: whoever runs it (the simulated rover) closes it when done.

A **component** meets :class:`Component`: the one contract of everything a co-simulation master steps (an FMU
instance of either FMI version, a Python law, a Python plant, a noise block), used by the master, the
python-control FMU block and the FMU plant of the simulated rover. It has named, typed inputs and outputs, says
whether its outputs depend on its inputs at the same point (``feedthrough``), and is driven by: ``enter(t0,
values)`` (start values set, initialization mode entered), ``exit()`` (initialization mode left), then per
communication point ``set_inputs(values)``, ``outputs()`` (at the current point, for the inputs set; never
advances) and ``do_step(t, h)`` (from the point ``t`` over ``h``), and finally ``close()``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, Protocol, runtime_checkable

import numpy as np
import numpy.typing as npt

from nonholo_ctrl._validation import as_finite_array, finite


@runtime_checkable
class Controller(Protocol):
    """Discrete-time controller with explicit state."""

    n_states: int
    n_inputs: int
    n_measurements: int
    state_names: tuple[str, ...]
    measurement_names: tuple[str, ...]
    command_names: tuple[str, ...]

    def initial_state(self, q0: npt.ArrayLike) -> np.ndarray: ...

    def output(self, t: float, xc: np.ndarray, q: np.ndarray) -> np.ndarray: ...

    def update(self, t: float, xc: np.ndarray, q: np.ndarray) -> np.ndarray: ...


@runtime_checkable
class HasReference(Protocol):
    """A law with a point of attraction: its goal, or the path point it is attracted to now."""

    def reference(self, xc: np.ndarray) -> np.ndarray: ...


@runtime_checkable
class HasDomain(Protocol):
    """A law valid only in a domain of the state (the trailer law): its margin (> 0 inside) and its guard."""

    margin_guard: float

    def domain_margin(self, q: np.ndarray) -> np.ndarray: ...


@runtime_checkable
class Plant(Protocol):
    """Plant model: continuous dynamics, a discrete step with the input held, and a measurement."""

    n_states: int
    n_inputs: int
    state_names: tuple[str, ...]
    input_names: tuple[str, ...]
    output_names: tuple[str, ...]

    def f(self, t: float, q: np.ndarray, u: np.ndarray) -> np.ndarray: ...

    def step(self, t: float, q: np.ndarray, u: np.ndarray, dt: float) -> np.ndarray: ...

    def output(self, q: np.ndarray) -> np.ndarray: ...

    def validate_state(self, q: np.ndarray, name: str = "q") -> np.ndarray: ...


@runtime_checkable
class Closable(Protocol):
    """Something that holds a resource until it is closed (an FMU instance, a plant stepped by one)."""

    def close(self) -> None: ...


@runtime_checkable
class SignalType(Protocol):
    """The type of a component's signal as a master checks a connection (an FMI variable type; a Python
    component's signals are Float64): ``kind`` one of "float", "int", "bool", "string", ``bits`` the width of a
    number, ``signed`` for an integer, ``dtype`` the numpy dtype a recording uses."""

    @property
    def name(self) -> str: ...

    @property
    def kind(self) -> str: ...

    @property
    def bits(self) -> int: ...

    @property
    def signed(self) -> bool: ...

    @property
    def dtype(self) -> Any: ...


@runtime_checkable
class Component(Closable, Protocol):
    """What a co-simulation master steps (see the module docstring for the call order).

    ``input_names`` / ``output_names`` name the signals in the order ``set_inputs`` takes and ``outputs`` gives
    them, ``input_types`` / ``output_types`` their :class:`SignalType`; ``feedthrough`` is whether the outputs at a
    point depend on the inputs set at that point; ``needs_inputs`` whether the component has no outputs before its
    first inputs (a Python law measures first); ``label`` names it in messages (with its FMU file if any).
    """

    @property
    def name(self) -> str: ...

    @property
    def label(self) -> str: ...

    @property
    def input_names(self) -> tuple[str, ...]: ...

    @property
    def output_names(self) -> tuple[str, ...]: ...

    @property
    def input_types(self) -> tuple[SignalType, ...]: ...

    @property
    def output_types(self) -> tuple[SignalType, ...]: ...

    @property
    def feedthrough(self) -> bool: ...

    @property
    def needs_inputs(self) -> bool: ...

    def enter(self, t0: float = 0.0, values: Mapping[str, Any] | None = None) -> None: ...

    def exit(self) -> None: ...

    def set_inputs(self, values: Sequence[Any] | np.ndarray) -> None: ...

    def outputs(self) -> np.ndarray: ...

    def do_step(self, t: float, h: float) -> None: ...


def missing_members(obj: object, protocol: type) -> list[str]:
    """The members of a protocol of this module (its own and those it extends here) that ``obj`` lacks.

    Parameters
    ----------
    obj : object
        The object, e.g. a would-be :class:`Component`.
    protocol : type
        The protocol class.

    Returns
    -------
    list of str
        The missing attribute and method names, sorted; empty if ``obj`` has them all.
    """
    members = {m for cls in protocol.__mro__ if cls.__module__ == __name__ for m in vars(cls) if not m.startswith("_")}
    return sorted(m for m in members if not hasattr(obj, m))


class Law:
    """Base of the package's laws: validated public entry points over unchecked kernels.

    Subclasses set ``n_states``, ``n_inputs``, ``n_measurements``, ``state_names``, ``measurement_names`` and
    ``command_names`` and define ``_output(t, xc, q)`` and ``_update(t, xc, q)`` (no argument checks), and may
    override ``advance`` to share work between the two and ``_check_state`` for the meaning of ``xc``.
    """

    n_states: int = 0
    n_inputs: int = 2
    n_measurements: int = 3
    state_names: tuple[str, ...] = ()
    measurement_names: tuple[str, ...] = ("x", "y", "theta")
    command_names: tuple[str, ...] = ("v", "omega")

    def _output(self, t: float, xc: np.ndarray, q: np.ndarray) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def _update(self, t: float, xc: np.ndarray, q: np.ndarray) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def _check_state(self, xc: np.ndarray) -> None:
        """Law-specific checks of the values of a controller state (its shape is checked already)."""

    def initial_state(self, q0: npt.ArrayLike) -> np.ndarray:
        """The controller state for the first sample, shape (*batch, n_states)."""
        q0 = self.check_measurement(q0, "q0")
        return np.zeros(q0.shape[:-1] + (self.n_states,))

    def check_measurement(self, q: npt.ArrayLike, name: str = "q") -> np.ndarray:
        """q as a finite float array of shape (..., n_measurements)."""
        return as_finite_array(q, name, last_dim=self.n_measurements)

    def checked(self, t: float, xc: np.ndarray, q: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
        """Validate one sample: finite t, a measurement of the right size and a consistent controller state."""
        t = finite(t, "t")
        q = self.check_measurement(q)
        xc = as_finite_array(xc, "xc")
        if xc.ndim == 0 or xc.shape[-1] != self.n_states:
            raise ValueError(f"xc must have shape (..., {self.n_states}) (the state {self.state_names}), "
                             f"got shape {xc.shape}")
        try:
            np.broadcast_shapes(xc.shape[:-1], q.shape[:-1])
        except ValueError as exc:
            raise ValueError(f"xc of batch shape {xc.shape[:-1]} does not match q of batch shape "
                             f"{q.shape[:-1]}") from exc
        self._check_state(xc)
        return t, xc, q

    def output(self, t: float, xc: np.ndarray, q: np.ndarray) -> np.ndarray:
        """The input held over [t, t + dt) for the sample (t, q), after the switch the sample triggers."""
        return self._output(*self.checked(t, xc, q))

    def update(self, t: float, xc: np.ndarray, q: np.ndarray) -> np.ndarray:
        """The controller state after the sample (t, q)."""
        return self._update(*self.checked(t, xc, q))

    def advance(self, t: float, xc: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(input, next state) for the sample (t, q) without argument checks (the stepper's kernel)."""
        return self._output(t, xc, q), self._update(t, xc, q)

    def __call__(self, q, t: float = 0.0) -> tuple[np.ndarray, ...]:
        """The input components for q of shape (n_measurements,) or (N, n_measurements) as the first sample of a
        run from q (``v, omega = law(q)`` for a cart law)."""
        q = self.check_measurement(q)
        u = self.output(t, self.initial_state(q), q)
        return tuple(u[..., i] for i in range(self.n_inputs))


class StatelessLaw(Law):
    """Base of laws without internal state: u = _evaluate(t, q)."""

    def _evaluate(self, t: float, q: np.ndarray) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def _output(self, t: float, xc: np.ndarray, q: np.ndarray) -> np.ndarray:
        return self._evaluate(t, q)

    def _update(self, t: float, xc: np.ndarray, q: np.ndarray) -> np.ndarray:
        return xc

    def advance(self, t: float, xc: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(input, the unchanged empty state)."""
        return self._evaluate(t, q), xc

    def evaluate(self, t: float, q: np.ndarray) -> np.ndarray:
        """The input for the measurement q at time t, shape (..., n_inputs)."""
        return self._evaluate(finite(t, "t"), self.check_measurement(q))
