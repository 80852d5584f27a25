"""Fabrication constraints 2.13/2.14, masses (Appendix C) and Eq. 2.7, by hand."""

from __future__ import annotations

import math

import pytest

from tmpopt.model import geometry as geo
from tmpopt.model.forcelaw import Geometry

NONLINEAR = Geometry(N=8, c=0.0211, d=0.0342, l=0.0399, m=0.0232, alpha=math.radians(30))


def test_constraint_margins_by_hand():
    a = math.radians(30)
    eq_2_13 = 2 * 0.0399 - 0.0342 / math.tan(a) + 2 * 0.0232 * math.cos(a)
    eq_2_14 = 0.0399 - 0.0342 / (2 * math.tan(a)) - 0.01
    assert float(geo.crease_conflict_margin(NONLINEAR)) == pytest.approx(eq_2_13, rel=1e-14)
    assert float(geo.main_fold_margin(NONLINEAR)) == pytest.approx(eq_2_14, rel=1e-12)
    # The thesis's design satisfies 2.14 by only 0.28 mm.
    assert 0 < eq_2_14 < 0.0003


def test_check_design_names_the_violated_constraint():
    short_l = Geometry(N=8, c=0.0211, d=0.0342, l=0.030, m=0.0232, alpha=math.radians(30))
    violations = geo.check_design(short_l)
    assert [v.equation for v in violations] == ["2.14"]
    expected = 0.030 - 0.0342 / (2 * math.tan(math.radians(30))) - 0.01
    assert violations[0].margin_m == pytest.approx(expected)
    assert "2.14" in violations[0].message()

    conflicting = Geometry(N=8, c=0.02, d=0.04, l=0.005, m=0.001, alpha=math.radians(20))
    assert "2.13" in [v.equation for v in geo.check_design(conflicting)]
    assert geo.check_design(NONLINEAR) == []


def test_masses_as_appendix_c():
    m1, m2 = geo.end_masses(NONLINEAR, (0.017713, 0.017615), 0.000127, 1383.9952, 1.0)
    sheet = 0.000127 * (0.0211 + 0.0399 + 0.0232) * 2 * 0.0342 * 8 * 1383.9952
    assert m1 == pytest.approx(0.017713 + sheet, rel=1e-14)
    assert m2 == pytest.approx(0.017615 + sheet, rel=1e-14)
    half = geo.end_masses(NONLINEAR, (0.017713, 0.017615), 0.000127, 1383.9952, 0.5)
    assert half[0] == pytest.approx(0.017713 + sheet / 2, rel=1e-14)


def test_folding_ratio_compression_eq_2_7():
    theta_M0 = math.radians(60)
    u = geo.compression_from_folding_ratio(NONLINEAR, theta_M0, 0.75)
    # FR = 0.75 -> theta_Mf = 22.5 deg (Eq. 2.7); u = N d (sin 60 - sin 22.5).
    expected = 8 * 0.0342 * (math.sin(theta_M0) - math.sin(math.radians(22.5)))
    assert float(u) == pytest.approx(expected, rel=1e-14)
    assert float(geo.folding_ratio_from_compression(NONLINEAR, theta_M0, u)) == pytest.approx(0.75)
    assert float(geo.rest_height(NONLINEAR, theta_M0)) == pytest.approx(0.2736 * math.sin(theta_M0))
