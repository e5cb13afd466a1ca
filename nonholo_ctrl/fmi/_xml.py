"""modelDescription.xml (FMI 2.0 and 3.0 Co-Simulation) and buildDescription.xml (3.0) from an FmuModel."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from typing import Any

from nonholo_ctrl.cmodel._models import FmuModel
from nonholo_ctrl.cmodel._variables import CONSTANT, FIXED, INDEPENDENT, INPUT, LOCAL, OUTPUT, TUNABLE, TYPES

#: SI base-unit exponents of the units the registry uses
BASE_UNITS = {"m": {"m": "1"}, "rad": {"rad": "1"}, "s": {"s": "1"}, "m/s": {"m": "1", "s": "-1"},
              "rad/s": {"rad": "1", "s": "-1"}, "1/s": {"s": "-1"}}

_CAUSALITY = {INDEPENDENT: ("independent", "continuous", None), INPUT: ("input", "continuous", None),
              OUTPUT: ("output", "continuous", None), TUNABLE: ("parameter", "tunable", "exact"),
              FIXED: ("parameter", "fixed", "exact"), CONSTANT: ("local", "constant", "exact")}


def _fmt(x: float) -> str:
    return repr(float(x))


def _value(type_: str, x: float) -> str:
    if type_ == "Boolean":
        return "true" if x else "false"
    return str(int(x)) if type_ == "Integer" else _fmt(x)


def _attributes(model: FmuModel, kind: int) -> tuple[str, str, str | None]:
    if kind == LOCAL:  # a law's controller state changes only at communication points; a plant's is continuous
        return ("local", "discrete" if model.is_law else "continuous", "calculated")
    return _CAUSALITY[kind]


def _units(model: FmuModel, parent: ET.Element) -> None:
    used = sorted({v.unit for v in model.variables if v.unit})
    defs = ET.SubElement(parent, "UnitDefinitions")
    for unit in used:
        ET.SubElement(ET.SubElement(defs, "Unit", name=unit), "BaseUnit", BASE_UNITS[unit])


# attribute dicts are typed dict[str, Any]: unpacked as **attrs, typeshed's Element(tag, attrib, **extra) would
# otherwise take them for its positional ``attrib`` too
def _dependencies(model: FmuModel, names: list[str], index_of) -> dict[str, Any]:
    """The dependencies (indices in FMI 2.0, value references in 3.0) and dependenciesKind attributes."""
    vr = {v.name: i for i, v in enumerate(model.variables)}
    deps = [index_of(vr[n]) for n in names]
    out = {"dependencies": " ".join(map(str, deps))}
    if deps:
        out["dependenciesKind"] = " ".join(["dependent"] * len(deps))
    return out


def model_description(model: FmuModel, version: int, token: str, dt: float, stop_time: float,
                      sources: list[str], tool: str) -> bytes:
    """The XML text of modelDescription.xml for FMI ``version`` (2 or 3)."""
    ident = model.name
    common: dict[str, Any] = {"modelName": ident, "description": model.description, "generationTool": tool,
              "variableNamingConvention": getattr(model, "naming", "structured")}  # a diagram FMU: "flat"
    cs: dict[str, Any] = {"modelIdentifier": ident, "canHandleVariableCommunicationStepSize": "false"}
    if version == 2:
        root = ET.Element("fmiModelDescription", fmiVersion="2.0", guid=token, **common, numberOfEventIndicators="0")
        cs_el = ET.SubElement(root, "CoSimulation", **cs, canGetAndSetFMUstate="true", canSerializeFMUstate="true",
                              canNotUseMemoryManagementFunctions="true")
        files = ET.SubElement(cs_el, "SourceFiles")
        for name in sources:
            if name.endswith(".c"):
                ET.SubElement(files, "File", name=name)
    else:
        root = ET.Element("fmiModelDescription", fmiVersion="3.0", instantiationToken=token, **common)
        ET.SubElement(root, "CoSimulation", **cs, canGetAndSetFMUState="true", canSerializeFMUState="true",
                      hasEventMode="false", providesIntermediateUpdate="false")
    _units(model, root)
    ET.SubElement(root, "DefaultExperiment", startTime="0.0", stopTime=_fmt(stop_time), stepSize=_fmt(dt))
    mv = ET.SubElement(root, "ModelVariables")
    # FMI 3.0 requires the independent variable; in FMI 2.0 it is optional and FMI Library rejects it without a
    # start value (which FMI 2.0 forbids for it), so value reference 0 stays unlisted there.
    listed = [vr for vr, var in enumerate(model.variables) if version == 3 or var.kind != INDEPENDENT]
    position = {vr: i + 1 for i, vr in enumerate(listed)}
    for vr in listed:
        var = model.variables[vr]
        causality, variability, initial = _attributes(model, var.kind)
        if var.type != "Real" and variability == "continuous":
            variability = "discrete"  # FMI: Integer and Boolean variables are never continuous
        attrs = {"name": var.name, "valueReference": str(vr), "description": var.description,
                 "causality": causality, "variability": variability}
        if initial is not None and var.kind not in (TUNABLE, FIXED, CONSTANT):
            attrs["initial"] = initial
        typed = {}
        if var.start is not None and var.kind != INDEPENDENT:
            typed["start"] = _value(var.type, var.start)
        if var.unit and var.type == "Real":
            typed["unit"] = var.unit
        for key, bound in (("min", var.minimum), ("max", var.maximum)):
            if bound is not None and var.type != "Boolean":
                typed[key] = _value(var.type, bound)
        if version == 2:
            ET.SubElement(ET.SubElement(mv, "ScalarVariable", attrs), TYPES[var.type][0], typed)
        else:
            ET.SubElement(mv, TYPES[var.type][1], {**attrs, **typed})
    ms = ET.SubElement(root, "ModelStructure")
    outputs = [vr for vr, v in enumerate(model.variables) if v.kind == OUTPUT]
    if version == 2:
        outs = ET.SubElement(ms, "Outputs")
        for vr in outputs:
            deps = model.output_dependencies(model.variables[vr].name)
            ET.SubElement(outs, "Unknown", index=str(position[vr]), **_dependencies(model, deps, position.get))
        init = ET.SubElement(ms, "InitialUnknowns")
        for vr in outputs:
            deps = model.initial_dependencies(model.variables[vr].name)
            ET.SubElement(init, "Unknown", index=str(position[vr]), **_dependencies(model, deps, position.get))
    else:
        for vr in outputs:
            deps = model.output_dependencies(model.variables[vr].name)
            ET.SubElement(ms, "Output", valueReference=str(vr), **_dependencies(model, deps, int))
        for vr in outputs:
            deps = model.initial_dependencies(model.variables[vr].name)
            ET.SubElement(ms, "InitialUnknown", valueReference=str(vr), **_dependencies(model, deps, int))
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def build_description(model: FmuModel, sources: list[str]) -> bytes:
    """sources/buildDescription.xml of FMI 3.0: one C99 source file set, libm."""
    root = ET.Element("fmiBuildDescription", fmiVersion="3.0")
    conf = ET.SubElement(root, "BuildConfiguration", modelIdentifier=model.name)
    fileset = ET.SubElement(conf, "SourceFileSet", language="C99")
    for name in sources:
        if name.endswith(".c"):
            ET.SubElement(fileset, "SourceFile", name=name)
    ET.SubElement(conf, "Library", name="m")
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)
