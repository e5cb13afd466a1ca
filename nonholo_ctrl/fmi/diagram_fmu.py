"""One standalone C FMU (FMI 2.0 / 3.0 Co-Simulation) of a python-control diagram: :func:`export_diagram`.

The diagram is flattened by :func:`~nonholo_ctrl.fmi.diagram.analyse`; its C is one sample of the whole diagram
(:func:`~nonholo_ctrl.fmi.diagram_c.diagram_step_c`) plus a unit per registry law or plant
(:func:`~nonholo_ctrl.fmi.diagram_c.registry_leaf_c`), wrapped by the shared co-simulation layer and FMI adapters
through an :class:`~nonholo_ctrl.cmodel._models.FmuModel` and :func:`~nonholo_ctrl.fmi.exporter.export_model`.

The FMU's variables, value reference = position: ``time``; the diagram's inputs and outputs under
python-control's labels; every block's parameters under their block-prefixed names (``law.k``,
``filter.A[0][1]``) in :attr:`~nonholo_ctrl.fmi.diagram.Diagram.parameters` order, tunable where python-control's
``params=`` changes them (and every LTI entry that cannot change the feedthrough), structural constants otherwise;
the states ``<block>.<state>`` as local variables and their fixed start parameters ``<block>.<state>_start``.
At a communication point t_k the outputs are the diagram's y_k = h(x_k, u_k); doStep advances x_{k+1} =
f(x_k, u_k) (python-control's discrete-time convention). ModelStructure: every output depends on the inputs of
:attr:`~nonholo_ctrl.fmi.diagram.Diagram.dependencies`; at initialization also on the parameters and starts of
the blocks it reads within the sample. A measurement_noise block draws numpy's normals in C (``nh_noise.h``, shipped
in the FMU's sources with ``nh_zig_tables.h``, the ziggurat tables read from the installed numpy at export by
:mod:`~nonholo_ctrl.cmodel._ziggurat`): its seed is fixed at export, its ``<block>.sigma[i]`` are tunable (minimum 0).
"""

from __future__ import annotations

import dataclasses
import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import control as ct

from nonholo_ctrl._validation import finite
from nonholo_ctrl.cmodel import _ziggurat
from nonholo_ctrl.cmodel._models import FmuModel
from nonholo_ctrl.cmodel._variables import CONSTANT, FIXED, INDEPENDENT, INPUT, LOCAL, OUTPUT, TUNABLE, Variable
from nonholo_ctrl.fmi.diagram import Diagram, DiagramError, Leaf, Source, analyse, scalars
from nonholo_ctrl.fmi.diagram_c import RegistryLeaf, c_prefix, diagram_step_c, registry_leaf, registry_leaf_c
from nonholo_ctrl.fmi.exporter import C_ROOT

__all__ = ["DiagramModel", "diagram_model", "export_diagram"]


@dataclass
class DiagramModel(FmuModel):
    """An :class:`~nonholo_ctrl.cmodel._models.FmuModel` of a diagram, with its dependencies given per output.

    Parameters
    ----------
    name, is_law, variables, sources, defines, generated, description, init_free, unread
        As :class:`~nonholo_ctrl.cmodel._models.FmuModel` (``is_law`` True: the states are discrete locals).
    outputs_on : dict of str to list of str, default {}
        Output -> the inputs it reads within a sample (ModelStructure/Outputs).
    initial_on : dict of str to list of str, default {}
        Output -> the inputs, parameters and starts it reads in initialization mode (InitialUnknowns).
    """

    outputs_on: dict[str, list[str]] = field(default_factory=dict)
    initial_on: dict[str, list[str]] = field(default_factory=dict)
    #: the XML's variableNamingConvention: python-control's names (``filter.A[0][1]``) are not FMI "structured"
    naming = "flat"

    def output_dependencies(self, output: str) -> list[str]:
        """The inputs ``output`` reads within a sample (:attr:`Diagram.dependencies`).

        Parameters
        ----------
        output : str
            An output's name.

        Returns
        -------
        list of str
            Input names.
        """
        return list(self.outputs_on[output])

    def initial_dependencies(self, output: str) -> list[str]:
        """The inputs, tunable parameters and state starts ``output`` reads in initialization mode.

        Parameters
        ----------
        output : str
            An output's name.

        Returns
        -------
        list of str
            Variable names.
        """
        return list(self.initial_on[output])


#: the blocks whose tunable vector parameter has the lower bound 0
_NON_NEGATIVE = {"rate_limiter": "rates", "measurement_noise": "sigma"}


def _identifier(name: str) -> str:
    ident = re.sub(r"\W", "_", name)
    return ident if re.match(r"[A-Za-z_]", ident) else f"diagram_{ident}"


def _tunable(leaf: Leaf, mapped_params: Mapping[str, int] | None) -> set[str]:
    """The scalar parameter names of a leaf that the FMU exposes as tunable."""
    if leaf.kind == "lti":
        return {k for k in leaf.params if not (".D[" in k and leaf.params[k] == 0.0)}  # zero D: the structure
    if leaf.kind in ("law", "plant"):
        return set(mapped_params or ())
    return {k for p in leaf.tunable if p in leaf.params for k in scalars(p, leaf.params[p])}


def _reads_at_start(diagram: Diagram, own: list[set[str]]) -> tuple[set[str], ...]:
    """For every output, the inputs, parameters and starts it reads in initialization mode."""
    direct: dict[tuple[int, int], set[str]] = {}

    def of(terms: tuple[Source, ...]) -> set[str]:
        found: set[str] = set()
        for s in terms:
            found |= {diagram.inputs[s.signal]} if s.leaf is None else direct[(s.leaf, s.signal)]
        return found

    for b in diagram.order:
        leaf = diagram.leaves[b]
        for i, reads in enumerate(leaf.feedthrough):
            direct[(b, i)] = own[b].union(*(of(leaf.wiring[j]) for j in reads))
    return tuple(of(w) for w in diagram.output_wiring)


def _diagram_c(diagram: Diagram, offsets: dict[str, int], checks: list[str]) -> str:
    n_x, n_y = diagram.nstates, len(diagram.outputs)
    return "\n".join([
        "/* The diagram FMU's model: one sample of the diagram (generated by nonholo_ctrl.fmi.diagram_fmu) */",
        '#include "cosim.h"', "#include <string.h>", diagram_step_c(diagram),
        *(f"#define DG_{k} {v}u" for k, v in offsets.items()),
        f"#define DG_NX {n_x}u", f"#define DG_NY {n_y}u", "",
        "void nh_leaf_log(const void *owner, const char *name, double value, const char *what) {",
        '    cs_log((const Instance *)owner, NH_ERROR, "logStatusError", "invalid parameter %s = %.17g: %s", name, '
        "value, what);", "}", "",
        "int model_validate(Instance *m) {", "    int bad = 0;", "    (void)m;",
        *(f"    bad += {c};" for c in checks), "    return bad;", "}", "",
        "void model_start(Instance *m) {",
        "    memcpy(m->v + DG_X, m->v + DG_X0, DG_NX * sizeof(double));" if n_x else "    (void)m;", "}", "",
        "Status model_outputs(Instance *m) {", f"    double xn[{max(n_x, 1)}];",
        "    diagram_step(cs_time(m), m->v + DG_X, m->v + DG_U, m->v + DG_P, m->v + DG_Y, xn);", "    return NH_OK;",
        "}", "",
        "Status model_step(Instance *m, double t, double h) {", f"    double y[{max(n_y, 1)}], xn[{max(n_x, 1)}];",
        "    (void)h;", "    diagram_step(t, m->v + DG_X, m->v + DG_U, m->v + DG_P, y, xn);",
        "    memcpy(m->v + DG_X, xn, DG_NX * sizeof(double));" if n_x else "", "    return NH_OK;", "}", ""])


def diagram_model(diagram: Diagram, name: str | None = None, values: Mapping[str, float] | None = None) \
        -> DiagramModel:
    """The FMU description (variables, generated C, dependencies) of a flattened diagram.

    Parameters
    ----------
    diagram : Diagram
        What :func:`~nonholo_ctrl.fmi.diagram.analyse` returned.
    name : str, optional
        The model identifier (default: the diagram's name, as a C identifier).
    values : mapping of str to float, optional
        Start values of parameters (``law.k``) and state starts (``<block>.<state>_start``).

    Returns
    -------
    DiagramModel
        The description :func:`~nonholo_ctrl.fmi.exporter.export_model` compiles.

    Raises
    ------
    DiagramError
        For two variables with the same C name, one line naming them.
    ValueError
        For an unknown or structural name in ``values`` or a value that is not finite.
    """
    ident = _identifier(name or str(diagram.system.name))
    mapped = {b: registry_leaf(leaf) for b, leaf in enumerate(diagram.leaves) if leaf.kind in ("law", "plant")}
    tunable = set().union(*(_tunable(leaf, mapped[b].params if b in mapped else None)
                            for b, leaf in enumerate(diagram.leaves)))
    unit = _signal_units(mapped.values(), (*diagram.inputs, *diagram.outputs))
    variables = [Variable("time", INDEPENDENT, None, "s", "simulation time")]
    variables += [Variable(n, INPUT, 0.0, unit[n], "input of the diagram") for n in diagram.inputs]
    variables += [Variable(n, OUTPUT, None, unit[n], "output of the diagram") for n in diagram.outputs]
    offsets = {"U": 1, "Y": 1 + len(diagram.inputs)}
    offsets["P"] = offsets["Y"] + len(diagram.outputs)
    for key, value in diagram.parameters.items():
        kind = TUNABLE if key in tunable else CONSTANT
        low = 0.0 if kind == TUNABLE and any(key.startswith(f"{leaf.name}.{_NON_NEGATIVE[leaf.kind]}[")
                                              for leaf in diagram.leaves if leaf.kind in _NON_NEGATIVE) else None
        variables.append(Variable(key, kind, value, "", "block parameter" if kind == TUNABLE else
                                  "block parameter (structural, fixed at export)", low))
    offsets["X"] = len(variables)
    variables += [Variable(s, LOCAL, None, "", "state of the diagram") for s in diagram.states]
    offsets["X0"] = len(variables)
    variables += [Variable(s, FIXED, 0.0, "", "initial state") for s in diagram.starts]
    _check_c_names(variables)
    variables = _with_values(variables, values or {})
    own: list[set[str]] = []
    for leaf in diagram.leaves:
        keys = {k for p, v in leaf.params.items() for k in scalars(p, v)} & tunable
        if leaf.kind == "lti":
            keys = {k for k in keys if f"{leaf.name}.C[" in k or f"{leaf.name}.D[" in k}
        own.append(keys | {f"{leaf.name}.{s}_start" for s in leaf.states})
    at_start = _reads_at_start(diagram, own)
    order = {v.name: i for i, v in enumerate(variables)}
    generated = {}
    checks, at = [], 0
    for b, leaf in enumerate(diagram.leaves):
        if b in mapped:
            generated.update(registry_leaf_c(mapped[b], diagram.dt))
            # the model's generated headers (params.h, generated.h) are inlined in its unit: the includes find these
            generated.update({h: "/* inlined in each law's or plant's unit */\n" for h in mapped[b].model.generated})
            checks.append(f"{c_prefix(leaf.name)}_check(m, m->v + DG_P + {at})")
        at += sum(len(scalars(p, v)) for p, v in leaf.params.items())
    if any(leaf.kind == "measurement_noise" for leaf in diagram.leaves):
        generated["nh_noise.h"] = (C_ROOT / "src" / "nh_noise.h").read_text()
        generated[_ziggurat.HEADER_NAME] = _ziggurat.c_tables()  # the installed numpy's tables
    generated["diagram.c"] = _diagram_c(diagram, offsets, checks)
    kinds = sorted({leaf.kind for leaf in diagram.leaves})
    return DiagramModel(
        ident, True, variables, (), generated=generated,
        description=f"python-control diagram {diagram.system.name!r}: {len(diagram.leaves)} blocks "
                    f"({', '.join(kinds)}), dt = {diagram.dt!r} s",
        outputs_on={n: [diagram.inputs[j] for j in deps] for n, deps in zip(diagram.outputs, diagram.dependencies,
                                                                            strict=True)},
        initial_on={n: sorted(deps, key=order.__getitem__) for n, deps in zip(diagram.outputs, at_start,
                                                                              strict=True)})


def _check_c_names(variables: list[Variable]) -> None:
    seen: dict[str, str] = {}
    for v in variables:
        other = seen.setdefault(v.c_name, v.name)
        if other != v.name:
            raise DiagramError(f"name clash: {other!r} and {v.name!r} have the same C name {v.c_name!r}; rename one")


def _with_values(variables: list[Variable], values: Mapping[str, float]) -> list[Variable]:
    settable = {v.name for v in variables if v.kind in (TUNABLE, FIXED)}
    for key in values:
        if key not in settable:
            raise ValueError(f"{key!r} is not a tunable parameter or state start of the diagram")
    checked = {k: finite(v, k) for k, v in values.items()}
    return [dataclasses.replace(v, start=checked[v.name]) if v.name in checked else v for v in variables]


def _signal_units(mapped: Iterable[RegistryLeaf], names: Iterable[str]) -> dict[str, str]:
    """The unit of each external signal of the diagram, from the law and plant blocks of this diagram that have a
    signal of that name (their FMU models' units); "" where none has it or two disagree."""
    seen: dict[str, set[str]] = {}
    for m in mapped:
        for local, ref in (*zip(m.leaf.inputs, m.inputs, strict=True), *zip(m.leaf.outputs, m.outputs, strict=True)):
            seen.setdefault(local, set()).add(m.model.variables[ref].unit)
    return {n: next(iter(seen[n])) if len(seen.get(n, ())) == 1 else "" for n in names}


def export_diagram(system: ct.InputOutputSystem, path: str | Path, *, fmi_version: int = 2, name: str | None = None,
                   stop_time: float = 10.0, values: Mapping[str, float] | None = None) -> Path:
    """Write the FMU of a python-control diagram to ``path`` (see the module docstring).

    Nothing is written when the diagram cannot be exported (:class:`~nonholo_ctrl.fmi.diagram.DiagramError`,
    one line naming the block or signal) or compiling fails; the file is renamed into place when complete.

    Parameters
    ----------
    system : control.InputOutputSystem
        A discrete-time system of exportable blocks (:data:`~nonholo_ctrl.fmi.diagram.EXPORTABLE`).
    path : str or Path
        The .fmu file to write.
    fmi_version : {2, 3}, default 2
        FMI 2.0 or FMI 3.0.
    name : str, optional
        The model identifier (default: the diagram's name).
    stop_time : float, default 10.0
        The ``DefaultExperiment`` stopTime, s.
    values : mapping of str to float, optional
        Start values of tunable parameters and state starts, by their FMU names.

    Returns
    -------
    Path
        ``path``, written.

    Raises
    ------
    DiagramError
        What cannot be exported.
    ValueError
        On ``fmi_version`` not 2 or 3 or a bad entry of ``values``.
    """
    from nonholo_ctrl.fmi.exporter import export_model

    if fmi_version not in (2, 3):
        raise ValueError(f"fmi_version must be 2 or 3, got {fmi_version!r}")
    diagram = analyse(system)
    model = diagram_model(diagram, name, values)
    return export_model(model, path, fmi_version, diagram.dt, stop_time)


def export(system: str | ct.InputOutputSystem, path: str | Path, *, fmi_version: int = 2, name: str | None = None,
           **options: Any) -> Path:
    """The FMU of a registry law or plant (by name) or of a python-control diagram.

    Parameters
    ----------
    system : str or control.InputOutputSystem
        A registry name ("circle", "unicycle": :func:`nonholo_ctrl.fmi.exporter.export`) or a diagram
        (:func:`export_diagram`).
    path : str or Path
        The .fmu file to write.
    fmi_version : {2, 3}, default 2
        FMI 2.0 or FMI 3.0.
    name : str, optional
        A diagram's model identifier (default: its name); not for a registry name.
    **options
        A registry name: ``dt``, ``stop_time`` and the constructor's parameters; a diagram: ``stop_time`` and
        ``values``.

    Returns
    -------
    Path
        ``path``, written.
    """
    from nonholo_ctrl.fmi import exporter

    if isinstance(system, str):
        if name is not None:
            raise ValueError("name is the model identifier of a diagram FMU; a registry FMU is named by its model")
        return exporter.export(system, path, fmi_version=fmi_version, **options)
    return export_diagram(system, path, fmi_version=fmi_version, name=name, **options)

