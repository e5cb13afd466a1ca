"""Which public names of nonholo_ctrl lack a numpydoc Parameters/Returns section (read by tests/test_docs.py)."""

from __future__ import annotations

import importlib
import inspect
import pkgutil
import warnings
from collections.abc import Iterator
from types import ModuleType

import numpydoc.docscrape as docscrape

import nonholo_ctrl


def public_modules(package: ModuleType = nonholo_ctrl) -> list[ModuleType]:
    """Every module of ``package`` whose dotted name has no component starting with an underscore."""
    mods = [package]
    for info in pkgutil.walk_packages(package.__path__, package.__name__ + "."):
        if any(part.startswith("_") for part in info.name.split(".")):
            continue
        mods.append(importlib.import_module(info.name))
    return mods


def public_names(module: ModuleType) -> list[str]:
    """``__all__`` where the module declares it, else the functions and classes it defines without a leading _."""
    if hasattr(module, "__all__"):
        return list(module.__all__)
    return [n for n, obj in vars(module).items()
            if not n.startswith("_") and (inspect.isfunction(obj) or inspect.isclass(obj))
            and getattr(obj, "__module__", None) == module.__name__]


def _takes_parameters(func) -> bool:
    try:
        sig = inspect.signature(func)
    except (TypeError, ValueError):
        return False
    return any(p.name not in ("self", "cls") for p in sig.parameters.values())


def _returns_value(func) -> bool:
    try:
        ann = inspect.signature(func).return_annotation
    except (TypeError, ValueError):
        return True
    return ann not in (None, "None", type(None)) and not (isinstance(ann, str) and ann.startswith("NoReturn"))


def missing_sections(obj) -> list[str]:
    """The numpydoc sections ``obj`` (a function or a class) needs and lacks: 'Parameters' and/or 'Returns'."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        if inspect.isclass(obj):
            doc = docscrape.ClassDoc(obj, config={"show_class_members": False})
            # a constructor written in the package (or generated for a dataclass there) needs its parameters
            # documented; inherited ones (exceptions, protocols, named tuples) do not
            init = obj.__init__
            own = getattr(init, "__module__", None) or ""
            documented = doc["Parameters"] or doc["Attributes"]
            if own.startswith("nonholo_ctrl") and _takes_parameters(init) and not documented:
                return ["Parameters"]
            return []
        doc = docscrape.FunctionDoc(obj, config={})
    out = []
    if _takes_parameters(obj) and not doc["Parameters"]:
        out.append("Parameters")
    if _returns_value(obj) and not (doc["Returns"] or doc["Yields"]):
        out.append("Returns")
    return out


def audit() -> Iterator[tuple[str, list[str]]]:
    """(dotted name of the defining module + qualname, missing sections) for every public function and class."""
    seen: set[str] = set()
    for module in public_modules():
        for name in public_names(module):
            obj = getattr(module, name)
            if not (inspect.isfunction(obj) or inspect.isclass(obj)):
                continue
            key = f"{obj.__module__}.{obj.__qualname__}"
            if key in seen:
                continue
            seen.add(key)
            missing = missing_sections(obj)
            if missing:
                yield key, missing
