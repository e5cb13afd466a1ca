"""The API reference pages (docs/api/<module>.rst), written by conf.py before Sphinx reads the sources.

Sphinx's recursive autosummary resolves ``nonholo_ctrl.simulate`` to the function the package re-exports under
that name (likewise ``nonholo_ctrl.blocks.fmu``), so the module pages are written here instead: one page per
public module (the audit's list) with ``automodule``, a toctree of its sub-modules and autosummary tables (with
``:toctree:``, one generated page per function and class) of the names it defines, plus those of its ``__all__``
that a private module defines (``blocks._core.law_block`` is documented as ``nonholo_ctrl.blocks.law_block``).
Names re-exported from another public module are listed in a table that links to their own page.
"""

from __future__ import annotations

import inspect
import shutil
from pathlib import Path
from types import ModuleType

from nonholo_docs_audit import public_modules, public_names

__all__ = ["write_api_pages"]


def _kind(obj: object) -> str | None:
    if inspect.isclass(obj):
        return "Exceptions" if issubclass(obj, BaseException) else "Classes"
    if inspect.isfunction(obj):
        return "Functions"
    return None


def _members(module: ModuleType) -> tuple[dict[str, list[str]], list[str]]:
    """({kind: names documented on this page}, [canonical names re-exported from other public modules])."""
    own: dict[str, list[str]] = {"Classes": [], "Functions": [], "Exceptions": []}
    elsewhere: list[str] = []
    for name in public_names(module):
        obj = getattr(module, name, None)
        kind = _kind(obj)
        if kind is None:
            continue
        home = obj.__module__
        private_home = any(part.startswith("_") for part in home.split("."))
        if home == module.__name__ or (private_home and home.startswith(module.__name__ + ".")):
            own[kind].append(name)
        else:  # relative to this module where possible (autosummary refuses the current module's prefix)
            full = f"{home}.{obj.__qualname__}"
            prefix = module.__name__ + "."
            elsewhere.append(full[len(prefix):] if full.startswith(prefix) else full)
    return own, elsewhere


def module_page(module: ModuleType, children: list[str]) -> str:
    """The reST of one module page."""
    name = module.__name__
    lines = [name.replace("_", r"\_"), "=" * (len(name) + name.count("_")), "", f".. automodule:: {name}", "",
             f".. currentmodule:: {name}", ""]
    if children:
        lines += [".. rubric:: Modules", "", ".. toctree::", "   :maxdepth: 1", ""]
        lines += [f"   {c}" for c in children] + [""]
    own, elsewhere = _members(module)
    for kind, names in own.items():
        if names:
            lines += [f".. rubric:: {kind}", "", ".. autosummary::", "   :toctree: .", ""]
            lines += [f"   {n}" for n in names] + [""]
    if elsewhere:
        lines += [".. rubric:: Re-exported here", "", ".. autosummary::", ""]
        lines += [f"   {n}" for n in elsewhere] + [""]
    return "\n".join(lines)


def write_api_pages(folder: Path) -> list[str]:
    """Write every module page into ``folder`` (emptied first); returns the module names, top level first."""
    shutil.rmtree(folder, ignore_errors=True)
    folder.mkdir(parents=True)
    modules = public_modules()
    names = [m.__name__ for m in modules]
    for module in modules:
        children = [n for n in names if n.rpartition(".")[0] == module.__name__]
        (folder / f"{module.__name__}.rst").write_text(module_page(module, children))
    return names
