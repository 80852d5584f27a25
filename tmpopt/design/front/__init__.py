"""The air-time / clearance front: NSGA-II seeds traced exactly by epsilon-constraint solves
(``tmpopt pareto``).

* :mod:`~tmpopt.design.front.epsilon`: the epsilon-constraint method for two objectives,
  independent of the TMP model.
* :mod:`~tmpopt.design.front.epsilon_solve`: one epsilon-constrained design solve, and the
  task lists the front runs them in.
* :mod:`~tmpopt.design.front.repair`: no point of the front dominated by a design the run
  has seen, no point left failed.
* :mod:`~tmpopt.design.front.results`: what a front run produced, and the tables written
  from it (front, sweep, summary).
* :mod:`~tmpopt.design.front.trace`: the air-time / clearance front: NSGA-II seeds, the best
  ends, exact epsilon sweeps, repair.
"""

from tmpopt.design.front.epsilon import (
    Chain,
    Outcome,
    distinct_count,
    epsilon_grid,
    hypervolume,
    knee_index,
    non_dominated,
    plan_chains,
    run_chain,
)
from tmpopt.design.front.epsilon_solve import (
    ChainTask,
    ResolveTask,
    chain_task,
    nearest_seed,
    outcome_of,
    resolve_task,
)
from tmpopt.design.front.repair import (
    Seen,
    dominates,
    dominator,
    fill_gaps,
    front_of,
    mark_dominated,
    neighbours,
    repair_front,
    resolve_dominated,
    seen_designs,
    value_of,
)
from tmpopt.design.front.results import ParetoResult, SeedFront, SweepEntry
from tmpopt.design.front.trace import (
    Run,
    hypervolume_reference,
    seed_front,
    trace_front,
)

__all__ = [
    "Chain",
    "ChainTask",
    "Outcome",
    "ParetoResult",
    "ResolveTask",
    "Run",
    "SeedFront",
    "Seen",
    "SweepEntry",
    "chain_task",
    "distinct_count",
    "dominates",
    "dominator",
    "epsilon_grid",
    "fill_gaps",
    "front_of",
    "hypervolume",
    "hypervolume_reference",
    "knee_index",
    "mark_dominated",
    "nearest_seed",
    "neighbours",
    "non_dominated",
    "outcome_of",
    "plan_chains",
    "repair_front",
    "resolve_dominated",
    "resolve_task",
    "run_chain",
    "seed_front",
    "seen_designs",
    "trace_front",
    "value_of",
]
