"""The design optimum over every N: screening, solves from several starts, the best.

N is enumerated (five values in Table 2.2); each N's screening and each (N, start)
solve are independent tasks, run in parallel and journalled for ``--resume``.
"""

from __future__ import annotations

import time
from collections.abc import Iterable, Sequence

from tmpopt.design.points import DesignPoint, DesignResult
from tmpopt.design.solve import solve_point
from tmpopt.design.starts import (
    check_bounds_feasible,
    screened_starts,
    screened_starts_by_objective,
    start_designs,
)
from tmpopt.errors import ProblemError
from tmpopt.model.design import Design
from tmpopt.model.problem import Problem
from tmpopt.numerics.jump_nlp import Grid, problem_jump_nlp
from tmpopt.runtime.parallel import default_workers, run_tasks


def _solve_task(task) -> DesignPoint:
    problem, N, objective, index, start = task
    return solve_point(problem, N, objective, start, start_index=index)


def _screen_task(task) -> list[Design]:
    problem, N, objective, count, samples, seed = task
    return screened_starts(problem, N, objective, count, samples, seed)


def screen_task_both(task) -> dict[str, list[Design]]:
    """:func:`screened_starts_by_objective` for both objectives, as a task."""
    problem, N, count, samples, seed = task
    return screened_starts_by_objective(problem, N, ("airtime", "clearance"), count, samples, seed)


def solve_design(
    problem: Problem,
    objective: str | None = None,
    *,
    starts: int = 3,
    screen: int = 300,
    seed: int = 0,
    workers: int | None = None,
    N_values: Iterable[int] | None = None,
    progress=None,
    extra_starts: dict[int, Sequence[Design]] | None = None,
    scheduler: str | None = None,
    starts_per_N: dict[int, Sequence[Design]] | None = None,
    journal=None,
) -> DesignResult:
    """Maximise air-time or clearance over the design bounds, N by enumeration.

    Parameters
    ----------
    problem : Problem
    objective : {"airtime", "clearance"}, optional
        Defaults to the problem's ``objective``.
    starts : int
        NLP start designs per N.
    screen : int
        Latin-hypercube designs screened per N by the cheap ballistic stand-in of the
        objective; the ``starts`` best start the NLP (:func:`screened_starts`). With 0,
        the starts are the middle of the bounds and a plain Latin hypercube sample.
    seed : int
        Seed of the samples.
    workers : int, optional
        Worker processes (default: the available cores).
    N_values : iterable of int, optional
        Defaults to every N within ``design.N``.
    progress : tmpopt.runtime.progress.ProgressFactory, optional
        Shows the solves as they finish.
    extra_starts : dict, optional
        More start designs per N (e.g. NSGA-II's best), solved after the screened ones.
    scheduler : str, optional
        Dask scheduler address to run the solves on (see :func:`tmpopt.parallel.run_tasks`).
    starts_per_N : dict, optional
        The start designs of each N, given instead of screening for them.
    journal : tmpopt.journal.Journal, optional
        Stores each finished screening and solve as it arrives and skips those it
        holds (``--resume``).

    Returns
    -------
    DesignResult
        Every local optimum; ``selected`` is the best verified one (None if none verified).
    """
    began = time.perf_counter()
    objective = objective or problem.objective
    if objective not in ("airtime", "clearance"):
        raise ProblemError(f"objective must be 'airtime' or 'clearance', got {objective!r}")
    if starts < 1:
        raise ProblemError(f"--starts must be at least 1, got {starts}")
    low, high = problem.design.N
    N_list = list(range(low, high + 1)) if N_values is None else list(N_values)
    check_bounds_feasible(problem)
    workers = default_workers() if workers is None else workers
    if starts_per_N is not None:
        per_N = [list(starts_per_N.get(N, ())) for N in N_list]
    elif screen > 0:
        per_N = run_tasks(
            _screen_task,
            [(problem, N, objective, starts, screen, seed) for N in N_list],
            workers,
            journal=journal,
            stage=f"screen-{objective}",
        )
    else:
        per_N = [start_designs(problem, starts, seed)] * len(N_list)
    grid = Grid.from_problem(problem)
    problem_jump_nlp(problem, grid)  # build before forking
    extra_starts = extra_starts or {}
    tasks = [
        (problem, N, objective, k, d)
        for N, designs in zip(N_list, per_N, strict=True)
        for k, d in enumerate([*designs, *extra_starts.get(N, ())])
    ]
    points = run_tasks(
        _solve_task,
        tasks,
        workers,
        progress,
        scheduler,
        journal=journal,
        stage=f"solve-{objective}",
        description=f"{objective} solves",
    )
    verified = [p for p in points if p.success]
    selected = max(verified, key=lambda p: p.value(objective)) if verified else None
    return DesignResult(
        objective=objective,
        points=tuple(points),
        selected=selected,
        wall_time_s=time.perf_counter() - began,
    )
