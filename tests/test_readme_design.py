"""The README's design section names only layers that exist, and every package module is in the layering."""

from __future__ import annotations

import importlib
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def design_section() -> str:
    text = (ROOT / "README.md").read_text()
    return text[text.index("## Design"):]


def layer_names() -> list[str]:
    layers = design_section().split("- **Layers**", 1)[1].split("\n- ", 1)[0]
    return re.findall(r"`([a-z_]+)`", layers)


def test_every_layer_named_in_the_readme_exists():
    names = layer_names()
    assert {"geometry", "models", "laws", "registry", "loop", "simulate", "analysis", "blocks"} <= set(names)
    for name in names:
        importlib.import_module(f"nonholo_ctrl.{name}")


def test_every_module_of_the_package_is_in_a_layer_named_there():
    names = set(layer_names())
    package = ROOT / "nonholo_ctrl"
    top = {p.stem for p in package.glob("*.py") if not p.stem.startswith("_")}
    top |= {p.name for p in package.iterdir() if p.is_dir() and (p / "__init__.py").exists()}
    missing = sorted(top - names)
    assert not missing, f"modules not placed in the README's layers: {missing}"
