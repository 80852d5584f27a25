"""The epsilon-constraint method for two objectives, independent of the TMP model.

Maximise a primary objective f1 subject to a secondary one f2 >= epsilon, for
epsilon on a grid between the two single-objective optima. This module plans
the sweep, runs it as warm-started chains, and judges the result
(non-dominance, hypervolume, knee); the caller supplies ``solve(epsilon, warm)``.
The same code traces the TMP front (:mod:`tmpopt.pareto`) and the analytic toy
front of the tests.

Conventions: both objectives are maximised; an :class:`Outcome` carries the
verified values ``primary`` (f1) and ``secondary`` (f2).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

#: The solve found a verified optimum at this epsilon.
OPTIMAL = "optimal"
#: No point reaches f2 >= epsilon (not a solver failure).
INFEASIBLE = "infeasible_epsilon"
#: The solver did not converge.
FAILED = "solver_failed"
#: The solver converged but the independent check (the simulator) disagreed.
NOT_VERIFIED = "not_verified"

#: Two front points are distinct when they differ by more than this in either [s or m].
DISTINCT_TOL = 1e-6


@dataclass(frozen=True)
class Outcome:
    """The result of one epsilon-constrained solve.

    Attributes
    ----------
    epsilon : float
        The bound on the secondary objective.
    primary, secondary : float
        Verified values of f1 and f2 (NaN unless ``status`` is OPTIMAL).
    status : str
        OPTIMAL, INFEASIBLE, FAILED or NOT_VERIFIED.
    message : str
        What happened, for the report.
    warm : object
        Whatever ``solve`` accepts to warm-start the next solve.
    payload : object
        The caller's full result (e.g. a :class:`tmpopt.design.DesignPoint`).
    """

    epsilon: float
    primary: float
    secondary: float
    status: str
    message: str = ""
    warm: Any = None
    payload: Any = None

    @property
    def optimal(self) -> bool:
        """Whether the solve ended optimal (its status is OPTIMAL)."""
        return self.status == OPTIMAL


def epsilon_grid(low: float, high: float, points: int) -> np.ndarray:
    """``points`` equally spaced epsilons from ``low`` to ``high``, both included."""
    if points < 2:
        raise ValueError(f"an epsilon sweep needs at least 2 points, got {points}")
    return np.linspace(low, high, points)


@dataclass(frozen=True)
class Chain:
    """Epsilons solved one after the other, each warm-started from the previous optimum."""

    anchor: Outcome
    epsilons: tuple[float, ...]


def plan_chains(
    epsilons: Sequence[float], primary_optimum: Outcome, secondary_optimum: Outcome
) -> tuple[list[Outcome], list[Chain]]:
    """Split an epsilon grid into what needs no solve and two warm-started chains.

    Parameters
    ----------
    epsilons : sequence of float
        Ascending bounds on f2.
    primary_optimum : Outcome
        The maximum of f1 (without the epsilon constraint); its f2 value is the
        largest epsilon at which the constraint is inactive.
    secondary_optimum : Outcome
        The maximum of f2 found; no epsilon above its f2 value is reachable.

    Returns
    -------
    settled : list of Outcome
        Epsilons decided without a solve: at or below ``primary_optimum.secondary``
        the answer is the f1 optimum itself; at ``secondary_optimum.secondary`` it
        is the f2 optimum; above it the epsilon is infeasible.
    chains : list of Chain
        The epsilons strictly between: the lower half ascending from the f1 optimum,
        the upper half descending from the f2 optimum (each starts near its anchor,
        and the two can run in parallel).
    """
    low, high = primary_optimum.secondary, secondary_optimum.secondary
    settled: list[Outcome] = []
    interior: list[float] = []
    for eps in (float(e) for e in epsilons):
        if eps <= low:
            settled.append(
                replace(
                    primary_optimum,
                    epsilon=eps,
                    message="the epsilon constraint is inactive: the primary optimum",
                )
            )
        elif eps == high:
            settled.append(replace(secondary_optimum, epsilon=eps))
        elif eps > high:
            settled.append(
                Outcome(
                    eps,
                    np.nan,
                    np.nan,
                    INFEASIBLE,
                    f"epsilon {eps:.6g} exceeds the highest secondary value found, {high:.6g}",
                )
            )
        else:
            interior.append(eps)
    half = (len(interior) + 1) // 2
    chains = []
    if interior[:half]:
        chains.append(Chain(primary_optimum, tuple(interior[:half])))
    if interior[half:]:
        chains.append(Chain(secondary_optimum, tuple(reversed(interior[half:]))))
    return settled, chains


def run_chain(solve: Callable[[float, Any], Outcome], chain: Chain) -> list[Outcome]:
    """Solve a chain's epsilons in order, warm-starting each from the last optimum.

    ``solve(epsilon, warm)`` returns an :class:`Outcome`. In an ascending chain,
    once an epsilon is infeasible every larger one is too (the feasible set only
    shrinks), and those are reported without a solve.
    """
    warm = chain.anchor.warm
    ascending = len(chain.epsilons) < 2 or chain.epsilons[1] > chain.epsilons[0]
    outcomes: list[Outcome] = []
    infeasible_from: float | None = None
    for eps in chain.epsilons:
        if infeasible_from is not None:
            outcomes.append(
                Outcome(
                    eps,
                    np.nan,
                    np.nan,
                    INFEASIBLE,
                    f"infeasible because the smaller epsilon {infeasible_from:.6g} already was",
                )
            )
            continue
        outcome = solve(eps, warm)
        outcomes.append(outcome)
        if outcome.optimal:
            warm = outcome.warm
        elif outcome.status == INFEASIBLE and ascending:
            infeasible_from = eps
    return outcomes


def non_dominated(values: np.ndarray, keep_duplicates: bool = False) -> np.ndarray:
    """Mask of the rows of ``values`` (n x 2, both maximised) that no other row dominates.

    Exact duplicates keep their first occurrence only, or all of them with
    ``keep_duplicates`` (designs ranked, not a front merged); NaN rows are never on the
    front.

    A row is dominated when another has a larger first value and a second value at least
    as large, or the same first value and a larger second one: one sort by the first
    value and a running maximum of the second, O(n log n). (Comparing each row with all
    the others took 7.0 s of ``tmpopt pareto``'s 24.9 s on the thesis problem, over its
    8000 screened and NSGA-II designs.)
    """
    values = np.asarray(values, dtype=float).reshape(-1, 2)
    keep = np.zeros(len(values), dtype=bool)
    rows = np.flatnonzero(~np.isnan(values).any(axis=1))
    if not len(rows):
        return keep
    order = rows[np.argsort(-values[rows, 0], kind="stable")]
    first, second = values[order, 0], values[order, 1]
    new_group = np.r_[True, first[1:] != first[:-1]]  # groups of equal first values
    group = np.cumsum(new_group) - 1
    group_best = np.maximum.reduceat(second, np.flatnonzero(new_group))
    # The best second value of the groups with a larger first value (NaN: none).
    ahead = np.r_[np.nan, np.maximum.accumulate(group_best)[:-1]]
    dominated = (ahead[group] >= second) | (second < group_best[group])
    keep[order[~dominated]] = True
    if not keep_duplicates:
        seen = set()
        for i in np.flatnonzero(keep):  # a duplicate of a kept row is kept too: in order
            key = (float(values[i, 0]), float(values[i, 1]))
            keep[i] = key not in seen
            seen.add(key)
    return keep


def hypervolume(values: np.ndarray, reference: Sequence[float]) -> float:
    """Area dominated by a set of points (both objectives maximised) above ``reference``.

    Exact in two dimensions: the union of the rectangles spanned by each point and
    the reference point. Points not above the reference in both objectives add nothing.
    """
    values = np.asarray(values, dtype=float).reshape(-1, 2)
    ref = np.asarray(reference, dtype=float)
    points = values[np.all(values > ref, axis=1)]
    if not len(points):
        return 0.0
    points = points[np.argsort(-points[:, 0])]  # by f1, descending
    area, best_f2 = 0.0, ref[1]
    for f1, f2 in points:
        if f2 > best_f2:
            area += (f1 - ref[0]) * (f2 - best_f2)
            best_f2 = f2
    return float(area)


def knee_index(values: np.ndarray) -> int | None:
    """The knee of a front: the point farthest from the line through its two ends.

    Both objectives are first scaled to [0, 1] over the front, so the knee does not
    depend on units. None for fewer than three points.
    """
    values = np.asarray(values, dtype=float).reshape(-1, 2)
    if len(values) < 3:
        return None
    span = values.max(axis=0) - values.min(axis=0)
    scaled = (values - values.min(axis=0)) / np.where(span > 0, span, 1.0)
    a, b = scaled[np.argmax(scaled[:, 0])], scaled[np.argmax(scaled[:, 1])]
    direction = (b - a) / max(np.linalg.norm(b - a), 1e-300)
    offsets = scaled - a
    distance = np.abs(offsets[:, 0] * direction[1] - offsets[:, 1] * direction[0])
    return int(np.argmax(distance))


def distinct_count(values) -> int:
    """How many of the (air-time, clearance) rows differ by more than DISTINCT_TOL."""
    kept: list[np.ndarray] = []
    for v in np.asarray(values, float).reshape(-1, 2):
        if all(np.max(np.abs(v - k)) > DISTINCT_TOL for k in kept):
            kept.append(v)
    return len(kept)
