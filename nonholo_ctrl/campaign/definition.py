"""Campaign specifications: the dataclasses, loading from TOML and validation before any task runs."""

from __future__ import annotations

import itertools
import json
import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import tomllib

from nonholo_ctrl.campaign import catalogue
from nonholo_ctrl.campaign.errors import SpecError
from nonholo_ctrl.campaign.limits import LIMITS, Limits, check_counts, check_memory
from nonholo_ctrl.campaign.starts import StartSpec, check_n, check_starts
from nonholo_ctrl.models.integrators import METHODS
from nonholo_ctrl.native import BACKENDS

#: Grid axes that are not law or plant parameters.
NOISE, SEED = "noise", "seed"


@dataclass(frozen=True)
class CampaignSpec:
    """A campaign (what a TOML spec file holds; :func:`load_spec` reads one).

    Parameters
    ----------
    law : str
        The law's registry name.
    plant : str, default ""
        The plant's registry name; "" for the law's first plant.
    law_params, plant_params : dict, default {}
        Fixed parameters of the law and the plant (the registry's names and units).
    grid : dict, default {}
        The swept values {axis: tuple of values}: axes "law.<param>", "plant.<param>", "noise" (measurement sigma,
        in the measurements' units) and "seed" (noise replicates); the last axis varies fastest.
    starts : StartSpec, default StartSpec()
        The starts of every cell.
    horizon : float, default 20.0
        Duration of each run, s.
    dt : float, default 0.005
        Fixed step, s.
    method : {"exact", "euler", "rk4"}, default "exact"
        The integration method.
    seed : int, default 0
        The campaign's seed (starts and noise).
    chunk : int, default 400
        Starts per task.
    tolerance : float, default 1e-3
        Convergence: position (m) and heading (rad) errors below it from some time on.
    record_every : int, default 1
        Keep every r-th sample.
    retries : int, default 3
        Dask retries per task.
    name : str, default "campaign"
        The campaign's name (a spec file's stem when loaded).
    figure_axes : tuple of str, default ()
        The two grid axes of the convergence heat map; () for the first two swept axes.
    backend : {"numpy", "c", "auto"}, default "numpy"
        The ``simulate`` backend of every task ("c": the native kernels, built once per worker machine in its
        cache; "auto": C where a compiler and a kernel exist).
    """

    law: str
    plant: str = ""
    law_params: dict = field(default_factory=dict)
    plant_params: dict = field(default_factory=dict)
    grid: dict = field(default_factory=dict)
    starts: StartSpec = field(default_factory=StartSpec)
    horizon: float = 20.0
    dt: float = 0.005
    method: str = "exact"
    seed: int = 0
    chunk: int = 400
    tolerance: float = 1e-3
    record_every: int = 1
    retries: int = 3
    name: str = "campaign"
    figure_axes: tuple = ()
    backend: str = "numpy"

    def axes(self) -> list[str]:
        """The grid axes in their order (the last varies fastest)."""
        return list(self.grid)

    def cells(self) -> list[dict]:
        """Every grid cell as {axis: value}, in row-major order of the grid."""
        axes = self.axes()
        return [dict(zip(axes, values, strict=True)) for values in itertools.product(*(self.grid[a] for a in axes))]

    def n_chunks(self) -> int:
        """Tasks per cell."""
        return -(-self.starts.n // self.chunk)

    def to_json(self) -> str:
        """A canonical JSON text of the spec (what a campaign directory records)."""
        return json.dumps(asdict(self), sort_keys=True, default=list)


def _tuples(value: object) -> object:
    """TOML arrays -> tuples (hashable, as the constructors' tuple defaults)."""
    if isinstance(value, list):
        return tuple(_tuples(v) for v in value)
    return value


def cell_parts(cell: dict[str, Any]) -> tuple[dict[str, Any], dict[str, Any], Any, int]:
    """Split one cell's grid values.

    Parameters
    ----------
    cell : dict
        {axis: value} of one grid cell.

    Returns
    -------
    law : dict
        The law parameters swept.
    plant : dict
        The plant parameters swept.
    noise : float or tuple
        The noise sigma (0.0 without a "noise" axis).
    seed : int
        The noise replicate (0 without a "seed" axis).
    """
    law, plant = {}, {}
    for key, value in cell.items():
        group, _, name = key.partition(".")
        if group == "law":
            law[name] = value
        elif group == "plant":
            plant[name] = value
    return law, plant, cell.get(NOISE, 0.0), int(cell.get(SEED, 0))


def _number(value, name: str, positive: bool = True) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise SpecError(f"{name} must be a finite number, got {value!r}")
    if positive and value <= 0:
        raise SpecError(f"{name} must be positive, got {value!r}")
    return float(value)


def _count(value, name: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise SpecError(f"{name} must be a positive integer, got {value!r}")
    return value


def _check_param(group: str, name: str, known: Mapping[str, Any], value) -> None:
    if name not in known:
        raise SpecError(f"unknown {group} parameter {name!r}; known: {', '.join(known)}")
    problem = catalogue.bounds_error(known[name], value)
    if problem:
        raise SpecError(f"{group}.{name} {problem}")


def _check_noise(value) -> None:
    sigmas = value if isinstance(value, tuple) else (value,)
    for s in sigmas:
        if _number(s, "grid.noise", positive=False) < 0:
            raise SpecError(f"grid.noise must be >= 0, got {value!r}")


def validate(spec: CampaignSpec, limits: Limits = LIMITS) -> CampaignSpec:
    """Check ``spec`` completely and return it with the default plant filled in.

    Names, numbers and sizes are checked against ``limits`` before anything is built, then every cell's law and
    plant are built and the starts checked.

    Parameters
    ----------
    spec : CampaignSpec
        The spec.
    limits : Limits, default LIMITS
        The size limits.

    Returns
    -------
    CampaignSpec
        The checked spec (``plant`` filled in, ``figure_axes`` a tuple).

    Raises
    ------
    SpecError
        One line on the first problem.
    """
    try:
        law_known = catalogue.law_params(spec.law)
        plants = catalogue.law_plants(spec.law)
    except ValueError as exc:
        raise SpecError(str(exc)) from None
    plant = spec.plant or plants[0]
    if plant not in plants:
        raise SpecError(f"plant {plant!r} is not driven by law {spec.law!r}; use one of {', '.join(plants)}")
    plant_known = catalogue.plant_params(plant)
    _number(spec.horizon, "horizon")
    _number(spec.dt, "dt")
    if spec.dt > spec.horizon:
        raise SpecError(f"dt ({spec.dt!r}) must not exceed the horizon ({spec.horizon!r})")
    _number(spec.tolerance, "tolerance")
    if spec.method not in METHODS:
        raise SpecError(f"method must be one of {tuple(METHODS)}, got {spec.method!r}")
    if spec.backend not in BACKENDS:
        raise SpecError(f"backend must be one of {BACKENDS}, got {spec.backend!r}")
    if spec.backend == "c" and spec.method != "exact":
        raise SpecError(f"backend 'c' runs method 'exact' only (the C models' own step), got method {spec.method!r}")
    _count(spec.chunk, "chunk")
    _count(spec.record_every, "record_every")
    if not isinstance(spec.grid, dict):
        raise SpecError(f"grid must be a table of axes, got {spec.grid!r}")
    check_counts({a: v if isinstance(v, tuple) else (v,) for a, v in spec.grid.items()}, check_n(spec.starts),
                 spec.chunk, spec.horizon, spec.dt, limits)
    if isinstance(spec.seed, bool) or not isinstance(spec.seed, int) or spec.seed < 0:
        raise SpecError(f"seed must be a non-negative integer, got {spec.seed!r}")
    if isinstance(spec.retries, bool) or not isinstance(spec.retries, int) or spec.retries < 0:
        raise SpecError(f"retries must be a non-negative integer, got {spec.retries!r}")
    for name, value in spec.law_params.items():
        _check_param("law", name, law_known, value)
    for name, value in spec.plant_params.items():
        _check_param("plant", name, plant_known, value)
    for axis, values in spec.grid.items():
        if not isinstance(values, tuple) or len(values) == 0:
            raise SpecError(f"grid axis {axis!r} is empty: give it a non-empty list of values")
        group, _, name = axis.partition(".")
        if axis == NOISE:
            for v in values:
                _check_noise(v)
        elif axis == SEED:
            for v in values:
                if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                    raise SpecError(f"grid.seed values must be non-negative integers, got {v!r}")
        elif group in ("law", "plant") and name:
            known, fixed = (law_known, spec.law_params) if group == "law" else (plant_known, spec.plant_params)
            for v in values:
                _check_param(group, name, known, v)
            if name in fixed:
                raise SpecError(f"{group} parameter {name!r} is both fixed and swept in the grid")
        else:
            raise SpecError(f"unknown grid axis {axis!r}: use law.<param>, plant.<param>, noise or seed")
    for axis in spec.figure_axes:
        if axis not in spec.grid:
            raise SpecError(f"figure_axes entry {axis!r} is not a grid axis; grid axes: {', '.join(spec.grid)}")
    spec = CampaignSpec(**{**asdict(spec), "plant": plant, "starts": spec.starts,
                           "figure_axes": tuple(spec.figure_axes)})
    n_states = None
    for i, cell in enumerate(spec.cells()):
        law_p, plant_p, _, _ = cell_parts(cell)
        try:
            law = catalogue.build_law(spec.law, {**spec.law_params, **law_p})
            model = catalogue.build_plant(plant, {**spec.plant_params, **plant_p}, spec.law, law)
        except (TypeError, ValueError) as exc:
            raise SpecError(f"grid cell {i} {cell}: {exc}") from None
        if n_states is not None and model.n_states != n_states:
            raise SpecError(f"grid cell {i} {cell}: the plant's state size changes across the grid")
        n_states, n_inputs = model.n_states, model.n_inputs
    n_samples = math.ceil(spec.horizon / spec.dt / spec.record_every) + 1
    # the grid has at least one cell, so the loop above set n_states (mypy cannot see it)
    check_memory(math.prod(len(v) for v in spec.grid.values()), spec.starts.n, spec.chunk, n_samples, n_states,  # type: ignore[arg-type]
                 n_inputs, limits)
    check_starts(spec.starts, n_states)  # type: ignore[arg-type]
    return spec


def from_dict(data: dict[str, Any], base: Path | None = None, limits: Limits = LIMITS) -> CampaignSpec:
    """A validated spec from a parsed TOML document.

    Parameters
    ----------
    data : dict
        The document (tables ``grid``, ``starts``, ``law_params``, ``plant_params`` and the other entries).
    base : Path, optional
        The folder a relative start file is resolved against.
    limits : Limits, default LIMITS
        Passed on to :func:`validate`.

    Returns
    -------
    CampaignSpec
        The spec :func:`validate` returns.

    Raises
    ------
    SpecError
        One line on an unknown entry or the first problem :func:`validate` finds.
    """
    data = {k: _tuples(v) if k == "figure_axes" else v for k, v in data.items()}
    known = set(CampaignSpec.__dataclass_fields__) - {"law_params", "plant_params", "starts", "grid"}
    grid_raw = data.pop("grid", {})
    starts_raw = dict(data.pop("starts", {}))
    law_params = {k: _tuples(v) for k, v in data.pop("law_params", {}).items()}
    plant_params = {k: _tuples(v) for k, v in data.pop("plant_params", {}).items()}
    for key in data:
        if key not in known:
            raise SpecError(f"unknown spec entry {key!r}; known: {', '.join(sorted(known | {'grid', 'starts'}))}")
    if "law" not in data:
        raise SpecError("the spec needs a law (a registry name, e.g. law = \"circle\")")
    grid: dict = {}
    for key, value in grid_raw.items():
        if isinstance(value, dict) and key in ("law", "plant"):
            for name, values in value.items():
                grid[f"{key}.{name}"] = values
        else:
            grid[key] = value
    for key, values in grid.items():
        if not isinstance(values, list):
            raise SpecError(f"grid axis {key!r} must be a list of values, got {values!r}")
        grid[key] = _tuples(values)
    start_fields = set(StartSpec.__dataclass_fields__)
    for key in starts_raw:
        if key not in start_fields:
            raise SpecError(f"unknown starts entry {key!r}; known: {', '.join(sorted(start_fields))}")
    starts_raw = {k: _tuples(v) for k, v in starts_raw.items()}
    if starts_raw.get("kind") == "file" and base is not None and starts_raw.get("path"):
        path = Path(starts_raw["path"])
        starts_raw["path"] = str(path if path.is_absolute() else (base / path).resolve())
    try:
        spec = CampaignSpec(**data, law_params=law_params, plant_params=plant_params, grid=grid,
                            starts=StartSpec(**starts_raw))
    except TypeError as exc:
        raise SpecError(str(exc)) from None
    return validate(spec, limits)


def load_spec(path: str | Path, limits: Limits = LIMITS) -> CampaignSpec:
    """Read and validate a campaign spec from a TOML file.

    Parameters
    ----------
    path : str or Path
        The TOML file; its stem is the default ``name``.
    limits : Limits, default LIMITS
        Passed on to :func:`from_dict`.

    Returns
    -------
    CampaignSpec
        The spec of the file, validated.

    Raises
    ------
    SpecError
        One line if the file cannot be read, is not TOML or is not a valid spec.
    """
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except OSError as exc:
        raise SpecError(f"cannot read the spec {str(path)!r}: {exc.strerror}") from None
    except tomllib.TOMLDecodeError as exc:
        raise SpecError(f"{path}: not valid TOML: {exc}") from None
    data.setdefault("name", path.stem)
    return from_dict(data, base=path.parent, limits=limits)
