"""A Co-Simulation FMU as a discrete-time python-control block: :func:`fmu`.

The block's inputs and outputs are the FMU's (renamed by ``connections``), its states are the FMU's outputs (the
key under which the FMU's full state is kept), its parameters the FMU's tunable parameters under
``"<name>.<variable>"``. python-control evaluates output functions several times per sample, the first time
with zero inputs, and may pass any state: the block saves the FMU state (``fmi2GetFMUstate`` /
``fmi3GetFMUState``) after every step under the outputs it produced and restores it before every evaluation, so
the same (t, x, u) always gives the same outputs, and only the update function calls ``doStep``. A state the
FMU never produced (the ``initial_state`` of a simulation) is set through the FMU's ``<output>_start``
parameters (our plant FMUs' convention) after a reset. Uses the FMU component of :mod:`nonholo_ctrl.fmi` (the
block is python-control over the co-simulation master's FMU adapter).
"""

from __future__ import annotations

import weakref
from collections import OrderedDict
from collections.abc import Mapping

import control as ct
import numpy as np

from nonholo_ctrl.blocks._core import sample_time

#: how many saved FMU states a block keeps (python-control needs the current and the next one)
KEEP_STATES = 8


class _FmuBlockState:
    """The live instance of one block and its saved FMU states, keyed by the outputs they produce."""

    def __init__(self, path, name: str, dt: float, start: Mapping[str, float] | None, connections):
        from nonholo_ctrl.fmi.components import Fmu

        self.file = Fmu(path, connections)
        self.dt = dt
        try:
            self.inst = self.file.instantiate(name)
            self.start = {k: float(v) for k, v in (start or {}).items()}
            unknown = [k for k in self.start if k not in self.file.vr]
            if unknown:
                raise ValueError(f"start: {self.file.path.name} has no variables {unknown}")
            self.inst.initialize(0.0, self.start)
        except Exception:
            self.close()
            raise
        self.params = {p: float(self.file.start.get(p, 0.0)) for p in self.file.tunable}
        self.saved: OrderedDict[bytes, object] = OrderedDict()
        self.current: bytes | None = None
        self.x0 = self.inst.outputs()
        self._save(self.x0)

    def _key(self, x) -> bytes:
        return np.asarray(x, dtype=float).tobytes()

    def _get_state(self):
        getter = self.inst.slave.getFMUstate if self.file.version == 2 else self.inst.slave.getFMUState
        return self.inst._call("getFMUstate", getter)

    def _save(self, x) -> None:
        key = self._key(x)
        if key in self.saved:
            self._free(self.saved.pop(key))
        self.saved[key] = self._get_state()
        while len(self.saved) > KEEP_STATES:
            self._free(self.saved.popitem(last=False)[1])
        self.current = key

    def _free(self, state) -> None:
        free = self.inst.slave.freeFMUstate if self.file.version == 2 else self.inst.slave.freeFMUState
        self.inst._call("freeFMUstate", free, state)

    def restore(self, t: float, x) -> None:
        """Bring the FMU to the state that produced the outputs ``x`` (reset and start values if unknown)."""
        key = self._key(x)
        if key == self.current:
            return
        if key in self.saved:
            setter = self.inst.slave.setFMUstate if self.file.version == 2 else self.inst.slave.setFMUState
            self.inst._call("setFMUstate", setter, self.saved[key])
            self.saved.move_to_end(key)
        else:
            starts = [f"{n}_start" for n in self.inst.output_names]
            if not all(s in self.file.vr for s in starts):
                raise ValueError(f"state {np.asarray(x).tolist()} was not produced by FMU block "
                                 f"{self.inst.name!r} and the FMU has no {starts} to start from: set start values "
                                 f"with start= and use the block's initial state")
            self.inst._call("reset", self.inst.slave.reset)
            self.inst.initialize(t, {**self.start, **self.params, **dict(zip(starts, np.asarray(x, dtype=float),
                                                                            strict=True))})
            self._save(x)
        self.current = key

    def apply(self, params: Mapping | None, prefix: str) -> None:
        """Set tunable parameters that differ from the instance's."""
        changed = {}
        for p in self.params:
            value = (params or {}).get(f"{prefix}.{p}", None)
            if value is not None and float(value) != self.params[p]:
                changed[p] = float(value)
        if changed:
            self.inst.set(changed)
            self.params.update(changed)
            self.current = None  # the saved states hold the old values: restore again before evaluating
            for state in self.saved.values():
                self._free(state)
            self.saved.clear()

    def close(self) -> None:
        """Free the saved states and the instance, remove the unzip directory."""
        if getattr(self, "inst", None) is not None:
            _release(self.inst, self.file, getattr(self, "saved", {}))
        else:
            self.file.close()


def _release(inst, file, saved) -> None:
    """Free the saved FMU states and the instance, remove the unzip directory (never raises)."""
    if inst.slave is not None:
        free = inst.slave.freeFMUstate if file.version == 2 else inst.slave.freeFMUState
        for state in saved.values():
            try:
                inst._call("freeFMUstate", free, state)
            except RuntimeError:
                pass
        saved.clear()
        inst.close()
    file.close()


def fmu(path, dt: float | None = None, *, name: str | None = None, start: Mapping[str, float] | None = None,
        connections: Mapping[str, str] | None = None) -> ct.NonlinearIOSystem:
    """The Co-Simulation FMU ``path`` as a discrete-time ``NonlinearIOSystem`` advancing one ``doStep(dt)`` per
    sample (``dt`` defaults to the FMU's step size).

    Inputs and outputs are the FMU's variables (``connections`` renames them, FMU name -> signal name); states
    are the FMU's outputs (``block.x0``: their values after ``start`` was applied in initialization mode); the
    FMU's tunable parameters are block parameters ``"<name>.<variable>"`` (e.g. ``"cart.wheel_gains[0]"``).
    The instance is freed (and its directory removed) when the block (and every copy python-control made of it)
    is garbage collected.
    """
    from nonholo_ctrl.fmi.components import Fmu

    with Fmu(path, connections) as probe:
        model_dt = probe.dt
        label = probe.md.modelName if name is None else name
    dt = sample_time(model_dt if dt is None else dt)
    live = _FmuBlockState(path, label, dt, start, connections)
    inst = live.inst

    def outfcn(t, x, u, params):
        live.restore(t, x)
        live.apply(params, label)
        live.restore(t, x)
        inst.set_inputs(np.asarray(u, dtype=float).reshape(-1))
        return inst.outputs()

    def updfcn(t, x, u, params):
        live.restore(t, x)
        live.apply(params, label)
        live.restore(t, x)
        inst.set_inputs(np.asarray(u, dtype=float).reshape(-1))
        inst.do_step(float(t), dt)
        x_next = inst.outputs()
        live._save(x_next)
        return x_next

    system = ct.nlsys(updfcn, outfcn, inputs=list(inst.input_names), outputs=list(inst.output_names),
                      states=[f"{n}" for n in inst.output_names], name=label, dt=dt,
                      params={f"{label}.{p}": v for p, v in live.params.items()})
    system.x0 = live.x0.copy()
    # freed when the last system sharing these functions (python-control may copy a block) is gone
    weakref.finalize(live, _release, live.inst, live.file, live.saved)
    return system
