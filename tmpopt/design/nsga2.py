"""NSGA-II over the event-detecting simulator (the only pymoo user).

This is the thesis's black-box approach (Section 2.4): every candidate design is
simulated, and NSGA-II evolves a population towards the air-time / clearance
front. tmpopt uses it as the baseline the collocation NLP is measured against,
and to seed the start designs of the epsilon-constraint sweep (:mod:`tmpopt.pareto`).
"""

from __future__ import annotations

import math
import multiprocessing
import time
from concurrent.futures import ProcessPoolExecutor
from contextlib import nullcontext
from dataclasses import dataclass

import numpy as np
import pandas as pd

from tmpopt.design.search.samples import within_extension_limit
from tmpopt.model import geometry as geo
from tmpopt.model.design import Design
from tmpopt.model.problem import Problem
from tmpopt.numerics.batch import simulate_batch
from tmpopt.numerics.simulate import JumpModel, SimulationSettings, simulate_model
from tmpopt.runtime.progress import silent

#: Looser integration than the reference simulator, without the restarts at the
#: force law's kinks: NSGA-II only ranks designs, and the air-time differs from the
#: reference by about 1e-8 s at this setting.
SCREENING_SETTINGS = SimulationSettings(
    rtol=1e-8, atol=1e-10, sample_dt_s=0.01, restart_at_kinks=False
)
#: Looser still for seeding a front: 21 ms a design instead of 34 ms, air-time and
#: clearance within 3e-7 of the reference (measured on an N = 8 design).
SEEDING_SETTINGS = SimulationSettings(
    rtol=1e-7, atol=1e-9, sample_dt_s=0.01, restart_at_kinks=False
)


@dataclass(frozen=True)
class Evaluation:
    """One simulated design: N, the design, air-time [s], clearance [m], feasibility."""

    N: int
    design: Design
    airtime_s: float
    clearance_m: float
    feasible: bool
    status: str


def evaluate_design(
    problem: Problem, N: int, design: Design, settings: SimulationSettings = SCREENING_SETTINGS
) -> Evaluation:
    """Simulate one design; infeasible geometry or a failed jump is marked, not raised."""
    return evaluate_designs(problem, [(N, design)], settings)[0]


def evaluate_designs(
    problem: Problem, designs, settings: SimulationSettings = SCREENING_SETTINGS
) -> list[Evaluation]:
    """:func:`evaluate_design` of each ``(N, design)``, the buildable ones simulated in one
    batch (:func:`tmpopt.numerics.batch.simulate_batch`)."""
    out: list[Evaluation | None] = [None] * len(designs)
    models, rows = [], []
    for i, (N, design) in enumerate(designs):
        violations = problem.violations(design.geometry(N))
        if violations:
            reason = "violates " + violations[0].equation
            out[i] = Evaluation(N, design, math.nan, math.nan, False, reason)
            continue
        models.append(JumpModel.from_design(problem, N, design))
        rows.append(i)
    jumps = simulate_batch(models, settings)
    for j, i in enumerate(rows):
        N, design = designs[i]
        result = jumps.jump(j)
        if not result.success:
            out[i] = Evaluation(N, design, math.nan, math.nan, False, result.status)
        elif not within_extension_limit(problem, result):
            # The limit every method shares (tmpopt.design.search.samples.within_extension_limit).
            out[i] = Evaluation(N, design, math.nan, math.nan, False, "beyond_extension_limit")
        else:
            out[i] = Evaluation(N, design, result.airtime_s, result.clearance_m, True, "landed")
    return out


def _evaluate_task(task) -> list[Evaluation]:
    problem, designs, settings = task
    return evaluate_designs(problem, designs, settings)


@dataclass(frozen=True)
class NSGA2Result:
    """Every evaluation of an NSGA-II run, its final front and its wall time."""

    evaluations: tuple[Evaluation, ...]
    front: tuple[Evaluation, ...]
    wall_time_s: float
    seed: int

    def best(self, objective: str, N: int | None = None) -> Evaluation | None:
        """The best feasible evaluation seen for one objective (at one N, if given)."""
        feasible = [e for e in self.evaluations if e.feasible and N in (None, e.N)]
        if not feasible:
            return None
        key = (lambda e: e.airtime_s) if objective == "airtime" else (lambda e: e.clearance_m)
        return max(feasible, key=key)

    def to_frame(self) -> pd.DataFrame:
        """One row per evaluation, in evaluation order, with an ``on_front`` mark."""
        front = {id(e) for e in self.front}
        return pd.DataFrame(
            [
                {
                    "evaluation": i,
                    "N": e.N,
                    **e.design.as_dict(),
                    "airtime_s": e.airtime_s,
                    "clearance_m": e.clearance_m,
                    "feasible": e.feasible,
                    "status": e.status,
                    "on_front": id(e) in front,
                }
                for i, e in enumerate(self.evaluations)
            ]
        )


def run_nsga2(
    problem: Problem,
    *,
    population: int = 100,
    evaluations: int = 2500,
    seed: int = 0,
    progress=None,
    workers: int = 1,
    settings: SimulationSettings = SCREENING_SETTINGS,
) -> NSGA2Result:
    """Maximise air-time and clearance with NSGA-II over the simulator (Section 2.4).

    Parameters
    ----------
    problem : Problem
        Its ``design:`` bounds are the search space; N is an integer variable.
    population : int
        Population size (the thesis: 100).
    evaluations : int
        Simulator evaluations in total (the thesis: 2500).
    seed : int
        Seed of pymoo's random generator: the same seed gives the same run.
    progress : tmpopt.runtime.progress.ProgressFactory, optional
        Shows the evaluations.
    workers : int
        Processes that simulate each generation's designs (the run is the same for
        any number: pymoo sees the evaluations in population order).
    settings : SimulationSettings
        Integrator settings of the evaluations.

    Returns
    -------
    NSGA2Result
    """
    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.core.problem import Problem as PymooProblem
    from pymoo.core.repair import Repair
    from pymoo.optimize import minimize
    from pymoo.termination import get_termination

    bounds = problem.design
    lower, upper = _variable_bounds(bounds)
    log: list[Evaluation] = []
    bar = (progress or silent)("NSGA-II evaluations", evaluations)

    class RoundN(Repair):
        def _do(self, _problem, X, **kwargs):
            X[:, 0] = np.clip(np.round(X[:, 0]), bounds.N[0], bounds.N[1])
            return X

    class JumpProblem(PymooProblem):
        def __init__(self):
            super().__init__(n_var=6, n_obj=2, n_ieq_constr=4, xl=lower, xu=upper)

        def _evaluate(self, X, out, *args, **kwargs):
            out["F"], out["G"] = _evaluate_population(X, problem, settings, pool, workers, log, bar)

    began = time.perf_counter()
    algorithm = NSGA2(pop_size=population, repair=RoundN(), eliminate_duplicates=True)
    context = multiprocessing.get_context("fork")
    executor = (
        ProcessPoolExecutor(max_workers=workers, mp_context=context)
        if workers > 1
        else nullcontext()
    )
    with executor as pool:
        result = minimize(
            JumpProblem(),
            algorithm,
            get_termination("n_eval", evaluations),
            seed=seed,
            verbose=False,
        )
    bar.close()
    front = _front_of(result, log)
    return NSGA2Result(
        evaluations=tuple(log), front=front, wall_time_s=time.perf_counter() - began, seed=seed
    )


@dataclass(frozen=True)
class NSGA2Designs:
    """The best design NSGA-II saw for each N, each re-simulated at the reference tolerance.

    Attributes
    ----------
    table : pandas.DataFrame
        ``design.csv`` of ``tmpopt solve --method nsga2``: one row per N.
    selected_N : int or None
        The N of the best one (None when no design was feasible).
    designs : dict
        N -> (Design, JumpResult).
    """

    table: pd.DataFrame
    selected_N: int | None
    designs: dict


def best_designs(problem: Problem, result: NSGA2Result, objective: str) -> NSGA2Designs:
    """The best feasible evaluation per N for one objective, verified by the simulator.

    Parameters
    ----------
    problem : Problem
    result : NSGA2Result
    objective : {"airtime", "clearance"}
    """
    best: dict[int, tuple[float, Evaluation]] = {}
    for e in result.evaluations:
        if e.feasible:
            value = e.airtime_s if objective == "airtime" else e.clearance_m
            if e.N not in best or value > best[e.N][0]:
                best[e.N] = (value, e)
    selected_N = max(best, key=lambda n: best[n][0]) if best else None
    rows, designs = [], {}
    for N, (_, e) in sorted(best.items()):
        simulation = simulate_model(
            JumpModel.from_design(problem, N, e.design), SimulationSettings.from_problem(problem)
        )
        designs[N] = (e.design, simulation)
        rows.append(
            {
                "N": N,
                **e.design.as_dict(),
                "objective": objective,
                "airtime_s": simulation.airtime_s,
                "clearance_m": simulation.clearance_m,
                "verified": simulation.success,
                "ipopt_status": "nsga2",
                "iterations": len(result.evaluations),
                "solve_time_s": result.wall_time_s,
                "selected": N == selected_N,
            }
        )
    return NSGA2Designs(pd.DataFrame(rows), selected_N, designs)


def _evaluate_population(X, problem, settings, pool, workers, log, bar):
    """Objectives F (minus air-time and clearance; 0 for a jump that fails) and
    constraints G (Eq. 2.13, 2.14 margins; a failed jump of a buildable design; the
    slenderness margin of ``design.max_slenderness``, 0 without one) of one
    population, each evaluation appended to ``log``."""
    bounds = problem.design
    F = np.zeros((len(X), 2))
    G = np.zeros((len(X), 4))
    limit = problem.design.max_slenderness
    theta_M0 = problem.crease_model().theta_M0
    designs = []
    for x in X:
        N = int(np.clip(round(x[0]), bounds.N[0], bounds.N[1]))
        designs.append((N, Design(*(float(v) for v in x[1:]))))
    # The population in batches, one per worker (the evaluations in population order).
    mapper = pool.map if pool is not None else map
    parts = max(1, min(workers, len(designs)))
    tasks = [(problem, designs[j::parts], settings) for j in range(parts)]
    evaluations: list = [None] * len(designs)
    for j, part in enumerate(mapper(_evaluate_task, tasks)):
        evaluations[j::parts] = part
    for i, evaluation in enumerate(evaluations):
        geometry = evaluation.design.geometry(evaluation.N)
        G[i, 0] = -float(geo.crease_conflict_margin(geometry))
        G[i, 1] = -float(geo.main_fold_margin(geometry))
        if limit is not None:  # design.max_slenderness, by how much rest height [m]
            G[i, 3] = -float(geo.slenderness_margin(geometry, theta_M0, limit))
        log.append(evaluation)
        built = G[i, :2].max() <= 0 and G[i, 3] <= 0
        G[i, 2] = 0.0 if evaluation.feasible or not built else 1.0
        F[i] = (-evaluation.airtime_s, -evaluation.clearance_m) if evaluation.feasible else 0.0
        bar.update(1)
    return F, G


def _variable_bounds(bounds):
    """Lower and upper bounds of pymoo's variables (N, c, d, l, m, alpha_deg)."""
    keys = ("N", "c", "d", "l", "m", "alpha_deg")
    lower = np.array([getattr(bounds, k)[0] for k in keys], dtype=float)
    upper = np.array([getattr(bounds, k)[1] for k in keys], dtype=float)
    lower[0] -= 0.499  # rounding maps the real N variable evenly onto the admissible integers
    upper[0] += 0.499
    return lower, upper


def _front_of(result, log) -> tuple:
    """The logged evaluations of pymoo's final non-dominated set."""
    front_keys = set()
    if result.X is not None:
        for x in np.atleast_2d(result.X):
            front_keys.add(tuple(np.round(x, 12)))
    front = tuple(
        e
        for e in log
        if e.feasible and tuple(np.round([e.N, *e.design.as_dict().values()], 12)) in front_keys
    )
    return front
