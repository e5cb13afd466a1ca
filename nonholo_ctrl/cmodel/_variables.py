"""The variables of an FMU: one float64 each, value reference = position (0 is time), and their C names."""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

INDEPENDENT, INPUT, OUTPUT, TUNABLE, FIXED, LOCAL, CONSTANT = range(7)
KIND_NAMES = ("independent", "input", "output", "tunable", "fixed", "local", "constant")


#: FMI types of a variable (all stored as float64 in the C layer): FMI 2.0 name, FMI 3.0 name, C code (T_*)
TYPES = {"Real": ("Real", "Float64", 0), "Integer": ("Integer", "Int32", 1), "Boolean": ("Boolean", "Boolean", 2)}


@dataclass(frozen=True)
class Variable:
    """One FMU variable; ``start`` is None for calculated ones (outputs of laws, local states). ``minimum`` and
    ``maximum`` (None: unbounded) are the XML's min/max, also checked by the C layer for parameters; ``type`` one
    of :data:`TYPES`."""

    name: str
    kind: int
    start: float | None
    unit: str = ""
    description: str = ""
    minimum: float | None = None
    maximum: float | None = None
    type: str = "Real"

    @property
    def c_name(self) -> str:
        """C identifier of the value-reference macro: ``wheel_gains[1]`` -> ``wheel_gains_1``."""
        return re.sub(r"_+$", "", re.sub(r"\W+", "_", self.name))


def expand(name: str, value, kind: int, unit: str, description: str,
           bounds: tuple[float | None, float | None] = (None, None)) -> list[Variable]:
    """A scalar as one variable, an array as ``name[i]`` / ``name[i,j]`` (structured naming, 1-based); ``bounds``
    (the registry's, None for unbounded) become every element's min/max."""
    arr = np.asarray(value, dtype=float)
    lo, hi = (None if b is None else float(b) for b in bounds)
    if arr.ndim == 0:
        return [Variable(name, kind, float(arr), unit, description, lo, hi)]
    columns = unit.split(", ") if ", " in unit else None  # e.g. "m, m, rad" for rows of configurations
    out = []
    for idx in np.ndindex(arr.shape):
        label = ",".join(str(i + 1) for i in idx)
        u = columns[idx[-1]] if columns and len(columns) == arr.shape[-1] else ("" if columns else unit)
        out.append(Variable(f"{name}[{label}]", kind, float(arr[idx]), u, description, lo, hi))
    return out
