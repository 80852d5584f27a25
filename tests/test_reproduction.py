"""The thesis-reproduction cases: data that loads, evaluators that exist, hand-checked rows."""

from __future__ import annotations

import math

import pytest

from tmpopt.report.reproduction import EVALUATORS, MAIN_FOLD_FACTORS, load_cases

from .conftest import PROBLEMS


def test_every_case_names_an_evaluator_and_a_shipped_problem():
    cases = load_cases()
    assert len(cases) == 32
    for case in cases:
        assert case.spec["evaluate"] in EVALUATORS, case
        assert (PROBLEMS / case.spec["problem"]).is_file(), case
    assert MAIN_FOLD_FACTORS == (1.0, 0.4)


def test_figure_2_2_crease_lengths_by_hand():
    # c = d = l = m = 30 mm, alpha = 40 deg: main fold l + m + c, sub fold d / sin(alpha).
    by_quantity = {c.quantity: c for c in load_cases() if c.source == "Figure 2.2"}
    main = by_quantity["main-fold crease length"].compute(PROBLEMS, 1.0)
    sub = by_quantity["sub-fold crease length"].compute(PROBLEMS, 1.0)
    assert main == pytest.approx(90.0, abs=1e-9)
    assert sub == pytest.approx(30.0 / math.sin(math.radians(40.0)), abs=1e-9)
    assert sub == pytest.approx(by_quantity["sub-fold crease length"].thesis, abs=0.1)


def test_sheet_weight_is_appendix_c_by_hand():
    # Appendix C: thickness * density * 2 (c + l + m) d N, times g.
    case = next(c for c in load_cases() if c.quantity == "PET sheet weight")
    c, d, l, m, N = 0.0211, 0.0342, 0.0399, 0.0232, 8
    by_hand = 0.000127 * 1383.9952 * 2 * (c + l + m) * d * N * 9.81
    assert case.compute(PROBLEMS, 1.0) == pytest.approx(by_hand, rel=1e-12)
