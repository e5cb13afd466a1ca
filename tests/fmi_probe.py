"""A ctypes host that probes one FMU's C API (NULL and freed instances, NULL arrays, corrupt FMU states, wrong call
order, NaN/inf/1e308 through every setter, bad communication points and steps, many instances, repeated runs).

Run as ``python fmi_probe.py FMU [PROBE ...]`` in a subprocess (a crash kills only this process): it prints one
JSON line per probe, ``{"probe": name, ...}``, and before each probe a line ``{"start": name}`` so that a crash
names the probe that caused it.
"""

from __future__ import annotations

import ctypes
import itertools
import json
import math
import os
import shutil
import sys

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
from fmpy.fmi3 import FMU3Slave, fmi3IntermediateUpdateCallback, fmi3LogMessageCallback

OK, WARNING, DISCARD, ERROR = 0, 1, 2, 3
BAD_VALUES = (math.nan, math.inf, -math.inf, 1e308, -1e308)


class Host:
    """Instances of one FMU through its raw C functions (fmpy declares their argument types)."""

    def __init__(self, path: str):
        self.md = read_model_description(path)
        self.version = int(self.md.fmiVersion[0])
        self.unzip = extract(path)
        ident = self.md.coSimulation.modelIdentifier
        self.messages: list[str] = []
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.vr = {n: v.valueReference for n, v in self.vars.items()}
        self.dt = float(self.md.defaultExperiment.stepSize)
        self.of = lambda c: [n for n, v in self.vars.items() if v.causality == c]
        if self.version == 2:
            self.slave = FMU2Slave(guid=self.md.guid, unzipDirectory=self.unzip, modelIdentifier=ident)
            self._cb = fmi2CallbackLoggerTYPE(lambda env, inst, status, cat, msg: self._log(msg))
            self._callbacks = fmi2CallbackFunctions()
            self._callbacks.logger = self._cb
            self._callbacks.allocateMemory = ctypes.cast(None, type(self._callbacks.allocateMemory))
        else:
            self.slave = FMU3Slave(guid=self.md.instantiationToken, unzipDirectory=self.unzip, modelIdentifier=ident)
            self._cb = fmi3LogMessageCallback(lambda env, status, cat, msg: self._log(msg))
        self.dll = self.slave.dll
        self.p = "fmi2" if self.version == 2 else "fmi3"

    def _log(self, msg):
        self.messages.append(msg.decode(errors="replace") if msg else "")

    def fn(self, name: str):
        """The C function fmi2<name> / fmi3<name> (FMI 3 names where they differ: GetFloat64 ...)."""
        return getattr(self.dll, self.p + name)

    def new(self, name: str = "probe"):
        """A new instance handle (c_void_p value)."""
        if self.version == 2:
            return self.fn("Instantiate")(name.encode(), 1, self.md.guid.encode(), b"", ctypes.byref(self._callbacks),
                                          0, 1)
        empty = (ctypes.c_uint32 * 0)()
        return self.fn("InstantiateCoSimulation")(name.encode(), self.md.instantiationToken.encode(), b"", False,
                                                  True, False, False, empty, 0, None, self._cb,
                                                  fmi3IntermediateUpdateCallback())

    def free(self, c) -> None:
        self.fn("FreeInstance")(c)

    def enter(self, c, t0: float = 0.0) -> int:
        if self.version == 2:
            s = self.fn("SetupExperiment")(c, 0, 0.0, t0, 0, 0.0)
            return s or self.fn("EnterInitializationMode")(c)
        return self.fn("EnterInitializationMode")(c, False, 0.0, t0, False, 0.0)

    def exit(self, c) -> int:
        return self.fn("ExitInitializationMode")(c)

    def _real(self, op: str):
        return self.fn(op + ("Real" if self.version == 2 else "Float64"))

    def get(self, c, names) -> tuple[int, list[float]]:
        vr = (ctypes.c_uint32 * len(names))(*(self.vr[n] for n in names))
        buf = (ctypes.c_double * len(names))()
        args = (c, vr, len(names), buf) if self.version == 2 else (c, vr, len(names), buf, len(names))
        return self._real("Get")(*args), list(buf)

    def set(self, c, values: dict) -> int:
        vr = (ctypes.c_uint32 * len(values))(*(self.vr[n] for n in values))
        buf = (ctypes.c_double * len(values))(*values.values())
        args = (c, vr, len(values), buf) if self.version == 2 else (c, vr, len(values), buf, len(values))
        return self._real("Set")(*args)

    def raw(self, op: str, c, vr, n, buf) -> int:
        """Get/Set Real/Float64 (op 'Get'/'Set') with raw (possibly NULL) arrays."""
        args = (c, vr, n, buf) if self.version == 2 else (c, vr, n, buf, n)
        return self._real(op)(*args)

    def step(self, c, t: float, h: float) -> int:
        if self.version == 2:
            return self.fn("DoStep")(c, t, h, 1)
        flags = [ctypes.c_bool() for _ in range(3)] + [ctypes.c_double()]
        return self.fn("DoStep")(c, t, h, True, *(ctypes.byref(f) for f in flags))

    def terminate(self, c) -> int:
        return self.fn("Terminate")(c)

    def ready(self, values: dict | None = None, t0: float = 0.0):
        """A new instance in step mode (``values`` set in initialization mode); (handle, status)."""
        c = self.new()
        s = self.enter(c, t0)
        if values:
            s = max(s, self.set(c, values))
        return c, max(s, self.exit(c))

    def state_functions(self):
        names = ("GetFMUstate", "SetFMUstate", "SerializedFMUstateSize", "SerializeFMUstate",
                 "DeSerializeFMUstate", "FreeFMUstate")
        if self.version == 3:
            names = tuple(n.replace("FMUstate", "FMUState").replace("DeSerialize", "Deserialize") for n in names)
        return [self.fn(n) for n in names]

    def close(self):
        shutil.rmtree(self.unzip, ignore_errors=True)


def _record(host: Host, **fields):
    """A probe's result with the messages logged since the last one."""
    out = {**fields, "messages": list(host.messages)}
    host.messages.clear()
    return out


def _default(argtype):
    if argtype is ctypes.c_double:
        return 0.0
    if argtype in (ctypes.c_int, ctypes.c_uint, ctypes.c_size_t, ctypes.c_uint32, ctypes.c_int32, ctypes.c_bool,
                   ctypes.c_uint64, ctypes.c_int64):
        return 1
    return None  # pointers, c_void_p, callbacks: NULL


def probe_null_instance(host: Host) -> dict:
    """Every exported function that takes an instance, called with a NULL instance (other pointers NULL too)."""
    statuses = {}
    skip = ("Instantiate", "GetVersion", "GetTypesPlatform", "FreeInstance")
    for name in sorted(n for n in dir(host.slave) if n.startswith(host.p)):
        if any(name.startswith(host.p + s) for s in skip):
            continue
        f = getattr(host.dll, name, None)
        if f is None or not f.argtypes:
            continue
        statuses[name] = f(None, *(_default(a) for a in f.argtypes[1:]))
    host.free(None)
    return _record(host, statuses=statuses)


def probe_null_arrays(host: Host) -> dict:
    """Get/Set with a NULL value-reference array or a NULL value array and n = 2."""
    c, _ = host.ready()
    vr = (ctypes.c_uint32 * 2)(*[host.vr[n] for n in host.of("output") * 2][:2])
    buf = (ctypes.c_double * 2)()
    statuses = {"get_null_vr": host.raw("Get", c, None, 2, buf), "get_null_values": host.raw("Get", c, vr, 2, None),
                "set_null_vr": host.raw("Set", c, None, 2, buf), "set_null_values": host.raw("Set", c, vr, 2, None)}
    if host.version == 2:
        ints = (ctypes.c_int * 2)()
        statuses["get_integer_null_vr"] = host.fn("GetInteger")(c, None, 2, ints)
        statuses["get_boolean_null_values"] = host.fn("GetBoolean")(c, vr, 2, None)
        statuses["set_integer_null_values"] = host.fn("SetInteger")(c, vr, 2, None)
        statuses["realstatus_null"] = host.fn("GetRealStatus")(c, 2, None)
    else:
        statuses["get_int32_null_vr"] = host.fn("GetInt32")(c, None, 2, (ctypes.c_int32 * 2)(), 2)
        statuses["get_boolean_null_values"] = host.fn("GetBoolean")(c, vr, 2, None, 2)
        statuses["get_uint8_null_values"] = host.fn("GetUInt8")(c, vr, 2, None, 2)
        statuses["n_event_indicators_null"] = host.fn("GetNumberOfEventIndicators")(c, None)
    get_state, *_ = host.state_functions()
    statuses["get_state_null"] = get_state(c, None)
    messages = list(host.messages)
    host.free(c)
    return _record(host, statuses=statuses, logged=len(messages))


def probe_freed(host: Host) -> dict:
    """Free twice; doStep, get and free after free (detected by the cleared magic while the memory is unused)."""
    c, _ = host.ready()
    host.free(c)
    host.free(c)
    out = {"step_after_free": host.step(c, 0.0, host.dt), "get_after_free": host.get(c, host.of("output"))[0]}
    host.free(c)
    return _record(host, statuses=out)


def _corrupt_state(host: Host, c, local: str, value: float):
    """Serialize c's state, put ``value`` into ``local``'s slot (found by its marker value) and deserialize it."""
    get_state, set_state, size_of, serialize, deserialize, free_state = host.state_functions()
    state = ctypes.c_void_p()
    get_state(c, ctypes.byref(state))
    size = ctypes.c_size_t()
    size_of(c, state, ctypes.byref(size))
    blob = (serialize.argtypes[2]._type_ * size.value)()
    serialize(c, state, blob, size.value)
    nv = max(host.vr.values()) + 1  # the snapshot ends with every variable's value, by value reference
    values = (ctypes.c_double * nv).from_buffer(blob, size.value - 8 * nv)
    values[host.vr[local]] = value
    restored = ctypes.c_void_p()
    status_deserialize = deserialize(c, blob, size.value, ctypes.byref(restored))
    # also straight into the live snapshot: set_state must check it
    live = (ctypes.c_double * nv).from_address(state.value + size.value - 8 * nv)
    live[host.vr[local]] = value
    status_set = set_state(c, state)
    free_state(c, ctypes.byref(state))
    if restored.value:
        free_state(c, ctypes.byref(restored))
    return status_deserialize, status_set


def probe_corrupt_state(host: Host) -> dict:
    """Every local and output (a law's discrete controller state, a plant's state) NaN, inf or out of range in a
    restored FMU state, then a step and a read: never a crash; non-finite values are refused."""
    out = {}
    locals_ = [n for n in host.of("local") if host.vars[n].variability != "constant"]
    for local in locals_ + host.of("output"):
        for value in (math.nan, math.inf, 1e9, -1e9):
            c, _ = host.ready()
            host.step(c, 0.0, host.dt)
            des, st = _corrupt_state(host, c, local, value)
            step = host.step(c, host.dt, host.dt)
            get, outputs = host.get(c, host.of("output"))
            out[f"{local}={value}"] = {"deserialize": des, "set": st, "step": step, "get": get,
                                      "finite": all(math.isfinite(v) for v in outputs) if get == OK else None}
            host.free(c)
    return _record(host, cases=out)


def probe_call_order(host: Host) -> dict:
    """Calls out of order; each status with whether a message was logged for it."""
    cases = {}

    def case(name, status):
        cases[name] = {"status": status, "logged": bool(host.messages)}
        host.messages.clear()

    outs = host.of("output")
    c = host.new()
    case("get_before_init", host.get(c, outs)[0])
    case("step_before_init", host.step(c, 0.0, host.dt))
    host.free(c)
    c = host.new()
    case("exit_before_enter", host.exit(c))
    host.free(c)
    c = host.new()
    host.enter(c)
    case("enter_twice", host.enter(c))
    host.free(c)
    c, _ = host.ready()
    case("terminate", host.terminate(c))
    case("get_after_terminate", host.get(c, outs)[0])
    case("set_after_terminate", host.set(c, {n: 0.1 for n in host.of("input")[:1]}) if host.of("input") else 3)
    case("step_after_terminate", host.step(c, 0.0, host.dt))
    host.free(c)
    return _record(host, cases=cases)


def probe_steps(host: Host) -> dict:
    """doStep with bad communication points and step sizes."""
    cases = {}
    for label, t, h in (("t_nan", math.nan, host.dt), ("t_inf", math.inf, host.dt), ("h_nan", 0.0, math.nan),
                        ("h_inf", 0.0, math.inf), ("h_huge", 0.0, 1e308), ("h_zero", 0.0, 0.0),
                        ("h_negative", 0.0, -host.dt), ("h_double", 0.0, 2 * host.dt),
                        ("h_half", 0.0, 0.5 * host.dt), ("h_within_tolerance", 0.0, host.dt * (1 + 1e-12)),
                        ("t_wrong", 1.0, host.dt), ("dt", 0.0, host.dt)):
        c, _ = host.ready()
        status = host.step(c, t, h)
        cases[label] = {"status": status, "logged": bool(host.messages), "messages": list(host.messages)}
        host.messages.clear()
        host.free(c)
    return _record(host, cases=cases)


def probe_bad_values(host: Host) -> dict:
    """NaN, +-inf, +-1e308 into every input and parameter, in initialization mode and (all but fixed ones) in step
    mode, then an output read, a step and a read: each call's status and whether it logged a message, and whether
    an OK read ever returned a non-finite output."""
    cases = {}
    outs = host.of("output")
    names = [n for n, v in host.vars.items() if v.causality in ("input", "parameter")]

    def call(trace, f, *args):
        before = len(host.messages)
        res = f(*args)
        status = res[0] if isinstance(res, tuple) else res
        trace.append((status, len(host.messages) > before))
        return res

    for name, value, phase in itertools.product(names, BAD_VALUES, ("init", "step")):
        if phase == "step" and host.vars[name].variability == "fixed":
            continue
        c, trace = host.new(), []
        host.enter(c)
        if phase == "init":
            call(trace, host.set, c, {name: value})
            call(trace, host.exit, c)
        else:
            call(trace, host.exit, c)
            call(trace, host.set, c, {name: value})
        reads = [call(trace, host.get, c, outs)]
        call(trace, host.step, c, 0.0, host.dt)
        reads.append(call(trace, host.get, c, outs))
        cases[f"{phase}:{name}={value}"] = {
            "statuses": [st for st, _ in trace], "all_logged": all(logged for st, logged in trace if st >= DISCARD),
            "non_finite_ok": any(st == OK and not all(map(math.isfinite, vals)) for st, vals in reads),
            "refused": max(st for st, _ in trace) >= DISCARD, "messages": list(host.messages)[:2]}
        host.messages.clear()
        host.free(c)
    return _record(host, cases=cases)


def probe_overflow(host: Host) -> dict:
    """A plant started at 1.795e308 in its first state with every input 1e308: doStep either stays finite (OK) or
    is discarded (the state stays at t, a log line names the variable); the outputs read after it."""
    starts = [n for n in host.of("parameter") if n.endswith("_start")]
    if not starts:
        return _record(host, skipped=True)
    c, status = host.ready({starts[0]: 1.795e308})
    host.set(c, {n: 1e308 for n in host.of("input")})
    step = host.step(c, 0.0, host.dt)
    get, values = host.get(c, host.of("output"))
    real_status = ctypes.c_double()
    if host.version == 2:
        host.fn("GetRealStatus")(c, 2, ctypes.byref(real_status))  # fmi2LastSuccessfulTime
    host.free(c)
    return _record(host, skipped=False, init=status, step=step, get=get, outputs=dict(zip(host.of("output"), values,
                   strict=True)), last_successful_time=real_status.value, start_parameter=starts[0])


def probe_many_instances(host: Host) -> dict:
    """200 live instances stepped together, freed in reverse order: each keeps its own time."""
    handles = [host.ready()[0] for _ in range(200)]
    statuses = [host.step(c, 0.0, host.dt) for c in handles]
    times = [host.get(c, ["time"])[1][0] for c in handles] if host.version == 3 else None
    for c in reversed(handles):
        host.free(c)
    times = None if times is None else sorted(set(times))
    return _record(host, statuses=sorted(set(statuses)), times=times, n=len(handles))


class _Mallinfo2(ctypes.Structure):
    _fields_ = [(n, ctypes.c_size_t) for n in ("arena", "ordblks", "smblks", "hblks", "hblkhd", "usmblks",
                                                "fsmblks", "uordblks", "fordblks", "keepcost")]


def _resources() -> tuple[int, int, int]:
    """(RSS bytes, open file descriptors, bytes in use on the C heap (glibc mallinfo2))."""
    with open("/proc/self/statm") as f:
        rss_pages = int(f.read().split()[1])
    libc = ctypes.CDLL(None)
    libc.mallinfo2.restype = _Mallinfo2
    return rss_pages * os.sysconf("SC_PAGE_SIZE"), len(os.listdir("/proc/self/fd")), libc.mallinfo2().uordblks


def probe_repeated_runs(host: Host, runs: int = 500) -> dict:
    """``runs`` instantiate / initialise / 20 steps / get state / terminate / free cycles: RSS, open file
    descriptors and C heap in use after 50 warm-up runs and at the end."""
    def run():
        c, _ = host.ready()
        for i in range(20):
            host.step(c, i * host.dt, host.dt)
        get_state, _, _, _, _, free_state = host.state_functions()
        state = ctypes.c_void_p()
        get_state(c, ctypes.byref(state))
        free_state(c, ctypes.byref(state))
        host.terminate(c)
        host.free(c)

    for _ in range(50):
        run()
    before = _resources()
    for _ in range(runs):
        run()
    after = _resources()
    return _record(host, rss=[before[0], after[0]], fds=[before[1], after[1]], heap=[before[2], after[2]],
                   runs=runs)


PROBES = {"null_instance": probe_null_instance, "null_arrays": probe_null_arrays, "freed": probe_freed,
          "corrupt_state": probe_corrupt_state, "call_order": probe_call_order, "steps": probe_steps,
          "bad_values": probe_bad_values, "overflow": probe_overflow, "many_instances": probe_many_instances,
          "repeated_runs": probe_repeated_runs}


def main(argv: list[str]) -> int:
    host = Host(argv[0])
    try:
        for name in argv[1:] or list(PROBES):
            print(json.dumps({"start": name}), flush=True)
            print(json.dumps({"probe": name, **PROBES[name](host)}), flush=True)
    finally:
        host.close()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
