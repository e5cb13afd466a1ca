"""The one place where campaigns learn about laws and plants: names, parameters (defaults, bounds) and construction.

Until ``nonholo_ctrl.registry`` (LAWS / PLANTS) is on this branch, this module reads the same facts from the
constructors' signatures; switching to the registry changes only this module.
"""

from __future__ import annotations

import inspect
from dataclasses import dataclass

from nonholo_ctrl.laws import (
    ChainedStabilizer,
    CircleStabilizer,
    PathFollower,
    PolarStabilizer,
    PometStabilizer,
    TeelMurrayWalsh,
    TrailerStabilizer,
)
from nonholo_ctrl.models import CarTrailers, ChainedSystem, DynamicUnicycle, Unicycle


@dataclass(frozen=True)
class ParamInfo:
    """A constructor parameter: its default (None: required) and exclusive bounds (lo, hi) where known."""

    name: str
    default: object
    bounds: tuple | None = None


_LAWS: dict[str, type] = {
    "circle": CircleStabilizer,
    "path_follower": PathFollower,
    "chained": ChainedStabilizer,
    "trailer": TrailerStabilizer,
    "pomet": PometStabilizer,
    "polar": PolarStabilizer,
    "teel_murray_walsh": TeelMurrayWalsh,
}
_PLANTS: dict[str, type] = {
    "unicycle": Unicycle,
    "dynamic_unicycle": DynamicUnicycle,
    "car_trailers": CarTrailers,
    "chained_system": ChainedSystem,
}
#: The plants each law drives; the first is its default.
_LAW_PLANTS: dict[str, tuple[str, ...]] = {
    "circle": ("unicycle", "dynamic_unicycle"),
    "path_follower": ("unicycle", "dynamic_unicycle"),
    "pomet": ("unicycle", "dynamic_unicycle"),
    "polar": ("unicycle", "dynamic_unicycle"),
    "chained": ("chained_system",),
    "teel_murray_walsh": ("chained_system",),
    "trailer": ("car_trailers",),
}


def _params(cls: type) -> dict[str, ParamInfo]:
    out = {}
    for p in list(inspect.signature(cls.__init__).parameters.values())[1:]:
        if p.kind in (p.VAR_KEYWORD, p.VAR_POSITIONAL):
            continue
        out[p.name] = ParamInfo(p.name, None if p.default is p.empty else p.default)
    return out


def law_names() -> tuple[str, ...]:
    """The registered law names."""
    return tuple(_LAWS)


def plant_names() -> tuple[str, ...]:
    """The registered plant names."""
    return tuple(_PLANTS)


def _check(name: str, table: dict, what: str) -> None:
    if name not in table:
        raise ValueError(f"unknown {what} {name!r}; known: {', '.join(table)}")


def law_params(name: str) -> dict[str, ParamInfo]:
    """The parameters of law ``name`` (ValueError for an unknown law)."""
    _check(name, _LAWS, "law")
    params = _params(_LAWS[name])
    if name == "trailer":  # **chained_gains: the chained law's gains except its dimension
        params.update({k: p for k, p in _params(ChainedStabilizer).items() if k != "n"})
    return params


def plant_params(name: str) -> dict[str, ParamInfo]:
    """The parameters of plant ``name`` (ValueError for an unknown plant)."""
    _check(name, _PLANTS, "plant")
    return _params(_PLANTS[name])


def law_plants(name: str) -> tuple[str, ...]:
    """The plants law ``name`` drives, its default first."""
    _check(name, _LAWS, "law")
    return _LAW_PLANTS[name]


def build_law(name: str, params: dict):
    """The law ``name`` built with ``params`` (defaults for the rest)."""
    _check(name, _LAWS, "law")
    if name == "trailer":  # the chained law's gains pass through as keywords
        return TrailerStabilizer(**params)
    return _LAWS[name](**params)


def _default_plant_for(law_name: str, law):
    if law_name == "trailer":
        return law.plant
    if law_name in ("chained", "teel_murray_walsh"):
        return ChainedSystem(getattr(law, "n", 4))
    return Unicycle()


def build_plant(name: str, params: dict, law_name: str, law):
    """Plant ``name`` built with ``params``; its required (structural) parameters, such as the trailer lengths or
    the chained dimension, are taken from the plant that ``law`` drives by default."""
    _check(name, _PLANTS, "plant")
    base = _default_plant_for(law_name, law)
    structural = {p.name: getattr(base, p.name) for p in plant_params(name).values()
                  if p.default is None and hasattr(base, p.name)}
    return _PLANTS[name](**{**structural, **params})
