"""A design written down as built is checked against Eq. 2.13/2.14 with a physical
tolerance (a micrometre; with a warning up to the 0.1 mm of fabrication accuracy), and a
design problem's reference design is only warned of when its bounds hold feasible designs.
The boundaries are placed by solving Eq. 2.14 for alpha, not typed in."""

from __future__ import annotations

import math
import warnings

import pytest
from scipy.optimize import brentq

from tmpopt.cli import main
from tmpopt.errors import DesignWarning, ProblemError
from tmpopt.model import geometry as geo
from tmpopt.model.problem import load_problem

from .conftest import PROBLEMS

THESIS = PROBLEMS / "thesis_optimum.yaml"
#: The optimum's design as a builder writes it down (design.csv: d = 36.97483 mm,
#: alpha = 31.643335 deg), from the issue that reported it refused.
WRITTEN = {"tmp.N": 10, "tmp.c": 0.02, "tmp.d": 0.036975, "tmp.l": 0.04, "tmp.m": 0.02}


def _alpha_violating_2_14_by(violation_m: float) -> float:
    """The alpha [deg] at which WRITTEN's Eq. 2.14 margin is -violation_m: the margin
    l - d / (2 tan(alpha)) - 0.01 m, solved by hand-written bisection bounds."""
    d, l = WRITTEN["tmp.d"], WRITTEN["tmp.l"]  # noqa: E741

    def margin(alpha_deg):
        return l - d / (2 * math.tan(math.radians(alpha_deg))) - 0.01 + violation_m

    return brentq(margin, 25.0, 40.0, xtol=1e-13)


def _load(alpha_deg, reference_only=False, **extra):
    overrides = {**WRITTEN, "tmp.alpha_deg": alpha_deg, **extra}
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        problem = load_problem(THESIS, overrides, reference_only=reference_only)
    return problem, [str(w.message) for w in caught if issubclass(w.category, DesignWarning)]


def test_the_optimum_written_to_the_precision_a_builder_folds_is_accepted_silently():
    for alpha in (31.643, 31.6434):  # 0.53 um and 0.061 um over Eq. 2.14, as reported
        margin = geo.main_fold_margin(_load(alpha)[0].geometry())
        assert -1e-6 < float(margin) < 0  # it does violate the exact constraint
        assert _load(alpha)[1] == []


def test_the_tolerance_is_a_micrometre():
    assert _load(_alpha_violating_2_14_by(0.99e-6))[1] == []
    _, said = _load(_alpha_violating_2_14_by(1.01e-6))
    assert len(said) == 1 and "Eq. 2.14" in said[0] and "accepted" in said[0]


def test_within_fabrication_accuracy_is_accepted_with_a_warning(capsys):
    alpha = _alpha_violating_2_14_by(0.05e-3)
    _, said = _load(alpha)
    assert "by 0.05 mm: accepted, within the 0.1 mm" in said[0]
    overrides = [f"--set={k}={v}" for k, v in {**WRITTEN, "tmp.alpha_deg": alpha}.items()]
    capsys.readouterr()
    assert main(["check", str(THESIS), *overrides]) == 0
    assert "warning: tmp: the design violates Eq. 2.14" in capsys.readouterr().err


def test_beyond_fabrication_accuracy_a_given_design_is_refused(capsys):
    alpha = _alpha_violating_2_14_by(0.101e-3)
    with pytest.raises(ProblemError, match="violates Eq. 2.14 .* by 0.101 mm"):
        _load(alpha)
    overrides = [f"--set={k}={v}" for k, v in {**WRITTEN, "tmp.alpha_deg": alpha}.items()]
    assert main(["check", str(THESIS), *overrides]) == 2


def test_a_design_problems_reference_outside_the_constraints_is_only_warned_of():
    alpha = _alpha_violating_2_14_by(2e-3)
    problem, said = _load(alpha, reference_only=True)
    assert "the reference design violates Eq. 2.14" in said[0]
    assert problem.tmp.alpha_deg == pytest.approx(alpha)
    # ... unless no design within the bounds could be built: then it is refused.
    infeasible = {"design.d": [0.039, 0.04], "design.l": [0.02, 0.021],
                  "design.alpha_deg": [30.0, 31.0]}  # fmt: skip
    with pytest.raises(ProblemError, match="violates Eq. 2.14"):
        _load(alpha, reference_only=True, **infeasible)
