"""Build and cache the shared libraries of the native kernels (the law's and the plant's FMU model C, one host)
and of single C files (:func:`source_library`): the co-simulation master (``c/master.c``, :func:`master_library`) and
the measurement noise (``c/noise.c``, :mod:`nonholo_ctrl.native.noise`).

Each model is compiled as its own translation unit (``c/unit.c`` including ``fmu/models/<name>.c``) with its own
``config.h`` written by the FMU exporter, its symbols prefixed ``law_`` / ``plant_``; ``c/host.c`` connects them
through the value-reference tables of a generated ``kernel.h``. The library is cached under
:func:`cache_dir` by a SHA-256 of every source text, the compiler and its flags, built once per machine (a file lock
keeps two processes from building the same library twice) and loaded with ctypes once per process.
"""

from __future__ import annotations

import ctypes
import fcntl
import functools
import hashlib
import logging
import os
import subprocess
import tempfile
from pathlib import Path

from nonholo_ctrl.cmodel.compiler import C_ROOT, CFLAGS, find_compiler

logger = logging.getLogger(__name__)

HOST_ROOT = Path(__file__).resolve().parent / "c"
#: compile flags of each object: the exporter's without -shared (the objects are linked in a second call), with
#: link-time optimisation so that the host inlines the units' small entry points across the translation units
OBJECT_FLAGS = (*(f for f in CFLAGS if f != "-shared"), "-flto")
SHARED_HEADERS = ("cosim.h", "nh_math.h", "nh_terminal.h", "nh_chained.h", "nh_rk4.h")
#: the entry points' sources of each host under c/ (unit.c is compiled once per model; the closed loop host.c comes
#: with bare.c, the floor ``bench kernels`` compares it to)
ENTRY_SOURCES = {"host.c": ("host.c", "bare.c"), "step.c": ("step.c",)}
_LOADED: dict[Path, ctypes.CDLL] = {}


def cache_dir() -> Path:
    """The cache folder of this package: ``$XDG_CACHE_HOME/nonholo-ctrl`` (default ``~/.cache/nonholo-ctrl``).

    Returns
    -------
    pathlib.Path
        The folder (kernels go into its ``kernels/``; deleting it clears the cache).
    """
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "nonholo-ctrl"


@functools.lru_cache(maxsize=8)
def _compiler_id(cc: str) -> str:
    proc = subprocess.run([cc, "--version"], capture_output=True, text=True, check=False, timeout=60)
    return proc.stdout.splitlines()[0] if proc.stdout else cc


def digest(units: dict[str, dict[str, str]], kernel_h: str, cc: str, host: str = "host.c") -> str:
    """SHA-256 of every source text of a kernel, the compiler and the flags.

    Parameters
    ----------
    units : dict
        "law" / "plant" -> {file name: text} (config.h, generated headers).
    kernel_h : str
        The host's tables.
    cc : str
        The compiler (its ``--version`` line is hashed).
    host : str, default "host.c"
        The entry points' source under ``c/`` (``step.c``: the law-only step of the bridge).

    Returns
    -------
    str
        The hex digest (the cached library's file name).
    """
    h = hashlib.sha256()
    parts = [("cc", _compiler_id(cc)), ("flags", " ".join(OBJECT_FLAGS)), ("kernel.h", kernel_h)]
    parts += [(f"src/{n}", (C_ROOT / "src" / n).read_text()) for n in SHARED_HEADERS]
    parts += [(f"host/{n}", (HOST_ROOT / n).read_text()) for n in ("units.h", "unit.c", *ENTRY_SOURCES[host])]
    for unit, files in sorted(units.items()):
        parts += [(f"{unit}/{n}", text) for n, text in sorted(files.items())]
    for name, text in parts:
        h.update(f"{name}\0{len(text)}\0{text}".encode())
    return h.hexdigest()


def _run(cmd: list[str], what: str) -> None:
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False, timeout=600)
    if proc.returncode != 0:
        raise RuntimeError(f"compiling {what} failed:\n{proc.stderr.strip()}")


def _compile(units: dict[str, dict[str, str]], models: dict[str, str], kernel_h: str, cc: str, out: Path,
             host_c: str = "host.c") -> None:
    """Write the sources into a temporary folder and gcc them into ``out`` (renamed into place)."""
    with tempfile.TemporaryDirectory(prefix="nonholo-kernel-") as tmp:
        root = Path(tmp)
        objects = []
        for unit, files in units.items():
            folder = root / unit
            folder.mkdir()
            for name, text in files.items():
                (folder / name).write_text(text)
            obj = root / f"{unit}.o"
            _run([cc, *OBJECT_FLAGS, "-c", f"-DNH_UNIT={unit}", f'-DNH_MODEL_FILE="{models[unit]}"',
                  "-I", str(folder), "-I", str(C_ROOT / "src"), "-I", str(C_ROOT / "models"),
                  "-o", str(obj), str(HOST_ROOT / "unit.c")], f"the native kernel ({unit} {models[unit]})")
            objects.append(str(obj))
        (root / "kernel.h").write_text(kernel_h)
        for name in ENTRY_SOURCES[host_c]:
            obj = root / name.replace(".c", ".o")
            _run([cc, *OBJECT_FLAGS, "-c", "-I", str(root), "-o", str(obj), str(HOST_ROOT / name)],
                 f"the native kernel ({name})")
            objects.append(str(obj))
        part = out.with_name(f".{out.name}.{os.getpid()}.part")
        _run([cc, *OBJECT_FLAGS, "-shared", "-o", str(part), *objects, "-lm"], "the native kernel (link)")
        os.replace(part, out)


def _cached(folder: Path, key: str, what: str, make) -> ctypes.CDLL:
    """The library ``folder/<key>.so``: loaded once per process, built by ``make(path)`` at most once per machine
    (under a file lock: a process that waited for another's build takes its library)."""
    path = folder / f"{key}.so"
    if path in _LOADED:
        return _LOADED[path]
    if not path.exists():
        folder.mkdir(parents=True, exist_ok=True)
        with open(folder / f"{key}.lock", "w") as lock:
            fcntl.flock(lock, fcntl.LOCK_EX)
            if not path.exists():  # another process may have built it while this one waited
                logger.info("building %s %s", what, key[:12])
                make(path)
    _LOADED[path] = lib = ctypes.CDLL(str(path))
    return lib


def library(units: dict[str, dict[str, str]], models: dict[str, str], kernel_h: str,
            host: str = "host.c") -> ctypes.CDLL:
    """The loaded kernel library of these sources: from the cache, else built once (under a file lock).

    Parameters
    ----------
    units : dict
        "law" / "plant" -> {file name: text}: their ``config.h`` and generated headers.
    models : dict
        "law" / "plant" -> the model C file under the FMU C tree's models/.
    kernel_h : str
        The host's sizes and value-reference tables.
    host : str, default "host.c"
        The entry points' source under ``c/``: ``host.c`` (the closed loop, units "law" and "plant") or
        ``step.c`` (one measured law step, unit "law" only).

    Returns
    -------
    ctypes.CDLL
        The library (``nh_init``, ``nh_run``; ``step.c``'s ``nh_step_*``).

    Raises
    ------
    NoCompilerError
        Without a C compiler.
    RuntimeError
        If gcc fails (its messages).
    """
    cc = find_compiler()
    return _cached(cache_dir() / "kernels", digest(units, kernel_h, cc, host),
                   f"native kernel ({' + '.join(models.values())}, {host})",
                   lambda path: _compile(units, models, kernel_h, cc, path, host))


def source_library(kind: str, source: Path, what: str, generated: dict[str, str] | None = None,
                   headers: tuple[Path, ...] = ()) -> ctypes.CDLL:
    """The loaded library of one C file: from the cache ``cache_dir()/<kind>``, else built once (under a file lock).

    Parameters
    ----------
    kind : str
        The cache's subfolder (``master``, ``noise``).
    source : pathlib.Path
        The C file.
    what : str
        What it is, for messages.
    generated : dict of str to str, optional
        Headers written beside the build (file name -> text), hashed with the source.
    headers : tuple of pathlib.Path
        Headers the source includes from the FMU C tree's ``src/`` (hashed; the folder is on the include path).

    Returns
    -------
    ctypes.CDLL
        The library.

    Raises
    ------
    NoCompilerError, RuntimeError
        As :func:`library` (no compiler; gcc's messages).
    """
    cc = find_compiler()
    generated = generated or {}
    h = hashlib.sha256()
    parts = [("cc", _compiler_id(cc)), ("flags", " ".join(CFLAGS)), (source.name, source.read_text())]
    parts += [(f"src/{p.name}", p.read_text()) for p in headers] + sorted(generated.items())
    for name, text in parts:
        h.update(f"{name}\0{len(text)}\0{text}".encode())

    def make(path: Path) -> None:
        with tempfile.TemporaryDirectory(prefix=f"nonholo-{kind}-") as tmp:
            for name, text in generated.items():
                (Path(tmp) / name).write_text(text)
            part = path.with_name(f".{path.name}.{os.getpid()}.part")
            _run([cc, *CFLAGS, "-I", tmp, "-I", str(C_ROOT / "src"), "-o", str(part), str(source), "-lm"], what)
            os.replace(part, path)

    return _cached(cache_dir() / kind, h.hexdigest(), what, make)


def master_library() -> ctypes.CDLL:
    """The loaded co-simulation master (``c/master.c``): from the cache ``cache_dir()/master``, else built once.

    Returns
    -------
    ctypes.CDLL
        The library (``nm_run``, ``nm_bare``, ``nm_layout``).

    Raises
    ------
    NoCompilerError, RuntimeError
        As :func:`library` (no compiler; gcc's messages).
    """
    return source_library("master", HOST_ROOT / "master.c", "the co-simulation master")
