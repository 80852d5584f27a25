"""The pointwise-assembled NLP derivatives against CasADi's own and against hand-written
ones (tmpopt.numerics.pointwise)."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

import tmpopt
from tmpopt.design.search.nlp_inputs import GUESS_SETTINGS, guess_from_simulation, nlp_parameters
from tmpopt.model.design import Design
from tmpopt.numerics.nlp.jump_nlp import Grid, build_jump_nlp
from tmpopt.numerics.pointwise import PointFunction, pointwise_nlp
from tmpopt.numerics.simulate import JumpModel, simulate_model

from .conftest import PROBLEMS
from .derivative_checks import assert_assembled_equal_casadis


@pytest.mark.parametrize(
    ("objective", "epsilon", "slenderness", "damping"),
    [("airtime", 0.40, False, 0.0), ("clearance", 0.50, True, 0.05)],
)
def test_jump_nlp_derivatives_equal_casadis_of_the_written_out_nlp(
    objective, epsilon, slenderness, damping
):
    """At a simulated jump of a thesis-like design (perturbed off the dynamics, so that
    every multiplier-weighted term counts), the assembled Jacobian, Hessian of the
    Lagrangian and gradient equal CasADi's derivatives of the same NLP written out as one
    SX graph, to rounding; and their sparsity holds every nonzero of CasADi's."""
    grid = Grid(intervals_prejump=4, intervals_rise=8, intervals_descent=9, slenderness=slenderness)
    nlp = build_jump_nlp(grid)
    problem = tmpopt.load_problem(PROBLEMS / "thesis_optimum.yaml")
    if slenderness:
        limit = {"max_slenderness": 15.0}
        problem = problem.model_copy(update={"design": problem.design.model_copy(update=limit)})
    design = Design(0.021, 0.034, 0.040, 0.023, 30.0)
    jump = simulate_model(JumpModel.from_design(problem, 8, design), GUESS_SETTINGS)
    rng = np.random.default_rng(3)
    x0 = guess_from_simulation(nlp, jump, 8, design)
    x0 = x0 + 1e-3 * rng.standard_normal(x0.size)
    p0 = np.asarray(nlp_parameters(nlp, problem, 8, objective, epsilon), float).ravel()
    p0[nlp.parameters.index("damping")] = damping
    p0[nlp.parameters.index("ground_margin")] = 0.004
    lam_g = rng.standard_normal(nlp.constraints.size)

    assert_assembled_equal_casadis(nlp.pointwise, nlp.problem, x0, p0, lam_g)


def test_pointwise_assembly_of_a_hand_differentiated_nlp():
    """A two-variable-per-point function whose second point uses one variable twice: the
    assembled Jacobian and Hessian are the hand-written ones (repeated entries summed)."""
    x, p = ca.SX.sym("x", 3), ca.SX.sym("p")
    u, v = ca.SX.sym("u"), ca.SX.sym("v")
    O = ca.SX.sym("O", 1, 2)
    points = PointFunction("hand_point", ca.vertcat(u, v), p * u**2 * v,
                           np.array([[0, 2], [1, 2]]), O)  # fmt: skip
    # g = (phi(x0, x1) + x2, 3 phi(x2, x2) - p x0 x1), f = x0 x2
    g = ca.vertcat(O[0] + x[2], 3 * O[1] - p * x[0] * x[1])
    nlp = pointwise_nlp(x, p, x[0] * x[2], g, [points], "hand")
    a, b, c, q = 1.3, -0.7, 0.4, 2.0
    lam_f, lam = 0.5, np.array([1.5, -2.0])

    g_value, jacobian = nlp.derivatives["jac_g"]([a, b, c], q)
    expected_g = [q * a**2 * b + c, 3 * q * c**3 - q * a * b]
    np.testing.assert_allclose(np.array(g_value).ravel(), expected_g, rtol=1e-15)
    expected_jacobian = [[2 * q * a * b, q * a**2, 1.0], [-q * b, -q * a, 9 * q * c**2]]
    np.testing.assert_allclose(np.array(ca.densify(jacobian)), expected_jacobian, rtol=1e-15)

    hessian = np.array(ca.densify(nlp.derivatives["hess_lag"]([a, b, c], q, lam_f, lam)))
    full = np.array(
        [
            [lam[0] * 2 * q * b, lam[0] * 2 * q * a - lam[1] * q, lam_f],
            [lam[0] * 2 * q * a - lam[1] * q, 0.0, 0.0],
            [lam_f, 0.0, lam[1] * 18 * q * c],
        ]
    )
    np.testing.assert_allclose(hessian, np.triu(full), rtol=1e-15)
    f_value, gradient = nlp.derivatives["grad_f"]([a, b, c], q)
    assert float(f_value) == a * c
    np.testing.assert_allclose(np.array(gradient).ravel(), [c, 0.0, a], rtol=1e-15)


def test_pointwise_nlp_refuses_constraints_nonlinear_in_the_outputs():
    x, p = ca.SX.sym("x", 2), ca.SX.sym("p")
    u = ca.SX.sym("u")
    O = ca.SX.sym("O", 1, 2)
    points = PointFunction("square_point", u, u**2, np.array([[0, 1]]), O)
    with pytest.raises(ValueError, match="not linear"):
        pointwise_nlp(x, p, x[0], ca.vertcat(O[0] * O[1]), [points], "bad")
    with pytest.raises(ValueError, match="f uses"):
        pointwise_nlp(x, p, O[0], ca.vertcat(O[1]), [points], "bad")
