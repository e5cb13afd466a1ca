"""Everything the FMU exporter takes from the registry of laws and plants, in one module.

``nonholo_ctrl/registry.py`` (issue 8) is being written in parallel; until it lands this module mirrors its
documented API (``LAWS``, ``PLANTS``, ``Param`` with name, default, unit, description, kind, bounds) for the
eleven laws and plants, so the exporter reads names, units, defaults and parameter kinds from here only.
Re-pointing it at the registry replaces this file by an import.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

from nonholo_ctrl.laws import (
    ChainedStabilizer,
    CircleStabilizer,
    PathFollower,
    PolarStabilizer,
    PometStabilizer,
    TeelMurrayWalsh,
    TrailerStabilizer,
)
from nonholo_ctrl.models import CarTrailers, ChainedSystem, DynamicUnicycle, Unicycle

TUNABLE, STRUCTURAL = "tunable", "structural"
POSITIVE = (0.0, None)


@dataclass(frozen=True)
class Param:
    """One constructor parameter of a law or plant (the registry's ``Param``)."""

    name: str
    default: object
    unit: str
    description: str
    kind: str = TUNABLE
    bounds: tuple | None = None


@dataclass(frozen=True)
class Spec:
    """A law or plant: its class, parameters and signal names (the registry's ``LawSpec`` / ``PlantSpec``)."""

    name: str
    cls: type
    params: dict[str, Param]
    inputs: Callable[[object], tuple[str, ...]]  # instance -> names of what it reads (law: measurements)
    outputs: Callable[[object], tuple[str, ...]]  # instance -> names of what it writes (law: commands)
    units_in: Callable[[object], tuple[str, ...]]
    units_out: Callable[[object], tuple[str, ...]]
    has_goal: bool = False
    states: Callable[[object], tuple[str, ...]] = field(default=lambda obj: ())  # plants: state names

    def defaults(self) -> dict:
        """name -> default for every parameter with a default."""
        return {p.name: p.default for p in self.params.values() if p.default is not None}

    def build(self, **params):
        """The instance, defaults filled in."""
        unknown = set(params) - set(self.params) - ({"goal"} if self.has_goal else set())
        if unknown:
            raise ValueError(f"unknown parameter(s) {sorted(unknown)} for {self.name!r}; known: {sorted(self.params)}")
        return self.cls(**{**self.defaults(), **params})


def _params(*items: Param) -> dict[str, Param]:
    return {p.name: p for p in items}


def _const(*names):
    return lambda obj: tuple(names)


CART = ("x", "y", "theta")
CART_UNITS = ("m", "m", "rad")
VW = ("v", "omega")
VW_UNITS = ("m/s", "rad/s")


def _chain_names(obj) -> tuple[str, ...]:
    return tuple(f"x{j}" for j in range(1, obj.n + 1))


def _trailer_names(obj) -> tuple[str, ...]:
    return ("x", "y", *[f"theta{i}" for i in range(obj.n + 1)])


def _trailer_units(obj) -> tuple[str, ...]:
    return ("m", "m", *["rad"] * (obj.n + 1))


_GOAL = Param("goal", (0.0, 0.0, 0.0), "", "goal configuration (x, y, theta)", TUNABLE)

LAWS: Mapping[str, Spec] = {
    "circle": Spec(
        "circle", CircleStabilizer,
        _params(Param("gamma", 1.3, "1/s", "gain of a (3.22)", TUNABLE, POSITIVE),
                Param("k", 4.6, "1/s", "gain of alpha (3.23)", TUNABLE, POSITIVE),
                Param("deadband", 1e-9, "m", "position deadband at the goal", TUNABLE, (0.0, None))),
        _const(*CART), _const(*VW), _const(*CART_UNITS), _const(*VW_UNITS), has_goal=True),
    "polar": Spec(
        "polar", PolarStabilizer,
        _params(Param("k_rho", 9.0, "1/s", "gain of the distance rho", TUNABLE, POSITIVE),
                Param("k_alpha", 15.0, "1/s", "gain of the bearing alpha", TUNABLE, POSITIVE),
                Param("k_beta", -3.0, "1/s", "gain of beta (negative)", TUNABLE, (None, 0.0)),
                Param("reverse", "flip", "", "reverse branch: flip or reflect", STRUCTURAL)),
        _const(*CART), _const(*VW), _const(*CART_UNITS), _const(*VW_UNITS), has_goal=True),
    "pomet": Spec(
        "pomet", PometStabilizer,
        _params(Param("lam", 40.0, "", "lambda of section 3.4.5", TUNABLE, POSITIVE),
                Param("a", 2.1, "", "a > 2 of section 3.4.5", TUNABLE, (2.0, None))),
        _const(*CART), _const(*VW), _const(*CART_UNITS), _const(*VW_UNITS)),
    "path_follower": Spec(
        "path_follower", PathFollower,
        _params(Param("points", None, "", "points p_1..p_n (x, y, theta)", STRUCTURAL),
                Param("speeds", None, "m/s", "speeds v_1..v_(n-1)", STRUCTURAL),
                Param("tolerances", None, "m", "tolerances eps_1..eps_(n-1)", STRUCTURAL),
                Param("dwell", None, "s", "stand-still times at zero-speed points", STRUCTURAL),
                Param("gamma", 2.0, "1/s", "gain of a (4.17)", TUNABLE, POSITIVE),
                Param("k", 2.0, "1/s", "gain of alpha (4.13)", TUNABLE, POSITIVE),
                Param("lam", 1.0, "1/s", "lambda of (4.18)", TUNABLE, POSITIVE),
                Param("hold_time", 1.0, "s", "T of (4.17)", TUNABLE, POSITIVE),
                Param("deadband", 1e-9, "m", "position deadband at p_n", TUNABLE, (0.0, None))),
        _const(*CART), _const(*VW), _const(*CART_UNITS), _const(*VW_UNITS)),
    "chained": Spec(
        "chained", ChainedStabilizer,
        _params(Param("n", 4, "", "chained dimension n >= 3", STRUCTURAL),
                Param("lambdas", 1.0, "1/s", "lambda_2..lambda_n of (6.17)", TUNABLE, POSITIVE),
                Param("K", 2.0, "", "saturation K of (6.57)", TUNABLE, POSITIVE),
                Param("kappa", 3.0, "", "kappa of (6.57)", TUNABLE, POSITIVE),
                Param("period", 6.283185307179586, "s", "period T of f (6.12)", STRUCTURAL, POSITIVE),
                Param("norm", 1, "", "norm of (6.58): 1 or 2", STRUCTURAL)),
        _chain_names, _const("u1", "u2"), lambda o: ("",) * o.n, _const("", "")),
    "trailer": Spec(
        "trailer", TrailerStabilizer,
        _params(Param("lengths", (1.0,), "m", "d_1..d_n of (5.1)", STRUCTURAL),
                Param("lambdas", 1.0, "1/s", "lambda_2..lambda_(n+3) of the chained law", TUNABLE, POSITIVE),
                Param("K", 2.0, "", "saturation K of (6.57)", TUNABLE, POSITIVE),
                Param("kappa", 3.0, "", "kappa of (6.57)", TUNABLE, POSITIVE),
                Param("period", 6.283185307179586, "s", "period T of f (6.12)", STRUCTURAL, POSITIVE),
                Param("norm", 1, "", "norm of (6.58): 1 or 2", STRUCTURAL)),
        _trailer_names, _const("v0", "omega"), _trailer_units, _const(*VW_UNITS), has_goal=True),
    "teel_murray_walsh": Spec(
        "teel_murray_walsh", TeelMurrayWalsh,
        _params(Param("c1", 2.0, "", "c1 of (6.87)", TUNABLE, POSITIVE),
                Param("c2", 2.0, "", "c2 of (6.87)", TUNABLE, POSITIVE),
                Param("eps", 0.5, "", "saturation level of (6.86)-(6.87)", TUNABLE, POSITIVE)),
        _const("x1", "x2", "x3", "x4"), _const("u1", "u2"), _const("", "", "", ""), _const("", "")),
}

PLANTS: Mapping[str, Spec] = {
    "unicycle": Spec(
        "unicycle", Unicycle,
        _params(Param("axle_half_length", 1.0, "m", "c_r of (3.1)-(3.3)", TUNABLE, POSITIVE),
                Param("wheel_gains", (1.0, 1.0), "", "wheel gains lambda_1, lambda_2 (3.4.3)", TUNABLE, POSITIVE)),
        _const(*VW), _const(*CART), _const(*VW_UNITS), _const(*CART_UNITS), states=_const(*CART)),
    "dynamic_unicycle": Spec(
        "dynamic_unicycle", DynamicUnicycle,
        _params(Param("k1", 10.0, "1/s", "velocity-loop gain k1 (3.46)", TUNABLE, POSITIVE),
                Param("k2", 10.0, "1/s", "velocity-loop gain k2 (3.47)", TUNABLE, POSITIVE),
                Param("substeps", 1, "", "RK4 pieces per step", STRUCTURAL)),
        _const(*VW), _const(*CART), _const(*VW_UNITS), _const(*CART_UNITS),
        states=_const(*CART, "v_r", "omega_r")),
    "car_trailers": Spec(
        "car_trailers", CarTrailers,
        _params(Param("lengths", (1.0,), "m", "d_1..d_n of (5.1)", STRUCTURAL),
                Param("substeps", 1, "", "RK4 pieces per step", STRUCTURAL)),
        _const("v0", "omega"), _trailer_names, _const(*VW_UNITS), _trailer_units, states=_trailer_names),
    "chained_system": Spec(
        "chained_system", ChainedSystem,
        _params(Param("n", 4, "", "chained dimension n >= 2", STRUCTURAL)),
        _const("u1", "u2"), _chain_names, _const("", ""), lambda o: ("",) * o.n, states=_chain_names),
}

#: units of the plants' extra states (beyond the outputs)
STATE_UNITS = {"v_r": "m/s", "omega_r": "rad/s"}
