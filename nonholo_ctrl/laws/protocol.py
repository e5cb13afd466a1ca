"""The controller protocol every law implements (see the design section of the README).

A controller is a discrete-time system with an explicit, possibly empty, state ``xc``:

* ``initial_state(q0)`` -> array of shape ``(*batch, n_states)``;
* ``output(t, xc, q)`` -> input held over [t, t + dt), shape ``(*batch, n_inputs)``;
* ``update(t, xc, q)`` -> controller state for the next sample.

Both are pure and vectorised over leading batch axes. Switching logic (path index, latched gains, switching
times) lives in ``xc``; ``output`` applies a switch that the sample ``(t, q)`` triggers before computing the
input, and ``update`` returns the switched state, so the pair maps one-to-one onto python-control's
``outfcn``/``updfcn``. A controller may also offer ``reference(xc)``, the configuration its arc coordinates
are measured against, which the simulator records.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from nonholo_ctrl._validation import as_finite_array


@runtime_checkable
class Controller(Protocol):
    """Discrete-time controller with explicit state (the protocol of the guide)."""

    n_states: int
    n_inputs: int

    def initial_state(self, q0) -> np.ndarray: ...

    def output(self, t: float, xc: np.ndarray, q: np.ndarray) -> np.ndarray: ...

    def update(self, t: float, xc: np.ndarray, q: np.ndarray) -> np.ndarray: ...


class StatelessLaw:
    """Base of laws without internal state: u = evaluate(t, q). Subclasses define ``evaluate``."""

    n_states = 0
    n_inputs = 2
    n_measurements = 3

    def evaluate(self, t: float, q: np.ndarray) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def initial_state(self, q0) -> np.ndarray:
        """Empty controller state of shape (*batch, 0)."""
        q0 = np.asarray(q0, dtype=float)
        return np.zeros(q0.shape[:-1] + (0,))

    def output(self, t: float, xc: np.ndarray, q: np.ndarray) -> np.ndarray:
        """The input for the measurement q at time t."""
        return self.evaluate(t, q)

    def update(self, t: float, xc: np.ndarray, q: np.ndarray) -> np.ndarray:
        """Stateless: the state stays empty."""
        return xc

    def __call__(self, q, t: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """(v, omega) for q of shape (3,) or (N, 3)."""
        q = as_finite_array(q, "q", last_dim=self.n_measurements)
        u = self.evaluate(float(t), q)
        return u[..., 0], u[..., 1]
