"""The fitted linear TMP's jump beside a nonlinear design (Table 3.8, in simulation).

``tmpopt fit-linear`` writes ``linear_fit.csv``; ``--linear-reference`` of ``tmpopt solve``
and ``tmpopt pareto`` reads its best row back, compresses that linear TMP as far as it
was fitted (the nonlinear reference's compression) and simulates both jumps.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from tmpopt.errors import DataError
from tmpopt.model.design import Design
from tmpopt.model.problem import Problem
from tmpopt.numerics.simulate import JumpModel, JumpResult, SimulationSettings, simulate_model


def read_fitted_design(path) -> tuple[int, Design, float, float, float]:
    """The best fit of a ``linear_fit.csv``: N, design, kM_hat, kS_hat [N/rad] and the
    final displacement it was fitted to [m].

    Raises
    ------
    DataError
        When the file is missing, is not a ``tmpopt fit-linear`` table, or has no best row.
    """
    path = Path(path)
    try:
        table = pd.read_csv(path)
    except (OSError, pd.errors.ParserError, UnicodeDecodeError) as exc:
        raise DataError(f"{path}: cannot read a linear_fit.csv: {exc}") from exc
    needed = ["best", "N", "c", "d", "l", "m", "alpha_deg", "kM_hat", "kS_hat"]
    needed.append("final_displacement_m")
    missing = [c for c in needed if c not in table.columns]
    if missing:
        raise DataError(
            f"{path}: not a tmpopt fit-linear table (missing columns {', '.join(missing)})"
        )
    best = table[table["best"].astype(str).str.lower() == "true"]
    if best.empty:
        raise DataError(f"{path}: no row is marked best (did the fit succeed?)")
    row = best.iloc[0]
    line = int(best.index[0]) + 2  # the header is line 1
    values = {}
    for column in needed[1:]:
        try:
            values[column] = float(row[column])
        except (TypeError, ValueError):
            values[column] = math.nan
        if not math.isfinite(values[column]) or values[column] <= 0:
            raise DataError(
                f"{path}, line {line}, column {column}: expected a positive number, "
                f"got {row[column]!r}"
            )
    if values["N"] != int(values["N"]):
        raise DataError(f"{path}, line {line}, column N: expected a whole number, got {row['N']!r}")
    row = values
    design = Design(*(float(row[k]) for k in ("c", "d", "l", "m", "alpha_deg")))
    return (
        int(row["N"]),
        design,
        float(row["kM_hat"]),
        float(row["kS_hat"]),
        float(row["final_displacement_m"]),
    )


def linear_reference_problem(problem: Problem, path) -> Problem:
    """The problem with the fitted linear TMP of ``path`` in place of its design and crease,
    compressed by the final displacement it was fitted to (Section 2.5: the nonlinear
    reference's compression; Table 3.8 compares the two jumpers so)."""
    N, design, kM, kS, compression_m = read_fitted_design(path)
    return problem.with_updates(
        {
            "name": f"{problem.name}_linear_reference",
            "tmp": {"N": N, **design.as_dict()},
            "crease.kM_hat": kM,
            "crease.kS_hat": kS,
            "compression": {"displacement_m": compression_m},
        }
    )


@dataclass(frozen=True)
class LinearComparison:
    """Two jumps side by side: a nonlinear design and the fitted linear TMP.

    Attributes
    ----------
    table : pandas.DataFrame
        One row per jumper (``linear_reference.csv``).
    jumps : tuple of (str, JumpModel, JumpResult)
        Label, model and simulated jump of each.
    compression_note : str
        Empty, or why the comparison is not like for like (different compressions).
    """

    table: pd.DataFrame
    jumps: tuple
    compression_note: str


def compare_with_linear(
    problem: Problem, N: int, design: Design, simulation: JumpResult, label: str, fit_csv
) -> LinearComparison:
    """Simulate the best fitted linear TMP of ``fit_csv`` beside a nonlinear design.

    Parameters
    ----------
    problem : Problem
    N : int
    design : Design
        The nonlinear design (e.g. the optimum or the knee of a front).
    simulation : JumpResult
        Its verified jump.
    label : str
        Its name in the table.
    fit_csv : path
        A ``linear_fit.csv`` of ``tmpopt fit-linear``.
    """
    nonlinear_model = JumpModel.from_design(problem, N, design)
    linear_model = JumpModel.from_problem(linear_reference_problem(problem, fit_csv))
    note = ""
    if (
        abs(linear_model.compression - nonlinear_model.compression)
        > 0.01 * nonlinear_model.compression
    ):
        note = (
            f"the linear TMP was fitted for a {linear_model.compression * 1e3:.2f} mm "
            f"compression, the design is compressed {nonlinear_model.compression * 1e3:.2f} "
            "mm; for a like-for-like comparison, fit with the design as the tmp design"
        )
    linear_jump = simulate_model(linear_model, SimulationSettings.from_problem(problem))
    jumps = (
        (label, nonlinear_model, simulation),
        ("fitted linear TMP", linear_model, linear_jump),
    )
    rows = []
    for name, model, jump in jumps:
        g = model.geometry
        rows.append(
            {
                "jumper": name,
                "N": g.N,
                "c": g.c,
                "d": g.d,
                "l": g.l,
                "m": g.m,
                "alpha_deg": float(np.degrees(g.alpha)),
                "kM_hat": model.crease.kM_hat,
                "kS_hat": model.crease.kS_hat,
                "compression_m": model.compression,
                "release_force_N": jump.release_force_N,
                "stored_energy_J": jump.ledger.stored_J,
                "airtime_s": jump.airtime_s,
                "clearance_m": jump.clearance_m,
                "status": jump.status,
            }
        )
    return LinearComparison(pd.DataFrame(rows), jumps, note)
