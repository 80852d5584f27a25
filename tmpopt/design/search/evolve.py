"""A short differential evolution in the simulator: the screening's second half.

Latin-hypercube samples see the design space evenly but thinly; a good landing branch can
be a narrow ridge few samples land on (measured on benchmarks/design_problems/
large_N_airtime.yaml at N = 15: the best of 300 samples was 0.7004 s and the NLP from the
best of them ended at 0.7047 s, while NSGA-II found 0.7362 s on another branch). A
differential evolution seeded with the best samples and judged by the simulated objective
itself follows the ridges across branch boundaries that stop a gradient; its best designs,
a tenth of the ranges apart, then start the NLP.
"""

from __future__ import annotations

import numpy as np

from tmpopt.design.search.samples import Sample, screen_designs
from tmpopt.model.design import Design, bounds_arrays

#: Population of the evolution (the best screening samples start it).
POPULATION = 24


def evolve(
    problem, N: int, objective: str, initial: list[Sample], evaluations: int, seed: int = 0
) -> list[Sample]:
    """Differential evolution (DE/best/1/bin) of the simulated objective at one N.

    Parameters
    ----------
    problem : Problem
    N : int
    objective : {"airtime", "clearance"}
    initial : list of Sample
        Completed screening jumps; the :data:`POPULATION` best seed the population.
    evaluations : int
        Simulations the evolution may spend (0: none).
    seed : int

    Returns
    -------
    list of Sample
        Every completed jump the evolution simulated (``source`` "evolve").
    """
    if evaluations <= 0 or len(initial) < 4:  # DE/best/1 draws three others
        return []
    from pymoo.algorithms.soo.nonconvex.de import DE
    from pymoo.core.population import Population
    from pymoo.core.problem import Problem as PymooProblem
    from pymoo.optimize import minimize

    lower, upper = bounds_arrays(problem)
    seen: list[Sample] = []

    class Simulated(PymooProblem):
        def __init__(self):
            super().__init__(n_var=5, n_obj=1, n_ieq_constr=1, xl=lower, xu=upper)

        def _evaluate(self, X, out, *args, **kwargs):
            F, G = np.zeros((len(X), 1)), np.zeros((len(X), 1))
            designs, rows = [], []
            for i, x in enumerate(X):
                design = Design.from_values(x)
                violations = design.violations()
                if violations:  # Eq. 2.13/2.14: by how far [m], so DE walks back
                    G[i] = 1.0 + sum(-v.margin_m for v in violations)
                    continue
                designs.append(design)
                rows.append(i)
            # The generation's buildable designs in one batch.
            for i, jumped in zip(rows, screen_designs(problem, N, designs, "evolve"), strict=True):
                if jumped is None:  # no jump, or beyond the extension limit
                    G[i] = 0.5
                    continue
                seen.append(jumped)
                F[i] = -jumped.value(objective)
            out["F"], out["G"] = F, G

    ranked = sorted(initial, key=lambda s: -s.value(objective))[:POPULATION]
    start = np.array([s.design.as_array() for s in ranked])
    algorithm = DE(
        pop_size=len(start), sampling=Population.new("X", start), variant="DE/best/1/bin",
        CR=0.7, F=0.6,
    )  # fmt: skip
    minimize(Simulated(), algorithm, ("n_eval", evaluations), seed=seed, verbose=False)
    return seen
