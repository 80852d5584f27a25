"""What an interactive report shows, read from a results folder tmpopt wrote.

A folder is recognised by its files: ``design.csv`` (``tmpopt solve``), ``front.csv``
(``tmpopt pareto``), ``calibration.json`` (``tmpopt calibrate``), ``sweep.csv``
(``tmpopt sweep``). The problem is rebuilt from the folder's ``run.json``; each design
shown is simulated again (a few milliseconds a jump), so every front point carries its own
jump, side view and force curve and the page needs no server. Numbers are rounded to
:data:`DIGITS` significant digits, which keeps a 21-point front's page small.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd

from tmpopt.errors import DataError
from tmpopt.model.design import Design
from tmpopt.model.problem import problem_from_dict
from tmpopt.numerics.forcecurve import force_curve
from tmpopt.numerics.simulate import JumpModel, simulate_model

DIGITS = 4
#: Samples of a jump (the side view plays every other one) and of a force curve.
SAMPLES, FORCE_SAMPLES = 200, 50


def _round(values) -> list:
    """Floats to DIGITS significant digits, NaN as None (JSON has no NaN)."""
    out = []
    for v in np.asarray(values, float).ravel():
        out.append(None if not math.isfinite(v) else float(f"{v:.{DIGITS}g}"))
    return out


def _records(frame: pd.DataFrame) -> list[dict]:
    """Rows as JSON-ready dicts (floats rounded, NaN as None)."""
    rows = []
    for row in frame.to_dict(orient="records"):
        clean = {}
        for k, v in row.items():
            if isinstance(v, float | np.floating):
                clean[k] = None if not math.isfinite(v) else float(f"{v:.{DIGITS}g}")
            elif isinstance(v, np.integer | np.bool_):
                clean[k] = v.item()
            else:
                clean[k] = v
        rows.append(clean)
    return rows


def kinds_of(folder: Path) -> list[str]:
    """The result kinds a folder holds, by its files."""
    marks = {"solve": "design.csv", "pareto": "front.csv", "calibrate": "calibration.json",
             "sweep": "sweep.csv"}  # fmt: skip
    kinds = [kind for kind, name in marks.items() if (folder / name).exists()]
    if "sweep" in kinds:  # a pareto folder's sweep.csv is the epsilon sweep, not a study
        header = (folder / "sweep.csv").open().readline().strip().split(",")
        if "parameter" not in header:
            kinds.remove("sweep")
    return kinds


def run_of(folder: Path) -> dict | None:
    """The command that made a results folder and when (its run.json), for the page's
    header: ``{"command": str, "created_utc": str, "problem": str or None}``; None
    without a readable run.json."""
    try:
        run = json.loads((folder / "run.json").read_text())
    except (OSError, ValueError):
        return None
    command = run.get("command") or []
    problem = run.get("problem")
    return {
        "command": " ".join(str(part) for part in command),
        "created_utc": str(run.get("created_utc", "")),
        "problem": problem.get("name") if isinstance(problem, dict) else None,
    }


def problem_of(folder: Path):
    """The problem of a results folder, from its run.json."""
    try:
        run = json.loads((folder / "run.json").read_text())
        return problem_from_dict(run["problem"])
    except (OSError, KeyError, ValueError) as exc:
        raise DataError(f"{folder}: no run.json with the problem in it ({exc})") from None


def jump_panel(problem, N: int, design: Design) -> dict:
    """One design's jump (heights of both masses against time, their masses, the events)
    and its force-displacement curve; the page derives the centre of mass and the side
    view's frames from them."""
    model = JumpModel.from_design(problem, N, design)
    result = simulate_model(model)
    trajectory = result.trajectory.to_frame()
    t = trajectory.time_s.to_numpy()
    y1, y2 = trajectory.y1_m.to_numpy(), trajectory.y2_m.to_numpy()
    keep = np.unique(np.linspace(0, len(t) - 1, min(SAMPLES, len(t))).round().astype(int))
    candidate = problem.with_updates({"tmp": {"N": N, **design.as_dict()}})
    curve = force_curve(candidate, n_samples=FORCE_SAMPLES)
    return {
        "N": N,
        "design": {k: float(f"{v:.{DIGITS}g}") for k, v in design.as_dict().items()},
        "status": result.status,
        "airtime_s": _round([result.airtime_s])[0],
        "clearance_m": _round([result.clearance_m])[0],
        "events": {
            "lift-off": _round([result.liftoff_time_s])[0],
            "apex of the lower mass": _round([result.clearance_time_s])[0],
            "landing": _round([result.landing_time_s])[0],
        },
        "t": _round(t[keep]),
        "y1": _round(y1[keep]),
        "y2": _round(y2[keep]),
        "masses_kg": [float(model.m1), float(model.m2)],
        "full_height_m": float(model.full_height),
        "width_m": float(2 * (design.l + design.m + design.c)),
        "force": {"u": _round(curve.displacement_m), "F": _round(curve.force_N)},
    }


def solve_panel(folder: Path, problem) -> dict:
    """The table of N x start, the optimum's jump and force curve, the sensitivities."""
    table = pd.read_csv(folder / "design.csv")
    shown = ("N", "start", "origin", "airtime_s", "clearance_m", "verified", "iterations",
             "message", "best_for_N", "selected")  # fmt: skip
    columns = [c for c in shown if c in table]
    selected = table.index[table.selected.astype(bool)] if "selected" in table else []
    panel = {"table": _records(table[columns]), "selected_row": None, "jump": None}
    if len(selected):
        row = table.loc[selected[0]]
        panel["selected_row"] = int(selected[0])
        design = Design(*(float(row[k]) for k in ("c", "d", "l", "m", "alpha_deg")))
        panel["jump"] = jump_panel(problem, int(row.N), design)
    if (folder / "sensitivity.csv").exists():
        panel["sensitivity"] = _records(pd.read_csv(folder / "sensitivity.csv"))
    return panel


def pareto_panel(folder: Path, problem) -> dict:
    """The front (each point with its precomputed jump), the NSGA-II population, the knee."""
    front = pd.read_csv(folder / "front.csv")
    epsilon = front[(front.source == "epsilon") & front.verified.astype(bool)]
    epsilon = epsilon.sort_values("clearance_m").reset_index(drop=True)
    points = []
    for row in epsilon.itertuples():
        design = Design(row.c, row.d, row.l, row.m, row.alpha_deg)
        points.append({**jump_panel(problem, int(row.N), design),
                       "front_airtime_s": float(row.airtime_s),
                       "front_clearance_m": float(row.clearance_m),
                       "knee": bool(getattr(row, "knee", False))})  # fmt: skip
    panel = {"points": points, "nsga2": None}
    evaluations = folder / "nsga2_evaluations.csv"
    if evaluations.exists():
        population = pd.read_csv(evaluations)
        population = population[population.feasible.astype(bool)]
        panel["nsga2"] = {"airtime_s": _round(population.airtime_s),
                          "clearance_m": _round(population.clearance_m),
                          "N": population.N.astype(int).tolist()}  # fmt: skip
    return panel


def calibrate_panel(folder: Path) -> dict:
    """The data beside the declared and the corrected model, the residuals, the
    candidates, the parameters with their intervals and the nuisances."""
    report = json.loads((folder / "calibration.json").read_text())
    residuals = pd.read_csv(folder / "residuals.csv")
    measured = next((c for c in ("measured", "force_N") if c in residuals), None)
    x_name = next((c for c in ("displacement_m", "time_s") if c in residuals), None)
    groups = residuals.groupby("quantity", sort=False) if "quantity" in residuals else [
        ("value", residuals)]  # fmt: skip
    series = []
    for name, part in groups:
        x = part[x_name] if x_name else pd.Series(range(len(part)))
        series.append({
            "name": str(name), "x": _round(x), "x_label": x_name or "row",
            "measured": _round(part[measured]) if measured else None,
            "before": _round(part.model_before), "after": _round(part.model_after),
            "residual_before": _round(part.residual_before),
            "residual_after": _round(part.residual_after),
        })  # fmt: skip
    return {
        "kind": report.get("data_kind"),
        "unit": report.get("unit"),
        "series": series,
        "candidates": report.get("candidates", []),
        "parameters": report.get("parameters", {}),
        "nuisance": report.get("nuisance", {}),
        "selected": report.get("selected_effects", []),
        "error_before": report.get("error_before"),
        "error_after": report.get("error_after"),
        "notes": report.get("notes", []),
    }


def sweep_panel(folder: Path) -> dict:
    """The response of each swept parameter: final force and stored energy (and the
    jump's air-time and clearance when simulated) against its value."""
    sweep = pd.read_csv(folder / "sweep.csv")
    responses = [c for c in ("final_force_N", "stored_energy_J", "airtime_s", "clearance_m")
                 if c in sweep and sweep[c].notna().any()]  # fmt: skip
    curves = []
    for parameter, part in sweep.groupby("parameter", sort=False):
        curves.append({"parameter": str(parameter), "value": _round(part.value),
                       **{r: _round(part[r]) for r in responses}})  # fmt: skip
    return {"responses": responses, "curves": curves}


def report_data(folder: Path) -> dict:
    """Everything the page of ``folder`` shows (DataError when it holds no result)."""
    folder = Path(folder)
    kinds = kinds_of(folder)
    if not kinds:
        raise DataError(
            f"{folder}: no tmpopt results here (design.csv, front.csv, calibration.json or "
            "sweep.csv)"
        )
    data: dict = {"folder": str(folder), "kinds": kinds, "run": run_of(folder)}
    problem = problem_of(folder) if {"solve", "pareto"} & set(kinds) else None
    named = (data["run"] or {}).get("problem")
    data["problem"] = problem.name if problem is not None else named
    if "solve" in kinds:
        data["solve"] = solve_panel(folder, problem)
    if "pareto" in kinds:
        data["pareto"] = pareto_panel(folder, problem)
    if "calibrate" in kinds:
        data["calibrate"] = calibrate_panel(folder)
    if "sweep" in kinds:
        data["sweep"] = sweep_panel(folder)
    return data
