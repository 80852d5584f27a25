"""The robust design NLP: scattered jumps collocated side by side, one design for all.

Sample-average approximation. The design NLP of one jump (:mod:`tmpopt.numerics.jump_nlp`)
is a function of its decision vector ``x`` and parameters ``p``. For ``S`` scenarios (the
problem's ``scatter:``, drawn once with its seed), the robust NLP has the design variables
(c, d, l, m, alpha) once, each scenario a copy of them held equal to it by linear rows,
and each scenario's trajectory variables of its own; the scenario function is mapped over
the scenarios (``casadi.Function.map``), each with its own parameter column (its crease
stiffness, rest angle, masses ...). IPOPT solves it as one NLP. The objective is a
statistic of the scenarios' air-times (or clearances):

* ``mean``: their average;
* ``cvar``: the conditional value at risk at ``level`` (the mean of the worst ``level``
  share), in the smooth form of Rockafellar and Uryasev:
  ``max t - sum(u_s) / (level S)`` with ``u_s >= t - J_s`` and ``u_s >= 0``.

A lower quantile itself is not smooth in the design (its scenario changes); the CVaR at
the same level bounds it from below and is what is optimised for ``quantile``; the Monte
Carlo check reports the quantile itself.

Each scenario starts from its own simulated jump at the start design; a scenario whose
jump at the start does not complete within the extension limit starts from the nominal
jump instead (and the solve reports how many did).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from tmpopt.design.nlp_inputs import (
    GUESS_SETTINGS,
    constraint_bounds,
    design_bounds,
    design_from,
    guess_from_simulation,
    nlp_parameters,
)
from tmpopt.design.probes import within_extension_limit
from tmpopt.design.scatter import draw, scattered
from tmpopt.errors import ProblemError
from tmpopt.model.design import Design
from tmpopt.numerics import ipopt
from tmpopt.numerics.jump_nlp import Grid, problem_jump_nlp
from tmpopt.numerics.simulate import JumpModel, simulate_model

STATISTICS = ("mean", "quantile", "cvar")


@dataclass(frozen=True)
class RobustNLP:
    """The robust NLP of one grid, scenario count and statistic."""

    solver: ca.Function
    scenarios: int
    n_design: int
    n_other: int
    design_index: np.ndarray
    other_index: np.ndarray
    scenario_rows: np.ndarray  # the constraint rows every scenario has (not Eq. 2.13/2.14)
    statistic: str
    values: ca.Function  # (x_robust, P) -> the scenarios' objective values
    build_time_s: float


_BUILT: dict = {}


def build_robust_nlp(base, scenarios: int, statistic: str, level: float) -> RobustNLP:
    """The robust NLP of a single-jump NLP ``base`` (see the module), built once per
    process for each base, scenario count, statistic and level."""
    key = (id(base), scenarios, statistic, level)
    if key not in _BUILT:
        _BUILT[key] = (base, _build(base, scenarios, statistic, level))
    return _BUILT[key][1]


def _build(base, scenarios: int, statistic: str, level: float) -> RobustNLP:
    began = time.perf_counter()
    x, p = base.problem["x"], base.problem["p"]
    n, n_p = x.numel(), p.numel()
    design = np.r_[np.arange(n)[base.variables.index("lengths_mm")],
                   np.arange(n)[base.variables.index("alpha")]]  # fmt: skip
    other = np.setdiff1d(np.arange(n), design)
    out = base.outputs(x, p)
    maximize_airtime = p[base.parameters.index("maximize_airtime")]
    value = maximize_airtime * out[0] + (1 - maximize_airtime) * out[1]
    scenario = ca.Function("scenario", [x, p], [base.problem["f"], base.problem["g"], value])
    # Two threads: the scenarios' evaluations are half of an iteration (27.6 s instead of
    # 35.8 s at 16 scenarios, the same iterates).
    mapped = scenario.map(scenarios, "thread", 2)
    xd = ca.MX.sym("design", design.size)
    copies = ca.MX.sym("design_copies", design.size, scenarios)
    z = ca.MX.sym("trajectories", other.size, scenarios)
    P = ca.MX.sym("P", n_p, scenarios)
    # Each scenario has its own copy of the design, held equal to the shared one by linear
    # rows. With the shared design in every scenario's equations instead, the Lagrangian's
    # Hessian had dense rows coupling every scenario's variables, and nlpsol took 9.1, 13.7
    # and 36.9 s at 4, 8 and 16 scenarios (5.3, 5.1 and 7.0 s with the copies).
    # Sparse selections put a design and a scenario's own variables back into one jump's
    # decision vector (dense ones would couple every variable to every other).
    select_d = _selection(n, design)
    select_z = _selection(n, other)
    X = ca.mtimes(select_d, copies) + ca.mtimes(select_z, z)
    f_all, g_all, v_all = mapped(X, P)
    links = ca.vec(copies - ca.repmat(xd, 1, scenarios))
    # Eq. 2.13 and 2.14 constrain the shared design alone: kept once (the first scenario's),
    # since S copies of an active constraint are linearly dependent, and IPOPT then stalls
    # (measured: 1000 iterations at a dual infeasibility of 5e-4 with 4 scenarios).
    n_g = g_all.size1()
    # So is design.max_slenderness, if set: the first scenario's, at its own resting angle
    # when crease.theta_M0_deg scatters.
    names = ("eq_2_13", "eq_2_14") + (("slenderness",) if base.grid.slenderness else ())
    design_rows = np.r_[tuple(np.arange(n_g)[base.constraints.index(n)] for n in names)]
    scenario_rows = [int(i) for i in np.setdiff1d(np.arange(n_g), design_rows)]
    rest = g_all[scenario_rows, 1:] if scenarios > 1 else ca.MX(0, 1)
    variables = [xd, ca.vec(copies), ca.vec(z)]
    constraints = [links, g_all[:, 0], ca.vec(rest)]
    if statistic == "mean":
        objective = ca.sum2(f_all) / scenarios
    else:  # cvar (and quantile through it)
        t = ca.MX.sym("t")
        u = ca.MX.sym("u", scenarios)
        variables += [t, u]
        # f_s = -J_s + penalty * slack: u_s >= t - J_s  <=>  u_s - t - f_s >= 0
        constraints.append(u - t - f_all.T)
        objective = -(t - ca.sum1(u) / (level * scenarios))
    nlp = {"x": ca.vertcat(*variables), "p": ca.vec(P), "f": objective,
           "g": ca.vertcat(*constraints)}  # fmt: skip
    options = dict(base.solver_options)
    # Measured at 16 scenarios: the scenarios' trajectories converge to 1e-10 feasibility
    # within 240 iterations, and the dual infeasibility then alternates between 7e-6 and
    # 5e-4 at mu = 1e-11 instead of reaching tol. Accept a point that stays within the
    # acceptable tolerances for 5 iterations.
    # MUMPS's approximate-minimum-fill ordering: measured at N = 10 from the nominal
    # optimum, 16 scenarios, 39 iterations to Solve_Succeeded (27.6 s); with the default
    # ordering each iteration took twice as long and 200 did not converge (nor did AMD).
    # The single jump's probing oracle was not measured here; keep the quality function
    # with which the 16 scenarios converge.
    options["ipopt"] = {**options["ipopt"], "acceptable_tol": 1e-6, "acceptable_iter": 5,
                        "acceptable_dual_inf_tol": 1e-3, "mumps_pivot_order": 2,
                        "mu_oracle": "quality-function"}  # fmt: skip
    solver = ca.nlpsol("tmp_robust_design", "ipopt", nlp, options)
    values = ca.Function("scenario_values", [nlp["x"], nlp["p"]], [v_all])
    return RobustNLP(solver, scenarios, int(design.size), int(other.size), design, other,
                     np.array(scenario_rows), statistic, values,
                     time.perf_counter() - began)  # fmt: skip


def _selection(n: int, rows: np.ndarray) -> ca.DM:
    """The sparse n x len(rows) matrix that puts entry j at row ``rows[j]``."""
    pattern = ca.Sparsity.triplet(n, len(rows), [int(r) for r in rows], list(range(len(rows))))
    return ca.DM(pattern, 1.0)


@dataclass(frozen=True)
class RobustPoint:
    """A robust optimum of one N: its design, the NLP's statistic and scenario values."""

    N: int
    design: Design | None
    statistic: str
    level: float
    value: float
    scenario_values: np.ndarray
    status: str
    iterations: int
    solve_time_s: float
    build_time_s: float
    nominal_starts: int
    message: str

    @property
    def converged(self) -> bool:
        """Whether IPOPT converged."""
        return ipopt.converged(self.status)


def scenarios_of(problem, count: int | None = None) -> list:
    """The robust NLP's scenarios: the problem's ``scatter:`` draws (its seed)."""
    count = problem.scatter.scenarios if count is None else count
    return [scattered(problem, v) for v in draw(problem, count, problem.scatter.seed)]


def solve_robust(problem, N: int, start: Design, statistic="mean", level=0.1, scenarios=None,
                 objective=None) -> RobustPoint:  # fmt: skip
    """Maximise a statistic of the scenarios' objective over the design, for one N.

    Parameters
    ----------
    problem : Problem
        The nominal problem; its ``design:`` bounds, ``solver:`` and ``scatter:``.
    N : int
    start : Design
        Start design (every scenario's guess is its own simulated jump there).
    statistic : {"mean", "quantile", "cvar"}
    level : float
        The lower tail share of ``quantile`` and ``cvar`` (0, 1).
    scenarios : list of Problem, optional
        Defaults to :func:`scenarios_of` the problem.
    objective : {"airtime", "clearance"}, optional
        Defaults to the problem's.
    """
    if statistic not in STATISTICS:
        raise ProblemError(f"--statistic must be one of {', '.join(STATISTICS)}, got {statistic!r}")
    if not 0.0 < level < 1.0:
        raise ProblemError(f"--level must be in (0, 1), got {level}")
    objective = objective or problem.objective
    scenarios = scenarios_of(problem) if scenarios is None else scenarios
    S = len(scenarios)
    grid = Grid.from_problem(problem)
    base = problem_jump_nlp(problem, grid)
    robust = build_robust_nlp(base, S, "mean" if statistic == "mean" else "cvar", level)
    nominal_guess = _guess(base, problem, N, start)
    if nominal_guess is None:
        raise ProblemError(f"the start design does not jump within the extension limit (N={N})")
    columns, guesses, fallbacks = [], [], 0
    for scenario in scenarios:
        columns.append(nlp_parameters(base, scenario, N, objective))
        guess = _guess(base, scenario, N, start, strict=False)
        fallbacks += guess is None
        guesses.append(nominal_guess if guess is None else guess)
    lbx, ubx = design_bounds(problem, base)
    lbg, ubg = constraint_bounds(problem, base)
    d, o = robust.design_index, robust.other_index
    x0 = [nominal_guess[d], np.tile(nominal_guess[d], S), np.concatenate([g[o] for g in guesses])]
    lb = [lbx[d], np.tile(lbx[d], S), np.tile(lbx[o], S)]
    ub = [ubx[d], np.tile(ubx[d], S), np.tile(ubx[o], S)]
    rows = robust.scenario_rows
    links = np.zeros(robust.n_design * S)
    glb = [links, lbg, np.tile(lbg[rows], S - 1)]
    gub = [links, ubg, np.tile(ubg[rows], S - 1)]
    if robust.statistic == "cvar":
        values0 = np.array([float(base.outputs(g, c)[0 if objective == "airtime" else 1])
                            for g, c in zip(guesses, columns, strict=True)])  # fmt: skip
        t0 = float(np.quantile(values0, level))
        x0 += [np.array([t0]), np.maximum(t0 - values0, 0.0)]
        lb += [np.array([-np.inf]), np.zeros(S)]
        ub += [np.array([np.inf]), np.full(S, np.inf)]
        glb.append(np.zeros(S))
        gub.append(np.full(S, np.inf))
    P = np.column_stack(columns).ravel(order="F")
    began = time.perf_counter()
    solution = robust.solver(x0=np.concatenate(x0), p=P, lbx=np.concatenate(lb),
                             ubx=np.concatenate(ub), lbg=np.concatenate(glb),
                             ubg=np.concatenate(gub))  # fmt: skip
    elapsed = time.perf_counter() - began
    stats = robust.solver.stats()
    x = np.asarray(solution["x"]).ravel()
    # IPOPT relaxes bounds by 1e-8 relative while it iterates: project the design back, as
    # the nominal solve does (tmpopt.design.solve), so that it never sits outside its bounds.
    shared = np.clip(x[: robust.n_design], lbx[d], ubx[d])
    design = design_from(shared[:-1], shared[-1:])
    values = np.asarray(robust.values(x, P)).ravel()
    value = float(np.mean(values)) if statistic == "mean" else float(-solution["f"])
    return RobustPoint(
        N=N, design=design, statistic=statistic, level=level, value=value,
        scenario_values=values, status=stats["return_status"],
        iterations=int(stats.get("iter_count", 0)), solve_time_s=elapsed,
        build_time_s=robust.build_time_s, nominal_starts=fallbacks,
        message=f"{S} scenarios; {fallbacks} started from the nominal jump",
    )  # fmt: skip


def _guess(nlp, problem, N, design, strict=True):
    """The NLP's decision vector along the simulated jump of a design; None when it does
    not land, or (``strict``) does not stay within the extension limit.

    A scenario's own jump beyond the limit is still its best start (its guess is clipped
    into the NLP's bounds); the nominal jump instead, a different jumper's, started the
    robust NLP at a primal infeasibility of 41 (measured, 16 scenarios, one beyond).
    """
    result = simulate_model(JumpModel.from_design(problem, N, design), GUESS_SETTINGS)
    if not result.success or (strict and not within_extension_limit(problem, result)):
        return None
    return guess_from_simulation(nlp, result, N, design)
