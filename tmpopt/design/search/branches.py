"""Branch hopping: from a verified NLP optimum to a better branch the simulator can see.

The design NLP converges to the best design on the landing branch of its start. After
each N's best verified optimum, :func:`hop` probes its neighbourhood in the simulator
(:func:`tmpopt.design.search.samples.probe`, steps of 0.3 % to 10 % of each range, across the
branch boundaries the optimum sits on) and restarts the NLP from the best probe that
beats it. The loop ends when no probe improves, or when the NLP started from a better
probe does not reach it (the certificate then selects that design; see
:mod:`tmpopt.design.search.certificate`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

from tmpopt.design.search.results import HOPPED, DesignPoint
from tmpopt.design.search.samples import Sample, probe
from tmpopt.design.search.solve import solve_point

#: Branch hops per N before the loop stops (each is one NLP solve).
MAX_HOPS = 4


def improvement_tolerance(problem, objective: str) -> float:
    """Smaller differences are within the simulator's agreement with the NLP [s or m]:
    the verification tolerance of the objective."""
    solver = problem.solver
    return solver.verify_airtime_s if objective == "airtime" else solver.verify_clearance_m


@dataclass(frozen=True)
class HopOutcome:
    """What hopping from one optimum found.

    Attributes
    ----------
    best : DesignPoint
        The best verified optimum after hopping (the one it began from if none beat it).
    points : tuple of DesignPoint
        The NLP solves started from probes, whether they improved or not.
    samples : tuple of Sample
        Every probe whose jump completed.
    """

    best: DesignPoint
    points: tuple[DesignPoint, ...]
    samples: tuple[Sample, ...]


def hop(problem, point: DesignPoint, objective: str, seen: Sequence[Sample] = ()) -> HopOutcome:
    """Probe around a verified optimum and restart the NLP from any better probe.

    Parameters
    ----------
    problem : Problem
    point : DesignPoint
        A verified optimum (``success``).
    objective : {"airtime", "clearance"}
    seen : sequence of Sample
        Designs at the same N simulated before (the screening's): one better than the
        optimum is a branch to hop to as well.

    Returns
    -------
    HopOutcome
    """
    tol = improvement_tolerance(problem, objective)
    current, points, samples = point, [], []
    pool = list(seen)
    for _ in range(MAX_HOPS):
        probes = probe(problem, current.N, current.design)
        samples += probes
        pool += probes
        better = [s for s in pool if s.value(objective) > current.value(objective) + tol]
        if not better:
            break
        target = max(better, key=lambda s: s.value(objective))
        pool.remove(target)  # each simulated design starts the NLP at most once
        solved = solve_point(
            problem, current.N, objective, target.design, start_index=point.start_index
        )
        solved = replace(solved, origin=HOPPED)
        points.append(solved)
        if not (solved.success and solved.value(objective) > current.value(objective) + tol):
            break
        current = solved
    return HopOutcome(current, tuple(points), tuple(samples))


@dataclass(frozen=True)
class HopTask:
    """Branch hopping from one N's best optimum (a task; its pickle is its journal key):
    the optimum without its arrays, and the N's screening samples to hop to."""

    problem: Any
    objective: str
    point: Any
    seen: tuple


def hop_task(task: HopTask) -> HopOutcome:
    """:func:`hop` as a task of :func:`tmpopt.runtime.parallel.run_tasks`."""
    return hop(task.problem, task.point, task.objective, task.seen)
