"""The air-time / clearance front: NSGA-II seeds, then exact epsilon-constraint sweeps.

1. NSGA-II over the simulator (:mod:`tmpopt.design.nsga2`, a small budget) gives a rough
   front and, for every N, start designs.
2. The two single-objective optima per N (:func:`tmpopt.design.solve_design`,
   screened starts plus the NSGA-II seeds) fix the epsilon range: from the
   clearance of the best air-time design to the best clearance.
3. For every N, air-time is maximised subject to clearance >= epsilon on that grid
   (:mod:`tmpopt.epsilon`): epsilons below the N's own air-time optimum's clearance
   need no solve, those above the N's best clearance are infeasible for that N,
   and the rest are solved in two warm-started chains (up from the air-time
   optimum, down from the clearance optimum). Epsilon enters the NLP as a
   parameter, so one solver serves every point.
4. Every point is verified by the simulator; the verified points of all N are
   merged by non-dominance. The hypervolumes of this front and of NSGA-II's use
   one reference point.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterable
from dataclasses import dataclass, replace

import numpy as np
import pandas as pd

from tmpopt.design import epsilon as eps_method
from tmpopt.design.nsga2 import SEEDING_SETTINGS, NSGA2Result, run_nsga2
from tmpopt.design.optimum import screen_task_both, solve_design
from tmpopt.design.points import DesignPoint
from tmpopt.design.solve import solve_point
from tmpopt.errors import ProblemError, SolveError
from tmpopt.model.design import Design
from tmpopt.model.problem import Problem
from tmpopt.numerics.jump_nlp import Grid, problem_jump_nlp
from tmpopt.numerics.simulate import simulate_design
from tmpopt.runtime.parallel import connect, default_workers, run_tasks

#: Columns of ``front.csv`` (the issue's contract).
FRONT_COLUMNS = (
    "N",
    "c",
    "d",
    "l",
    "m",
    "alpha_deg",
    "airtime_s",
    "clearance_m",
    "epsilon",
    "verified",
    "status",
    "source",
    "knee",
)
_DESIGN_KEYS = ("c", "d", "l", "m", "alpha_deg")


@dataclass(frozen=True)
class SweepEntry:
    """One (N, epsilon) of the sweep and what became of it."""

    N: int
    outcome: eps_method.Outcome

    @property
    def point(self) -> DesignPoint | None:
        return self.outcome.payload


@dataclass(frozen=True)
class SeedFront:
    """NSGA-II's final front, each design re-simulated at the reference tolerance."""

    N: int
    design: Design
    airtime_s: float
    clearance_m: float
    verified: bool


@dataclass(frozen=True)
class ParetoResult:
    """Everything a front run produced.

    Attributes
    ----------
    epsilons : numpy.ndarray
        The clearance bounds swept [m].
    sweep : tuple of SweepEntry
        Every (N, epsilon), including infeasible and failed ones.
    front : tuple of SweepEntry
        The verified, non-dominated epsilon points of all N, by rising clearance.
    knee : int or None
        Index of the knee point in ``front``.
    nsga2 : NSGA2Result
        The seeding run.
    nsga2_front : tuple of SeedFront
        Its verified non-dominated designs, by rising clearance.
    reference : tuple of float
        Hypervolume reference point (air-time [s], clearance [m]).
    hypervolume_epsilon, hypervolume_nsga2 : float
        Hypervolumes of the two fronts [s m].
    stage_times_s : dict
        Wall time of each stage [s].
    nlp_solves : int
        Design NLPs solved: the single-objective ends and the chained epsilons.
    """

    epsilons: np.ndarray
    sweep: tuple[SweepEntry, ...]
    front: tuple[SweepEntry, ...]
    knee: int | None
    nsga2: NSGA2Result
    nsga2_front: tuple[SeedFront, ...]
    reference: tuple[float, float]
    hypervolume_epsilon: float
    hypervolume_nsga2: float
    stage_times_s: dict
    nlp_solves: int

    def front_frame(self) -> pd.DataFrame:
        """``front.csv``: the epsilon front, then NSGA-II's verified front (no timings)."""
        rows = []
        for i, entry in enumerate(self.front):
            point = entry.point
            rows.append(
                {
                    "N": entry.N,
                    **point.design.as_dict(),
                    "airtime_s": point.airtime_s,
                    "clearance_m": point.clearance_m,
                    "epsilon": entry.outcome.epsilon,
                    "verified": point.verified,
                    "status": entry.outcome.status,
                    "source": "epsilon",
                    "knee": i == self.knee,
                }
            )
        for seed in self.nsga2_front:
            rows.append(
                {
                    "N": seed.N,
                    **seed.design.as_dict(),
                    "airtime_s": seed.airtime_s,
                    "clearance_m": seed.clearance_m,
                    "epsilon": math.nan,
                    "verified": seed.verified,
                    "status": "nsga2_front",
                    "source": "nsga2",
                    "knee": False,
                }
            )
        return pd.DataFrame(rows, columns=list(FRONT_COLUMNS))

    def sweep_frame(self) -> pd.DataFrame:
        """``sweep.csv``: every (N, epsilon), with status, message and solver details."""
        on_front = {id(entry) for entry in self.front}
        rows = []
        for entry in self.sweep:
            point, outcome = entry.point, entry.outcome
            design = (
                point.design.as_dict()
                if point is not None and point.design is not None
                else dict.fromkeys(_DESIGN_KEYS, math.nan)
            )
            rows.append(
                {
                    "N": entry.N,
                    "epsilon": outcome.epsilon,
                    "status": outcome.status,
                    "on_front": id(entry) in on_front,
                    **design,
                    "airtime_s": outcome.primary,
                    "clearance_m": outcome.secondary,
                    "objective": point.objective if point is not None else "",
                    "ipopt_status": point.ipopt_status if point is not None else "not_solved",
                    "iterations": point.iterations if point is not None else 0,
                    "solve_time_s": point.solve_time_s if point is not None else 0.0,
                    "message": outcome.message,
                }
            )
        return pd.DataFrame(rows)

    def summary_frame(self) -> pd.DataFrame:
        """``summary.csv``: one row per front with its hypervolume and size."""
        counts = pd.Series([e.outcome.status for e in self.sweep]).value_counts()
        knee = self.front[self.knee].point if self.knee is not None else None
        common = {
            "reference_airtime_s": self.reference[0],
            "reference_clearance_m": self.reference[1],
        }
        return pd.DataFrame(
            [
                {
                    "front": "epsilon",
                    "points": len(self.front),
                    "hypervolume_s_m": self.hypervolume_epsilon,
                    **common,
                    "evaluations_or_solves": self.nlp_solves,
                    "optimal": int(counts.get(eps_method.OPTIMAL, 0)),
                    "infeasible_epsilon": int(counts.get(eps_method.INFEASIBLE, 0)),
                    "solver_failed": int(counts.get(eps_method.FAILED, 0)),
                    "not_verified": int(counts.get(eps_method.NOT_VERIFIED, 0)),
                    "knee_N": self.front[self.knee].N if knee is not None else math.nan,
                    "knee_airtime_s": knee.airtime_s if knee is not None else math.nan,
                    "knee_clearance_m": knee.clearance_m if knee is not None else math.nan,
                    "wall_time_s": sum(self.stage_times_s.values()),
                },
                {
                    "front": "nsga2",
                    "points": len(self.nsga2_front),
                    "hypervolume_s_m": self.hypervolume_nsga2,
                    **common,
                    "evaluations_or_solves": len(self.nsga2.evaluations),
                    "wall_time_s": self.stage_times_s.get("nsga2", math.nan),
                },
            ]
        )


# --- one epsilon-constrained solve ----------------------------------------------------------


def _outcome(point: DesignPoint, epsilon: float) -> eps_method.Outcome:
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
        # The simulation (dense output) and the warm start stay behind: they are large
        # and would travel back from every worker.
        payload=replace(point, warm=None, simulation=None),
    )


def _nearest_seed(seeds, epsilon: float) -> Design | None:
    """The seed with the longest air-time among those reaching clearance >= epsilon."""
    reaching = [s for s in seeds if s[2] >= epsilon]
    return max(reaching, key=lambda s: s[1])[0] if reaching else None


def _chain_task(task) -> list[eps_method.Outcome]:
    problem, N, chain, seeds = task

    def solve(epsilon, warm):
        design, warm_start = warm
        start = _nearest_seed(seeds, epsilon) or design
        # IPOPT starts from the neighbour's solution; if that fails, solve_point
        # starts again from the simulated jump of the nearest seed.
        point = solve_point(problem, N, "airtime", start, epsilon=epsilon, warm=warm_start)
        return _outcome(point, epsilon)

    return eps_method.run_chain(solve, chain)


# --- the front ------------------------------------------------------------------------------


def _seed_front(problem: Problem, nsga2: NSGA2Result) -> tuple[SeedFront, ...]:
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
    """One reference point for comparing fronts: 10 % of their joint range below their
    joint worst values (both objectives maximised)."""
    joined = np.vstack([np.asarray(f, dtype=float).reshape(-1, 2) for f in fronts])
    low, high = joined.min(axis=0), joined.max(axis=0)
    ref = low - 0.1 * np.where(high > low, high - low, np.abs(low) + 1e-12)
    return float(ref[0]), float(ref[1])


def trace_front(
    problem: Problem,
    *,
    points: int = 21,
    seed: int = 0,
    population: int = 40,
    generations: int = 20,
    starts: int = 1,
    screen: int = 300,
    workers: int | None = None,
    scheduler: str | None = None,
    N_values: Iterable[int] | None = None,
    progress=None,
    journal=None,
) -> ParetoResult:
    """Trace the air-time / clearance front of a problem.

    Parameters
    ----------
    problem : Problem
    points : int
        Epsilon values (clearance bounds) from the clearance of the air-time
        optimum to the best clearance, both included.
    seed : int
        Seed of NSGA-II and of the screened starts: the same seed gives the same front.
    population, generations : int
        NSGA-II budget of the seeding run.
    starts, screen : int
        Screened start designs per N for the single-objective ends, as in
        :func:`tmpopt.design.solve_design` (NSGA-II's best design of the N is
        always an extra start).
    workers : int, optional
        Local processes (default: the available cores).
    scheduler : str, optional
        Dask scheduler address; the NLP solves run there instead.
    N_values : iterable of int, optional
        Defaults to every N within ``design.N``.
    progress : tmpopt.runtime.progress.ProgressFactory, optional
        One bar per stage.
    journal : tmpopt.journal.Journal, optional
        Every finished stage task (the seeding, each screening, solve and chain) is
        stored as it arrives; with the journal of an interrupted run, only what is
        missing is computed (``--resume``), and the front is the same.

    Returns
    -------
    ParetoResult

    Raises
    ------
    SolveError
        When no single-objective optimum verifies for any N.
    """
    if points < 2:
        raise ProblemError(f"--points must be at least 2, got {points}")
    if population < 2 or generations < 1:
        raise ProblemError("NSGA-II needs a population of at least 2 and one generation")
    workers = default_workers() if workers is None else workers
    if scheduler is not None:
        connect(scheduler).close()  # fail now, not after the NSGA-II seeding
    low, high = problem.design.N
    N_list = list(range(low, high + 1)) if N_values is None else sorted(set(N_values))
    times: dict[str, float] = {}

    began = time.perf_counter()
    seeding = (
        problem.with_updates({"design.N": [min(N_list), max(N_list)]}),
        population,
        population * generations,
        seed,
    )
    key = journal.key("nsga2", seeding) if journal is not None else None
    found, nsga2 = journal.get(key) if journal is not None else (False, None)
    if not found:
        nsga2 = run_nsga2(
            seeding[0],
            population=population,
            evaluations=seeding[2],
            seed=seed,
            workers=workers,
            settings=SEEDING_SETTINGS,
            progress=progress,
        )
        if journal is not None:
            journal.put(key, nsga2)
    times["nsga2"] = time.perf_counter() - began

    began = time.perf_counter()
    problem_jump_nlp(problem, Grid.from_problem(problem))  # built once, before any fork
    screened = run_tasks(
        screen_task_both,
        [(problem, N, starts, screen, seed) for N in N_list],
        workers,
        journal=journal,
        stage="screen",
    )
    ends = {}
    for objective in ("airtime", "clearance"):
        per_N = {}
        for N, picks in zip(N_list, screened, strict=True):
            best = nsga2.best(objective, N)
            per_N[N] = picks[objective] + ([best.design] if best is not None else [])
        ends[objective] = solve_design(
            problem,
            objective,
            workers=workers,
            N_values=N_list,
            progress=progress,
            scheduler=scheduler,
            starts_per_N=per_N,
            journal=journal,
        )
    times["single_objective"] = time.perf_counter() - began

    began = time.perf_counter()
    anchors = {}
    for N in N_list:
        at_N = [p for result in ends.values() for p in result.points if p.N == N and p.success]
        airtime = [p for p in at_N if p.objective == "airtime"]
        if airtime and at_N:
            best_airtime = max(airtime, key=lambda p: p.airtime_s)
            best_clearance = max(at_N, key=lambda p: p.clearance_m)
            anchors[N] = (
                _outcome(best_airtime, math.nan),
                _outcome(best_clearance, math.nan),
            )
    if not anchors:
        raise SolveError(f"{problem.name}: no air-time optimum verified for any N")
    primary = max((a for a, _ in anchors.values()), key=lambda o: o.primary)
    secondary = max((c for _, c in anchors.values()), key=lambda o: o.secondary)
    if secondary.secondary > primary.secondary:
        epsilons = eps_method.epsilon_grid(primary.secondary, secondary.secondary, points)
    else:  # the air-time optimum has the best clearance too: the front is one point
        epsilons = np.array([primary.secondary])

    sweep: list[SweepEntry] = []
    tasks = []
    for N in N_list:
        if N not in anchors:
            sweep.extend(
                SweepEntry(
                    N,
                    eps_method.Outcome(
                        float(e),
                        math.nan,
                        math.nan,
                        eps_method.FAILED,
                        "no verified air-time optimum for this N",
                    ),
                )
                for e in epsilons
            )
            continue
        settled, chains = eps_method.plan_chains(epsilons, *anchors[N])
        reach = anchors[N][1].secondary
        sweep.extend(
            SweepEntry(
                N,
                replace(
                    o,
                    message=f"clearance >= {o.epsilon * 1e3:.3f} mm is beyond N = {N}: the "
                    f"best clearance found for it is {reach * 1e3:.3f} mm",
                )
                if o.status == eps_method.INFEASIBLE
                else o,
            )
            for o in settled
        )
        seeds = [
            (e.design, e.airtime_s, e.clearance_m)
            for e in nsga2.evaluations
            if e.feasible and e.N == N
        ]
        tasks.extend((problem, N, chain, seeds) for chain in chains)
    if tasks:  # the chains warm-start: build that solver once, before any fork
        problem_jump_nlp(problem, Grid.from_problem(problem)).warm_solver  # noqa: B018
    chained = run_tasks(
        _chain_task,
        tasks,
        workers,
        progress,
        scheduler,
        journal,
        stage="chain",
        description="epsilon chains",
    )
    for (_, N, _, _), outcomes in zip(tasks, chained, strict=True):
        sweep.extend(SweepEntry(N, o) for o in outcomes)
    sweep.sort(key=lambda entry: (entry.N, entry.outcome.epsilon))
    times["epsilon_sweep"] = time.perf_counter() - began

    began = time.perf_counter()
    candidates = [e for e in sweep if e.outcome.optimal]
    values = np.array([[e.outcome.primary, e.outcome.secondary] for e in candidates])
    keep = eps_method.non_dominated(values)
    front = sorted(
        (e for e, k in zip(candidates, keep, strict=True) if k),
        key=lambda e: e.outcome.secondary,
    )
    front_values = np.array([[e.outcome.primary, e.outcome.secondary] for e in front])
    knee = eps_method.knee_index(front_values)
    seed_front = _seed_front(problem, nsga2)
    seed_values = np.array([[s.airtime_s, s.clearance_m] for s in seed_front]).reshape(-1, 2)
    reference = hypervolume_reference(front_values, seed_values)
    times["verification_and_merge"] = time.perf_counter() - began
    return ParetoResult(
        epsilons=epsilons,
        sweep=tuple(sweep),
        front=tuple(front),
        knee=knee,
        nsga2=nsga2,
        nsga2_front=seed_front,
        reference=reference,
        hypervolume_epsilon=eps_method.hypervolume(front_values, reference),
        hypervolume_nsga2=eps_method.hypervolume(seed_values, reference),
        stage_times_s=times,
        nlp_solves=sum(len(r.points) for r in ends.values()) + sum(map(len, chained)),
    )
