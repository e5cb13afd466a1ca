"""The errors of a campaign, each one line: a bad spec, a refused output folder, a failed write, no scheduler."""

from __future__ import annotations

import signal


class SpecError(ValueError):
    """A campaign specification that cannot run (or is over a size limit); the message is one line naming the bad
    entry."""


class FolderError(ValueError):
    """The output folder cannot take this campaign: it holds another spec's results, another run holds its lock,
    or (``no_overwrite``) a task file would have to be replaced."""


class WriteError(RuntimeError):
    """A file of the campaign could not be written (full disk, unwritable folder); every task written before is
    kept and no temporary file is left.

    Parameters
    ----------
    message : str
        The one-line message.
    errno : int, optional
        The OS error number of the failed write (``errno.ENOSPC`` for a full disk), if any.
    """

    def __init__(self, message: str, errno: int | None = None) -> None:
        super().__init__(message)
        self.errno = errno


class SchedulerError(RuntimeError):
    """The Dask scheduler given to the run could not be reached within its timeout."""


class Interrupted(KeyboardInterrupt):
    """A campaign stopped by a signal (SIGINT, SIGTERM, SIGHUP) while it held its folder's lock.

    Parameters
    ----------
    signum : int, default signal.SIGINT
        The signal's number (its name is the message).
    """

    def __init__(self, signum: int = signal.SIGINT) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum
