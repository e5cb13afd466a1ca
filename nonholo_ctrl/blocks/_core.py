"""Generic factories turning a law or a plant of this package into a discrete-time ``control.NonlinearIOSystem``.

python-control merges the parameters of all subsystems of an interconnection into one namespace, so every
block stores its parameters under keys prefixed with its name: ``"<name>.<parameter>"``. A block rebuilds its
law or model only when those values change (one cached object per parameter set).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import control as ct
import numpy as np

from nonholo_ctrl._validation import positive
from nonholo_ctrl.geometry import to_goal_frame
from nonholo_ctrl.models.integrators import euler_step, rk4_step

GOAL_SIGNALS = ("x_goal", "y_goal", "theta_goal")
METHODS = ("exact", "euler", "rk4")


def sample_time(dt) -> float:
    """A block's sampling period: a positive finite number (python-control's dt=0 would mean continuous)."""
    if isinstance(dt, bool):
        raise ValueError(f"dt must be a positive sampling period, got {dt!r}")
    return positive(dt, "dt")


class _Cached:
    """Builds an object from the block's prefixed parameters, once per distinct parameter set."""

    def __init__(self, name: str, build: Callable[..., object], defaults: dict[str, float]):
        self.name = name
        self.build = build
        self.keys = tuple(defaults)
        self.defaults = {f"{name}.{k}": v for k, v in defaults.items()}
        self.cache: dict[tuple, object] = {}

    def __call__(self, params: dict | None) -> object:
        params = params or {}
        values = tuple(params.get(f"{self.name}.{k}", self.defaults[f"{self.name}.{k}"]) for k in self.keys)
        obj = self.cache.get(values)
        if obj is None:
            if len(self.cache) > 16:
                self.cache.clear()
            obj = self.cache[values] = self.build(**dict(zip(self.keys, values, strict=True)))
        return obj


def controller_block(
    build: Callable[..., object],
    gains: dict[str, float],
    *,
    name: str,
    dt: float,
    measurement_names: Sequence[str],
    output_names: Sequence[str],
    state_names: Sequence[str] = (),
    goal_inputs: bool = False,
    inputs: Sequence[str] | None = None,
    outputs: Sequence[str] | None = None,
) -> ct.NonlinearIOSystem:
    """A controller of the protocol as a discrete system: states = its ``xc``, inputs = measurement (+ goal).

    With ``goal_inputs`` the block takes the goal (x_goal, y_goal, theta_goal) as inputs and applies the law,
    built for the origin, to the measurement expressed in the goal's frame (4.2).
    """
    dt = sample_time(dt)
    law_for = _Cached(name, build, gains)
    n_meas = len(measurement_names)
    in_names = list(measurement_names) + (list(GOAL_SIGNALS) if goal_inputs else [])
    in_names = list(inputs) if inputs is not None else in_names
    out_names = list(outputs) if outputs is not None else list(output_names)
    if len(in_names) != n_meas + (3 if goal_inputs else 0) or len(out_names) != len(output_names):
        raise ValueError(f"inputs/outputs of block {name!r} must have {n_meas + (3 if goal_inputs else 0)} and "
                         f"{len(output_names)} names, got {in_names} and {out_names}")

    def measured(u):
        q = np.asarray(u[:n_meas], dtype=float)
        return to_goal_frame(q, u[n_meas:n_meas + 3]) if goal_inputs else q

    def outfcn(t, x, u, params):
        return law_for(params).output(t, np.asarray(x, dtype=float), measured(u))

    def updfcn(t, x, u, params):
        return law_for(params).update(t, np.asarray(x, dtype=float), measured(u))

    return ct.nlsys(updfcn, outfcn, inputs=in_names, outputs=out_names, states=list(state_names) or 0,
                    name=name, dt=dt, params=law_for.defaults)


def plant_block(
    build: Callable[..., object],
    parameters: dict[str, float],
    *,
    name: str,
    dt: float,
    method: str = "exact",
    inputs: Sequence[str] | None = None,
    outputs: Sequence[str] | None = None,
    states: Sequence[str] | None = None,
) -> ct.NonlinearIOSystem:
    """A plant of :mod:`nonholo_ctrl.models` as a discrete system advancing one step of ``dt`` per sample.

    ``method`` "exact" uses the model's ``step`` (exact hold solution or its own RK4), "euler"/"rk4" integrate
    ``f`` with the input held, exactly as :func:`nonholo_ctrl.simulate` does.
    """
    dt = sample_time(dt)
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    model_for = _Cached(name, build, parameters)
    model = model_for(None)
    state_names = list(states) if states is not None else list(model.state_names)
    in_names = list(inputs) if inputs is not None else list(model.input_names)
    n_measured = model.output(np.zeros(model.n_states)).shape[-1]
    out_names = list(outputs) if outputs is not None else list(model.state_names[:n_measured])

    def updfcn(t, x, u, params):
        m = model_for(params)
        x = np.asarray(x, dtype=float)
        u = np.asarray(u, dtype=float)
        if method == "exact":
            return m.step(t, x, u, dt)
        return (euler_step if method == "euler" else rk4_step)(m.f, t, x, u, dt)

    def outfcn(t, x, u, params):
        return model_for(params).output(np.asarray(x, dtype=float))

    return ct.nlsys(updfcn, outfcn, inputs=in_names, outputs=out_names, states=state_names, name=name, dt=dt,
                    params=model_for.defaults)
