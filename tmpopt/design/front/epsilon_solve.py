"""One epsilon-constrained design solve, and the task lists the front runs them in.

Maximise air-time subject to clearance >= epsilon for one N (:func:`solve_point` with
an epsilon bound), classified for the epsilon method (:mod:`tmpopt.design.front.epsilon`).
Three kinds of task: a warm-started chain of epsilons (:func:`chain_task`), and a
re-solve of one epsilon from several starts (:func:`resolve_task`), used to repair a
point of the front that a design the run has seen dominates, or that failed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

from tmpopt.design.front import epsilon as eps_method
from tmpopt.design.search.results import DesignPoint
from tmpopt.design.search.solve import solve_point
from tmpopt.model.design import Design


def outcome_of(point: DesignPoint, epsilon: float) -> eps_method.Outcome:
    """Classify a design solve for the epsilon method."""
    if point.success and not point.reaches_epsilon:
        status, message = eps_method.INFEASIBLE, point.message
    elif point.success:
        status, message = eps_method.OPTIMAL, point.message
    elif point.ipopt_status == "Infeasible_Problem_Detected":
        status = eps_method.INFEASIBLE
        message = "IPOPT found clearance >= epsilon locally infeasible"
    elif point.converged:
        status, message = eps_method.NOT_VERIFIED, point.message
    else:
        status, message = eps_method.FAILED, point.message
    ok = status == eps_method.OPTIMAL
    return eps_method.Outcome(
        epsilon=epsilon,
        primary=point.airtime_s if ok else math.nan,
        secondary=point.clearance_m if ok else math.nan,
        status=status,
        message=message,
        warm=(point.design, point.warm) if ok else None,
        # The simulation (dense output) and the warm start (in ``warm``) stay out of the
        # payload: they are large and would travel back from every worker.
        payload=replace(point, warm=None, simulation=None),
    )


def nearest_seed(seeds, epsilon: float) -> Design | None:
    """The seed with the longest air-time among those reaching clearance >= epsilon."""
    reaching = [s for s in seeds if s[2] >= epsilon]
    return max(reaching, key=lambda s: s[1])[0] if reaching else None


@dataclass(frozen=True)
class ChainTask:
    """One chain of epsilons at one N (a task; its pickle is its journal key), with the
    NSGA-II seeds ``(design, airtime, clearance)`` at that N to start from."""

    problem: Any
    N: int
    chain: Any  # an epsilon_method Chain
    seeds: tuple


@dataclass(frozen=True)
class ResolveTask:
    """One epsilon re-solved from every start given: ``warm_starts`` are ``(N, design,
    WarmStart)`` of the neighbouring epsilons' optima, ``cold_starts`` ``(N, design)`` of
    designs the run has seen (solved from their simulated jump)."""

    problem: Any
    epsilon: float
    warm_starts: tuple
    cold_starts: tuple


def chain_task(task: ChainTask) -> list[eps_method.Outcome]:
    """Solve one chain of epsilons at one N, each from the last optimum."""
    problem, N, chain, seeds = task.problem, task.N, task.chain, task.seeds

    def solve(epsilon, warm):
        design, warm_start = warm
        start = nearest_seed(seeds, epsilon) or design
        # IPOPT starts from the neighbour's solution; if that fails, solve_point
        # starts again from the simulated jump of the nearest seed.
        point = solve_point(problem, N, "airtime", start, epsilon=epsilon, warm=warm_start)
        return outcome_of(point, epsilon)

    return eps_method.run_chain(solve, chain)


def resolve_task(task: ResolveTask) -> list[tuple[int, eps_method.Outcome]]:
    """Re-solve one epsilon from every start of the task; ``(N, outcome)`` for each."""
    problem, epsilon = task.problem, task.epsilon
    warm_starts, cold_starts = task.warm_starts, task.cold_starts
    outcomes = []
    for N, design, warm in warm_starts:
        point = solve_point(problem, N, "airtime", design, epsilon=epsilon, warm=warm)
        outcomes.append((N, outcome_of(point, epsilon)))
    for N, design in cold_starts:
        point = solve_point(problem, N, "airtime", design, epsilon=epsilon)
        outcomes.append((N, outcome_of(point, epsilon)))
    return outcomes
