"""``tmpopt sweep --robust``: the jump of every swept design under fabrication scatter.

Each design of a jump sweep is simulated for ``scatter.samples`` fresh draws of the
problem's ``scatter:`` section (:func:`tmpopt.design.robust.scatter.monte_carlo`, the same seed
for every design, so that neighbouring values are compared on the same jumpers). The
response gets bands: the 10, 50 and 90 % quantiles of the air-time and the clearance over
the jumps that landed, the mean, and the share of jumps that failed.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from tmpopt.design.robust.scatter import MonteCarlo, monte_carlo, require_scatter
from tmpopt.design.sweep import SweepPoint
from tmpopt.model.problem import Problem

#: The quantiles of each band [-].
QUANTILES = (0.10, 0.50, 0.90)
#: The responses that get bands, with their units.
RESPONSES = {"airtime": "s", "clearance": "m"}


def band_columns() -> list[str]:
    """The columns :func:`sweep_bands` adds to sweep.csv, in order."""
    columns = []
    for name, unit in RESPONSES.items():
        columns.append(f"{name}_mean_{unit}")
        columns += [f"{name}_q{round(100 * q):02d}_{unit}" for q in QUANTILES]
    return [*columns, "scatter_samples", "scatter_failed_share"]


def sweep_bands(
    problem: Problem, points: list[SweepPoint], workers=1, scheduler=None, progress=None
) -> pd.DataFrame:
    """The Monte Carlo bands of every swept design, one row per point.

    A design that violates a fabrication constraint, or whose nominal jump failed, gets
    empty cells: its scatter says nothing the sweep can use.

    Raises
    ------
    ProblemError
        When the problem has no ``scatter:`` parameters.
    """
    require_scatter(problem)
    rows = []
    for point in points:
        row = {"parameter": point.parameter, "value": point.value}
        if point.violations or not np.isfinite(point.airtime_s):
            rows.append({**row, **dict.fromkeys(band_columns(), math.nan)})
            continue
        mc = monte_carlo(problem, point.N, point.design, workers=workers, scheduler=scheduler,
                         progress=progress)  # fmt: skip
        rows.append({**row, **_bands(mc)})
    return pd.DataFrame(rows, columns=["parameter", "value", *band_columns()])


def _bands(mc: MonteCarlo) -> dict:
    out = {}
    for name, unit in RESPONSES.items():
        values = mc.landed(f"{name}_{unit}")
        out[f"{name}_mean_{unit}"] = float(values.mean()) if values.size else math.nan
        for q in QUANTILES:
            key = f"{name}_q{round(100 * q):02d}_{unit}"
            out[key] = float(np.quantile(values, q)) if values.size else math.nan
    out["scatter_samples"] = len(mc.frame)
    out["scatter_failed_share"] = mc.failed_share
    return out
