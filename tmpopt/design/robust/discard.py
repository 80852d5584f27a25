"""Sampling and discarding: the robust NLP solved while scenarios at the extension limit go.

**Discarding** (``scatter.discard``, sampling-and-discarding after Campi and Garatti, 2011):
every scenario must keep the extension limit (``solver.max_fold_state``), as the nominal
jump does, and one stiff draw at the limit can hold every other jumper back. The robust
NLP may discard up to ``discard`` scenarios. A discarded scenario gets weight zero in the
statistic and the model's own limit (:data:`DISCARDED_FOLD_STATE`) instead of the
extension limit. First discarded are the scenarios whose jump at the start design already
leaves the extension limit, furthest first; then, after each solve, of the scenarios held
at the limit the one whose limit has the largest price (the sum of its multipliers on the
fold-angle bound), and the NLP is solved again from the last solution. Discarding at the
start saves a solve: at N = 10 from the nominal optimum, 16 scenarios, the robust NLP took
99 iterations (49.0 s) with scenario 15 discarded at the start, and 227 (110.6 s) with it
discarded after a first solve (measured in two runs of the all-N command). The scenarios'
weights are NLP parameters, so discarding rebuilds nothing.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from tmpopt.numerics import ipopt

#: A discarded scenario's bound on the fold state: still a jump of the model (Eq. 2.1's
#: force diverges at s = 1), no longer held at the extension limit.
DISCARDED_FOLD_STATE = 0.99999

#: A scenario is held at the extension limit when its peak fold state at the collocation
#: points is this close to it.
AT_LIMIT = 1e-6


@dataclass
class DiscardingRun:
    """The last solve of the robust NLP and what was discarded before it."""

    x: np.ndarray
    p: np.ndarray
    weights: np.ndarray
    discarded: tuple[int, ...]
    objective: float  # the statistic, as the NLP maximises it
    status: str
    iterations: int  # summed over the solves
    solve_time_s: float


def solve_discarding(robust, grid, start, discard: int) -> DiscardingRun:
    """Solve the robust NLP ``robust`` (a :class:`tmpopt.design.robust.nlp.RobustNLP`) from its
    start ``start``, discarding up to ``discard`` scenarios (see the module).

    Discard the scenarios beyond the extension limit at the start (furthest first, at
    most ``discard``) and solve; while fewer than ``discard`` are discarded and a kept
    scenario is held at the limit, discard the highest priced one and solve again from the
    last point."""
    x, ubx = start.x0, start.ubx.copy()
    weights, discarded = np.ones(robust.scenarios), []
    elapsed, iterations = 0.0, 0
    for chosen in start.beyond:
        weights = discard_scenario(robust, chosen, weights, ubx, discarded)
    while True:
        p = robust.parameters(start.columns, weights, start.price)
        began = time.perf_counter()
        solution, stats = ipopt.solve(robust.solver, x0=x, p=p, lbx=start.lbx, ubx=ubx,
                                      lbg=start.lbg, ubg=start.ubg)  # fmt: skip
        elapsed += time.perf_counter() - began
        iterations += int(stats.get("iter_count", 0))
        x = np.asarray(solution["x"]).ravel()
        if len(discarded) == discard or not ipopt.converged(stats["return_status"]):
            break
        chosen = scenario_to_discard(
            robust, grid, x, np.asarray(solution["lam_x"]).ravel(), weights
        )
        if chosen is None:
            break
        weights = discard_scenario(robust, chosen, weights, ubx, discarded)
    return DiscardingRun(x, p, weights, tuple(discarded), float(-solution["f"]),
                         stats["return_status"], iterations, elapsed)  # fmt: skip


def discard_scenario(robust, chosen: int, weights, ubx, discarded: list) -> np.ndarray:
    """Discard a scenario: its weight zero, its fold angles bounded by the model's own
    limit (``ubx`` in place); returns the new weights and appends it to ``discarded``."""
    discarded.append(chosen)
    weights = weights.copy()
    weights[chosen] = 0.0
    own = robust.own_variables(np.arange(ubx.size))[:, chosen]
    ubx[own[robust.theta_rows]] = math.asin(DISCARDED_FOLD_STATE)
    return weights


def scenario_to_discard(robust, grid, x, lam_x, weights) -> int | None:
    """The kept scenario held at the extension limit whose limit is priced highest, or None.

    Held: its peak fold state ``sin(theta)`` within :data:`AT_LIMIT` of the limit. Price:
    the sum of its multipliers on the fold angles' upper bound (positive at an upper bound).
    """
    theta = robust.own_variables(x)[robust.theta_rows]
    price = np.maximum(robust.own_variables(lam_x)[robust.theta_rows], 0.0).sum(axis=0)
    held = (np.sin(theta.max(axis=0)) >= grid.max_fold_state - AT_LIMIT) & (weights > 0)
    if not held.any():
        return None
    return int(np.flatnonzero(held)[np.argmax(price[held])])
