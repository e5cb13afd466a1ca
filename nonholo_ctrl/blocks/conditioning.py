"""Signal blocks for diagrams: measurement noise, wheel-gain error, saturation and a rate transition.

python-control refuses to interconnect systems with different sampling periods. To run a controller at
Ts = N * dt with a plant at dt, build every block with the plant's ``dt`` and put a :func:`rate_transition`
(sample-and-hold, factor N) between the controller and the plant: the held signal changes only every N-th
sample, which is exactly a law sampled at Ts driving the plant through a zero-order hold.
"""

from __future__ import annotations

from collections.abc import Sequence

import control as ct
import numpy as np
import numpy.typing as npt

from nonholo_ctrl._validation import as_finite_array, integer
from nonholo_ctrl.blocks._core import sample_time
from nonholo_ctrl.models.unicycle import D, Unicycle


def _names(signals: Sequence[str], suffix: str, given: Sequence[str] | None) -> list[str]:
    return list(given) if given is not None else [f"{s}{suffix}" for s in signals]


def _sigma(value: npt.ArrayLike, n: int, what: str) -> np.ndarray:
    sig = as_finite_array(value, what)
    sig = np.broadcast_to(sig, (n,)).copy() if sig.ndim == 0 else sig
    if sig.shape != (n,) or np.any(sig < 0):
        raise ValueError(f"{what} must be a non-negative scalar or one value per signal, got {value!r}")
    return sig


def measurement_noise(dt: float = 0.005, sigma: npt.ArrayLike = 0.05, seed: int = 0,
                      signals: Sequence[str] = ("x", "y", "theta"), name: str = "noise",
                      outputs: Sequence[str] | None = None) -> ct.NonlinearIOSystem:
    """y = u + sigma * n_k with n_k standard normal, a pure function of (seed, sample index k = round(t / dt)).

    ``sigma`` is the block parameter ``"<name>.sigma"``, settable per run through python-control's ``params=``.

    The same seed gives the same noise in every run and in every evaluation within a step (python-control
    evaluates output functions several times per step).

    Parameters
    ----------
    dt : float, default 0.005
        Sampling period, s.
    sigma : float or array_like, default 0.05
        Standard deviation, one for all signals or one per signal, in the signals' units; >= 0.
    seed : int, default 0
        Seed of the noise; >= 0.
    signals : sequence of str, default ("x", "y", "theta")
        Input signal names.
    name : str, default "noise"
        Block name.
    outputs : sequence of str, optional
        Output names (default ``<signal>_meas``).

    Returns
    -------
    control.NonlinearIOSystem
        The discrete-time block (its draws are those of ``np.random.default_rng((seed, k)).standard_normal``,
        which the diagram FMU's C reproduces, :mod:`nonholo_ctrl.fmi.diagram_fmu`).
    """
    dt = sample_time(dt)
    sig = _sigma(sigma, len(signals), "sigma")
    seed = integer(seed, "seed", minimum=0)
    key = f"{name}.sigma"

    def outfcn(t, x, u, params):
        k = round(float(t) / dt)
        s = sig if key not in (params or {}) else _sigma(params[key], len(sig), key)
        return np.asarray(u, dtype=float) + s * np.random.default_rng((seed, k)).standard_normal(len(sig))

    return ct.nlsys(None, outfcn, inputs=list(signals), outputs=_names(signals, "_meas", outputs),
                    name=name, dt=dt, params={key: sig.copy()})


def wheel_gain_error(dt: float = 0.005, wheel_gains: Sequence[float] = (1.2, 1.0),
                     axle_half_length: float = D.axle_half_length, name: str = "wheel_error",
                     inputs: Sequence[str] = ("v", "omega"),
                     outputs: Sequence[str] | None = None) -> ct.NonlinearIOSystem:
    """Applied input M Lambda M^-1 u of section 3.4.3 (unbalanced wheels).

    Parameters
    ----------
    dt : float, default 0.005
        Sampling period, s.
    wheel_gains : tuple of 2 float, default (1.2, 1.0)
        (lambda_1, lambda_2), the thesis's model error of Fig. 3.10.
    axle_half_length : float, default 1.0
        c_r of (3.3), m.
    name : str, default "wheel_error"
        Block name.
    inputs : sequence of str, default ("v", "omega")
        Input signal names.
    outputs : sequence of str, optional
        Output names (default ``v_applied``, ``omega_applied``).

    Returns
    -------
    control.NonlinearIOSystem
        The discrete-time block.
    """
    dt = sample_time(dt)
    matrix = Unicycle(axle_half_length, wheel_gains).input_error

    def outfcn(t, x, u, params):
        return matrix @ np.asarray(u, dtype=float)

    return ct.nlsys(None, outfcn, inputs=list(inputs), outputs=_names(inputs, "_applied", outputs),
                    name=name, dt=dt)


def saturation(dt: float = 0.005, limits: npt.ArrayLike = (1.0, 2.0), signals: Sequence[str] = ("v", "omega"),
               name: str = "saturation", outputs: Sequence[str] | None = None) -> ct.NonlinearIOSystem:
    """Symmetric saturation: y_i = clip(u_i, -limits_i, limits_i); a discrete block so that it connects.

    Parameters
    ----------
    dt : float, default 0.005
        Sampling period, s.
    limits : float or array_like, default (1.0, 2.0)
        One positive limit per signal (or one for all), in the signals' units (m/s, rad/s).
    signals : sequence of str, default ("v", "omega")
        Input signal names.
    name : str, default "saturation"
        Block name.
    outputs : sequence of str, optional
        Output names (default ``<signal>_sat``).

    Returns
    -------
    control.NonlinearIOSystem
        The discrete-time block.
    """
    dt = sample_time(dt)
    lim = as_finite_array(limits, "limits")
    lim = np.broadcast_to(lim, (len(signals),)).copy() if lim.ndim == 0 else lim
    if lim.shape != (len(signals),) or np.any(lim <= 0):
        raise ValueError(f"limits must be positive, one per signal, got {limits!r}")

    def outfcn(t, x, u, params):
        return np.clip(np.asarray(u, dtype=float), -lim, lim)

    return ct.nlsys(None, outfcn, inputs=list(signals), outputs=_names(signals, "_sat", outputs),
                    name=name, dt=dt)


def rate_transition(dt: float = 0.005, factor: int = 10, signals: Sequence[str] = ("v", "omega"),
                    name: str = "hold", outputs: Sequence[str] | None = None) -> ct.NonlinearIOSystem:
    """Sample-and-hold at the period ``factor * dt`` inside a diagram running at ``dt``.

    The output equals the input at the samples k = 0, N, 2N, ... and holds it in between (the held values are
    the block's states).

    Parameters
    ----------
    dt : float, default 0.005
        The diagram's sampling period, s.
    factor : int, default 10
        N: the held period is N dt; >= 1.
    signals : sequence of str, default ("v", "omega")
        Input signal names.
    name : str, default "hold"
        Block name.
    outputs : sequence of str, optional
        Output names (default ``<signal>_held``).

    Returns
    -------
    control.NonlinearIOSystem
        The discrete-time block.
    """
    dt = sample_time(dt)
    factor = integer(factor, "factor", minimum=1)

    def tick(t) -> bool:
        return round(float(t) / dt) % factor == 0

    def outfcn(t, x, u, params):
        return np.asarray(u if tick(t) else x, dtype=float)

    def updfcn(t, x, u, params):
        return np.asarray(u if tick(t) else x, dtype=float)

    return ct.nlsys(updfcn, outfcn, inputs=list(signals), outputs=_names(signals, "_held", outputs),
                    states=[f"{s}_held_state" for s in signals], name=name, dt=dt)
