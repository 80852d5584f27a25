"""What a front run produced, and the tables written from it (front, sweep, summary).

The run itself is :func:`tmpopt.design.front.trace.trace_front`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd

from tmpopt.design.front import epsilon as eps_method
from tmpopt.design.front.epsilon import distinct_count
from tmpopt.design.nsga2 import NSGA2Result
from tmpopt.design.search.results import DesignPoint
from tmpopt.model.design import Design

#: Columns of ``front.csv`` (the issue's contract).
FRONT_COLUMNS = (
    "N",
    "c",
    "d",
    "l",
    "m",
    "alpha_deg",
    "airtime_s",
    "clearance_m",
    "epsilon",
    "verified",
    "status",
    "source",
    "knee",
)
_DESIGN_KEYS = ("c", "d", "l", "m", "alpha_deg")


@dataclass(frozen=True)
class SweepEntry:
    """One (N, epsilon) of the sweep and what became of it."""

    N: int
    outcome: eps_method.Outcome

    @property
    def point(self) -> DesignPoint | None:
        """The design point the solve returned, or None when it failed."""
        return self.outcome.payload


@dataclass(frozen=True)
class SeedFront:
    """NSGA-II's final front, each design re-simulated at the reference tolerance."""

    N: int
    design: Design
    airtime_s: float
    clearance_m: float
    verified: bool


@dataclass(frozen=True)
class ParetoResult:
    """Everything a front run produced.

    Attributes
    ----------
    epsilons : numpy.ndarray
        The clearance bounds swept [m].
    sweep : tuple of SweepEntry
        Every (N, epsilon), including infeasible and failed ones.
    front : tuple of SweepEntry
        The verified, non-dominated epsilon points of all N, by rising clearance.
    knee : int or None
        Index of the knee point in ``front``.
    nsga2 : NSGA2Result
        The seeding run.
    nsga2_front : tuple of SeedFront
        Its verified non-dominated designs, by rising clearance.
    reference : tuple of float
        Hypervolume reference point (air-time [s], clearance [m]).
    hypervolume_epsilon, hypervolume_nsga2 : float
        Hypervolumes of the two fronts [s m].
    stage_times_s : dict
        Wall time of each stage [s].
    nlp_solves : int
        Design NLPs solved: the single-objective ends and the chained epsilons.
    repairs, fills : int
        Epsilons re-solved because a design of the run dominated them or they failed,
        and epsilons added in gaps of the front (:mod:`tmpopt.design.front.repair`).
    dominated_by_own_designs : int
        Front points a verified design of the run still dominates (the target is 0).
    """

    epsilons: np.ndarray
    sweep: tuple[SweepEntry, ...]
    front: tuple[SweepEntry, ...]
    knee: int | None
    nsga2: NSGA2Result
    nsga2_front: tuple[SeedFront, ...]
    reference: tuple[float, float]
    hypervolume_epsilon: float
    hypervolume_nsga2: float
    stage_times_s: dict
    nlp_solves: int
    repairs: int = 0
    fills: int = 0
    dominated_by_own_designs: int = 0

    def front_frame(self) -> pd.DataFrame:
        """``front.csv``: the epsilon front, then NSGA-II's verified front (no timings)."""
        rows = []
        for i, entry in enumerate(self.front):
            point = entry.point
            rows.append(
                {
                    "N": entry.N,
                    **point.design.as_dict(),
                    "airtime_s": point.airtime_s,
                    "clearance_m": point.clearance_m,
                    "epsilon": entry.outcome.epsilon,
                    "verified": point.verified,
                    "status": entry.outcome.status,
                    "source": "epsilon",
                    "knee": i == self.knee,
                }
            )
        for seed in self.nsga2_front:
            rows.append(
                {
                    "N": seed.N,
                    **seed.design.as_dict(),
                    "airtime_s": seed.airtime_s,
                    "clearance_m": seed.clearance_m,
                    "epsilon": math.nan,
                    "verified": seed.verified,
                    "status": "nsga2_front",
                    "source": "nsga2",
                    "knee": False,
                }
            )
        return pd.DataFrame(rows, columns=list(FRONT_COLUMNS))

    def sweep_frame(self) -> pd.DataFrame:
        """``sweep.csv``: every (N, epsilon), with status, message and solver details."""
        on_front = {id(entry) for entry in self.front}
        rows = []
        for entry in self.sweep:
            point, outcome = entry.point, entry.outcome
            design = (
                point.design.as_dict()
                if point is not None and point.design is not None
                else dict.fromkeys(_DESIGN_KEYS, math.nan)
            )
            rows.append(
                {
                    "N": entry.N,
                    "epsilon": outcome.epsilon,
                    "status": outcome.status,
                    "on_front": id(entry) in on_front,
                    **design,
                    "airtime_s": outcome.primary,
                    "clearance_m": outcome.secondary,
                    "objective": point.objective if point is not None else "",
                    "ipopt_status": point.ipopt_status if point is not None else "not_solved",
                    "iterations": point.iterations if point is not None else 0,
                    "solve_time_s": point.solve_time_s if point is not None else 0.0,
                    "message": outcome.message,
                }
            )
        return pd.DataFrame(rows)

    def summary_frame(self) -> pd.DataFrame:
        """``summary.csv``: one row per front with its hypervolume and size."""
        counts = pd.Series([e.outcome.status for e in self.sweep]).value_counts()
        knee = self.front[self.knee].point if self.knee is not None else None
        common = {
            "reference_airtime_s": self.reference[0],
            "reference_clearance_m": self.reference[1],
        }
        return pd.DataFrame(
            [
                {
                    "front": "epsilon",
                    "points": len(self.front),
                    "hypervolume_s_m": self.hypervolume_epsilon,
                    **common,
                    "evaluations_or_solves": self.nlp_solves,
                    "optimal": int(counts.get(eps_method.OPTIMAL, 0)),
                    "infeasible_epsilon": int(counts.get(eps_method.INFEASIBLE, 0)),
                    "solver_failed": int(counts.get(eps_method.FAILED, 0)),
                    "not_verified": int(counts.get(eps_method.NOT_VERIFIED, 0)),
                    "dominated": int(counts.get("dominated", 0)),
                    "distinct_points": distinct_count(
                        [[e.outcome.primary, e.outcome.secondary] for e in self.front]
                    ),
                    "dominated_by_own_designs": self.dominated_by_own_designs,
                    "repairs": self.repairs,
                    "fills": self.fills,
                    "knee_N": self.front[self.knee].N if knee is not None else math.nan,
                    "knee_airtime_s": knee.airtime_s if knee is not None else math.nan,
                    "knee_clearance_m": knee.clearance_m if knee is not None else math.nan,
                    "wall_time_s": sum(self.stage_times_s.values()),
                },
                {
                    "front": "nsga2",
                    "points": len(self.nsga2_front),
                    "hypervolume_s_m": self.hypervolume_nsga2,
                    **common,
                    "evaluations_or_solves": len(self.nsga2.evaluations),
                    "wall_time_s": self.stage_times_s.get("nsga2", math.nan),
                },
            ]
        )
