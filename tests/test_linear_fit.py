"""The linear-TMP fit of Section 2.5 (Eq. 2.15): a known answer, the slack formulation
against a direct evaluation, the energy ratio, and the command."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pandas as pd
import pytest

import tmpopt
from tmpopt.cli import main
from tmpopt.design.linear.fit import (
    THESIS_DESIGNS,
    energy_ratio,
    evaluate_fit,
    ideal_spring,
    linear_crease,
    solve_fit,
    tmp_forces,
)
from tmpopt.model.design import Design

from .conftest import PROBLEMS

FIT = PROBLEMS / "linear_fit.yaml"
#: A design inside the Table 2.2 bounds, away from all of them, meeting 2.13 and 2.14.
KNOWN = Design(0.031, 0.026, 0.034, 0.028, 55.0)


@pytest.fixture(scope="module")
def problem():
    return tmpopt.load_problem(FIT, {"linear_fit.samples": 400})


@pytest.mark.parametrize("norm", ["l1", "linf", "l2"])
def test_a_target_that_is_a_tmp_is_fitted_exactly(problem, norm):
    ideal = ideal_spring(problem)
    assert not KNOWN.violations()
    target = tmp_forces(8, KNOWN, linear_crease(problem), ideal.displacements_m)
    own = replace(ideal, target_N=target)
    start = Design(0.030, 0.030, 0.030, 0.030, 50.0)
    point = solve_fit(problem, 8, start, own, norm)
    assert point.converged, point.status
    e = point.evaluation
    assert e.max_abs_error_N < 1e-6  # the forces are O(1) N

    # The force depends on c, l and m only through the main-fold crease length c + l + m
    # (Eq. 2.5): that, d and alpha are recovered, to the solver tolerance.
    def identifiable(design):
        return [design.c + design.l + design.m, design.d, design.alpha_deg]

    np.testing.assert_allclose(identifiable(e.design), identifiable(KNOWN), rtol=1e-6)


def test_slack_l1_objective_equals_eq_2_15_evaluated_directly(problem):
    ideal = ideal_spring(problem)
    point = solve_fit(problem, 8, Design(0.03, 0.03, 0.03, 0.03, 50.0), ideal, "l1")
    assert point.converged
    # Eq. 2.15 by hand: sum over the samples of |F_TMP(u_i) - F_f u_i / u_f|
    u = np.linspace(0.0, ideal.final_displacement_m, 400)
    F = tmp_forces(8, point.evaluation.design, linear_crease(problem), u)
    by_hand = np.sum(np.abs(F - ideal.final_force_N * u / u[-1]))
    assert point.nlp_objective == pytest.approx(by_hand, rel=1e-6)
    assert point.evaluation.error_N == pytest.approx(by_hand, rel=1e-12)


def test_energy_ratio_is_one_for_a_linear_response_and_matches_the_closed_form():
    u = np.linspace(0.0, 0.1, 50)
    assert energy_ratio(u, 37.0 * u) == pytest.approx(1.0, rel=1e-14)
    assert energy_ratio(u, 37.0 * u**2) == pytest.approx(2.0 / 3.0, rel=1e-3)  # trapezoid
    problem = tmpopt.load_problem(FIT)
    ideal = ideal_spring(problem)
    N, design, _ = THESIS_DESIGNS["thesis_simplex"]
    closed_form = evaluate_fit(problem, N, design, ideal).energy_ratio_to_ideal
    sampled = energy_ratio(
        ideal.displacements_m, tmp_forces(N, design, linear_crease(problem), ideal.displacements_m)
    )
    assert closed_form == pytest.approx(sampled, rel=1e-4)


def test_ideal_spring_goes_through_the_reference_final_point(problem):
    ideal = ideal_spring(problem)
    reference = tmp_forces(
        8,
        Design(0.0211, 0.0342, 0.0399, 0.0232, 30.0),
        problem.crease_model(),
        [ideal.final_displacement_m],
    )
    assert ideal.forces_N[-1] == pytest.approx(float(reference[0]), rel=1e-12)
    assert ideal.forces_N[0] == 0.0
    rest = 8 * 0.0342 * math.sin(math.radians(60))  # N d sin(theta_M0)
    assert 0 < ideal.final_displacement_m < rest  # compressed, not through the flat state


@pytest.mark.slow
def test_fit_linear_command_beats_the_thesis_designs(tmp_path, capsys):
    out = tmp_path / "fit"
    assert main(["fit-linear", str(FIT), "--out", str(out)]) == 0
    table = pd.read_csv(out / "linear_fit.csv")
    for column in (
        "N",
        "c",
        "d",
        "l",
        "m",
        "alpha_deg",
        "error_N",
        "max_abs_error_N",
        "energy_ratio_to_ideal",
        "final_displacement_m",
        "final_force_N",
        "n_samples",
    ):
        assert column in table.columns
    assert set(table.source) == {"tmpopt", "thesis_powell", "thesis_simplex"}
    assert (table.n_samples == 2000).all()
    best = table[table.best].iloc[0]
    assert best.error_N < table[table.source != "tmpopt"].error_N.min()
    assert (out / "linear_fit.png").stat().st_size > 0


@pytest.mark.slow
def test_solve_with_linear_reference_simulates_the_fitted_tmp(tmp_path):
    from tmpopt.design.linear.reference import linear_reference_problem

    fit_out, solve_out = tmp_path / "fit", tmp_path / "solve"
    narrow = ["--set", "design.N=[8, 8]"]
    assert (
        main(
            [
                "fit-linear",
                str(FIT),
                "--out",
                str(fit_out),
                *narrow,
                "--set",
                "linear_fit.samples=200",
            ]
        )
        == 0
    )
    fit_csv = fit_out / "linear_fit.csv"
    args = [
        "solve",
        str(FIT),
        "--out",
        str(solve_out),
        *narrow,
        "--starts",
        "1",
        "--screen",
        "30",
        "--linear-reference",
        str(fit_csv),
    ]
    assert main(args) == 0
    table = pd.read_csv(solve_out / "linear_reference.csv")
    assert list(table.jumper) == ["nonlinear optimum", "fitted linear TMP"]
    fitted = pd.read_csv(fit_csv).query("best").iloc[0]
    linear = table.iloc[1]
    for key in ("N", "c", "d", "l", "m", "alpha_deg", "kM_hat", "kS_hat"):
        assert linear[key] == pytest.approx(fitted[key], rel=1e-12)
    assert linear.compression_m == pytest.approx(fitted.final_displacement_m, rel=1e-12)
    jump = tmpopt.simulate(linear_reference_problem(tmpopt.load_problem(FIT), fit_csv))
    assert linear.airtime_s == pytest.approx(jump.airtime_s, abs=1e-12)
