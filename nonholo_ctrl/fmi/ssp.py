"""SSP export of a closed loop: :func:`export_system` writes ``loop.ssp`` (a zip with ``SystemStructure.ssd``, the
law FMU and the plant FMU under ``resources/``) that other masters run (libcosim's ``from_ssp_file``, fmpy's
``simulate_ssp``).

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
from nonholo_ctrl.fmi.components import Fmu
from nonholo_ctrl.fmi.exporter import export
from nonholo_ctrl.registry import law_spec, plant_for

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


def export_system(law: str, plant: str | None, path: str | Path, *, start: npt.ArrayLike | None = None,
                  dt: float | None = None, fmi_version: int = 2, stop_time: float = 10.0, **params: Any) -> Path:
    """Write the SSP archive of the registered ``law`` driving ``plant`` to ``path``: ``SystemStructure.ssd`` and the
    two FMUs under ``resources/``.

    Parameters
    ----------
    law : str
        A registered law's name.
    plant : str or None
        A plant it drives; None for the law's first plant.
    path : str or Path
        The .ssp file to write.
    start : array_like, optional
        The plant's initial state (its units, e.g. m, m, rad); None for the plant FMU's default.
    dt : float, optional
        The step of both FMUs and of the master, s; None (the default): the law's sampling period.
    fmi_version : {2, 3}, default 2
        The FMUs' FMI version.
    stop_time : float, default 10.0
        The ``DefaultExperiment`` stopTime, s.
    **params
        The law's parameters (the tunable ones given are also in the law's parameter set).

    Returns
    -------
    Path
        The written archive.

    Raises
    ------
    ValueError
        On an unknown law or plant, or an invalid parameter (naming it).
    NoCompilerError
        If there is no C compiler.
    """
    spec = law_spec(law)
    law_obj = spec.build(**params)
    plant_name = spec.plants[0] if plant is None else plant
    plant_obj = plant_for(law_obj, plant_name)
    structure = spec.plant_params(law_obj)
    dt = positive(spec.dt if dt is None else dt, "dt")
    states = tuple(plant_obj.state_names)
    q0 = np.zeros(len(states)) if start is None else np.asarray(start, dtype=float).reshape(-1)
    if q0.shape != (len(states),) or not np.all(np.isfinite(q0)):
        raise ValueError(f"start must be {len(states)} finite numbers for {list(states)}, got {start!r}")
    path = Path(path)
    with tempfile.TemporaryDirectory(prefix="nonholo-ssp-") as tmp:
        law_path = export(law, Path(tmp) / f"{law}.fmu", fmi_version=fmi_version, dt=dt, **params)
        plant_path = export(plant_name, Path(tmp) / f"{plant_name}.fmu", fmi_version=fmi_version, dt=dt, **structure)
        with Fmu(law_path) as lf, Fmu(plant_path) as pf:
            tunable = {}
            for k, v in params.items():
                names = [k] if k in lf.tunable else [n for n in lf.tunable if n.startswith(f"{k}[")]
                values = np.asarray(v, dtype=float).reshape(-1) if names and names != [k] else [v]
                tunable.update({n: float(x) for n, x in zip(names, values, strict=False)})
            if "goal" in params:
                tunable.update(dict(zip(("goal_x", "goal_y", "goal_theta"), map(float, params["goal"]), strict=True)))
            starts = dict(zip([f"{s}_start" for s in states], q0, strict=True))
            ssd = system_structure(f"{law}_{plant_name}", lf, pf, tunable, starts, dt, positive(stop_time, "stop_time"))
        with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
            z.writestr("SystemStructure.ssd", ssd)
            z.write(law_path, f"resources/{law_path.name}")
            z.write(plant_path, f"resources/{plant_path.name}")
    logger.info("wrote %s (%s -> %s, dt = %g s)", path, law, plant_name, dt)
    return path
