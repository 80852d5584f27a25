"""The figure of ``tmpopt plan``: every candidate experiment's cost against its chance of
deciding between the rivals, and against the expected precision of the favoured model."""

from __future__ import annotations

import numpy as np

from tmpopt.report.plot import new_figure

#: Marker and label of each data kind.
STYLE = {
    "tester_cycles": ("s", "tester cycles"),
    "jump_trajectories": ("o", "jump videos"),
    "jump_summaries": ("^", "jump summaries"),
}


def plot_plan(points, chosen, threshold: float, budget: float):
    """Two panels over the cost [min].

    Parameters
    ----------
    points : list of (kind, cost, probability, d_criterion)
        One per candidate (``d_criterion`` NaN or inf where a parameter is not identified).
    chosen : dict
        Label -> (cost, probability, d_criterion) of the experiments the plan names.
    threshold : float
        The probability at which an experiment counts as deciding.
    budget : float
        Minutes at the bench for the most precise experiment.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, (left, right) = new_figure(ncols=2, width=11.0)
    for kind, (marker, label) in STYLE.items():
        mine = [p for p in points if p[0] == kind]
        if not mine:
            continue
        cost = np.array([p[1] for p in mine])
        left.plot(cost, [p[2] for p in mine], marker, alpha=0.6, label=label)
        d = np.array([p[3] for p in mine], float)
        good = np.isfinite(d)
        right.plot(cost[good], d[good], marker, alpha=0.6, label=label)
    for i, (label, (cost, probability, d)) in enumerate(chosen.items()):
        colour = f"C{3 + i}"
        left.plot(cost, probability, "*", ms=16, color=colour, label=label)
        if np.isfinite(d):
            right.plot(cost, d, "*", ms=16, color=colour, label=label)
    left.axhline(threshold, color="0.5", ls="--", lw=1)
    left.set(xlabel="cost [min at the bench]", ylabel="P(calibration decides), worst rival",
             ylim=(-0.03, 1.03), title="telling the rivals apart")  # fmt: skip
    right.axvline(budget, color="0.5", ls="--", lw=1)
    right.set_yscale("log")
    right.set(xlabel="cost [min at the bench]",
              ylabel="D: expected half-width / range (geometric mean)",
              title="precision of the favoured model")  # fmt: skip
    left.legend(fontsize=7, loc="lower right")
    right.legend(fontsize=7, loc="upper right")
    return fig
