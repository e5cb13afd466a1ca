"""The one place where campaigns learn about laws and plants: names, parameters (defaults, bounds) and
construction, all read from :mod:`nonholo_ctrl.registry`."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from nonholo_ctrl.description import Param
from nonholo_ctrl.protocol import Controller, Plant
from nonholo_ctrl.registry import LAWS, PLANTS, law_spec, plant_for, plant_spec


def law_names() -> tuple[str, ...]:
    """The registered law names.

    Returns
    -------
    tuple of str
        In registry order.
    """
    return tuple(LAWS)


def plant_names() -> tuple[str, ...]:
    """The registered plant names.

    Returns
    -------
    tuple of str
        In registry order.
    """
    return tuple(PLANTS)


def law_params(name: str) -> Mapping[str, Param]:
    """The parameters of a law.

    Parameters
    ----------
    name : str
        The law's registry name.

    Returns
    -------
    Mapping of str to Param
        Its :class:`~nonholo_ctrl.description.Param` table.

    Raises
    ------
    ValueError
        For an unknown law.
    """
    return law_spec(name).params


def plant_params(name: str) -> Mapping[str, Param]:
    """The parameters of a plant.

    Parameters
    ----------
    name : str
        The plant's registry name.

    Returns
    -------
    Mapping of str to Param
        The plant's registry parameters (``plant_spec(name).params``).

    Raises
    ------
    ValueError
        If ``name`` is not a registered plant.
    """
    return plant_spec(name).params


def law_plants(name: str) -> tuple[str, ...]:
    """The plants a law drives.

    Parameters
    ----------
    name : str
        The law's registry name (e.g. "trailer").

    Returns
    -------
    tuple of str
        Plant names, the law's default first.
    """
    return tuple(law_spec(name).plants)


def bounds_error(param: Param, value: object) -> str | None:
    """Why a scalar value is outside a parameter's bounds or choices.

    Parameters
    ----------
    param : Param
        The parameter.
    value : object
        The value.

    Returns
    -------
    str or None
        The reason ("must be ..., got ..."); None if it is inside or not a scalar.
    """
    if param.choices:
        return None if value in param.choices else f"must be {param.describe_bounds()}, got {value!r}"
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return None
    return None if param.admits(value) else f"must be {param.describe_bounds()}, got {value!r}"


def build_law(name: str, params: dict[str, Any]) -> Controller:
    """Build a law.

    Parameters
    ----------
    name : str
        The law's registry name.
    params : dict
        The law's constructor keywords (registry defaults and examples fill the rest).

    Returns
    -------
    Controller
        The law.
    """
    return law_spec(name).build(**params)


def build_plant(name: str, params: dict[str, Any], law_name: str, law: Controller) -> Plant:
    """Build a plant for a law; the structural parameters the law fixes (trailer lengths, the chained dimension) come
    from the registry.

    Parameters
    ----------
    name : str
        The plant's registry name.
    params : dict
        The plant's constructor keywords (fixed and swept).
    law_name : str
        The law's registry name (unused: the registry finds the law's spec from the instance).
    law : Controller
        The law it is driven by.

    Returns
    -------
    Plant
        The plant.
    """
    del law_name  # the registry finds the law's spec from the instance
    return plant_for(law, name, **params)
