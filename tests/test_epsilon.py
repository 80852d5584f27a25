"""The epsilon-constraint machinery on a bi-objective NLP with an analytic front.

Maximise f1 = x and f2 = y over the unit quarter disc x^2 + y^2 <= 1, x, y >= 0:
the front is the quarter circle f1 = sqrt(1 - f2^2).
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from tmpopt.design.front import epsilon as eps_method


def _toy_solver():
    x = ca.SX.sym("x", 2)
    p = ca.SX.sym("p", 2)  # p[0]: epsilon on f2; p[1]: 1 to maximise f1, 0 to maximise f2
    objective = -(p[1] * x[0] + (1 - p[1]) * x[1])
    g = ca.vertcat(1 - x[0] ** 2 - x[1] ** 2, x[1] - p[0])
    return ca.nlpsol(
        "toy",
        "ipopt",
        {"x": x, "p": p, "f": objective, "g": g},
        {"print_time": False, "ipopt": {"print_level": 0, "sb": "yes", "tol": 1e-12}},
    )


SOLVER = _toy_solver()


def toy_solve(epsilon, warm, maximise_f1=True):
    x0 = warm if warm is not None else [0.5, 0.5]
    sol = SOLVER(x0=x0, p=[epsilon, 1.0 if maximise_f1 else 0.0], lbx=0, ubx=2, lbg=0, ubg=np.inf)
    status = SOLVER.stats()["return_status"]
    x = np.asarray(sol["x"]).ravel()
    if status == "Infeasible_Problem_Detected":
        return eps_method.Outcome(epsilon, np.nan, np.nan, eps_method.INFEASIBLE, status)
    if status != "Solve_Succeeded":
        return eps_method.Outcome(epsilon, np.nan, np.nan, eps_method.FAILED, status)
    return eps_method.Outcome(epsilon, x[0], x[1], eps_method.OPTIMAL, status, warm=x)


def trace_toy(points):
    primary = toy_solve(-1.0, None, maximise_f1=True)
    secondary = toy_solve(-1.0, None, maximise_f1=False)
    grid = eps_method.epsilon_grid(primary.secondary, secondary.secondary, points)
    settled, chains = eps_method.plan_chains(grid, primary, secondary)
    outcomes = settled + [o for chain in chains for o in eps_method.run_chain(toy_solve, chain)]
    return sorted(outcomes, key=lambda o: o.epsilon)


def test_sweep_traces_the_analytic_front_to_1e_6():
    outcomes = trace_toy(21)
    assert len(outcomes) == 21 and all(o.optimal for o in outcomes)
    f1 = np.array([o.primary for o in outcomes])
    f2 = np.array([o.secondary for o in outcomes])
    np.testing.assert_allclose(f2, np.linspace(0.0, 1.0, 21), atol=1e-6)  # the bound is active
    np.testing.assert_allclose(f1, np.sqrt(np.clip(1 - f2**2, 0, None)), atol=1e-6)
    assert eps_method.non_dominated(np.column_stack([f1, f2])).all()


def test_chains_start_at_both_ends_and_meet_in_the_middle():
    primary = eps_method.Outcome(0.0, 1.0, 0.0, eps_method.OPTIMAL)
    secondary = eps_method.Outcome(0.0, 0.0, 1.0, eps_method.OPTIMAL)
    settled, chains = eps_method.plan_chains(np.linspace(0, 1, 7), primary, secondary)
    assert [o.epsilon for o in settled] == [0.0, 1.0]
    assert chains[0].anchor is primary and chains[0].epsilons == pytest.approx(
        (1 / 6, 2 / 6, 3 / 6)
    )
    assert chains[1].anchor is secondary and chains[1].epsilons == pytest.approx((5 / 6, 4 / 6))


def test_epsilon_beyond_reach_is_infeasible_not_failed():
    primary = toy_solve(-1.0, None, maximise_f1=True)
    secondary = eps_method.Outcome(-1.0, 0.6, 0.8, eps_method.OPTIMAL, warm=[0.6, 0.8])
    # The secondary optimum claimed here (0.8) is below the true one (1.0): planned
    # epsilons above it are reported infeasible without a solve.
    settled, _ = eps_method.plan_chains([0.0, 0.9, 1.0], primary, secondary)
    assert [o.status for o in settled[1:]] == [eps_method.INFEASIBLE] * 2
    # IPOPT's own verdict on a truly infeasible bound, and the ones after it in a chain.
    chain = eps_method.Chain(primary, (0.5, 1.5, 2.0))
    outcomes = eps_method.run_chain(toy_solve, chain)
    assert [o.status for o in outcomes] == [
        eps_method.OPTIMAL,
        eps_method.INFEASIBLE,
        eps_method.INFEASIBLE,
    ]
    assert "already" in outcomes[2].message  # decided without a solve


def test_non_dominated_filter():
    values = np.array([[1, 0], [0, 1], [0.5, 0.5], [0.4, 0.4], [0.5, 0.5], [np.nan, 2]])
    assert eps_method.non_dominated(values).tolist() == [True, True, True, False, False, False]


def _non_dominated_by_definition(values, keep_duplicates):
    """Each row against every other: dominated when another is at least as good in both
    values and better in one; duplicates after the first left out unless kept."""
    keep = []
    for i, v in enumerate(values):
        others = [w for j, w in enumerate(values) if j != i and not np.isnan(w).any()]
        dominated = any((w >= v).all() and (w > v).any() for w in others)
        duplicate_before = any((w == v).all() for w in values[:i])
        keep.append(not np.isnan(v).any() and not dominated
                    and (keep_duplicates or not duplicate_before))  # fmt: skip
    return keep


def test_non_dominated_filter_agrees_with_its_definition():
    rng = np.random.default_rng(5)
    for trial in range(40):
        n = int(rng.integers(1, 60))
        # Few distinct values, so that ties in one value and exact duplicates are common.
        values = rng.integers(0, 6, size=(n, 2)).astype(float)
        values[rng.random((n, 2)) < 0.05] = np.nan
        values[rng.random((n, 2)) < 0.05] = -0.0
        values[rng.random((n, 2)) < 0.03] = np.inf
        values[rng.random((n, 2)) < 0.03] = -np.inf
        for keep_duplicates in (False, True):
            expected = _non_dominated_by_definition(values, keep_duplicates)
            got = eps_method.non_dominated(values, keep_duplicates=keep_duplicates)
            assert got.tolist() == expected, (trial, values.tolist(), keep_duplicates)
    assert eps_method.non_dominated(np.empty((0, 2))).tolist() == []


def test_hypervolume_is_exact_and_agrees_with_pymoo():
    from pymoo.indicators.hv import HV

    values = np.array([[3.0, 1.0], [2.0, 2.0], [1.0, 3.0], [0.5, 0.5]])
    # By hand: staircase 3x1 + 2x(2-1) + 1x(3-2) = 6 above (0, 0).
    assert eps_method.hypervolume(values, (0.0, 0.0)) == pytest.approx(6.0)
    rng = np.random.default_rng(3)
    points = rng.uniform(0.1, 1.0, (30, 2))
    reference = np.array([0.05, 0.02])
    expected = HV(ref_point=-reference)(-points)  # pymoo minimises
    assert eps_method.hypervolume(points, reference) == pytest.approx(expected, rel=1e-12)


def test_knee_of_a_quarter_circle_is_at_45_degrees():
    angles = np.linspace(0, np.pi / 2, 19)
    front = np.column_stack([np.cos(angles), np.sin(angles)])
    assert eps_method.knee_index(front) == 9
