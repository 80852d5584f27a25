"""What ``tmpopt calibrate`` reports: calibration.json, calibration.csv, the corrected problem.

The selection itself is :func:`tmpopt.calibrate.select_effects`; this module turns it
into files a person can read and a problem file ``tmpopt solve`` can design with.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import yaml

from tmpopt.calibration.data import Measurements
from tmpopt.calibration.selection import Selection, residual_report
from tmpopt.errors import ProblemError
from tmpopt.model.problem import Problem, load_problem
from tmpopt.numerics.estimation import ModelFit

#: The data kinds by their names in calibration.json.
KIND_NAMES = {
    "tester_cycles": "cycles",
    "jump_trajectories": "trajectory",
    "jump_summaries": "jumps",
}
#: Effects the design model (``tmpopt solve``) has no term for.
NOT_IN_DESIGN_MODEL = ("hysteresis", "coulomb_friction")


def _parameters(fit: ModelFit) -> dict:
    return {
        name: {"value": float(v), "ci95_half_width": float(h), "unit": unit}
        for name, v, h, unit in zip(
            fit.names, fit.values, fit.ci95, fit.units or ("",) * fit.k, strict=True
        )
    }


def error_of(data: Measurements, fit: ModelFit):
    """The RMSE of a fit in the data's units (jump summaries: per quantity)."""
    if data.kind == "jump_summaries":
        report = residual_report(data, fit.residual)
        return {"airtime_s": report["rmse_airtime_s"], "clearance_m": report["rmse_clearance_m"]}
    return fit.rmse


def claimed_effects(selection: Selection) -> tuple[str, ...]:
    """The effects the report claims: none when the residual is still not noise."""
    return selection.selected if selection.consistent_with_noise else ()


def report(problem: Problem, data: Measurements, selection: Selection, extra=None) -> dict:
    """The contents of calibration.json."""
    baseline, final = selection.baseline, selection.final
    unit = {"tester_cycles": "N", "jump_trajectories": "m", "jump_summaries": "s, m"}[data.kind]
    before = residual_report(data, baseline.residual)
    out = {
        "problem": problem.name,
        "data": str(data.path),
        "data_kind": KIND_NAMES[data.kind],
        "unit": unit,
        "n_values": int(baseline.n),
        "baseline": {
            "parameters": _parameters(baseline),
            "rmse": error_of(data, baseline),
            "nrmse": before.get("nrmse", math.nan),
            "aicc": baseline.aicc,
            "cv_rmse": selection.baseline_cv_rmse,
            "residual": before,
        },
        "candidates": [
            {
                "round": c.round,
                "effect": c.effect,
                "parameters": {} if c.fit is None else _parameters(c.fit),
                "rmse": math.nan if c.fit is None else error_of(data, c.fit),
                "aicc": math.nan if c.fit is None else c.fit.aicc,
                "delta_aicc": c.delta_aicc,
                "cv_rmse": c.cv_rmse,
                "decisive": c.decisive,
                "confounded_with": list(c.confounded_with),
                "message": c.message,
            }
            for c in selection.candidates
        ],
        "selected_effects": list(claimed_effects(selection)),
        "partial_effects": [] if selection.consistent_with_noise else list(selection.selected),
        "parameters": _parameters(final),
        "correlation": {
            "names": list(final.names),
            "matrix": np.asarray(final.correlation, float).tolist(),
        },
        "error_before": error_of(data, baseline),
        "error_after": error_of(data, final),
        "cv_error_before": selection.baseline_cv_rmse,
        "cv_error_after": selection.final_cv_rmse,
        "residual_after": residual_report(data, final.residual),
        "residual_consistent_with_noise": bool(selection.consistent_with_noise),
        "whiteness_test": selection.whiteness_test,
        "notes": list(selection.notes),
    }
    if extra:
        out.update(extra)
    return out


def models_frame(data: Measurements, selection: Selection) -> pd.DataFrame:
    """calibration.csv: one row per model tried, the baseline first."""

    def row(round_, effects, fit, delta, cv, decisive, confounded, message):
        error = math.nan if fit is None else error_of(data, fit)
        entry = {
            "round": round_,
            "model": " + ".join(effects) or "baseline",
            "parameters": ""
            if fit is None
            else "; ".join(
                f"{n} = {v:.5g} +- {h:.2g}"
                for n, v, h in zip(fit.names, fit.values, fit.ci95, strict=True)
            ),
            "aicc": math.nan if fit is None else fit.aicc,
            "delta_aicc": delta,
            "cv_rmse": cv,
            "decisive": decisive,
            "confounded_with": " ".join(confounded),
            "message": message,
        }
        if isinstance(error, dict):
            entry.update({f"rmse_{k}": v for k, v in error.items()})
        else:
            entry["rmse"] = error
        return entry

    base = selection.baseline
    rows = [row(0, (), base, 0.0, selection.baseline_cv_rmse, False, (), "declared model")]
    for c in selection.candidates:
        effects = c.fit.effects if c.fit is not None else (c.effect,)
        rows.append(
            row(
                c.round,
                effects,
                c.fit,
                c.delta_aicc,
                c.cv_rmse,
                c.decisive,
                c.confounded_with,
                c.message,
            )
        )
    return pd.DataFrame(rows)


def problem_updates(problem: Problem, fit: ModelFit) -> tuple[dict, list[str]]:
    """Dotted updates that put a fit's parameters into a problem file
    (:func:`tmpopt.effects.problem_updates`), and the effects that cannot go in:
    hysteresis and Coulomb friction have no term in the design model."""
    from tmpopt.calibration.effects import problem_updates as updates_for

    values = dict(zip(fit.names, map(float, fit.values), strict=True))
    left_out = [e for e in fit.effects if e in NOT_IN_DESIGN_MODEL]
    return updates_for(problem, fit.effects, values), left_out


def write_problem(source: Path, problem: Problem, fit: ModelFit, target: Path, note: str) -> list:
    """Write ``source`` with the fitted parameters put in, as a new problem file.

    The new file keeps the user's layout (it is the original YAML with the changed keys
    set), is named ``<name>_calibrated`` so that its results do not overwrite the
    original's, and is loaded back before this returns, so a file that would not
    validate is never left behind.

    Returns
    -------
    list of str
        Effects of the fit that the design model cannot hold.
    """
    raw = yaml.safe_load(Path(source).read_text())
    updates, left_out = problem_updates(problem, fit)
    for key, value in updates.items():
        node = raw
        parts = key.split(".")
        for part in parts[:-1]:
            node = node.setdefault(part, {})
        node[parts[-1]] = value
    raw["name"] = f"{problem.name}_calibrated"
    raw["description"] = f"{problem.description or problem.name}; calibrated: {note}"
    header = [
        f"# Written by tmpopt calibrate from {source}: {note}.",
        *(f"# Not in the design model (no term for it): {e}." for e in left_out),
    ]
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    temporary = target.with_name(target.name + ".tmp")
    temporary.write_text("\n".join(header) + "\n" + yaml.safe_dump(raw, sort_keys=False))
    try:
        load_problem(temporary)
    except ProblemError:
        temporary.unlink()
        raise
    temporary.replace(target)
    return left_out


def predict_other(problem: Problem, fit: ModelFit, other: Problem, data: Measurements) -> dict:
    """Out of sample: another jumper's jumps predicted with this fit's effects, not refitted.

    The fit's parameters are put into the other problem as :func:`problem_updates` puts
    them into a file (scales multiply its crease stiffness, ``C`` adds to its damping,
    shifts move its angles), and its jump is simulated and compared with its measured
    summaries, beside the declared model's prediction.
    """
    from tmpopt.numerics.simulate import simulate

    if data.kind != "jump_summaries":
        raise ProblemError(f"--predict compares jump summaries, and {data.path} holds {data.kind}")
    updates, left_out = problem_updates(other, fit)
    measured = {
        "airtime_s": float(data.frame.airtime_s.mean()),
        "clearance_m": float(data.frame.clearance_m.mean()),
    }

    def jump(candidate: Problem) -> dict:
        result = simulate(candidate)
        values = {"airtime_s": result.airtime_s, "clearance_m": result.clearance_m}
        return {
            **values,
            "status": result.status,
            "message": result.message,
            "percent_error": {k: 100 * (values[k] - measured[k]) / measured[k] for k in measured},
        }

    return {
        "problem": other.name,
        "data": str(data.path),
        "measured": measured,
        "applied": updates,
        "not_applied": left_out,
        "declared_model": _failsafe(jump, other),
        "corrected_model": _failsafe(jump, other.with_updates(updates)),
    }


def _failsafe(function, argument) -> dict:
    """A simulation that fails (e.g. the bellow reaches full extension) is reported, not
    raised: a prediction that the model cannot make is itself a result."""
    from tmpopt.errors import TmpoptError

    try:
        return function(argument)
    except TmpoptError as exc:
        return {"status": "failed", "message": str(exc)}


def residuals_frame(data: Measurements, baseline: ModelFit, final: ModelFit) -> pd.DataFrame:
    """``residuals.csv``: the data with the baseline's and the final model's value and
    residual beside every measured value (jumps: one row per value and quantity)."""
    columns = {
        "model_before": baseline.model,
        "residual_before": baseline.residual,
        "model_after": final.model,
        "residual_after": final.residual,
    }
    if data.kind == "tester_cycles":
        return data.frame.assign(**columns)
    n = len(data.frame)
    quantity = (
        ("y1_m", "y2_m") if data.kind == "jump_trajectories" else ("airtime_s", "clearance_m")
    )
    frame = data.frame.reset_index(drop=True)
    parts = []
    for i, q in enumerate(quantity):
        part = frame.assign(quantity=q, measured=frame[q].to_numpy())
        for key, values in columns.items():
            part[key] = values[i * n : (i + 1) * n]
        parts.append(part)
    return pd.concat(parts, ignore_index=True)


def error_text(error, unit: str) -> str:
    """An error of :func:`error_of` as text (jump summaries: both quantities)."""
    if isinstance(error, dict):
        return f"{error['airtime_s'] * 1e3:.2f} ms, {error['clearance_m'] * 1e3:.2f} mm"
    return f"{error:.4g} {unit}"


def candidate_rows(data: Measurements, selection: Selection) -> list[tuple[str, ...]]:
    """The printed table of models: header, baseline, then every candidate tried."""
    unit = selection.final.unit
    rows = [("model", "effects", "error", "AICc", "held-out error", "evidence")]
    baseline = selection.baseline
    rows.append(
        (
            "baseline",
            "-",
            error_text(error_of(data, baseline), unit),
            f"{baseline.aicc:.1f}",
            f"{selection.baseline_cv_rmse:.4g}",
            "declared model",
        )
    )
    for c in selection.candidates:
        rows.append(
            (
                f"round {c.round}",
                c.effect,
                "-" if c.fit is None else error_text(error_of(data, c.fit), unit),
                "-" if c.fit is None else f"{c.fit.aicc:.1f}",
                f"{c.cv_rmse:.4g}",
                c.message,
            )
        )
    return rows
