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
