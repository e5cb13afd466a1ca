"""Components of a co-simulation: an FMU instance on fmpy's low-level API, a Python law, a Python plant, a noise
block. Every component has named inputs and outputs and the same four operations the master calls:
``set_inputs(values)``, ``outputs()`` (at the current communication point, for the inputs set; never advances),
``do_step(t, h)`` and ``close()``.

FMU calls go through fmpy's ctypes functions with buffers allocated once; every status is checked: a Warning is
logged, an Error (or Fatal, Discard) raises :class:`RuntimeError` naming the instance, the FMI function, the time and
the messages the FMU logged. ``close`` frees the instance and removes the unzip directory an :class:`Fmu` owns.
"""

from __future__ import annotations

import ctypes
import logging
import shutil
from collections.abc import Mapping
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2True
from fmpy.fmi3 import FMU3Slave, fmi3LogMessageCallback

from nonholo_ctrl.loop import kernel, measurement_noise, noise_entropy
from nonholo_ctrl.models.integrators import method as integration_method

logger = logging.getLogger(__name__)

STATUS = ("OK", "Warning", "Discard", "Error", "Fatal", "Pending")


class Fmu:
    """A Co-Simulation FMU file, read and unzipped once: variables by causality, value references, step size.

    ``connections`` renames variables (FMU name -> the registry's name, e.g. ``{"pos_x": "x", "yaw": "theta"}``).
    ``fast``: instances call get/set/doStep as the raw ctypes functions of the loaded library (argument types as
    fmpy declares them, buffers reused, status checked here) instead of through fmpy's Python wrappers.
    Use as a context manager or call :meth:`close` to remove the unzip directory; instances made by
    :meth:`instantiate` must be closed first. ``unzip_dir``: a directory this FMU is already unzipped in (another
    ``Fmu``'s), shared and left in place by :meth:`close`.
    """

    def __init__(self, path, connections: Mapping[str, str] | None = None, fast: bool = True,
                 unzip_dir: str | None = None):
        self.path = Path(path)
        self.fast = bool(fast)
        if not self.path.is_file():
            raise ValueError(f"FMU file {str(path)!r} does not exist")
        self.md = read_model_description(str(self.path))
        if self.md.coSimulation is None:
            raise ValueError(f"{self.path.name} is not a Co-Simulation FMU")
        self.version = int(self.md.fmiVersion[0])
        rename = dict(connections or {})
        self.vr: dict[str, int] = {}
        self.causality: dict[str, str] = {}
        self.variability: dict[str, str] = {}
        self.start: dict[str, float] = {}
        for v in self.md.modelVariables:
            name = rename.get(v.name, v.name)
            self.vr[name], self.causality[name], self.variability[name] = v.valueReference, v.causality, v.variability
            if v.start is not None and v.type in ("Real", "Float64"):
                self.start[name] = float(v.start)
        self.inputs = tuple(n for n, c in self.causality.items() if c == "input")
        self.outputs = tuple(n for n, c in self.causality.items() if c == "output")
        self.locals = tuple(n for n, c in self.causality.items() if c == "local" and self.variability[n] == "discrete")
        self.tunable = tuple(n for n, c in self.causality.items()
                             if c == "parameter" and self.variability[n] == "tunable")
        self.starts = tuple(n for n, c in self.causality.items() if c == "parameter" and n.endswith("_start"))
        ex = self.md.defaultExperiment
        self.dt = float(ex.stepSize) if ex is not None and ex.stepSize is not None else None
        self.fixed_step = not self.md.coSimulation.canHandleVariableCommunicationStepSize
        # direct feedthrough unless ModelStructure declares every output independent of the inputs
        deps = [o.dependencies for o in self.md.outputs]
        self.feedthrough = bool(self.inputs) and (not deps or any(d is None or len(d) > 0 for d in deps))
        self._owns_unzip = unzip_dir is None
        self.unzip_dir: str | None = extract(str(self.path)) if unzip_dir is None else str(unzip_dir)

    def instantiate(self, name: str) -> FmuComponent:
        """A new instance (not yet initialised) sharing this unzip directory."""
        if self.unzip_dir is None:
            raise RuntimeError(f"{self.path.name}: the FMU has been closed")
        return FmuComponent(self, name)

    def close(self) -> None:
        """Remove the unzip directory (unless it was given)."""
        if self.unzip_dir is not None and self._owns_unzip:
            shutil.rmtree(self.unzip_dir, ignore_errors=True)
        self.unzip_dir = None

    def __enter__(self) -> Fmu:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class FmuComponent:
    """One FMU instance with checked calls; ``initialize(t0, values)`` sets parameters / start values in
    initialization mode."""

    def __init__(self, fmu: Fmu, name: str, inputs=None, outputs=None):
        self.fmu, self.name = fmu, name
        self.input_names = tuple(fmu.inputs if inputs is None else inputs)
        self.output_names = tuple(fmu.outputs if outputs is None else outputs)
        self.feedthrough = fmu.feedthrough
        self.messages: list[str] = []
        self.t = 0.0
        self._failed = False
        md, ident = fmu.md, fmu.md.coSimulation.modelIdentifier
        if fmu.version == 2:
            self._log_cb = fmi2CallbackLoggerTYPE(lambda env, inst, status, cat, msg: self._log(status, msg))
            self._callbacks = fmi2CallbackFunctions()
            self._callbacks.logger = self._log_cb
            self._callbacks.allocateMemory = ctypes.cast(None, type(self._callbacks.allocateMemory))
            self.slave = FMU2Slave(guid=md.guid, unzipDirectory=fmu.unzip_dir, modelIdentifier=ident,
                                   instanceName=name)
            self._call("instantiate", self.slave.instantiate, callbacks=self._callbacks, loggingOn=True)
            self.handle = self.slave.component
            names = ("fmi2GetReal", "fmi2SetReal", "fmi2DoStep")
        else:
            self._log_cb = fmi3LogMessageCallback(lambda env, status, cat, msg: self._log(status, msg))
            self.slave = FMU3Slave(guid=md.instantiationToken, unzipDirectory=fmu.unzip_dir, modelIdentifier=ident,
                                   instanceName=name)
            self._call("instantiate", self.slave.instantiate, loggingOn=True, logMessage=self._log_cb)
            self.handle = self.slave.component
            names = ("fmi3GetFloat64", "fmi3SetFloat64", "fmi3DoStep")
            self._flags = (ctypes.c_bool(), ctypes.c_bool(), ctypes.c_bool(), ctypes.c_double())
        # (name, callable): fmpy's wrapper method, or the ctypes function fmpy loaded (argtypes set) when fast
        self._get_fn, self._set_fn, self._step_fn = (
            (n, getattr(self.slave.dll, n) if fmu.fast else getattr(self.slave, n)) for n in names)
        self._in_vr, self._in_buf = self._buffers(self.input_names)
        self._out_vr, self._out_buf = self._buffers(self.output_names)
        self._loc_vr, self._loc_buf = self._buffers(fmu.locals)
        # argument tuples built once: the per-step calls reuse them (and the buffers in them)
        self._in_args = self._args(self._in_vr, self._in_buf)
        self._out_args = self._args(self._out_vr, self._out_buf)
        self._loc_args = self._args(self._loc_vr, self._loc_buf)
        self._out_view = np.ctypeslib.as_array(self._out_buf) if self._out_buf._length_ else np.zeros(0)
        self._in_view = np.ctypeslib.as_array(self._in_buf) if self._in_buf._length_ else np.zeros(0)
        self._loc_view = np.ctypeslib.as_array(self._loc_buf) if self._loc_buf._length_ else np.zeros(0)
        self._step_tail = (fmi2True,) if fmu.version == 2 else (True, *(ctypes.byref(f) for f in self._flags))

    def _args(self, vr, buf) -> tuple:
        n = len(vr)
        return (self.handle, vr, n, buf) if self.fmu.version == 2 else (self.handle, vr, n, buf, n)

    def _buffers(self, names) -> tuple:
        n = len(names)
        return (ctypes.c_uint32 * n)(*(self.fmu.vr[v] for v in names)), (ctypes.c_double * n)()

    def _log(self, status: int, message: bytes | None) -> None:
        text = message.decode(errors="replace") if message else ""
        self.messages.append(text)
        level = logging.DEBUG if status == 0 else logging.WARNING if status == 1 else logging.ERROR
        logger.log(level, "FMU %s: %s", self.name, text)

    def _fail(self, function: str, status: int):
        self._failed = True
        label = STATUS[status] if 0 <= status < len(STATUS) else str(status)
        logged = "; ".join(m for m in self.messages if m) or "no message logged"
        return RuntimeError(f"FMU {self.name!r} ({self.fmu.path.name}): {function} returned {label} at t = "
                            f"{self.t:.9g} s: {logged}")

    def _call(self, function: str, fn, *args, **kwargs):
        try:
            res = fn(*args, **kwargs)
        except FMICallException as exc:
            raise self._fail(exc.function, exc.status) from None
        if isinstance(res, int) and res == 1:
            logger.warning("FMU %s: %s returned Warning at t = %.9g s", self.name, function, self.t)
        return res

    def initialize(self, t0: float = 0.0, values: Mapping[str, float] | None = None) -> None:
        """Enter initialization mode at ``t0``, set ``values`` (parameters, start values, inputs), leave it."""
        self.t = float(t0)
        if self.fmu.version == 2:
            self._call("fmi2SetupExperiment", self.slave.setupExperiment, startTime=self.t)
            self._call("fmi2EnterInitializationMode", self.slave.enterInitializationMode)
        else:
            self._call("fmi3EnterInitializationMode", self.slave.enterInitializationMode, startTime=self.t)
        if values:
            self.set(values)
        self._call("exitInitializationMode", self.slave.exitInitializationMode)

    def set(self, values: Mapping[str, float]) -> None:
        """Set variables by name."""
        names = list(values)
        vr, buf = self._buffers(names)
        buf[:] = [float(values[n]) for n in names]
        self._raw(self._set_fn, vr, buf)

    def get(self, *names: str) -> np.ndarray:
        """Values of the variables ``names``."""
        vr, buf = self._buffers(names)
        self._raw(self._get_fn, vr, buf)
        return np.array(buf[:])

    def _invoke(self, named, *args) -> None:
        name, fn = named
        try:
            res = fn(*args)
        except FMICallException as exc:
            raise self._fail(exc.function, exc.status) from None
        if res > 1:
            raise self._fail(name, res)
        if res == 1:
            logger.warning("FMU %s: %s returned Warning at t = %.9g s", self.name, name, self.t)

    def _raw(self, named, vr, buf) -> None:
        self._invoke(named, *self._args(vr, buf))

    def set_inputs(self, values) -> None:
        """Set the inputs (in ``input_names`` order)."""
        if self._in_buf._length_:
            self._in_view[:] = values  # into the ctypes buffer (float conversion and size checked by numpy)
            self._invoke(self._set_fn, *self._in_args)

    def outputs(self) -> np.ndarray:
        """The outputs (in ``output_names`` order) at the current communication point."""
        self._invoke(self._get_fn, *self._out_args)
        return self._out_view.copy()

    def controller_state(self) -> np.ndarray:
        """The discrete local variables (a law FMU's controller state)."""
        if self._loc_buf._length_:
            self._invoke(self._get_fn, *self._loc_args)
        return self._loc_view.copy()

    def do_step(self, t: float, h: float) -> None:
        """doStep from the communication point ``t`` over ``h``."""
        self.t = t
        self._invoke(self._step_fn, self.handle, t, h, *self._step_tail)
        self.t = t + h

    def close(self) -> None:
        """Terminate (unless it failed) and free the instance; never raises."""
        if self.slave is None:
            return
        try:
            if not self._failed:
                self.slave.terminate()
        except Exception as exc:
            logger.warning("FMU %s: terminate failed: %s", self.name, exc)
        try:
            self.slave.freeInstance()
        except Exception as exc:
            logger.warning("FMU %s: freeInstance failed: %s", self.name, exc)
        self.slave = None


class LawComponent:
    """A Python controller stepped by its kernel (the law's ``advance``, as :class:`~nonholo_ctrl.loop.ClosedLoop`
    steps it) with FMU semantics: outputs for the inputs set at the current point, the state advanced by
    ``do_step``. Evaluated as a batch of one (as ``simulate`` evaluates a single run)."""

    def __init__(self, controller, name: str = "controller"):
        self.controller, self.name = controller, name
        self.input_names = tuple(controller.measurement_names)
        self.output_names = tuple(controller.command_names)
        self._advance = kernel(controller)
        self.needs_inputs = True  # no output before the first measurement
        self.feedthrough = True
        self.t, self.y, self.xc, self._cache = 0.0, None, None, None

    def initialize(self, t0: float = 0.0, values=None) -> None:
        """Start at ``t0``; the controller state is set from the first measurement."""
        self.t, self.y, self.xc, self._cache = float(t0), None, None, None

    def set_inputs(self, values) -> None:
        """Set the measurement."""
        self.y = np.asarray(values, dtype=float).reshape(1, -1)
        if self.xc is None:
            self.xc = np.asarray(self.controller.initial_state(self.y), dtype=float)
        self._cache = None

    def _evaluate(self) -> tuple[np.ndarray, np.ndarray]:
        if self._cache is None:
            if self.y is None:
                raise RuntimeError(f"{self.name}: outputs() before the first set_inputs()")
            self._cache = self._advance(self.t, self.xc, self.y)
        return self._cache

    def outputs(self) -> np.ndarray:
        """The input u for the current measurement and state."""
        return np.asarray(self._evaluate()[0], dtype=float)[0]

    def controller_state(self) -> np.ndarray:
        """The controller state held now (before the switch the current sample triggers)."""
        return np.asarray(self.xc, dtype=float)[0]

    def do_step(self, t: float, h: float) -> None:
        """Take the switched state of the sample at ``t``."""
        self.t = t
        self.xc = self._evaluate()[1]
        self._cache = None
        self.t = t + h

    def close(self) -> None:
        """Nothing to free."""


class PlantComponent:
    """A Python plant integrated by ``method`` of :data:`~nonholo_ctrl.models.integrators.METHODS` (as
    :class:`~nonholo_ctrl.loop.ClosedLoop` integrates it), as a batch of one."""

    def __init__(self, plant, name: str = "plant", method: str = "exact"):
        self.plant, self.name = plant, name
        self.input_names, self.output_names = tuple(plant.input_names), tuple(plant.output_names)
        self.state_names = tuple(plant.state_names)
        self.feedthrough = False
        self._integrate = integration_method(method)
        self.q = None
        self.u = np.zeros((1, len(self.input_names)))

    def initialize(self, t0: float = 0.0, values: Mapping[str, float] | None = None) -> None:
        """Set the state from ``values`` (``<state>_start`` as for an FMU plant)."""
        values = values or {}
        q = np.array([[float(values[f"{s}_start"]) for s in self.state_names]])
        self.q = self.plant.validate_state(q, "q0")

    def set_inputs(self, values) -> None:
        """Set the input held over the next step."""
        self.u = np.asarray(values, dtype=float).reshape(1, -1)

    def outputs(self) -> np.ndarray:
        """The plant's output at the current state."""
        return np.asarray(self.plant.output(self.q), dtype=float)[0]

    def do_step(self, t: float, h: float) -> None:
        """One step of the integration method."""
        self.q = self._integrate(self.plant, t, self.q, self.u, h)

    def close(self) -> None:
        """Nothing to free."""


class NoiseComponent:
    """Adds seeded Gaussian noise to signals ``names`` (outputs named like the inputs): sample i draws as
    :class:`~nonholo_ctrl.loop.ClosedLoop` does, so a run with the same seed sees the same noise."""

    def __init__(self, names, sigma, seed: int | None = None, name: str = "noise", dt: float = 1.0):
        from nonholo_ctrl.loop import noise_sigma

        self.name, self.input_names, self.output_names = name, tuple(names), tuple(names)
        self.sigma = noise_sigma(sigma, len(self.input_names))
        self._entropy = noise_entropy(seed)
        self.feedthrough = True
        self.dt = float(dt)
        self.t, self.y = 0.0, np.zeros(len(self.input_names))

    def initialize(self, t0: float = 0.0, values=None) -> None:
        """Start at ``t0``."""
        self.t0 = self.t = float(t0)

    def set_inputs(self, values) -> None:
        """Set the clean signal."""
        self.y = np.asarray(values, dtype=float)

    def outputs(self) -> np.ndarray:
        """The signal plus the noise of the current sample (index counted from ``dt``)."""
        i = round((self.t - self.t0) / self.dt)
        return self.y + self.sigma * measurement_noise(self._entropy, i, (1, len(self.y)))[0]

    def do_step(self, t: float, h: float) -> None:
        """Move to the next sample."""
        self.t = t + h

    def close(self) -> None:
        """Nothing to free."""
