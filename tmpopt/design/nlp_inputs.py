"""What the design NLP is given: its parameter vector, its bounds, its initial guess.

The NLP itself (:mod:`tmpopt.numerics.jump_nlp`) knows nothing of problem files; these
functions translate a :class:`~tmpopt.model.problem.Problem` and a design into its
vectors, and a simulated jump into a starting trajectory inside the model's domain.
"""

from __future__ import annotations

import math

import numpy as np

from tmpopt.design.points import NO_EPSILON
from tmpopt.model.design import Design, bounds_arrays
from tmpopt.model.problem import Problem
from tmpopt.numerics.jump_nlp import (
    LENGTHS,
    MIN_FOLD_ANGLE,
    MM,
    JumpNLP,
    segment_taus,
    segments,
)
from tmpopt.numerics.simulate import JumpResult, SimulationSettings

#: Integration of a start design's jump, which only shapes IPOPT's initial guess: looser
#: than the reference and without the kink restarts (about 3x faster).
GUESS_SETTINGS = SimulationSettings(rtol=1e-9, atol=1e-11, sample_dt_s=0.01, restart_at_kinks=False)
#: Samples of the simulated jump per segment that map it to the NLP's Sundman time.
GUESS_SAMPLES = 40001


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
        "max_slenderness": problem.design.max_slenderness or 0.0,
    }
    return nlp.parameters.pack(values)


def design_bounds(
    problem: Problem, nlp: JumpNLP, epsilon: float = NO_EPSILON, fold_cap: float | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """The NLP's variable bounds with the problem's design bounds (mm and radians) filled in.

    Without an epsilon bound its elastic slack is held at zero, so that it takes no part.
    ``fold_cap`` replaces the grid's bound on the fold state s at the collocation points
    (see :func:`tmpopt.design.solve.solve_point`: it is tightened when the simulated
    jump overshoots the extension limit between the points).
    """
    lbx, ubx = nlp.variables.bounds()
    if fold_cap is not None:
        for segment in ("prejump", "rise", "descent"):
            rows = nlp.variables.index(f"x_{segment}")
            ubx[rows.start : rows.stop : 3] = math.asin(fold_cap)  # row 0 of each column
    lower, upper = bounds_arrays(problem)  # c, d, l, m [m], alpha [deg]
    for target, source in ((lbx, lower), (ubx, upper)):
        target[nlp.variables.index("lengths_mm")] = source[:4] * MM
        target[nlp.variables.index("alpha")] = math.radians(source[4])
    if epsilon <= NO_EPSILON:
        ubx[nlp.variables.index("epsilon_slack_milli")] = 0.0
    return lbx, ubx


def design_from(lengths_mm, alpha_rad) -> Design:
    """The design held by the NLP's design variables: ``lengths_mm`` (c, d, l, m [mm]) and
    ``alpha_rad`` (one value [rad])."""
    c, d, l, m = (float(v) / MM for v in np.ravel(lengths_mm))  # noqa: E741
    return Design(c=c, d=d, l=l, m=m, alpha_deg=math.degrees(float(np.ravel(alpha_rad)[0])))


def constraint_bounds(problem: Problem, nlp: JumpNLP) -> tuple[np.ndarray, np.ndarray]:
    """The NLP's constraint bounds; refuses an NLP without the slenderness rows for a
    problem with ``design.max_slenderness`` (build it with ``problem_jump_nlp``)."""
    if problem.design.max_slenderness is not None and not nlp.grid.slenderness:
        raise ValueError(
            f"{problem.name}: design.max_slenderness is set, but this NLP was built "
            "without its rows (build it with tmpopt.numerics.jump_nlp.problem_jump_nlp)"
        )
    return nlp.constraints.bounds()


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
        fine_t = np.linspace(t0, t1, GUESS_SAMPLES)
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
