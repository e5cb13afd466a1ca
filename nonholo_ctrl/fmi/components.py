"""Components of a co-simulation: an FMU instance on fmpy's low-level API, a Python law, a Python plant, a noise
block. Every component has named inputs and outputs and the same four operations the master calls:
``set_inputs(values)``, ``outputs()`` (at the current communication point, for the inputs set; never advances),
``do_step(t, h)`` and ``close()``.

FMU calls go through fmpy's ctypes functions with buffers allocated once; every status is checked: a Warning is
logged, an Error (or Fatal, Discard) raises :class:`RuntimeError` naming the instance, the FMI function, the time and
the messages the FMU logged. ``close`` frees the instance and removes the unzip directory an :class:`Fmu` owns.

Variable types (:data:`TYPES`): FMI 2 Real, Integer, Enumeration, Boolean, String and FMI 3 Float32, Float64,
Int8 ... UInt64, Enumeration, Boolean, String are exchanged as inputs, outputs, parameters and start values; FMI 3
Binary and Clock variables (and arrays) are refused by name when an instance would have to exchange them. A
component whose inputs (outputs) are all Real / Float64 takes (gives) a float array through one reused buffer (the
fast path); any other mix goes through one buffer per type and gives an object array of Python floats, ints, bools
and strs.
"""

from __future__ import annotations

import ctypes
import logging
import math
import os
import shutil
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2True
from fmpy.fmi3 import FMU3Slave, fmi3LogMessageCallback

from nonholo_ctrl.loop import kernel, measurement_noise, noise_entropy
from nonholo_ctrl.models.integrators import method as integration_method

if TYPE_CHECKING:
    from nonholo_ctrl.protocol import Controller, Plant

logger = logging.getLogger(__name__)

STATUS = ("OK", "Warning", "Discard", "Error", "Fatal", "Pending")


@dataclass(frozen=True)
class FmiType:
    """An FMI variable type as the master exchanges it (the entries of :data:`TYPES`).

    Parameters
    ----------
    name : str
        The FMI type's name ("Real", "Float32", "UInt16", ...).
    kind : {"float", "int", "bool", "string"}
        What its values are.
    bits : int
        Width of a number (1 for Boolean, 0 for String).
    signed : bool
        Whether an integer is signed.
    ctype : ctypes type
        The ctypes element type of the FMI buffers.
    dtype : numpy.dtype
        The dtype a recording uses.
    function : str
        The FMI getter/setter suffix (``fmi2GetInteger``, ``fmi3SetUInt16``...).
    """

    name: str
    kind: str
    bits: int
    signed: bool
    ctype: Any  # a ctypes scalar type (c_double, c_int32, ...): ``ctype * n`` is its array type
    dtype: object
    function: str


def _t(name, kind, bits, signed, ctype, dtype, function=None):
    return FmiType(name, kind, bits, signed, ctype, np.dtype(dtype), function or name)


_INT = {f"{'U' if u else ''}Int{b}": _t(f"{'U' if u else ''}Int{b}", "int", b, not u,
                                        getattr(ctypes, f"c_{'u' if u else ''}int{b}"), f"{'u' if u else ''}int{b}")
        for b in (8, 16, 32, 64) for u in (False, True)}
#: the variable types the master exchanges, per FMI version (Enumeration as the integer type FMI gets it with)
TYPES = {
    2: {"Real": _t("Real", "float", 64, True, ctypes.c_double, np.float64),
        "Integer": _t("Integer", "int", 32, True, ctypes.c_int32, np.int32),
        "Enumeration": _t("Enumeration", "int", 32, True, ctypes.c_int32, np.int32, "Integer"),
        "Boolean": _t("Boolean", "bool", 1, False, ctypes.c_int32, np.bool_),
        "String": _t("String", "string", 0, False, ctypes.c_char_p, object)},
    3: {"Float32": _t("Float32", "float", 32, True, ctypes.c_float, np.float32),
        "Float64": _t("Float64", "float", 64, True, ctypes.c_double, np.float64),
        **_INT,
        "Enumeration": _t("Enumeration", "int", 64, True, ctypes.c_int64, np.int64, "Int64"),
        "Boolean": _t("Boolean", "bool", 1, False, ctypes.c_bool, np.bool_),
        "String": _t("String", "string", 0, False, ctypes.c_char_p, object)},
}
#: what a Python component's signals are (a float each)
FLOAT64 = TYPES[3]["Float64"]
SUPPORTED = ("FMI 2 Real, Integer, Enumeration, Boolean, String; FMI 3 Float32, Float64, Int8, UInt8, Int16, UInt16, "
             "Int32, UInt32, Int64, UInt64, Enumeration, Boolean, String (scalars)")
_MANTISSA = {32: 24, 64: 53}


def converts(src: FmiType, dst: FmiType) -> bool:
    """Whether every value of ``src`` is a value of ``dst``: the same kind, or a widening that keeps every value (an
    integer into a wider integer or into a float whose mantissa holds it, Float32 into Float64), as SSP 1.0 lets an
    Integer output drive a Real input.

    Float -> integer, Float64 -> Float32, Int64 -> Float64 (above 2**53), Boolean <-> numbers and String <-> anything
    else are lossy or undefined and refused.

    Parameters
    ----------
    src : FmiType
        The output's type.
    dst : FmiType
        The input's type.

    Returns
    -------
    bool
        True if the connection keeps every value.
    """
    if src.kind == dst.kind and src.kind in ("bool", "string"):
        return True
    if src.kind == "float":
        return dst.kind == "float" and src.bits <= dst.bits
    if src.kind != "int":
        return False
    if dst.kind == "float":
        return src.bits - src.signed <= _MANTISSA[dst.bits]
    if dst.kind != "int":
        return False
    if src.signed == dst.signed:
        return src.bits <= dst.bits
    return not src.signed and src.bits < dst.bits


def coerce(ftype: FmiType, value: object, where: str) -> Any:
    """A value as a Python value of an FMI type (ints also from integral floats, booleans from bools or 0 / 1).

    Parameters
    ----------
    ftype : FmiType
        The variable's type.
    value : object
        The value (a Python or numpy scalar, or a 0-d array).
    where : str
        What is being set, for the error message.

    Returns
    -------
    float or int or bool or str
        The value.

    Raises
    ------
    TypeError
        Naming ``where``, the type and the value, for a value of another kind (a str for a number, ...).
    ValueError
        For a non-integral value of an integer, a Boolean not 0 / 1, or an integer out of the type's range.
    """
    kind = ftype.kind
    if isinstance(value, np.ndarray) and value.shape == ():
        value = value.item()
    if kind == "string":
        if not isinstance(value, str):
            raise TypeError(f"{where} is a {ftype.name}: give a str, got {value!r}")
        return value
    if isinstance(value, (str, bytes)) or not isinstance(value, (int, float, np.integer, np.floating, np.bool_)):
        raise TypeError(f"{where} is a {ftype.name}: give a number, got {value!r}")
    if kind == "float":
        return float(value)
    if kind == "bool":
        if value in (0, 1):
            return bool(value)
        raise ValueError(f"{where} is a Boolean: give True / False (or 0 / 1), got {value!r}")
    if isinstance(value, (float, np.floating)):
        if not (math.isfinite(value) and float(value).is_integer()):
            raise ValueError(f"{where} is an {ftype.name}: give an integer, got {value!r}")
        value = int(value)
    value = int(value)
    lo, hi = (-(1 << (ftype.bits - 1)), (1 << (ftype.bits - 1)) - 1) if ftype.signed else (0, (1 << ftype.bits) - 1)
    if not lo <= value <= hi:
        raise ValueError(f"{where} is an {ftype.name} ({lo} ... {hi}), got {value!r}")
    return value


def _parse_start(ftype: FmiType | None, text):
    if ftype is None or text is None:
        return None
    if ftype.kind == "string":
        return str(text)
    if ftype.kind == "bool":
        return str(text).strip().lower() in ("true", "1")
    try:
        return float(text) if ftype.kind == "float" else int(text)
    except ValueError:
        return None


class Fmu:
    """A Co-Simulation FMU file, read and unzipped once: variables by causality, value references, step size.

    ``types`` gives each variable's :class:`FmiType` (None for a type the master does not exchange,
    :attr:`type_names` its name in the file). Use as a context manager or call :meth:`close` to remove the unzip
    directory; instances made by :meth:`instantiate` must be closed first.

    Parameters
    ----------
    path : str or Path
        The .fmu file (FMI 2.0 or 3.0 with Co-Simulation).
    connections : mapping of str to str, optional
        Renames variables, FMU name -> the registry's name (e.g. ``{"pos_x": "x", "yaw": "theta"}``).
    fast : bool, default True
        Instances call get/set/doStep as the raw ctypes functions of the loaded library (argument types as fmpy
        declares them, buffers reused, status checked here) instead of through fmpy's Python wrappers.
    unzip_dir : str, optional
        A directory this FMU is already unzipped in (another ``Fmu``'s), shared and left in place by :meth:`close`.
    partial : bool, default False
        Leave a ``connections`` name the FMU does not have to the caller (which shares one mapping between FMUs;
        :attr:`unmatched` lists them) instead of refusing it.

    Raises
    ------
    ValueError
        If the file does not exist, is not a Co-Simulation FMU, or (without ``partial``) ``connections`` names a
        variable it does not have.
    """

    def __init__(self, path: str | Path, connections: Mapping[str, str] | None = None, fast: bool = True,
                 unzip_dir: str | None = None, partial: bool = False):
        self.path = Path(path)
        self.fast = bool(fast)
        self.unzip_dir: str | None = None
        self._owns_unzip = False
        if not self.path.is_file():
            raise ValueError(f"FMU file {str(path)!r} does not exist")
        self.md = read_model_description(str(self.path))
        if self.md.coSimulation is None:
            raise ValueError(f"{self.path.name} is not a Co-Simulation FMU")
        self.version = int(self.md.fmiVersion[0])
        rename = dict(connections or {})
        own = {v.name for v in self.md.modelVariables}
        self.unmatched = tuple(k for k in rename if k not in own)
        if self.unmatched and not partial:
            raise ValueError(f"connections: {self.path.name} has no variables {list(self.unmatched)} "
                             f"(its variables: {sorted(own)})")
        table = TYPES[self.version]
        self.vr: dict[str, int] = {}
        self.causality: dict[str, str] = {}
        self.variability: dict[str, str] = {}
        self.types: dict[str, FmiType | None] = {}
        self.type_names: dict[str, str] = {}
        self.start: dict[str, object] = {}
        # settable before initialization mode (FMI 2 / 3: inputs, and non-constants with initial exact or approx)
        self.early: dict[str, bool] = {}
        for v in self.md.modelVariables:
            name = rename.get(v.name, v.name)
            self.early[name] = v.causality == "input" or (v.variability != "constant"
                                                          and v.initial in ("exact", "approx"))
            self.vr[name], self.causality[name], self.variability[name] = v.valueReference, v.causality, v.variability
            scalar = not getattr(v, "dimensions", None)
            self.types[name] = table.get(v.type) if scalar else None
            self.type_names[name] = v.type if scalar else f"{v.type} array"
            start = _parse_start(self.types[name], v.start)
            if start is not None:
                self.start[name] = start
        self.inputs = tuple(n for n, c in self.causality.items() if c == "input")
        self.outputs = tuple(n for n, c in self.causality.items() if c == "output")
        self.locals = tuple(n for n, c in self.causality.items() if c == "local" and self.variability[n] == "discrete"
                            # the item is checked not None first (mypy does not narrow a dict lookup)
                            and self.types[n] is not None and self.types[n].kind == "float")  # type: ignore[union-attr]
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
        self.unzip_dir = extract(str(self.path)) if unzip_dir is None else str(unzip_dir)

    def type_of(self, name: str, what: str = "variable") -> FmiType:
        """The :class:`FmiType` of variable ``name``; ValueError if the FMU has none, TypeError naming the FMU,
        the variable, its type and the supported types if the master does not exchange it."""
        if name not in self.vr:
            raise ValueError(f"{self.path.name} has no variable {name!r}")
        ftype = self.types.get(name, TYPES[self.version]["Real" if self.version == 2 else "Float64"])
        if ftype is None:
            raise TypeError(f"{self.path.name}: {what} {name!r} is of type {self.type_names[name]}, which the "
                            f"co-simulation master does not exchange (supported: {SUPPORTED})")
        return ftype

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


class _Group:
    """The variables of one FMI type among a component's inputs or outputs: their positions, value references,
    one reused buffer and the FMI getter / setter of the type."""

    def __init__(self, comp: FmuComponent, ftype: FmiType, positions, vrs):
        n = len(vrs)
        self.ftype, self.positions = ftype, np.array(positions, dtype=np.intp)
        self.vr, self.buf = (ctypes.c_uint32 * n)(*vrs), (ftype.ctype * n)()
        self.get, self.set = comp._function("Get", ftype), comp._function("Set", ftype)
        self.args = comp._args(self.vr, self.buf)

    def values(self) -> list:
        """The buffer as Python values of the type."""
        kind = self.ftype.kind
        if kind == "string":
            return [b.decode("utf-8", errors="replace") if b is not None else "" for b in self.buf]
        if kind == "bool":
            return [bool(b) for b in self.buf]
        return list(self.buf)

    def fill(self, values) -> None:
        """Put ``values`` (already of the type) into the buffer."""
        kind = self.ftype.kind
        if kind == "string":
            self.buf[:] = [str(v).encode("utf-8") for v in values]
        elif kind == "float":
            self.buf[:] = [float(v) for v in values]
        else:
            self.buf[:] = [int(v) for v in values]


class FmuComponent:
    """One FMU instance with checked calls; ``initialize(t0, values)`` sets parameters / start values in initialization
    mode. ``input_types`` / ``output_types``: the :class:`FmiType` of each input / output.

    Parameters
    ----------
    fmu : Fmu
        The opened FMU (unzipped).
    name : str
        The instance name.
    inputs, outputs : sequence of str, optional
        The variables exchanged as inputs and outputs; None (the default): all of the FMU's.

    Raises
    ------
    ValueError, TypeError
        For a variable the FMU does not have, or of a type the master does not exchange.
    RuntimeError
        If the FMU cannot be instantiated.
    """

    def __init__(self, fmu: Fmu, name: str, inputs: Sequence[str] | None = None,
                 outputs: Sequence[str] | None = None):
        self.fmu, self.name = fmu, name
        self.slave: Any = None  # fmpy's FMU2Slave / FMU3Slave once instantiated (fmpy has no type hints)
        self.input_names = tuple(fmu.inputs if inputs is None else inputs)
        self.output_names = tuple(fmu.outputs if outputs is None else outputs)
        # refused by name before anything is loaded
        self.input_types = tuple(fmu.type_of(n, "input") for n in self.input_names)
        self.output_types = tuple(fmu.type_of(n, "output") for n in self.output_names)
        self.feedthrough = fmu.feedthrough
        self.messages: list[str] = []
        self.t = 0.0
        self._failed = False
        md, ident = fmu.md, fmu.md.coSimulation.modelIdentifier
        if fmu.version == 2:
            self._log_cb = fmi2CallbackLoggerTYPE(lambda env, inst, status, cat, msg: self._log(status, msg))
            self._callbacks = fmi2CallbackFunctions()
            self._callbacks.logger = self._log_cb
            # a NULL function pointer (ctypes.cast takes None for NULL; typeshed does not list it)
            self._callbacks.allocateMemory = ctypes.cast(None, type(self._callbacks.allocateMemory))  # type: ignore[arg-type]
            self.slave = self._load(FMU2Slave, guid=md.guid, unzipDirectory=fmu.unzip_dir, modelIdentifier=ident,
                                    instanceName=name)
            self._call("instantiate", self.slave.instantiate, callbacks=self._callbacks, loggingOn=True)
        else:
            self._log_cb = fmi3LogMessageCallback(lambda env, status, cat, msg: self._log(status, msg))
            self.slave = self._load(FMU3Slave, guid=md.instantiationToken, unzipDirectory=fmu.unzip_dir,
                                    modelIdentifier=ident, instanceName=name)
            self._call("instantiate", self.slave.instantiate, loggingOn=True, logMessage=self._log_cb)
            self._flags = (ctypes.c_bool(), ctypes.c_bool(), ctypes.c_bool(), ctypes.c_double())
        self.handle = self.slave.component
        # (name, callable): fmpy's wrapper method, or the ctypes function fmpy loaded (argtypes set) when fast
        self._real = TYPES[fmu.version]["Real" if fmu.version == 2 else "Float64"]
        self._get_fn, self._set_fn = self._function("Get", self._real), self._function("Set", self._real)
        self._step_fn = self._named(f"fmi{fmu.version}DoStep")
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
        # every other type mix: one buffer per type (None: the Float64 fast path)
        self._in_groups = self._groups(self.input_names, self.input_types)
        self._out_groups = self._groups(self.output_names, self.output_types)
        self._out_dtype = float if all(t.kind == "float" for t in self.output_types) else object

    def _load(self, cls, **kwargs):
        """fmpy's slave of ``cls``; fmpy changes into the binary's folder to load it and does not come back when
        loading fails: the working directory is restored and the failure raised as RuntimeError naming the FMU."""
        cwd = os.getcwd()
        try:
            return cls(**kwargs)
        except Exception as exc:
            raise RuntimeError(f"FMU {self.name!r} ({self.fmu.path.name}): its binary could not be loaded: "
                               f"{exc}") from None
        finally:
            if os.getcwd() != cwd:
                os.chdir(cwd)

    def _named(self, function: str) -> tuple:
        return function, getattr(self.slave.dll, function) if self.fmu.fast else getattr(self.slave, function)

    def _function(self, direction: str, ftype: FmiType) -> tuple:
        return self._named(f"fmi{self.fmu.version}{direction}{ftype.function}")

    def _groups(self, names, types) -> list[_Group] | None:
        if all(t.kind == "float" and t.bits == 64 for t in types):
            return None
        by_type: dict[FmiType, list[int]] = {}
        for k, t in enumerate(types):
            by_type.setdefault(t, []).append(k)
        return [_Group(self, t, pos, [self.fmu.vr[names[k]] for k in pos]) for t, pos in by_type.items()]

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

    def initialize(self, t0: float = 0.0, values: Mapping[str, object] | None = None) -> None:
        """Set ``values`` (parameters, start values, inputs), go through initialization mode at ``t0``."""
        self.enter(t0, values)
        self.exit()

    def enter(self, t0: float = 0.0, values: Mapping[str, object] | None = None) -> None:
        """Set ``values`` as fmpy's ``simulate_fmu`` sets start values: those settable in the instantiated state
        (inputs, parameters and start values with initial exact / approx) before entering initialization mode at
        ``t0``, the others in it. The instance stays in initialization mode (inputs may be set, outputs read)
        until :meth:`exit`."""
        values = dict(values or {})
        early = {k: v for k, v in values.items() if self.fmu.early.get(k, False)}
        if early:
            self.set(early)
        self.t = float(t0)
        if self.fmu.version == 2:
            self._call("fmi2SetupExperiment", self.slave.setupExperiment, startTime=self.t)
            self._call("fmi2EnterInitializationMode", self.slave.enterInitializationMode)
        else:
            self._call("fmi3EnterInitializationMode", self.slave.enterInitializationMode, startTime=self.t)
        late = {k: v for k, v in values.items() if k not in early}
        if late:
            self.set(late)

    def exit(self) -> None:
        """Leave initialization mode."""
        self._call("exitInitializationMode", self.slave.exitInitializationMode)

    def _where(self, name: str) -> str:
        return f"FMU {self.name!r} ({self.fmu.path.name}) variable {name!r}"

    def _typed(self, names) -> tuple[list[FmiType], list[_Group]]:
        types = [self.fmu.type_of(n) for n in names]
        return types, self._groups(names, types) or [_Group(self, self._real, range(len(names)),
                                                             [self.fmu.vr[n] for n in names])]

    def set(self, values: Mapping[str, object]) -> None:
        """Set variables by name; each value is checked against the variable's type (:func:`coerce`)."""
        names = list(values)
        unknown = [n for n in names if n not in self.fmu.vr]
        if unknown:
            raise ValueError(f"FMU {self.name!r} ({self.fmu.path.name}) has no variables {unknown}")
        types, groups = self._typed(names)
        coerced = [coerce(t, values[n], self._where(n)) for n, t in zip(names, types, strict=True)]
        for g in groups:
            g.fill([coerced[k] for k in g.positions])
            self._invoke(g.set, *g.args)

    def get(self, *names: str) -> np.ndarray:
        """Values of the variables ``names`` (a float array if all are floats, else an object array)."""
        types, groups = self._typed(names)
        out = np.empty(len(names), dtype=float if all(t.kind == "float" for t in types) else object)
        for g in groups:
            self._invoke(g.get, *g.args)
            out[g.positions] = g.values()
        return out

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

    def set_inputs(self, values: Sequence[Any]) -> None:
        """Set the inputs (in ``input_names`` order; values of their types, as the master's connections give)."""
        if self._in_groups is not None:
            for g in self._in_groups:
                g.fill([values[k] for k in g.positions])
                self._invoke(g.set, *g.args)
        elif self._in_buf._length_:
            self._in_view[:] = values  # into the ctypes buffer (float conversion and size checked by numpy)
            self._invoke(self._set_fn, *self._in_args)

    def outputs(self) -> np.ndarray:
        """The outputs (in ``output_names`` order) at the current communication point."""
        if self._out_groups is None:
            self._invoke(self._get_fn, *self._out_args)
            return self._out_view.copy()
        out = np.empty(len(self.output_names), dtype=self._out_dtype)
        for g in self._out_groups:
            self._invoke(g.get, *g.args)
            out[g.positions] = g.values()
        return out

    def controller_state(self) -> np.ndarray:
        """The discrete local Real / Float variables (a law FMU's controller state)."""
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
    ``do_step``. Evaluated as a batch of one (as ``simulate`` evaluates a single run).

    Parameters
    ----------
    controller : Controller
        The law.
    name : str, default "controller"
        The component's name.
    """

    def __init__(self, controller: Controller, name: str = "controller"):
        self.controller, self.name = controller, name
        self.input_names = tuple(controller.measurement_names)
        self.output_names = tuple(controller.command_names)
        self._advance = kernel(controller)
        self.needs_inputs = True  # no output before the first measurement
        self.feedthrough = True
        self.y: np.ndarray | None
        self.xc: Any  # None until the first measurement, then the (1, n_states) controller state
        self._cache: tuple[np.ndarray, np.ndarray] | None
        self.t, self.y, self.xc, self._cache, self._stepped = 0.0, None, None, None, False

    def initialize(self, t0: float = 0.0, values: Mapping[str, Any] | None = None) -> None:
        """Start at ``t0``; the controller state is set from the measurement held at the first step."""
        self.t, self.y, self.xc, self._cache, self._stepped = float(t0), None, None, None, False

    def set_inputs(self, values: npt.ArrayLike) -> None:
        """Set the measurement (before the first step: also the controller state it starts from)."""
        self.y = np.asarray(values, dtype=float).reshape(1, -1)
        if not self._stepped:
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
        self._cache, self._stepped = None, True
        self.t = t + h

    def close(self) -> None:
        """Nothing to free."""


class PlantComponent:
    """A Python plant integrated by ``method`` of :data:`~nonholo_ctrl.models.integrators.METHODS` (as
    :class:`~nonholo_ctrl.loop.ClosedLoop` integrates it), as a batch of one.

    Parameters
    ----------
    plant : Plant
        The plant.
    name : str, default "plant"
        The component's name.
    method : {"exact", "euler", "rk4"}, default "exact"
        The integration method.
    """

    def __init__(self, plant: Plant, name: str = "plant", method: str = "exact"):
        self.plant, self.name = plant, name
        self.input_names, self.output_names = tuple(plant.input_names), tuple(plant.output_names)
        self.state_names = tuple(plant.state_names)
        self.feedthrough = False
        self._integrate = integration_method(method)
        self.q: Any = None  # the (1, n_states) state once initialize() set it
        self.u = np.zeros((1, len(self.input_names)))

    def initialize(self, t0: float = 0.0, values: Mapping[str, float] | None = None) -> None:
        """Set the state from ``values`` (``<state>_start`` as for an FMU plant)."""
        values = values or {}
        q = np.array([[float(values[f"{s}_start"]) for s in self.state_names]])
        self.q = self.plant.validate_state(q, "q0")

    def set_inputs(self, values: npt.ArrayLike) -> None:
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
    :class:`~nonholo_ctrl.loop.ClosedLoop` does, so a run with the same seed sees the same noise.

    Parameters
    ----------
    names : sequence of str
        The signals.
    sigma : float or array_like
        Standard deviation(s), one or one per signal, in the signals' units.
    seed : int, optional
        The noise seed.
    name : str, default "noise"
        The component's name.
    dt : float, default 1.0
        The sampling period, s (sample i is at i dt).
    """

    def __init__(self, names: Sequence[str], sigma: npt.ArrayLike, seed: int | None = None, name: str = "noise",
                 dt: float = 1.0):
        from nonholo_ctrl.loop import noise_sigma

        self.name, self.input_names, self.output_names = name, tuple(names), tuple(names)
        self.sigma = noise_sigma(sigma, len(self.input_names))
        self._entropy = noise_entropy(seed)
        self.feedthrough = True
        self.dt = float(dt)
        self.t, self.y = 0.0, np.zeros(len(self.input_names))

    def initialize(self, t0: float = 0.0, values: Mapping[str, Any] | None = None) -> None:
        """Start at ``t0``."""
        self.t0 = self.t = float(t0)

    def set_inputs(self, values: npt.ArrayLike) -> None:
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
