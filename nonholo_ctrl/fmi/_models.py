"""Per-model FMU descriptions: variables, C source and the structural constants written into config.h.

A description is built from a law or plant instance (the registry's ``build``) and its spec (:mod:`._spec`):
inputs and outputs carry the registry's signal names and units, a law's goal becomes the tunable parameters
goal_x, goal_y, goal_theta, numeric tunable parameters keep their names (vectors as ``name[i]``), structural ones
become constants (fixed at export), a plant's initial state the fixed parameters ``<state>_start``, and a law's
controller state (its ``state_names``) local variables, advanced by doStep.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from nonholo_ctrl.fmi import _codegen, _spec
from nonholo_ctrl.fmi._variables import CONSTANT, FIXED, INDEPENDENT, INPUT, LOCAL, OUTPUT, TUNABLE, Variable, expand

#: |goal_x|, |goal_y| (m) and |goal_theta| (rad) of a law FMU: beyond, the goal-frame terms of (4.2) lose every
#: digit of the vehicle's offset (and overflow towards 1e308); the XML's min/max, refused by the FMU
GOAL_LIMIT = 1e6


@dataclass
class FmuModel:
    """What the exporter needs: identifier, variables (index = value reference), C files, config.h extras."""

    name: str
    is_law: bool
    variables: list[Variable]
    sources: tuple[str, ...]  # model C files under fmu/models
    defines: list[str] = field(default_factory=list)  # extra lines of config.h (structural constants)
    generated: dict[str, str] = field(default_factory=dict)  # extra source files written at export: name -> text
    description: str = ""
    #: tunable parameters a law's outputs never read at initialization (not listed as initial dependencies)
    init_free: tuple[str, ...] = ()
    #: output -> tunable parameters that output never reads (its formula does not contain them)
    unread: dict[str, tuple[str, ...]] = field(default_factory=dict)

    def names(self, kind: int) -> list[str]:
        """Names of the variables of one kind."""
        return [v.name for v in self.variables if v.kind == kind]

    def output_dependencies(self, output: str) -> list[str]:
        """The knowns ``output`` depends on at a communication point: a law's every input (direct feedthrough),
        none for a plant (its outputs are its state, advanced by doStep)."""
        return self.names(INPUT) if self.is_law else []

    def initial_dependencies(self, output: str) -> list[str]:
        """The knowns ``output`` depends on in initialization mode: a law's inputs and the tunable parameters its
        output function reads at the start (all but ``init_free`` and the output's ``unread``); a plant's output
        ``s`` on ``s_start``."""
        if not self.is_law:
            return [f"{output}_start"] if f"{output}_start" in self.names(FIXED) else []
        skip = set(self.init_free) | set(self.unread.get(output, ()))
        return self.names(INPUT) + [n for n in self.names(TUNABLE) if n not in skip]


def _c_array(name: str, values, fmt: str = "%.17g", ctype: str = "double") -> str:
    flat = np.asarray(values, dtype=float).reshape(-1)
    body = ", ".join(fmt % v for v in flat) if flat.size else "0"
    return f"static const {ctype} {name}[{max(flat.size, 1)}] = {{{body}}};"


def _signals(names, kind: int, desc: str) -> list[Variable]:
    start = 0.0 if kind == INPUT else None
    return [Variable(n, kind, start, _spec.signal(n).unit, f"{desc}: {_spec.signal(n).description}") for n in names]


def _numeric(value) -> bool:
    try:
        np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        return False
    return value is not None


def _tunables(spec: _spec.Spec, obj, source=None) -> list[Variable]:
    """Numeric tunable parameters as FMU parameters, their values read from ``source`` (e.g. the trailer law's
    inner chained law) where it has them, else from the instance."""
    out: list[Variable] = []
    for p in spec.params.values():
        holder = source if source is not None and hasattr(source, p.name) else obj
        value = getattr(holder, p.name, None)
        if p.kind == _spec.TUNABLE and p.name != "goal" and _numeric(value):
            out += expand(p.name, value, TUNABLE, p.unit, p.description, p.bounds)
    return out


def _law_base(spec: _spec.Spec, obj, extra: list[Variable], source=None) -> list[Variable]:
    time = Variable("time", INDEPENDENT, None, "s", "simulation time")
    ins = _signals(spec.inputs(obj), INPUT, "measured")
    outs = _signals(spec.outputs(obj), OUTPUT, "commanded, held over the next step")
    goal = []
    if spec.has_goal:
        for label, value, unit in zip(("goal_x", "goal_y", "goal_theta"), obj.goal, ("m", "m", "rad"), strict=True):
            goal.append(Variable(label, TUNABLE, float(value), unit, "goal configuration (4.2)", -GOAL_LIMIT,
                                 GOAL_LIMIT))
    locals_ = [Variable(n, LOCAL, None, _spec.signal(n).unit, _spec.signal(n).description) for n in spec.states(obj)]
    return [time, *ins, *outs, *goal, *_tunables(spec, obj, source), *extra, *locals_]


def _plant_base(spec: _spec.Spec, obj, consts: list[Variable]) -> list[Variable]:
    time = Variable("time", INDEPENDENT, None, "s", "simulation time")
    ins = _signals(spec.inputs(obj), INPUT, "applied input, held over the step")
    out_names = spec.outputs(obj)
    outs = _signals(out_names, OUTPUT, "state")
    extra = [Variable(s, LOCAL, None, _spec.signal(s).unit, _spec.signal(s).description)
             for s in spec.states(obj) if s not in out_names]
    starts = [Variable(f"{s}_start", FIXED, 0.0, _spec.signal(s).unit, f"initial {s}") for s in spec.states(obj)]
    return [time, *ins, *outs, *extra, *starts, *_tunables(spec, obj), *consts]


def _terminal(spec: _spec.Spec, obj) -> tuple[list[Variable], list[str]]:
    """The structural terminal tolerance as a constant and its compile-time switches (the flag is a local)."""
    p = spec.params["terminal_tolerance"]
    tol = float(obj.terminal_tolerance)
    return ([Variable(p.name, CONSTANT, tol, p.unit, f"{p.description} (structural)")],
            [f"#define HAS_TERMINAL {int(tol > 0.0)}", f"#define TERMINAL_TOL {tol!r}"])


def circle(obj) -> FmuModel:
    """(3.22)-(3.23) / (4.10)-(4.11), with the terminal mode of the registry's law."""
    consts, defines = _terminal(_spec.LAWS["circle"], obj)
    return FmuModel("circle", True, _law_base(_spec.LAWS["circle"], obj, consts), ("circle.c",), defines=defines,
                    description="circle-based posture stabiliser (4.10)-(4.11) of Sordalen (1993)",
                    init_free=("terminal_exit_time",),  # read only to leave the terminal mode, off at the start
                    unread={"v": ("k",)})  # v = -gamma b1 a (4.10), 0 once reached


def polar(obj) -> FmuModel:
    """The polar-coordinate law; the text parameter ``reverse`` is compiled in (a constant of the FMU)."""
    reflect = 1.0 if obj.reverse == "reflect" else 0.0
    consts = [Variable("reverse_reflect", CONSTANT, reflect, "", "reverse branch: 0 flip, 1 reflect (fixed)")]
    return FmuModel("polar", True, _law_base(_spec.LAWS["polar"], obj, consts), ("polar.c",),
                    defines=[f"#define REVERSE_REFLECT {int(reflect)}"],
                    description="polar-coordinate posture law (Astolfi 1996)",
                    unread={"v": ("goal_theta", "k_alpha", "k_beta"), "omega": ("k_rho",)})  # v = +-k_rho rho


def pomet(obj) -> FmuModel:
    """Pomet's time-varying law of section 3.4.5 in the goal frame."""
    return FmuModel("pomet", True, _law_base(_spec.LAWS["pomet"], obj, []), ("pomet.c",),
                    description="time-varying law of Pomet et al. (1992), section 3.4.5",
                    unread={"v": ("a", "lam")})  # u1 = -y sin(theta) - x cos(theta)


def unicycle(obj) -> FmuModel:
    """The cart (3.1) with wheel gains, exact hold."""
    return FmuModel("unicycle", False, _plant_base(_spec.PLANTS["unicycle"], obj, []), ("unicycle.c",),
                    description="kinematic cart (3.1), exact zero-order-hold step")


def _finite(x: float) -> float:
    return 1e308 if np.isinf(x) else float(x)  # the last point's tolerance (never used: it is the goal)


def path_follower(obj) -> FmuModel:
    """Section 4.3: points, speeds, tolerances and dwell are structural; the per-point tables go to config.h."""
    params = _spec.LAWS["path_follower"].params
    consts, terminal = _terminal(_spec.LAWS["path_follower"], obj)
    for name in ("points", "speeds", "tolerances", "dwell"):
        p = params[name]
        consts += expand(name, getattr(obj, name), CONSTANT, p.unit, f"{p.description} (structural)")
    defines = [f"#define PF_N {obj.n_points}", _c_array("PF_POINTS", obj.points),
               _c_array("PF_KIND", obj._kind, "%d", "int"), _c_array("PF_EPS", [_finite(e) for e in obj._eps]),
               _c_array("PF_VA", obj._va), _c_array("PF_VB", obj._vb), _c_array("PF_D", obj._d),
               _c_array("PF_DWELL", obj._dwell), _c_array("PF_TAUF", obj._tauf),
               f"#define PF_V_LAST {float(obj.speeds[-1])!r}", f"#define PF_D_LAST {float(obj.arc_lengths[-1])!r}",
               *terminal]
    return FmuModel("path_follower", True, _law_base(_spec.LAWS["path_follower"], obj, consts),
                    ("path_follower.c",), defines=defines,
                    description="path follower with stops and reversals, section 4.3 of Sordalen (1993)",
                    # at the start no correction runs (hold_time) and the terminal mode is off (its exit time)
                    init_free=("hold_time", "terminal_exit_time"))


def _f_parts(chained) -> tuple[list[str], str]:
    """config.h lines and generated C for the law's f: none for (6.12); for an f given as an expression in t its
    program (chained_f), beta and the period it was checked with (fixed at export)."""
    if chained.default_f:
        return [], ""
    if chained.f_program is None:
        raise ValueError("f given as Python callables cannot be exported: give f as an expression in t "
                         "(e.g. f=\"sin(t/2)**4\"), which the FMU evaluates as compiled C")
    defines = ["#define NH_CUSTOM_F 1", f"#define NH_BETA {chained.beta!r}", f"#define NH_F_PERIOD {chained.period!r}"]
    return defines, _codegen.chained_f_c(chained)


def _period_free(chained) -> tuple[str, ...]:
    """With a custom f the period is fixed at export (only f's own program is evaluated): no output reads it."""
    return () if chained.default_f else ("period",)


def _f_text(chained) -> str:
    return "" if chained.default_f else f", f = {chained.f_expr}"


def chained(obj) -> FmuModel:
    """(6.32)-(6.33) for dimension n: Gamma~ (and a custom f) generated with sympy's C printer."""
    f_defines, f_code = _f_parts(obj)
    consts = [Variable("n", CONSTANT, float(obj.n), "", "chained dimension (structural)")]
    variables = _law_base(_spec.LAWS["chained"], obj, consts)
    lambdas = tuple(v.name for v in variables if v.name.startswith("lambdas["))
    return FmuModel("chained", True, variables, ("chained.c",),
                    defines=[f"#define CHAINED_N {obj.n}", *f_defines],
                    generated={"generated.h": _codegen.chained_gamma_c(obj.n) + f_code},
                    description=f"chained-form stabiliser (6.32)-(6.33), n = {obj.n}{_f_text(obj)}",
                    init_free=_period_free(obj), unread={"u1": lambdas})  # u1 = k f(t) (6.32)


def trailer(obj) -> FmuModel:
    """Car with n trailers: goal frame, generated chained form, chained law in dimension n + 3, G^-1."""
    f_defines, f_code = _f_parts(obj.chained)
    p = _spec.LAWS["trailer"].params["lengths"]
    consts = expand("lengths", obj.lengths, CONSTANT, p.unit, f"{p.description} (structural)")
    base = _law_base(_spec.LAWS["trailer"], obj, consts, source=obj.chained)
    gen = _codegen.chained_gamma_c(obj.n + 3) + f_code + _codegen.trailer_c(obj.n)
    return FmuModel("trailer", True, base, ("trailer.c",), defines=f_defines, generated={"generated.h": gen},
                    description=f"parking a car with {obj.n} trailer(s): Theorem 5.1 + (6.32)-(6.33)"
                                f"{_f_text(obj.chained)}", init_free=_period_free(obj.chained))


def teel_murray_walsh(obj) -> FmuModel:
    """(6.86)-(6.87), chained dimension 4."""
    return FmuModel("teel_murray_walsh", True, _law_base(_spec.LAWS["teel_murray_walsh"], obj, []),
                    ("teel_murray_walsh.c",), description="Teel-Murray-Walsh law (6.86)-(6.87)",
                    unread={"u1": ("c1", "c2")})  # (6.86): u1 reads eps only


def dynamic_unicycle(obj) -> FmuModel:
    """Section 3.4.4 with RK4 substeps."""
    consts = [Variable("substeps", CONSTANT, float(obj.substeps), "", "RK4 pieces per step (structural)")]
    return FmuModel("dynamic_unicycle", False, _plant_base(_spec.PLANTS["dynamic_unicycle"], obj, consts),
                    ("dynamic_unicycle.c",), defines=[f"#define SUBSTEPS {obj.substeps}"],
                    description="torque-input cart with velocity loop (3.46)-(3.47), RK4")


def car_trailers(obj) -> FmuModel:
    """Model (5.1) with RK4 substeps."""
    p = _spec.PLANTS["car_trailers"].params["lengths"]
    consts = [*expand("lengths", obj.lengths, CONSTANT, p.unit, f"{p.description} (structural)"),
              Variable("substeps", CONSTANT, float(obj.substeps), "", "RK4 pieces per step (structural)")]
    return FmuModel("car_trailers", False, _plant_base(_spec.PLANTS["car_trailers"], obj, consts),
                    ("car_trailers.c",), defines=[f"#define TRAILER_N {obj.n}", f"#define SUBSTEPS {obj.substeps}"],
                    description=f"car with {obj.n} trailer(s), model (5.1), RK4")


def chained_system(obj) -> FmuModel:
    """(6.10) with the exact hold step."""
    consts = [Variable("n", CONSTANT, float(obj.n), "", "chained dimension (structural)")]
    return FmuModel("chained_system", False, _plant_base(_spec.PLANTS["chained_system"], obj, consts),
                    ("chained_system.c",), defines=[f"#define CHAINED_N {obj.n}"],
                    description=f"chained system (6.10), n = {obj.n}, exact hold")


LAW_MODELS: dict[str, Callable[[object], FmuModel]] = {
    "circle": circle, "polar": polar, "pomet": pomet, "path_follower": path_follower, "chained": chained,
    "trailer": trailer, "teel_murray_walsh": teel_murray_walsh}
PLANT_MODELS: dict[str, Callable[[object], FmuModel]] = {
    "unicycle": unicycle, "dynamic_unicycle": dynamic_unicycle, "car_trailers": car_trailers,
    "chained_system": chained_system}


def describe(name: str, **params) -> tuple[FmuModel, object]:
    """The FMU description and the Python instance of law or plant ``name`` with ``params``."""
    if name in LAW_MODELS:
        spec, make = _spec.LAWS[name], LAW_MODELS[name]
    elif name in PLANT_MODELS:
        spec, make = _spec.PLANTS[name], PLANT_MODELS[name]
    else:
        known = sorted(LAW_MODELS) + sorted(PLANT_MODELS)
        raise ValueError(f"no FMU for {name!r}; available: {', '.join(known)}")
    obj = spec.build(**params)
    return make(obj), obj
