"""Buildability: the bellow's footprint, its slenderness and design.max_slenderness.

The footprint is checked in closed form (full extension, folded flat, the thesis's design
at rest worked out by hand), against the flat crease pattern, and the limit against the
thesis's two reports: the N = 10, alpha = 30 deg bellow buckled, the N = 8 builds did not.
"""

from __future__ import annotations

import math
from pathlib import Path

import pandas as pd
import pytest

import tmpopt
from tmpopt.design import buildability
from tmpopt.design.nsga2 import evaluate_design
from tmpopt.design.search.samples import within_slenderness_limit
from tmpopt.design.search.solve import solve_point
from tmpopt.design.sensitivity import sensitivities
from tmpopt.errors import ProblemError
from tmpopt.model import geometry as geo
from tmpopt.model.design import Design
from tmpopt.model.forcelaw import Geometry
from tmpopt.model.pattern import sheet_pattern

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"
THESIS_CELL = Design(c=0.0211, d=0.0342, l=0.0399, m=0.0232, alpha_deg=30.0)


@pytest.fixture(scope="module")
def buildable():
    return tmpopt.load_problem(PROBLEMS / "buildable_optimum.yaml")


def test_footprint_of_the_thesis_cell_at_rest_worked_by_hand():
    # theta_M0 = 60 deg, alpha = 30 deg: tan(theta_G / 2) = tan 30 cos 60 = 1 / (2 sqrt 3) = x,
    # sin(theta_G) = 2x / (1 + x^2) = 0.532939, cos(theta_G) = (1 - x^2) / (1 + x^2) = 0.846154.
    x = 1 / (2 * math.sqrt(3))
    sin_g, cos_g = 2 * x / (1 + x**2), (1 - x**2) / (1 + x**2)
    assert sin_g == pytest.approx(0.532939, abs=1e-6)
    width, depth = geo.footprint(THESIS_CELL.geometry(10), math.radians(60))
    assert float(depth) == pytest.approx(2 * 0.0232 * 0.532939, rel=1e-6)  # 24.73 mm
    assert float(width) == pytest.approx(2 * (0.0399 + 0.0232 * cos_g + 0.0211), rel=1e-12)
    height = 10 * 0.0342 * math.sqrt(3) / 2
    slenderness = geo.slenderness(THESIS_CELL.geometry(10), math.radians(60))
    assert float(slenderness) == pytest.approx(height / (2 * 0.0232 * sin_g), rel=1e-12)
    assert float(slenderness) == pytest.approx(11.977, abs=1e-3)


@pytest.mark.parametrize("alpha_deg", [30.0, 45.0, 60.0])
def test_footprint_at_the_ends_of_the_fold(alpha_deg):
    g = Geometry(N=8, c=0.03, d=0.025, l=0.035, m=0.028, alpha=math.radians(alpha_deg))
    # Fully extended, the two sheets lie flat against each other: no depth, and the
    # width is the flat sheet's, 2 (l + m + c), as the crease pattern draws it.
    width, depth = geo.footprint(g, math.pi / 2)
    assert float(depth) == pytest.approx(0.0, abs=1e-15)
    design = Design(c=g.c, d=g.d, l=g.l, m=g.m, alpha_deg=alpha_deg)
    assert float(width) == pytest.approx(sheet_pattern(design.geometry(8)).width, rel=1e-12)
    # Folded flat the side faces turn by 2 alpha (Eq. 2.3 at theta_M = 0).
    width, depth = geo.footprint(g, 0.0)
    angle = math.radians(2 * alpha_deg)
    assert float(depth) == pytest.approx(2 * g.m * math.sin(angle), rel=1e-12)
    assert float(width) == pytest.approx(2 * (g.l + g.m * math.cos(angle) + g.c), rel=1e-12)


def test_a_small_alpha_gives_the_thin_footprint_the_thesis_reports():
    # Chapter 3: alpha = 30 deg "resulted in a very thin footprint". At rest the depth grows
    # with alpha for the same cell up to theta_G = 90 deg (tan(alpha) cos 60 = 1, alpha =
    # 63.4 deg) and falls after it; over Table 2.2's range 30 deg gives the thinnest.
    depths = [
        float(geo.footprint(Design(0.0211, 0.0342, 0.0399, 0.0232, a).geometry(10), 1.0472)[1])
        for a in (30, 40, 50, 60, 63.4, 70)
    ]
    assert depths[:5] == sorted(depths[:5]) and depths[5] < depths[4]
    assert min(depths) == depths[0]
    assert depths[4] == pytest.approx(2 * 0.0232, rel=1e-4)
    width, depth = geo.footprint(THESIS_CELL.geometry(10), math.radians(60))
    assert float(depth) < float(width) / 6


def test_the_shipped_limit_separates_the_thesis_builds(
    buildable, nonlinear_problem, linear_problem
):
    limit = buildable.design.max_slenderness
    buckled = tmpopt.load_problem(PROBLEMS / "thesis_optimum.yaml")  # N = 10, alpha = 30 deg
    built = [nonlinear_problem, linear_problem]  # Table 3.4: N = 8, alpha 30 and 50 deg
    value = buildability.measures(buckled, 10, Design.of_problem(buckled))["slenderness"]
    assert value > limit
    assert [v.equation for v in buildable.violations(buckled.geometry())] == ["slenderness"]
    for problem in built:
        measures = buildability.measures(problem, problem.tmp.N, Design.of_problem(problem))
        assert measures["slenderness"] < limit
        assert buildable.violations(problem.geometry()) == []
    assert buildability.THESIS_BUCKLING_SLENDERNESS == limit


def test_the_limit_is_validated_with_its_key_path(raw_problem, write_problem):
    raw_problem.setdefault("design", {})["max_slenderness"] = -2
    with pytest.raises(ProblemError, match=r"design\.max_slenderness"):
        tmpopt.load_problem(write_problem(raw_problem))


def test_the_simulated_methods_refuse_a_design_beyond_the_limit(buildable):
    assert not within_slenderness_limit(buildable, 10, THESIS_CELL)
    assert within_slenderness_limit(buildable, 8, THESIS_CELL)
    evaluation = evaluate_design(buildable, 10, THESIS_CELL)
    assert not evaluation.feasible and evaluation.status == "violates slenderness"
    assert evaluate_design(buildable, 8, THESIS_CELL).feasible


def test_without_a_limit_nothing_is_refused_and_the_rows_are_free():
    problem = tmpopt.load_problem(PROBLEMS / "thesis_optimum.yaml")
    assert problem.design.max_slenderness is None
    assert within_slenderness_limit(problem, 10, THESIS_CELL)
    assert problem.violations(THESIS_CELL.geometry(10)) == []
    assert buildability.warning(problem, 10, THESIS_CELL) is not None  # 12.0 > 10.5


def test_the_nlp_meets_the_limit_and_prices_it(buildable):
    # The limit binds at N = 10: the optimum sits on it, and the price IPOPT's multiplier
    # gives (d air-time / d limit) matches a re-solve with the limit moved by 0.1.
    point = solve_point(buildable, 10, "airtime", THESIS_CELL)
    assert point.success, point.message
    measures = buildability.measures(buildable, 10, point.design)
    assert measures["slenderness"] == pytest.approx(10.5, abs=1e-6)
    table = sensitivities(buildable, point)
    price = float(table.loc[table.name == "max_slenderness", "derivative"].iloc[0])
    looser = buildable.with_updates({"design.max_slenderness": 10.6})
    moved = solve_point(looser, 10, "airtime", point.design)
    assert moved.success
    secant = (moved.airtime_s - point.airtime_s) / 0.1
    assert price > 0
    assert secant == pytest.approx(price, rel=0.05)


def test_tables_get_the_columns_after_the_design(buildable):
    frame = pd.DataFrame(
        [{"N": 10, **THESIS_CELL.as_dict(), "airtime_s": 0.6}, {"N": math.nan, "airtime_s": 0}]
    )
    out = buildability.with_buildability(frame, buildable)
    columns = list(out.columns)
    assert columns[columns.index("alpha_deg") + 1 : columns.index("alpha_deg") + 4] == list(
        buildability.COLUMNS
    )
    assert out.slenderness.iloc[0] == pytest.approx(11.977, abs=1e-3)
    assert math.isnan(out.slenderness.iloc[1])
    no_design = pd.DataFrame([{"front": "epsilon", "points": 3}])
    assert buildability.with_buildability(no_design, buildable).equals(no_design)
