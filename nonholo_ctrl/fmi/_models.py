"""Per-model FMU descriptions: variables, C source and the structural constants written into config.h.

A description is built from a law or plant instance (the registry's ``build``) and its spec (:mod:`._spec`):
inputs and outputs carry the spec's signal names, a law's goal becomes the tunable parameters goal_x, goal_y,
goal_theta, tunable parameters keep their names, structural ones become constants (fixed at export), a plant's
initial state the fixed parameters ``<state>_start``, and a law's controller state ``xc`` local variables.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from nonholo_ctrl.fmi import _spec
from nonholo_ctrl.fmi._variables import CONSTANT, FIXED, INDEPENDENT, INPUT, LOCAL, OUTPUT, TUNABLE, Variable, expand


@dataclass
class FmuModel:
    """What the exporter needs: identifier, variables (index = value reference), C files, config.h extras."""

    name: str
    is_law: bool
    variables: list[Variable]
    sources: tuple[str, ...]  # model C files under fmu/models
    defines: list[str] = field(default_factory=list)  # extra lines of config.h (structural constants)
    generated: dict[str, str] = field(default_factory=dict)  # extra source files written at export: name -> text
    description: str = ""

    def names(self, kind: int) -> list[str]:
        """Names of the variables of one kind."""
        return [v.name for v in self.variables if v.kind == kind]


def _c_array(name: str, values, fmt: str = "%.17g", ctype: str = "double") -> str:
    flat = np.asarray(values, dtype=float).reshape(-1)
    body = ", ".join(fmt % v for v in flat) if flat.size else "0"
    return f"static const {ctype} {name}[{max(flat.size, 1)}] = {{{body}}};"


def _signals(names, units, kind: int, desc: str) -> list[Variable]:
    start = 0.0 if kind == INPUT else None
    return [Variable(n, kind, start, u, desc) for n, u in zip(names, units, strict=True)]


def _tunables(spec: _spec.Spec, obj, skip=()) -> list[Variable]:
    out: list[Variable] = []
    for p in spec.params.values():
        if p.kind == _spec.TUNABLE and p.name not in skip and p.name != "goal":
            out += expand(p.name, getattr(obj, p.name), TUNABLE, p.unit, p.description)
    return out


def _law_base(spec: _spec.Spec, obj, locals_: list[Variable], skip=()) -> list[Variable]:
    time = Variable("time", INDEPENDENT, None, "s", "simulation time")
    ins = _signals(spec.inputs(obj), spec.units_in(obj), INPUT, "measured")
    outs = _signals(spec.outputs(obj), spec.units_out(obj), OUTPUT, "commanded, held over the next step")
    goal = []
    if spec.has_goal:
        for label, value, unit in zip(("goal_x", "goal_y", "goal_theta"), obj.goal, ("m", "m", "rad"), strict=True):
            goal.append(Variable(label, TUNABLE, float(value), unit, "goal configuration (4.2)"))
    return [time, *ins, *outs, *goal, *_tunables(spec, obj, skip), *locals_]


def _plant_base(spec: _spec.Spec, obj, consts: list[Variable]) -> list[Variable]:
    time = Variable("time", INDEPENDENT, None, "s", "simulation time")
    ins = _signals(spec.inputs(obj), spec.units_in(obj), INPUT, "applied input, held over the step")
    out_names = spec.outputs(obj)
    outs = _signals(out_names, spec.units_out(obj), OUTPUT, "state")
    units = dict(zip(out_names, spec.units_out(obj), strict=True)) | _spec.STATE_UNITS
    extra = [Variable(s, LOCAL, None, units.get(s, ""), "state") for s in spec.states(obj) if s not in out_names]
    starts = [Variable(f"{s}_start", FIXED, 0.0, units.get(s, ""), f"initial {s}") for s in spec.states(obj)]
    return [time, *ins, *outs, *extra, *starts, *_tunables(spec, obj), *consts]


def circle(obj) -> FmuModel:
    """(3.22)-(3.23) / (4.10)-(4.11)."""
    return FmuModel("circle", True, _law_base(_spec.LAWS["circle"], obj, []), ("circle.c",),
                    description="circle-based posture stabiliser (4.10)-(4.11) of Sordalen (1993)")


def polar(obj) -> FmuModel:
    """The polar-coordinate law; ``reverse`` is structural (a compile-time switch)."""
    reflect = 1.0 if obj.reverse == "reflect" else 0.0
    consts = [Variable("reverse_reflect", CONSTANT, reflect, "", "reverse branch: 0 flip, 1 reflect (structural)")]
    return FmuModel("polar", True, _law_base(_spec.LAWS["polar"], obj, consts), ("polar.c",),
                    defines=[f"#define REVERSE_REFLECT {int(reflect)}"],
                    description="polar-coordinate posture law (Astolfi 1996)")


def pomet(obj) -> FmuModel:
    """Pomet's time-varying law of section 3.4.5."""
    return FmuModel("pomet", True, _law_base(_spec.LAWS["pomet"], obj, []), ("pomet.c",),
                    description="time-varying law of Pomet et al. (1992), section 3.4.5")


def unicycle(obj) -> FmuModel:
    """The cart (3.1) with wheel gains, exact hold."""
    return FmuModel("unicycle", False, _plant_base(_spec.PLANTS["unicycle"], obj, []), ("unicycle.c",),
                    description="kinematic cart (3.1), exact zero-order-hold step")


LAW_MODELS: dict[str, Callable[[object], FmuModel]] = {"circle": circle, "polar": polar, "pomet": pomet}
PLANT_MODELS: dict[str, Callable[[object], FmuModel]] = {"unicycle": unicycle}


def describe(name: str, **params) -> tuple[FmuModel, object]:
    """The FMU description and the Python instance of law or plant ``name`` with ``params``."""
    if name in LAW_MODELS:
        spec, make = _spec.LAWS[name], LAW_MODELS[name]
    elif name in PLANT_MODELS:
        spec, make = _spec.PLANTS[name], PLANT_MODELS[name]
    else:
        known = sorted(LAW_MODELS) + sorted(PLANT_MODELS)
        raise ValueError(f"no FMU for {name!r}; available: {', '.join(known)}")
    obj = spec.build(**params)
    return make(obj), obj
