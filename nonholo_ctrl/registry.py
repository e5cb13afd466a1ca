"""The registry: one spec per law and plant, collected from the modules that define them.

``LAWS`` and ``PLANTS`` map a short name (the python-control block names) to a
:class:`~nonholo_ctrl.description.LawSpec` / :class:`~nonholo_ctrl.description.PlantSpec`: the class, its
parameters (default, unit, bounds, description, structural or tunable), and for a law the plants it drives
and its sampling period.
The blocks, the command line, the benchmarks, the demo and the exporters read every such fact from here::

    from nonholo_ctrl.registry import LAWS, PLANTS, plant_for
    law = LAWS["circle"].build(k=3.0)
    cart = plant_for(law)              # the default plant of the law: Unicycle()

A law or plant outside the package joins with :func:`register` (its module calls it with its spec when imported);
the modules named in the environment variable ``NONHOLO_CTRL_PLUGINS`` (comma-separated, e.g.
``NONHOLO_CTRL_PLUGINS=my_laws.posture``) are imported when this module is, so the command line sees their laws.
A law with a C kernel (its spec's ``c_model``) exports as an FMU and runs natively like the built-in ones: adding a
law touches its module, its C file and its registration.
"""

from __future__ import annotations

import importlib
import os
from collections.abc import Mapping
from types import MappingProxyType
from typing import Any

from nonholo_ctrl.description import LawSpec, PlantSpec
from nonholo_ctrl.laws import baselines, chained, circle, path_follower, teel_murray_walsh, trailer
from nonholo_ctrl.models import car_trailers, unicycle
from nonholo_ctrl.models import chained as chained_model

_LAWS: dict[str, LawSpec] = {s.name: s for s in (
    circle.SPEC, path_follower.SPEC, chained.SPEC, trailer.SPEC, baselines.POMET_SPEC, baselines.POLAR_SPEC,
    teel_murray_walsh.SPEC)}
_PLANTS: dict[str, PlantSpec] = {s.name: s for s in (
    unicycle.SPEC, unicycle.DYNAMIC_SPEC, car_trailers.SPEC, chained_model.SPEC)}
#: name -> spec of every registered law (read-only; :func:`register` adds one)
LAWS: Mapping[str, LawSpec] = MappingProxyType(_LAWS)
#: name -> spec of every registered plant (read-only; :func:`register` adds one)
PLANTS: Mapping[str, PlantSpec] = MappingProxyType(_PLANTS)
#: the environment variable naming the modules imported with the registry (comma-separated)
PLUGINS_VARIABLE = "NONHOLO_CTRL_PLUGINS"


def register(spec: LawSpec | PlantSpec) -> LawSpec | PlantSpec:
    """Add a law or plant to the registry (called by its module when it is imported).

    Parameters
    ----------
    spec : LawSpec or PlantSpec
        The spec; its name must be new (registering the same spec again is allowed).

    Returns
    -------
    LawSpec or PlantSpec
        ``spec``.

    Raises
    ------
    ValueError
        If another spec of that name is registered, or a law names a plant that is not.
    """
    table: dict[str, Any] = _LAWS if isinstance(spec, LawSpec) else _PLANTS
    if table.get(spec.name, spec) is not spec:
        raise ValueError(f"{spec.name!r} is registered already")
    if isinstance(spec, LawSpec):
        unknown = [p for p in spec.plants if p not in _PLANTS]
        if unknown:
            raise ValueError(f"law {spec.name!r} drives unregistered plant(s) {unknown}")
    table[spec.name] = spec
    return spec


def unregister(name: str) -> None:
    """Remove a law or plant added by :func:`register` (the built-in ones stay).

    Parameters
    ----------
    name : str
        Its registry name.

    Raises
    ------
    ValueError
        For a built-in or unknown name.
    """
    if name in _BUILT_IN or (name not in _LAWS and name not in _PLANTS):
        raise ValueError(f"{name!r} is not a registered plug-in")
    _LAWS.pop(name, None)
    _PLANTS.pop(name, None)


def load_plugins(modules: str | None = None) -> list[str]:
    """Import the modules that register further laws and plants.

    Parameters
    ----------
    modules : str, optional
        Comma-separated module names; default: the environment variable :data:`PLUGINS_VARIABLE`.

    Returns
    -------
    list of str
        The modules imported.

    Raises
    ------
    ImportError
        If one cannot be imported.
    """
    text = os.environ.get(PLUGINS_VARIABLE, "") if modules is None else modules
    names = [m.strip() for m in text.split(",") if m.strip()]
    for module in names:
        importlib.import_module(module)
    return names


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


_BUILT_IN = frozenset(_LAWS) | frozenset(_PLANTS)
load_plugins()
