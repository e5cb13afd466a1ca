"""Export a law or plant as a standalone FMU (FMI 2.0 or 3.0 Co-Simulation), compiled with gcc at export.

The C tree is :mod:`nonholo_ctrl.cmodel`'s (package data, linked as ``fmu/`` at the top of the repository): one
shared co-simulation layer (``src/cosim.c``), thin FMI adapters (``src/fmi2Functions.c``, ``src/fmi3Functions.c``)
and one C file per model (``models/<name>.c``). Export writes a per-FMU ``config.h`` (value references, start
values, the kernel's constants and state layout), ``params.h`` (the parameter checks) and any sympy-generated C, all
from the law's or plant's description (the model builder of :mod:`nonholo_ctrl.cmodel`), compiles them into
``binaries/<platform>/<id>.so`` and ships every source in ``sources/`` so that ``fmpy compile`` rebuilds the binary
elsewhere."""

from __future__ import annotations

import dataclasses
import hashlib
import logging
import os
import subprocess
import tempfile
import uuid
import zipfile
from pathlib import Path
from typing import Any

from nonholo_ctrl import registry
from nonholo_ctrl._validation import finite, positive
from nonholo_ctrl.cmodel import _models
from nonholo_ctrl.cmodel._variables import FIXED
from nonholo_ctrl.cmodel.compiler import C_ROOT, CFLAGS, find_compiler
from nonholo_ctrl.fmi import _xml

logger = logging.getLogger(__name__)

PLATFORM = {2: "linux64", 3: "x86_64-linux"}
SHARED = ("cosim.c", "cosim.h", "nh_math.h", "nh_terminal.h", "nh_chained.h", "nh_rk4.h")
HEADERS = {2: ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h"),
           3: ("fmi3Functions.h", "fmi3FunctionTypes.h", "fmi3PlatformTypes.h")}


#: the smallest sample time an FMU is exported with (s): communication points are compared to 1e-9 relative, and
#: no controller here samples faster than 1 MHz
DT_MIN = 1e-6


def check_dt(dt: float, name: str = "dt") -> float:
    """An FMU's sample time checked.

    Parameters
    ----------
    dt : float
        The sample time, s.
    name : str, default "dt"
        The argument's name, for the error message.

    Returns
    -------
    float
        ``dt`` as a float in [DT_MIN, inf).

    Raises
    ------
    ValueError
        Naming ``name``, if ``dt`` is not finite or below :data:`DT_MIN`.
    """
    dt = positive(dt, name)
    if dt < DT_MIN:
        raise ValueError(f"{name} must be at least {DT_MIN:g} s (communication points are compared to 1e-9 "
                         f"relative), got {dt!r}")
    return dt


def _write_zip(root: Path, path: Path) -> None:
    """Zip the files under ``root`` into ``path`` through a temporary file beside it (renamed into place: a
    failure leaves nothing half-written)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".part", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f, zipfile.ZipFile(f, "w", zipfile.ZIP_DEFLATED) as zf:
            for file in sorted(root.rglob("*")):
                if file.is_file():
                    zf.write(file, file.relative_to(root).as_posix())
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _with_starts(model: _models.FmuModel, starts: dict[str, float]) -> None:
    fixed = {v.name for v in model.variables if v.kind == FIXED}
    unknown = set(starts) - fixed
    if unknown:
        raise ValueError(f"unknown start parameter(s) {sorted(unknown)} for {model.name!r}; known: {sorted(fixed)}")
    values = {name: finite(value, name) for name, value in starts.items()}
    model.variables = [dataclasses.replace(v, start=values[v.name]) if v.name in values else v
                       for v in model.variables]


def write_sources(model: _models.FmuModel, version: int, token: str, dt: float, folder: Path) -> list[str]:
    """Write every C file and header of the FMU flat into ``folder``.

    Parameters
    ----------
    model : FmuModel
        The model (:class:`~nonholo_ctrl.cmodel._models.FmuModel`).
    version : {2, 3}
        The FMI major version.
    token : str
        The GUID / instantiation token written into ``config.h``.
    dt : float
        The default step size, s.
    folder : Path
        Where to write (created if missing).

    Returns
    -------
    list of str
        The file names, the .c files first.
    """
    folder.mkdir(parents=True, exist_ok=True)
    files = {name: (C_ROOT / "src" / name).read_text() for name in SHARED}
    files[f"fmi{version}Functions.c"] = (C_ROOT / "src" / f"fmi{version}Functions.c").read_text()
    files.update({h: (C_ROOT / "include" / h).read_text() for h in HEADERS[version]})
    files.update({Path(name).name: (C_ROOT / "models" / name).read_text() for name in model.sources})
    files.update(model.generated)
    files["config.h"] = _models.config_h(model, token, dt)
    for name, text in files.items():
        (folder / name).write_text(text)
    return sorted(files, key=lambda n: (not n.endswith(".c"), n))


def compile_binary(sources: Path, names: list[str], out: Path) -> None:
    """Compile the .c files of ``sources`` into the shared object ``out`` (libc and libm only).

    Parameters
    ----------
    sources : Path
        The folder of the sources (also the include path).
    names : list of str
        The file names in ``sources``; those ending in .c are compiled.
    out : Path
        The shared object to write (its folder is created).

    Raises
    ------
    NoCompilerError
        If there is no C compiler.
    RuntimeError
        If the compiler fails (with its messages).
    """
    cc = find_compiler()
    out.parent.mkdir(parents=True, exist_ok=True)
    cmd = [cc, *CFLAGS, "-I", str(sources), "-o", str(out), *[str(sources / n) for n in names if n.endswith(".c")],
           "-lm"]
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        raise RuntimeError(f"compiling {out.name} failed:\n{proc.stderr.strip()}")


def export(name: str, path: str | Path, fmi_version: int = 2, dt: float | None = None, stop_time: float = 10.0,
           **params: Any) -> Path:
    """Write the FMU (Co-Simulation) of law or plant ``name`` to ``path``; structural parameters are fixed,
    tunable ones exposed as tunable FMU parameters.

    The file is written through a temporary file in its folder and renamed into place (a failure leaves nothing
    half-written).

    Parameters
    ----------
    name : str
        A law or plant of the registry (``nonholo-ctrl simulate --list`` names them), e.g. "circle", "unicycle".
    path : str or Path
        The .fmu file to write (its folder is created).
    fmi_version : {2, 3}, default 2
        FMI 2.0 or FMI 3.0.
    dt : float, optional
        The ``DefaultExperiment`` stepSize, s; at least :data:`DT_MIN` (1e-6 s). None (the default): the
        registry's sampling period of the law (0.01 s for plants).
    stop_time : float, default 10.0
        The ``DefaultExperiment`` stopTime, s; > 0.
    **params
        The constructor's keywords (the registry's parameters, in their units; a law's ``goal=(x, y, theta)``),
        plus ``<state>_start`` for a plant's initial state.

    Returns
    -------
    Path
        The written .fmu.

    Raises
    ------
    ValueError
        On an unknown ``name``, ``fmi_version`` not 2 or 3, ``dt`` below :data:`DT_MIN`, a non-positive
        ``stop_time``, or an unknown or invalid parameter (naming it).
    NoCompilerError
        If there is no C compiler.
    RuntimeError
        If compiling the FMU's C fails.
    """
    if fmi_version not in (2, 3):
        raise ValueError(f"fmi_version must be 2 or 3, got {fmi_version!r}")
    if dt is None:
        dt = registry.LAWS[name].dt if name in registry.LAWS else 0.01
    starts = {k: v for k, v in params.items() if k.endswith("_start")}
    model, _ = _models.describe(name, **{k: v for k, v in params.items() if k not in starts})
    _with_starts(model, starts)
    return export_model(model, path, fmi_version, dt, stop_time)


def export_model(model: _models.FmuModel, path: str | Path, fmi_version: int = 2, dt: float = 0.01,
                 stop_time: float = 10.0) -> Path:
    """Compile and write the FMU of ``model`` to ``path``; see :func:`export`.

    Parameters
    ----------
    model : FmuModel
        Any :class:`~nonholo_ctrl.cmodel._models.FmuModel`: its C in ``sources`` (names under the C tree's models/,
        or paths of C files elsewhere) or in ``generated``.
    path : str or Path
        The .fmu file to write.
    fmi_version : {2, 3}, default 2
        FMI 2.0 or FMI 3.0.
    dt : float, default 0.01
        The ``DefaultExperiment`` stepSize, s; at least :data:`DT_MIN`.
    stop_time : float, default 10.0
        The ``DefaultExperiment`` stopTime, s; > 0.

    Returns
    -------
    Path
        ``path``, written.

    Raises
    ------
    ValueError
        On ``fmi_version`` not 2 or 3, ``dt`` below :data:`DT_MIN` or a non-positive ``stop_time``.
    NoCompilerError, RuntimeError
        Without a C compiler, or if compiling fails.
    """
    if fmi_version not in (2, 3):
        raise ValueError(f"fmi_version must be 2 or 3, got {fmi_version!r}")
    dt = check_dt(dt)
    stop_time = positive(stop_time, "stop_time")
    digest = hashlib.sha1(repr((model.name, fmi_version, dt, [(v.name, v.kind, v.start) for v in model.variables],
                                model.defines, sorted(model.generated.items()))).encode()).hexdigest()
    token = "{" + str(uuid.UUID(digest[:32])) + "}"
    path = Path(path)
    tool = "nonholo_ctrl.fmi"
    with tempfile.TemporaryDirectory(prefix="nonholo-fmu-") as tmp:
        root = Path(tmp)
        names = write_sources(model, fmi_version, token, dt, root / "sources")
        if fmi_version == 3:
            (root / "sources" / "buildDescription.xml").write_bytes(_xml.build_description(model, names))
        binary = root / "binaries" / PLATFORM[fmi_version] / f"{model.name}.so"
        compile_binary(root / "sources", names, binary)
        (root / "modelDescription.xml").write_bytes(
            _xml.model_description(model, fmi_version, token, dt, stop_time, names, tool))
        _write_zip(root, path)
    logger.info("wrote %s (FMI %d.0, %s)", path, fmi_version, model.name)
    return path
