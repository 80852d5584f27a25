"""Sensitivities of a design optimum: what each parameter and each active constraint costs.

At a local optimum of the design NLP (:mod:`tmpopt.jump_nlp`) the derivative of the
optimal objective with respect to a parameter p is the derivative of the Lagrangian
(the envelope theorem): ``d f*/dp = df/dp + lam_g' dg/dp``, which IPOPT's multipliers
give exactly (CasADi's ``lam_p``). The same multipliers price the constraints: the
multiplier of an active design bound is the objective gained per unit the bound is
moved outwards, and that of Eq. 2.13/2.14 the gain per millimetre the fabrication
margin is relaxed. All of it is of the collocated NLP, which agrees with the
simulator to ~1e-7 s in air-time on the default grid.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from tmpopt.design.search.nlp_inputs import constraint_bounds, design_bounds, nlp_parameters
from tmpopt.design.search.results import DesignPoint
from tmpopt.model.problem import Problem
from tmpopt.numerics.nlp.jump_nlp import LENGTHS, problem_jump_nlp

#: Model parameters reported, with their units (the NLP's own units: SI, radians).
MODEL_PARAMETERS = {
    "kM_hat": "N/rad",
    "kS_hat": "N/rad",
    "theta_M0": "rad",
    "theta_1": "rad",
    "theta_2": "rad",
    "main_fold_factor": "-",
    "attached_m1": "kg",
    "attached_m2": "kg",
    "sheet_thickness": "m",
    "sheet_density": "kg/m^3",
    "mass_share": "-",
    "damping": "N s/m",
    "g": "m/s^2",
    "folding_ratio": "-",
    "displacement": "m",
}
#: The multiplier of an active bound counts as non-zero above this (IPOPT leaves ~tol).
ACTIVE = 1e-7


def resolve_with_multipliers(problem: Problem, point: DesignPoint, p: np.ndarray | None = None):
    """Re-solve a converged point's NLP from its own primal-dual solution; return the
    solution (with ``lam_p``), the parameter vector and the NLP."""
    nlp = problem_jump_nlp(problem, point.warm.grid)
    p = nlp_parameters(nlp, problem, point.N, point.objective, point.epsilon) if p is None else p
    lbx, ubx = design_bounds(problem, nlp, point.epsilon)
    lbg, ubg = constraint_bounds(problem, nlp)
    # IPOPT's warm start from the optimum's own primal-dual point: the re-solve stays on it
    # (a cold re-solve wanders by ~1e-7 s, too much for derivatives of order 1e-5 s).
    solution = nlp.warm_solver(
        x0=point.warm.x,
        lam_x0=point.warm.lam_x,
        lam_g0=point.warm.lam_g,
        p=p,
        lbx=lbx,
        ubx=ubx,
        lbg=lbg,
        ubg=ubg,
    )
    return solution, p, nlp


def sensitivities(problem: Problem, point: DesignPoint) -> pd.DataFrame:
    """The sensitivity table of a converged design point.

    Returns
    -------
    pandas.DataFrame
        One row per quantity: ``kind`` (``parameter``, ``bound`` or ``constraint``),
        ``name``, ``value`` and ``unit`` of the quantity, ``derivative`` of the optimal
        objective (air-time [s] or clearance [m]) per unit of it, and ``active``.
        For bounds the unit is the design variable's (m, or deg for alpha) and the
        derivative is per unit the bound moves outwards; for Eq. 2.13/2.14 it is per
        metre the margin is relaxed. ``elasticity`` is ``derivative * value /
        optimum``: the relative change of the optimum per relative change.
    """
    solution, p, nlp = resolve_with_multipliers(problem, point)
    objective = "air-time [s]" if point.objective == "airtime" else "clearance [m]"
    # CasADi's lam_p is minus the parameter gradient of the Lagrangian of min f; with
    # f = -(objective) it is the gradient of the optimal objective itself (checked
    # against central differences of re-solved NLPs in the tests).
    lam_p = np.asarray(solution["lam_p"]).ravel()
    unused = "displacement" if problem.compression.folding_ratio is not None else "folding_ratio"
    lam_x = np.asarray(solution["lam_x"]).ravel()
    lam_g = np.asarray(solution["lam_g"]).ravel()
    rows = []
    reported = dict(MODEL_PARAMETERS)
    if problem.design.max_slenderness is not None:
        reported["max_slenderness"] = "-"  # what buildability costs, per unit of the limit
    for name, unit in reported.items():
        if name == unused:
            continue  # the compression is given the other way
        index = nlp.parameters.index(name).start
        rows.append(
            {
                "kind": "parameter",
                "name": name,
                "value": float(p[index]),
                "unit": unit,
                "derivative": float(lam_p[index]),
                "active": True,
            }
        )
    rows += _bound_rows(problem, point, solution, nlp, lam_x)
    rows += _constraint_rows(solution, p, nlp, lam_g)
    frame = pd.DataFrame(rows)
    frame.insert(0, "objective", objective)
    # Elasticity: the relative change of the optimum per relative change of the quantity,
    # which makes parameters of different units comparable.
    optimum = point.airtime_s if point.objective == "airtime" else point.clearance_m
    frame["elasticity"] = frame.derivative * frame.value / optimum
    return frame


def _bound_rows(problem, point, solution, nlp, lam_x) -> list[dict]:
    """The price of each design variable's nearer bound: the gain of the optimal objective
    per unit (m, or deg for alpha) the bound moves outwards."""
    rows = []
    # Bounds: IPOPT's lam_x is > 0 at an active upper bound, < 0 at a lower one; moving the
    # bound outwards by one unit gains |lam_x| of -f, i.e. of the objective.
    lbx, ubx = design_bounds(problem, nlp, point.epsilon)
    x = np.asarray(solution["x"]).ravel()
    lengths = nlp.variables.index("lengths_mm")
    alpha = nlp.variables.index("alpha").start
    variables = [(k, lengths.start + i, 1e3, "m") for i, k in enumerate(LENGTHS)]
    variables.append(("alpha_deg", alpha, math.pi / 180, "deg"))
    for name, index, per_unit, unit in variables:
        multiplier = float(lam_x[index])
        at_upper = abs(x[index] - ubx[index]) <= abs(x[index] - lbx[index])
        rows.append(
            {
                "kind": "bound",
                "name": f"{name} {'upper' if at_upper else 'lower'} bound",
                # the variable is in mm (or rad): the bound in m (or deg), the price per unit
                "value": float((ubx if at_upper else lbx)[index]) / per_unit,
                "unit": unit,
                "derivative": abs(multiplier) * per_unit,
                "active": abs(multiplier) > ACTIVE,
            }
        )
    return rows


def _constraint_rows(solution, p, nlp, lam_g) -> list[dict]:
    """The price of Eq. 2.13 and 2.14: the gain per metre their margin is relaxed."""
    x = np.asarray(solution["x"]).ravel()
    rows = []
    for name in ("eq_2_13", "eq_2_14"):
        index = nlp.constraints.index(name).start
        multiplier = float(lam_g[index])  # < 0 when the lower bound (the margin) binds
        rows.append(
            {
                "kind": "constraint",
                "name": name.replace("eq_", "Eq. ").replace("_", "."),
                "value": float(np.asarray(nlp.constraint_values(x, p)).ravel()[index]) / 1e3,
                "unit": "m",
                # the constraint is in mm: per metre of relaxation
                "derivative": abs(multiplier) * 1e3,
                "active": abs(multiplier) > ACTIVE,
            }
        )
    return rows
