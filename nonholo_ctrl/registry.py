"""The registry: one spec per law and plant, collected from the modules that define them.

``LAWS`` and ``PLANTS`` map a short name (the python-control block names) to a
:class:`~nonholo_ctrl.description.LawSpec` / :class:`~nonholo_ctrl.description.PlantSpec`: the class, its
parameters (default, unit, bounds, description, structural or tunable), and for a law the plants it drives
and its sampling period.
The blocks, the command line, the benchmarks, the demo and the exporters read every such fact from here::

    from nonholo_ctrl.registry import LAWS, PLANTS, plant_for
    law = LAWS["circle"].build(k=3.0)
    cart = plant_for(law)              # the default plant of the law: Unicycle()
"""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType
from typing import Any

from nonholo_ctrl.description import LawSpec, PlantSpec
from nonholo_ctrl.laws import baselines, chained, circle, path_follower, teel_murray_walsh, trailer
from nonholo_ctrl.models import car_trailers, unicycle
from nonholo_ctrl.models import chained as chained_model

LAWS: Mapping[str, LawSpec] = MappingProxyType({s.name: s for s in (
    circle.SPEC, path_follower.SPEC, chained.SPEC, trailer.SPEC, baselines.POMET_SPEC, baselines.POLAR_SPEC,
    teel_murray_walsh.SPEC)})
PLANTS: Mapping[str, PlantSpec] = MappingProxyType({s.name: s for s in (
    unicycle.SPEC, unicycle.DYNAMIC_SPEC, car_trailers.SPEC, chained_model.SPEC)})


def law_spec(name: str) -> LawSpec:
    """The spec of the law ``name``.

    Parameters
    ----------
    name : str
        A registry name, a key of :data:`LAWS` (e.g. "circle").

    Returns
    -------
    LawSpec
        The law's spec.

    Raises
    ------
    ValueError
        Listing the registered names, for an unknown ``name``.
    """
    try:
        return LAWS[name]
    except (KeyError, TypeError):
        raise ValueError(f"unknown law {name!r}; registered laws: {', '.join(LAWS)}") from None


def plant_spec(name: str) -> PlantSpec:
    """The spec of the plant ``name``.

    Parameters
    ----------
    name : str
        A registry name, a key of :data:`PLANTS` (e.g. "unicycle").

    Returns
    -------
    PlantSpec
        The plant's spec.

    Raises
    ------
    ValueError
        Listing the registered names, for an unknown ``name``.
    """
    try:
        return PLANTS[name]
    except (KeyError, TypeError):
        raise ValueError(f"unknown plant {name!r}; registered plants: {', '.join(PLANTS)}") from None


def spec_of(law: object) -> LawSpec:
    """The spec of a law instance (by its class).

    Parameters
    ----------
    law : Controller
        An instance of a registered law class.

    Returns
    -------
    LawSpec
        Its spec.

    Raises
    ------
    ValueError
        If the law's class is not registered.
    """
    for spec in LAWS.values():
        if type(law) is spec.cls:
            return spec
    raise ValueError(f"{type(law).__name__} is not a registered law")


def plant_for(law: object, plant: str | None = None, **params: object) -> Any:
    """The plant a law instance drives.

    ``plant`` (default: the law's first) with the structural parameters the law fixes (e.g. the trailer lengths,
    the chained dimension) and ``params``.

    Parameters
    ----------
    law : Controller
        An instance of a registered law.
    plant : str, optional
        Registry name of one of the plants the law drives (default: its first).
    **params
        Further plant parameters.

    Returns
    -------
    Plant
        The plant instance.

    Raises
    ------
    ValueError
        If the law does not drive ``plant``.
    """
    spec = spec_of(law)
    name = spec.plants[0] if plant is None else plant
    if name not in spec.plants:
        raise ValueError(f"law {spec.name!r} drives {list(spec.plants)}, not {name!r}")
    return plant_spec(name).build(**spec.plant_params(law), **params)
