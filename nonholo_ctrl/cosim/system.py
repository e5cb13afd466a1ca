"""The fixed-step co-simulation system: :class:`System` steps any number of components (FMU instances, Python
laws and plants, the seeded noise block: :mod:`nonholo_ctrl.cosim.components`) on the Python master; the C master
(:mod:`nonholo_ctrl.native.master`) runs the same schedule from the same initialised system, and
:func:`nonholo_ctrl.fmi.cosimulate` chooses between them.

Time is counted: communication point i is t_i = t0 + i dt. A component with period m dt (m an integer) takes its
inputs and steps only at the points i with i % m == 0, with h = m dt; between them its outputs are held (the
master reads a component's outputs only at its own points). Two orders:

- ``"gauss-seidel"``: at each point the active components take their inputs in the listed order, each from the
  outputs its sources have at that moment, and their outputs are read right after (so a direct-feedthrough
  component passes on the value for its new inputs); then every active component steps and its outputs at the
  new point are read. For :func:`~nonholo_ctrl.fmi.cosimulate` the order is plant outputs at t_i -> controller
  (measures them, outputs u_i) -> plant doStep with u_i held over [t_i, t_i+1): the schedule of
  :class:`~nonholo_ctrl.loop.ClosedLoop` and ``simulate``.
- ``"jacobi"``: initial values are propagated once at t0 as in a Gauss-Seidel pass (so u0 = law(q0)); then
  every active component steps from its inputs, all outputs are read at the new point and only then passed on,
  so during step i each component sees the others' outputs of the communication point t_i read before its
  inputs changed (a law FMU's output after its step with the old measurement). This is libcosim's fixed-step
  master (``tests/test_fmi_checks.py::test_libcosim_coupled_loop_is_jacobi``).

Signals keep their FMI types (:data:`~nonholo_ctrl.cosim.components.TYPES`; Python components' signals are
Float64): a connection is accepted when every value of the output is a value of the input
(:func:`~nonholo_ctrl.cosim.components.converts`: the same type, or a widening such as Integer -> Real, Int16 ->
Float32, UInt8 -> Int16, Float32 -> Float64) and refused in one line naming both ends otherwise. Every output is
checked when it is read: a NaN or an infinity raises :class:`FloatingPointError` naming the component (FMU file)
and variable that produced it and the time, before any component receives it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from nonholo_ctrl._validation import positive
from nonholo_ctrl.cosim.components import converts
from nonholo_ctrl.loop import MAX_STEPS
from nonholo_ctrl.protocol import Component, SignalType, missing_members

ORDERS = ("gauss-seidel", "jacobi")


def _endpoint(text: str) -> tuple[str, str]:
    if not isinstance(text, str) or "." not in text:
        raise ValueError(f"a connection end must be 'component.variable', got {text!r}")
    comp, var = text.split(".", 1)
    return comp, var


def signal_types(comp: Component, kind: str) -> tuple[SignalType, ...]:
    """The type of each of a component's input or output signals.

    Parameters
    ----------
    comp : Component
        An FMU instance (its FMI types) or a Python component (Float64 signals).
    kind : {"input", "output"}
        Which signals.

    Returns
    -------
    tuple of SignalType
        One :class:`~nonholo_ctrl.cosim.components.FmiType` per signal, in order.
    """
    return comp.input_types if kind == "input" else comp.output_types


def describe(comp: Component) -> str:
    """A component's name for messages.

    Parameters
    ----------
    comp : Component
        The component.

    Returns
    -------
    str
        ``'name'``, with its FMU file if it is an FMU instance (the component's ``label``).
    """
    return comp.label


def periods_in_steps(period: float | None, dt: float, what: str) -> int:
    """A period as a whole number of base steps ``dt``.

    Parameters
    ----------
    period : float or None
        The period, s; None for one base step.
    dt : float
        The base step, s; > 0.
    what : str
        The argument's name, for the error message.

    Returns
    -------
    int
        m >= 1 with m dt = period (within 1e-9 period); 1 for None.

    Raises
    ------
    ValueError
        If ``period`` is not positive or not a multiple of ``dt``.
    """
    if period is None:
        return 1
    period = positive(period, what)
    m = round(period / dt)
    if m < 1 or abs(m * dt - period) > 1e-9 * period:
        raise ValueError(f"{what} = {period!r} must be a multiple of dt = {dt!r}")
    return m


def n_steps(t_final: float, dt: float, max_steps: int = MAX_STEPS) -> int:
    """The number of fixed steps ``dt`` in [0, t_final].

    Parameters
    ----------
    t_final : float
        End time, s; > 0 and a multiple of ``dt`` (within 1e-9 dt).
    dt : float
        The step, s; > 0.
    max_steps : int, default MAX_STEPS
        The most steps accepted (1,000,000).

    Returns
    -------
    int
        round(t_final / dt).

    Raises
    ------
    ValueError
        If ``t_final`` or ``dt`` is not positive, ``t_final`` is not a multiple of ``dt``, or there are more than
        ``max_steps`` steps.
    """
    t_final, dt = positive(t_final, "t_final"), positive(dt, "dt")
    n = round(t_final / dt)
    if n < 1 or abs(n * dt - t_final) > 1e-9 * dt:
        raise ValueError(f"t_final = {t_final!r} must be a multiple of dt = {dt!r} (fixed-step co-simulation)")
    if n > max_steps:
        raise ValueError(f"t_final / dt = {n} steps exceeds max_steps = {max_steps}")
    return n


class System:
    """Components and ``connections`` {"dest.input": "source.output"}, stepped with the rules of this module.

    A component meets :class:`~nonholo_ctrl.protocol.Component`. Every input must be connected; the components
    are closed by :meth:`close` (or the context manager).

    Parameters
    ----------
    components : sequence of Component
        The components (FMU instances, :class:`~nonholo_ctrl.cosim.components.LawComponent`,
        :class:`~nonholo_ctrl.cosim.components.PlantComponent`, ...) with unique names, in the Gauss-Seidel order.
    connections : mapping of str to str
        {"dest.input": "source.output"} for every input of every component.
    periods : mapping of str to int, optional
        {name: steps}: a component's period in base steps (default 1 for every component).

    Raises
    ------
    ValueError
        On a duplicate name, a connection end that does not exist, or an unconnected input.
    TypeError
        If a component does not meet :class:`~nonholo_ctrl.protocol.Component` (naming what it lacks), or a
        connection would lose or change values (its output type does not convert to the input type).
    """

    def __init__(self, components: Sequence[Component], connections: Mapping[str, str],
                 periods: Mapping[str, int] | None = None):
        self.components = list(components)
        for c in self.components:
            lacks = missing_members(c, Component)
            if lacks:
                raise TypeError(f"component {getattr(c, 'name', c)!r} does not meet nonholo_ctrl.protocol.Component: "
                                f"it lacks {lacks}")
        names = [c.name for c in self.components]
        if len(set(names)) != len(names):
            raise ValueError(f"component names must be unique, got {names}")
        by_name = {c.name: c for c in self.components}
        self.sources: dict[str, list[tuple[str, int]]] = {}
        for dest, src in dict(connections).items():
            (dc, dv), (sc, sv) = _endpoint(dest), _endpoint(src)
            for comp, var, kind in ((dc, dv, "input_names"), (sc, sv, "output_names")):
                if comp not in by_name:
                    raise ValueError(f"connection {dest!r} <- {src!r}: no component {comp!r} (have {names})")
                if var not in getattr(by_name[comp], kind):
                    raise ValueError(f"connection {dest!r} <- {src!r}: {comp!r} has no {kind[:-6]} {var!r} "
                                     f"({list(getattr(by_name[comp], kind))})")
            d_type = signal_types(by_name[dc], "input")[by_name[dc].input_names.index(dv)]
            s_type = signal_types(by_name[sc], "output")[by_name[sc].output_names.index(sv)]
            if not converts(s_type, d_type):
                raise TypeError(f"connection {dest!r} <- {src!r}: input {dv!r} of {describe(by_name[dc])} is "
                                f"{d_type.name}, output {sv!r} of {describe(by_name[sc])} is {s_type.name}; "
                                f"{s_type.name} -> {d_type.name} would lose or change values (supported: the same "
                                f"type, or a widening that keeps every value: Int -> wider Int or Float, Float32 "
                                f"-> Float64)")
            # every None is replaced by its connection or refused as unconnected below
            self.sources.setdefault(dc, [None] * len(by_name[dc].input_names))  # type: ignore[list-item]
            self.sources[dc][by_name[dc].input_names.index(dv)] = (sc, by_name[sc].output_names.index(sv))
        for c in self.components:
            missing = [v for v, s in zip(c.input_names, self.sources.get(c.name, [None] * len(c.input_names)),
                                         strict=True) if s is None]
            if missing:
                raise ValueError(f"inputs {missing} of {c.name!r} are not connected")
        self.periods = {c.name: int((periods or {}).get(c.name, 1)) for c in self.components}
        self._gather: dict[str, list[tuple[str, np.ndarray]]] = {}
        for name, srcs in self.sources.items():
            groups = {s for s, _ in srcs}
            self._gather[name] = ([(srcs[0][0], np.array([k for _, k in srcs]))] if len(groups) == 1 else
                                  [(s, np.array([k for t, k in srcs if t == s])) for s in groups])
        self.values: dict[str, np.ndarray] = {}
        self.applied: dict[str, np.ndarray] = {}
        # a gather of several sources: a float array unless an input takes another type
        self._dtype = {c.name: float if all(t.kind == "float" for t in signal_types(c, "input")) else object
                       for c in self.components}
        self.t0, self.i, self._dt = 0.0, 0, 0.0
        # Gauss-Seidel reads a direct-feedthrough component's outputs again right after its new inputs; when every
        # component fed by it comes later in the order, the read after its step is never used and is skipped
        order = {c.name: k for k, c in enumerate(self.components)}
        consumers = {c.name: [d for d, srcs in self.sources.items() if any(s == c.name for s, _ in srcs)]
                     for c in self.components}
        self._reread = {c.name: bool(c.input_names) and c.feedthrough
                        and all(order[d] > order[c.name] for d in consumers[c.name]) for c in self.components}
        # the per-point work as closures built once (the fast path: no lookups per call)
        self._readers = {c.name: self._reader(c) for c in self.components}
        self._takes = [(self._taker(c), self.periods[c.name]) for c in self.components]
        self._steps = [(c.do_step, self.periods[c.name]) for c in self.components]

    @property
    def t(self) -> float:
        """The current communication point t0 + i dt."""
        return self.t0 + self.i * self._dt

    def _inputs_of(self, comp) -> np.ndarray:
        gather = self._gather.get(comp.name)
        if gather is None:
            return np.zeros(0)
        if len(gather) == 1:  # every input from one component: one fancy index
            src, idx = gather[0]
            return self.values[src][idx]
        return np.array([self.values[s][k] for s, k in self.sources[comp.name]], dtype=self._dtype[comp.name])

    def _reader(self, comp):
        """A function reading ``comp``'s outputs into ``values``; FloatingPointError naming the producer, the
        variable and the time if one is not finite (every output of a float component summed: a sum overflowing
        to inf is confirmed value by value)."""
        outputs, name, values, isfinite = comp.outputs, comp.name, self.values, math.isfinite
        kinds = [t.kind for t in signal_types(comp, "output")]
        if all(k == "float" for k in kinds):
            every = range(len(kinds))

            def read() -> None:
                y = outputs()
                if not isfinite(sum(y.tolist())):
                    self._check(comp, y, every)
                values[name] = y
        else:
            floats = [k for k, kind in enumerate(kinds) if kind == "float"]

            def read() -> None:
                y = outputs()
                self._check(comp, y, floats)
                values[name] = y
        return read

    def _check(self, comp, y, positions) -> None:
        bad = [(comp.output_names[k], y[k]) for k in positions if not math.isfinite(y[k])]
        if bad:
            where = ", ".join(f"{n!r} = {v!r}" for n, v in bad)
            raise FloatingPointError(f"{describe(comp)} produced a non-finite output at t = {self.t:.9g} s: {where} "
                                     f"(stopped before any component received it)")

    def _set(self, comp, u: np.ndarray) -> None:
        comp.set_inputs(u)
        self.applied[comp.name] = u

    def _taker(self, comp):
        """A function giving ``comp`` its inputs from ``values`` and reading its outputs if they depend on them
        (outputs without feedthrough were read after the step)."""
        name, values, applied, read, set_inputs = comp.name, self.values, self.applied, self._readers[comp.name], \
            comp.set_inputs
        feedthrough = comp.feedthrough
        gather = self._gather.get(name)
        if not comp.input_names or gather is None:
            def inputs():
                return None
        elif len(gather) == 1:
            src, idx = gather[0]

            def inputs():
                return values[src][idx]
        else:
            def inputs():
                return self._inputs_of(comp)
        has_inputs = bool(comp.input_names)

        def take() -> None:
            if has_inputs:
                u = inputs()
                set_inputs(u)
                applied[name] = u
            if feedthrough or name not in values:
                read()
        return take

    def initialize(self, t0: float, values: Mapping[str, Mapping[str, float]] | None = None,
                   order: str = "gauss-seidel") -> None:
        """Initialise every component and propagate the initial values in the listed order twice: in
        initialization mode (an FMU takes its initial inputs there, as fmpy's ``simulate_fmu`` gives them) and
        after it (the outputs an FMU computes on leaving it): the controller measures q0, the plant receives
        u0 = law(q0). The outputs of a component that needs inputs first (a Python law) are read after them.

        Parameters
        ----------
        t0 : float
            The first communication point, s.
        values : mapping of str to mapping, optional
            ``values[name]``: component ``name``'s parameters / start values {variable: value}, set as fmpy's
            ``simulate_fmu`` sets start values.
        order : {"gauss-seidel", "jacobi"}, default "gauss-seidel"
            The master's order (see the module docstring).

        Raises
        ------
        ValueError
            On an unknown ``order``.
        """
        if order not in ORDERS:
            raise ValueError(f"order must be one of {ORDERS}, got {order!r}")
        self.order, self.t0, self.i, self._exchanged = order, float(t0), 0, True
        self.applied.clear()
        # the reads after a step: Gauss-Seidel skips those it repeats after the new inputs (_take) anyway
        self._after = [(self._readers[c.name], self.periods[c.name]) for c in self.components
                       if not (order == "gauss-seidel" and self._reread[c.name])]
        for c in self.components:
            c.enter(self.t0, (values or {}).get(c.name))
        self._propagate()
        for c in self.components:
            c.exit()
        self._propagate()

    def _propagate(self) -> None:
        self.values.clear()
        for c in self.components:
            if c.needs_inputs:
                self.values[c.name] = np.zeros(len(c.output_names))
            else:
                self._readers[c.name]()
        for take, _ in self._takes:
            take()

    def exchange(self) -> None:
        """Pass values at the current point to the components active there (once per point; at t0 done by
        :meth:`initialize`): Gauss-Seidel in the listed order, Jacobi all at once."""
        if self._exchanged:
            return
        i = self.i
        if self.order == "gauss-seidel":
            for take, m in self._takes:
                if i % m == 0:
                    take()
        else:
            active = [c for c in self.components if i % self.periods[c.name] == 0]
            for c, u in [(c, self._inputs_of(c)) for c in active if c.input_names]:
                self._set(c, u)
        self._exchanged = True

    def advance(self, dt: float) -> None:
        """Step the active components from point i to i + 1 and read their outputs there.

        Parameters
        ----------
        dt : float
            The base step, s.
        """
        self.exchange()
        i = self.i
        t = self.t0 + i * dt
        for do_step, m in self._steps:
            if i % m == 0:
                do_step(t, m * dt)
        self.i = i = i + 1
        self._dt = dt
        for read, m in self._after:
            if i % m == 0:
                read()
        self._exchanged = False

    def run(self, t_final: float, dt: float, record: Sequence[str] = ()) -> dict[str, np.ndarray]:
        """Step to ``t_final`` and record outputs at every point (after the exchange).

        Parameters
        ----------
        t_final : float
            End time, s; a multiple of ``dt``.
        dt : float
            The base step, s; > 0.
        record : sequence of str, default ()
            The outputs to record, "component.variable".

        Returns
        -------
        dict of str to ndarray
            {"time": the points, s, "comp.var": samples} for ``record``, each in the numpy dtype of its FMI type
            (float64, float32, int8 ... uint64, bool; object for strings).

        Raises
        ------
        ValueError
            If ``t_final`` is not a multiple of ``dt`` or a ``record`` entry is not an output of a component.
        """
        steps = n_steps(t_final, dt)
        where = [(_endpoint(r), r) for r in record]
        by_name = {c.name: c for c in self.components}
        out = {"time": self.t0 + np.arange(steps + 1) * dt}
        for (comp, var), r in where:
            if comp not in by_name or var not in by_name[comp].output_names:
                raise ValueError(f"record: {r!r} is not an output of a component ({list(by_name)})")
            ftype = signal_types(by_name[comp], "output")[by_name[comp].output_names.index(var)]
            out[r] = np.empty(steps + 1, dtype=ftype.dtype)
        for i in range(steps + 1):
            self.exchange()
            for (comp, var), r in where:
                out[r][i] = self.values[comp][by_name[comp].output_names.index(var)]
            if i < steps:
                self.advance(dt)
        return out

    def close(self) -> None:
        """Close every component."""
        for c in self.components:
            c.close()

    def __enter__(self) -> System:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
