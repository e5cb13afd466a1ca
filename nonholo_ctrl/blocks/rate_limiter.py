"""A rate limiter for diagrams: :func:`rate_limiter`, |y[k] - y[k-1]| <= r * dt per signal.

The state is the last output: y[k] = x[k] + clip(u[k] - x[k], -r dt, r dt), x[k+1] = y[k]. A zero initial state
(python-control's default) means the output starts from zero and ramps towards the input. The rates are one block
parameter ``"<name>.rates"`` (one value per signal), tunable through python-control's ``params=``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import control as ct
import numpy as np
import numpy.typing as npt

from nonholo_ctrl._validation import as_finite_array
from nonholo_ctrl.blocks._core import sample_time


@dataclass(frozen=True)
class RateLimiterKernel:
    """The block's functions and constants (what :mod:`~nonholo_ctrl.fmi.diagram` reads to recognise it).

    Parameters
    ----------
    name : str
        The block's name (its parameter key is ``"<name>.rates"``).
    dt : float
        Sample time, s.
    signals : tuple of str
        The limited signals (the block's inputs).
    rates : tuple of float
        The largest change per second of each signal, in its units per s; >= 0.
    """

    name: str
    dt: float
    signals: tuple[str, ...]
    rates: tuple[float, ...]

    def rates_of(self, params: Mapping | None) -> np.ndarray:
        """The rates of python-control's ``params`` (key ``"<name>.rates"``), the block's own otherwise."""
        value = (params or {}).get(f"{self.name}.rates", self.rates)
        return _rates(value, len(self.signals), f"{self.name}.rates")

    def output(self, t: float, x: npt.ArrayLike, u: npt.ArrayLike, params: Mapping | None) -> np.ndarray:
        """y = x + clip(u - x, -r dt, r dt)."""
        x = np.asarray(x, dtype=float)
        step = self.rates_of(params) * self.dt
        return x + np.clip(np.asarray(u, dtype=float) - x, -step, step)

    update = output  # the state is the last output


def _rates(value, n: int, what: str) -> np.ndarray:
    rates = as_finite_array(value, what)
    rates = np.broadcast_to(rates, (n,)).copy() if rates.ndim == 0 else rates
    if rates.shape != (n,) or np.any(rates < 0):
        raise ValueError(f"{what} must be non-negative, one per signal ({n}), got {value!r}")
    return rates


def rate_limiter(dt: float = 0.005, rates: npt.ArrayLike = (1.0, 2.0), signals: Sequence[str] = ("v", "omega"),
                 name: str = "rate_limiter", outputs: Sequence[str] | None = None) -> ct.NonlinearIOSystem:
    """Limits the change of each signal per sample to rates_i * dt; outputs default to ``<signal>_limited``,
    states ``<signal>_last`` (the last output).

    Parameters
    ----------
    dt : float, default 0.005
        Sample time, s; > 0.
    rates : float or array_like, default (1.0, 2.0)
        Largest change per second of each signal (one value for all, or one per signal), in the signal's units
        per s (m/s^2 for v, rad/s^2 for omega); >= 0.
    signals : sequence of str, default ("v", "omega")
        The input names.
    name : str, default "rate_limiter"
        The block's name.
    outputs : sequence of str, optional
        Output names, one per signal; None (the default): ``<signal>_limited``.

    Returns
    -------
    control.NonlinearIOSystem
        The discrete block, its parameter ``"<name>.rates"`` settable per run.
    """
    dt = sample_time(dt)
    signals = tuple(signals)
    rates = tuple(float(r) for r in _rates(rates, len(signals), "rates"))
    out_names = list(outputs) if outputs is not None else [f"{s}_limited" for s in signals]
    if len(out_names) != len(signals):
        raise ValueError(f"outputs of block {name!r} must have {len(signals)} names, got {out_names}")
    kernel = RateLimiterKernel(name, dt, signals, rates)
    return ct.nlsys(kernel.update, kernel.output, inputs=list(signals), outputs=out_names,
                    states=[f"{s}_last" for s in signals], name=name, dt=dt,
                    params={f"{name}.rates": np.array(rates)})
