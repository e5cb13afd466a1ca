"""``nonholo-ctrl fmu export NAME -o FILE.fmu [--fmi 2|3] [--dt S] [--param k=3 ...]``."""

from __future__ import annotations

import argparse
import json
import logging

logger = logging.getLogger(__name__)


def parse_param(text: str) -> tuple[str, object]:
    """``name=value``: value as JSON (numbers, lists such as [[0,0,0],[1,0,0]]), comma list of floats or text."""
    if "=" not in text:
        raise ValueError(f"--param must be name=value, got {text!r}")
    name, raw = text.split("=", 1)
    try:
        value = json.loads(raw)
    except json.JSONDecodeError:
        try:
            value = tuple(float(v) for v in raw.split(",")) if "," in raw else raw
        except ValueError:
            value = raw
    if isinstance(value, list):
        value = tuple(value)
    return name.strip(), value


def _export(args: argparse.Namespace) -> int:
    from nonholo_ctrl.fmi.exporter import export

    params = dict(parse_param(p) for p in args.param)
    try:
        path = export(args.name, args.output, fmi_version=args.fmi, dt=args.dt, **params)
    except RuntimeError as exc:  # no compiler, or it failed: one line (the compiler's messages follow, if any)
        logger.error("nonholo-ctrl fmu export: %s", exc)
        return 1
    print(path)
    return 0


def add_subcommands(subparsers) -> None:
    """Register ``fmu export`` on the ``nonholo-ctrl`` sub-parsers."""
    from nonholo_ctrl.fmi._models import LAW_MODELS, PLANT_MODELS

    fmu = subparsers.add_parser("fmu", help="standalone FMUs (FMI 2.0 / 3.0 Co-Simulation) of laws and plants")
    sub = fmu.add_subparsers(dest="fmu_command", required=True)
    exp = sub.add_parser("export", help="compile one law or plant into an FMU (needs gcc)")
    exp.add_argument("name", choices=sorted(LAW_MODELS) + sorted(PLANT_MODELS), help="law or plant")
    exp.add_argument("-o", "--output", required=True, help="the .fmu file to write")
    exp.add_argument("--fmi", type=int, choices=(2, 3), default=2, help="FMI version (default 2)")
    exp.add_argument("--dt", type=float, default=None,
                     help="sample time = defaultExperiment stepSize (s); default: the registry's period of the law")
    exp.add_argument("--param", action="append", default=[], metavar="NAME=VALUE",
                     help="law/plant parameter (repeatable), e.g. k=3, goal=[1,0,0], x_start=0.5")
    exp.set_defaults(func=_export)
