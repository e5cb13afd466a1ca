""":func:`cosimulate`: a controller and a plant, each a Python law/plant or an FMU, any mix, co-simulated from a
plant state on the Python master (:class:`~nonholo_ctrl.cosim.system.System`, whose module states the schedule:
counted time, the Gauss-Seidel and Jacobi orders, the typed signals) or on the C master
(:mod:`nonholo_ctrl.native.master`, the same schedule in C for systems of FMU instances), and recorded as a
:class:`~nonholo_ctrl.result.SimulationResult`.

Every FMU instance is freed and every unzip directory the master made is removed on every exit path.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping, Sequence
from contextlib import ExitStack
from pathlib import Path

import numpy as np
import numpy.typing as npt

from nonholo_ctrl._validation import as_finite_array, positive
from nonholo_ctrl.cosim.components import Fmu, FmuComponent, LawComponent, NoiseComponent, PlantComponent
from nonholo_ctrl.cosim.system import ORDERS, System, n_steps, periods_in_steps, signal_types
from nonholo_ctrl.loop import MAX_STEPS
from nonholo_ctrl.native import master as native_master
from nonholo_ctrl.protocol import Component, Controller, HasReference, Plant
from nonholo_ctrl.result import SimulationResult

logger = logging.getLogger(__name__)


def _is_fmu(obj) -> bool:
    return isinstance(obj, (str, Path, Fmu))


def all_fmus(parts: Sequence[object]) -> bool:
    """Whether every part of a system is an FMU (a ``.fmu`` path or an opened
    :class:`~nonholo_ctrl.cosim.components.Fmu`): a system no Python component takes part in, which a master outside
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
        :class:`~nonholo_ctrl.cosim.components.Fmu`).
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
        FMUs given as paths only (an :class:`~nonholo_ctrl.cosim.components.Fmu` carries its own).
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
