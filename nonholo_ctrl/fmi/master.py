"""A fixed-step co-simulation master: :class:`System` (any number of components) and :func:`cosimulate` (a
controller and a plant, each a Python law/plant or an FMU, any mix).

Time is counted: communication point i is t_i = t0 + i dt. A component with period m dt (m an integer) takes its
inputs and steps only at the points i with i % m == 0, with h = m dt; between them its outputs are held (the
master reads a component's outputs only at its own points). Two orders:

- ``"gauss-seidel"``: at each point the active components take their inputs in the listed order, each from the
  outputs its sources have at that moment, and their outputs are read right after (so a direct-feedthrough
  component passes on the value for its new inputs); then every active component steps and its outputs at the
  new point are read. For :func:`cosimulate` the order is plant outputs at t_i -> controller (measures them,
  outputs u_i) -> plant doStep with u_i held over [t_i, t_i+1): the schedule of
  :class:`~nonholo_ctrl.loop.ClosedLoop` and ``simulate``.
- ``"jacobi"``: initial values are propagated once at t0 as in a Gauss-Seidel pass (so u0 = law(q0)); then
  every active component steps from its inputs, all outputs are read at the new point and only then passed on,
  so during step i each component sees the others' outputs of the communication point t_i read before its
  inputs changed (a law FMU's output after its step with the old measurement). This is libcosim's fixed-step
  master (``tests/test_fmi_checks.py::test_libcosim_coupled_loop_is_jacobi``).

Signals keep their FMI types (:data:`~nonholo_ctrl.fmi.components.TYPES`; Python components' signals are
Float64): a connection is accepted when every value of the output is a value of the input
(:func:`~nonholo_ctrl.fmi.components.converts`: the same type, or a widening such as Integer -> Real, Int16 ->
Float32, UInt8 -> Int16, Float32 -> Float64) and refused in one line naming both ends otherwise. Every output is
checked when it is read: a NaN or an infinity raises :class:`FloatingPointError` naming the component (FMU file)
and variable that produced it and the time, before any component receives it.

Every FMU instance is freed and every unzip directory the master made is removed on every exit path.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping, Sequence
from contextlib import ExitStack
from pathlib import Path

import numpy as np
import numpy.typing as npt

from nonholo_ctrl._validation import as_finite_array, positive
from nonholo_ctrl.fmi.components import Fmu, FmuComponent, LawComponent, NoiseComponent, PlantComponent, converts
from nonholo_ctrl.protocol import Component, Controller, HasReference, Plant, SignalType, missing_members
from nonholo_ctrl.simulate import MAX_STEPS, SimulationResult

logger = logging.getLogger(__name__)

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
        One :class:`~nonholo_ctrl.fmi.components.FmiType` per signal, in order.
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
        The components (FMU instances, :class:`~nonholo_ctrl.fmi.components.LawComponent`,
        :class:`~nonholo_ctrl.fmi.components.PlantComponent`, ...) with unique names, in the Gauss-Seidel order.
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


def _is_fmu(obj) -> bool:
    return isinstance(obj, (str, Path, Fmu))


def all_fmus(parts: Sequence[object]) -> bool:
    """Whether every part of a system is an FMU (a ``.fmu`` path or an opened
    :class:`~nonholo_ctrl.fmi.components.Fmu`): a system no Python component takes part in, which a master outside
    Python can step. :func:`cosimulate` recognises such a system here, first.

    Parameters
    ----------
    parts : sequence
        The controller, the plant (any other parts): laws, plants, FMU paths or :class:`Fmu` objects.

    Returns
    -------
    bool
        True if every part is an FMU.
    """
    return all(_is_fmu(p) for p in parts)


def _component(obj, name: str, stack: ExitStack, connections, *, plant: bool, method: str):
    if _is_fmu(obj):
        fmu = obj if isinstance(obj, Fmu) else stack.enter_context(Fmu(obj, connections, partial=True))
        comp = fmu.instantiate(name)
        stack.callback(comp.close)
        return comp, fmu
    if plant:
        if not isinstance(obj, Plant):
            raise TypeError(f"plant must be a Plant (nonholo_ctrl.protocol) or an FMU path, got {type(obj).__name__}")
        return PlantComponent(obj, name, method), None
    if not isinstance(obj, Controller):
        raise TypeError(f"controller must be a Controller (nonholo_ctrl.protocol) or an FMU path, got "
                        f"{type(obj).__name__}")
    return LawComponent(obj, name), None


def cosimulate(controller: Controller | str | Path | Fmu, plant: Plant | str | Path | Fmu, q0: npt.ArrayLike,
               t_final: float, dt: float, *, controller_period: float | None = None,
               order: str = "gauss-seidel", noise: npt.ArrayLike | None = None, seed: int | None = None,
               connections: Mapping[str, str] | None = None, method: str = "exact",
               max_steps: int = MAX_STEPS, backend: str = "auto") -> SimulationResult:
    """Co-simulate ``controller`` against ``plant`` from the plant state ``q0`` over [0, t_final] with the base
    step ``dt`` (t_final a multiple of dt).

    ``controller`` and ``plant`` are each a Python law / plant or an FMU, any mix. Signals connect by name (the
    registry's names). An FMU plant's initial state is set on its parameters ``<state>_start`` (in value-reference
    order). ``states`` of the result are the plant's outputs at every point (an FMU plant's hidden states are not
    recorded); ``controller_states`` the controller's state (a law FMU's discrete locals) when the sample arrived.
    Integer, Boolean and String signals connect by the rules of :class:`System`; ``states``, ``inputs`` and
    ``measurements`` are float arrays when every value is a float exactly (integers up to 32 bits, booleans as
    0 / 1), object arrays otherwise (strings, 64-bit integers).

    Parameters
    ----------
    controller : Controller or str or Path or Fmu
        A Python law (:class:`~nonholo_ctrl.protocol.Controller`) or an FMU (a ``.fmu`` path or an opened
        :class:`~nonholo_ctrl.fmi.components.Fmu`).
    plant : Plant or str or Path or Fmu
        A Python plant (:class:`~nonholo_ctrl.protocol.Plant`) or an FMU, as ``controller``.
    q0 : array_like, shape (n,)
        Initial plant state, one value per start parameter, e.g. (x, y, theta) in (m, m, rad) for the cart.
    t_final : float
        End of the run, s; > 0 and a multiple of ``dt`` (within 1e-9 dt).
    dt : float
        Base communication step, s; > 0.
    controller_period : float, optional
        Sampling period of the controller, s: a multiple of ``dt``; its output is held in between. None (the
        default): ``dt``.
    order : {"gauss-seidel", "jacobi"}, default "gauss-seidel"
        The master's order (see the module docstring).
    noise : float or array_like, optional
        Standard deviation(s) of the seeded Gaussian measurement noise of ``simulate``, in the units of the
        measurements; None (the default) for none.
    seed : int, optional
        Seed of the measurement noise.
    connections : mapping of str to str, optional
        Renames a third-party FMU's variables to the registry's names ({"pos_x": "x", "yaw": "theta", ...}); for
        FMUs given as paths only (an :class:`~nonholo_ctrl.fmi.components.Fmu` carries its own).
    method : {"exact", "euler", "rk4"}, default "exact"
        Integration of a Python plant (as in ``simulate``).
    max_steps : int, default MAX_STEPS
        The most base steps accepted (1,000,000).
    backend : {"auto", "python", "c"}, default "auto"
        The master: "python" this module's; "c" the C master (:mod:`nonholo_ctrl.native.master`: the same schedule,
        start-up and recording, equal results bit for bit) for a controller and a plant that are both FMUs, else a
        one-line error; "auto" the C master where both are FMUs and a C compiler exists, else Python (logged).

    Returns
    -------
    SimulationResult
        The recorded samples at every communication point; ``info`` holds ``order``, ``controller_period`` (s),
        ``method`` and ``backend`` ("python" or "c": the master that ran).

    Raises
    ------
    ValueError
        On an invalid argument (naming it): an unknown ``order``, ``t_final`` or ``controller_period`` not a
        multiple of ``dt``, too many steps, a ``q0`` of the wrong shape, a signal one side needs and the other does
        not provide, a ``connections`` key no FMU given as a path has, or a fixed-step FMU asked to step otherwise.
    TypeError
        If ``controller`` / ``plant`` is neither a law / plant nor an FMU, or a connection would change values.
    RuntimeError
        If an FMU reports an Error (naming the FMU, the time and its message).
    FloatingPointError
        If a component outputs a NaN or an infinity (naming its producer, variable and time).
    """
    if all_fmus((controller, plant)):
        logger.debug("cosimulate: an all-FMU system (%s, %s), stepped by the Python master", controller, plant)
    if order not in ORDERS:
        raise ValueError(f"order must be one of {ORDERS}, got {order!r}")
    dt = positive(dt, "dt")
    steps = n_steps(t_final, dt, max_steps)
    m = periods_in_steps(controller_period, dt, "controller_period")
    with ExitStack() as stack:
        law, law_fmu = _component(controller, "controller", stack, connections, plant=False, method=method)
        cart, cart_fmu = _component(plant, "plant", stack, connections, plant=True, method=method)
        renamed = [f for obj, f in ((controller, law_fmu), (plant, cart_fmu))
                   if f is not None and not isinstance(obj, Fmu)]
        unknown = [k for k in (connections or {}) if all(k in f.unmatched for f in renamed)]
        if unknown:
            have = sorted({v.name for f in renamed for v in f.md.modelVariables})
            raise ValueError(f"connections: no FMU given as a path has the variables {unknown} (theirs: {have})")
        for comp, fmu, k in ((law, law_fmu, m), (cart, cart_fmu, 1)):
            if fmu is not None and fmu.fixed_step and fmu.dt is not None and abs(fmu.dt - k * dt) > 1e-9 * dt:
                raise ValueError(f"FMU {fmu.path.name} steps only with its step size {fmu.dt!r}, but {comp.name} "
                                 f"communicates every {k * dt!r} s")
        for name in law.input_names:
            if name not in cart.output_names:
                raise ValueError(f"the controller measures {name!r}, which the plant does not output "
                                 f"({list(cart.output_names)}); pass connections= to rename")
        for name in cart.input_names:
            if name not in law.output_names:
                raise ValueError(f"the plant takes {name!r}, which the controller does not output "
                                 f"({list(law.output_names)}); pass connections= to rename")
        starts = cart_fmu.starts if cart_fmu is not None else tuple(f"{s}_start" for s in cart.state_names)
        q0 = as_finite_array(q0, "q0")
        if q0.shape != (len(starts),):
            raise ValueError(f"q0 must have shape ({len(starts)},) for the plant's start parameters {list(starts)} "
                             f"(<state>_start; pass connections= to rename), got {q0.shape}")
        components, links = [law, cart], {}
        measured = "plant"
        if noise is not None:
            components.insert(0, NoiseComponent(law.input_names, noise, seed, "noise", dt * m))
            links.update({f"noise.{n}": f"plant.{n}" for n in law.input_names})
            measured = "noise"
        links.update({f"controller.{n}": f"{measured}.{n}" for n in law.input_names})
        links.update({f"plant.{n}": f"controller.{n}" for n in cart.input_names})
        system = System(components, links, {"controller": m, "noise": m})
        from nonholo_ctrl.native import master as native_master  # (it imports this module)

        native = native_master.select(backend, system, float_columns=True)
        system.initialize(0.0, {"plant": dict(zip(starts, q0, strict=True))}, order)
        info = {"order": order, "controller_period": m * dt, "method": method, "backend": "c" if native else "python"}
        if native:
            return _result(*native_master.record_loop(system, law, cart, steps, dt), cart, controller, dt, info)
        return _record(system, law, cart, controller, steps, dt, info)


def _column_dtype(types) -> type:
    """float64 when every value of ``types`` is a float64 exactly (floats, booleans, integers up to 32 bits), else
    object (Int64, UInt64, String)."""
    return float if all(t.kind in ("float", "bool") or (t.kind == "int" and t.bits <= 32) for t in types) else object


def _record(system: System, law: LawComponent | FmuComponent, cart: Component, controller, steps: int, dt: float,
            info: dict) -> SimulationResult:
    states: np.ndarray = np.empty((steps + 1, len(cart.output_names)),
                                  dtype=_column_dtype(signal_types(cart, "output")))
    inputs: np.ndarray = np.empty((steps + 1, len(cart.input_names)), dtype=_column_dtype(signal_types(cart, "input")))
    meas: np.ndarray = np.empty((steps + 1, len(law.input_names)), dtype=_column_dtype(signal_types(law, "input")))
    first = law.controller_state()
    cstates = np.empty((steps + 1, first.size))
    exchange, advance, controller_state = system.exchange, system.advance, law.controller_state
    values, applied = system.values, system.applied
    for i in range(steps + 1):
        exchange()
        states[i] = values["plant"]
        inputs[i] = applied["plant"]
        meas[i] = applied["controller"]
        cstates[i] = controller_state()
        if i < steps:
            advance(dt)
    return _result(states, inputs, meas, cstates, cart, controller, dt, info)


def _result(states: np.ndarray, inputs: np.ndarray, meas: np.ndarray, cstates: np.ndarray, cart, controller,
            dt: float, info: dict) -> SimulationResult:
    """The result of a recorded run (the references of a cart law added)."""
    steps = len(states) - 1
    time = np.arange(steps + 1) * dt
    refs = None
    if tuple(cart.output_names[:3]) == ("x", "y", "theta"):
        refs = np.zeros((steps + 1, 3))
        if isinstance(controller, HasReference):
            refs[:] = controller.reference(cstates)
    return SimulationResult(time, states, inputs, meas, cstates, refs, dt, info)
