"""Design NLPs: solve the collocated jump for the best geometry, verify every answer.

For each admissible N (enumerated: N is an NLP parameter, so one solver serves
all of them) and each start design, IPOPT optimises the geometry and the
trajectory together (:mod:`tmpopt.jump_nlp`). Every optimum is re-simulated by
the event-detecting simulator; it counts as *verified* only when air-time and
clearance agree within the problem's tolerances (1e-4 s, 0.1 mm). A solution
that does not verify is re-solved on a grid with twice the intervals, up to
``solver.max_refinements`` times, and otherwise reported as not verified.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import casadi as ca
import numpy as np
import pandas as pd

from tmpopt import geometry as geo
from tmpopt import ipopt
from tmpopt.errors import ProblemError
from tmpopt.jump_nlp import (
    LENGTHS,
    MIN_FOLD_ANGLE,
    MM,
    Grid,
    JumpNLP,
    problem_jump_nlp,
    segment_taus,
    segments,
)
from tmpopt.parallel import default_workers, run_tasks
from tmpopt.problem import Problem
from tmpopt.simulate import (
    JumpModel,
    JumpResult,
    SimulationSettings,
    ballistic_scores,
    simulate_model,
)
from tmpopt.tmp import Geometry

#: IPOPT statuses whose point is a (local) optimum.
CONVERGED = ipopt.CONVERGED
#: Epsilon value that switches the epsilon constraint off.
NO_EPSILON = -1e3
#: A design meets its epsilon bound when it falls short by less than this [m or s].
EPSILON_REACHED_TOL = 1e-7
#: Integration of a start design's jump, which only shapes IPOPT's initial guess: looser
#: than the reference and without the kink restarts (about 3x faster).
GUESS_SETTINGS = SimulationSettings(rtol=1e-9, atol=1e-11, sample_dt_s=0.01, restart_at_kinks=False)


@dataclass(frozen=True)
class Design:
    """A numeric design without N: lengths [m] and alpha [deg]."""

    c: float
    d: float
    l: float
    m: float
    alpha_deg: float

    def geometry(self, N: int) -> Geometry:
        return Geometry(
            N=N, c=self.c, d=self.d, l=self.l, m=self.m, alpha=math.radians(self.alpha_deg)
        )

    def as_dict(self) -> dict[str, float]:
        return {"c": self.c, "d": self.d, "l": self.l, "m": self.m, "alpha_deg": self.alpha_deg}


@dataclass(frozen=True)
class WarmStart:
    """A previous NLP solution (primal and dual) on the same grid."""

    grid: Grid
    x: np.ndarray
    lam_x: np.ndarray
    lam_g: np.ndarray


@dataclass(frozen=True)
class DesignPoint:
    """One solved (or failed) design NLP.

    ``airtime_s`` and ``clearance_m`` are the simulator's values at the optimal
    design (the verified truth); ``nlp_*`` are the collocation values.
    """

    N: int
    design: Design | None
    objective: str
    start_index: int
    epsilon: float
    airtime_s: float
    clearance_m: float
    nlp_airtime_s: float
    nlp_clearance_m: float
    verified: bool
    ipopt_status: str
    iterations: int
    solve_time_s: float
    build_time_s: float
    degree: int
    intervals_flight: int
    max_defect: float
    grazing_margin_m: float
    message: str
    #: How far the design falls short of the epsilon bound (elastic bound's slack) [m or s].
    epsilon_shortfall: float = 0.0
    warm: WarmStart | None = field(default=None, repr=False, compare=False)
    simulation: JumpResult | None = field(default=None, repr=False, compare=False)

    @property
    def converged(self) -> bool:
        return self.ipopt_status in CONVERGED

    @property
    def success(self) -> bool:
        """Converged and verified."""
        return self.converged and self.verified

    @property
    def reaches_epsilon(self) -> bool:
        """Whether the design meets its epsilon bound (always, without one)."""
        return self.epsilon_shortfall <= EPSILON_REACHED_TOL

    def value(self, objective: str | None = None) -> float:
        """The verified objective value (air-time [s] or clearance [m])."""
        return self.airtime_s if (objective or self.objective) == "airtime" else self.clearance_m

    def to_row(self) -> dict:
        design = (
            self.design.as_dict()
            if self.design
            else dict.fromkeys(("c", "d", "l", "m", "alpha_deg"), math.nan)
        )
        return {
            "N": self.N,
            **design,
            "objective": self.objective,
            "start": self.start_index,
            "airtime_s": self.airtime_s,
            "clearance_m": self.clearance_m,
            "nlp_airtime_s": self.nlp_airtime_s,
            "nlp_clearance_m": self.nlp_clearance_m,
            "airtime_error_s": abs(self.nlp_airtime_s - self.airtime_s),
            "clearance_error_m": abs(self.nlp_clearance_m - self.clearance_m),
            "grazing_margin_m": self.grazing_margin_m,
            "verified": self.verified,
            "success": self.success,
            "ipopt_status": self.ipopt_status,
            "iterations": self.iterations,
            "solve_time_s": self.solve_time_s,
            "degree": self.degree,
            "intervals_flight": self.intervals_flight,
            "max_defect": self.max_defect,
            "message": self.message,
        }


@dataclass(frozen=True)
class DesignResult:
    """All local optima of a design run and the selected one."""

    objective: str
    points: tuple[DesignPoint, ...]
    selected: DesignPoint | None
    wall_time_s: float

    @property
    def success(self) -> bool:
        return self.selected is not None

    def best_per_N(self) -> dict[int, DesignPoint]:
        best: dict[int, DesignPoint] = {}
        for point in self.points:
            if point.success and (point.N not in best or point.value() > best[point.N].value()):
                best[point.N] = point
        return best

    def to_frame(self) -> pd.DataFrame:
        """One row per (N, start) solve, with ``best_for_N`` and ``selected`` marks."""
        best = {id(p) for p in self.best_per_N().values()}
        rows = []
        for point in self.points:
            row = point.to_row()
            row["best_for_N"] = id(point) in best
            row["selected"] = point is self.selected
            rows.append(row)
        return pd.DataFrame(rows)


# --- parameters and guesses -----------------------------------------------------------------


def nlp_parameters(
    nlp: JumpNLP,
    problem: Problem,
    N: int,
    objective: str,
    epsilon: float = NO_EPSILON,
    ground_margin_m: float | None = None,
    surrogate: bool = False,
) -> np.ndarray:
    """The numeric parameter vector of the design NLP for one N and objective.

    ``surrogate`` replaces the air-time objective by the smooth ballistic flight time
    of the centre of mass (see :mod:`tmpopt.jump_nlp`).
    """
    crease = problem.crease_model()
    jumper = problem.jumper
    margin = problem.solver.min_ground_margin_m if ground_margin_m is None else ground_margin_m
    values = {
        "N": N,
        "kM_hat": crease.kM_hat,
        "kS_hat": crease.kS_hat,
        "theta_M0": crease.theta_M0,
        "theta_1": crease.theta_1,
        "theta_2": crease.theta_2,
        "main_fold_factor": crease.main_fold_factor,
        "attached_m1": jumper.attached_mass_kg[0],
        "attached_m2": jumper.attached_mass_kg[1],
        "sheet_thickness": jumper.sheet.thickness_m,
        "sheet_density": jumper.sheet.density_kg_m3,
        "mass_share": jumper.sheet.mass_share,
        "damping": jumper.damping_Ns_m,
        "g": jumper.g,
        "folding_ratio_mode": 1.0 if problem.compression.folding_ratio is not None else 0.0,
        "folding_ratio": problem.compression.folding_ratio or 0.0,
        "displacement": problem.compression.displacement_m or 0.0,
        "maximize_airtime": 1.0 if objective == "airtime" else 0.0,
        "epsilon": epsilon,
        "ground_margin": margin,
        "ground_margin_ramp": problem.solver.ground_margin_ramp_s,
        "surrogate": 1.0 if surrogate else 0.0,
    }
    return nlp.parameters.pack(values)


def jump_model(problem: Problem, N: int, design: Design) -> JumpModel:
    """The simulator's model of a design at N under a problem's crease model and masses."""
    return JumpModel.from_problem(problem, design.geometry(N))


def simulate_design(problem: Problem, N: int, design: Design) -> JumpResult:
    """Simulate a design with the problem's simulator settings (failures are returned)."""
    return simulate_model(jump_model(problem, N, design), SimulationSettings.from_problem(problem))


def guess_from_simulation(nlp: JumpNLP, result: JumpResult, N: int, design: Design) -> np.ndarray:
    """A decision vector that follows a simulated jump: every point inside the model's domain.

    Each segment's transformed time ``tau`` satisfies ``dt = S cos(theta_M) dtau``;
    it is found from the simulator's dense output by integrating
    ``dtau/dt = 1 / (S cos(theta_M))`` on a fine grid.
    """
    full = N * design.d
    t_lo, t_apex, t_land = result.liftoff_time_s, result.clearance_time_s, result.landing_time_s
    spans = {"prejump": (0.0, t_lo), "rise": (t_lo, t_apex), "descent": (t_apex, t_land)}
    blocks = {
        "lengths_mm": np.array([getattr(design, k) for k in LENGTHS]) * MM,
        "alpha": math.radians(design.alpha_deg),
    }
    theta_cap = math.asin(nlp.grid.max_fold_state)

    def angle(states):
        s = np.clip((states["y2_m"] - states["y1_m"]) / full, 0.0, 1.0)
        return np.clip(np.arcsin(s), MIN_FOLD_ANGLE, theta_cap)

    for segment, (block, n) in segments(nlp).items():
        t0, t1 = spans[segment]
        fine_t = np.linspace(t0, t1, 4001)
        inverse_cos = 1.0 / np.cos(angle(result.states_at(fine_t)))
        elapsed_tau = np.concatenate(
            [[0.0], np.cumsum(0.5 * (inverse_cos[1:] + inverse_cos[:-1]) * np.diff(fine_t))]
        )
        scale = elapsed_tau[-1]
        times = np.interp(segment_taus(n, nlp.scheme), elapsed_tau / scale, fine_t)
        states = result.states_at(times)
        blocks[f"S_{segment}"] = scale
        blocks[block] = np.vstack([angle(states), states["v2_m_s"] - states["v1_m_s"], times])
    return nlp.variables.pack(blocks)


# --- solving --------------------------------------------------------------------------------


def _design_bounds(
    problem: Problem, nlp: JumpNLP, epsilon: float = NO_EPSILON
) -> tuple[np.ndarray, np.ndarray]:
    """The NLP's variable bounds with the problem's design bounds (mm and radians) filled in.

    Without an epsilon bound its elastic slack is held at zero, so that it takes no part.
    """
    lbx, ubx = nlp.variables.bounds()
    lower, upper = _bounds_array(problem)  # c, d, l, m [m], alpha [deg]
    for target, source in ((lbx, lower), (ubx, upper)):
        target[nlp.variables.index("lengths_mm")] = source[:4] * MM
        target[nlp.variables.index("alpha")] = math.radians(source[4])
    if epsilon <= NO_EPSILON:
        ubx[nlp.variables.index("epsilon_slack_milli")] = 0.0
    return lbx, ubx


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

    def simulated_seed():
        result = simulate_model(jump_model(problem, N, start), GUESS_SETTINGS)
        return (start, result) if result.success else None

    point = None
    for _ in range(settings.max_refinements + 1):
        nlp = problem_jump_nlp(problem, grid)
        attempts = [warm] if warm is not None and warm.grid == grid else []
        attempts.append(None)  # None: start from the simulated trajectory
        for warm_start in attempts:
            if warm_start is None:
                seed = seed or simulated_seed()
                if seed is None:
                    return _failed_point(
                        N,
                        objective,
                        start_index,
                        epsilon,
                        grid,
                        start,
                        "the start design does not complete a jump in the simulator",
                    )
                x0 = guess_from_simulation(nlp, seed[1], N, seed[0])
            else:
                x0 = warm_start.x
            solution, stats, elapsed = _solve(nlp, problem, N, objective, epsilon, x0, warm_start)
            point = _evaluate(
                problem, nlp, N, objective, start_index, epsilon, solution, stats, elapsed
            )
            if point.converged:
                break
        if point.success or not point.converged or point.simulation is None:
            return point
        # Converged but not verified: re-solve on a grid with twice the intervals, from the
        # simulated jump of the design found (inside the model's domain by construction).
        grid, warm = grid.refined(), None
        seed = (point.design, point.simulation)
    return point


def _solve(nlp: JumpNLP, problem, N, objective, epsilon, x0, warm: WarmStart | None):
    lbx, ubx = _design_bounds(problem, nlp, epsilon)
    lbg, ubg = nlp.constraints.bounds()
    p = nlp_parameters(nlp, problem, N, objective, epsilon)
    args = {"x0": x0, "p": p, "lbx": lbx, "ubx": ubx, "lbg": lbg, "ubg": ubg}
    if warm is not None:
        args.update(lam_x0=warm.lam_x, lam_g0=warm.lam_g)
    solver = nlp.solver if warm is None else nlp.warm_solver
    t0 = time.perf_counter()
    solution = solver(**args)
    return solution, solver.stats(), time.perf_counter() - t0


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
        ipopt_status="not_solved",
        iterations=0,
        solve_time_s=0.0,
        build_time_s=0.0,
        degree=grid.degree,
        intervals_flight=grid.intervals_flight,
        max_defect=nan,
        grazing_margin_m=nan,
        message=message,
    )


def _evaluate(
    problem, nlp, N, objective, start_index, epsilon, solution, stats, elapsed
) -> DesignPoint:
    # IPOPT relaxes bounds by 1e-8 relative while it iterates; project the answer back so a
    # reported design never sits outside its bounds (the shift is below a nanometre, and the
    # simulator verifies the projected design).
    lbx, ubx = _design_bounds(problem, nlp, epsilon)
    x = np.clip(np.asarray(solution["x"]).ravel(), lbx, ubx)
    p = nlp_parameters(nlp, problem, N, objective, epsilon)
    blocks = nlp.variables.unpack(x)
    lengths = blocks["lengths_mm"].ravel() / MM
    design = Design(
        c=float(lengths[0]),
        d=float(lengths[1]),
        l=float(lengths[2]),
        m=float(lengths[3]),
        alpha_deg=math.degrees(float(blocks["alpha"].ravel()[0])),
    )
    out = nlp.outputs(x, p)
    nlp_airtime, nlp_clearance = float(out[0]), float(out[1])
    max_defect = float(out[3])
    # The elastic epsilon bound's slack: how far the design falls short of epsilon.
    shortfall = float(out[4]) if epsilon > NO_EPSILON else 0.0
    status = stats["return_status"]
    simulation = simulate_design(problem, N, design)
    tol = problem.solver
    if not simulation.success:
        verified = False
        message = f"the simulator does not confirm the design: {simulation.message}"
        sim_airtime = sim_clearance = grazing = math.nan
    else:
        sim_airtime, sim_clearance = simulation.airtime_s, simulation.clearance_m
        grazing = simulation.grazing_margin_m
        airtime_gap = abs(sim_airtime - nlp_airtime)
        # The NLP's clearance is y1 at the free apex time: the true maximum only when the
        # clearance is what is optimised. With air-time as the objective the apex split is
        # free, and the NLP guarantees only max y1 >= y1(t_apex) >= epsilon.
        if objective == "clearance":
            clearance_gap = abs(sim_clearance - nlp_clearance)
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


# --- start designs and feasibility ------------------------------------------------------------

_DESIGN_KEYS = ("c", "d", "l", "m", "alpha_deg")


def _bounds_array(problem: Problem) -> tuple[np.ndarray, np.ndarray]:
    lower = np.array([getattr(problem.design, k)[0] for k in _DESIGN_KEYS], dtype=float)
    upper = np.array([getattr(problem.design, k)[1] for k in _DESIGN_KEYS], dtype=float)
    return lower, upper


def _violations(design: Design) -> list:
    return geo.check_design(design.geometry(1))


def most_feasible_design(problem: Problem) -> tuple[Design, float]:
    """The design within the bounds that satisfies 2.13 and 2.14 by the widest margin.

    Returns
    -------
    design : Design
    margin_m : float
        The smaller of the two margins at that design [m]; negative when no
        design within the bounds satisfies both.
    """
    lower, upper = _bounds_array(problem)
    x = ca.SX.sym("x", 5)  # c, d, l, m [mm], alpha [deg]
    t = ca.SX.sym("t")
    geometry = Geometry(
        N=1, c=x[0] / MM, d=x[1] / MM, l=x[2] / MM, m=x[3] / MM, alpha=x[4] * math.pi / 180
    )
    margins = ca.vertcat(geo.crease_conflict_margin(geometry), geo.main_fold_margin(geometry)) * MM
    solver = ca.nlpsol(
        "feasibility",
        "ipopt",
        {"x": ca.vertcat(x, t), "f": -t, "g": margins - t},
        {"print_time": False, "ipopt": {"print_level": 0, "sb": "yes"}},
    )
    scale = np.array([MM, MM, MM, MM, 1.0])
    mid = 0.5 * (lower + upper) * scale
    solution = solver(
        x0=np.append(mid, 0.0),
        lbx=np.append(lower * scale, -1e3),
        ubx=np.append(upper * scale, 1e3),
        lbg=0,
        ubg=np.inf,
    )
    values = np.asarray(solution["x"]).ravel()
    design = Design(*(values[:4] / MM), alpha_deg=float(values[4]))
    return design, float(values[5]) / MM


def check_bounds_feasible(problem: Problem) -> Design:
    """Raise a ProblemError naming the constraint when no design in the bounds is feasible.

    Returns
    -------
    Design
        The most feasible design (a safe start).
    """
    design, margin = most_feasible_design(problem)
    if margin < 0:
        names = ", ".join(
            f"Eq. {v.equation} ({v.description}, short by {-v.margin_m * 1e3:.3g} mm)"
            for v in _violations(design)
        )
        raise ProblemError(
            f"{problem.name}: no design within the design bounds satisfies "
            f"{names or 'Eq. 2.13/2.14'}; widen design.l or design.m, or narrow design.d "
            "or raise design.alpha_deg"
        )
    return design


def _sample_feasible(problem: Problem, count: int, seed: int) -> list[Design]:
    """``count`` designs of a seeded Latin hypercube over the bounds meeting 2.13/2.14."""
    from scipy.stats import qmc

    lower, upper = _bounds_array(problem)
    sampler = qmc.LatinHypercube(d=5, seed=seed)
    designs: list[Design] = []
    for _ in range(50):
        for row in qmc.scale(sampler.random(max(4 * count, 16)), lower, upper):
            candidate = Design(*(float(v) for v in row))
            if not _violations(candidate):
                designs.append(candidate)
                if len(designs) == count:
                    return designs
    return designs


def start_designs(problem: Problem, count: int, seed: int = 0) -> list[Design]:
    """``count`` feasible start designs: the YAML ``start:`` (or the middle of the
    bounds, or the most feasible design) first, then a seeded Latin hypercube sample.
    """
    safe = check_bounds_feasible(problem)
    lower, upper = _bounds_array(problem)
    if problem.start is not None:
        first = Design(**problem.start.model_dump())
    else:
        first = Design(*(float(v) for v in 0.5 * (lower + upper)))
        if _violations(first):
            first = safe
    return [first, *_sample_feasible(problem, count - 1, seed)] if count > 1 else [first]


def screened_starts_by_objective(
    problem: Problem,
    N: int,
    objectives: Sequence[str],
    count: int,
    samples: int,
    seed: int = 0,
) -> dict[str, list[Design]]:
    """The ``count`` most promising starts for one N and each objective, by one screening.

    ``samples`` Latin-hypercube designs are ranked by the ballistic stand-ins of the
    objectives (:func:`tmpopt.simulate.ballistic_scores`, the pre-jump phase only, about
    3 ms a design, giving both scores at once), and the best ones start the NLP. The
    YAML ``start:``, when given, is always the first.
    """
    settings = SimulationSettings(rtol=1e-8, atol=1e-10, restart_at_kinks=False)
    scored = []
    for design in _sample_feasible(problem, samples, seed):
        scores = ballistic_scores(jump_model(problem, N, design), settings)
        if scores[0] == scores[0]:
            scored.append((scores, design))
    given = [Design(**problem.start.model_dump())] if problem.start is not None else []
    chosen = {}
    for objective in objectives:
        column = 0 if objective == "airtime" else 1
        ranked = sorted(scored, key=lambda item: -item[0][column])
        picks = given + [design for _, design in ranked[: count - len(given)]]
        chosen[objective] = picks or start_designs(problem, count, seed)
    return chosen


def screened_starts(
    problem: Problem, N: int, objective: str, count: int, samples: int, seed: int = 0
) -> list[Design]:
    """The ``count`` most promising starts for one N and objective
    (:func:`screened_starts_by_objective`)."""
    return screened_starts_by_objective(problem, N, (objective,), count, samples, seed)[objective]


# --- enumeration over N and starts ------------------------------------------------------------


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
    progress : callable, optional
        ``progress(iterable, total=n)`` wrapper, e.g. ``tqdm``.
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
    )
    verified = [p for p in points if p.success]
    selected = max(verified, key=lambda p: p.value(objective)) if verified else None
    return DesignResult(
        objective=objective,
        points=tuple(points),
        selected=selected,
        wall_time_s=time.perf_counter() - began,
    )
