"""The robust design NLP: scattered jumps collocated side by side, one design for all.

Sample-average approximation. The design NLP of one jump (:mod:`tmpopt.numerics.nlp.jump_nlp`)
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

A lower quantile itself is not smooth in the design (its scenario changes). For
``quantile`` the NLP maximises the mean, and the quantile chooses among its optima and the
nominal ones on a Monte Carlo (:mod:`tmpopt.design.robust.search`).

**The apex row.** Each scenario has one row more than the single jump NLP: the lower
mass's vertical speed at the rise/descent junction, held at 0, so that the junction is the
lower mass's apex. For the air-time the single jump leaves the junction free (the
air-time is the same wherever the flight is split): one direction of zero curvature per
scenario. Sixteen of them made every iteration of the robust NLP need a Hessian
regularisation, and it crept (measured, 16 scenarios, N = 10 from the nominal optimum,
scenario 15 discarded: 114 iterations, 64.5-69.6 s, stopped at the acceptable level; with
the row 25 iterations, 14.0 s, converged, and a 2e-5 s higher mean; the CVaR NLP 124
iterations, 63 s, against 46, 21.6 s, and at N = 6 not done in 240 s against 25, 10.3 s).
For the clearance the junction is at the apex at the optimum anyway.

**The front NLP** (``front``): the mean NLP that maximises the scenarios' mean objective
plus a ``price`` (an NLP parameter) times their mean of the other objective, with which
:mod:`tmpopt.design.robust.nlp_front` traces the robust front. A bound on the other mean
instead (the design NLP's epsilon constraint) was measured and left out: one row coupling
every scenario's trajectory made an iteration take seconds, and the NLP crept.

Each scenario starts from its own simulated jump at the start design; a scenario whose
jump at the start does not complete within the extension limit starts from the nominal
jump instead (and the solve reports how many did).

**Discarding** (``scatter.discard``): see :mod:`tmpopt.design.robust.discard`.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from tmpopt.design.robust.derivatives import (
    ScenarioLayout,
    lagrangian_hessian,
    scenario_hessian,
    selection_matrix,
)
from tmpopt.design.robust.discard import AT_LIMIT, solve_discarding
from tmpopt.design.robust.scatter import draw, scattered
from tmpopt.design.search.nlp_inputs import (
    GUESS_SETTINGS,
    constraint_bounds,
    design_bounds,
    design_from,
    guess_from_simulation,
    nlp_parameters,
)
from tmpopt.design.search.samples import within_extension_limit
from tmpopt.errors import ProblemError
from tmpopt.model.design import Design
from tmpopt.numerics import ipopt
from tmpopt.numerics.nlp.jump_nlp import Grid, problem_jump_nlp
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
    theta_rows: np.ndarray  # the fold angles' positions in a scenario's own variables
    statistic: str
    values: ca.Function  # (x, p) -> the scenarios' objective values, the second's mean
    build_time_s: float
    front: bool = False  # with the second objective's mean at a price (see the module)

    def parameters(self, columns: np.ndarray, weights: np.ndarray, price=0.0) -> np.ndarray:
        """The NLP's parameter vector: each scenario's jump parameters (one column each,
        ``columns``), the scenarios' weights in the statistic and, for a front NLP, the
        price of the second objective's mean (objective units per unit of it)."""
        tail = [price] if self.front else []
        return np.r_[columns.ravel(order="F"), weights, tail]

    def row_bounds(self, lbg: np.ndarray, ubg: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The robust NLP's constraint bounds from the single jump's ``lbg`` and ``ubg``:
        the links, the first scenario's rows, the others' own, each with its apex row held
        at 0, and the CVaR's tail rows (``u_s - t - f_s >= 0``)."""
        S, rows = self.scenarios, self.scenario_rows
        lbg, ubg = np.r_[lbg, 0.0], np.r_[ubg, 0.0]
        lower = [np.zeros(self.n_design * S), lbg, np.tile(lbg[rows], S - 1)]
        upper = [np.zeros(self.n_design * S), ubg, np.tile(ubg[rows], S - 1)]
        if self.statistic == "cvar":
            lower.append(np.zeros(S))
            upper.append(np.full(S, np.inf))
        return np.concatenate(lower), np.concatenate(upper)

    def own_variables(self, x: np.ndarray) -> np.ndarray:
        """Each scenario's trajectory variables of a robust decision vector, one column each."""
        start = self.n_design * (self.scenarios + 1)
        return x[start : start + self.n_other * self.scenarios].reshape(
            (self.n_other, self.scenarios), order="F"
        )


_BUILT: dict = {}


def build_robust_nlp(base, scenarios: int, statistic: str, level: float, front: bool = False
                     ) -> RobustNLP:  # fmt: skip
    """The robust NLP of a single-jump NLP ``base`` (see the module), built once per
    process for each base, scenario count, statistic, level and ``front`` (the mean NLP
    with the second objective's mean in its objective, at a price)."""
    key = (id(base), scenarios, statistic, level, front)
    if key not in _BUILT:
        _BUILT[key] = (base, build_scenarios_nlp(base, scenarios, statistic, level, front=front))
    return _BUILT[key][1]


def build_scenarios_nlp(base, scenarios: int, statistic: str, level: float,
                        assembled: bool = True, front: bool = False) -> RobustNLP:  # fmt: skip
    """Build the robust NLP (uncached: :func:`build_robust_nlp` keeps one per key);
    ``assembled`` False derives its Hessian with CasADi instead of assembling it from the
    scenarios' own (:mod:`tmpopt.design.robust.derivatives`), as a check of the assembly."""
    began = time.perf_counter()
    x, p = base.problem["x"], base.problem["p"]
    n, n_p = x.numel(), p.numel()
    design = np.r_[np.arange(n)[base.variables.index("lengths_mm")],
                   np.arange(n)[base.variables.index("alpha")]]  # fmt: skip
    other = np.setdiff1d(np.arange(n), design)
    theta = np.r_[tuple(np.arange(n)[base.variables.index(f"x_{segment}")][0::3]
                        for segment in ("prejump", "rise", "descent"))]  # fmt: skip
    scenario, apex, second = _scenario_function(base)
    # Two threads: the scenarios' evaluations are half of an iteration (27.6 s instead of
    # 35.8 s at 16 scenarios, the same iterates).
    mapped = scenario.map(scenarios, "thread", 2)
    xd = ca.MX.sym("design", design.size)
    copies = ca.MX.sym("design_copies", design.size, scenarios)
    z = ca.MX.sym("trajectories", other.size, scenarios)
    P = ca.MX.sym("P", n_p, scenarios)
    weights = ca.MX.sym("weights", scenarios)
    # Each scenario has its own copy of the design, held equal to the shared one by linear
    # rows. With the shared design in every scenario's equations instead, the Lagrangian's
    # Hessian had dense rows coupling every scenario's variables, and nlpsol took 9.1, 13.7
    # and 36.9 s at 4, 8 and 16 scenarios (5.3, 5.1 and 7.0 s with the copies).
    # Sparse selections put a design and a scenario's own variables back into one jump's
    # decision vector (dense ones would couple every variable to every other).
    X = ca.mtimes(selection_matrix(n, design), copies) + ca.mtimes(selection_matrix(n, other), z)
    f_all, g_all, v_all, o_all = mapped(X, P)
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
    parameters = [ca.vec(P), weights]
    objective = _statistic(f_all, weights, statistic, level, variables, constraints)
    mean_second = ca.mtimes(o_all, weights) / ca.sum1(weights)
    if front:  # the second objective's mean at a price (see the module)
        price = ca.MX.sym("price")
        parameters.append(price)
        objective -= price * mean_second
    nlp = {"x": ca.vertcat(*variables), "p": ca.vertcat(*parameters), "f": objective,
           "g": ca.vertcat(*constraints)}  # fmt: skip
    options = _ipopt_options(base, statistic)
    # The Hessian of the Lagrangian assembled from the scenarios' own (measured at 16
    # scenarios, N = 10 from the nominal optimum: the NLP built in 1.7 s instead of 6.1 s,
    # the solve 21 iterations and 9.9 s instead of 24 and 14.4 s, 1.1 s of it in the
    # Hessian instead of 3.6 s); ``assembled=False`` leaves it to CasADi.
    if assembled:
        single = scenario_hessian(base, [apex, second] if front else [apex])
        layout = ScenarioLayout(single, scenarios, statistic, design, other,
                                scenario_rows, nlp, front)  # fmt: skip
        options["hess_lag"] = lagrangian_hessian(layout)
    solver = ca.nlpsol("tmp_robust_design", "ipopt", nlp, options)
    values = ca.Function("scenario_values", [nlp["x"], nlp["p"]], [v_all, mean_second])
    return RobustNLP(solver, scenarios, int(design.size), int(other.size), design, other,
                     np.array(scenario_rows), np.searchsorted(other, theta), statistic, values,
                     time.perf_counter() - began, front)  # fmt: skip


def _scenario_function(base) -> tuple[ca.Function, object, object]:
    """One scenario: ``(x, p) -> (f, g, objective value, second objective value)``, its
    rows those of the single jump and its apex row (see the module); and the apex row and
    the second objective as expressions of the single jump's ``x`` and ``p``."""
    x, p = base.problem["x"], base.problem["p"]
    out = base.symbolic_outputs(x, p)
    maximize_airtime = p[base.parameters.index("maximize_airtime")]
    value = maximize_airtime * out[0] + (1 - maximize_airtime) * out[1]
    second = maximize_airtime * out[1] + (1 - maximize_airtime) * out[0]
    apex = out[5]
    g = ca.vertcat(base.problem["g"], apex)
    return ca.Function("scenario", [x, p], [base.problem["f"], g, value, second]), apex, second


def _statistic(f_all, weights, statistic: str, level: float, variables, constraints):
    """The robust NLP's objective (minimised) from the scenarios' ``f_all``: their weighted
    mean, or minus the CVaR at ``level``, whose variables and rows it appends."""
    if statistic == "mean":
        return ca.mtimes(f_all, weights) / ca.sum1(weights)
    t, u = ca.MX.sym("t"), ca.MX.sym("u", weights.numel())
    variables += [t, u]
    # f_s = -J_s + penalty * slack: u_s >= t - J_s  <=>  u_s - t - f_s >= 0
    constraints.append(u - t - f_all.T)
    return -(t - ca.dot(weights, u) / (level * ca.sum1(weights)))


def _ipopt_options(base, statistic: str = "mean") -> dict:
    """The single jump NLP's options with the robust NLP's IPOPT settings ("mean", "cvar")."""
    options = dict(base.solver_options)
    # Measured at 16 scenarios: the scenarios' trajectories converge to 1e-10 feasibility
    # within 240 iterations, and the dual infeasibility then alternates between 7e-6 and
    # 5e-4 at mu = 1e-11 instead of reaching tol. Accept a point that stays within the
    # acceptable tolerances for 5 iterations.
    # MUMPS's approximate-minimum-fill ordering: measured at N = 10 from the nominal
    # optimum, 16 scenarios, 39 iterations to Solve_Succeeded (27.6 s); with the default
    # ordering each iteration took twice as long and 200 did not converge (nor did AMD).
    # The barrier oracle, measured over the six starts of tmpopt solve --robust on
    # problems/thesis_optimum_scatter.yaml (16 scenarios, one discarded): probing (the
    # single jump's) took 263 iterations, 167 s, the quality function 367, 213 s, to the
    # same optima (to 4e-6 s); loqo took 197 iterations at N = 10 against probing's 72.
    options["ipopt"] = {**options["ipopt"], "acceptable_tol": 1e-6, "acceptable_iter": 5,
                        "acceptable_dual_inf_tol": 1e-3, "mumps_pivot_order": 2,
                        "mu_oracle": "probing"}  # fmt: skip
    if statistic == "cvar":
        # MUMPS's own scalings off: N = 10 converged in 124 iterations, 63 s (not after 150
        # with them), N = 7 in 66, 43 s (not in 240 s). The mean NLP keeps them: without,
        # N = 6 and 7 took 71 and 447 s instead of 13 and 24 s (docs/robust.md).
        options["ipopt"].update(mumps_scaling=0, mumps_permuting_scaling=0)
    return options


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
    discarded: tuple[int, ...] = ()  # scenarios discarded at the extension limit
    second_value: float = math.nan  # the NLP's mean of the other objective (kept scenarios)
    price: float | None = None  # a front NLP's price of that mean
    objective: str = "airtime"  # the objective of ``value``; the other is the second

    @property
    def converged(self) -> bool:
        """Whether IPOPT converged."""
        return ipopt.converged(self.status)

    def mean(self, objective: str) -> float:
        """The NLP's mean over the kept scenarios of ``objective`` ("airtime" [s] or
        "clearance" [m]); NaN for the objective of a CVaR solve."""
        if objective != self.objective:
            return self.second_value
        return self.value if self.statistic == "mean" else math.nan


def scenarios_of(problem, count: int | None = None) -> list:
    """The robust NLP's scenarios: the problem's ``scatter:`` draws (its seed)."""
    count = problem.scatter.scenarios if count is None else count
    return [scattered(problem, v) for v in draw(problem, count, problem.scatter.seed)]


def solve_robust(problem, N: int, start: Design, statistic="mean", level=0.1, scenarios=None,
                 objective=None, discard=None, price=None) -> RobustPoint:  # fmt: skip
    """Maximise a statistic of the scenarios' objective over the design, for one N.

    Parameters
    ----------
    problem : Problem
        The nominal problem; its ``design:`` bounds, ``solver:`` and ``scatter:``.
    N : int
    start : Design
        Start design (every scenario's guess is its own simulated jump there).
    statistic : {"mean", "quantile", "cvar"}
        The NLP maximises the scenarios' mean for ``mean`` and ``quantile`` (see the
        module), their CVaR for ``cvar``.
    level : float
        The lower tail share of ``quantile`` and ``cvar`` (0, 1).
    scenarios : list of Problem, optional
        Defaults to :func:`scenarios_of` the problem.
    objective : {"airtime", "clearance"}, optional
        Defaults to the problem's.
    discard : int, optional
        How many scenarios held at the extension limit may be discarded (see the module);
        defaults to the problem's ``scatter.discard``.
    price : float, optional
        For the mean NLP: maximise the objective's mean plus ``price`` times the other
        objective's mean (s per m for the air-time; the front NLP, see the module).
    """
    if statistic not in STATISTICS:
        raise ProblemError(f"--statistic must be one of {', '.join(STATISTICS)}, got {statistic!r}")
    if not 0.0 < level < 1.0:
        raise ProblemError(f"--level must be in (0, 1), got {level}")
    objective = objective or problem.objective
    scenarios = scenarios_of(problem) if scenarios is None else scenarios
    discard = problem.scatter.discard if discard is None else discard
    S = len(scenarios)
    if not 0 <= discard < S:
        raise ProblemError(f"scatter.discard must be in [0, {S - 1}] for {S} scenarios")
    grid = Grid.from_problem(problem)
    base = problem_jump_nlp(problem, grid)
    if price is not None and statistic == "cvar":
        raise ProblemError("a price of the second objective needs the mean NLP, not cvar")
    robust = build_robust_nlp(base, S, "cvar" if statistic == "cvar" else "mean", level,
                              front=price is not None)  # fmt: skip
    start_point = scenarios_start(
        robust, base, problem, N, start, scenarios, objective, level, discard
    )
    start_point.price = price or 0.0
    run = solve_discarding(robust, grid, start_point, discard)
    # IPOPT relaxes bounds by 1e-8 relative while it iterates: project the design back, as
    # the nominal solve does (tmpopt.design.search.solve), so that it never sits outside its bounds.
    lbx, ubx = design_bounds(problem, base)
    d = robust.design_index
    shared = np.clip(run.x[: robust.n_design], lbx[d], ubx[d])
    values, second = (np.asarray(v).ravel() for v in robust.values(run.x, run.p))
    kept = run.weights > 0
    value = run.objective if robust.statistic == "cvar" else float(np.mean(values[kept]))
    message = f"{S} scenarios; {start_point.fallbacks} started from the nominal jump"
    if run.discarded:
        message += f"; discarded at the extension limit: {', '.join(map(str, run.discarded))}"
    return RobustPoint(
        N=N, design=design_from(shared[:-1], shared[-1:]), statistic=robust.statistic, level=level,
        value=value, scenario_values=values, status=run.status, iterations=run.iterations,
        solve_time_s=run.solve_time_s, build_time_s=robust.build_time_s,
        nominal_starts=start_point.fallbacks, message=message, discarded=run.discarded,
        second_value=float(second[0]), price=price, objective=objective,
    )  # fmt: skip


@dataclass
class ScenarioStart:
    """The robust NLP's start: decision vector, bounds, scenario parameter columns."""

    x0: np.ndarray
    lbx: np.ndarray
    ubx: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray
    columns: np.ndarray  # one column of jump parameters per scenario
    fallbacks: int  # scenarios started from the nominal jump
    beyond: list[int]  # scenarios to discard at the start: beyond the limit, furthest first
    price: float = 0.0  # a front NLP's price of the second objective's mean


def scenarios_start(robust: RobustNLP, base, problem, N, start, scenarios, objective, level,
                    discard) -> ScenarioStart:  # fmt: skip
    """Every scenario along its own simulated jump at the start design (see the module);
    up to ``discard`` scenarios beyond the extension limit there are marked for discarding.

    Their guesses stay clipped at the extension limit: guessed up to their own peak
    instead, the 16-scenario NLP at N = 10 from the nominal optimum took 181 iterations
    instead of 99 (measured)."""
    S = len(scenarios)
    nominal_guess, _ = _guess(base, problem, N, start)
    if nominal_guess is None:
        raise ProblemError(f"the start design does not jump within the extension limit (N={N})")
    columns, guesses, fallbacks, peaks = [], [], 0, []
    for scenario in scenarios:
        columns.append(nlp_parameters(base, scenario, N, objective))
        guess, peak = _guess(base, scenario, N, start, strict=False)
        fallbacks += guess is None
        guesses.append(nominal_guess if guess is None else guess)
        peaks.append(-1.0 if math.isnan(peak) else peak)
    order = [int(k) for k in np.argsort(-np.array(peaks), kind="stable")]
    beyond = [k for k in order if peaks[k] > base.grid.max_fold_state + AT_LIMIT][:discard]
    lbx, ubx = design_bounds(problem, base)
    lbg, ubg = constraint_bounds(problem, base)
    d, o = robust.design_index, robust.other_index
    x0 = [nominal_guess[d], np.tile(nominal_guess[d], S), np.concatenate([g[o] for g in guesses])]
    lb = [lbx[d], np.tile(lbx[d], S), np.tile(lbx[o], S)]
    ub = [ubx[d], np.tile(ubx[d], S), np.tile(ubx[o], S)]
    if robust.statistic == "cvar":
        values0 = np.array([float(base.outputs(g, c)[0 if objective == "airtime" else 1])
                            for g, c in zip(guesses, columns, strict=True)])  # fmt: skip
        t0 = float(np.quantile(values0, level))
        x0 += [np.array([t0]), np.maximum(t0 - values0, 0.0)]
        lb += [np.array([-np.inf]), np.zeros(S)]
        ub += [np.array([np.inf]), np.full(S, np.inf)]
    return ScenarioStart(*(np.concatenate(v) for v in (x0, lb, ub)), *robust.row_bounds(lbg, ubg),
                  np.column_stack(columns), fallbacks, beyond)  # fmt: skip


def _guess(nlp, problem, N, design, strict=True):
    """The NLP's decision vector along the simulated jump of a design (None when it does
    not land, or, ``strict``, does not stay within the extension limit), and the jump's
    peak fold state (NaN when it does not land).

    A scenario's own jump beyond the limit is still its best start (its guess is clipped
    into the NLP's bounds); the nominal jump instead, a different jumper's, started the
    robust NLP at a primal infeasibility of 41 (measured, 16 scenarios, one beyond).
    """
    result = simulate_model(JumpModel.from_design(problem, N, design), GUESS_SETTINGS)
    peak = result.max_fold_state if result.success else math.nan
    if not result.success or (strict and not within_extension_limit(problem, result)):
        return None, peak
    return guess_from_simulation(nlp, result, N, design), peak


def solve_robust_task(task) -> RobustPoint | None:
    """:func:`solve_robust` of a task ``(arguments, keywords)``, for the workers; None for
    a start that does not jump within the extension limit (its ProblemError): no start."""
    arguments, keywords = task
    try:
        return solve_robust(*arguments, **keywords)
    except ProblemError:
        return None
