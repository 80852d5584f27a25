"""The linear TMP of Eq. 2.15: the fit of a TMP to an ideal linear spring, and its use as a
reference (``tmpopt fit-linear``).

* :mod:`~tmpopt.design.linear.fit`: a TMP that behaves like an ideal linear spring (Section
  2.5, Eq.
* :mod:`~tmpopt.design.linear.reference`: the fitted linear TMP's jump beside a nonlinear
  design (Table 3.8, in simulation).
"""

from tmpopt.design.linear.fit import (
    FitEvaluation,
    FitNLP,
    FitPoint,
    IdealSpring,
    LinearFitResult,
    build_fit_nlp,
    energy_ratio,
    evaluate_fit,
    fit_linear,
    ideal_spring,
    linear_crease,
    solve_fit,
    tmp_forces,
)
from tmpopt.design.linear.reference import (
    LinearComparison,
    compare_with_linear,
    linear_reference_problem,
    read_fitted_design,
)

__all__ = [
    "FitEvaluation",
    "FitNLP",
    "FitPoint",
    "IdealSpring",
    "LinearComparison",
    "LinearFitResult",
    "build_fit_nlp",
    "compare_with_linear",
    "energy_ratio",
    "evaluate_fit",
    "fit_linear",
    "ideal_spring",
    "linear_crease",
    "linear_reference_problem",
    "read_fitted_design",
    "solve_fit",
    "tmp_forces",
]
