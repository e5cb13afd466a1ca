"""The generic factories: any registered law or plant as a discrete-time ``control.NonlinearIOSystem``.

Everything a block needs (signal names, state names, parameters and their defaults, the default sampling period)
is read from :mod:`nonholo_ctrl.registry`. Structural parameters (n, trailer lengths, path points) are fixed when
the block is built; tunable ones become block parameters. python-control merges the parameters of all subsystems
of an interconnection into one namespace, so every block stores its parameters under keys prefixed with its
name: ``"<name>.<parameter>"``. A block rebuilds its law or model only when those values change (one cached
object per parameter set). python-control keeps the parameters of the current call on the system object, so a
block must not be simulated from two threads at once: build one block per thread.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

import control as ct
import numpy as np

from nonholo_ctrl._validation import positive
from nonholo_ctrl.geometry import to_goal_frame
from nonholo_ctrl.models.integrators import method as integration_method
from nonholo_ctrl.registry import law_spec, plant_spec

GOAL_SIGNALS = ("x_goal", "y_goal", "theta_goal")


def sample_time(dt: float | None) -> float:
    """A block's sampling period: a positive finite number (python-control's dt=0 would mean continuous).

    Parameters
    ----------
    dt : float or None
        The period, s (None is refused).

    Returns
    -------
    float
        ``dt`` as a float.

    Raises
    ------
    ValueError
        If ``dt`` is not a positive finite number (a bool included).
    """
    if isinstance(dt, bool):
        raise ValueError(f"dt must be a positive sampling period, got {dt!r}")
    return positive(dt, "dt")


def _hashable(value):
    """A cache key for a parameter value (vectors become tuples)."""
    if isinstance(value, (list, tuple, np.ndarray)):
        return tuple(_hashable(v) for v in value)
    return value


class _Cached:
    """Builds an object from the block's prefixed parameters, once per distinct parameter set."""

    def __init__(self, name: str, build: Callable[..., Any], defaults: Mapping[str, object]):
        self.name = name
        self.build = build
        self.keys = tuple(defaults)
        self.defaults = {f"{name}.{k}": v for k, v in defaults.items()}
        self.cache: dict[tuple, Any] = {}
        self.first = self(None)  # validates the parameters when the block is built

    def __call__(self, params: dict | None) -> Any:
        params = params or {}
        values = tuple(params.get(f"{self.name}.{k}", self.defaults[f"{self.name}.{k}"]) for k in self.keys)
        key = _hashable(values)
        obj = self.cache.get(key)
        if obj is None:
            if len(self.cache) > 16:
                self.cache.clear()
            obj = self.cache[key] = self.build(**dict(zip(self.keys, values, strict=True)))
        return obj


def _split(spec, params: dict, drop: Sequence[str] = ()) -> tuple[dict, dict]:
    """(structural, tunable) parameter values of a spec: the given ones, defaults for the remaining tunables."""
    resolved = spec.resolve(params)
    structural = {k: resolved[k] for k in spec.structural() if k in resolved}
    tunable = {k: resolved.get(k, spec.params[k].default) for k in spec.tunable() if k not in drop}
    return structural, tunable


def _labels(given: Sequence[str] | None, default: Sequence[str], what: str, name: str) -> list[str]:
    if given is None:
        return list(default)
    if len(given) != len(default):
        raise ValueError(f"{what} of block {name!r} must have {len(default)} names (for {list(default)}), "
                         f"got {list(given)}")
    return list(given)


def law_block(law: str, dt: float | None = None, *, name: str | None = None, goal_inputs: bool = False,
              inputs: Sequence[str] | None = None, outputs: Sequence[str] | None = None,
              **params) -> ct.NonlinearIOSystem:
    """The registered law ``law`` as a discrete block: states = its ``xc``, inputs = its measurements (+ goal).

    Parameters are validated here. Tunable parameters become block parameters under ``"<name>.<parameter>"``.

    Parameters
    ----------
    law : str
        Registry name of the law (:data:`nonholo_ctrl.registry.LAWS`), e.g. "circle".
    dt : float, optional
        Sampling period, s; default: the law's period in the registry.
    name : str, optional
        Block name (default: the registry name); also the prefix of the block's parameters.
    goal_inputs : bool, default False
        Laws with a goal only: the block takes the goal as inputs x_goal, y_goal, theta_goal and applies the law,
        built for the origin, to the measurement in the goal's frame (4.2).
    inputs, outputs : sequence of str, optional
        New names of the input and output signals (as many as the defaults).
    **params
        The law's constructor parameters (structural ones are required where they have no default); see the
        law's parameter table.

    Returns
    -------
    control.NonlinearIOSystem
        The discrete-time block.

    Raises
    ------
    ValueError
        For an unknown law or parameter, a bad value, or wrongly sized signal names.
    """
    spec = law_spec(law)
    dt = sample_time(spec.dt if dt is None else dt)
    name = spec.name if name is None else name
    if goal_inputs and not spec.has_goal:
        raise ValueError(f"goal_inputs: law {spec.name!r} has no goal")
    if goal_inputs and "goal" in params:
        raise ValueError("goal and goal_inputs exclude each other: the goal comes in as signals")
    structural, tunable = _split(spec, params, drop=("goal",) if goal_inputs else ())
    law_for = _Cached(name, lambda **tun: spec.cls(**structural, **tun), tunable)
    first = law_for.first
    n_meas = first.n_measurements
    in_names = _labels(inputs, list(first.measurement_names) + (list(GOAL_SIGNALS) if goal_inputs else []),
                       "inputs", name)
    out_names = _labels(outputs, first.command_names, "outputs", name)

    def measured(u):
        q = np.asarray(u[:n_meas], dtype=float)
        if not goal_inputs:
            return q
        goal = np.asarray(u[n_meas:n_meas + 3], dtype=float)  # (4.2); a trailer's angles relative to theta_goal too
        return np.concatenate([to_goal_frame(q[:3], goal), q[3:] - goal[2]])

    def outfcn(t, x, u, params):
        return law_for(params).output(t, np.asarray(x, dtype=float), measured(u))

    def updfcn(t, x, u, params):
        return law_for(params).update(t, np.asarray(x, dtype=float), measured(u))

    return ct.nlsys(updfcn, outfcn, inputs=in_names, outputs=out_names, states=list(first.state_names) or 0,
                    name=name, dt=dt, params=law_for.defaults)


def plant_block(plant: str, dt: float, method: str = "exact", *, name: str | None = None,
                inputs: Sequence[str] | None = None, outputs: Sequence[str] | None = None,
                states: Sequence[str] | None = None, **params) -> ct.NonlinearIOSystem:
    """The registered plant ``plant`` as a discrete system advancing one step of ``dt`` per sample.

    Tunable parameters become block parameters; vectors are given as one parameter (``<name>.wheel_gains``).

    Parameters
    ----------
    plant : str
        Registry name of the plant (:data:`nonholo_ctrl.registry.PLANTS`), e.g. "unicycle".
    dt : float
        Step and sampling period, s.
    method : {"exact", "euler", "rk4"}, default "exact"
        "exact" uses the model's ``step`` (exact hold solution or its own RK4), "euler"/"rk4" integrate ``f`` with
        the input held, exactly as the closed-loop stepper does.
    name : str, optional
        Block name (default: the registry name); also the prefix of the block's parameters.
    inputs, outputs, states : sequence of str, optional
        New names of the signals and states (as many as the defaults).
    **params
        The model's constructor parameters.

    Returns
    -------
    control.NonlinearIOSystem
        The discrete-time block.
    """
    spec = plant_spec(plant)
    dt = sample_time(dt)
    advance = integration_method(method)
    name = spec.name if name is None else name
    structural, tunable = _split(spec, params)
    model_for = _Cached(name, lambda **tun: spec.cls(**structural, **tun), tunable)
    model = model_for.first
    state_names = _labels(states, model.state_names, "states", name)
    in_names = _labels(inputs, model.input_names, "inputs", name)
    out_names = _labels(outputs, model.output_names, "outputs", name)

    def updfcn(t, x, u, params):
        return advance(model_for(params), t, np.asarray(x, dtype=float), np.asarray(u, dtype=float), dt)

    def outfcn(t, x, u, params):
        return model_for(params).output(np.asarray(x, dtype=float))

    return ct.nlsys(updfcn, outfcn, inputs=in_names, outputs=out_names, states=state_names, name=name, dt=dt,
                    params=model_for.defaults)
