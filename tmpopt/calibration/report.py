"""What ``tmpopt calibrate`` reports: calibration.json, calibration.csv, the corrected problem.

The selection is :func:`tmpopt.calibration.selection.select_effects`; this module turns it
into files a person can read and a problem file ``tmpopt solve`` can design with. A
number the data cannot give (an interval of a parameter on its bound or not identified, a
held-out error without folds, the error of a declared model that cannot simulate the
experiment) is written as ``null`` with the reason beside it, never as NaN or infinity.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import yaml

from tmpopt.calibration.effects import LIBRARY
from tmpopt.calibration.effects import problem_updates as updates_for
from tmpopt.calibration.fit import ModelFit
from tmpopt.calibration.fitters import fitter_for
from tmpopt.calibration.residuals import cycle_efficiency
from tmpopt.calibration.selection import Selection
from tmpopt.errors import ProblemError, TmpoptError


def _number(value):
    """A finite float, or None (JSON null)."""
    value = float(value)
    return value if math.isfinite(value) else None


def _parameter_entry(fit: ModelFit, i: int) -> dict:
    entry = {
        "value": float(fit.values[i]),
        "ci95_half_width": _number(fit.ci95[i]),
        "unit": fit.units[i],
    }
    reason = fit.ci_reason(i)
    if reason:
        entry["ci95_reason"] = reason
    bound = fit.bound_of(i)
    if bound:
        entry["at_bound"] = bound
    return entry


def parameters(fit: ModelFit, indices=None) -> dict:
    """Each parameter's name -> {value, ci95_half_width (null with ci95_reason when none), unit}."""
    indices = range(fit.k) if indices is None else indices
    return {fit.names[i]: _parameter_entry(fit, i) for i in indices}


def error_of(data, fit: ModelFit):
    """The RMSE of a fit in the data's units (jump summaries: per quantity)."""
    return fitter_for(data).error(data, fit)


def _clean(error):
    if isinstance(error, dict):
        return {k: _number(v) for k, v in error.items()}
    return _number(error)


def claimed_effects(selection: Selection) -> tuple[str, ...]:
    """The effects the report claims: none when the residual is still not noise."""
    return selection.selected if selection.consistent_with_noise else ()


def estimate_of(selection: Selection) -> ModelFit:
    """The model whose parameters the report gives as the estimate: the final model when
    its effects are claimed (or it has none), the declared model's refit when the final
    model's effects explain the data only in part (:func:`claimed_effects` is empty),
    so that a partial model's values, pushed by what it cannot describe, are never read
    as the bellow's."""
    if selection.selected and not claimed_effects(selection):
        return selection.baseline
    return selection.final


def partial_model(data, selection: Selection) -> dict | None:
    """The partial model of calibration.json (None when there is none): its effects,
    parameters, nuisances and error, reported apart from the estimate."""
    if selection.final is estimate_of(selection):
        return None
    final = selection.final
    return {
        "effects": list(selection.selected),
        "parameters": parameters(final, final.physical()),
        "nuisance": parameters(final, final.nuisances()),
        "rmse": _clean(error_of(data, final)),
    }


def error_before(data, selection: Selection) -> tuple:
    """``(error, reason)``: the declared model's error, or None and why there is none."""
    if not selection.declared_simulates:
        reason = next(n.text for n in selection.notes if n.kind == "declared_model")
        return None, reason
    return _clean(error_of(data, selection.baseline)), None


def report(problem, data, selection: Selection, extra=None) -> dict:
    """The contents of calibration.json."""
    fitter = fitter_for(data)
    baseline, final = selection.baseline, selection.final
    estimate = estimate_of(selection)
    before_report = fitter.report(data, baseline.residual)
    before, before_reason = error_before(data, selection)
    out = {
        "problem": problem.name,
        "data": str(data.path),
        "data_kind": fitter.label,
        "unit": fitter.unit,
        "n_values": int(baseline.n),
        "baseline": {
            "parameters": parameters(baseline),
            "rmse": _clean(error_of(data, baseline)),
            "nrmse": _number(before_report.get("nrmse", math.nan)),
            "aicc": _number(baseline.aicc),
            "cv_rmse": _number(selection.baseline_cv_rmse),
            "residual": {k: _number(v) for k, v in before_report.items()},
        },
        "candidates": [
            {
                "round": c.round,
                "effect": c.effect,
                "parameters": {} if c.fit is None else parameters(c.fit, c.fit.physical()),
                "rmse": None if c.fit is None else _clean(error_of(data, c.fit)),
                "aicc": None if c.fit is None else _number(c.fit.aicc),
                "delta_aicc": _number(c.delta_aicc),
                "cv_rmse": _number(c.cv_rmse),
                "decisive": c.decisive,
                "confounded_with": list(c.confounded_with),
                "message": c.message,
            }
            for c in selection.candidates
        ],
        "selected_effects": list(claimed_effects(selection)),
        "partial_effects": [] if selection.consistent_with_noise else list(selection.selected),
        "rivals": list(selection.rivals),
        "estimate": "final model" if estimate is final else "declared model (baseline)",
        "parameters": parameters(estimate),
        "nuisance": parameters(estimate, estimate.nuisances()),
        "correlation": {
            "names": list(estimate.names),
            "matrix": [
                [_number(v) for v in row] for row in np.asarray(estimate.correlation, float)
            ],
        },
        "partial_model": partial_model(data, selection),
        "error_before": before,
        "error_after": _clean(error_of(data, final)),
        "cv_error_before": _number(selection.baseline_cv_rmse),
        "cv_error_after": _number(selection.final_cv_rmse),
        "cross_validation": selection.cross_validation,
        "residual_after": {k: _number(v) for k, v in fitter.report(data, final.residual).items()},
        "residual_consistent_with_noise": bool(selection.consistent_with_noise),
        "whiteness_test": selection.whiteness_test,
        "notes": [n.text for n in selection.notes],
    }
    if before_reason:
        out["error_before_reason"] = before_reason
    if not math.isfinite(selection.baseline_cv_rmse):
        out["cv_error_reason"] = selection.cross_validation
    if extra:
        out.update(extra)
    return out


def efficiency(data, selection: Selection) -> pd.DataFrame:
    """Energy efficiency per cycle (Eq. 3.1) with the fitted load-cell offset removed."""
    final = selection.final
    offset = final.value("force_offset_N") if "force_offset_N" in final.names else 0.0
    return cycle_efficiency(data, force_offset_N=offset)


def interval_text(fit: ModelFit, i: int) -> str:
    """``+- 0.0012`` or ``n/a (why)``."""
    reason = fit.ci_reason(i)
    return f"+- {fit.ci95[i]:.2g}" if reason is None else f"+- n/a ({reason})"


def models_frame(data, selection: Selection) -> pd.DataFrame:
    """calibration.csv: one row per model tried, the baseline first (empty cells, never NaN
    text, where a number does not exist)."""
    fitter = fitter_for(data)

    def row(round_, effects, fit, delta, cv, decisive, confounded, message):
        entry = {
            "round": round_,
            "model": " + ".join(effects) or "baseline",
            "parameters": ""
            if fit is None
            else "; ".join(
                f"{fit.names[i]} = {fit.values[i]:.5g} {interval_text(fit, i)}"
                for i in range(fit.k)
            ),
            "aicc": None if fit is None else _number(fit.aicc),
            "delta_aicc": _number(delta),
            "cv_rmse": _number(cv),
            "decisive": decisive,
            "confounded_with": " ".join(confounded),
            "message": message,
        }
        error = None if fit is None else fitter.error(data, fit)
        if isinstance(error, dict) or (error is None and fitter.kind == "jump_summaries"):
            for k in ("airtime_s", "clearance_m"):
                entry[f"rmse_{k}"] = None if error is None else _number(error[k])
        else:
            entry["rmse"] = None if error is None else _number(error)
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


def residuals_frame(data, baseline: ModelFit, final: ModelFit) -> pd.DataFrame:
    """``residuals.csv``: the data with the baseline's and the final model's value and
    residual beside every measured value."""
    columns = {
        "model_before": baseline.model,
        "residual_before": baseline.residual,
        "model_after": final.model,
        "residual_after": final.residual,
    }
    return fitter_for(data).residuals_frame(data, columns)


def candidate_rows(data, selection: Selection) -> list[tuple[str, ...]]:
    """The printed table of models: header, baseline, then every candidate tried."""
    fitter = fitter_for(data)

    def text(fit):
        if fit is None or not fit.fitted:
            return "-"
        return fitter.error_text(fitter.error(data, fit))

    def cv(value):
        return "n/a" if not math.isfinite(value) else f"{value:.4g}"

    baseline = selection.baseline
    rows = [("model", "effects", "error", "AICc", "held-out error", "evidence")]
    rows.append(
        (
            "baseline",
            "-",
            text(baseline),
            f"{baseline.aicc:.1f}" if baseline.fitted else "-",
            cv(selection.baseline_cv_rmse),
            "declared model" if baseline.fitted else "declared model: could not be fitted",
        )
    )
    for c in selection.candidates:
        rows.append(
            (
                f"round {c.round}",
                c.effect,
                text(c.fit),
                "-" if c.fit is None else f"{c.fit.aicc:.1f}",
                cv(c.cv_rmse),
                c.message,
            )
        )
    return rows


def problem_updates(problem, fit: ModelFit) -> tuple[dict, list[str]]:
    """Dotted updates that put a fit's parameters into a problem file
    (:func:`tmpopt.calibration.effects.problem_updates`), and the effects that cannot go
    in (those whose ``in_design_model`` is False: none of the library's now)."""
    values = dict(zip(fit.names, map(float, fit.values), strict=True))
    left_out = [e for e in fit.effects if not LIBRARY[e].in_design_model]
    return updates_for(problem, fit.effects, values), left_out


def write_problem(source: Path, problem, fit: ModelFit, target: Path, note: str) -> list:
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
    from tmpopt.calibration.problem_files import set_keys, write_checked

    raw = yaml.safe_load(Path(source).read_text())
    updates, left_out = problem_updates(problem, fit)
    set_keys(raw, updates)
    raw["name"] = f"{problem.name}_calibrated"
    raw["description"] = f"{problem.description or problem.name}; calibrated: {note}"
    header = [
        f"# Written by tmpopt calibrate from {source}: {note}.",
        *(f"# Not in the design model (no term for it): {e}." for e in left_out),
    ]
    write_checked(raw, header, target)
    return left_out


def predict_other(problem, fit: ModelFit, other, data) -> dict:
    """Out of sample: another jumper's jumps predicted with this fit's effects, not refitted.

    The fit's parameters are put into the other problem as :func:`problem_updates` puts
    them into a file (scales multiply its crease stiffness, ``C`` adds to its damping,
    shifts move its angles), and its jump is simulated at each measured row's compression
    and compared with the measured summaries, beside the declared model's prediction.
    """
    from tmpopt.calibration.summaries import compressions
    from tmpopt.numerics.simulate import simulate

    if data.kind != "jump_summaries":
        raise ProblemError(f"--predict compares jump summaries, and {data.path} holds {data.kind}")
    updates, left_out = problem_updates(other, fit)
    measured = {
        "airtime_s": float(data.frame.airtime_s.mean()),
        "clearance_m": float(data.frame.clearance_m.mean()),
    }
    heights = np.unique(compressions(other, data))

    def jump(candidate) -> dict:
        results = [
            simulate(candidate.with_updates({"compression": {"displacement_m": float(c)}}))
            for c in heights
        ]
        values = {
            "airtime_s": float(np.mean([r.airtime_s for r in results])),
            "clearance_m": float(np.mean([r.clearance_m for r in results])),
        }
        return {
            **values,
            "status": results[0].status,
            "message": results[0].message,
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
    try:
        return function(argument)
    except TmpoptError as exc:
        return {"status": "failed", "message": str(exc)}
