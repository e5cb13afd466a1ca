"""The C tree and the C compiler every build of it uses: the FMU exporter's, the native kernels' and the C master's.

The tree is package data (``nonholo_ctrl/cmodel/c``, linked as ``fmu/`` at the top of the repository), so an
installed wheel exports FMUs; :data:`CFLAGS` are the flags of every shared object built from it.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

__all__ = ["CFLAGS", "C_ROOT", "NoCompilerError", "find_compiler"]

#: the C tree: ``models/<name>.c``, ``src/`` (the co-simulation layer, the FMI adapters), ``include/``
C_ROOT = Path(__file__).resolve().parent / "c"
#: the flags of a shared object built from the tree (only the FMI API exported, no floating-point contraction)
CFLAGS = ("-std=c99", "-O2", "-fPIC", "-shared", "-fvisibility=hidden", "-ffp-contract=off",
          "-Wall", "-Wextra", "-Werror")


class NoCompilerError(RuntimeError):
    """No C compiler on PATH (or $CC is not one): an FMU cannot be exported on this machine."""


def find_compiler() -> str:
    """The C compiler: $CC or gcc on PATH.

    Returns
    -------
    str
        The compiler command.

    Raises
    ------
    NoCompilerError
        If there is none (one line).
    """
    cc = os.environ.get("CC") or shutil.which("gcc")
    if not cc or not shutil.which(cc):
        raise NoCompilerError("no C compiler: FMU export needs gcc on PATH (or CC set to a C compiler)")
    return cc
