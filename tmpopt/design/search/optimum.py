"""The design optimum over every N: screening, solves, branch hops, a certificate.

N is enumerated (five values in Table 2.2); each N's screening, each (N, start) solve
and each N's branch hopping are independent tasks, run in parallel and journalled for
``--resume``. The stages overlap across N (:func:`tmpopt.runtime.pipeline.run_stages`):
an N's solves start when its own screening is done, while other N are still screened.

The search, per N (each step a set of parallel, journalled tasks):

1. **screen**: ``screen`` Latin-hypercube designs simulated from release to landing
   and ranked by the objective itself, then ``evolution`` simulations of a
   differential evolution from the best of them; the ``starts`` best, a tenth of the
   ranges apart, start the NLP (:func:`tmpopt.design.search.starts.screen_by_simulation`);
2. **solve**: the design NLP from each start, verified by simulation;
3. **hop**: from each N's best optimum, probes in the simulator across the branch
   boundaries around it, and the NLP restarted from any better probe
   (:func:`tmpopt.design.search.branches.hop`);
4. **certify**: the best optimum against every simulated design and a 0.3 %
   perturbation check; a better simulated design is selected and polished instead
   (:func:`tmpopt.design.search.certificate.certify`).

``quick`` is the one-branch search: starts ranked by the ballistic stand-in of the
pre-jump phase, no hops; the certificate's local check still runs.
"""

from __future__ import annotations

import functools
import time
from collections.abc import Sequence
from dataclasses import dataclass, replace

from tmpopt.design.search.branches import HopTask, hop_task
from tmpopt.design.search.certificate import certify
from tmpopt.design.search.options import SearchOptions
from tmpopt.design.search.results import EXTRA, SCREENED, SIMULATED, DesignPoint, DesignResult
from tmpopt.design.search.solve import NOT_SOLVED, solve_point
from tmpopt.design.search.starts import (
    Screening,
    check_bounds_feasible,
    screen_by_simulation,
    screened_starts,
    start_designs,
)
from tmpopt.errors import ProblemError
from tmpopt.model.design import Design
from tmpopt.model.design import N_values as N_values_of
from tmpopt.model.problem import Problem
from tmpopt.numerics.nlp.jump_nlp import Grid, problem_jump_nlp
from tmpopt.numerics.simulate import prepare as prepare_simulator
from tmpopt.runtime.pipeline import Stage, run_stages

#: Reserve starts per N of the quick search (replacing starts that do not jump).
QUICK_RESERVES = 6


@dataclass(frozen=True)
class SolveTask:
    """One start's NLP solve at one N (a task for the workers; its pickle is its journal
    key, so equal tasks are one entry across ``--resume``)."""

    problem: Problem
    N: int
    objective: str
    index: int  # the start's number within the N
    start: Design
    reserves: tuple[Design, ...]  # replacements for a start whose jump is not completed
    origin: str


@dataclass(frozen=True)
class ScreenTask:
    """The screening of one N by simulation (:func:`screen_by_simulation`'s arguments)."""

    problem: Problem
    N: int
    objectives: tuple[str, ...]
    count: int
    samples: int
    seed: int
    evolution: int


@dataclass(frozen=True)
class BallisticTask:
    """The quick search's screening of one N by the ballistic stand-in."""

    problem: Problem
    N: int
    objective: str
    count: int
    samples: int
    seed: int


def _solve_task(task: SolveTask) -> DesignPoint:
    """One start's NLP solve; a start whose jump the NLP's own simulation does not
    complete is replaced by the next reserve, never counted as a start."""
    problem, N, objective, index, origin = (task.problem, task.N, task.objective, task.index,
                                            task.origin)  # fmt: skip
    start, reserves = task.start, task.reserves
    point = None
    for design in (start, *reserves):
        point = replace(
            solve_point(problem, N, objective, design, start_index=index), origin=origin
        )
        if point.ipopt_status != NOT_SOLVED:
            return point
    return point


def _screen_task(task: ScreenTask) -> Screening:
    t = task
    return screen_by_simulation(t.problem, t.N, t.objectives, t.count, t.samples, t.seed,
                                t.evolution)  # fmt: skip


def _ballistic_task(task: BallisticTask) -> tuple[list[Design], list[Design]]:
    """The quick search's starts by the ballistic stand-in, and reserves after them."""
    t = task
    ranked = screened_starts(t.problem, t.N, t.objective, t.count + QUICK_RESERVES, t.samples,
                             t.seed)  # fmt: skip
    return ranked[: t.count], ranked[t.count :]


def solve_design(
    problem: Problem,
    objective: str | None = None,
    options: SearchOptions | None = None,
    *,
    extra_starts: dict[int, Sequence[Design]] | None = None,
    starts_per_N: dict[int, Sequence[Design]] | None = None,
    screenings: Sequence[Screening] | None = None,
    screen_objectives: Sequence[str] | None = None,
    **overrides,
) -> DesignResult:
    """Maximise air-time or clearance over the design bounds, N by enumeration.

    The search runs in the stages of the module's description; ``quick`` is the
    one-branch search (starts ranked by the ballistic stand-in, no hops).

    Parameters
    ----------
    problem : Problem
    objective : {"airtime", "clearance"}, optional
        Defaults to the problem's ``objective``.
    options : SearchOptions, optional
        The starts, screening, seed, evolution, N, workers, scheduler, bars and journal
        (:class:`~tmpopt.design.search.options.SearchOptions`; default its defaults).
    **overrides
        Any of those fields as a keyword (``starts=2, workers=1``), over ``options``.
    extra_starts, starts_per_N : dict, optional
        More start designs per N, solved after the screened ones (e.g. NSGA-II's
        best); or the start designs of each N, given instead of screening for them.
    screenings : sequence of Screening, optional
        The screenings of every N made before (e.g. once for both objectives of a front).
    screen_objectives : sequence of str, optional
        The objectives the screening chooses starts for (default: ``objective`` alone);
        the result's ``screenings`` can then start another objective's search.

    Returns
    -------
    DesignResult
        Every local optimum; ``selected`` is the best verified design (None if none
        verified), ``certificate`` its evidence, ``stage_times_s`` the wall time of
        each stage, from its first task to its last result (the stages overlap, so
        the times add up to more than the whole).
    """
    began = time.perf_counter()
    o = (options or SearchOptions()).with_overrides(**overrides)
    objective = objective or problem.objective
    _check_options(objective, o.starts)
    N_list = N_values_of(problem) if o.N_values is None else list(o.N_values)
    check_bounds_feasible(problem)
    times: dict[str, float] = {}
    build = functools.partial(_build, problem, times)
    search = _Search(problem, objective, o.starts, o.screen, o.seed, o.evolution,
                     extra_starts or {}, tuple(screen_objectives or (objective,)))  # fmt: skip
    stages = search.stages(o.quick, starts_per_N, screenings, build, times)
    # The NLP is built while the screening's workers run (the solves fork after it).
    meanwhile = build if search.screened else None
    results = run_stages(stages, N_list, o.workers, o.progress, o.scheduler, o.journal,
                         meanwhile, times)  # fmt: skip
    points, samples = search.collected(N_list, results)
    selected, certificate, extra = _certify(problem, objective, points, samples, times)
    points += extra
    wall = time.perf_counter() - began
    return DesignResult(objective, tuple(points), selected, wall, certificate=certificate,
                        stage_times_s=times, samples=tuple(samples),
                        screenings=search.screenings_of(N_list, results))  # fmt: skip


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


class _Search:
    """The stages of one search (:func:`solve_design`): each N's screening, its solves
    from the starts the screening (or the caller) gave, and its branch hops."""

    def __init__(self, problem, objective, starts, screen, seed, evolution, extra_starts,
                 screen_objectives):  # fmt: skip
        self.problem, self.objective, self.starts = problem, objective, starts
        self.screen, self.seed, self.evolution = screen, seed, evolution
        self.extra_starts, self.screen_objectives = extra_starts, screen_objectives
        self.screened = ""  # the screening stage's name; "" when the starts are given
        self.starts_per_N, self.screenings, self.plain = None, {}, None

    def stages(self, quick: bool, starts_per_N, screenings, build, times: dict) -> list[Stage]:
        """The search's stages: the screening (unless the starts are given: then the NLP
        is built now), the solves and (unless ``quick``) the branch hops."""
        if starts_per_N is None and screenings is None and self.screen > 0:
            if not quick:
                clock = time.perf_counter()
                prepare_simulator(self.problem)  # compiled once here, not in each worker
                times["compile"] = time.perf_counter() - clock
            stages = [self._screen_stage(quick)]
        else:  # the starts are given: starts_per_N, the screenings made before, or neither
            build()
            self.starts_per_N = starts_per_N
            self.screenings = {s.N: s for s in screenings or ()}
            stages = []
        return [*stages, self._solve_stage(), *([] if quick else [self._hop_stage()])]

    def _stage(self, name, function, tasks, description=None, remote=True) -> Stage:
        return Stage(name, function, tasks, description, remote, f"{name}-{self.objective}")

    def _screen_stage(self, quick: bool) -> Stage:
        """The screening of each N: simulated (``quick``: by the ballistic stand-in)."""
        problem, objective = self.problem, self.objective
        if quick:
            self.screened = "screen-ballistic"
            return self._stage(self.screened, _ballistic_task, lambda N, done: [
                BallisticTask(problem, N, objective, self.starts, self.screen, self.seed)
            ], remote=False)  # fmt: skip
        self.screened = "screen"
        return self._stage(self.screened, _screen_task, lambda N, done: [
            ScreenTask(problem, N, tuple(self.screen_objectives), self.starts, self.screen,
                       self.seed, self.evolution)
        ], remote=False)  # fmt: skip

    def starts_of(self, N: int, done: dict) -> tuple[list, list, list]:
        """``(starts, reserves, samples)`` of one N: from its screening (``done``), or the
        given starts, or the screenings made before, or (none of them) the middle of the
        bounds and a plain Latin hypercube."""
        objective = self.objective
        if self.screened == "screen":
            screening = done["screen"][0]
            return screening.starts[objective], screening.reserves[objective], screening.samples
        if self.screened == "screen-ballistic":
            ranked, spare = done["screen-ballistic"][0]
            return ranked, spare, []
        if self.starts_per_N is not None:
            return list(self.starts_per_N.get(N, ())), [], []
        if self.screenings:
            s = self.screenings[N]
            return s.starts[objective], s.reserves[objective], list(s.samples)
        if self.plain is None:  # the same for every N, and it solves a small NLP: once
            self.plain = start_designs(self.problem, self.starts, self.seed)
        return self.plain, [], []

    def screenings_of(self, N_list, results: dict) -> tuple[Screening, ...]:
        """Each N's screening, simulated here or given (none for the other searches)."""
        if self.screened == "screen":
            return tuple(results["screen"][N][0] for N in N_list)
        return tuple(self.screenings[N] for N in N_list if N in self.screenings)

    def collected(self, N_list, results: dict) -> tuple[list, list]:
        """Every solve's point, then every hop's, in N order; and every simulated design,
        the screenings' then the hops' probes."""
        points = [p for N in N_list for p in results["solve"][N]]
        samples = [x for N in N_list for x in self._samples_of(N, results)]
        hopped = [o for N in N_list for o in results.get("hop", {}).get(N, [])]
        points += [p for outcome in hopped for p in outcome.points]
        samples += [s for outcome in hopped for s in outcome.samples]
        return points, samples

    def _samples_of(self, N: int, results: dict) -> list:
        """The simulated designs of N's screening."""
        done = {self.screened: results[self.screened][N]} if self.screened else {}
        return self.starts_of(N, done)[2]

    def _solve_stage(self) -> Stage:
        """Each N's solves: its starts (each with its share of the reserves, which replace
        a start the NLP cannot solve), then its extra starts."""
        return self._stage("solve", _solve_task, self._solve_tasks, f"{self.objective} solves")

    def _solve_tasks(self, N: int, done: dict) -> list[SolveTask]:
        problem, objective = self.problem, self.objective
        designs, spare, _ = self.starts_of(N, done)
        tasks = [
            SolveTask(problem, N, objective, k, design, tuple(spare[k :: len(designs)]), SCREENED)
            for k, design in enumerate(designs)
        ]
        for k, design in enumerate(self.extra_starts.get(N, ()), start=len(designs)):
            tasks.append(SolveTask(problem, N, objective, k, design, (), EXTRA))
        return tasks

    def _hop_stage(self) -> Stage:
        """Branch hopping from each N's best verified optimum, with the N's screening
        samples as further branches to hop to."""
        return self._stage("hop", hop_task, self._hop_tasks, f"{self.objective} branch hops")

    def _hop_tasks(self, N: int, done: dict) -> list[HopTask]:
        verified = [p for p in done["solve"] if p.success]
        if not verified:
            return []
        best = max(verified, key=lambda p: p.value())  # the first of equal ones
        # The task carries the optimum without its arrays (the journal keys hash the task);
        # the samples are the N's screening's, all at N.
        samples = tuple(self.starts_of(N, done)[2])
        point = replace(best, warm=None, simulation=None)
        return [HopTask(self.problem, self.objective, point, samples)]
