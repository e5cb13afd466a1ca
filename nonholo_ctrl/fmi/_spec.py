"""Everything the FMU exporter takes from the registry, in one module (names, units, defaults, kinds, dt).

A thin view of :mod:`nonholo_ctrl.registry`: for each law and plant its registry spec (``params`` with default,
unit, description, kind, bounds; ``build``; ``dt``; ``has_goal``), the signal names an instance reads and writes
(``measurement_names`` / ``command_names`` of a law, ``input_names`` / ``output_names`` / ``state_names`` of a
plant) and their units from :mod:`nonholo_ctrl.signals`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING

from nonholo_ctrl import registry, signals
from nonholo_ctrl.description import STRUCTURAL, TUNABLE, Signal
from nonholo_ctrl.laws import chained as _chained
from nonholo_ctrl.laws import circle as _circle
from nonholo_ctrl.laws import path_follower as _path_follower

if TYPE_CHECKING:
    from nonholo_ctrl.description import LawSpec, PlantSpec

__all__ = ["LAWS", "PLANTS", "STRUCTURAL", "TUNABLE", "Spec", "signal"]


def _known_signals() -> dict[str, Signal]:
    out: dict[str, Signal] = {}
    groups = [signals.CART_STATE, signals.CART_VELOCITIES, signals.CART_COMMAND, signals.TRAILER_COMMAND,
              signals.CHAINED_COMMAND, signals.chained_state(32), signals.trailer_state(30)]
    for group in groups:
        for s in group:
            out.setdefault(s.name, s)
    for s in (*_path_follower.STATE, *_chained.STATE, *_circle.TERMINAL_STATE):  # controller states of the laws
        out.setdefault(s.name, s)
    return out


_SIGNALS = _known_signals()
def signal(name: str) -> Signal:
    """The registry's signal ``name`` (unit and description); unknown names get no unit."""
    return _SIGNALS.get(name) or Signal(name, "", name)


@dataclass(frozen=True)
class Spec:
    """A registry spec with the signal accessors the exporter uses."""

    spec: LawSpec | PlantSpec
    is_law: bool

    @property
    def name(self) -> str:
        """Registry name."""
        return self.spec.name

    @property
    def params(self) -> Mapping:
        """name -> registry Param."""
        return self.spec.params

    @property
    def has_goal(self) -> bool:
        """Whether the law has a goal configuration."""
        return bool(getattr(self.spec, "has_goal", False))

    @property
    def dt(self) -> float:
        """The registry's sampling period (laws); 0.01 for plants."""
        return float(getattr(self.spec, "dt", 0.01))

    def build(self, **params):
        """The instance (registry defaults and examples fill the rest)."""
        return self.spec.build(**params)

    def inputs(self, obj) -> tuple[str, ...]:
        """What the FMU reads: a law's measurements, a plant's inputs."""
        return tuple(obj.measurement_names if self.is_law else obj.input_names)

    def outputs(self, obj) -> tuple[str, ...]:
        """What the FMU writes: a law's commands, a plant's outputs."""
        return tuple(obj.command_names if self.is_law else obj.output_names)

    def states(self, obj) -> tuple[str, ...]:
        """A law's controller state or a plant's state."""
        return tuple(obj.state_names)

    def units_in(self, obj) -> tuple[str, ...]:
        """Units of :meth:`inputs`."""
        return tuple(signal(n).unit for n in self.inputs(obj))

    def units_out(self, obj) -> tuple[str, ...]:
        """Units of :meth:`outputs`."""
        return tuple(signal(n).unit for n in self.outputs(obj))

    def plant_for(self, law):
        """The default plant the law drives (registry)."""
        return registry.plant_for(law)


LAWS: Mapping[str, Spec] = {name: Spec(s, True) for name, s in registry.LAWS.items()}
PLANTS: Mapping[str, Spec] = {name: Spec(s, False) for name, s in registry.PLANTS.items()}
