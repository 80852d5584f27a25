"""Calibration against jump summaries (air-time and clearance per trial, Table 3.7).

The collocated jump of :mod:`tmpopt.jump_nlp` is reused as the model: its constraint
function ``g(x, p)`` and outputs (air-time, clearance, the lower mass's height at every
flight point) are called with the design held at the problem's own and with the
parameter vector ``p`` an expression of the fitted parameters (crease-stiffness
scales, damping, the share of the sheet mass at the ends, fold limits, rest angle).
The estimation NLP is then one CasADi problem over the trajectory and the parameters
together, solved by IPOPT:

    min 1/2 sum_i ((airtime - a_i) / sa_i)^2 + ((clearance - c_i) / sc_i)^2
    s.t. the collocated jump, and clearance >= y1 at every flight point.

The design NLP finds the apex by maximising the height at the free junction of its
rise and descent segments; a fit has no such objective, so the last constraint makes
the junction the highest point of the flight.

With the standard deviations of the data as known noise, the information criterion is
``chi^2 + 2 k`` (the likelihood with known variance), reported in ``aicc``.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from tmpopt.calibration.data import Measurements
from tmpopt.calibration.effects import SCALES, check_applicable, parameter_layout, problem_updates
from tmpopt.design.nlp_inputs import GUESS_SETTINGS, guess_from_simulation, nlp_parameters
from tmpopt.design.points import NO_EPSILON
from tmpopt.errors import DataError, SolveError
from tmpopt.model.design import Design
from tmpopt.model.problem import Problem
from tmpopt.numerics.estimation import ModelFit, as_scipy_sparse, implicit_covariance, intervals
from tmpopt.numerics.jump_nlp import LENGTHS, MM, problem_jump_nlp
from tmpopt.numerics.simulate import JumpModel, simulate_model

#: Uncertainty of a summary without a standard deviation: one video frame at 240 frames/s
#: for the air-time, 5 mm (a fifth of the 1-inch grid of Section 3.3) for the clearance.
DEFAULT_AIRTIME_STD_S = 1 / 240
DEFAULT_CLEARANCE_STD_M = 0.005


def _parameter_expressions(problem: Problem, effects, theta) -> dict:
    """The design NLP's parameters that the fitted ones change, as expressions of theta."""
    crease, jumper = problem.crease_model(), problem.jumper
    values = {"kM_hat": crease.kM_hat * theta[0], "kS_hat": crease.kS_hat * theta[1]}
    offset = len(SCALES)
    for effect in effects:
        v = theta[offset : offset + len(effect.parameters)]
        offset += len(effect.parameters)
        if effect.name == "viscous_damping":
            values["damping"] = jumper.damping_Ns_m + v[0]
        elif effect.name == "distributed_mass":
            values["mass_share"] = v[0]
        elif effect.name == "fold_limit":
            values["theta_1"], values["theta_2"] = crease.theta_1 + v[0], crease.theta_2 + v[1]
        elif effect.name == "rest_angle":
            values["theta_M0"] = crease.theta_M0 + v[0]
        else:
            raise DataError(f"{effect.name} does not apply to jump summaries")
    return values


def _simulated_start(problem, effects, starts, bounds):
    """A start the simulator can jump: the neutral parameters, or else the effects'
    parameters moved a little into their range (a jumper that reaches full extension
    without damping, as the linear jumper does from 0.110 m, jumps with a little)."""
    messages = []
    free = bounds[:, 0] < bounds[:, 1]
    for fraction in (0.0, 1e-3, 1e-2, 1e-1):
        trial = np.where(free[2:], starts[2:] + fraction * (bounds[2:, 1] - starts[2:]), starts[2:])
        candidate = np.concatenate([starts[:2], trial])
        simulated = simulate_model(
            JumpModel.from_problem(changed_problem(problem, effects, candidate)), GUESS_SETTINGS
        )
        if simulated.success:
            return candidate, simulated
        messages.append(simulated.message)
    raise SolveError(
        f"{problem.name}: no start of the fit can be simulated (the declared jump: {messages[0]})"
    )


def _spread(frame, column: str, default: float) -> np.ndarray:
    if column not in frame:
        return np.full(len(frame), default)
    values = frame[column].to_numpy()
    return np.where(values > 0, values, default)


def changed_problem(problem: Problem, effects, values) -> Problem:
    """The declared problem with fitted parameter values (scales first, then the effects')."""
    names = list(SCALES) + [p.name for e in effects for p in e.parameters]
    by_name = dict(zip(names, map(float, values), strict=True))
    return problem.with_updates(problem_updates(problem, [e.name for e in effects], by_name))


def fit_summaries(problem: Problem, data: Measurements, effects=(), fit_rows=None) -> ModelFit:
    """Weighted least-squares fit of the jump model to air-times and clearances.

    Parameters
    ----------
    problem : Problem
        The declared model; its ``tmp`` design is the jumper measured.
    data : Measurements
        Jump summaries; a row is weighted by its uncertainty, ``airtime_std_s`` and
        ``clearance_std_m`` (default :data:`DEFAULT_AIRTIME_STD_S`,
        :data:`DEFAULT_CLEARANCE_STD_M`) over the root of ``trials`` (default 1).
    effects : sequence of tmpopt.effects.Effect
        Those that act through the jump model's parameters.
    fit_rows : boolean array, optional
        The rows fitted; the residual is reported for every row.

    Returns
    -------
    ModelFit
        ``residual``/``model``: air-time of every row [s], then clearance [m];
        ``rss`` is the chi-square (residuals in standard deviations).
    """
    effects = check_applicable(data, "jump_summaries", "a summary fit", effects)
    frame = data.frame
    n_rows = len(frame)
    rows = np.ones(n_rows, bool) if fit_rows is None else np.asarray(fit_rows, bool)
    airtime = frame.airtime_s.to_numpy()
    clearance = frame.clearance_m.to_numpy()
    # Each row's uncertainty: the spread of single jumps over the root of the jumps averaged.
    trials = frame["trials"].to_numpy() if "trials" in frame else np.ones(n_rows)
    sa = _spread(frame, "airtime_std_s", DEFAULT_AIRTIME_STD_S) / np.sqrt(trials)
    sc = _spread(frame, "clearance_std_m", DEFAULT_CLEARANCE_STD_M) / np.sqrt(trials)

    nlp = problem_jump_nlp(problem)
    geometry = problem.geometry()
    N = int(geometry.N)
    spec = problem.tmp
    design = Design(c=spec.c, d=spec.d, l=spec.l, m=spec.m, alpha_deg=spec.alpha_deg)
    p0 = nlp_parameters(nlp, problem, N, "airtime", NO_EPSILON, ground_margin_m=0.0)

    layout = parameter_layout(problem, effects)
    names, units, bounds, starts = layout.names, layout.units, layout.bounds, layout.neutral
    theta = ca.MX.sym("theta", len(names))
    x = ca.MX.sym("x", nlp.variables.size)
    p_expr = ca.MX(ca.DM(p0))
    for key, expr in _parameter_expressions(problem, effects, theta).items():
        index = nlp.parameters.index(key)
        p_expr[index.start] = expr
    g = nlp.constraint_values(x, p_expr)
    model_airtime, model_clearance, y1, _, _ = nlp.outputs(x, p_expr)
    apex = ca.vec(model_clearance - y1)
    z_a = (model_airtime - ca.DM(airtime)) / ca.DM(sa)
    z_c = (model_clearance - ca.DM(clearance)) / ca.DM(sc)
    weights = ca.DM(rows.astype(float))
    objective = 0.5 * (ca.sumsqr(ca.sqrt(weights) * z_a) + ca.sumsqr(ca.sqrt(weights) * z_c))
    w = ca.vertcat(x, theta)
    constraints = ca.vertcat(g, apex)
    solver = ca.nlpsol(
        "summary_fit",
        "ipopt",
        {"x": w, "f": objective, "g": constraints},
        {
            "expand": True,
            "print_time": False,
            "ipopt": {
                "print_level": 0,
                "sb": "yes",
                "tol": 1e-10,
                "max_iter": 1000,
                "max_wall_time": problem.solver.max_wall_time_s,
                "mu_strategy": "adaptive",
            },
        },
    )
    lbx, ubx = nlp.variables.bounds()
    lengths = np.array([getattr(design, k) for k in LENGTHS]) * MM
    lbx[nlp.variables.index("lengths_mm")] = ubx[nlp.variables.index("lengths_mm")] = lengths
    alpha = math.radians(design.alpha_deg)
    lbx[nlp.variables.index("alpha")] = ubx[nlp.variables.index("alpha")] = alpha
    # No epsilon bound in a fit: its elastic slack is held at zero.
    slack = nlp.variables.index("epsilon_slack_milli")
    lbx[slack] = ubx[slack] = 0.0
    lbg, ubg = nlp.constraints.bounds()
    # The design is the one measured: the fabrication constraints do not bind a fit.
    for name in ("eq_2_13", "eq_2_14", "epsilon"):
        index = nlp.constraints.index(name)
        lbg[index], ubg[index] = -np.inf, np.inf
    n_apex = int(apex.numel())
    lbg = np.concatenate([lbg, np.zeros(n_apex)])
    ubg = np.concatenate([ubg, np.full(n_apex, np.inf)])

    starts, simulated = _simulated_start(problem, effects, np.array(starts), bounds)
    x0 = guess_from_simulation(nlp, simulated, N, design)
    solution = solver(
        x0=np.concatenate([x0, starts]),
        lbx=np.concatenate([lbx, bounds[:, 0]]),
        ubx=np.concatenate([ubx, bounds[:, 1]]),
        lbg=lbg,
        ubg=ubg,
    )
    status = solver.stats()["return_status"]
    if status not in ("Solve_Succeeded", "Solved_To_Acceptable_Level"):
        label = ", ".join(e.name for e in effects) or "baseline"
        raise SolveError(f"the summary fit ({label}) did not converge: {status}")
    w_opt = np.asarray(solution["x"]).ravel()
    values = w_opt[nlp.variables.size :]

    z = ca.vertcat(z_a, z_c)
    fns = ca.Function("fit", [w], [model_airtime, model_clearance, z, ca.jacobian(z, w)])
    a_model, c_model, z_val, Jz = fns(w_opt)
    a_model, c_model = float(a_model), float(c_model)
    model_values = np.concatenate([np.full(n_rows, a_model), np.full(n_rows, c_model)])
    measured = np.concatenate([airtime, clearance])
    fitted = np.concatenate([rows, rows])
    z_val = np.asarray(z_val).ravel()
    chi2 = float(z_val[fitted] @ z_val[fitted])
    keep = [i for i in range(len(names)) if bounds[i, 0] < bounds[i, 1]]
    n, k = int(fitted.sum()), len(keep)
    if k:
        jac_g = ca.Function("jac_g", [w], [constraints, ca.jacobian(constraints, w)])
        g_val, A = jac_g(w_opt)
        g_val = np.asarray(g_val).ravel()
        active = np.flatnonzero((np.abs(g_val - lbg) < 1e-7) | (np.abs(g_val - ubg) < 1e-7))
        all_lbx = np.concatenate([lbx, bounds[:, 0]])
        all_ubx = np.concatenate([ubx, bounds[:, 1]])
        parameter_columns = [nlp.variables.size + i for i in keep]
        dependent = np.setdiff1d(np.flatnonzero(all_lbx < all_ubx), parameter_columns)
        # With the noise known (the data's standard deviations), the covariance is
        # (G'G)^-1 itself: rss / (n - k) is replaced by 1.
        covariance = implicit_covariance(
            as_scipy_sparse(Jz)[np.flatnonzero(fitted)],
            as_scipy_sparse(A)[active],
            parameter_columns,
            dependent,
            rss=float(max(n - k, 1)),
            n=n,
        )
        ci95, correlation = intervals(covariance, 10**6)  # normal quantile: known noise
    else:
        ci95, correlation = np.zeros(0), np.zeros((0, 0))
    return ModelFit(
        effects=tuple(e.name for e in effects),
        names=tuple(names[i] for i in keep),
        values=values[keep],
        ci95=ci95,
        correlation=correlation,
        residual=measured - model_values,
        model=model_values,
        rss=chi2,
        n=n,
        status=status,
        unit="s|m",
        units=tuple(units[i] for i in keep),
        known_noise=True,
    )
