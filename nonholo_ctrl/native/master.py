"""The co-simulation master in C (``c/master.c``) for systems whose components are all FMU instances (ours or
third-party, FMI 2 and 3 Co-Simulation; the seeded noise block of :func:`~nonholo_ctrl.fmi.master.cosimulate` too).

:func:`plan` turns an initialised :class:`~nonholo_ctrl.cosim.system.System` into the C plan: the connections
resolved to value slots, the FMI getter / setter / doStep of each instance as function pointers of the library
fmpy loaded, one buffer per FMI type group (the groups :class:`~nonholo_ctrl.cosim.components.FmuComponent` calls
with), which components read their outputs after the step. ``System.initialize`` runs the start-up in Python (the
same sequence for both masters); the C loop then runs every point: the Gauss-Seidel or Jacobi exchange, the
recording, the steps, the reads after them, with every FMI status checked. The result equals the Python master's
bit for bit: the same calls with the same values in the same order.

A Discard / Error / Fatal status raises :class:`RuntimeError` naming the FMU, the function, its variables and the
time; a non-finite Float output raises :class:`FloatingPointError` as the Python master does; Warning statuses
are logged once per instance after the run (their count and the first). The library is built once per machine
into ``cache_dir()/master`` (:func:`~nonholo_ctrl.native.build.master_library`).
"""

from __future__ import annotations

import ctypes
import logging
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from nonholo_ctrl.cosim.components import REAL, STATUS, FmiType, FmuComponent, NoiseComponent
from nonholo_ctrl.cosim.system import System, describe, n_steps, signal_types
from nonholo_ctrl.native import build, noise, resolve, wants_native
from nonholo_ctrl.protocol import SignalType

__all__ = ["BACKENDS", "CMaster", "bare_loop", "plan", "record_loop", "run", "select", "unsupported"]

logger = logging.getLogger(__name__)

#: the ``backend`` values of :func:`~nonholo_ctrl.fmi.master.cosimulate`
BACKENDS = ("auto", "c", "python")

_P, _I, _LL, _D = ctypes.c_void_p, ctypes.c_int, ctypes.c_longlong, ctypes.c_double
_K_FLOAT, _K_INT, _K_UINT64 = 0, 1, 2
_W_SET, _W_GET, _W_STEP, _W_LOCALS, _W_NONFINITE, _W_NOISE = 1, 2, 3, 4, 5, 6
_INT_CODES = {(8, True): 2, (8, False): 3, (16, True): 4, (16, False): 5, (32, True): 6, (32, False): 7,
              (64, True): 8, (64, False): 9}


class _Group(ctypes.Structure):
    _fields_ = [("fn", _P), ("type", _I), ("n", _I), ("vr", _P), ("buf", _P), ("pos", _P)]


class _Comp(ctypes.Structure):
    _fields_ = [("inst", _P), ("version", _I), ("period", _I), ("feedthrough", _I), ("read_after", _I),
                ("do_step", _P), ("n_in", _I), ("in0", _I), ("src", _P), ("n_out", _I), ("out0", _I),
                ("n_in_groups", _I), ("n_out_groups", _I), ("in_groups", _P), ("out_groups", _P), ("loc_fn", _P),
                ("n_loc", _I), ("loc_vr", _P), ("loc_buf", _P), ("sigma", _P), ("z", _P), ("n_z", _LL), ("k", _LL),
                ("t", _D), ("warnings", _LL), ("warn_what", _I), ("warn_group", _I), ("warn_t", _D)]


class _Error(ctypes.Structure):
    _fields_ = [("comp", _I), ("what", _I), ("group", _I), ("status", _I), ("point", _LL), ("t", _D)]


_LIBRARY: list[ctypes.CDLL] = []  # the library once loaded and declared by this process


def _library() -> ctypes.CDLL:
    """The master library, built or taken from the cache, its structures checked and its entry point declared."""
    if _LIBRARY:
        return _LIBRARY[0]
    lib = build.master_library()
    layout = (ctypes.c_int * 4)()
    lib.nm_layout(layout)
    sizes = [8, ctypes.sizeof(_Group), ctypes.sizeof(_Comp), ctypes.sizeof(_Error)]
    if list(layout) != sizes:
        raise RuntimeError(f"the C master's structures ({list(layout)} bytes) do not match their ctypes "
                           f"declarations ({sizes} bytes)")
    lib.nm_run.restype = _I
    lib.nm_run.argtypes = [_I, _P, _I, _LL, _D, _D, _P, _P, _I, _P, _P, _I, _P, _P]
    lib.nm_bare.restype = _LL
    lib.nm_bare.argtypes = [_P, _P, _P, _P, _P, _I, _P, _P, _I, _LL, _D]
    _LIBRARY.append(lib)
    return lib


def _code(ftype: FmiType, version: int) -> int:
    """The C buffer type of ``ftype`` (master.c's T_*)."""
    if ftype.kind == "float":
        return 0 if ftype.bits == 64 else 1
    if ftype.kind == "bool":
        return 10 if version == 3 else 11
    return _INT_CODES[ftype.bits, ftype.signed]


def _kind(ftype: SignalType) -> int:
    if ftype.kind == "float":
        return _K_FLOAT
    return _K_UINT64 if ftype.kind == "int" and ftype.bits == 64 and not ftype.signed else _K_INT


def unsupported(system: System, float_columns: bool = False) -> str | None:
    """Why the C master cannot run ``system``, or None.

    Parameters
    ----------
    system : System
        The system.
    float_columns : bool, default False
        Whether every signal must be recorded as a float64 exactly (the recording of ``cosimulate``: no 64-bit
        integers).

    Returns
    -------
    str or None
        The reason (a Python component, a String signal, ...), None when every component is an FMU instance or the
        noise block and every signal is a number or a Boolean.
    """
    for c in system.components:
        if isinstance(c, NoiseComponent):
            continue
        if not isinstance(c, FmuComponent):
            return f"component {c.name!r} is a Python {type(c).__name__} (the C master runs FMU instances)"
        strings = [n for n, t in zip((*c.input_names, *c.output_names),
                                     (*c.input_types, *c.output_types), strict=True) if t.kind == "string"]
        if strings:
            return f"{describe(c)} exchanges String variables {strings} (the C master exchanges numbers and Booleans)"
        wide = [n for n, t in zip((*c.input_names, *c.output_names), (*c.input_types, *c.output_types), strict=True)
                if t.kind == "int" and t.bits > 32]
        if float_columns and wide:
            return f"{describe(c)} exchanges 64-bit integers {wide} (recorded in object arrays by the Python master)"
    return None


def select(backend: str, system: System, float_columns: bool = False) -> bool:
    """Whether ``system`` runs on the C master with ``backend``.

    Parameters
    ----------
    backend : {"auto", "c", "python"}
        "python": False. "c": True, or a one-line error saying why not. "auto": True where every component is an
        FMU and a C compiler exists, else False with one logged line.
    system : System
        The system.
    float_columns : bool, default False
        As :func:`unsupported`.

    Returns
    -------
    bool
        True for the C master.

    Raises
    ------
    ValueError
        For an unknown backend, or "c" with a system the C master cannot run.
    NoCompilerError
        For "c" without a C compiler.
    """
    if not wants_native(backend, BACKENDS, off="python"):
        return False
    why = unsupported(system, float_columns)
    if why is None and _LIBRARY:  # loaded by this process: no compiler needed any more
        return True
    return resolve(backend, why, _library, "system", "the Python master", logger) is not None


@dataclass
class CMaster:
    """The C plan of one initialised system: the structures ``nm_run`` takes and the buffers they point into.

    Parameters
    ----------
    system : System
        The system (initialised).
    comps : ctypes array
        One ``nm_comp`` per component.
    slots : numpy.ndarray
        The value slots (8 bytes each: float64, int64 or uint64 by ``kinds``): every output, then every input.
    kinds : numpy.ndarray
        What each slot holds (0 float, 1 integer or Boolean, 2 UInt64).
    out0, in0 : dict of str to int
        The first output / input slot of each component.
    groups : dict
        (component, "in" / "out") -> [(function name, FMI type, positions)] of each group, for messages.
    keep : list
        Every buffer the structures point into (kept alive with the plan).
    """

    system: System
    comps: Any
    slots: np.ndarray
    kinds: np.ndarray
    out0: dict[str, int]
    in0: dict[str, int]
    groups: dict[tuple[str, str], list[tuple[str, FmiType, list[int]]]]
    keep: list = field(default_factory=list)

    def loop(self, steps: int, dt: float, record: Sequence[int], loc_comp: int = -1,
             n_loc: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """Run points 0 ... ``steps`` in C.

        Parameters
        ----------
        steps : int
            The base steps.
        dt : float
            The base step, s.
        record : sequence of int
            The slots recorded at every point (after the exchange).
        loc_comp : int, default -1
            The component whose controller state (discrete Float locals) is recorded; -1 for none.
        n_loc : int, default 0
            Its number of locals.

        Returns
        -------
        tuple of numpy.ndarray
            The recorded slots (steps + 1, len(record)) as 8-byte words (interpret them with ``kinds``) and the
            controller states (steps + 1, n_loc).

        Raises
        ------
        RuntimeError
            On an FMI status Discard / Error / Fatal (naming the FMU, function, variables and time).
        FloatingPointError
            On a non-finite Float output (naming its producer, the variable and the time).
        """
        system = self.system
        rec = np.ascontiguousarray(record, dtype=np.intc)
        rec_out = np.zeros((steps + 1, max(len(rec), 1)), dtype=np.float64)
        loc_out = np.zeros((steps + 1, max(n_loc, 1)))
        err = _Error()
        order = 0 if system.order == "gauss-seidel" else 1
        code = _library().nm_run(len(system.components), ctypes.addressof(self.comps), order, steps, system.t0, dt,
                                 self.slots.ctypes.data, self.kinds.ctypes.data, len(rec), rec.ctypes.data,
                                 rec_out.ctypes.data, loc_comp, loc_out.ctypes.data, ctypes.addressof(err))
        self._after(code, err, dt)
        return rec_out[:, :len(rec)], loc_out[:, :n_loc]

    def _function(self, comp: Any, what: int, group: int) -> tuple[str, list[str]]:
        if what == _W_STEP:
            return f"fmi{comp.fmu.version}DoStep", []
        if what == _W_LOCALS:
            return f"fmi{comp.fmu.version}Get{REAL[comp.fmu.version].function}", list(comp.fmu.locals)
        side = "in" if what == _W_SET else "out"
        function, _, positions = self.groups[comp.name, side][group]
        names = comp.input_names if side == "in" else comp.output_names
        return function, [names[k] for k in positions]

    def _after(self, code: int, err: _Error, dt: float) -> None:
        """Sync the components' times, log the warnings, raise the error ``nm_run`` reported."""
        comps = self.system.components
        for c, cc in zip(comps, self.comps, strict=True):
            if isinstance(c, (FmuComponent, NoiseComponent)):  # every component of a plan is one of them
                c.t = cc.t
            if cc.warnings and isinstance(c, FmuComponent):
                function, names = self._function(c, cc.warn_what, cc.warn_group)
                logger.warning("FMU %s: %d call(s) returned Warning in the C master, the first %s%s at t = %.9g s",
                               c.name, cc.warnings, function, f" of {names}" if names else "", cc.warn_t)
        if code == 0:
            return
        comp = comps[err.comp]
        if err.what == _W_NONFINITE:
            base = self.out0[comp.name]
            bad = [(n, self.slots[base + k]) for k, (n, t) in enumerate(zip(comp.output_names,
                                                                             signal_types(comp, "output"),
                                                                             strict=True))
                   if t.kind == "float" and not np.isfinite(self.slots[base + k])]
            where = ", ".join(f"{n!r} = {float(v)!r}" for n, v in bad)
            raise FloatingPointError(f"{describe(comp)} produced a non-finite output at t = "
                                     f"{self.system.t0 + err.point * dt:.9g} s: {where} (stopped before any "
                                     f"component received it)")
        if err.what == _W_NOISE:
            raise RuntimeError(f"noise block {comp.name!r}: sample {err.point} beyond the drawn samples")
        function, names = self._function(comp, err.what, err.group)
        comp._failed = True  # as FmuComponent._fail: close() frees the instance without terminating it
        label = STATUS[err.status] if 0 <= err.status < len(STATUS) else str(err.status)
        logged = "; ".join(m for m in comp.messages if m) or "no message logged"
        of = f" of {', '.join(repr(n) for n in names)}" if names else ""
        raise RuntimeError(f"FMU {comp.name!r} ({comp.fmu.path.name}): {function}{of} returned {label} at t = "
                           f"{err.t:.9g} s: {logged}")


def _address(comp: FmuComponent, function: str) -> int:
    """The address of ``function`` in the library fmpy loaded for ``comp``."""
    value = ctypes.cast(getattr(comp.slave.dll, function), ctypes.c_void_p).value
    if not value:
        raise RuntimeError(f"{describe(comp)}: its binary has no {function}")
    return value


def _type_groups(comp: FmuComponent, names: Sequence[str], direction: str,
                 keep: list) -> tuple[Any, list[tuple[str, FmiType, list[int]]]]:
    """The FMI calls of a component's inputs or outputs as FmuComponent makes them: one Real / Float64 call when all
    are Float64, else one per type in the order of first appearance."""
    version = comp.fmu.version
    types = [comp.fmu.type_of(n) for n in names]
    if all(t.kind == "float" and t.bits == 64 for t in types):
        by_type = {REAL[comp.fmu.version]: list(range(len(names)))} if names else {}
    else:
        by_type = {}
        for k, t in enumerate(types):
            by_type.setdefault(t, []).append(k)
    out = (_Group * max(len(by_type), 1))()
    described = []
    for g, (ftype, positions) in enumerate(by_type.items()):
        function = f"fmi{version}{direction}{ftype.function}"
        vr = (ctypes.c_uint32 * len(positions))(*(comp.fmu.vr[names[k]] for k in positions))
        buf = (ftype.ctype * len(positions))()
        pos = (ctypes.c_int * len(positions))(*positions)
        keep += [vr, buf, pos]
        out[g] = _Group(_address(comp, function), _code(ftype, version), len(positions), ctypes.addressof(vr),
                        ctypes.addressof(buf), ctypes.addressof(pos))
        described.append((function, ftype, positions))
    keep.append(out)
    return out, described


def _reads_after(system: System) -> dict[str, bool]:
    """Which components read their outputs after their step: every one under Jacobi; under Gauss-Seidel those that
    System does not read again right after their new inputs (a direct-feedthrough component with inputs whose
    consumers all come later in the order), as ``System.initialize`` selects them."""
    if system.order != "gauss-seidel":
        return {c.name: True for c in system.components}
    order = {c.name: k for k, c in enumerate(system.components)}
    consumers = {c.name: [d for d, srcs in system.sources.items() if any(s == c.name for s, _ in srcs)]
                 for c in system.components}
    return {c.name: not (bool(c.input_names) and getattr(c, "feedthrough", True)
                         and all(order[d] > order[c.name] for d in consumers[c.name])) for c in system.components}


def plan(system: System, steps: int, dt: float) -> CMaster:
    """The C plan of ``system`` right after :meth:`~nonholo_ctrl.cosim.system.System.initialize`.

    Parameters
    ----------
    system : System
        An initialised system that :func:`unsupported` accepts, not yet stepped.
    steps : int
        The base steps the run takes (the noise block's draws are made for them).
    dt : float
        The base step, s.

    Returns
    -------
    CMaster
        The plan.

    Raises
    ------
    ValueError
        If the system cannot run on the C master, has been stepped, or a noise block's period is not its
        component period.
    """
    why = unsupported(system)
    if why is not None:
        raise ValueError(f"the C master cannot run this system: {why}")
    if system.i != 0 or not getattr(system, "order", None):
        raise ValueError("the C master starts from a System just initialised (System.initialize, no step taken)")
    comps = system.components
    out0: dict[str, int] = {}
    in0: dict[str, int] = {}
    kinds: list[int] = []
    for c in comps:
        out0[c.name] = len(kinds)
        kinds += [_kind(t) for t in signal_types(c, "output")]
    for c in comps:
        in0[c.name] = len(kinds)
        src = [out0[s] + k for s, k in system.sources.get(c.name, [])]
        kinds += [kinds[s] for s in src]
    slots = np.zeros(len(kinds), dtype=np.float64)
    kind_arr = np.array(kinds, dtype=np.intc)
    ints, uints = slots.view(np.int64), slots.view(np.uint64)

    def fill(base: int, values: Any) -> None:
        for k, v in enumerate(values):
            kind = kinds[base + k]
            if kind == _K_FLOAT:
                slots[base + k] = float(v)
            elif kind == _K_INT:
                ints[base + k] = int(v)
            else:
                uints[base + k] = int(v)

    for c in comps:
        fill(out0[c.name], system.values[c.name])
        if c.input_names:
            fill(in0[c.name], system.applied[c.name])
    after = _reads_after(system)
    keep: list = [slots, kind_arr]
    arr = (_Comp * len(comps))()
    groups: dict[tuple[str, str], list[tuple[str, FmiType, list[int]]]] = {}
    for j, c in enumerate(comps):
        m = system.periods[c.name]
        taken = (ctypes.c_int * max(len(c.input_names), 1))(*(out0[n] + k for n, k in system.sources.get(c.name, [])))
        keep.append(taken)
        s = arr[j]
        s.period, s.feedthrough, s.read_after = m, int(getattr(c, "feedthrough", True)), int(after[c.name])
        s.n_in, s.in0, s.src = len(c.input_names), in0[c.name], ctypes.addressof(taken)
        s.n_out, s.out0, s.t = len(c.output_names), out0[c.name], float(getattr(c, "t", system.t0))
        if isinstance(c, NoiseComponent):
            if abs(c.dt - m * dt) > 1e-9 * c.dt:
                raise ValueError(f"noise block {c.name!r}: its sampling period {c.dt!r} is not its period {m * dt!r}")
            n_z = steps // m + 1
            z = noise.draws(c._entropy, 0, n_z, (len(c.output_names),))
            sigma = np.array(c.sigma, dtype=np.float64)  # one per signal (noise_sigma)
            keep += [z, sigma]
            s.version, s.sigma, s.z, s.n_z, s.k = 0, sigma.ctypes.data, z.ctypes.data, n_z, 0
        elif isinstance(c, FmuComponent):  # (unsupported() admitted only these two kinds)
            _fmu_plan(s, c, groups, keep)
    keep.append(arr)
    return CMaster(system, arr, slots, kind_arr, out0, in0, groups, keep)


def _fmu_plan(s: _Comp, c: FmuComponent, groups: dict, keep: list) -> None:
    """Fill the ``nm_comp`` of an FMU instance: handle, doStep, type groups, controller state."""
    version = c.fmu.version
    s.inst, s.version = c.handle, version
    s.do_step = _address(c, f"fmi{version}DoStep")
    ins, groups[c.name, "in"] = _type_groups(c, c.input_names, "Set", keep)
    outs, groups[c.name, "out"] = _type_groups(c, c.output_names, "Get", keep)
    s.n_in_groups, s.in_groups = len(groups[c.name, "in"]), ctypes.addressof(ins)
    s.n_out_groups, s.out_groups = len(groups[c.name, "out"]), ctypes.addressof(outs)
    locals_ = c.fmu.locals
    if locals_:
        vr = (ctypes.c_uint32 * len(locals_))(*(c.fmu.vr[n] for n in locals_))
        buf = (ctypes.c_double * len(locals_))()
        keep += [vr, buf]
        s.loc_fn = _address(c, f"fmi{version}Get{REAL[c.fmu.version].function}")
        s.n_loc, s.loc_vr, s.loc_buf = len(locals_), ctypes.addressof(vr), ctypes.addressof(buf)


def _decode(words: np.ndarray, kind: int, dtype: Any) -> np.ndarray:
    """Recorded 8-byte words of one slot kind as values of ``dtype``."""
    if kind == _K_FLOAT:
        return words.astype(dtype) if np.dtype(dtype) != np.float64 else words.copy()
    raw = words.view(np.int64 if kind == _K_INT else np.uint64)
    return raw != 0 if np.dtype(dtype) == np.bool_ else raw.astype(dtype)


def run(system: System, t_final: float, dt: float, record: Sequence[str] = ()) -> dict[str, np.ndarray]:
    """:meth:`System.run <nonholo_ctrl.cosim.system.System.run>` on the C master: step an initialised system to
    ``t_final`` and record outputs at every point.

    Parameters
    ----------
    system : System
        Initialised (:meth:`~nonholo_ctrl.cosim.system.System.initialize`), not yet stepped, every component an FMU
        instance (or the noise block) with number / Boolean signals.
    t_final, dt : float
        The last point and the base step, s (``t_final`` a whole number of steps).
    record : sequence of str, default ()
        "component.variable" of each output recorded at every point.

    Returns
    -------
    dict of str to ndarray
        What ``System.run`` returns for the same run ("time" and one column per ``record`` entry, each in its
        FMI type's dtype), equal to it bit for bit.

    Raises
    ------
    ValueError
        As ``System.run``, or if the system cannot run on the C master.
    RuntimeError, FloatingPointError
        As :meth:`CMaster.loop`.
    """
    steps = n_steps(t_final, dt)
    by_name = {c.name: c for c in system.components}
    where = []
    for r in record:
        comp, _, var = r.partition(".")
        if comp not in by_name or var not in by_name[comp].output_names:
            raise ValueError(f"record: {r!r} is not an output of a component ({list(by_name)})")
        k = by_name[comp].output_names.index(var)
        where.append((r, k, signal_types(by_name[comp], "output")[k], comp))
    master = plan(system, steps, dt)
    slots = [master.out0[comp] + k for _, k, _, comp in where]
    words, _ = master.loop(steps, dt, slots)
    out = {"time": system.t0 + np.arange(steps + 1) * dt}
    for j, (r, _, ftype, _) in enumerate(where):
        out[r] = _decode(words[:, j], int(master.kinds[slots[j]]), ftype.dtype)
    return out


def record_loop(system: System, law: Any, cart: Any, steps: int,
                dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The recording of :func:`~nonholo_ctrl.fmi.master.cosimulate` on the C master: at every point the plant's
    outputs, the inputs applied to the plant and to the controller, the controller's state.

    Parameters
    ----------
    system : System
        The initialised system of ``law`` (named "controller") and ``cart`` ("plant"), and the noise block if any.
    law : FmuComponent
        The controller instance.
    cart : FmuComponent
        The plant instance.
    steps : int
        The base steps.
    dt : float
        The base step, s.

    Returns
    -------
    tuple of numpy.ndarray
        (states, inputs, measurements, controller states), each (steps + 1, width), float64.

    Raises
    ------
    ValueError
        If a signal is not recorded as a float exactly (:func:`unsupported` with ``float_columns``).
    RuntimeError, FloatingPointError
        As :meth:`CMaster.loop`.
    """
    why = unsupported(system, float_columns=True)
    if why is not None:
        raise ValueError(f"the C master cannot record this run: {why}")
    first = law.controller_state()  # as the Python master's recording (one get before the loop)
    master = plan(system, steps, dt)
    parts = [(master.out0["plant"], len(cart.output_names)), (master.in0["plant"], len(cart.input_names)),
             (master.in0["controller"], len(law.input_names))]
    slots = [base + k for base, n in parts for k in range(n)]
    loc_comp = next(j for j, c in enumerate(system.components) if c is law)
    words, cstates = master.loop(steps, dt, slots, loc_comp, first.size)
    for j, s in enumerate(slots):
        if master.kinds[s] != _K_FLOAT:  # an Integer / Boolean column as floats (in place: the table is float64)
            words[:, j] = _decode(words[:, j], int(master.kinds[s]), np.float64)
    n1, n2 = parts[0][1], parts[0][1] + parts[1][1]
    return words[:, :n1], words[:, n1:n2], words[:, n2:], cstates


def bare_loop(law: FmuComponent, cart: FmuComponent, measured: Sequence[str], commands: Sequence[str], steps: int,
              dt: float) -> None:
    """Two initialised FMI 2 instances stepped by a bare C loop (the baseline of ``bench cosim``): per step the
    plant's outputs ``measured`` to the law, the law's ``commands`` to the plant, doStep of both; no master, no
    recording, the statuses checked.

    Parameters
    ----------
    law : FmuComponent
        The controller instance (FMI 2).
    cart : FmuComponent
        The plant instance (FMI 2).
    measured : sequence of str
        The plant outputs the law measures (the same names on both).
    commands : sequence of str
        The law outputs the plant takes.
    steps : int
        The steps.
    dt : float
        The step, s.

    Raises
    ------
    RuntimeError
        If a call does not return OK (naming the step).
    """
    fns = (ctypes.c_void_p * 6)(*(_address(c, f"fmi2{f}") for c, f in (
        (cart, "GetReal"), (law, "SetReal"), (law, "GetReal"), (cart, "SetReal"), (law, "DoStep"), (cart, "DoStep"))))
    vrs = [(ctypes.c_uint32 * len(names))(*(c.fmu.vr[n] for n in names))
           for c, names in ((cart, measured), (law, measured), (law, commands), (cart, commands))]
    code = _library().nm_bare(law.handle, cart.handle, ctypes.addressof(fns), *(ctypes.addressof(v) for v in vrs[:2]),
                              len(measured), *(ctypes.addressof(v) for v in vrs[2:]), len(commands), steps, dt)
    if code:
        raise RuntimeError(f"the bare C loop: an FMU call failed at step {code - 1}")
