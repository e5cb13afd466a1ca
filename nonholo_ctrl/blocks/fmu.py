"""A Co-Simulation FMU as a discrete-time python-control block: :func:`fmu`.

The block's inputs and outputs are the FMU's (renamed by ``connections``), its states are the FMU's outputs (the key
under which the FMU's full state is kept), its parameters the FMU's tunable parameters under
``"<name>.<variable>"``. python-control evaluates output functions several times per sample, the first time with
zero inputs, and may pass any state: the block saves the FMU state (the instance's ``get_state``:
``fmi2GetFMUstate`` / ``fmi3GetFMUState``) after every step under the parameters and the outputs it produced and
restores it before every evaluation, so the same (t, x, u, params) always gives the same outputs, and only the
update function calls ``doStep``. The block's initial state ``x0`` (and a run with other parameter values from it)
starts from the FMU's own initialisation, with ``start`` and the parameters set as fmpy's
``simulate_fmu(start_values=...)`` sets them; any other state the FMU never produced is set through the FMU's
``<output>_start`` parameters (our plant FMUs' convention) after a reset. Uses the FMU component of
:mod:`nonholo_ctrl.fmi` through its public :class:`~nonholo_ctrl.protocol.Component` calls and FMU-state API (the
block is python-control over the co-simulation master's FMU instance, of either FMI version).
"""

from __future__ import annotations

import math
import weakref
from collections import OrderedDict
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import control as ct
import numpy as np

from nonholo_ctrl.blocks._core import sample_time

if TYPE_CHECKING:
    from pathlib import Path

    from nonholo_ctrl.cosim.components import FmuComponent

#: how many saved FMU states a block keeps (python-control needs the current and the next one)
KEEP_STATES = 8
#: causalities ``start=`` may set
SETTABLE = ("parameter", "structuralParameter", "input")


def _checked_start(file, start: Mapping | None) -> dict:
    """``start`` checked against the FMU: known, settable variables, values of their types, floats finite."""
    from nonholo_ctrl.cosim.components import coerce

    values = {}
    for name, value in dict(start or {}).items():
        if name not in file.vr:
            raise ValueError(f"start: {file.path.name} has no variable {name!r}")
        if file.causality[name] not in SETTABLE:
            raise ValueError(f"start: {name!r} of {file.path.name} is an {file.causality[name]}; start= sets "
                             f"parameters and inputs")
        ftype = file.type_of(name, "start value")
        value = coerce(ftype, value, f"start {name!r} of {file.path.name}")
        if ftype.kind == "float" and not math.isfinite(value):
            raise ValueError(f"start: {name!r} of {file.path.name} must be finite, got {value!r}")
        values[name] = value
    return values


class _FmuBlockState:
    """The live instance of one block and its saved FMU states, keyed by the parameters and outputs they hold."""

    def __init__(self, path, name: str, dt: float, start: Mapping | None, connections):
        from nonholo_ctrl.cosim.components import Fmu

        self.file = Fmu(path, connections)
        self.dt, self.label = dt, name
        # None only while the constructor fails (close() checks it); an FmuComponent on every constructed block
        self.inst: FmuComponent = None  # type: ignore[assignment]
        try:
            self.start = _checked_start(self.file, start)
            f = self.file
            # String variables are no signals (python-control carries floats): a String input is held at its
            # start value, a String output is not a block output
            inputs = [n for n in f.inputs if f.type_of(n, "input").kind != "string"]
            outputs = [n for n in f.outputs if f.type_of(n, "output").kind != "string"]
            self.inst = f.instantiate(name, inputs, outputs)
            self.inst.initialize(0.0, self.start)
            self.types = {p: f.type_of(p, "parameter") for p in f.tunable}
            got: Any = self.inst.get(*f.tunable) if f.tunable else []
            self.defaults = dict(zip(f.tunable, (_plain(v) for v in got), strict=True))
        except Exception:
            self.close()
            raise
        self.params = dict(self.defaults)
        self._float_in = all(t.kind == "float" and t.bits == 64 for t in self.inst.input_types)
        self.saved: OrderedDict[tuple, object] = OrderedDict()
        self.current: tuple | None = None
        self.x0 = self.outputs()
        self._x0_key = self.x0.tobytes()
        self.save(self.x0)

    def _pkey(self) -> tuple:
        return tuple(self.params.values())

    def _key(self, x) -> tuple:
        return self._pkey(), np.asarray(x, dtype=float).tobytes()

    def outputs(self) -> np.ndarray:
        """The outputs as floats (Integer values, Boolean 0 / 1)."""
        return np.asarray(self.inst.outputs(), dtype=float)

    def set_inputs(self, u) -> None:
        """Set the inputs from python-control's floats (an Integer input must be integral, a Boolean 0 or 1)."""
        from nonholo_ctrl.cosim.components import coerce

        u = np.asarray(u, dtype=float).reshape(-1)
        if self._float_in:
            self.inst.set_inputs(u)
            return
        self.inst.set_inputs([coerce(t, v, f"input {n!r} of FMU block {self.label!r}") for n, t, v in
                              zip(self.inst.input_names, self.inst.input_types, u.tolist(), strict=True)])

    def save(self, x) -> None:
        """Keep the FMU state that produced the outputs ``x`` (under the current parameters) as the current one."""
        key = self._key(x)
        if key in self.saved:
            self.inst.free_state(self.saved.pop(key))
        self.saved[key] = self.inst.get_state()
        while len(self.saved) > KEEP_STATES:
            self.inst.free_state(self.saved.popitem(last=False)[1])
        self.current = key

    def restore(self, t: float, x) -> None:
        """Bring the FMU to the state that produced the outputs ``x`` under the current parameters: a saved one,
        the FMU's own initialisation for the block's initial state, else the ``<output>_start`` parameters."""
        key = self._key(x)
        if key == self.current:
            return
        if key in self.saved:
            self.inst.set_state(self.saved[key])
            self.saved.move_to_end(key)
        else:
            values = {**self.start, **{p: v for p, v in self.params.items() if v != self.defaults[p]}}
            if key[1] != self._x0_key:
                starts = [f"{n}_start" for n in self.inst.output_names]
                if not all(s in self.file.vr for s in starts):
                    raise ValueError(f"state {np.asarray(x).tolist()} was not produced by FMU block {self.label!r} "
                                     f"and the FMU has no {starts} to start from: start from the block's initial "
                                     f"state x0 (the FMU's own initialisation; set start values with start=)")
                values.update(zip(starts, np.asarray(x, dtype=float).tolist(), strict=True))
            self.inst.reset()
            self.inst.initialize(t, values)
            self.save(x)
        self.current = key

    def apply(self, params: Mapping | None) -> None:
        """Take the tunable parameter values of ``params`` (keys ``"<name>.<variable>"``; the others keep the
        values the block started with); a key of this block that is no tunable parameter is refused."""
        from nonholo_ctrl.cosim.components import coerce

        prefix = f"{self.label}."
        wanted = dict(self.defaults)
        for key, value in (params or {}).items():
            if not (isinstance(key, str) and key.startswith(prefix)):
                continue
            p = key[len(prefix):]
            if p not in self.types:
                raise ValueError(f"params: {key!r}: {self.file.path.name} has no tunable parameter {p!r} "
                                 f"(tunable: {list(self.types)}; fixed parameters are set with start=)")
            wanted[p] = coerce(self.types[p], value, f"params {key!r}")
        self.params = wanted

    def close(self) -> None:
        """Free the saved states and the instance, remove the unzip directory."""
        if getattr(self, "inst", None) is not None:
            _release(self.inst, self.file, getattr(self, "saved", {}))
        else:
            self.file.close()


def _plain(value):
    """A numpy scalar as the Python value."""
    return value.item() if isinstance(value, np.generic) else value


def _release(inst, file, saved) -> None:
    """Free the saved FMU states and the instance, remove the unzip directory (never raises)."""
    if not inst.closed:
        for state in saved.values():
            try:
                inst.free_state(state)
            except RuntimeError:
                pass
        saved.clear()
        inst.close()
    file.close()


def fmu(path: str | Path, dt: float | None = None, *, name: str | None = None, start: Mapping[str, Any] | None = None,
        connections: Mapping[str, str] | None = None) -> ct.NonlinearIOSystem:
    """The Co-Simulation FMU ``path`` as a discrete-time ``NonlinearIOSystem`` advancing one ``doStep(dt)`` per
    sample.

    Inputs and outputs are the FMU's variables, carried as floats: Integer / IntN / UIntN values as floats (exact
    up to 2**53; an Integer input must be given an integral value), Boolean as 0.0 / 1.0; String inputs are no
    block inputs (held at their start value, which ``start`` may set) and String outputs no block outputs. States
    are the FMU's outputs (``block.x0``: their values after the FMU's own initialisation with ``start``). The
    FMU's tunable parameters are block parameters ``"<name>.<variable>"`` (e.g. ``"cart.wheel_gains[0]"``,
    ``params={"bb.e": 0.5}`` at simulation time), and ``block.params`` reports the values the FMU runs with. A run
    from ``x0`` with other parameter values starts from the FMU's own initialisation with them (as fmpy's
    ``simulate_fmu(start_values=...)``); a run from another initial state needs the FMU's ``<output>_start``
    parameters (our plant FMUs), a third-party FMU without them starts only from ``x0``. The instance is freed
    (and its directory removed) when the block (and every copy python-control made of it) is garbage collected,
    and on every refusal.

    Parameters
    ----------
    path : str or Path
        The ``.fmu`` file (FMI 2.0 or 3.0 Co-Simulation).
    dt : float, optional
        The sampling period, s: one ``doStep(dt)`` per sample; > 0. None (the default): the FMU's
        ``DefaultExperiment`` step size.
    name : str, optional
        The block's name (and the prefix of its parameters); None (the default): the FMU's ``modelName``.
    start : mapping of str to value, optional
        Start values of parameters and inputs {variable: value} (any FMI type; NaN or inf refused).
    connections : mapping of str to str, optional
        Renames the FMU's variables, FMU name -> signal name.

    Returns
    -------
    control.NonlinearIOSystem
        The discrete-time block (``dt`` its sampling period), with ``x0`` its initial state and ``params`` the
        tunable parameters' values.

    Raises
    ------
    ValueError
        If ``dt`` is not positive (or the FMU has no step size and none is given), a ``start`` variable is unknown,
        not settable or not finite, or a simulation asks for a state the FMU cannot start from.
    TypeError
        If a ``start`` value does not fit its variable's type.
    RuntimeError
        If the FMU reports an Error.
    """
    from nonholo_ctrl.cosim.components import Fmu

    with Fmu(path, connections) as probe:
        model_dt = probe.dt
        label = probe.md.modelName if name is None else name
    dt = sample_time(model_dt if dt is None else dt)
    live = _FmuBlockState(path, label, dt, start, connections)
    inst = live.inst

    def outfcn(t, x, u, params):
        live.apply(params)
        live.restore(t, x)
        live.set_inputs(u)
        return live.outputs()

    def updfcn(t, x, u, params):
        live.apply(params)
        live.restore(t, x)
        live.set_inputs(u)
        inst.do_step(float(t), dt)
        x_next = live.outputs()
        live.save(x_next)
        return x_next

    try:
        system = ct.nlsys(updfcn, outfcn, inputs=list(inst.input_names), outputs=list(inst.output_names),
                          states=list(inst.output_names), name=label, dt=dt,
                          params={f"{label}.{p}": v for p, v in live.defaults.items()})
    except Exception:
        live.close()
        raise
    system.x0 = live.x0.copy()
    # freed when the last system sharing these functions (python-control may copy a block) is gone
    weakref.finalize(live, _release, live.inst, live.file, live.saved)
    return system
