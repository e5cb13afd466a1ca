"""Per-model FMU descriptions: variables, C source and the structural constants written into config.h.

A description is built from a law or plant instance (the registry's ``build``) and its spec (:mod:`._spec`):
inputs and outputs carry the spec's signal names, a law's goal becomes the tunable parameters goal_x, goal_y,
goal_theta, tunable parameters keep their names, structural ones become constants (fixed at export), a plant's
initial state the fixed parameters ``<state>_start``, and a law's controller state ``xc`` local variables.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from nonholo_ctrl.fmi import _codegen, _spec
from nonholo_ctrl.fmi._variables import CONSTANT, FIXED, INDEPENDENT, INPUT, LOCAL, OUTPUT, TUNABLE, Variable, expand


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

    def names(self, kind: int) -> list[str]:
        """Names of the variables of one kind."""
        return [v.name for v in self.variables if v.kind == kind]


def _c_array(name: str, values, fmt: str = "%.17g", ctype: str = "double") -> str:
    flat = np.asarray(values, dtype=float).reshape(-1)
    body = ", ".join(fmt % v for v in flat) if flat.size else "0"
    return f"static const {ctype} {name}[{max(flat.size, 1)}] = {{{body}}};"


def _signals(names, units, kind: int, desc: str) -> list[Variable]:
    start = 0.0 if kind == INPUT else None
    return [Variable(n, kind, start, u, desc) for n, u in zip(names, units, strict=True)]


def _tunables(spec: _spec.Spec, obj, skip=()) -> list[Variable]:
    out: list[Variable] = []
    for p in spec.params.values():
        if p.kind == _spec.TUNABLE and p.name not in skip and p.name != "goal":
            out += expand(p.name, getattr(obj, p.name), TUNABLE, p.unit, p.description)
    return out


def _law_base(spec: _spec.Spec, obj, locals_: list[Variable], skip=()) -> list[Variable]:
    time = Variable("time", INDEPENDENT, None, "s", "simulation time")
    ins = _signals(spec.inputs(obj), spec.units_in(obj), INPUT, "measured")
    outs = _signals(spec.outputs(obj), spec.units_out(obj), OUTPUT, "commanded, held over the next step")
    goal = []
    if spec.has_goal:
        for label, value, unit in zip(("goal_x", "goal_y", "goal_theta"), obj.goal, ("m", "m", "rad"), strict=True):
            goal.append(Variable(label, TUNABLE, float(value), unit, "goal configuration (4.2)"))
    return [time, *ins, *outs, *goal, *_tunables(spec, obj, skip), *locals_]


def _plant_base(spec: _spec.Spec, obj, consts: list[Variable]) -> list[Variable]:
    time = Variable("time", INDEPENDENT, None, "s", "simulation time")
    ins = _signals(spec.inputs(obj), spec.units_in(obj), INPUT, "applied input, held over the step")
    out_names = spec.outputs(obj)
    outs = _signals(out_names, spec.units_out(obj), OUTPUT, "state")
    units = dict(zip(out_names, spec.units_out(obj), strict=True)) | _spec.STATE_UNITS
    extra = [Variable(s, LOCAL, None, units.get(s, ""), "state") for s in spec.states(obj) if s not in out_names]
    starts = [Variable(f"{s}_start", FIXED, 0.0, units.get(s, ""), f"initial {s}") for s in spec.states(obj)]
    return [time, *ins, *outs, *extra, *starts, *_tunables(spec, obj), *consts]


def circle(obj) -> FmuModel:
    """(3.22)-(3.23) / (4.10)-(4.11)."""
    return FmuModel("circle", True, _law_base(_spec.LAWS["circle"], obj, []), ("circle.c",),
                    description="circle-based posture stabiliser (4.10)-(4.11) of Sordalen (1993)")


def polar(obj) -> FmuModel:
    """The polar-coordinate law; ``reverse`` is structural (a compile-time switch)."""
    reflect = 1.0 if obj.reverse == "reflect" else 0.0
    consts = [Variable("reverse_reflect", CONSTANT, reflect, "", "reverse branch: 0 flip, 1 reflect (structural)")]
    return FmuModel("polar", True, _law_base(_spec.LAWS["polar"], obj, consts), ("polar.c",),
                    defines=[f"#define REVERSE_REFLECT {int(reflect)}"],
                    description="polar-coordinate posture law (Astolfi 1996)")


def pomet(obj) -> FmuModel:
    """Pomet's time-varying law of section 3.4.5."""
    return FmuModel("pomet", True, _law_base(_spec.LAWS["pomet"], obj, []), ("pomet.c",),
                    description="time-varying law of Pomet et al. (1992), section 3.4.5")


def unicycle(obj) -> FmuModel:
    """The cart (3.1) with wheel gains, exact hold."""
    return FmuModel("unicycle", False, _plant_base(_spec.PLANTS["unicycle"], obj, []), ("unicycle.c",),
                    description="kinematic cart (3.1), exact zero-order-hold step")


def _inf(x: float) -> float:
    return 1e308 if np.isinf(x) else float(x)  # the last point's tolerance (never used: it is the goal)


def path_follower(obj) -> FmuModel:
    """Section 4.3: points, speeds, tolerances and dwell are structural; the per-point tables go to config.h."""
    n = obj.n_points
    consts = [*expand("points", obj.points, CONSTANT, "", "points p_1..p_n (x, y, theta), structural"),
              *expand("speeds", obj.speeds, CONSTANT, "m/s", "speeds v_1..v_(n-1), structural"),
              *expand("tolerances", obj.tolerances, CONSTANT, "m", "tolerances eps_1..eps_(n-1), structural"),
              *expand("dwell", obj.dwell, CONSTANT, "s", "dwell times at zero-speed points, structural")]
    names = ("index", "t_switch", "t_start", "t_correction", "a_correction")
    units = ("", "s", "s", "s", "m")
    descs = ("index I of the point of attraction (0-based)", "time t^I of the last switch",
             "start time t_0 of (4.18)", "start time of the running stop correction",
             "arc length of the running stop correction (0: none)")
    locals_ = [Variable(nm, LOCAL, None, u, d) for nm, u, d in zip(names, units, descs, strict=True)]
    defines = [f"#define PF_N {n}", _c_array("PF_POINTS", obj.points),
               _c_array("PF_KIND", obj._kind, "%d", "int"), _c_array("PF_EPS", [_inf(e) for e in obj._eps]),
               _c_array("PF_VA", obj._va), _c_array("PF_VB", obj._vb), _c_array("PF_D", obj._d),
               _c_array("PF_DWELL", obj._dwell), _c_array("PF_TAUF", obj._tauf),
               f"#define PF_V_LAST {float(obj.speeds[-1])!r}", f"#define PF_D_LAST {float(obj.arc_lengths[-1])!r}"]
    return FmuModel("path_follower", True, _law_base(_spec.LAWS["path_follower"], obj, [*consts, *locals_]),
                    ("path_follower.c",), defines=defines,
                    description="path follower with stops and reversals, section 4.3 of Sordalen (1993)")


def _chained_parts(chained, n: int) -> tuple[list[Variable], list[Variable], list[str], dict[str, str]]:
    if not chained.default_f:
        raise ValueError("the FMU supports the default f of (6.12) only (f=None)")
    tun = [*expand("lambdas", chained.lambdas, TUNABLE, "1/s", "lambda_2..lambda_n of (6.17)"),
           Variable("K", TUNABLE, chained.K, "", "saturation K of (6.57)"),
           Variable("kappa", TUNABLE, chained.kappa, "", "kappa of (6.57)")]
    consts = [Variable("n", CONSTANT, float(n), "", "chained dimension (structural)"),
              Variable("period", CONSTANT, chained.period, "s", "period T of f (6.12), structural"),
              Variable("norm", CONSTANT, float(chained.norm), "", "norm of (6.58), structural"),
              Variable("k", LOCAL, None, "", "latched switching parameter k of (6.57)"),
              Variable("t_next", LOCAL, None, "s", "next switching time t_(i+1)")]
    defines = [f"#define CHAINED_N {n}", f"#define CHAINED_PERIOD {chained.period!r}",
               f"#define CHAINED_NORM {chained.norm}"]
    return tun, consts, defines, {"generated.h": _codegen.chained_gamma_c(n)}


def chained(obj) -> FmuModel:
    """(6.32)-(6.33) for dimension n: Gamma~ generated with sympy's C printer."""
    tun, consts, defines, gen = _chained_parts(obj, obj.n)
    base = _law_base(_spec.LAWS["chained"], obj, [], skip=("lambdas", "K", "kappa"))
    return FmuModel("chained", True, [*base, *tun, *consts], ("chained.c",), defines=defines, generated=gen,
                    description=f"chained-form stabiliser (6.32)-(6.33), n = {obj.n}")


def trailer(obj) -> FmuModel:
    """Car with n trailers: goal frame, generated chained form, chained law in dimension n + 3, G^-1."""
    tun, consts, defines, gen = _chained_parts(obj.chained, obj.n + 3)
    base = _law_base(_spec.LAWS["trailer"], obj, [], skip=("lambdas", "K", "kappa"))
    lengths = expand("lengths", obj.lengths, CONSTANT, "m", "d_1..d_n of (5.1), structural")
    gen = {"generated.h": gen["generated.h"] + _codegen.trailer_c(obj.n)}
    return FmuModel("trailer", True, [*base, *tun, *lengths, *consts[1:]], ("trailer.c",),
                    defines=defines[1:], generated=gen,
                    description=f"parking a car with {obj.n} trailer(s): Theorem 5.1 + (6.32)-(6.33)")


def teel_murray_walsh(obj) -> FmuModel:
    """(6.86)-(6.87), chained dimension 4."""
    return FmuModel("teel_murray_walsh", True, _law_base(_spec.LAWS["teel_murray_walsh"], obj, []),
                    ("teel_murray_walsh.c",), description="Teel-Murray-Walsh law (6.86)-(6.87)")


def dynamic_unicycle(obj) -> FmuModel:
    """Section 3.4.4 with RK4 substeps."""
    consts = [Variable("substeps", CONSTANT, float(obj.substeps), "", "RK4 pieces per step (structural)")]
    return FmuModel("dynamic_unicycle", False, _plant_base(_spec.PLANTS["dynamic_unicycle"], obj, consts),
                    ("dynamic_unicycle.c",), defines=[f"#define SUBSTEPS {obj.substeps}"],
                    description="torque-input cart with velocity loop (3.46)-(3.47), RK4")


def car_trailers(obj) -> FmuModel:
    """Model (5.1) with RK4 substeps."""
    consts = [*expand("lengths", obj.lengths, CONSTANT, "m", "d_1..d_n of (5.1), structural"),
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
