"""Components of a co-simulation, each a :class:`~nonholo_ctrl.protocol.Component` (the one contract the master,
the python-control FMU block and the rover's FMU plant use): an FMU instance on fmpy's low-level API
(:class:`Fmi2Component` or :class:`Fmi3Component`, made by :meth:`Fmu.instantiate`; everything FMI 2 and 3 do
differently lives in those two classes), a Python law, a Python plant, a noise block. Every component has named,
typed inputs and outputs and the operations the master calls: ``enter(t0, values)`` / ``exit()`` (initialization
mode), ``set_inputs(values)``, ``outputs()`` (at the current communication point, for the inputs set; never
advances), ``do_step(t, h)`` and ``close()``. An FMU instance also saves and restores its FMU state
(``get_state`` / ``set_state`` / ``free_state``, ``serialize_state`` / ``deserialize_state``, ``reset``).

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

from nonholo_ctrl.loop import kernel, measurement_noise, noise_entropy, noise_sigma
from nonholo_ctrl.models.integrators import method as integration_method
from nonholo_ctrl.protocol import SignalType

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
#: the 64-bit float type of each FMI version (a variable's type where the file names none)
REAL = {2: TYPES[2]["Real"], 3: FLOAT64}
SUPPORTED = ("FMI 2 Real, Integer, Enumeration, Boolean, String; FMI 3 Float32, Float64, Int8, UInt8, Int16, UInt16, "
             "Int32, UInt32, Int64, UInt64, Enumeration, Boolean, String (scalars)")
_MANTISSA = {32: 24, 64: 53}


def converts(src: SignalType, dst: SignalType) -> bool:
    """Whether every value of ``src`` is a value of ``dst``: the same kind, or a widening that keeps every value (an
    integer into a wider integer or into a float whose mantissa holds it, Float32 into Float64), as SSP 1.0 lets an
    Integer output drive a Real input.

    Float -> integer, Float64 -> Float32, Int64 -> Float64 (above 2**53), Boolean <-> numbers and String <-> anything
    else are lossy or undefined and refused.

    Parameters
    ----------
    src : SignalType
        The output's type (an :class:`FmiType`).
    dst : SignalType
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
        ftype = self.types.get(name, REAL[self.version])
        if ftype is None:
            raise TypeError(f"{self.path.name}: {what} {name!r} is of type {self.type_names[name]}, which the "
                            f"co-simulation master does not exchange (supported: {SUPPORTED})")
        return ftype

    def instantiate(self, name: str, inputs: Sequence[str] | None = None,
                    outputs: Sequence[str] | None = None) -> FmuComponent:
        """A new instance (not yet initialised) sharing this unzip directory, of the FMI version's class.

        Parameters
        ----------
        name : str
            The instance name.
        inputs, outputs : sequence of str, optional
            The variables it exchanges as inputs and outputs; None (the default): all of the FMU's.

        Returns
        -------
        FmuComponent
            An :class:`Fmi2Component` or an :class:`Fmi3Component`.
        """
        if self.unzip_dir is None:
            raise RuntimeError(f"{self.path.name}: the FMU has been closed")
        return INSTANCES[self.version](self, name, inputs, outputs)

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
    """One FMU instance with checked calls (the :class:`~nonholo_ctrl.protocol.Component` an FMU is): the common
    base of :class:`Fmi2Component` and :class:`Fmi3Component`, which hold everything FMI 2 and 3 do differently
    (instantiation, initialization mode, the argument lists, the FMU-state functions). Made by
    :meth:`Fmu.instantiate`. ``initialize(t0, values)`` sets parameters / start values and goes through
    initialization mode; ``input_types`` / ``output_types``: the :class:`FmiType` of each input / output.

    FMU states (the FMU declares ``canGetAndSetFMUstate``): :meth:`get_state` saves the instance's state as an
    opaque handle, :meth:`set_state` restores it, :meth:`free_state` releases it; :meth:`serialize_state` /
    :meth:`deserialize_state` turn one into bytes and back (``canSerializeFMUstate``); :meth:`reset` brings the
    instance back to its instantiated state.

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

    #: the FMI version (2 or 3) and the prefix of its C functions, set by the subclasses
    version: int
    prefix: str
    #: fmpy's names of the FMU-state calls: get, set, free, serialize, deserialize
    _state_calls: tuple[str, str, str, str, str]
    needs_inputs = False

    def __init__(self, fmu: Fmu, name: str, inputs: Sequence[str] | None = None,
                 outputs: Sequence[str] | None = None):
        if type(self) is FmuComponent:
            raise TypeError("FmuComponent is the base of Fmi2Component and Fmi3Component: make an instance with "
                            "Fmu(path).instantiate(name)")
        if fmu.version != self.version:
            raise ValueError(f"{fmu.path.name} is an FMI {fmu.version} FMU, not FMI {self.version}")
        self.fmu, self.name = fmu, name
        self.label = f"{name!r} ({fmu.path.name})"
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
        self.slave = self._instantiate()
        self.handle = self.slave.component
        # (name, callable): fmpy's wrapper method, or the ctypes function fmpy loaded (argtypes set) when fast
        self._real = REAL[self.version]
        self._get_fn, self._set_fn = self._function("Get", self._real), self._function("Set", self._real)
        self._step_fn = self._named(f"{self.prefix}DoStep")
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
        self._step_tail = self._step_flags()
        # every other type mix: one buffer per type (None: the Float64 fast path)
        self._in_groups = self._groups(self.input_names, self.input_types)
        self._out_groups = self._groups(self.output_names, self.output_types)
        self._out_dtype = float if all(t.kind == "float" for t in self.output_types) else object

    # -- what FMI 2 and 3 do differently (the subclasses) ------------------------------------------------------
    def _instantiate(self) -> Any:  # pragma: no cover - abstract
        """Load the binary and instantiate it with the logger callback: fmpy's slave."""
        raise NotImplementedError

    def _args(self, vr, buf) -> tuple:  # pragma: no cover - abstract
        """The argument list of a get / set call of the values ``buf`` of the value references ``vr``."""
        raise NotImplementedError

    def _step_flags(self) -> tuple:  # pragma: no cover - abstract
        """The arguments of doStep after the step size."""
        raise NotImplementedError

    def _enter_initialization(self) -> None:  # pragma: no cover - abstract
        """Enter initialization mode at ``self.t``."""
        raise NotImplementedError

    # -- the common instance -----------------------------------------------------------------------------------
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
        return self._named(f"{self.prefix}{direction}{ftype.function}")

    def _groups(self, names, types) -> list[_Group] | None:
        if all(t.kind == "float" and t.bits == 64 for t in types):
            return None
        by_type: dict[FmiType, list[int]] = {}
        for k, t in enumerate(types):
            by_type.setdefault(t, []).append(k)
        return [_Group(self, t, pos, [self.fmu.vr[names[k]] for k in pos]) for t, pos in by_type.items()]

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

    def _call(self, function: str, *args, **kwargs):
        """fmpy's wrapper ``function`` of the slave, its status checked (a Warning logged, an Error raised)."""
        try:
            res = getattr(self.slave, function)(*args, **kwargs)
        except FMICallException as exc:
            raise self._fail(exc.function, exc.status) from None
        if isinstance(res, int) and res == 1:
            logger.warning("FMU %s: %s returned Warning at t = %.9g s", self.name, function, self.t)
        return res

    @property
    def closed(self) -> bool:
        """Whether the instance has been freed (by :meth:`close`)."""
        return self.slave is None

    def initialize(self, t0: float = 0.0, values: Mapping[str, object] | None = None) -> None:
        """Set ``values`` (parameters, start values, inputs), go through initialization mode at ``t0``.

        Parameters
        ----------
        t0 : float, default 0.0
            The start time, s.
        values : mapping of str to value, optional
            Variables to set {name: value}, as :meth:`enter` sets them.
        """
        self.enter(t0, values)
        self.exit()

    def enter(self, t0: float = 0.0, values: Mapping[str, object] | None = None) -> None:
        """Set ``values`` as fmpy's ``simulate_fmu`` sets start values: those settable in the instantiated state
        (inputs, parameters and start values with initial exact / approx) before entering initialization mode at
        ``t0``, the others in it. The instance stays in initialization mode (inputs may be set, outputs read)
        until :meth:`exit`.

        Parameters
        ----------
        t0 : float, default 0.0
            The start time, s.
        values : mapping of str to value, optional
            Variables to set {name: value}.
        """
        values = dict(values or {})
        early = {k: v for k, v in values.items() if self.fmu.early.get(k, False)}
        if early:
            self.set(early)
        self.t = float(t0)
        self._enter_initialization()
        late = {k: v for k, v in values.items() if k not in early}
        if late:
            self.set(late)

    def exit(self) -> None:
        """Leave initialization mode."""
        self._call("exitInitializationMode")

    def reset(self) -> None:
        """Bring the instance back to its instantiated state (before :meth:`enter`)."""
        self._call("reset")

    def get_state(self) -> object:
        """Save the instance's FMU state.

        Returns
        -------
        object
            An opaque FMU-state handle for :meth:`set_state`, :meth:`serialize_state` and :meth:`free_state`.
        """
        return self._call(self._state_calls[0])

    def set_state(self, state: object) -> None:
        """Restore ``state``, an FMU-state handle :meth:`get_state` or :meth:`deserialize_state` gave."""
        self._call(self._state_calls[1], state)

    def free_state(self, state: object) -> None:
        """Release the FMU-state handle ``state`` (it may not be used afterwards)."""
        self._call(self._state_calls[2], state)

    def serialize_state(self, state: object) -> bytes:
        """A saved FMU state as bytes (to store, or to restore in another instance of the same FMU).

        Parameters
        ----------
        state : object
            The FMU-state handle.

        Returns
        -------
        bytes
            The serialized state.
        """
        return bytes(self._call(self._state_calls[3], state))

    def deserialize_state(self, data: bytes) -> object:
        """A new FMU-state handle from bytes :meth:`serialize_state` gave (free it with :meth:`free_state`).

        Parameters
        ----------
        data : bytes
            The serialized state.

        Returns
        -------
        object
            The FMU-state handle (restore it with :meth:`set_state`).
        """
        return self._call(self._state_calls[4], bytes(data))

    def _where(self, name: str) -> str:
        return f"FMU {self.name!r} ({self.fmu.path.name}) variable {name!r}"

    def _typed(self, names) -> tuple[list[FmiType], list[_Group]]:
        types = [self.fmu.type_of(n) for n in names]
        return types, self._groups(names, types) or [_Group(self, self._real, range(len(names)),
                                                             [self.fmu.vr[n] for n in names])]

    def set(self, values: Mapping[str, object]) -> None:
        """Set variables by name; each value is checked against the variable's type (:func:`coerce`).

        Parameters
        ----------
        values : mapping of str to value
            {variable: value}.
        """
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
        """Values of the variables ``names``.

        Parameters
        ----------
        *names : str
            The variables.

        Returns
        -------
        ndarray
            A float array if all are floats, else an object array.
        """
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

    def set_inputs(self, values: Sequence[Any] | np.ndarray) -> None:
        """Set the inputs (in ``input_names`` order; values of their types, as the master's connections give).

        Parameters
        ----------
        values : sequence
            One value per input.
        """
        if self._in_groups is not None:
            for g in self._in_groups:
                g.fill([values[k] for k in g.positions])
                self._invoke(g.set, *g.args)
        elif self._in_buf._length_:
            self._in_view[:] = values  # into the ctypes buffer (float conversion and size checked by numpy)
            self._invoke(self._set_fn, *self._in_args)

    def outputs(self) -> np.ndarray:
        """The outputs (in ``output_names`` order) at the current communication point.

        Returns
        -------
        ndarray
            A float array if every output is a float, else an object array.
        """
        if self._out_groups is None:
            self._invoke(self._get_fn, *self._out_args)
            return self._out_view.copy()
        out = np.empty(len(self.output_names), dtype=self._out_dtype)
        for g in self._out_groups:
            self._invoke(g.get, *g.args)
            out[g.positions] = g.values()
        return out

    def controller_state(self) -> np.ndarray:
        """The discrete local Real / Float variables (a law FMU's controller state).

        Returns
        -------
        ndarray
            Their values, in the FMU's order.
        """
        if self._loc_buf._length_:
            self._invoke(self._get_fn, *self._loc_args)
        return self._loc_view.copy()

    def do_step(self, t: float, h: float) -> None:
        """doStep from the communication point ``t`` over ``h``.

        Parameters
        ----------
        t : float
            The communication point, s.
        h : float
            The step, s.
        """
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


class Fmi2Component(FmuComponent):
    """An FMI 2.0 Co-Simulation instance (see :class:`FmuComponent`): instantiated with a callback-functions
    struct, ``fmi2SetupExperiment`` before initialization mode, get / set calls without array sizes, doStep with
    ``noSetFMUStatePriorToCurrentPoint`` only, FMU states through ``fmi2GetFMUstate`` and its siblings.

    Parameters
    ----------
    fmu, name, inputs, outputs
        As for :class:`FmuComponent` (``fmu`` an FMI 2.0 FMU).
    """

    version, prefix = 2, "fmi2"
    _state_calls = ("getFMUstate", "setFMUstate", "freeFMUstate", "serializeFMUstate", "deSerializeFMUstate")

    def _instantiate(self) -> Any:
        md = self.fmu.md
        self._log_cb = fmi2CallbackLoggerTYPE(lambda env, inst, status, cat, msg: self._log(status, msg))
        self._callbacks = fmi2CallbackFunctions()
        self._callbacks.logger = self._log_cb
        # a NULL function pointer (ctypes.cast takes None for NULL; typeshed does not list it)
        self._callbacks.allocateMemory = ctypes.cast(None, type(self._callbacks.allocateMemory))  # type: ignore[arg-type]
        self.slave = self._load(FMU2Slave, guid=md.guid, unzipDirectory=self.fmu.unzip_dir,
                                modelIdentifier=md.coSimulation.modelIdentifier, instanceName=self.name)
        self._call("instantiate", callbacks=self._callbacks, loggingOn=True)
        return self.slave

    def _args(self, vr, buf) -> tuple:
        return self.handle, vr, len(vr), buf

    def _step_flags(self) -> tuple:
        return (fmi2True,)  # noSetFMUStatePriorToCurrentPoint

    def _enter_initialization(self) -> None:
        self._call("setupExperiment", startTime=self.t)
        self._call("enterInitializationMode")


class Fmi3Component(FmuComponent):
    """An FMI 3.0 Co-Simulation instance (see :class:`FmuComponent`): instantiated with a log-message callback,
    the start time given on entering initialization mode, get / set calls with the number of values, doStep with
    its four output flags, FMU states through ``fmi3GetFMUState`` and its siblings.

    Parameters
    ----------
    fmu, name, inputs, outputs
        As for :class:`FmuComponent` (``fmu`` an FMI 3.0 FMU).
    """

    version, prefix = 3, "fmi3"
    _state_calls = ("getFMUState", "setFMUState", "freeFMUState", "serializeFMUState", "deserializeFMUState")

    def _instantiate(self) -> Any:
        md = self.fmu.md
        self._log_cb = fmi3LogMessageCallback(lambda env, status, cat, msg: self._log(status, msg))
        self.slave = self._load(FMU3Slave, guid=md.instantiationToken, unzipDirectory=self.fmu.unzip_dir,
                                modelIdentifier=md.coSimulation.modelIdentifier, instanceName=self.name)
        self._call("instantiate", loggingOn=True, logMessage=self._log_cb)
        # doStep's outputs: eventHandlingNeeded, terminateSimulation, earlyReturn, lastSuccessfulTime
        self._flags = (ctypes.c_bool(), ctypes.c_bool(), ctypes.c_bool(), ctypes.c_double())
        return self.slave

    def _args(self, vr, buf) -> tuple:
        n = len(vr)
        return self.handle, vr, n, buf, n

    def _step_flags(self) -> tuple:
        return (True, *(ctypes.byref(f) for f in self._flags))  # noSetFMUStatePriorToCurrentPoint, the outputs

    def _enter_initialization(self) -> None:
        self._call("enterInitializationMode", startTime=self.t)


#: the instance class of each FMI version
INSTANCES: dict[int, type[FmuComponent]] = {2: Fmi2Component, 3: Fmi3Component}


class PythonComponent:
    """The common part of the Python components: Float64 signals named ``inputs`` and ``outputs``, nothing to
    finish on leaving initialization mode, nothing to free.

    Parameters
    ----------
    name : str
        The component's name.
    inputs, outputs : sequence of str
        The signals' names.
    feedthrough : bool
        Whether the outputs depend on the inputs set at the same point.
    """

    needs_inputs = False

    def __init__(self, name: str, inputs: Sequence[str], outputs: Sequence[str], feedthrough: bool):
        self.name, self.label = name, repr(name)
        self.input_names, self.output_names = tuple(inputs), tuple(outputs)
        self.input_types = (FLOAT64,) * len(self.input_names)
        self.output_types = (FLOAT64,) * len(self.output_names)
        self.feedthrough = feedthrough

    def exit(self) -> None:
        """Leave initialization mode (nothing to do)."""

    def close(self) -> None:
        """Nothing to free."""


class LawComponent(PythonComponent):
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

    needs_inputs = True  # no output before the first measurement

    def __init__(self, controller: Controller, name: str = "controller"):
        super().__init__(name, controller.measurement_names, controller.command_names, feedthrough=True)
        self.controller = controller
        self._advance = kernel(controller)
        self.y: np.ndarray | None
        self.xc: Any  # None until the first measurement, then the (1, n_states) controller state
        self._cache: tuple[np.ndarray, np.ndarray] | None
        self.t, self.y, self.xc, self._cache, self._stepped = 0.0, None, None, None, False

    def enter(self, t0: float = 0.0, values: Mapping[str, Any] | None = None) -> None:
        """Start at ``t0``; the controller state is set from the measurement held at the first step.

        Parameters
        ----------
        t0 : float, default 0.0
            The start time, s.
        values : mapping, optional
            Unused (a law takes its parameters when it is built).
        """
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


class PlantComponent(PythonComponent):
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
        super().__init__(name, plant.input_names, plant.output_names, feedthrough=False)
        self.plant = plant
        self.state_names = tuple(plant.state_names)
        self._integrate = integration_method(method)
        self.q: Any = None  # the (1, n_states) state once enter() set it
        self.u = np.zeros((1, len(self.input_names)))

    def enter(self, t0: float = 0.0, values: Mapping[str, float] | None = None) -> None:
        """Set the state from ``values`` (``<state>_start`` as for an FMU plant).

        Parameters
        ----------
        t0 : float, default 0.0
            The start time, s.
        values : mapping of str to float
            ``{"<state>_start": value}`` for every state.
        """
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


class NoiseComponent(PythonComponent):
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
        super().__init__(name, names, names, feedthrough=True)
        self.sigma = noise_sigma(sigma, len(self.input_names))
        self._entropy = noise_entropy(seed)
        self.dt = float(dt)
        self.t0 = self.t = 0.0
        self.y = np.zeros(len(self.input_names))

    def enter(self, t0: float = 0.0, values: Mapping[str, Any] | None = None) -> None:
        """Start at ``t0``.

        Parameters
        ----------
        t0 : float, default 0.0
            The start time, s (sample 0).
        values : mapping, optional
            Unused.
        """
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
