"""The figure of ``tmpopt scatter``: each jumper's estimate of each scattering parameter
with its 95 % interval, over the population's mean and between-jumper band."""

from __future__ import annotations

import math

import numpy as np

from tmpopt.report.plot import new_figure


def plot_population(panels):
    """A figure with one panel per parameter.

    Parameters
    ----------
    panels : list of (name, unit, points, estimate)
        ``points`` lists ``(jumper label, value, 95 % half-width)`` (NaN: no interval);
        ``estimate`` is a :class:`tmpopt.calibration.builds.RandomEffects`-like object with
        ``mean``, ``sd``, ``sd_high``, ``mean_half_width`` and ``distinguishable``, or None.

    Returns
    -------
    matplotlib.figure.Figure
    """
    count = max(len(panels), 1)
    fig, axes = new_figure(ncols=count, width=max(4.0 * count, 6.0))
    axes = np.atleast_1d(axes)
    for ax, (name, unit, points, estimate) in zip(axes, panels, strict=False):
        x = np.arange(len(points))
        values = np.array([p[1] for p in points])
        widths = np.array([p[2] for p in points])
        has = np.isfinite(widths)
        ax.errorbar(x[has], values[has], yerr=widths[has], fmt="o", color="C0", capsize=3,
                    label="jumper (95 %)")  # fmt: skip
        if (~has).any():
            ax.plot(x[~has], values[~has], "x", color="C3", label="no interval (left out)")
        if estimate is not None:
            sd = estimate.sd if estimate.distinguishable else 0.0
            ax.axhline(estimate.mean, color="C1", label="population mean")
            ax.axhspan(estimate.mean - estimate.mean_half_width,
                       estimate.mean + estimate.mean_half_width, color="C1", alpha=0.35,
                       label="mean (95 %)")  # fmt: skip
            if sd > 0:
                ax.axhspan(estimate.mean - 2 * sd, estimate.mean + 2 * sd, color="C1",
                           alpha=0.12, label="mean +- 2 sd (between jumpers)")  # fmt: skip
            told = "" if estimate.distinguishable else ", not told from 0"
            high = estimate.sd_high
            ax.set_title(f"{name}: sd {estimate.sd:.3g} (<= {high:.3g}{told})"
                         if math.isfinite(high) else name, fontsize=9)  # fmt: skip
        else:
            ax.set_title(f"{name}: no population", fontsize=9)
        ax.set_xticks(x, [p[0] for p in points], rotation=60, fontsize=7)
        ax.set_ylabel(f"{name} [{unit}]")
        ax.legend(fontsize=7)
    return fig
