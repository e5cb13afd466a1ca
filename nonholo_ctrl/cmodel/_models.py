"""FMU descriptions built from a law's or plant's own description: one generic builder, no per-law recipe.

:func:`model_of` reads the instance's registry spec (its ``Param`` table) and what the spec's ``c_model`` says about
its C kernel (:class:`~nonholo_ctrl.description.CModel`): inputs and outputs are the signals of that law, with its
units and descriptions; a law's goal becomes the tunable parameters goal_x, goal_y, goal_theta; numeric tunable
parameters keep their names (vectors as ``name[i]``) with their bounds as min/max; numeric structural ones become
constants (fixed at export); a plant's initial state the fixed parameters ``<state>_start``; and a law's controller
state local variables, advanced by doStep. config.h receives the kernel's constants and the generated state layout
(``XC_<name>``, ``VR_XC``, ``VR_Q``, with compile-time checks that the layout is contiguous), ``params.h`` the
parameter checks generated from the bounds, and ``generated.h`` the C printed from the law's sympy programs.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from nonholo_ctrl import registry
from nonholo_ctrl.cmodel import _codegen
from nonholo_ctrl.cmodel._variables import (
    CONSTANT,
    FIXED,
    INDEPENDENT,
    INPUT,
    KIND_NAMES,
    LOCAL,
    OUTPUT,
    TUNABLE,
    TYPES,
    Variable,
    expand,
)
from nonholo_ctrl.description import STRUCTURAL, CModel, Constant, LawSpec, Param, PlantSpec, Signal, names

#: |goal_x|, |goal_y| (m) and |goal_theta| (rad) of a law FMU: beyond, the goal-frame terms of (4.2) lose every
#: digit of the vehicle's offset (and overflow towards 1e308); the XML's min/max, refused by the FMU
GOAL_LIMIT = 1e6
GOAL_VARIABLES = (("goal_x", "m"), ("goal_y", "m"), ("goal_theta", "rad"))


@dataclass
class FmuModel:
    """What the exporter needs: identifier, variables (index = value reference), C files, config.h extras."""

    name: str
    is_law: bool
    variables: list[Variable]
    sources: tuple[str, ...]  # model C files: names under the C tree's models/, or paths
    defines: list[str] = field(default_factory=list)  # extra lines of config.h (structural constants)
    generated: dict[str, str] = field(default_factory=dict)  # extra source files written at export: name -> text
    description: str = ""
    #: tunable parameters a law's outputs never read at initialization (not listed as initial dependencies)
    init_free: tuple[str, ...] = ()
    #: output -> tunable parameters that output never reads (its formula does not contain them)
    unread: dict[str, tuple[str, ...]] = field(default_factory=dict)

    def names(self, kind: int) -> list[str]:
        """Names of the variables of one kind."""
        return [v.name for v in self.variables if v.kind == kind]

    def output_dependencies(self, output: str) -> list[str]:
        """The knowns ``output`` depends on at a communication point: a law's every input (direct feedthrough),
        none for a plant (its outputs are its state, advanced by doStep)."""
        return self.names(INPUT) if self.is_law else []

    def initial_dependencies(self, output: str) -> list[str]:
        """The knowns ``output`` depends on in initialization mode: a law's inputs and the tunable parameters its
        output function reads at the start (all but ``init_free`` and the output's ``unread``); a plant's output
        ``s`` on ``s_start``."""
        if not self.is_law:
            return [f"{output}_start"] if f"{output}_start" in self.names(FIXED) else []
        skip = set(self.init_free) | set(self.unread.get(output, ()))
        return self.names(INPUT) + [n for n in self.names(TUNABLE) if n not in skip]


def spec_of(obj: object) -> tuple[LawSpec | PlantSpec, bool]:
    """The registry spec of a law or plant instance (by its exact class) and whether it is a law.

    Parameters
    ----------
    obj : object
        A law or plant instance.

    Returns
    -------
    tuple
        (spec, is_law).

    Raises
    ------
    ValueError
        If its class is not registered.
    """
    for specs, is_law in ((registry.LAWS, True), (registry.PLANTS, False)):
        for spec in specs.values():
            if type(obj) is spec.cls:
                return spec, is_law
    raise ValueError(f"{type(obj).__name__} is neither a registered law nor a registered plant")


def exportable() -> tuple[tuple[str, ...], tuple[str, ...]]:
    """The registered laws and plants that have a C kernel (a spec's ``c_model``).

    Returns
    -------
    tuple
        (law names, plant names), sorted.
    """
    return (tuple(sorted(n for n, s in registry.LAWS.items() if s.c_model is not None)),
            tuple(sorted(n for n, s in registry.PLANTS.items() if s.c_model is not None)))


def _numeric(value: object) -> bool:
    if value is None or isinstance(value, str):
        return False
    try:
        np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        return False
    return True


def _signals(signals: Sequence[Signal], kind: int, prefix: str = "") -> list[Variable]:
    start = 0.0 if kind == INPUT else None
    return [Variable(s.name, kind, start, s.unit, f"{prefix}{s.description}") for s in signals]


def _check_signals(spec: LawSpec | PlantSpec, c: CModel, obj: Any, is_law: bool) -> None:
    """The kernel's signals are the instance's, in order (the C state layout is the Python ``state_names``)."""
    pairs = (("inputs", c.inputs, obj.measurement_names if is_law else obj.input_names),
             ("outputs", c.outputs, obj.command_names if is_law else obj.output_names),
             ("states", c.states, obj.state_names))
    for what, sigs, expected in pairs:
        if names(sigs) != tuple(expected):
            raise ValueError(f"the C model of {spec.name!r} lists {what} {list(names(sigs))}, the instance "
                             f"{list(expected)}")


def _parameters(spec: LawSpec | PlantSpec, c: CModel, obj: Any) -> tuple[list[tuple[Variable, Param]], list[Variable]]:
    """(tunable FMU parameters with their Param, structural constants) of the table's numeric parameters."""
    tunable: list[tuple[Variable, Param]] = []
    constants: list[Variable] = []
    for p in spec.params.values():
        if p.name == "goal" and getattr(spec, "has_goal", False):
            continue
        value = c.values[p.name] if p.name in c.values else getattr(obj, p.name, None)
        if not _numeric(value):
            continue
        if p.kind == STRUCTURAL:
            constants += expand(p.name, value, CONSTANT, p.unit, f"{p.description} (structural)")
        else:
            tunable += [(v, p) for v in expand(p.name, value, TUNABLE, p.unit, p.description, p.bounds)]
    for p, value in c.extra:
        constants += expand(p.name, value, CONSTANT, p.unit, p.description)
    return tunable, constants


def _goal(obj: Any) -> list[Variable]:
    return [Variable(label, TUNABLE, float(value), unit, "goal configuration (4.2)", -GOAL_LIMIT, GOAL_LIMIT)
            for (label, unit), value in zip(GOAL_VARIABLES, obj.goal, strict=True)]


def _unread(c: CModel, tunable: list[Variable]) -> dict[str, tuple[str, ...]]:
    """``c.unread`` with parameter names expanded to their FMU variables (``lambdas`` -> ``lambdas[1]``, ...)."""
    def expanded(name: str) -> list[str]:
        return [v.name for v in tunable if v.name == name or v.name.startswith(f"{name}[")] or [name]
    return {out: tuple(e for n in params for e in expanded(n)) for out, params in c.unread.items()}


def constant_lines(constant: Constant) -> list[str]:
    """The config.h lines of one constant: ``#define`` for a number, a ``static const`` array for an array.

    Parameters
    ----------
    constant : Constant
        The constant.

    Returns
    -------
    list of str
        Its lines.
    """
    arr = np.asarray(constant.value)
    note = f" /* {constant.description} */" if constant.description else ""
    integer = arr.dtype == bool or np.issubdtype(arr.dtype, np.integer)
    if arr.ndim == 0:
        text = str(int(arr)) if integer else repr(float(arr))
        return [f"#define {constant.name} {text}{note}"]
    flat = arr.reshape(-1)
    body = ", ".join(str(int(v)) if integer else f"{v:.17g}" for v in flat) if flat.size else "0"
    ctype = "int" if integer else "double"
    return [f"static const {ctype} {constant.name}[{max(flat.size, 1)}] = {{{body}}};{note}"]


def _block(prefix: str, base: str, variables: Sequence[Variable], suffix: str = "") -> list[str]:
    """``#define N_<prefix>`` and ``VR_<base>`` of a run of variables with a compile-time check of each member's
    place (``VR_<name> == VR_<base> + i``): the kernel may address them as ``m->v + VR_<base>``."""
    lines = [f"#define N_{prefix} {len(variables)}"]
    if not variables:
        return lines
    lines.append(f"#define VR_{base} VR_{variables[0].c_name}{suffix}")
    lines += [f"typedef char nh_layout_{base}_{i}[(VR_{v.c_name}{suffix} == VR_{base} + {i}u) ? 1 : -1];"
              for i, v in enumerate(variables)]
    return lines


def layout_lines(c: CModel, is_law: bool) -> list[str]:
    """The state layout of config.h: ``XC_<name>`` (a law's controller state, indices into xc), ``VR_XC``,
    ``VR_Q`` / ``VR_Q_START`` (a plant's state and its starts) and ``VR_IN`` (the inputs), each checked at compile
    time against the value references.

    Parameters
    ----------
    c : CModel
        The kernel's description.
    is_law : bool
        Whether it is a law's.

    Returns
    -------
    list of str
        The lines.
    """
    states = [Variable(s.name, LOCAL, None) for s in c.states]
    lines = ["/* state layout, generated from the model's description (state_names) */",
             *_block("IN", "IN", [Variable(s.name, INPUT, None) for s in c.inputs])]
    if is_law:
        lines += [f"#define XC_{v.c_name} {i}" for i, v in enumerate(states)] + _block("XC", "XC", states)
    else:
        lines += _block("Q", "Q", states) + _block("Q_START", "Q_START", states, "_start")[1:]
    return lines


def check_lines(checks: Sequence[tuple[Variable, Param]]) -> list[str]:
    """The C checks of the tunable parameters against their Param bounds, integrality and choices (``params.h``).

    Parameters
    ----------
    checks : sequence of (Variable, Param)
        Each FMU parameter and the table row it comes from.

    Returns
    -------
    list of str
        One ``bad += cs_check(...)`` line per checked parameter.
    """
    out = []
    for v, p in checks:
        x = f"m->v[VR_{v.c_name}]"
        conds = []
        lo, hi = p.bounds
        if lo is not None:
            conds.append(f"{x} {'>=' if p.closed else '>'} {float(lo)!r}")
        if hi is not None:
            conds.append(f"{x} {'<=' if p.closed else '<'} {float(hi)!r}")
        if p.integer:
            conds.append(f"{x} == rint({x})")
        if p.choices and all(_numeric(ch) for ch in p.choices):
            conds.append("(" + " || ".join(f"{x} == {float(ch)!r}" for ch in p.choices) + ")")
        if conds:
            what = "must be " + p.describe_bounds() + (" and an integer" if p.integer and not p.choices else "")
            out.append(f"    bad += cs_check(m, {' && '.join(conds)}, VR_{v.c_name}, \"{what}\");")
    return out


def model_of(obj: Any) -> FmuModel:
    """The FMU description of a registered law or plant instance, from its spec and its spec's ``c_model``.

    Parameters
    ----------
    obj : object
        The instance.

    Returns
    -------
    FmuModel
        Its variables, C kernel, config.h constants and layout, and generated files.

    Raises
    ------
    ValueError
        If the class is not registered or has no C kernel, if its description's signals differ from the
        instance's, or if the description refuses the instance (e.g. an f given as Python callables).
    """
    spec, is_law = spec_of(obj)
    if spec.c_model is None:
        raise ValueError(f"{spec.name!r} has no C kernel (its spec has no c_model)")
    c = spec.c_model(obj)
    _check_signals(spec, c, obj, is_law)
    time = Variable("time", INDEPENDENT, None, "s", "simulation time")
    tunable, constants = _parameters(spec, c, obj)
    params = [v for v, _ in tunable]
    if is_law:
        goal = _goal(obj) if getattr(spec, "has_goal", False) else []
        variables = [time, *_signals(c.inputs, INPUT, "measured: "),
                     *_signals(c.outputs, OUTPUT, "commanded, held over the next step: "), *goal, *params, *constants,
                     *_signals(c.states, LOCAL)]
    else:
        out_names = names(c.outputs)
        starts = [Variable(f"{s.name}_start", FIXED, 0.0, s.unit, f"initial {s.name}") for s in c.states]
        variables = [time, *_signals(c.inputs, INPUT, "applied input, held over the step: "),
                     *_signals(c.outputs, OUTPUT, "state: "),
                     *_signals([s for s in c.states if s.name not in out_names], LOCAL), *starts, *params, *constants]
    defines = [line for k in c.constants for line in constant_lines(k)] + layout_lines(c, is_law)
    generated = {"params.h": _codegen.params_h(spec.name, check_lines(tunable))}
    if c.functions:
        generated["generated.h"] = _codegen.generated_h(c.functions)
    source = c.source if isinstance(c.source, str) else str(Path(c.source).resolve())
    return FmuModel(spec.name, is_law, variables, (source,), defines=defines, generated=generated,
                    description=c.summary, init_free=c.init_free, unread=_unread(c, params))


def describe(name: str, **params: Any) -> tuple[FmuModel, object]:
    """The FMU description and the Python instance of law or plant ``name`` with ``params``.

    Parameters
    ----------
    name : str
        A registered law or plant with a C kernel.
    **params
        Its constructor's keywords (the registry fills the rest).

    Returns
    -------
    tuple
        (FmuModel, instance).

    Raises
    ------
    ValueError
        For a name without a C kernel (listing those that have one) or invalid parameters.
    """
    laws, plants = exportable()
    if name not in laws and name not in plants:
        raise ValueError(f"no FMU for {name!r}; available: {', '.join(laws + plants)}")
    obj = (registry.LAWS[name] if name in laws else registry.PLANTS[name]).build(**params)
    return model_of(obj), obj


def config_h(model: FmuModel, token: str, dt: float) -> str:
    """The ``config.h`` of a model: value references, names, kinds, types, starts and bounds of its variables, and
    its ``defines`` (the kernel's constants and state layout).

    Parameters
    ----------
    model : FmuModel
        The model.
    token : str
        The GUID / instantiation token.
    dt : float
        The default step size, s.

    Returns
    -------
    str
        The header's text.
    """
    lines = ["/* config.h of this FMU: written by nonholo_ctrl.cmodel (value references, starts, constants) */",
             "#ifndef NH_CONFIG_H", "#define NH_CONFIG_H", "",
             f'#define INSTANTIATION_TOKEN "{token}"', f"#define MODEL_DT {dt!r}",
             f"#define NV {len(model.variables)}u", ""]
    lines += [f"#define VR_{v.c_name} {vr}u /* {v.name} ({KIND_NAMES[v.kind]}) */"
              for vr, v in enumerate(model.variables)]
    names = ", ".join(f'"{v.name}"' for v in model.variables)
    kinds = ", ".join(str(v.kind) for v in model.variables)
    types = ", ".join(str(TYPES[v.type][2]) for v in model.variables)
    starts = ", ".join(repr(0.0 if v.start is None else float(v.start)) for v in model.variables)
    lows = ", ".join("-HUGE_VAL" if v.minimum is None else repr(float(v.minimum)) for v in model.variables)
    highs = ", ".join("HUGE_VAL" if v.maximum is None else repr(float(v.maximum)) for v in model.variables)
    lines += ["", "#include <math.h>", f"static const char *const VAR_NAMES[NV] = {{{names}}};",
              f"static const unsigned char VAR_KINDS[NV] = {{{kinds}}};",
              f"static const unsigned char VAR_TYPES[NV] = {{{types}}};",
              f"static const double VAR_START[NV] = {{{starts}}};",
              f"static const double VAR_MIN[NV] = {{{lows}}};", f"static const double VAR_MAX[NV] = {{{highs}}};",
              "", *model.defines, "", "#endif", ""]
    return "\n".join(lines)
