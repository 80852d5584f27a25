"""The parameter vector of a calibration fit: declared scales, effects, nuisances.

Every fit estimates three kinds of parameter, in this order:

* ``declared``: the multipliers ``kM_scale``/``kS_scale`` of the crease stiffness, held at
  1 unless ``calibrate: free:`` lists them;
* ``effect``: the parameters of the candidate effects added to the declared model;
* ``nuisance``: what the bench adds and the model must know to be compared with it (a
  load cell's zero, a marker's offset, a video's release time), always estimated and
  never a rival explanation.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tmpopt.calibration.effects import SCALE_BOUNDS, SCALES

DECLARED, EFFECT, NUISANCE = "declared", "effect", "nuisance"


@dataclass(frozen=True)
class Slot:
    """One parameter: name, unit, bounds, neutral start and role."""

    name: str
    unit: str
    lower: float
    upper: float
    start: float
    role: str

    @property
    def free(self) -> bool:
        return self.lower < self.upper


@dataclass(frozen=True)
class ParameterLayout:
    """An ordered set of :class:`Slot` with array views."""

    slots: tuple[Slot, ...]

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(s.name for s in self.slots)

    @property
    def units(self) -> tuple[str, ...]:
        return tuple(s.unit for s in self.slots)

    @property
    def roles(self) -> tuple[str, ...]:
        return tuple(s.role for s in self.slots)

    @property
    def lower(self) -> np.ndarray:
        return np.array([s.lower for s in self.slots], float)

    @property
    def upper(self) -> np.ndarray:
        return np.array([s.upper for s in self.slots], float)

    @property
    def start(self) -> np.ndarray:
        """The declared model exactly (every effect neutral), nuisances at their guess."""
        return np.array([s.start for s in self.slots], float)

    @property
    def free(self) -> np.ndarray:
        return np.array([s.free for s in self.slots], bool)

    def index(self, name: str) -> int:
        return self.names.index(name)

    def __len__(self) -> int:
        return len(self.slots)

    def with_slots(self, extra) -> ParameterLayout:
        """This layout with more slots after its own."""
        return ParameterLayout((*self.slots, *extra))

    def holding(self, held: dict) -> ParameterLayout:
        """This layout with the named parameters fixed at the given values."""
        slots = tuple(
            Slot(s.name, s.unit, held[s.name], held[s.name], held[s.name], s.role)
            if s.name in held
            else s
            for s in self.slots
        )
        return ParameterLayout(slots)


def model_layout(problem, effects) -> ParameterLayout:
    """The declared scales and the effects' parameters of a problem with ``effects``."""
    free = set(problem.calibrate.free)
    share = problem.jumper.sheet.mass_share
    slots = [
        Slot(name, "-", *(SCALE_BOUNDS if name in free else (1.0, 1.0)), 1.0, DECLARED)
        for name in SCALES
    ]
    for effect in effects:
        for p in effect.parameters:
            # The neutral share is the declared one (Appendix C's 1 by default).
            start = share if p.name == "mass_share" else p.start
            slots.append(Slot(p.name, p.unit, p.lower, p.upper, start, EFFECT))
    return ParameterLayout(tuple(slots))


def effect_slices(layout: ParameterLayout, effects) -> list[slice]:
    """Where each effect's parameters sit in a model layout's vector."""
    slices, offset = [], len(SCALES)
    for effect in effects:
        slices.append(slice(offset, offset + len(effect.parameters)))
        offset += len(effect.parameters)
    return slices
