"""One of our FMUs driven by hand (scripts, tests): set and get by name, step at the FMU's dt, the logged messages.

A thin convenience over :class:`~nonholo_ctrl.cosim.components.Fmu` and its instances
(:class:`~nonholo_ctrl.cosim.components.FmuComponent`, the co-simulation master's components): every call is checked
there (an Error status raises :class:`RuntimeError` naming the FMI function, the time and the FMU's messages).
Any FMI master (fmpy, libcosim, a C host) drives the FMUs the same way.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from nonholo_ctrl.cosim.components import Fmu

if TYPE_CHECKING:
    from pathlib import Path


class FmuInstance:
    """One instance of an FMU file: ``set(x=...)``, ``get("v", "omega")``, ``step()`` (one dt), ``messages``.

    Several instances may share one unzip directory (one loaded shared library); the instance removes only a
    directory it unzipped itself. ``time`` counts communication points, t0 + i dt (our FMUs give the same value as
    their variable ``time``, value reference 0, unlisted in FMI 2.0). ``component`` is the instance (an
    :class:`~nonholo_ctrl.cosim.components.Fmi2Component` or :class:`~nonholo_ctrl.cosim.components.Fmi3Component`:
    its FMU-state API ``get_state`` / ``set_state`` / ``serialize_state`` ..., ``reset``); ``fmu`` is fmpy's slave
    under it (for scripts probing the FMI calls themselves).

    Parameters
    ----------
    path : str or Path
        The .fmu file (one of ours: it declares its step size dt).
    name : str, default "instance"
        The instance name.
    unzip_dir : str, optional
        A directory the FMU is already unzipped in (shared, left in place).
    start_time : float, default 0.0
        t0, s.
    init : dict, optional
        Values set in initialization mode (parameters, start values, inputs).
    initialize : bool, default True
        Initialise now (else call :meth:`initialize`).

    Raises
    ------
    ValueError
        If the file does not exist or is not a Co-Simulation FMU.
    RuntimeError
        If the FMU reports an Error.
    """

    def __init__(self, path: str | Path, name: str = "instance", unzip_dir: str | None = None,
                 start_time: float = 0.0, init: dict[str, Any] | None = None, initialize: bool = True):
        self.file = Fmu(path, unzip_dir=unzip_dir)
        self.md, self.version, self.unzip_dir = self.file.md, self.file.version, self.file.unzip_dir
        self.file.vr.setdefault("time", 0)  # our FMUs' value reference 0
        self.vr = self.file.vr
        self.dt = self.file.dt
        self.component = self.file.instantiate(name)
        self.fmu = self.component.slave
        self.messages = self.component.messages
        self.start_time = float(start_time)
        self.steps = 0
        if initialize:
            self.initialize(**(init or {}))

    @property
    def time(self) -> float:
        """Current communication point t0 + i dt (counted)."""
        # our FMUs declare their step size (dt is None only for a third-party FMU without one)
        return self.start_time + self.steps * self.dt  # type: ignore[operator]

    def initialize(self, **values: Any) -> None:
        """Set up the experiment at the start time, enter initialization mode, set ``values`` (parameters,
        start values, inputs) and leave it."""
        self.component.initialize(self.start_time, values)

    def set(self, **values: Any) -> None:
        """Set variables by name (floats)."""
        self.component.set(values)

    def set_many(self, names: Sequence[str], values: Sequence[float]) -> None:
        """Set variables ``names`` to ``values`` (sequences)."""
        self.component.set({n: float(v) for n, v in zip(names, values, strict=True)})

    def get(self, *names: str) -> np.ndarray:
        """Values of the variables ``names``."""
        return self.component.get(*names)

    def step(self, h: float | None = None) -> None:
        """One doStep of ``h`` (default dt) from the current communication point."""
        self.component.do_step(self.time, self.dt if h is None else h)  # type: ignore[arg-type]  # as in time
        self.steps += 1

    def free(self) -> None:
        """Terminate and free the instance; remove the unzip directory if this instance made it."""
        try:
            self.component.close()
        finally:
            self.file.close()
