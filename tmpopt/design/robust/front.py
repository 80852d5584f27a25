"""``tmpopt pareto --robust``: the traced front's designs ranked by robust statistics.

Each design of the front (the epsilon-constraint front of the nominal design NLP,
:func:`tmpopt.design.front.trace.trace_front`) is simulated for ``scatter.samples`` draws of the
problem's ``scatter:`` section (:func:`tmpopt.design.robust.scatter.monte_carlo`: seed
``scatter.seed`` + 1, the same jumpers for every design) at the verification tolerance.
Each objective, air-time and clearance, gets its robust statistic over the jumps that
land (:func:`tmpopt.design.robust.scatter.sample_statistic`: the mean, the lower quantile or the
CVaR at the level), and the designs that no other front design beats in both statistics
are the robust front.

What this is not: an optimisation of the statistics. The designs are the nominal
front's; a design off it that would have better statistics is not searched for (the
robust NLP of ``tmpopt solve --robust`` has one objective, and an epsilon-constraint
sweep of it, tens of seconds per point, is not built).
"""

from __future__ import annotations

import pandas as pd

from tmpopt.design.front.epsilon import non_dominated
from tmpopt.design.robust.scatter import monte_carlo, require_scatter, sample_statistic

#: The columns of robust_front.csv, in order (statistics in the objectives' units).
ROBUST_FRONT_COLUMNS = [
    "front_index", "N", "c", "d", "l", "m", "alpha_deg", "airtime_s", "clearance_m",
    "statistic", "level", "airtime_statistic_s", "clearance_statistic_m", "samples",
    "failed_share", "robust_nondominated",
]  # fmt: skip


def robust_front(problem, result, statistic: str = "mean", level: float = 0.1, workers=1,
                 scheduler=None, progress=None) -> pd.DataFrame:  # fmt: skip
    """The robust statistics of every design of a traced front, one row per design.

    Parameters
    ----------
    problem : Problem
        With a ``scatter:`` section that scatters at least one key.
    result : ParetoResult
        The traced front.
    statistic : {"mean", "quantile", "cvar"}
    level : float
        Lower tail share of ``quantile`` and ``cvar``.
    workers, scheduler, progress : optional
        As for :func:`tmpopt.design.robust.scatter.monte_carlo`.

    Returns
    -------
    DataFrame
        :data:`ROBUST_FRONT_COLUMNS`; ``airtime_s`` and ``clearance_m`` are the nominal
        (verified) values, the ``*_statistic_*`` columns the robust ones.
    """
    require_scatter(problem)
    rows = []
    for k, entry in enumerate(result.front):
        point = entry.point
        rows.append({
            "front_index": k, "N": entry.N, **point.design.as_dict(),
            "airtime_s": point.airtime_s, "clearance_m": point.clearance_m,
            "statistic": statistic, "level": level,
            **monte_carlo_statistics(problem, entry.N, point.design, statistic, level,
                                     workers=workers, scheduler=scheduler, progress=progress),
        })  # fmt: skip
    frame = pd.DataFrame(rows, columns=ROBUST_FRONT_COLUMNS[:-1])
    statistics = frame[["airtime_statistic_s", "clearance_statistic_m"]].to_numpy()
    # Two designs with the same statistics are both on the robust front.
    frame["robust_nondominated"] = non_dominated(statistics, keep_duplicates=True)
    return frame


def monte_carlo_statistics(problem, N, design, statistic, level, workers=1, scheduler=None,
                           progress=None) -> dict:  # fmt: skip
    """A design's statistic of each objective over its Monte Carlo jumps that land (the
    problem's ``scatter.samples`` jumpers, seed ``scatter.seed`` + 1): the
    ``airtime_statistic_s``, ``clearance_statistic_m``, ``samples`` and ``failed_share``
    of a robust front's row."""
    mc = monte_carlo(problem, N, design, workers=workers, scheduler=scheduler,
                     progress=progress)  # fmt: skip
    return {
        "airtime_statistic_s": sample_statistic(mc.landed("airtime_s"), statistic, level),
        "clearance_statistic_m": sample_statistic(mc.landed("clearance_m"), statistic, level),
        "samples": len(mc.frame),
        "failed_share": mc.failed_share,
    }
