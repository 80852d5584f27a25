"""The robust optimum over every N, and its Monte Carlo check against the nominal one.

1. The nominal optimum (:func:`tmpopt.design.search.optimum.solve_design`) gives, for each N, its
   local optima; the best two of each N (a tenth of the ranges apart) start the robust NLP
   (:func:`tmpopt.design.robust.nlp.solve_robust`), whose scenarios are the problem's
   ``scatter:`` draws.
2. The other objective's nominal optimum (the other end of the nominal front) starts the
   robust NLP too.
3. The robust design is chosen by a *selection* Monte Carlo: every converged robust
   optimum and the nominal optima of both objectives are simulated for
   ``scatter.samples`` draws of their own seed (``scatter.seed`` +
   :data:`SELECTION_SEED_OFFSET`), the same jumpers for every candidate, and the one of
   best statistic there (the mean, the quantile or the CVaR at the level, over the jumps
   that land) is the robust design. The NLP's statistic
   is over a few scenarios and says less: at 16 scenarios the best robust NLP optimum
   had a better scenario mean and a 3.4 ms worse 10 % quantile than the nominal optimum
   (measured, scatter seed 2). When the nominal optimum wins, it is the robust design,
   and the result says so; when the other objective's does, the result is that design.
4. Both designs, robust and nominal, are simulated for ``scatter.samples`` fresh draws
   (seed ``scatter.seed`` + 1: neither the scenarios nor the selection's) at the
   verification tolerance (:func:`tmpopt.design.robust.scatter.monte_carlo`), and their
   statistics compared.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from tmpopt.design.robust.nlp import RobustPoint, solve_robust_task
from tmpopt.design.robust.scatter import (
    MonteCarlo,
    monte_carlo,
    require_scatter,
    sample_statistic,
    statistics,
)
from tmpopt.design.search.optimum import solve_design
from tmpopt.errors import SolveError
from tmpopt.numerics.simulate import simulate_design
from tmpopt.runtime.parallel import run_tasks

#: Robust starts per N: its best nominal local optima.
STARTS_PER_N = 2

#: The selection Monte Carlo's seed: ``scatter.seed`` + this (the robust NLP's scenarios
#: use ``scatter.seed``, the check ``scatter.seed`` + 1).
SELECTION_SEED_OFFSET = 2

#: The label of the nominal optimum among the candidates.
NOMINAL = "nominal optimum"


@dataclass(frozen=True)
class RobustResult:
    """The robust and the nominal design, their Monte Carlo jumps and statistics."""

    statistic: str
    level: float
    points: tuple[RobustPoint, ...]
    robust: RobustPoint | object  # the selected candidate: a RobustPoint or a nominal one
    nominal: object  # DesignPoint
    monte_carlo: dict[str, MonteCarlo]
    stats: dict[str, dict]
    selection: pd.DataFrame  # every candidate's statistic on the selection Monte Carlo
    robust_label: str = ""  # the selected candidate's label in ``selection``
    stage_times_s: dict = field(default_factory=dict)
    column: str = "airtime_s"  # the objective's Monte Carlo column (airtime_s, clearance_m)

    @property
    def nominal_is_robust(self) -> bool:
        """Whether the nominal optimum won the selection (no robust optimum beat it)."""
        return self.robust is self.nominal

    def robust_frame(self) -> pd.DataFrame:
        """robust.csv: one row per design (robust, nominal) and statistic."""
        rows = []
        for name, point in (("robust", self.robust), ("nominal", self.nominal)):
            design = point.design.as_dict()
            for statistic, value in self.stats[name].items():
                rows.append({"design": name, "N": point.N, **design, "statistic": statistic,
                             "value": value})  # fmt: skip
        return pd.DataFrame(rows)

    def montecarlo_frame(self) -> pd.DataFrame:
        """montecarlo.csv: every sample of both designs."""
        parts = [mc.frame.assign(design=name) for name, mc in self.monte_carlo.items()]
        frame = pd.concat(parts, ignore_index=True)
        return frame[["design", *[c for c in frame.columns if c != "design"]]]

    def points_frame(self) -> pd.DataFrame:
        """Every robust solve: N, start, statistic value, status, iterations, time."""
        return pd.DataFrame([
            {"N": p.N, **(p.design.as_dict() if p.design else {}), "statistic": p.statistic,
             "value": p.value, "status": p.status, "iterations": p.iterations,
             "solve_time_s": p.solve_time_s, "discarded": " ".join(map(str, p.discarded)),
             "message": p.message,
             "selection_value": self.selection.value.iloc[k],
             "selected": p is self.robust}
            for k, p in enumerate(self.points)
        ])  # fmt: skip


def robust_design(problem, statistic="quantile", level=0.1, objective=None, workers=None,
                  scheduler=None, progress=None, nominal=None) -> RobustResult:  # fmt: skip
    """The robust optimum and its Monte Carlo check (see the module).

    Parameters
    ----------
    problem : Problem
        With a ``scatter:`` section that scatters at least one key.
    statistic : {"mean", "quantile", "cvar"}
    level : float
        Lower tail share of ``quantile`` and ``cvar``.
    objective : {"airtime", "clearance"}, optional
    workers, scheduler : optional
        Local processes for the nominal search, the robust solves and the Monte Carlo
        (default: the available cores), or a Dask scheduler address for the Monte Carlo.
    progress : ProgressFactory, optional
    nominal : DesignResult, optional
        The nominal search, done before (else it is run here).
    """
    require_scatter(problem)
    objective = objective or problem.objective
    times: dict[str, float] = {}
    clock = time.perf_counter()
    nominal = nominal or solve_design(problem, objective, workers=workers, progress=progress)
    if nominal.selected is None:
        raise SolveError(f"{problem.name}: no nominal optimum verified")
    # The other objective's optimum, the other end of the nominal front: a start and a
    # candidate of a different kind. Measured on problems/thesis_optimum_scatter.yaml, the
    # clearance end of the front has a 10 % quantile of air-time 24.6 ms above the air-time
    # optimum's (tmpopt pareto --robust): fewer of its jumpers land a bellow period early,
    # which the mean NLP, each jumper on its landing branch, cannot see.
    other_objective = "clearance" if objective == "airtime" else "airtime"
    other = solve_design(problem, other_objective, workers=workers, progress=progress).selected
    times["nominal"] = time.perf_counter() - clock
    clock = time.perf_counter()
    starts = _starts(nominal)
    # Always a start, however near a start of its N: its jumpers land on other branches.
    # From the thesis problem's clearance optimum (a twentieth of the ranges from the N = 10
    # start) the mean NLP reached a scenario mean air-time of 0.62922 s, against 0.62270 s
    # from the air-time optimum (measured by tmpopt pareto --robust's robust front).
    if other is not None:
        starts.append((other.N, other.design))
    # The solves are independent: one per worker process, the largest N first, since
    # their solves take longest (measured on problems/thesis_optimum_scatter.yaml, 16
    # scenarios, one after another: 5.8-8.2 s at N = 6 and 7, 20.7-20.9 s at N = 10).
    solved = run_tasks(
        solve_robust_task,
        [
            ((problem, N, design, statistic, level), {"objective": objective})
            for N, design in starts
        ],
        workers,
        progress,
        description=f"robust NLP solves ({problem.scatter.scenarios} scenarios)",
        longest_first=lambda task: task[0][1],  # N
    )
    points = [point for point in solved if point is not None]
    if not any(p.converged for p in points):
        raise SolveError(f"{problem.name}: no robust solve converged")
    times["robust"] = time.perf_counter() - clock
    clock = time.perf_counter()
    column = "airtime_s" if objective == "airtime" else "clearance_m"
    run = {"workers": workers, "scheduler": scheduler, "progress": progress}
    candidates = [(f"robust NLP {k}", p if p.converged else None) for k, p in enumerate(points)]
    candidates.append((NOMINAL, nominal.selected))
    candidates.append((f"nominal {other_objective} optimum", other))
    selection = _selection(problem, candidates, statistic, level, column, run)
    label, robust = candidates[int(selection.value.idxmax())]
    times["selection"] = time.perf_counter() - clock
    clock = time.perf_counter()
    mcs, stats = {}, {}
    for name, point in (("robust", robust), ("nominal", nominal.selected)):
        same = name == "nominal" and robust is nominal.selected
        mcs[name] = mcs["robust"] if same else monte_carlo(problem, point.N, point.design, **run)
        stats[name] = statistics(mcs[name], simulate_design(problem, point.N, point.design),
                                 column)  # fmt: skip
    times["monte_carlo"] = time.perf_counter() - clock
    return RobustResult(statistic, level, tuple(points), robust, nominal.selected, mcs, stats,
                        selection, label, times, column)  # fmt: skip


def _selection(problem, candidates, statistic, level, column, run) -> pd.DataFrame:
    """Each candidate's statistic over the selection Monte Carlo's jumps that land (NaN
    for a robust solve that did not converge, or an optimum not found: no candidate), one
    row per ``(label, point)`` candidate."""
    seed = problem.scatter.seed + SELECTION_SEED_OFFSET
    rows = []
    for label, point in candidates:
        if point is None:
            rows.append({"candidate": label, "N": None, "value": float("nan")})
            continue
        mc = monte_carlo(problem, point.N, point.design, seed=seed, **run)
        rows.append({"candidate": label, "N": point.N, **point.design.as_dict(),
                     "value": sample_statistic(mc.landed(column), statistic, level),
                     "failed_share": mc.failed_share})  # fmt: skip
    return pd.DataFrame(rows)


def _starts(nominal) -> list:
    """Each N's best nominal local optima, at most :data:`STARTS_PER_N`, apart by a tenth
    of the design ranges (in relative terms)."""
    by_N: dict[int, list] = {}
    for point in sorted((p for p in nominal.points if p.success), key=lambda p: -p.value()):
        kept = by_N.setdefault(point.N, [])
        far = all(_apart(point.design, other.design) for other in kept)
        if len(kept) < STARTS_PER_N and far:
            kept.append(point)
    return [(N, p.design) for N in sorted(by_N) for p in by_N[N]]


def _apart(a, b) -> bool:
    va, vb = np.array(list(a.as_dict().values())), np.array(list(b.as_dict().values()))
    return bool(np.max(np.abs(va - vb) / np.maximum(np.abs(vb), 1e-12)) > 0.1)
