"""One design NLP: solve from a start, verify by simulation, refine the grid if needed.

IPOPT optimises the geometry and the two-phase trajectory together
(:mod:`tmpopt.numerics.nlp.jump_nlp`) for one N. Every optimum is re-simulated by the
event-detecting simulator; it counts as *verified* only when air-time and clearance
agree within the problem's tolerances (1e-4 s, 0.1 mm). A solution that does not verify
is re-solved on a grid with twice the intervals, up to ``solver.max_refinements`` times,
and otherwise reported as not verified.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace

import numpy as np

from tmpopt.design.search.nlp_inputs import (
    GUESS_SETTINGS,
    constraint_bounds,
    design_bounds,
    design_from,
    guess_from_simulation,
    nlp_parameters,
)
from tmpopt.design.search.results import EPSILON_REACHED_TOL, NO_EPSILON, DesignPoint, WarmStart
from tmpopt.design.search.samples import EXTENSION_TOLERANCE, within_extension_limit
from tmpopt.model.design import Design
from tmpopt.model.problem import Problem
from tmpopt.numerics import ipopt
from tmpopt.numerics.nlp.jump_nlp import Grid, JumpNLP, problem_jump_nlp
from tmpopt.numerics.simulate import JumpModel, JumpResult, simulate_design, simulate_model

#: The IPOPT status of a point whose start does not complete a jump (no NLP was solved).
NOT_SOLVED = "not_solved"
#: A start whose simulated jump has collocation defects above this on the grid is solved on
#: a finer grid (see _guess_defect).
GUESS_DEFECT_LIMIT = 1.0
#: Re-solves with a tighter bound at the collocation points (see _within_extension_limit).
MAX_CAP_TIGHTENINGS = 4


@dataclass(frozen=True)
class GridProblem:
    """One grid's design NLP for one N, objective and epsilon: the NLP with its parameter
    vector and constraint bounds, computed once for every solve and evaluation on the grid
    (they were computed again for each).

    Attributes
    ----------
    problem : Problem
    nlp : JumpNLP
    N : int
    objective : str
    epsilon : float
    p : numpy.ndarray
        :func:`~tmpopt.design.search.nlp_inputs.nlp_parameters`.
    lbg, ubg : numpy.ndarray
        :func:`~tmpopt.design.search.nlp_inputs.constraint_bounds`.
    """

    problem: Problem
    nlp: JumpNLP
    N: int
    objective: str
    epsilon: float
    p: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray

    @classmethod
    def build(cls, problem, nlp, N, objective, epsilon) -> GridProblem:
        """The grid problem of an NLP (its parameters and constraint bounds evaluated)."""
        lbg, ubg = constraint_bounds(problem, nlp)
        p = nlp_parameters(nlp, problem, N, objective, epsilon)
        return cls(problem, nlp, N, objective, epsilon, p, lbg, ubg)

    def bounds(self, cap=None):
        """The variable bounds, with the fold-state bound at the points lowered to ``cap``."""
        return design_bounds(self.problem, self.nlp, self.epsilon, cap)


def solve_point(
    problem: Problem,
    N: int,
    objective: str,
    start: Design,
    *,
    start_index: int = 0,
    epsilon: float = NO_EPSILON,
    warm: WarmStart | None = None,
    grid: Grid | None = None,
) -> DesignPoint:
    """Solve the design NLP for one N from one start, verify, refine if needed.

    Parameters
    ----------
    problem : Problem
    N : int
    objective : {"airtime", "clearance"}
    start : Design
        Start design; the simulator's jump at it is the initial trajectory.
    start_index : int
        Label of the start in reports.
    epsilon : float
        Lower bound of the other objective (clearance [m] when maximising air-time,
        air-time [s] when maximising clearance); :data:`NO_EPSILON` for none.
    warm : WarmStart, optional
        A neighbouring solution on the same grid, used instead of the simulation;
        if IPOPT fails from it, the solve is repeated from the simulation.
    grid : Grid, optional
        Defaults to the problem's ``solver:`` section.

    Returns
    -------
    DesignPoint
        Failures (no jump at the start, IPOPT not converged, not verified) are
        returned with ``success`` False and a message.
    """
    grid = grid or Grid.from_problem(problem)
    settings = problem.solver
    seed: tuple[Design, JumpResult] | None = None
    point = None
    spent = _Spent()
    for refinements in range(settings.max_refinements + 1):
        G = GridProblem.build(problem, problem_jump_nlp(problem, grid), N, objective, epsilon)
        refinable = refinements < settings.max_refinements
        seed, point, outcome = _solve_on_grid(G, start_index, start, warm, seed, refinable, spent)
        if outcome == _NO_START:
            return spent.of(point)
        if outcome == _TOO_COARSE:
            grid, warm = grid.refined(), None  # the grid cannot follow this jump: refine
            continue
        if point.success or not point.converged or point.simulation is None:
            return spent.of(point)
        # Converged but not verified: re-solve on a grid with twice the intervals, from the
        # simulated jump of the design found (inside the model's domain by construction).
        grid, warm = grid.refined(), None
        seed = (point.design, point.simulation)
    return spent.of(point)


class _Spent:
    """IPOPT's iterations and time over every solve of one start: the point of the last
    grid reports them all (a start refined after an unverified solve used to report the
    last grid's only, and a 280 s first solve showed as 1.5 s in ``design.csv``)."""

    def __init__(self):
        self.iterations, self.seconds = 0, 0.0

    def add(self, point: DesignPoint) -> None:
        self.iterations += point.iterations
        self.seconds += point.solve_time_s

    def of(self, point: DesignPoint) -> DesignPoint:
        return replace(point, iterations=self.iterations, solve_time_s=self.seconds)


#: How a solve on one grid ended (:func:`_solve_on_grid`).
_SOLVED, _NO_START, _TOO_COARSE = "solved", "no start", "too coarse"


def _simulated_seed(problem, N, start):
    """The start and its simulated jump, or None when it is no start.

    A start whose jump goes beyond the extension limit gives a guess outside the NLP's
    bounds (clipped there, far from feasible: measured, 61 iterations and 32 s of IPOPT
    regularising instead of 20 and 0.3 s): it is no start.
    """
    result = simulate_model(JumpModel.from_design(problem, N, start), GUESS_SETTINGS)
    return (start, result) if result.success and within_extension_limit(problem, result) else None


def _solve_on_grid(G: GridProblem, start_index, start, warm, seed, refinable, spent):
    """One grid's solve: from the warm start when it is on this grid, else (or when IPOPT
    fails from it) from the simulated jump of ``seed`` (simulated from ``start`` if None);
    each solve's iterations and time are added to ``spent``.

    Returns ``(seed, point, outcome)``: ``outcome`` is ``_NO_START`` (``point`` says why),
    ``_TOO_COARSE`` (the guess's collocation defect says refine first; only when
    ``refinable``) or ``_SOLVED``.
    """
    problem, nlp, N, objective, epsilon = G.problem, G.nlp, G.N, G.objective, G.epsilon
    attempts = [warm] if warm is not None and warm.grid == nlp.grid else []
    attempts.append(None)  # None: start from the simulated trajectory
    point = None
    for warm_start in attempts:
        if warm_start is None:
            seed = seed or _simulated_seed(problem, N, start)
            if seed is None:
                message = (
                    "the start design does not complete a jump within the extension limit in "
                    "the simulator"
                )
                failed = _failed_point(N, objective, start_index, epsilon, nlp.grid, start, message)
                return seed, failed, _NO_START
            x0 = guess_from_simulation(nlp, seed[1], N, seed[0])
            too_coarse = refinable and _guess_defect(G, x0) > GUESS_DEFECT_LIMIT
            if too_coarse:
                return seed, point, _TOO_COARSE
        else:
            x0 = warm_start.x
        solution, stats, elapsed = _solve(G, x0, warm_start)
        point = _evaluate(G, start_index, solution, stats, elapsed)
        if point.converged:
            point = _within_extension_limit(G, point)
            spent.add(point)
            return seed, point, _SOLVED
        spent.add(point)
    return seed, point, _SOLVED


def _verify(problem, simulation, objective, epsilon, blocks, nlp_airtime, nlp_clearance, shortfall):
    """Whether the simulator confirms the NLP's design, within the ``solver:`` tolerances.

    Returns ``(verified, message, nlp_clearance)``; the NLP's clearance is NaN where the
    NLP computed none (air-time without an epsilon bound).
    """
    tol = problem.solver
    if not simulation.success:
        message = f"the simulator does not confirm the design: {simulation.message}"
        return False, message, nlp_clearance
    sim_airtime, sim_clearance = simulation.airtime_s, simulation.clearance_m
    airtime_gap = abs(sim_airtime - nlp_airtime)
    # The NLP's clearance is y1 at the free apex time: the true maximum only when the
    # clearance is what is optimised. With air-time as the objective the apex split is
    # free, and the NLP guarantees only max y1 >= y1(t_apex) >= epsilon.
    if objective == "clearance":
        # The NLP's clearance is y1 at one apex, the junction of its rise and descent;
        # the simulator's is the highest apex. Where the ringing puts another swing's
        # apex higher (an optimum on the boundary between two apexes), the NLP is
        # still exact if the simulated y1 at its apex agrees; the higher value is the
        # design's true clearance, reported, and the search hops from there.
        t_apex = float(blocks["x_rise"][2, -1])
        nlp_apex_in_simulation = float(simulation.states_at([t_apex])["y1_m"][0])
        clearance_gap = abs(nlp_apex_in_simulation - nlp_clearance)
        higher_apex = sim_clearance - nlp_clearance
    else:
        reached = epsilon - shortfall  # the bound the NLP's design meets
        clearance_gap = max(reached - sim_clearance, 0.0) if epsilon > NO_EPSILON else 0.0
        if epsilon <= NO_EPSILON:
            nlp_clearance = math.nan  # not a clearance the NLP computed: no error to report
    verified = airtime_gap <= tol.verify_airtime_s and clearance_gap <= tol.verify_clearance_m
    message = (
        "verified"
        if verified
        else f"not verified: air-time differs by {airtime_gap:.2e} s, clearance by "
        f"{clearance_gap * 1e3:.3f} mm"
    )
    if verified and objective == "clearance" and higher_apex > tol.verify_clearance_m:
        message = (
            f"verified; another swing's apex is {higher_apex * 1e3:.3f} mm higher than "
            "the NLP's (the clearance reported is the simulator's highest)"
        )
    return verified, message, nlp_clearance


def _guess_defect(G: GridProblem, x0) -> float:
    """The largest collocation defect of a simulated jump put on the NLP's grid.

    With the jump mapped accurately (:data:`tmpopt.design.search.nlp_inputs.GUESS_SAMPLES`) this
    is the grid's own discretisation error for that jump: 0.04-0.2 on the thesis
    problem's default grid, 3-16 for light jumpers whose bellow rings 40 times in a flight
    (benchmarks/design_problems/stiff_main_light_airtime.yaml), where IPOPT started there
    ran 600 s without converging, its linear systems ill-conditioned.
    """
    return float(G.nlp.outputs(x0, G.p)[3])


def _within_extension_limit(G: GridProblem, point) -> DesignPoint:
    """The optimum with its simulated peak fold state at or below the extension limit.

    The NLP bounds the fold state s by ``solver.max_fold_state`` at its collocation
    points; between them a bounce can overshoot (measured: 0.99914 against 0.999 on a
    heavy jumper). The limit is a limit on the jump, which every simulator-based method
    applies to the simulated peak, so here the points' bound is lowered by the overshoot
    and the NLP re-solved warm, until the simulated peak is within
    :data:`EXTENSION_TOLERANCE` of the limit (or it fails to be: not verified).
    """
    limit = G.problem.solver.max_fold_state
    cap, elapsed, iterations = limit, point.solve_time_s, point.iterations
    for _ in range(MAX_CAP_TIGHTENINGS):
        peak = point.simulation.max_fold_state if point.simulation is not None else math.nan
        # Verified or not: while the bound at the points binds a trajectory that would
        # overshoot it, the NLP's trajectory is not the model's, and the optimum does not
        # verify on any grid (measured: 0.39, 0.72, 0.11 mm of clearance at 200, 400, 800
        # intervals on a damped jumper); below the overshoot it does.
        if not point.converged or not peak > limit + EXTENSION_TOLERANCE:
            return replace(point, solve_time_s=elapsed, iterations=iterations)
        cap -= 1.02 * (peak - limit)
        solution, stats, seconds = _solve(G, point.warm.x, point.warm, cap)
        elapsed += seconds
        iterations += int(stats.get("iter_count", 0))
        point = _evaluate(G, point.start_index, solution, stats, seconds, cap)
    peak = point.simulation.max_fold_state if point.simulation is not None else math.nan
    if point.verified and peak > limit + EXTENSION_TOLERANCE:
        point = replace(
            point,
            verified=False,
            message=f"not verified: the simulated jump reaches s = {peak:.6f}, beyond the "
            f"extension limit {limit} (solver.max_fold_state)",
        )
    return replace(point, solve_time_s=elapsed, iterations=iterations)


def _solve(G: GridProblem, x0, warm: WarmStart | None, cap=None):
    lbx, ubx = G.bounds(cap)
    args = {"x0": x0, "p": G.p, "lbx": lbx, "ubx": ubx, "lbg": G.lbg, "ubg": G.ubg}
    if warm is not None:
        args.update(lam_x0=warm.lam_x, lam_g0=warm.lam_g)
    solver = G.nlp.solver if warm is None else G.nlp.warm_solver
    t0 = time.perf_counter()
    solution, stats = ipopt.solve(solver, **args)
    return solution, stats, time.perf_counter() - t0


def _failed_point(N, objective, start_index, epsilon, grid, design, message) -> DesignPoint:
    nan = math.nan
    return DesignPoint(
        N=N,
        design=design,
        objective=objective,
        start_index=start_index,
        epsilon=epsilon,
        airtime_s=nan,
        clearance_m=nan,
        nlp_airtime_s=nan,
        nlp_clearance_m=nan,
        verified=False,
        ipopt_status=NOT_SOLVED,
        iterations=0,
        solve_time_s=0.0,
        build_time_s=0.0,
        degree=grid.degree,
        intervals_flight=grid.intervals_flight,
        max_defect=nan,
        grazing_margin_m=nan,
        message=message,
    )


def _evaluate(G: GridProblem, start_index, solution, stats, elapsed, cap=None) -> DesignPoint:
    # IPOPT relaxes bounds by 1e-8 relative while it iterates; project the answer back so a
    # reported design never sits outside its bounds (the shift is below a nanometre, and the
    # simulator verifies the projected design).
    problem, nlp, N, objective, epsilon = G.problem, G.nlp, G.N, G.objective, G.epsilon
    lbx, ubx = G.bounds(cap)
    x = np.clip(np.asarray(solution["x"]).ravel(), lbx, ubx)
    blocks = nlp.variables.unpack(x)
    design = design_from(blocks["lengths_mm"], blocks["alpha"])
    out = nlp.outputs(x, G.p)
    nlp_airtime, nlp_clearance = float(out[0]), float(out[1])
    max_defect = float(out[3])
    # The elastic epsilon bound's slack: how far the design falls short of epsilon.
    shortfall = float(out[4]) if epsilon > NO_EPSILON else 0.0
    status = stats["return_status"]
    simulation = simulate_design(problem, N, design)
    verified, message, nlp_clearance = _verify(
        problem, simulation, objective, epsilon, blocks, nlp_airtime, nlp_clearance, shortfall
    )
    sim_airtime, sim_clearance, grazing = (
        (simulation.airtime_s, simulation.clearance_m, simulation.grazing_margin_m)
        if simulation.success
        else (math.nan,) * 3
    )
    if verified and shortfall > EPSILON_REACHED_TOL:
        unit, scale = ("mm", 1e3) if objective == "airtime" else ("ms", 1e3)
        message = (
            f"verified, but epsilon is out of reach from this start: the design falls short "
            f"of it by {shortfall * scale:.4f} {unit}"
        )
    if not ipopt.converged(status):
        message = ipopt.status_message(status, problem.solver.max_wall_time_s)
    return DesignPoint(
        N=N,
        design=design,
        objective=objective,
        start_index=start_index,
        epsilon=epsilon,
        airtime_s=sim_airtime,
        clearance_m=sim_clearance,
        nlp_airtime_s=nlp_airtime,
        nlp_clearance_m=nlp_clearance,
        verified=verified,
        ipopt_status=status,
        iterations=int(stats.get("iter_count", 0)),
        solve_time_s=elapsed,
        build_time_s=nlp.build_time_s,
        degree=nlp.grid.degree,
        intervals_flight=nlp.grid.intervals_flight,
        max_defect=max_defect,
        grazing_margin_m=grazing,
        message=message,
        epsilon_shortfall=shortfall,
        warm=WarmStart(
            nlp.grid,
            x,
            np.asarray(solution["lam_x"]).ravel(),
            np.asarray(solution["lam_g"]).ravel(),
        ),
        simulation=simulation if simulation.success else None,
    )
