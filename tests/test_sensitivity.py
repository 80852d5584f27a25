"""Sensitivities of the design optimum against central differences of re-solved NLPs."""

from __future__ import annotations

import numpy as np
import pytest

import tmpopt
from tmpopt.design.search.nlp_inputs import design_bounds
from tmpopt.design.search.solve import solve_point
from tmpopt.design.search.starts import screened_starts
from tmpopt.design.sensitivity import resolve_with_multipliers, sensitivities

from .conftest import PROBLEMS


@pytest.fixture(scope="module")
def optimum():
    problem = tmpopt.load_problem(PROBLEMS / "thesis_optimum.yaml")
    start = screened_starts(problem, 10, "airtime", 1, 300)[0]
    point = solve_point(problem, 10, "airtime", start)
    assert point.success
    return problem, point, sensitivities(problem, point)


def _airtime(nlp, solution, p):
    return float(nlp.outputs(solution["x"], p)[0])


@pytest.mark.parametrize(
    "name",
    ["kM_hat", "kS_hat", "theta_M0", "attached_m1", "attached_m2", "folding_ratio", "damping"],
)
def test_parameter_sensitivities_match_central_differences(optimum, name):
    problem, point, table = optimum
    solution, p, nlp = resolve_with_multipliers(problem, point)
    i = nlp.parameters.index(name).start
    h = 1e-4 * max(abs(p[i]), 1e-2)
    values = []
    for sign in (1, -1):
        q = p.copy()
        q[i] += sign * h
        values.append(_airtime(nlp, resolve_with_multipliers(problem, point, q)[0], q))
    difference = (values[0] - values[1]) / (2 * h)
    reported = float(table.loc[table.name == name, "derivative"].iloc[0])
    assert reported == pytest.approx(difference, rel=1e-3)


def _resolve_with_bounds(problem, point, change):
    solution, p, nlp = resolve_with_multipliers(problem, point)
    lbx, ubx = design_bounds(problem, nlp)
    lbg, ubg = nlp.constraints.bounds()
    change(nlp, lbx, ubx, lbg)
    moved = nlp.warm_solver(
        x0=point.warm.x,
        lam_x0=point.warm.lam_x,
        lam_g0=point.warm.lam_g,
        p=p,
        lbx=lbx,
        ubx=ubx,
        lbg=lbg,
        ubg=ubg,
    )
    return _airtime(nlp, moved, p) - _airtime(nlp, solution, p)


def test_active_bound_and_eq_2_14_prices_match_re_solves(optimum):
    problem, point, table = optimum
    active = table[table.active & (table.kind != "parameter")]
    assert set(active.name) == {"c lower bound", "l upper bound", "m lower bound", "Eq. 2.14"}
    h_mm = 1e-3  # a micrometre

    def widen_l(step):
        def change(nlp, lbx, ubx, lbg):
            ubx[nlp.variables.index("lengths_mm").start + 2] += step

        return change

    def relax_2_14(step):
        def change(nlp, lbx, ubx, lbg):
            lbg[nlp.constraints.index("eq_2_14").start] -= step

        return change

    for name, change in (("l upper bound", widen_l), ("Eq. 2.14", relax_2_14)):
        # Central difference: the bound stays active whether it moves out or in.
        gained = _resolve_with_bounds(problem, point, change(h_mm))
        lost = _resolve_with_bounds(problem, point, change(-h_mm))
        reported = float(table.loc[table.name == name, "derivative"].iloc[0])
        assert reported == pytest.approx((gained - lost) / (2 * h_mm * 1e-3), rel=1e-3)
    inactive = table[(table.kind != "parameter") & ~table.active]
    assert np.all(inactive.derivative < 1e-5)


def test_parameters_that_enter_only_as_a_product_have_equal_elasticities(optimum):
    # F_main is proportional to main_fold_factor * kM_hat (Eq. 2.1), and the sheet mass to
    # mass_share * thickness * density (Appendix C): their elasticities must agree.
    _, _, table = optimum
    e = table.set_index("name").elasticity
    assert e["kM_hat"] == pytest.approx(e["main_fold_factor"], rel=1e-6)
    assert e["sheet_thickness"] == pytest.approx(e["sheet_density"], rel=1e-6)
    assert e["sheet_thickness"] == pytest.approx(e["mass_share"], rel=1e-6)


def test_the_warm_solver_with_assembled_derivatives_takes_casadis_iterates(optimum):
    """The warm solver evaluates the NLP through the assembled pointwise derivatives
    (tmpopt.numerics.pointwise); a warm solver of the written-out SX NLP that derives its
    own (nlpsol's default) must take the same iterates, to rounding."""
    import casadi as ca

    from tmpopt.numerics import ipopt

    problem, point, _ = optimum
    solution, p, nlp = resolve_with_multipliers(problem, point)
    options = dict(nlp.solver_options)
    options["ipopt"] = {**options["ipopt"], **ipopt.WARM_START}
    own = ca.nlpsol("own_derivatives", "ipopt", nlp.problem, options)
    lbx, ubx = design_bounds(problem, nlp)
    lbg, ubg = nlp.constraints.bounds()
    ubx[nlp.variables.index("lengths_mm").start + 2] += 1e-3  # widen l by a micrometre
    args = dict(x0=point.warm.x, lam_x0=point.warm.lam_x, lam_g0=point.warm.lam_g, p=p,
                lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)  # fmt: skip
    shared, reference = nlp.warm_solver(**args), own(**args)
    assert nlp.warm_solver.stats()["iter_count"] == own.stats()["iter_count"] > 0
    for key in ("x", "lam_g", "lam_x", "lam_p"):
        mine, theirs = np.asarray(shared[key]).ravel(), np.asarray(reference[key]).ravel()
        # measured: 1.4e-14 of the largest entry (x), 7e-16 (lam_g)
        np.testing.assert_allclose(mine, theirs, rtol=0, atol=1e-12 * np.max(np.abs(theirs)))
