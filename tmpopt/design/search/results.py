"""The outcome of a design solve: one (N, start) optimum, and a whole run over N."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from tmpopt.model.design import Design, nan_design_dict
from tmpopt.numerics import ipopt
from tmpopt.numerics.nlp.jump_nlp import Grid
from tmpopt.numerics.simulate import JumpResult

#: Epsilon value that switches the epsilon constraint off.
NO_EPSILON = -1e3
#: A design meets its epsilon bound when it falls short by less than this [m or s].
EPSILON_REACHED_TOL = 1e-7
#: Where a design point came from (design.csv's ``origin`` column): an NLP solve from a
#: screened start, from an extra start (e.g. NSGA-II's), from a branch-hopping probe, a
#: polish of a simulated design, or a simulated design that no NLP solve reached.
SCREENED, EXTRA, HOPPED, POLISHED, SIMULATED = (
    "screened start",
    "extra start",
    "branch hop",
    "polish",
    "simulated",
)


@dataclass(frozen=True)
class WarmStart:
    """A previous NLP solution (primal and dual) on the same grid."""

    grid: Grid
    x: np.ndarray
    lam_x: np.ndarray
    lam_g: np.ndarray


@dataclass(frozen=True)
class DesignPoint:
    """One solved (or failed) design NLP.

    ``airtime_s`` and ``clearance_m`` are the simulator's values at the optimal
    design (the verified truth); ``nlp_*`` are the collocation values.
    """

    N: int
    design: Design | None
    objective: str
    start_index: int
    epsilon: float
    airtime_s: float
    clearance_m: float
    nlp_airtime_s: float
    nlp_clearance_m: float
    verified: bool
    ipopt_status: str
    iterations: int
    solve_time_s: float
    build_time_s: float
    degree: int
    intervals_flight: int
    max_defect: float
    grazing_margin_m: float
    message: str
    #: How far the design falls short of the epsilon bound (elastic bound's slack) [m or s].
    epsilon_shortfall: float = 0.0
    #: Where the point came from (:data:`SCREENED` ... :data:`SIMULATED`).
    origin: str = SCREENED
    warm: WarmStart | None = field(default=None, repr=False, compare=False)
    simulation: JumpResult | None = field(default=None, repr=False, compare=False)

    @property
    def converged(self) -> bool:
        """Whether IPOPT converged (solved, or to the acceptable level)."""
        return ipopt.converged(self.ipopt_status)

    @property
    def success(self) -> bool:
        """Converged and verified (a simulated point is its own verification)."""
        return (self.converged or self.origin == SIMULATED) and self.verified

    @property
    def reaches_epsilon(self) -> bool:
        """Whether the design meets its epsilon bound (always, without one)."""
        return self.epsilon_shortfall <= EPSILON_REACHED_TOL

    def value(self, objective: str | None = None) -> float:
        """The verified objective value (air-time [s] or clearance [m])."""
        return self.airtime_s if (objective or self.objective) == "airtime" else self.clearance_m

    def to_row(self) -> dict:
        """The point as one row of design.csv (design, values, errors, status, marks)."""
        design = self.design.as_dict() if self.design else nan_design_dict()
        return {
            "N": self.N,
            **design,
            "objective": self.objective,
            "start": self.start_index,
            "origin": self.origin,
            "airtime_s": self.airtime_s,
            "clearance_m": self.clearance_m,
            "nlp_airtime_s": self.nlp_airtime_s,
            "nlp_clearance_m": self.nlp_clearance_m,
            "airtime_error_s": abs(self.nlp_airtime_s - self.airtime_s),
            "clearance_error_m": abs(self.nlp_clearance_m - self.clearance_m),
            "grazing_margin_m": self.grazing_margin_m,
            "verified": self.verified,
            "success": self.success,
            "ipopt_status": self.ipopt_status,
            "iterations": self.iterations,
            "solve_time_s": self.solve_time_s,
            "degree": self.degree,
            "intervals_flight": self.intervals_flight,
            "max_defect": self.max_defect,
            "message": self.message,
        }


@dataclass(frozen=True)
class DesignResult:
    """All local optima of a design run and the selected one."""

    objective: str
    points: tuple[DesignPoint, ...]
    selected: DesignPoint | None
    wall_time_s: float
    #: The selected optimum's evidence (tmpopt.design.search.certificate.Certificate), if any.
    certificate: object | None = None
    #: Wall time of each stage of the search [s].
    stage_times_s: dict = field(default_factory=dict)
    #: Every completed jump the search simulated outside the NLP
    #: (:class:`tmpopt.design.search.samples.Sample`).
    samples: tuple = field(default=(), repr=False, compare=False)
    #: Each N's screening (:class:`tmpopt.design.search.starts.Screening`), when there was one.
    screenings: tuple = field(default=(), repr=False, compare=False)

    @property
    def success(self) -> bool:
        """Whether a design was selected."""
        return self.selected is not None

    def best_per_N(self) -> dict[int, DesignPoint]:
        """The best successful point of each N, by N."""
        best: dict[int, DesignPoint] = {}
        for point in self.points:
            if point.success and (point.N not in best or point.value() > best[point.N].value()):
                best[point.N] = point
        return best

    def to_frame(self) -> pd.DataFrame:
        """One row per (N, start) solve, with ``best_for_N`` and ``selected`` marks."""
        best = {id(p) for p in self.best_per_N().values()}
        rows = []
        for point in self.points:
            row = point.to_row()
            row["best_for_N"] = id(point) in best
            row["selected"] = point is self.selected
            if point is self.selected and self.certificate is not None:
                row.update(self.certificate.columns())
            rows.append(row)
        return pd.DataFrame(rows)
