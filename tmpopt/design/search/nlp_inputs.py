"""What the design NLP is given: its parameter vector, its bounds, its initial guess.

The NLP itself (:mod:`tmpopt.numerics.nlp.jump_nlp`) knows nothing of problem files; these
functions translate a :class:`~tmpopt.model.problem.Problem` and a design into its
vectors, and a simulated jump into a starting trajectory inside the model's domain.
"""

from __future__ import annotations

import math

import numpy as np

from tmpopt.design.search.results import NO_EPSILON
from tmpopt.model.design import Design, bounds_arrays
from tmpopt.model.forcelaw import Crease
from tmpopt.model.problem import Problem
from tmpopt.numerics.nlp.jump_nlp import (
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
#: Samples of the simulated jump per segment that map it to the NLP's Sundman time (odd:
#: Simpson's rule on pairs of intervals, then Hermite interpolation, both of fourth
#: order). Measured on six Latin-hypercube starts at N = 6, 8, 10 against the trapezoidal
#: rule on 400001 samples: the mapped times agree to 1e-7 to 1e-4 relative, as the
#: trapezoidal rule on 40001 samples did (1e-6 to 6e-5), for a tenth of the dense-output
#: steps, which had been two thirds of a solve's time. (IPOPT's iteration count from a
#: start is chaotic in such 1e-7 changes; 2001 samples once cost one start 213 iterations
#: instead of 28, 4001 samples none.)
GUESS_SAMPLES = 4001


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
        **dict(zip(Crease.FIELDS, crease.to_vector(), strict=True)),
        "attached_m1": jumper.attached_mass_kg[0],
        "attached_m2": jumper.attached_mass_kg[1],
        "sheet_thickness": jumper.sheet.thickness_m,
        "sheet_density": jumper.sheet.density_kg_m3,
        "mass_share": jumper.sheet.mass_share,
        "damping": jumper.damping_Ns_m,
        "hysteresis_eta": jumper.hysteresis_eta,
        "coulomb_friction": jumper.coulomb_friction_N,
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
    # An NLP without hysteresis and friction has no parameters for them (Grid.dissipative).
    for key in ("hysteresis_eta", "coulomb_friction"):
        if key not in nlp.parameters:
            del values[key]
    return nlp.parameters.pack(values)


def design_bounds(
    problem: Problem, nlp: JumpNLP, epsilon: float = NO_EPSILON, fold_cap: float | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """The NLP's variable bounds with the problem's design bounds (mm and radians) filled in.

    Without an epsilon bound its elastic slack is held at zero, so that it takes no part.
    ``fold_cap`` replaces the grid's bound on the fold state s at the collocation points
    (see :func:`tmpopt.design.search.solve.solve_point`: it is tightened when the simulated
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
            "without its rows (build it with tmpopt.numerics.nlp.jump_nlp.problem_jump_nlp)"
        )
    return nlp.constraints.bounds()


def guess_from_simulation(nlp: JumpNLP, result: JumpResult, N: int, design: Design) -> np.ndarray:
    """A decision vector that follows a simulated jump: every point inside the model's domain.

    Each segment's transformed time ``tau`` satisfies ``dt = S cos(theta_M) dtau``;
    it is found from the simulator's dense output by integrating
    ``dtau/dt = 1 / (S cos(theta_M))`` on a fine grid (Simpson's rule) and inverting
    ``tau(t)`` by Hermite interpolation with the exact slope ``S cos(theta_M)``.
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
        cos_theta = np.cos(angle(result.states_at(fine_t, interpolate=True)))
        node_t, elapsed_tau = _cumulative_simpson(fine_t, 1.0 / cos_theta)
        scale = elapsed_tau[-1]
        # t(u) for u = tau / S in [0, 1], with its exact slope dt/du = S cos(theta_M).
        u = segment_taus(n, nlp.scheme)
        times = _hermite(elapsed_tau / scale, node_t, scale * cos_theta[::2], u)
        times = np.clip(times, t0, t1)
        states = result.states_at(times, interpolate=True)
        blocks[f"S_{segment}"] = scale
        blocks[block] = np.vstack([angle(states), states["v2_m_s"] - states["v1_m_s"], times])
    return nlp.variables.pack(blocks)


def _cumulative_simpson(t: np.ndarray, f: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The integral of ``f`` from ``t[0]`` to every second sample, by Simpson's rule.

    ``t`` is evenly spaced with an odd number of samples; returns ``(t[::2], integrals)``.
    """
    h = t[1] - t[0]
    pairs = h / 3.0 * (f[:-2:2] + 4.0 * f[1:-1:2] + f[2::2])
    return t[::2], np.concatenate([[0.0], np.cumsum(pairs)])


def _hermite(x: np.ndarray, y: np.ndarray, slope: np.ndarray, at) -> np.ndarray:
    """The cubic Hermite interpolant of ``y(x)`` with slopes ``slope``, at ``at``."""
    at = np.asarray(at, dtype=float)
    k = np.clip(np.searchsorted(x, at, side="right") - 1, 0, x.size - 2)
    h = x[k + 1] - x[k]
    r = (at - x[k]) / h
    h00, h10 = (1 + 2 * r) * (1 - r) ** 2, r * (1 - r) ** 2
    h01, h11 = r**2 * (3 - 2 * r), r**2 * (r - 1)
    return h00 * y[k] + h10 * h * slope[k] + h01 * y[k + 1] + h11 * h * slope[k + 1]
