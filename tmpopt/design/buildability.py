"""Whether a design can be built: its footprint and slenderness beside every result row.

The thesis could not build its own optimum: the N = 10, alpha = 30 deg bellow buckled as
a column under compression and was rebuilt with N = 8 (Chapter 3). The slenderness,
rest height over the smaller footprint dimension
(:func:`tmpopt.model.geometry.slenderness`), tells the two apart, so every table of
designs carries it, and ``design.max_slenderness`` makes it a constraint.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from tmpopt.model import geometry as geo
from tmpopt.model.design import DESIGN_KEYS, Design
from tmpopt.model.problem import Problem

#: The slenderness above which tmpopt warns when a problem sets no limit. It lies between
#: the thesis's N = 10, alpha = 30 deg bellow, which buckled (12.0 at theta_M0 = 60 deg),
#: and its N = 8 rebuild of the same cell, which did not (9.6); the alpha = 50 deg linear
#: TMP of Table 3.4 is at 2.2. Two builds are all the evidence there is: a limit
#: anywhere between 9.6 and 12.0 separates them equally well.
THESIS_BUCKLING_SLENDERNESS = 10.5

#: The columns :func:`with_buildability` adds.
COLUMNS = ("footprint_width_m", "footprint_depth_m", "slenderness")


def measures(problem: Problem, N: int, design: Design) -> dict[str, float]:
    """Footprint width and depth at rest [m] and slenderness [-] of a design at N."""
    return geometry_measures(problem, design.geometry(N))


def geometry_measures(problem: Problem, geometry) -> dict[str, float]:
    """:func:`measures` of a bellow geometry (its N included), at the problem's rest angle."""
    theta_M0 = problem.crease_model().theta_M0
    width, depth = geo.footprint(geometry, theta_M0)
    return {
        "footprint_width_m": float(width),
        "footprint_depth_m": float(depth),
        "slenderness": float(geo.slenderness(geometry, theta_M0)),
    }


def describe(problem: Problem, geometry) -> str:
    """One line: the footprint at rest and the slenderness, with the problem's limit."""
    values = geometry_measures(problem, geometry)
    limit = problem.design.max_slenderness
    return (
        f"footprint {values['footprint_width_m'] * 1e3:.1f} x "
        f"{values['footprint_depth_m'] * 1e3:.1f} mm at rest, slenderness "
        f"{values['slenderness']:.2f}" + (f" (limit {limit:g})" if limit is not None else "")
    )


def with_buildability(frame: pd.DataFrame, problem: Problem) -> pd.DataFrame:
    """``frame`` (rows with N, c, d, l, m, alpha_deg) with the :data:`COLUMNS` added
    after ``alpha_deg``; a row without a design gets empty cells, a frame without
    design columns comes back unchanged."""
    if "alpha_deg" not in frame or "N" not in frame:
        return frame
    rows = []
    for _, row in frame.iterrows():
        values = [row.get(k, math.nan) for k in ("N", *DESIGN_KEYS)]
        if any(pd.isna(v) for v in values):
            rows.append(dict.fromkeys(COLUMNS, math.nan))
        else:
            rows.append(measures(problem, int(values[0]), Design(*map(float, values[1:]))))
    added = pd.DataFrame(rows, index=frame.index, columns=list(COLUMNS))
    out = frame.drop(columns=[c for c in COLUMNS if c in frame], errors="ignore")
    at = list(out.columns).index("alpha_deg") + 1
    for offset, column in enumerate(COLUMNS):
        out.insert(at + offset, column, added[column].to_numpy(dtype=float))
    return out


def warning(problem: Problem, N: int, design: Design) -> str | None:
    """A sentence for a design more slender than the thesis's buckled bellow allows,
    when the problem sets no ``design.max_slenderness``; None otherwise."""
    value = measures(problem, N, design)["slenderness"]
    if problem.design.max_slenderness is not None or not np.isfinite(value):
        return None
    if value <= THESIS_BUCKLING_SLENDERNESS:
        return None
    return (
        f"slenderness {value:.1f} (rest height over the smaller footprint dimension): above "
        f"{THESIS_BUCKLING_SLENDERNESS}, where the thesis's N = 10, alpha = 30 deg bellow "
        "(12.0) buckled under compression; set design.max_slenderness (see "
        "problems/buildable_optimum.yaml) for a design that can be built"
    )
