"""Design under fabrication scatter: the scattered draws and the Monte Carlo, the robust NLP,
its search and its front (``--robust``).

* :mod:`~tmpopt.design.robust.derivatives`: the robust NLP's Hessian of the Lagrangian,
  assembled from each scenario's own.
* :mod:`~tmpopt.design.robust.discard`: sampling and discarding: the robust NLP solved while
  scenarios at the extension limit go.
* :mod:`~tmpopt.design.robust.front`: ``tmpopt pareto --robust``: the traced front's designs
  ranked by robust statistics.
* :mod:`~tmpopt.design.robust.nlp`: the robust design NLP: scattered jumps collocated side
  by side, one design for all.
* :mod:`~tmpopt.design.robust.nlp_front`: ``tmpopt pareto --robust``: the robust front,
  traced by the robust NLP.
* :mod:`~tmpopt.design.robust.scatter`: fabrication scatter: drawing scattered jumpers, and
  the Monte Carlo check of a design.
* :mod:`~tmpopt.design.robust.search`: the robust optimum over every N, and its Monte Carlo
  check against the nominal one.
"""

from tmpopt.design.robust.derivatives import (
    ScenarioLayout,
    lagrangian_hessian,
    scenario_hessian,
    selection_matrix,
)
from tmpopt.design.robust.discard import (
    DiscardingRun,
    discard_scenario,
    scenario_to_discard,
    solve_discarding,
)
from tmpopt.design.robust.front import monte_carlo_statistics, robust_front
from tmpopt.design.robust.nlp import (
    RobustNLP,
    RobustPoint,
    ScenarioStart,
    build_robust_nlp,
    build_scenarios_nlp,
    scenarios_of,
    scenarios_start,
    solve_robust,
    solve_robust_task,
)
from tmpopt.design.robust.nlp_front import robust_nlp_front, trace_one_N
from tmpopt.design.robust.scatter import (
    MonteCarlo,
    draw,
    monte_carlo,
    nominal_value,
    oscillation_period,
    paired_quantile_difference,
    require_scatter,
    sample_statistic,
    scattered,
    statistics,
)
from tmpopt.design.robust.search import RobustResult, robust_design

__all__ = [
    "DiscardingRun",
    "MonteCarlo",
    "RobustNLP",
    "RobustPoint",
    "RobustResult",
    "ScenarioLayout",
    "ScenarioStart",
    "build_robust_nlp",
    "build_scenarios_nlp",
    "discard_scenario",
    "draw",
    "lagrangian_hessian",
    "monte_carlo",
    "monte_carlo_statistics",
    "nominal_value",
    "oscillation_period",
    "paired_quantile_difference",
    "require_scatter",
    "robust_design",
    "robust_front",
    "robust_nlp_front",
    "sample_statistic",
    "scattered",
    "scenario_hessian",
    "scenario_to_discard",
    "scenarios_of",
    "scenarios_start",
    "selection_matrix",
    "solve_discarding",
    "solve_robust",
    "solve_robust_task",
    "statistics",
    "trace_one_N",
]
