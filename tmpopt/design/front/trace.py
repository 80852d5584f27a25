"""The air-time / clearance front: NSGA-II seeds, the best ends, exact epsilon sweeps, repair.

1. **seeding**: NSGA-II over the simulator (:mod:`tmpopt.design.nsga2`, a small budget)
   gives a rough front and, for every N, start designs.
2. **ends**: one simulated screening per N for both objectives (with a short evolution
   for each), then the global design search for each objective
   (:func:`tmpopt.design.search.optimum.solve_design`: screened starts, NSGA-II's best, the
   other objective's optima, branch hops, a certificate). The best air-time end (with
   its clearance) and the best clearance end fix the epsilon range.
3. **sweep**: for every N, air-time is maximised subject to clearance >= epsilon
   (:mod:`tmpopt.design.front.epsilon`) in two warm-started chains from the N's own ends.
4. **repair** (:mod:`tmpopt.design.front.repair`): a front point that a verified design
   of the run dominates, and a failed solve, is re-solved from its neighbours and from
   that design; then, while the front has fewer distinct points than asked for, the
   widest gaps get an epsilon of their own.
5. **merge**: every point is verified by the simulator; the points of all N are merged
   by non-dominance; hypervolumes use one reference point.
"""

from __future__ import annotations

import contextlib
import math
import time
from dataclasses import replace

import numpy as np

from tmpopt.design.front import epsilon as eps_method
from tmpopt.design.front import repair
from tmpopt.design.front.epsilon_solve import ChainTask, chain_task, outcome_of
from tmpopt.design.front.results import ParetoResult, SeedFront, SweepEntry
from tmpopt.design.nsga2 import SEEDING_SETTINGS, NSGA2Result, run_nsga2
from tmpopt.design.search.optimum import solve_design
from tmpopt.design.search.options import SearchOptions
from tmpopt.errors import ProblemError, SolveError
from tmpopt.model.problem import Problem
from tmpopt.numerics.nlp.jump_nlp import Grid, problem_jump_nlp
from tmpopt.numerics.simulate import prepare as prepare_simulator
from tmpopt.numerics.simulate import simulate_design
from tmpopt.runtime.parallel import connect, default_workers, run_tasks

__all__ = ["ParetoResult", "SeedFront", "SweepEntry", "hypervolume_reference", "seed_front",
           "trace_front"]  # fmt: skip


def seed_front(problem: Problem, nsga2: NSGA2Result) -> tuple[SeedFront, ...]:
    """NSGA-II's front re-simulated at the reference tolerance, verified ones only."""
    checked = []
    for e in nsga2.front:
        sim = simulate_design(problem, e.N, e.design)
        if sim.success:
            checked.append(SeedFront(e.N, e.design, sim.airtime_s, sim.clearance_m, True))
    values = np.array([[s.airtime_s, s.clearance_m] for s in checked]).reshape(-1, 2)
    keep = eps_method.non_dominated(values)
    front = [s for s, k in zip(checked, keep, strict=True) if k]
    return tuple(sorted(front, key=lambda s: s.clearance_m))


def hypervolume_reference(*fronts: np.ndarray) -> tuple[float, float]:
    """A reference point from the fronts themselves: 10 % of their joint range below
    their joint worst values (both objectives maximised). A comparison across runs
    should give its own fixed point instead (``trace_front(reference=...)``)."""
    joined = np.vstack([np.asarray(f, dtype=float).reshape(-1, 2) for f in fronts])
    low, high = joined.min(axis=0), joined.max(axis=0)
    ref = low - 0.1 * np.where(high > low, high - low, np.abs(low) + 1e-12)
    return float(ref[0]), float(ref[1])


class Run:
    """The workers, scheduler, journal and progress of one front run, and its stage times."""

    def __init__(self, workers, scheduler, journal, progress):
        self.workers, self.scheduler = workers, scheduler
        self.journal, self.progress = journal, progress
        self.times: dict[str, float] = {}

    def tasks(self, function, tasks, stage, description=None, remote=True) -> list:
        return run_tasks(
            function,
            tasks,
            self.workers,
            self.progress if description else None,
            self.scheduler if remote else None,
            self.journal,
            stage=stage,
            description=description,
        )

    @contextlib.contextmanager
    def timed(self, stage):
        """Adds the wall time of the ``with`` block to ``times[stage]``."""
        began = time.perf_counter()
        try:
            yield
        finally:
            self.times[stage] = self.times.get(stage, 0.0) + time.perf_counter() - began


#: A front's search options unless given: two starts per N and objective for each end.
FRONT_OPTIONS = SearchOptions(starts=2)


def trace_front(
    problem: Problem,
    options: SearchOptions | None = None,
    *,
    points: int = 21,
    population: int = 40,
    generations: int = 20,
    reference: tuple[float, float] | None = None,
    **overrides,
) -> ParetoResult:
    """Trace the air-time / clearance front of a problem.

    Parameters
    ----------
    problem : Problem
    points : int
        Distinct front points wanted: the epsilon grid from the clearance of the best
        air-time end to the best clearance has this many values, and gaps are filled
        while the front has fewer distinct points.
    options : SearchOptions, optional
        The seed (of NSGA-II and of the screening: the same seed gives the same front),
        the ends' starts per N and objective, screening and evolution, the N, workers,
        scheduler (for the NLP solves), bars and journal (every finished task, the
        seeding, each screening, solve, hop, chain and re-solve, is stored as it arrives;
        with the journal of an interrupted run only what is missing is computed,
        ``--resume``, and the front is the same). Default :data:`FRONT_OPTIONS`.
    population, generations : int
        NSGA-II budget of the seeding run.
    **overrides
        Any field of the options as a keyword, over ``options``.
    reference : tuple of float, optional
        Hypervolume reference point (air-time [s], clearance [m]); default from the
        fronts (:func:`hypervolume_reference`).

    Returns
    -------
    ParetoResult

    Raises
    ------
    SolveError
        When no air-time optimum verifies for any N.
    """
    o = (options or FRONT_OPTIONS).with_overrides(**overrides)
    _check_options(points, population, generations, o.scheduler)
    workers = default_workers() if o.workers is None else o.workers
    low, high = problem.design.N
    N_list = list(range(low, high + 1)) if o.N_values is None else sorted(set(o.N_values))
    run = Run(workers, o.scheduler, o.journal, o.progress)
    with run.timed("seeding"):
        nsga2 = _seeding(problem, N_list, population, generations, o.seed, run)
    with run.timed("ends"):
        ends = _ends(problem, N_list, nsga2, o, run)
        anchors = _anchors(ends, N_list)
    if not anchors:
        raise SolveError(f"{problem.name}: no air-time optimum verified for any N")
    epsilons = _epsilon_grid(anchors, points)
    with run.timed("sweep"):
        sweep = _sweep(problem, N_list, anchors, epsilons, nsga2, run)
    with run.timed("repair"):
        sweep, repairs, fills, seen = repair.repair_front(
            problem, ends, sweep, nsga2, anchors, points, run
        )
    with run.timed("verification_and_merge"):
        result = _merge(problem, sweep, epsilons, nsga2, reference)
    return _finished(result, run, ends, sweep, repairs, fills, seen)


def _finished(result, run, ends, sweep, repairs, fills, seen) -> ParetoResult:
    """The merged front with the run's accounting: stage times, NLP solves, repairs and
    fills, and how many front points a design of the run dominates (0 once repaired)."""
    nlp_solves = sum(len(r.points) for r in ends.values()) + sum(
        1 for e in sweep if e.point is not None and e.point.iterations > 0
    )
    return replace(
        result,
        stage_times_s=dict(run.times),
        nlp_solves=nlp_solves,
        repairs=repairs,
        fills=fills,
        dominated_by_own_designs=sum(
            1 for e in result.front if repair.dominator(repair.value_of(e), seen) is not None
        ),
    )


def _check_options(points, population, generations, scheduler) -> None:
    """Refuse options no front can be traced with (ProblemError), and an unreachable
    scheduler before the seeding runs."""
    if points < 2:
        raise ProblemError(f"--points must be at least 2, got {points}")
    if population < 2 or generations < 1:
        raise ProblemError("NSGA-II needs a population of at least 2 and one generation")
    if scheduler is not None:
        connect(scheduler).close()  # fail now, not after the NSGA-II seeding


def _epsilon_grid(anchors, points: int) -> np.ndarray:
    """The epsilon grid: ``points`` clearances from the best air-time end's clearance to
    the best clearance end's (one value when the air-time end has the best clearance)."""
    best_airtime = max((a for a, _ in anchors.values()), key=lambda o: (o.primary, o.secondary))
    best_clearance = max((c for _, c in anchors.values()), key=lambda o: (o.secondary, o.primary))
    if best_clearance.secondary > best_airtime.secondary:
        return eps_method.epsilon_grid(best_airtime.secondary, best_clearance.secondary, points)
    # The air-time optimum has the best clearance too: the front is one point.
    return np.array([best_airtime.secondary])


def _seeding(problem, N_list, population, generations, seed, run) -> NSGA2Result:
    prepare_simulator(problem)  # compiled once here, not in each of the front's workers
    seeding = (
        problem.with_updates({"design.N": [min(N_list), max(N_list)]}),
        population,
        population * generations,
        seed,
    )
    key = run.journal.key("nsga2", seeding) if run.journal is not None else None
    found, nsga2 = run.journal.get(key) if run.journal is not None else (False, None)
    if not found:
        nsga2 = run_nsga2(
            seeding[0], population=population, evaluations=seeding[2], seed=seed,
            workers=run.workers, settings=SEEDING_SETTINGS, progress=run.progress,
        )  # fmt: skip
        if run.journal is not None:
            run.journal.put(key, nsga2)
    return nsga2


def _ends(problem, N_list, nsga2, options, run) -> dict:
    """Both single-objective optima by the global search, from one screening per N: the
    air-time search screens for both objectives (its solves start as each N's screening
    ends), and the clearance search starts from those screenings."""
    ends = {}
    for objective in ("airtime", "clearance"):
        extra = {}
        for N in N_list:
            seeds = [nsga2.best(objective, N)]
            extra[N] = [s.design for s in seeds if s is not None]
            if objective == "clearance":  # the air-time ends start the clearance ones too
                extra[N] += [p.design for p in ends["airtime"].points if p.N == N and p.success][:1]
        screenings = ends["airtime"].screenings if objective == "clearance" else None
        ends[objective] = solve_design(
            problem, objective, options.with_overrides(workers=run.workers, N_values=N_list),
            extra_starts=extra, screenings=screenings, screen_objectives=("airtime", "clearance"),
        )  # fmt: skip
    return ends


def _anchors(ends, N_list) -> dict:
    """Per N: the best air-time optimum and the best clearance design, as outcomes."""
    anchors = {}
    for N in N_list:
        at_N = [p for result in ends.values() for p in result.points if p.N == N and p.success]
        airtime = [p for p in at_N if p.objective == "airtime"]
        if airtime:
            best_airtime = max(airtime, key=lambda p: (p.airtime_s, p.clearance_m))
            best_clearance = max(at_N, key=lambda p: (p.clearance_m, p.airtime_s))
            anchors[N] = (
                outcome_of(best_airtime, math.nan),
                outcome_of(best_clearance, math.nan),
            )
    return anchors


def _sweep(problem, N_list, anchors, epsilons, nsga2, run) -> list[SweepEntry]:
    """Every (N, epsilon): settled without a solve, or solved in warm-started chains."""
    sweep: list[SweepEntry] = []
    tasks = []
    for N in N_list:
        if N not in anchors:
            sweep.extend(
                SweepEntry(N, eps_method.Outcome(float(e), math.nan, math.nan, eps_method.FAILED,
                                                 "no verified air-time optimum for this N"))
                for e in epsilons
            )  # fmt: skip
            continue
        settled, chains = eps_method.plan_chains(epsilons, *anchors[N])
        reach = anchors[N][1].secondary
        for o in settled:
            if o.status == eps_method.INFEASIBLE:
                o = replace(
                    o,
                    message=f"clearance >= {o.epsilon * 1e3:.3f} mm is beyond N = {N}: the "
                    f"best clearance found for it is {reach * 1e3:.3f} mm",
                )
            sweep.append(SweepEntry(N, o))
        seeds = [
            (e.design, e.airtime_s, e.clearance_m)
            for e in nsga2.evaluations
            if e.feasible and e.N == N
        ]
        tasks.extend(ChainTask(problem, N, chain, tuple(seeds)) for chain in chains)
    if tasks:  # the chains warm-start: build that solver once, before any fork
        problem_jump_nlp(problem, Grid.from_problem(problem)).warm_solver  # noqa: B018
    chained = run.tasks(chain_task, tasks, "chain", "epsilon chains")
    for task, outcomes in zip(tasks, chained, strict=True):
        sweep.extend(SweepEntry(task.N, o) for o in outcomes)
    return sorted(sweep, key=lambda entry: (entry.N, entry.outcome.epsilon))


def _merge(problem, sweep, epsilons, nsga2, reference) -> ParetoResult:
    front = repair.front_of(sweep)
    front_values = np.array([repair.value_of(e) for e in front]).reshape(-1, 2)
    knee = eps_method.knee_index(front_values)
    seeds = seed_front(problem, nsga2)
    seed_values = np.array([[s.airtime_s, s.clearance_m] for s in seeds]).reshape(-1, 2)
    reference = reference or hypervolume_reference(front_values, seed_values)
    return ParetoResult(
        epsilons=epsilons,
        sweep=tuple(sweep),
        front=tuple(front),
        knee=knee,
        nsga2=nsga2,
        nsga2_front=seeds,
        reference=reference,
        hypervolume_epsilon=eps_method.hypervolume(front_values, reference),
        hypervolume_nsga2=eps_method.hypervolume(seed_values, reference),
        stage_times_s={},
        nlp_solves=0,
    )
