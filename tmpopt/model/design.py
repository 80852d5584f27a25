"""A design of the bellow without N, the design space, and its fabrication checks.

The design variables of Table 2.2 are N (enumerated, never a continuous variable) and
the five continuous ones named by :data:`DESIGN_KEYS`: lengths c, d, l, m [m] and the
sub-fold angle alpha [deg].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from tmpopt.model import geometry as geo
from tmpopt.model.forcelaw import Geometry

#: The continuous design variables, in the order used everywhere (tables, vectors).
DESIGN_KEYS = ("c", "d", "l", "m", "alpha_deg")


@dataclass(frozen=True)
class Design:
    """A numeric design without N: lengths c, d, l, m [m] and alpha [deg]."""

    c: float
    d: float
    l: float  # noqa: E741 - the thesis's name
    m: float
    alpha_deg: float

    @classmethod
    def from_values(cls, values) -> Design:
        """A design from a mapping with the keys of :data:`DESIGN_KEYS` (extra keys ignored),
        or from a sequence in that order."""
        if hasattr(values, "keys"):
            return cls(*(float(values[k]) for k in DESIGN_KEYS))
        return cls(*(float(v) for v in values))

    @classmethod
    def of_problem(cls, problem) -> Design:
        """The design of a problem's ``tmp:`` section."""
        return cls.from_values(problem.tmp.model_dump())

    def geometry(self, N: int) -> Geometry:
        """The force law's geometry of this design at ``N`` cells (alpha in radians)."""
        return Geometry(
            N=N, c=self.c, d=self.d, l=self.l, m=self.m, alpha=math.radians(self.alpha_deg)
        )

    def as_dict(self) -> dict[str, float]:
        """``{"c": ..., "d": ..., "l": ..., "m": ..., "alpha_deg": ...}``."""
        return {k: getattr(self, k) for k in DESIGN_KEYS}

    def as_array(self) -> np.ndarray:
        """The values in the order of :data:`DESIGN_KEYS`."""
        return np.array([getattr(self, k) for k in DESIGN_KEYS], dtype=float)

    def violations(self) -> list[geo.ConstraintViolation]:
        """The fabrication constraints 2.13/2.14 this design violates (they do not
        depend on N)."""
        return geo.check_design(self.geometry(1))


def nan_design_dict() -> dict[str, float]:
    """A table row's design columns when there is no design."""
    return dict.fromkeys(DESIGN_KEYS, math.nan)


def bounds_arrays(problem) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper bounds of the continuous design variables of a problem's
    ``design:`` section, in the order of :data:`DESIGN_KEYS` (lengths [m], alpha [deg])."""
    lower = np.array([getattr(problem.design, k)[0] for k in DESIGN_KEYS], dtype=float)
    upper = np.array([getattr(problem.design, k)[1] for k in DESIGN_KEYS], dtype=float)
    return lower, upper


def middle_of_bounds(problem) -> Design:
    """The design at the middle of every bound."""
    lower, upper = bounds_arrays(problem)
    return Design.from_values(0.5 * (lower + upper))


def N_values(problem) -> list[int]:
    """Every admissible N of a problem's ``design.N`` bounds."""
    low, high = problem.design.N
    return list(range(low, high + 1))
