"""Start designs for the design NLP: feasibility, samples and screening.

The bounds of Table 2.2 and the fabrication constraints 2.13/2.14 leave a feasible set
that can be empty or thin; :func:`check_bounds_feasible` says so before any solve.
Starts are seeded Latin-hypercube samples of it, ranked by a cheap screening of the
objective (:func:`screened_starts_by_objective`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import casadi as ca
import numpy as np

from tmpopt.design.search.samples import SCREEN_SETTINGS, Sample, distinct, simulate_samples
from tmpopt.errors import ProblemError
from tmpopt.model import geometry as geo
from tmpopt.model.design import Design, bounds_arrays
from tmpopt.model.forcelaw import Geometry
from tmpopt.model.problem import Problem
from tmpopt.numerics import ipopt
from tmpopt.numerics.nlp.jump_nlp import MM
from tmpopt.numerics.simulate import JumpModel, ballistic_scores


def most_feasible_design(problem: Problem) -> tuple[Design, float]:
    """The design within the bounds that satisfies 2.13 and 2.14 by the widest margin.

    Returns
    -------
    design : Design
    margin_m : float
        The smaller of the two margins at that design [m]; negative when no
        design within the bounds satisfies both.
    """
    lower, upper = bounds_arrays(problem)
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
    solution, _ = ipopt.solve(
        solver,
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
            for v in design.violations()
        )
        raise ProblemError(
            f"{problem.name}: no design within the design bounds satisfies "
            f"{names or 'Eq. 2.13/2.14'}; widen design.l or design.m, or narrow design.d "
            "or raise design.alpha_deg"
        )
    return design


def latin_hypercube(rng: np.random.Generator, n: int, d: int) -> np.ndarray:
    """``n`` points of a scrambled Latin hypercube in [0, 1)^d, drawn from ``rng``.

    The draws of ``scipy.stats.qmc.LatinHypercube(d, seed=seed).random(n)`` with ``rng =
    numpy.random.default_rng(seed)``, operation for operation, so the samples are the same
    to the bit (``tests/test_design_search.py`` checks it); written out because importing
    scipy.stats cost each forked screening worker about 0.5 s.
    """
    samples = rng.uniform(size=(n, d))
    strata = np.tile(np.arange(1, n + 1), (d, 1))
    for i in range(d):
        rng.shuffle(strata[i, :])
    return (strata.T - samples) / n


def sample_feasible(problem: Problem, count: int, seed: int) -> list[Design]:
    """``count`` designs of a seeded Latin hypercube over the bounds meeting 2.13/2.14."""
    lower, upper = bounds_arrays(problem)
    rng = np.random.default_rng(seed)
    designs: list[Design] = []
    for _ in range(50):
        # scaled as scipy.stats.qmc.scale does (sample * (upper - lower) + lower)
        for row in latin_hypercube(rng, max(4 * count, 16), 5) * (upper - lower) + lower:
            candidate = Design(*(float(v) for v in row))
            if not candidate.violations():
                designs.append(candidate)
                if len(designs) == count:
                    return designs
    return designs


def start_designs(problem: Problem, count: int, seed: int = 0) -> list[Design]:
    """``count`` feasible start designs: the YAML ``start:`` (or the middle of the
    bounds, or the most feasible design) first, then a seeded Latin hypercube sample.
    """
    safe = check_bounds_feasible(problem)
    lower, upper = bounds_arrays(problem)
    if problem.start is not None:
        first = Design(**problem.start.model_dump())
    else:
        first = Design(*(float(v) for v in 0.5 * (lower + upper)))
        if first.violations():
            first = safe
    return [first, *sample_feasible(problem, count - 1, seed)] if count > 1 else [first]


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
    scored = []
    for design in sample_feasible(problem, samples, seed):
        scores = ballistic_scores(JumpModel.from_design(problem, N, design), SCREEN_SETTINGS)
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


@dataclass(frozen=True)
class Screening:
    """The simulated screening of one N: the starts of each objective and every jump.

    ``starts[objective]`` are the NLP's starts, best first (the YAML ``start:`` first when
    given); ``reserves[objective]`` replace a start whose jump the NLP's own simulation
    does not complete. ``samples`` are every completed screening jump (the certificate's
    competitors).
    """

    N: int
    starts: dict[str, list[Design]]
    reserves: dict[str, list[Design]]
    samples: list[Sample]


def screen_by_simulation(
    problem: Problem,
    N: int,
    objectives: Sequence[str],
    count: int,
    samples: int,
    seed: int = 0,
    evolution: int = 0,
) -> Screening:
    """Rank ``samples`` Latin-hypercube designs at N by their simulated objective, then
    spend ``evolution`` more simulations per objective evolving the best of them.

    Every design is simulated from release to landing (:mod:`tmpopt.design.search.samples`,
    1.5-10 ms a jump), so the ranking is by the objective itself, on whichever branch
    each design lands, not by a stand-in; the evolution (:func:`tmpopt.design.search.evolve.
    evolve`) follows the best branches further. Designs whose jump does not complete are
    never starts; when fewer than ``count`` complete, more designs are drawn (up to four
    times ``samples``). The starts of an objective are the best designs at least a tenth
    of the ranges apart, so that they start on different branches.
    """
    from tmpopt.design.search.evolve import evolve

    completed: list[Sample] = []
    for attempt in range(4):
        designs = sample_feasible(problem, samples, seed + 7919 * attempt)
        completed += simulate_samples(problem, N, designs, "screen")
        if len(completed) >= count:
            break
    evolved = [s for o in objectives for s in evolve(problem, N, o, completed, evolution, seed)]
    completed += evolved
    given = [Design(**problem.start.model_dump())] if problem.start is not None else []
    starts, reserves = {}, {}
    for objective in objectives:
        ranked = sorted(completed, key=lambda s: -s.value(objective))
        # One start (of three or more) is the best by the ballistic stand-in instead: the
        # objective ranks the branches the samples happen to land on, the stand-in the
        # trend across branches, which points to optima in corners of the design space
        # that few samples reach (measured: the thesis problem's best N = 6 design, on four
        # bounds and Eq. 2.14, is found from the stand-in's best start only).
        by_trend = sorted(completed, key=lambda s: -s.stand_in(objective))
        n_objective = count - len(given) - (1 if count - len(given) >= 3 else 0)
        chosen = distinct(ranked, n_objective, problem)
        chosen += distinct([*chosen, *by_trend], len(chosen) + 1, problem)[len(chosen) :]
        picks = [s.design for s in chosen[: count - len(given)]]
        starts[objective] = given + picks
        reserves[objective] = [s.design for s in ranked[:20] if s.design not in picks]
    return Screening(N, starts, reserves, completed)
