"""The variables of an FMU: one float64 each, value reference = position (0 is time), and their C names."""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

INDEPENDENT, INPUT, OUTPUT, TUNABLE, FIXED, LOCAL, CONSTANT = range(7)
KIND_NAMES = ("independent", "input", "output", "tunable", "fixed", "local", "constant")


@dataclass(frozen=True)
class Variable:
    """One FMU variable; ``start`` is None for calculated ones (outputs of laws, local states)."""

    name: str
    kind: int
    start: float | None
    unit: str = ""
    description: str = ""

    @property
    def c_name(self) -> str:
        """C identifier of the value-reference macro: ``wheel_gains[1]`` -> ``wheel_gains_1``."""
        return re.sub(r"_+$", "", re.sub(r"\W+", "_", self.name))


def expand(name: str, value, kind: int, unit: str, description: str) -> list[Variable]:
    """A scalar as one variable, an array as ``name[i]`` / ``name[i,j]`` (structured naming, 1-based)."""
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        return [Variable(name, kind, float(arr), unit, description)]
    columns = unit.split(", ") if ", " in unit else None  # e.g. "m, m, rad" for rows of configurations
    out = []
    for idx in np.ndindex(arr.shape):
        label = ",".join(str(i + 1) for i in idx)
        u = columns[idx[-1]] if columns and len(columns) == arr.shape[-1] else ("" if columns else unit)
        out.append(Variable(f"{name}[{label}]", kind, float(arr[idx]), u, description))
    return out
