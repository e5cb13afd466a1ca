"""SSP export of a closed loop: :func:`export_system` writes ``loop.ssp`` (a zip with ``SystemStructure.ssd``, the
law FMU and the plant FMU under ``resources/``) that other masters run (libcosim's ``from_ssp_file``, fmpy's
``simulate_ssp``).

Either side may also be an FMU file (a diagram FMU of :func:`nonholo_ctrl.fmi.export`, or anyone's).
The SSD (SSP 1.0) lists both components with their connectors, the connections (plant outputs -> law inputs,
law outputs -> plant inputs, by the registry's names), a parameter set per component (the plant's start state
``<state>_start``, the law's tunable gains that were given) and the default experiment with the OSP annotation
of libcosim's fixed-step master (base step dt). libcosim's master is Jacobi with initial values propagated:
``cosimulate(..., order="jacobi")`` of the same FMUs is the same run.
"""

from __future__ import annotations

import logging
import tempfile
import zipfile
from pathlib import Path
from typing import Any
from xml.sax.saxutils import quoteattr

import numpy as np
import numpy.typing as npt

from nonholo_ctrl._validation import positive
from nonholo_ctrl.cosim.components import Fmu
from nonholo_ctrl.fmi.exporter import export
from nonholo_ctrl.registry import LAWS, PLANTS, spec_of

logger = logging.getLogger(__name__)

NS = ('xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" '
      'xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" '
      'xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" '
      'xmlns:osp="http://opensimulationplatform.com/SSP/OSPAnnotations"')


#: the SSC connector type of each kind of FMI variable type
_SSC = {"float": "Real", "int": "Integer", "bool": "Boolean", "string": "String"}


def _component(name: str, source: str, fmu: Fmu, parameters: dict[str, float]) -> list[str]:
    lines = [f"      <ssd:Component name={quoteattr(name)} type=\"application/x-fmu-sharedlibrary\" "
             f"source={quoteattr(source)}>", "        <ssd:Connectors>"]
    for kind, names in (("input", fmu.inputs), ("output", fmu.outputs)):
        lines += [f"          <ssd:Connector name={quoteattr(n)} kind=\"{kind}\"><ssc:{_SSC[fmu.type_of(n).kind]}/>"
                  "</ssd:Connector>" for n in names]
    lines.append("        </ssd:Connectors>")
    if parameters:
        lines += ["        <ssd:ParameterBindings>", "          <ssd:ParameterBinding>",
                  "            <ssd:ParameterValues>",
                  f"              <ssv:ParameterSet version=\"1.0\" name={quoteattr(name + '_parameters')}>",
                  "                <ssv:Parameters>"]
        lines += [f"                  <ssv:Parameter name={quoteattr(k)}><ssv:Real value=\"{float(v)!r}\"/>"
                  "</ssv:Parameter>" for k, v in parameters.items()]
        lines += ["                </ssv:Parameters>", "              </ssv:ParameterSet>",
                  "            </ssd:ParameterValues>", "          </ssd:ParameterBinding>",
                  "        </ssd:ParameterBindings>"]
    lines.append("      </ssd:Component>")
    return lines


def system_structure(name: str, law: Fmu, plant: Fmu, law_params: dict[str, float], plant_params: dict[str, float],
                     dt: float,
                     stop_time: float) -> str:
    """The text of SystemStructure.ssd for the loop of ``law`` and ``plant`` (components "controller", "plant").

    Parameters
    ----------
    name : str
        The system's name.
    law, plant : Fmu
        The two FMUs (their files go under ``resources/``).
    law_params, plant_params : dict
        Parameter values written into each component's parameter set.
    dt : float
        The master's base step (OSP ``FixedStepAlgorithm``), s.
    stop_time : float
        The ``DefaultExperiment`` stopTime, s.

    Returns
    -------
    str
        The XML text.
    """
    lines = ['<?xml version="1.0" encoding="UTF-8"?>',
             f"<ssd:SystemStructureDescription {NS} version=\"1.0\" name={quoteattr(name)}>",
             f"  <ssd:System name={quoteattr(name)}>", "    <ssd:Elements>"]
    lines += _component("controller", f"resources/{law.path.name}", law, law_params)
    lines += _component("plant", f"resources/{plant.path.name}", plant, plant_params)
    lines += ["    </ssd:Elements>", "    <ssd:Connections>"]
    conn = [("plant", n, "controller", n) for n in law.inputs] + [("controller", n, "plant", n) for n in plant.inputs]
    lines += [f"      <ssd:Connection startElement=\"{a}\" startConnector={quoteattr(b)} endElement=\"{c}\" "
              f"endConnector={quoteattr(d)}/>" for a, b, c, d in conn]
    lines += ["    </ssd:Connections>", "  </ssd:System>",
              f"  <ssd:DefaultExperiment startTime=\"0.0\" stopTime=\"{stop_time!r}\">", "    <ssd:Annotations>",
              "      <ssc:Annotation type=\"com.opensimulationplatform\">",
              f"        <osp:Algorithm><osp:FixedStepAlgorithm baseStepSize=\"{dt!r}\"/></osp:Algorithm>",
              "      </ssc:Annotation>", "    </ssd:Annotations>", "  </ssd:DefaultExperiment>",
              "</ssd:SystemStructureDescription>", ""]
    return "\n".join(lines)


def is_fmu_file(ref: object) -> bool:
    """Whether a controller or plant reference names an FMU file (a Path, or text ending in ``.fmu``).

    Parameters
    ----------
    ref : object
        A registry name or an FMU file.

    Returns
    -------
    bool
        True for a Path or a str ending in ``.fmu``.
    """
    return isinstance(ref, Path) or (isinstance(ref, str) and ref.lower().endswith(".fmu"))


def _existing(ref: str | Path, what: str) -> Path:
    path = Path(ref)
    if not path.is_file():
        raise ValueError(f"{what} {str(ref)!r}: no such FMU file")
    return path


def _fmu_tunables(fmu: Fmu, params: dict[str, Any]) -> dict[str, float]:
    """The given parameters of an FMU file by its own variable names (vectors as ``name[i]`` as it lists them)."""
    out: dict[str, float] = {}
    for k, v in params.items():
        if k in fmu.tunable:
            out[k] = float(v)
            continue
        names = [n for n in fmu.tunable if n.startswith(f"{k}[")]
        values = np.asarray(v, dtype=float).reshape(-1)
        if not names or len(names) != values.size:
            raise ValueError(f"parameter {k!r}: not a tunable parameter of {fmu.path.name}; its tunable parameters: "
                             f"{', '.join(fmu.tunable) or 'none'}")
        out.update({n: float(x) for n, x in zip(names, values, strict=True)})
    return out


def export_system(law: str | Path, plant: str | Path | None, path: str | Path, *, start: npt.ArrayLike | None = None,
                  dt: float | None = None, fmi_version: int = 2, stop_time: float = 10.0, **params: Any) -> Path:
    """Write the SSP archive of ``law`` driving ``plant`` to ``path``: ``SystemStructure.ssd`` and the two FMUs
    under ``resources/``.

    Either side is a registry name (its FMU is exported here) or an FMU file, ours (a diagram FMU of
    :func:`nonholo_ctrl.fmi.export`) or anyone's; signals connect by name: every controller input must be a plant
    output and every plant input a controller output.

    Parameters
    ----------
    law : str or Path
        A registered law's name, or the controller's FMU file (a Path or a name ending in ``.fmu``).
    plant : str or Path or None
        A plant it drives, or the plant's FMU file; None for the law's first plant (a registered law only).
    path : str or Path
        The .ssp file to write.
    start : array_like, optional
        The plant's initial state (its units, e.g. m, m, rad): the values of its ``<state>_start`` parameters in
        their order; None for the plant FMU's default.
    dt : float, optional
        The step of both FMUs and of the master, s; None (the default): the law's sampling period (a controller
        FMU's step size).
    fmi_version : {2, 3}, default 2
        The FMI version of the FMUs exported here.
    stop_time : float, default 10.0
        The ``DefaultExperiment`` stopTime, s.
    **params
        The law's parameters (the tunable ones given are also in the law's parameter set); for a controller FMU
        file, values of its tunable parameters by its names.

    Returns
    -------
    Path
        The written archive.

    Raises
    ------
    ValueError
        On an unknown law or plant, a missing FMU file, a signal one side needs and the other lacks, or an invalid
        parameter (naming it).
    NoCompilerError
        If there is no C compiler.
    """
    law_file = is_fmu_file(law)
    if not law_file and law not in LAWS:
        raise ValueError(f"unknown law {law!r}; registered laws: {', '.join(LAWS)} (or give an FMU file)")
    if plant is None and law_file:
        raise ValueError("plant: give the plant (a registry name or an FMU file) for a controller FMU file")
    law_obj = None if law_file else LAWS[str(law)].build(**params)
    structure: dict[str, Any] = {}
    if law_obj is not None:
        spec = spec_of(law_obj)
        plant = spec.plants[0] if plant is None else plant
        if not is_fmu_file(plant):
            structure = spec.plant_params(law_obj)
    if not is_fmu_file(plant) and plant not in PLANTS:
        raise ValueError(f"unknown plant {plant!r}; registered plants: {', '.join(PLANTS)} (or give an FMU "
                         "file)")
    path = Path(path)
    with tempfile.TemporaryDirectory(prefix="nonholo-ssp-") as tmp:
        if law_file:
            law_path = _existing(law, "law")
            if dt is None:
                with Fmu(law_path) as lf:
                    dt = lf.dt
            dt = positive(0.01 if dt is None else dt, "dt")  # 0.01 s: a third-party FMU without a step size
        else:
            dt = positive(LAWS[str(law)].dt if dt is None else dt, "dt")
            law_path = export(str(law), Path(tmp) / f"{law}.fmu", fmi_version=fmi_version, dt=dt, **params)
        if is_fmu_file(plant):
            plant_path = _existing(plant, "plant")  # type: ignore[arg-type]  # a file: str or Path
        else:
            plant_path = export(str(plant), Path(tmp) / f"{plant}.fmu", fmi_version=fmi_version, dt=dt, **structure)
        if plant_path.name == law_path.name:  # one resources/ folder: the plant's copy gets its own name
            copy = Path(tmp) / "plant" / f"{plant_path.stem}_plant.fmu"
            copy.parent.mkdir()
            copy.write_bytes(plant_path.read_bytes())
            plant_path = copy
        with Fmu(law_path) as lf, Fmu(plant_path) as pf:
            for needs, side, gives, other in ((lf.inputs, "controller", pf.outputs, "plant"),
                                              (pf.inputs, "plant", lf.outputs, "controller")):
                missing = [n for n in needs if n not in gives]
                if missing:
                    raise ValueError(f"the {side}'s input {missing[0]!r} is not an output of the {other} "
                                     f"({', '.join(gives) or 'none'})")
            tunable = _fmu_tunables(lf, params) if law_file else _registry_tunables(lf, params)
            starts = _starts(pf, start)
            ssd = system_structure(f"{law_path.stem}_{plant_path.stem}", lf, pf, tunable, starts, dt,
                                   positive(stop_time, "stop_time"))
        with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
            z.writestr("SystemStructure.ssd", ssd)
            z.write(law_path, f"resources/{law_path.name}")
            z.write(plant_path, f"resources/{plant_path.name}")
    logger.info("wrote %s (%s -> %s, dt = %g s)", path, law_path.name, plant_path.name, dt)
    return path


def _registry_tunables(lf: Fmu, params: dict[str, Any]) -> dict[str, float]:
    """A registry law's given parameters by its FMU's names (vectors as ``name[i]``, the goal as goal_x, ...)."""
    tunable = {}
    for k, v in params.items():
        names = [k] if k in lf.tunable else [n for n in lf.tunable if n.startswith(f"{k}[")]
        values = np.asarray(v, dtype=float).reshape(-1) if names and names != [k] else [v]
        tunable.update({n: float(x) for n, x in zip(names, values, strict=False)})
    if "goal" in params:
        tunable.update(dict(zip(("goal_x", "goal_y", "goal_theta"), map(float, params["goal"]), strict=True)))
    return tunable


def _starts(pf: Fmu, start: npt.ArrayLike | None) -> dict[str, float]:
    """The plant's ``<state>_start`` parameters set to ``start`` (zeros when None)."""
    q0 = np.zeros(len(pf.starts)) if start is None else np.asarray(start, dtype=float).reshape(-1)
    if q0.shape != (len(pf.starts),) or not np.all(np.isfinite(q0)):
        raise ValueError(f"start must be {len(pf.starts)} finite numbers for {list(pf.starts)}, got {start!r}")
    return dict(zip(pf.starts, map(float, q0), strict=True))
