"""The one place where campaigns learn about laws and plants: names, parameters (defaults, bounds) and
construction, all read from :mod:`nonholo_ctrl.registry`."""

from __future__ import annotations

from collections.abc import Mapping

from nonholo_ctrl.protocol import Controller, Plant
from nonholo_ctrl.registry import LAWS, PLANTS, law_spec, plant_for, plant_spec
from nonholo_ctrl.spec import Param


def law_names() -> tuple[str, ...]:
    """The registered law names."""
    return tuple(LAWS)


def plant_names() -> tuple[str, ...]:
    """The registered plant names."""
    return tuple(PLANTS)


def law_params(name: str) -> Mapping[str, Param]:
    """The parameters of law ``name`` (ValueError for an unknown law)."""
    return law_spec(name).params


def plant_params(name: str) -> Mapping[str, Param]:
    """The parameters of plant ``name`` (ValueError for an unknown plant)."""
    return plant_spec(name).params


def law_plants(name: str) -> tuple[str, ...]:
    """The plants law ``name`` drives, its default first."""
    return tuple(law_spec(name).plants)


def bounds_error(param: Param, value) -> str | None:
    """Why a scalar ``value`` is outside ``param``'s bounds or choices (None if it is inside or not a scalar)."""
    if param.choices:
        return None if value in param.choices else f"must be {param.describe_bounds()}, got {value!r}"
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return None
    lo, hi = param.bounds
    below = lo is not None and (value < lo if param.closed else value <= lo)
    above = hi is not None and (value > hi if param.closed else value >= hi)
    return f"must be {param.describe_bounds()}, got {value!r}" if below or above else None


def build_law(name: str, params: dict) -> Controller:
    """The law ``name`` built with ``params`` (registry defaults and examples for the rest)."""
    return law_spec(name).build(**params)


def build_plant(name: str, params: dict, law_name: str, law: Controller) -> Plant:
    """Plant ``name`` for ``law`` with ``params``; the structural parameters the law fixes (trailer lengths, the
    chained dimension) come from the registry."""
    del law_name  # the registry finds the law's spec from the instance
    return plant_for(law, name, **params)
