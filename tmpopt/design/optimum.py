"""The design optimum over every N: screening, solves, branch hops, a certificate.

N is enumerated (five values in Table 2.2); each N's screening, each (N, start) solve
and each N's branch hopping are independent tasks, run in parallel and journalled for
``--resume``.

The search, per N (each step a set of parallel, journalled tasks):

1. **screen**: ``screen`` Latin-hypercube designs simulated from release to landing
   and ranked by the objective itself, then ``evolution`` simulations of a
   differential evolution from the best of them; the ``starts`` best, a tenth of the
   ranges apart, start the NLP (:func:`tmpopt.design.starts.screen_by_simulation`);
2. **solve**: the design NLP from each start, verified by simulation;
3. **hop**: from each N's best optimum, probes in the simulator across the branch
   boundaries around it, and the NLP restarted from any better probe
   (:func:`tmpopt.design.branches.hop`);
4. **certify**: the best optimum against every simulated design and a 0.3 %
   perturbation check; a better simulated design is selected and polished instead
   (:func:`tmpopt.design.certificate.certify`).

``quick`` is the one-branch search: starts ranked by the ballistic stand-in of the
pre-jump phase, no hops; the certificate's local check still runs.
"""

from __future__ import annotations

import functools
import time
from collections.abc import Iterable, Sequence
from dataclasses import replace

from tmpopt.design.branches import HopOutcome, hop_task
from tmpopt.design.certificate import certify
from tmpopt.design.points import EXTRA, SCREENED, SIMULATED, DesignPoint, DesignResult
from tmpopt.design.solve import NOT_SOLVED, solve_point
from tmpopt.design.starts import (
    Screening,
    check_bounds_feasible,
    screen_by_simulation,
    screened_starts,
    screened_starts_by_objective,
    start_designs,
)
from tmpopt.errors import ProblemError
from tmpopt.model.design import Design
from tmpopt.model.design import N_values as N_values_of
from tmpopt.model.problem import Problem
from tmpopt.numerics.jump_nlp import Grid, problem_jump_nlp
from tmpopt.numerics.simulate import prepare as prepare_simulator
from tmpopt.runtime.parallel import run_tasks

#: Reserve starts per N of the quick search (replacing starts that do not jump).
QUICK_RESERVES = 6


def _solve_task(task) -> DesignPoint:
    """One start's NLP solve; a start whose jump the NLP's own simulation does not
    complete is replaced by the next reserve, never counted as a start."""
    problem, N, objective, index, start, reserves, origin = task
    point = None
    for design in (start, *reserves):
        point = replace(
            solve_point(problem, N, objective, design, start_index=index), origin=origin
        )
        if point.ipopt_status != NOT_SOLVED:
            return point
    return point


def _screen_task(task) -> Screening:
    problem, N, objective, count, samples, seed, evolution = task
    return screen_by_simulation(problem, N, (objective,), count, samples, seed, evolution)


def _ballistic_task(task) -> tuple[list[Design], list[Design]]:
    """The quick search's starts by the ballistic stand-in, and reserves after them."""
    problem, N, objective, count, samples, seed = task
    ranked = screened_starts(problem, N, objective, count + QUICK_RESERVES, samples, seed)
    return ranked[:count], ranked[count:]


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
    quick: bool = False,
    evolution: int = 300,
    screenings: Sequence[Screening] | None = None,
) -> DesignResult:
    """Maximise air-time or clearance over the design bounds, N by enumeration.

    The search runs in the stages of the module's description; ``quick`` is the
    one-branch search (starts ranked by the ballistic stand-in, no hops).

    Parameters
    ----------
    problem : Problem
    objective : {"airtime", "clearance"}, optional
        Defaults to the problem's ``objective``.
    starts, screen, evolution : int
        NLP start designs per N; designs screened per N (0: the middle of the bounds
        and a plain Latin hypercube); simulations of the differential evolution per N.
    seed : int
        Seed of the samples.
    workers, scheduler : optional
        Worker processes (default: the cores), or a Dask scheduler address to solve on.
    progress, journal : optional
        A ``ProgressFactory`` for the bars; a ``Journal`` that stores each finished task
        and skips those it holds (``--resume``).
    N_values : iterable of int, optional
        Defaults to every N within ``design.N``.
    extra_starts, starts_per_N : dict, optional
        More start designs per N, solved after the screened ones (e.g. NSGA-II's
        best); or the start designs of each N, given instead of screening for them.
    quick : bool
        The one-branch search.
    screenings : sequence of Screening, optional
        The screenings of every N made before (e.g. once for both objectives of a front).

    Returns
    -------
    DesignResult
        Every local optimum; ``selected`` is the best verified design (None if none
        verified), ``certificate`` its evidence, ``stage_times_s`` the wall time of
        each stage.
    """
    began = time.perf_counter()
    objective = objective or problem.objective
    _check_options(objective, starts)
    N_list = N_values_of(problem) if N_values is None else list(N_values)
    check_bounds_feasible(problem)
    times: dict[str, float] = {}
    run = _Stages(workers, progress, scheduler, journal, objective, times)
    build = functools.partial(_build, problem, times)
    per_N, reserves, samples = _starts(problem, objective, N_list, starts, screen, seed,
                                       evolution, quick, starts_per_N, screenings, run,
                                       build)  # fmt: skip
    tasks = _solve_tasks(problem, objective, N_list, per_N, reserves, extra_starts or {})
    points = run.stage("solve", _solve_task, tasks, f"{objective} solves")
    if not quick:
        hopped = _hop(problem, objective, points, samples, run)
        points += [p for outcome in hopped for p in outcome.points]
        samples += [s for outcome in hopped for s in outcome.samples]
    selected, certificate, extra = _certify(problem, objective, points, samples, times)
    points += extra
    wall = time.perf_counter() - began
    return DesignResult(objective, tuple(points), selected, wall, certificate=certificate,
                        stage_times_s=times, samples=tuple(samples))  # fmt: skip


def _build(problem, times: dict) -> None:
    """Build the problem's NLP (timed in ``times``): before the solves fork, which inherit
    it, and while the screening's workers run, so that the second core does not stand idle
    for the build's 1.5-2.5 s."""
    clock = time.perf_counter()
    problem_jump_nlp(problem, Grid.from_problem(problem))
    times["build"] = time.perf_counter() - clock


def _check_options(objective: str, starts: int) -> None:
    """Refuse an unknown objective or no starts (ProblemError)."""
    if objective not in ("airtime", "clearance"):
        raise ProblemError(f"objective must be 'airtime' or 'clearance', got {objective!r}")
    if starts < 1:
        raise ProblemError(f"--starts must be at least 1, got {starts}")


def _solve_tasks(problem, objective, N_list, per_N, reserves, extra_starts) -> list[tuple]:
    """The solve tasks: each N's screened starts (each with its share of the reserves,
    which replace a start the NLP cannot solve), then its extra starts."""
    tasks = []
    for N, designs in zip(N_list, per_N, strict=True):
        spare = reserves.get(N, [])
        for k, design in enumerate(designs):
            tasks.append(
                (problem, N, objective, k, design, tuple(spare[k :: len(designs)]), SCREENED)
            )
        for k, design in enumerate(extra_starts.get(N, ()), start=len(designs)):
            tasks.append((problem, N, objective, k, design, (), EXTRA))
    return tasks


def _certify(problem, objective, points, samples, times):
    """Certify the best verified optimum against the simulated designs (no selection
    when none verified). Returns the selection, its certificate and the points the
    certificate adds (its polishes, and the selection when it is a simulated design)."""
    verified = [p for p in points if p.success]
    if not verified:
        return None, None, []
    clock = time.perf_counter()
    best = max(verified, key=lambda p: p.value(objective))
    selected, extra, certificate = certify(problem, best, samples, objective)
    if selected.origin == SIMULATED:
        extra = [*extra, selected]
    times["certify"] = time.perf_counter() - clock
    return selected, certificate, extra


def _starts(
    problem, objective, N_list, starts, screen, seed, evolution, quick, starts_per_N,
    screenings, run, build,
):  # fmt: skip
    """The start designs of each N, their reserves, and the screening's simulated designs;
    ``build()`` is called on the way, while the screening's workers run if there is one."""
    screen_tasks = [(problem, N, objective, starts, screen, seed) for N in N_list]
    if starts_per_N is not None:
        build()
        return [list(starts_per_N.get(N, ())) for N in N_list], {}, []
    if screenings is None and screen > 0 and not quick:
        clock = time.perf_counter()
        prepare_simulator(problem)  # compiled once here, not in each forked worker
        run.times["compile"] = time.perf_counter() - clock
        screenings = run.stage(
            "screen", _screen_task, [(*task, evolution) for task in screen_tasks],
            meanwhile=build,
        )  # fmt: skip
    elif screenings is not None or screen <= 0:
        build()
    if screenings is not None:
        by_N = {s.N: s for s in screenings}
        return (
            [by_N[N].starts[objective] for N in N_list],
            {N: by_N[N].reserves[objective] for N in N_list},
            [x for N in N_list for x in by_N[N].samples],
        )
    if screen > 0:
        ranked = run.stage("screen-ballistic", _ballistic_task, screen_tasks, meanwhile=build)
        reserves = {N: spare for N, (_, spare) in zip(N_list, ranked, strict=True)}
        return [starts_of_N for starts_of_N, _ in ranked], reserves, []
    return [start_designs(problem, starts, seed)] * len(N_list), {}, []


def _hop(problem, objective, points, samples, run) -> list[HopOutcome]:
    """Branch hopping from each N's best verified optimum (a task per N), with the N's
    screening samples as further branches to hop to."""
    best: dict[int, DesignPoint] = {}
    for point in points:
        if point.success and (point.N not in best or point.value() > best[point.N].value()):
            best[point.N] = point
    # The task carries the optimum without its arrays (the journal keys hash the task).
    tasks = [
        (
            problem,
            objective,
            replace(p, warm=None, simulation=None),
            tuple(s for s in samples if s.N == p.N),
        )
        for p in best.values()
    ]
    return run.stage("hop", hop_task, tasks, f"{objective} branch hops")


class _Stages:
    """Runs each stage's tasks with the search's workers and journal, and times it."""

    def __init__(self, workers, progress, scheduler, journal, objective, times):
        self.workers, self.progress, self.scheduler = workers, progress, scheduler
        self.journal, self.objective, self.times = journal, objective, times

    def stage(self, name, function, tasks, description=None, meanwhile=None) -> list:
        clock = time.perf_counter()
        results = run_tasks(
            function,
            tasks,
            self.workers,
            self.progress if description else None,
            self.scheduler if name in ("solve", "hop") else None,
            journal=self.journal,
            stage=f"{name}-{self.objective}",
            description=description,
            meanwhile=meanwhile,
        )
        self.times[name] = self.times.get(name, 0.0) + time.perf_counter() - clock
        return results
