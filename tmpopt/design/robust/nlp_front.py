"""``tmpopt pareto --robust``: the robust front, traced by the robust NLP.

The scenarios' mean air-time against their mean clearance, both objectives robust
statistics, traced on the robust NLP of :mod:`tmpopt.design.robust.nlp` (the problem's
``scatter:`` scenarios, one design for all). For each N of the nominal front with at least
two designs:

1. its two ends start the robust NLP: the design of most air-time maximises the
   scenarios' mean air-time, the design of most clearance their mean clearance; an end
   whose objective the other end's design does better starts again from that design;
2. between two neighbouring robust points P1 and P2 (P1 of more air-time), the robust NLP
   maximises the mean air-time plus ``price`` times the mean clearance, the price the
   slope of the chord from P1 to P2, from P1's design (the non-inferior set estimation of
   Cohon, 1978). The solve finds the front's point farthest from the chord, or a point on
   it when the front has none there; a point beyond the chord splits the pair in two, and
   the pair of widest clearance gap goes next, until ``points`` points;
3. every converged point is simulated for ``scatter.samples`` fresh jumpers (seed
   ``scatter.seed`` + 1, the jumpers of :func:`tmpopt.design.robust.front.robust_front`
   for the nominal front's designs) and gets the statistic of each objective over the
   jumps that land.

A price finds only the front's supported points (those on its concave hull). A bound on
the mean clearance would find the others too; as an NLP it was tried and left out (see
docs/robust.md).

The NLP's statistic is the scenarios' mean: for ``--statistic quantile`` and ``cvar`` the
traced designs are mean-robust, and their quantiles or CVaRs are the Monte Carlo's (see
:mod:`tmpopt.design.robust.nlp` on why the quantile is not an NLP objective). Scenarios are
discarded at the extension limit as in ``tmpopt solve --robust`` (``scatter.discard``).
"""

from __future__ import annotations

import pandas as pd

from tmpopt.design.front.epsilon import non_dominated
from tmpopt.design.robust.front import monte_carlo_statistics
from tmpopt.design.robust.nlp import solve_robust_task
from tmpopt.design.robust.scatter import require_scatter
from tmpopt.errors import ProblemError
from tmpopt.runtime.parallel import run_tasks
from tmpopt.runtime.progress import silent

#: A point counts as beyond the chord of its pair when its priced objective exceeds the
#: pair's by more than this [s] (the verification tolerance of the air-time is 1e-5 s).
BEYOND_CHORD_S = 1e-6

#: The columns of robust_nlp_front.csv, in order (statistics in the objectives' units).
ROBUST_NLP_FRONT_COLUMNS = [
    "N", "c", "d", "l", "m", "alpha_deg", "objective", "price_s_per_m", "mean_airtime_s",
    "mean_clearance_m", "status", "iterations", "solve_time_s", "discarded", "statistic",
    "level", "airtime_statistic_s", "clearance_statistic_m", "samples", "failed_share",
    "robust_nondominated",
]  # fmt: skip


def robust_nlp_front(problem, result, points: int = 6, statistic: str = "mean",
                     level: float = 0.1, workers=1, scheduler=None, progress=None
                     ) -> pd.DataFrame:  # fmt: skip
    """The robust front of every N of a traced nominal front (see the module).

    Parameters
    ----------
    problem : Problem
        With a ``scatter:`` section that scatters at least one key.
    result : ParetoResult
        The traced nominal front: its ends per N start the robust NLP.
    points : int
        Robust front points per N at most, the two ends included (at least 2); it takes
        up to ``2 * points + 1`` robust solves per N (four for the ends, one per pair).
    statistic : {"mean", "quantile", "cvar"}
        The Monte Carlo statistic of each objective.
    level : float
        Lower tail share of ``quantile`` and ``cvar``.
    workers, scheduler, progress : optional
        As for :func:`tmpopt.design.robust.scatter.monte_carlo`; ``workers`` also solve each N's
        two ends at once (local processes, whatever the scheduler), and ``progress``
        counts the solves.

    Returns
    -------
    DataFrame
        :data:`ROBUST_NLP_FRONT_COLUMNS`, one row per robust solve in order of mean
        clearance; ``mean_*`` are the NLP's scenario means, ``*_statistic_*`` the Monte
        Carlo's (NaN for a solve that did not converge).
    """
    require_scatter(problem)
    if points < 2:
        raise ProblemError(f"--robust-points must be at least 2, got {points}")
    ends = _ends_per_N(result)
    # At most four solves for the ends, then two per point (one for each pair it makes).
    bar = (progress or silent)(f"robust front NLP solves ({problem.scatter.scenarios} "
                               "scenarios)", len(ends) * (2 * points + 1))  # fmt: skip
    solved = []
    for N, (most_airtime, most_clearance) in ends.items():
        solved += trace_one_N(problem, N, most_airtime, most_clearance, points, bar, workers)
    bar.close()
    rows = [_row(problem, point, statistic, level, workers, scheduler, progress)
            for point in solved]  # fmt: skip
    frame = pd.DataFrame(rows, columns=ROBUST_NLP_FRONT_COLUMNS[:-1])
    statistics = frame[["airtime_statistic_s", "clearance_statistic_m"]].to_numpy(float)
    # A solve that did not converge has NaN statistics: never on the robust front.
    frame["robust_nondominated"] = non_dominated(statistics, keep_duplicates=True)
    return frame


def _ends_per_N(result) -> dict:
    """Each N's front designs of most air-time and of most clearance (N with two or more)."""
    by_N: dict[int, list] = {}
    for entry in result.front:
        by_N.setdefault(entry.N, []).append(entry.point)
    return {
        N: (max(p, key=lambda q: q.airtime_s).design, max(p, key=lambda q: q.clearance_m).design)
        for N, p in sorted(by_N.items())
        if len(p) >= 2
    }


def trace_one_N(problem, N, most_airtime, most_clearance, points, bar, workers=1) -> list:
    """The robust ends of one N and the priced solves between them (see the module),
    in order of mean clearance; the two first solves, one for each end, on ``workers``
    processes at once."""
    solves = []

    def noted(point):
        status = point.status if point else "no start"
        bar.set_postfix_str(f"N={N}: {status}" + (f", {point.solve_time_s:.0f} s" if point else ""))
        bar.update()
        solves.append(point)
        return point

    def solve(start, objective, price=None):
        return noted(solve_robust_task(_mean_task(problem, N, start, objective, price)))

    first = [_mean_task(problem, N, most_airtime, "airtime"),
             _mean_task(problem, N, most_clearance, "clearance")]  # fmt: skip
    airtime_end, clearance_end = (noted(p) for p in run_tasks(solve_robust_task, first, workers))
    # Each end NLP stays on the landing branches of its start: when the other end's design
    # is better in an end's own objective, that end starts again from it (measured on
    # problems/thesis_optimum_scatter.yaml: the clearance end's scenario mean air-time was
    # 5.3 ms above the air-time end's).
    if _better(clearance_end, airtime_end, "airtime"):
        airtime_end = _best(airtime_end, solve(clearance_end.design, "airtime"), "airtime")
    if _better(airtime_end, clearance_end, "clearance"):
        clearance_end = _best(clearance_end, solve(airtime_end.design, "clearance"), "clearance")
    traced = [p for p in (airtime_end, clearance_end) if p is not None]
    pairs = [(0, 1)] if len(traced) == 2 and all(p.converged for p in traced) else []
    while pairs and len(traced) < points:
        # the pair of widest clearance gap first
        pairs.sort(key=lambda ab: traced[ab[1]].mean("clearance") - traced[ab[0]].mean("clearance"))
        a, b = pairs.pop()
        P1, P2 = traced[a], traced[b]
        gap = P2.mean("clearance") - P1.mean("clearance")
        if gap <= 0.0:
            continue
        price = (P1.mean("airtime") - P2.mean("airtime")) / gap
        point = solve(P1.design, "airtime", max(price, 0.0))
        if point is None or not point.converged:
            continue
        priced = point.mean("airtime") + price * point.mean("clearance")
        if priced > P1.mean("airtime") + price * P1.mean("clearance") + BEYOND_CHORD_S:
            traced.append(point)
            pairs += [(a, len(traced) - 1), (len(traced) - 1, b)]
    bar.update(2 * points + 1 - len(solves))
    return sorted(traced, key=lambda p: p.mean("clearance"))


def _mean_task(problem, N, start, objective, price=None):
    """The :func:`tmpopt.design.robust.nlp.solve_robust_task` of a mean robust solve."""
    return (problem, N, start, "mean"), {"objective": objective, "price": price}


def _better(a, b, objective: str) -> bool:
    """Whether robust point ``a`` converged and has the larger scenario mean of
    ``objective`` than ``b`` (None, a start that did not jump, is never better)."""
    if a is None or not a.converged:
        return False
    return b is None or not b.converged or a.mean(objective) > b.mean(objective)


def _best(a, b, objective: str):
    """Of two robust points, the one of larger scenario mean of ``objective``."""
    return b if _better(b, a, objective) else a


def _row(problem, point, statistic, level, workers, scheduler, progress) -> dict:
    """One robust solve's row: its NLP means and its Monte Carlo statistics."""
    row = {"N": point.N, **point.design.as_dict(), "objective": point.objective,
           "price_s_per_m": point.price, "mean_airtime_s": point.mean("airtime"),
           "mean_clearance_m": point.mean("clearance"), "status": point.status,
           "iterations": point.iterations, "solve_time_s": point.solve_time_s,
           "discarded": " ".join(map(str, point.discarded)), "statistic": statistic,
           "level": level}  # fmt: skip
    if not point.converged:
        return row
    return {**row, **monte_carlo_statistics(problem, point.N, point.design, statistic, level,
                                            workers=workers, scheduler=scheduler,
                                            progress=progress)}  # fmt: skip
