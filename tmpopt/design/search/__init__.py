"""The design optimum of one problem: screening, local solves per N, branch hops, the global
certificate (``tmpopt solve``).

* :mod:`~tmpopt.design.search.branches`: branch hopping: from a verified NLP optimum to a
  better branch the simulator can see.
* :mod:`~tmpopt.design.search.certificate`: the certificate of a design optimum: how it
  compares with every design the simulator saw.
* :mod:`~tmpopt.design.search.evolve`: a short differential evolution in the simulator: the
  screening's second half.
* :mod:`~tmpopt.design.search.nlp_inputs`: what the design NLP is given: its parameter
  vector, its bounds, its initial guess.
* :mod:`~tmpopt.design.search.optimum`: the design optimum over every N: screening, solves,
  branch hops, a certificate.
* :mod:`~tmpopt.design.search.options`: how a design search runs: what it tries (starts,
  screening, seed, evolution) and where it runs (workers, a Dask scheduler, the progress
  bars, the journal).
* :mod:`~tmpopt.design.search.results`: the outcome of a design solve: one (N, start)
  optimum, and a whole run over N.
* :mod:`~tmpopt.design.search.samples`: designs judged by the simulator alone: screening
  samples and probes around an optimum.
* :mod:`~tmpopt.design.search.solve`: one design NLP: solve from a start, verify by
  simulation, refine the grid if needed.
* :mod:`~tmpopt.design.search.starts`: start designs for the design NLP: feasibility,
  samples and screening.
"""

from tmpopt.design.search.branches import (
    HopOutcome,
    HopTask,
    hop,
    hop_task,
    improvement_tolerance,
)
from tmpopt.design.search.certificate import Certificate, certify, point_from_sample
from tmpopt.design.search.evolve import evolve
from tmpopt.design.search.nlp_inputs import (
    constraint_bounds,
    design_bounds,
    design_from,
    guess_from_simulation,
    nlp_parameters,
)
from tmpopt.design.search.optimum import (
    BallisticTask,
    ScreenTask,
    SolveTask,
    solve_design,
)
from tmpopt.design.search.options import SearchOptions
from tmpopt.design.search.results import DesignPoint, DesignResult, WarmStart
from tmpopt.design.search.samples import (
    Sample,
    ballistic_of,
    distinct,
    local_check,
    perturbations,
    probe,
    sample_of,
    screen_designs,
    simulate_samples,
    verify,
    within_extension_limit,
    within_slenderness_limit,
)
from tmpopt.design.search.solve import GridProblem, solve_point
from tmpopt.design.search.starts import (
    Screening,
    check_bounds_feasible,
    latin_hypercube,
    most_feasible_design,
    sample_feasible,
    screen_by_simulation,
    screened_starts,
    screened_starts_by_objective,
    start_designs,
)

__all__ = [
    "BallisticTask",
    "Certificate",
    "DesignPoint",
    "DesignResult",
    "GridProblem",
    "HopOutcome",
    "HopTask",
    "Sample",
    "ScreenTask",
    "Screening",
    "SearchOptions",
    "SolveTask",
    "WarmStart",
    "ballistic_of",
    "certify",
    "check_bounds_feasible",
    "constraint_bounds",
    "design_bounds",
    "design_from",
    "distinct",
    "evolve",
    "guess_from_simulation",
    "hop",
    "hop_task",
    "improvement_tolerance",
    "latin_hypercube",
    "local_check",
    "most_feasible_design",
    "nlp_parameters",
    "perturbations",
    "point_from_sample",
    "probe",
    "sample_feasible",
    "sample_of",
    "screen_by_simulation",
    "screen_designs",
    "screened_starts",
    "screened_starts_by_objective",
    "simulate_samples",
    "solve_design",
    "solve_point",
    "start_designs",
    "verify",
    "within_extension_limit",
    "within_slenderness_limit",
]
