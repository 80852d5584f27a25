"""Figures of a design as built: its footprint, and a sweep's bands under scatter.

Each ``plot_*`` function draws into given axes and returns them, like
:mod:`tmpopt.report.plot`, whose :func:`~tmpopt.report.plot.new_figure` makes them.
"""

from __future__ import annotations

import numpy as np


def plot_footprint(axes, geometry, theta_M0: float, limit: float | None = None, title: str = ""):
    """The bellow at rest: its section at a main fold in plan, and its side view.

    ``axes`` is a pair. Plan: both sheets' centre face ``2 l``, side faces ``m`` turned by
    theta_G (Eq. 2.3) and glued flanges ``c``. Side: the rest height ``N d sin(theta_M0)``
    over the footprint's depth, the slenderness (tmpopt.model.geometry.footprint).
    """
    from tmpopt.model import geometry as geo

    g = geometry
    theta_G = float(geo.side_face_turn(g.alpha, theta_M0))
    width, depth = (float(v) for v in geo.footprint(g, theta_M0))
    height = float(geo.rest_height(g, theta_M0))
    x = np.array([0.0, g.l, g.l + g.m * np.cos(theta_G), g.l + g.m * np.cos(theta_G) + g.c])
    y = np.array([0.0, 0.0, -g.m * np.sin(theta_G), -g.m * np.sin(theta_G)])
    plan, side = axes
    for sheet_y, name in ((y, "sheet A"), (-depth - y, "sheet B")):
        xs, ys = np.r_[-x[::-1], x] * 1e3, np.r_[sheet_y[::-1], sheet_y] * 1e3
        plan.plot(xs, ys, marker="o", ms=3, label=name)
    plan.set_aspect("equal")
    plan.set_xlabel("width [mm]")
    plan.set_ylabel("depth [mm]")
    plan.set_title(f"plan at a main fold: {width * 1e3:.1f} x {depth * 1e3:.1f} mm")
    plan.legend(fontsize=8)
    short = min(width, depth)
    side.fill([0, short * 1e3, short * 1e3, 0], [0, 0, height * 1e3, height * 1e3], alpha=0.3)
    side.set_aspect("equal")
    side.set_xlabel("smaller footprint dimension [mm]")
    side.set_ylabel("rest height [mm]")
    limit_text = f", limit {limit:g}" if limit is not None else ""
    side.set_title(f"slenderness {height / short:.2f}{limit_text}")
    if title:
        plan.figure.suptitle(title)
    return axes


#: Sweep parameters given in metres, drawn in millimetres.
_LENGTHS = ("c", "d", "l", "m")


def plot_sweep_bands(axes, frame, parameters, title: str = ""):
    """The air-time of each swept parameter under scatter: the nominal jump, the median
    and the 10-90 % band of the Monte Carlo jumps (``tmpopt sweep --robust``).

    Parameters
    ----------
    axes : sequence of matplotlib Axes
        One per parameter.
    frame : pandas.DataFrame
        sweep.csv with the band columns of :func:`tmpopt.design.sweep_bands.band_columns`.
    parameters : sequence of str
    """
    for ax, parameter in zip(axes, parameters, strict=False):
        rows = frame[frame.parameter == parameter]
        scale = 1e3 if parameter in _LENGTHS else 1.0
        x = rows.value.to_numpy() * scale
        ax.fill_between(x, rows.airtime_q10_s, rows.airtime_q90_s, alpha=0.3,
                        label="10-90 % of the scattered jumps")  # fmt: skip
        ax.plot(x, rows.airtime_q50_s, "--", label="median")
        ax.plot(x, rows.airtime_s, "o-", label="nominal design")
        unit = " [mm]" if parameter in _LENGTHS else (" [deg]" if parameter == "alpha_deg" else "")
        ax.set_xlabel(f"{parameter}{unit}")
        ax.set_ylabel("air-time [s]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    if title:
        axes[0].figure.suptitle(title, fontsize=9)
    return axes
