"""A minimal co-simulation host on fmpy for our FMUs: set and get by name, step at the FMU's dt, log capture.

Used by the tests and the benchmark; any FMI master (fmpy, libcosim, a C host) drives the FMUs the same way.
"""

from __future__ import annotations

import ctypes
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
from fmpy.fmi3 import FMU3Slave, fmi3LogMessageCallback


class FmuInstance:
    """One instance of an FMU file: ``set(x=...)``, ``get("v", "omega")``, ``step()`` (one dt), ``messages``.

    Several instances may share one unzip directory (``unzip_dir``), i.e. one loaded shared library.
    """

    def __init__(self, path, name: str = "instance", unzip_dir: str | None = None, start_time: float = 0.0,
                 init: dict | None = None, initialize: bool = True):
        self.path = Path(path)
        self.md = read_model_description(str(path))
        self.version = int(self.md.fmiVersion[0])
        self.unzip_dir = unzip_dir or extract(str(path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.vr.setdefault("time", 0)  # value reference 0 is time in every FMU of ours (unlisted in FMI 2.0)
        self.dt = float(self.md.defaultExperiment.stepSize)
        self.messages: list[str] = []
        ident = self.md.coSimulation.modelIdentifier
        if self.version == 2:
            self._log2 = fmi2CallbackLoggerTYPE(self._on_log2)
            self._callbacks = fmi2CallbackFunctions()
            self._callbacks.logger = self._log2
            self._callbacks.allocateMemory = ctypes.cast(None, type(self._callbacks.allocateMemory))
            self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.unzip_dir, modelIdentifier=ident,
                                 instanceName=name)
            self.fmu.instantiate(callbacks=self._callbacks, loggingOn=True)
            self.fmu.setupExperiment(startTime=start_time)
            self._get, self._set = self.fmu.getReal, self.fmu.setReal
        else:
            self._log3 = fmi3LogMessageCallback(self._on_log3)
            self.fmu = FMU3Slave(guid=self.md.instantiationToken, unzipDirectory=self.unzip_dir,
                                 modelIdentifier=ident, instanceName=name)
            self.fmu.instantiate(loggingOn=True, logMessage=self._log3)
            self._get, self._set = self.fmu.getFloat64, self.fmu.setFloat64
        self.start_time = float(start_time)
        self.steps = 0
        if initialize:
            self.initialize(**(init or {}))

    def _on_log2(self, env, instance, status, category, message) -> None:
        self.messages.append(message.decode() if message else "")

    def _on_log3(self, env, status, category, message) -> None:
        self.messages.append(message.decode() if message else "")

    @property
    def time(self) -> float:
        """Current communication point t0 + i dt (counted)."""
        return self.start_time + self.steps * self.dt

    def initialize(self, **values) -> None:
        """Enter initialization mode, set ``values`` (parameters, inputs) and leave it."""
        if self.version == 2:
            self.fmu.enterInitializationMode()
        else:
            self.fmu.enterInitializationMode(startTime=self.start_time)
        if values:
            self.set(**values)
        self.fmu.exitInitializationMode()

    def set(self, **values) -> None:
        """Set variables by name (floats)."""
        names = list(values)
        self._set([self.vr[n] for n in names], [float(values[n]) for n in names])

    def set_many(self, names, values) -> None:
        """Set variables ``names`` to ``values`` (sequences)."""
        self._set([self.vr[n] for n in names], [float(v) for v in values])

    def get(self, *names: str) -> np.ndarray:
        """Values of the variables ``names``."""
        return np.asarray(self._get([self.vr[n] for n in names]), dtype=float)

    def step(self, h: float | None = None) -> None:
        """One doStep of ``h`` (default dt) from the current communication point."""
        h = self.dt if h is None else h
        self.fmu.doStep(currentCommunicationPoint=self.time, communicationStepSize=h)
        self.steps += 1

    def free(self) -> None:
        """Terminate and free the instance."""
        try:
            self.fmu.terminate()
        finally:
            self.fmu.freeInstance()
