"""A batch of built jumpers of one design: one model for all, each bellow's own fit, and
the population's scatter (``tmpopt scatter``).

* :mod:`~tmpopt.calibration.builds.pooled`: the batch's effects on the pooled AICc, and
  every file fitted with them (:func:`fit_batch`);
* :mod:`~tmpopt.calibration.builds.population`: random-effects means and between-jumper
  standard deviations from the files' estimates and errors (:func:`random_effects`);
* :mod:`~tmpopt.calibration.builds.measured_scatter`: the population of every scattering
  parameter, and the ``scatter:`` section and nominal corrections it gives a problem
  (:func:`population_of`, :func:`scatter_problem`).
"""

from tmpopt.calibration.builds.measured_scatter import (
    Population,
    population_of,
    scatter_problem,
)
from tmpopt.calibration.builds.pooled import BatchFileError, BatchFit, fit_batch
from tmpopt.calibration.builds.population import RandomEffects, random_effects

__all__ = [
    "BatchFileError",
    "BatchFit",
    "Population",
    "RandomEffects",
    "fit_batch",
    "population_of",
    "random_effects",
    "scatter_problem",
]
