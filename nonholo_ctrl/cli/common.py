"""What every command of the ``nonholo-ctrl`` package shares: the one-line error, number lists and output checks.

Every command reports a bad value as one line on stderr with exit status 2: it raises :class:`CommandError`
(a ``ValueError``) naming the option, and :func:`nonholo_ctrl.cli.main` prints its first line.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np


class CommandError(ValueError):
    """A bad command-line value: reported as one line, exit status 2."""


def numbers(text: str, what: str) -> Any:
    """Comma-separated numbers (rows separated by ';') as a float array.

    Parameters
    ----------
    text : str
        The numbers.
    what : str
        The option, for the message.

    Returns
    -------
    float or ndarray
        A scalar for one number, a 1-D array for one row, a 2-D array for rows.

    Raises
    ------
    CommandError
        On a value that is not a number or rows of different lengths.
    """
    try:
        rows = [[float(v) for v in row.split(",")] for row in text.strip().split(";")]
    except ValueError:
        raise CommandError(f"{what}: expected comma-separated numbers, got {text!r}") from None
    if len({len(r) for r in rows}) != 1:
        raise CommandError(f"{what}: rows of different lengths in {text!r}")
    arr = np.array(rows, dtype=float)
    if ";" in text:
        return arr
    return arr[0, 0] if arr.size == 1 else arr[0]


def check_output(text: str, option: str) -> Path:
    """The path of an output option, checked before any work: its folder exists and takes a new file (probed with a
    temporary file, removed), an existing file at it can be opened for writing, and it is not a folder.

    Parameters
    ----------
    text : str
        The option's value.
    option : str
        The option ("--csv", "--plot"), for the message.

    Returns
    -------
    Path
        ``text`` as a path, writable.

    Raises
    ------
    CommandError
        Naming the option, if the file cannot be written.
    """
    path = Path(text)
    folder = path.parent
    if path.is_dir():
        raise CommandError(f"{option} {text}: is a folder, not a file")
    if not folder.is_dir():
        what = "is not a folder" if folder.exists() else "does not exist"
        raise CommandError(f"{option} {text}: the folder {str(folder)!r} {what}")
    try:
        if path.exists():
            with open(path, "ab"):  # opening for append changes nothing
                pass
        else:
            fd, probe = tempfile.mkstemp(dir=folder, prefix=".nonholo-ctrl-probe-")
            os.close(fd)
            os.unlink(probe)
    except OSError as exc:
        raise CommandError(f"{option} {text}: cannot write there: {exc.strerror}") from None
    return path
