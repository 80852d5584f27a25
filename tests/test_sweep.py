"""Parametric studies (Section 2.3): what each parameter does, checked against the
equations by hand."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import tmpopt
from tmpopt.cli import main
from tmpopt.design.sweep import base_design, default_values, run_sweep

from .conftest import PROBLEMS

THESIS = PROBLEMS / "thesis_optimum.yaml"
REFERENCE = json.loads((Path(__file__).parent / "reference" / "design_md_values.json").read_text())


@pytest.fixture(scope="module")
def problem():
    return tmpopt.load_problem(THESIS)


def test_sweeping_c_leaves_the_sub_fold_term_unchanged(problem):
    points = run_sweep(problem, {"c": default_values(problem, "c")})
    sub = np.array([p.sub_forces_N for p in points])
    np.testing.assert_allclose(
        sub, np.tile(sub[0], (len(sub), 1)), rtol=1e-13
    )  # L_S = d / sin(alpha)
    main_final = [p.main_forces_N[-1] for p in points]
    assert np.all(np.diff(main_final) > 0)  # Eq. 2.5: L_M = c + l + m grows with c


def test_sweeping_N_at_fixed_folding_ratio_scales_the_final_displacement(problem):
    points = run_sweep(problem, {"N": [6, 8, 10]})
    d = base_design(problem)["d"]
    for p in points:
        # Eq. 2.7: theta_Mf = 90 deg (1 - FR); Eq. 2.2: h = N d sin(theta_M)
        by_hand = p.N * d * (math.sin(math.radians(60)) - math.sin(math.radians(90 * 0.25)))
        assert p.displacements_m[-1] == pytest.approx(by_hand, rel=1e-14)


def test_designs_that_violate_the_fabrication_constraints_are_marked_not_dropped(problem):
    points = run_sweep(problem, {"alpha_deg": [30.0, 50.0]})
    assert len(points) == 2
    assert points[0].violations == ("Eq. 2.14",) and points[1].violations == ()
    assert np.isfinite(points[0].forces_N).all()


def test_jump_response_reproduces_the_design_md_reference_jump():
    problem = tmpopt.load_problem(PROBLEMS / "nonlinear_jumper.yaml")
    (point,) = run_sweep(problem, {"N": [8]}, response="jump", base="tmp")
    expected = REFERENCE["nonlinear"]["airtime_s"]
    assert point.airtime_s == pytest.approx(expected["value"], abs=expected["tol"])


def test_sweep_all_command_writes_the_table_2_1_study(tmp_path):
    assert main(["sweep", str(THESIS), "--all", "--out", str(tmp_path)]) == 0
    table = pd.read_csv(tmp_path / "sweep.csv")
    assert list(table.groupby("parameter", sort=False).size()) == [5] * 6
    assert {p.name for p in tmp_path.iterdir()} == {
        "sweep.csv",
        "sweep_all_1.png",
        "sweep_all_2.png",
        "run.json",
    }


@pytest.mark.parametrize(
    "args, words",
    [
        (["--param", "colour"], "--param must be one of"),
        (["--param", "c", "--range", "0.02:0.04"], "LOW:HIGH:COUNT"),
        (["--param", "N", "--values", "8.5"], "whole numbers"),
        ([], "give --param"),
    ],
)
def test_bad_sweep_options_are_one_line_errors(args, words, tmp_path, capsys):
    assert main(["sweep", str(THESIS), "--out", str(tmp_path), *args]) == 2
    assert words in capsys.readouterr().err


def test_robust_bands_collapse_to_the_nominal_jump_without_scatter(tmp_path):
    # A scatter section whose only spread is zero: every Monte Carlo jump is the nominal
    # one, so the 10, 50 and 90 % quantiles and the mean equal the sweep's own air-time and
    # clearance (both at the verification tolerance), and no jump fails.
    out = tmp_path / "bands"
    code = main([
        "sweep", str(THESIS), "--param", "alpha_deg", "--values", "40,50", "--response", "jump",
        "--robust", "--out", str(out), "--set", "scatter.samples=3",
        "--set", "scatter.parameters={crease.theta_M0_deg: {sd: 0.0}}",
    ])  # fmt: skip
    assert code == 0
    table = pd.read_csv(out / "sweep.csv")
    for quantity, unit in (("airtime", "s"), ("clearance", "m")):
        nominal = table[f"{quantity}_{unit}"]
        for column in (
            f"{quantity}_mean_{unit}",
            *(f"{quantity}_q{q}_{unit}" for q in (10, 50, 90)),
        ):
            np.testing.assert_allclose(table[column], nominal, atol=1e-9, rtol=0)
    assert (table.scatter_samples == 3).all() and (table.scatter_failed_share == 0).all()
    assert (out / "sweep_alpha_deg_bands.png").stat().st_size > 0


def test_robust_bands_spread_with_scatter_and_refuse_what_they_cannot_band(tmp_path, capsys):
    scattered = PROBLEMS / "thesis_optimum_scatter.yaml"
    out = tmp_path / "bands"
    args = ["sweep", str(scattered), "--param", "alpha_deg", "--values", "30,50", "--out", str(out)]
    assert main([*args, "--robust"]) == 2  # the force response has nothing to band
    assert "--response jump" in capsys.readouterr().err
    assert main(["sweep", str(THESIS), "--param", "d", "--response", "jump", "--robust"]) == 2
    assert "scatter:" in capsys.readouterr().err
    code = main([*args, "--response", "jump", "--robust", "--set", "scatter.samples=20"])
    assert code == 0
    table = pd.read_csv(out / "sweep.csv")
    violating, built = table.iloc[0], table.iloc[1]  # alpha = 30 deg violates Eq. 2.14 here
    assert violating.violates and math.isnan(violating.airtime_q50_s)
    assert built.airtime_q10_s < built.airtime_q50_s < built.airtime_q90_s
