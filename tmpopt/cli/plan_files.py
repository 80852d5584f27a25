"""What ``tmpopt plan`` prints and writes: the answer, ``plan.csv`` (one row per candidate
experiment), ``plan.json``, ``plan.png`` and the empty file to record for each named
experiment."""

from __future__ import annotations

import math
from dataclasses import asdict

import pandas as pd

#: The experiments the plan names, their labels and record files.
ANSWERS = {
    "decides": ("cheapest that decides", "record_decides.csv"),
    "precise": ("most precise within the budget", "record_precise.csv"),
    "identifies": ("cheapest that identifies every parameter", "record_identifies.csv"),
}


def _entry(a, rivals) -> dict | None:
    if a is None:
        return None
    entry = {
        "experiment": a.experiment.describe(),
        "kind": a.experiment.kind,
        "settings": asdict(a.experiment),
        "cost_min": a.cost,
        "probability_decides": a.probability,
        "probability_by_truth": a.by_truth,
        "closest": {
            "truth": a.closest[0],
            "rival": a.closest[1],
            "expected_delta_aicc": a.closest[2],
        },  # fmt: skip
        "notes": list(dict.fromkeys(a.notes)),
        "record_instructions": a.experiment.instructions(),
    }
    if a.precision is not None:
        entry["expected_half_widths"] = _widths(a.at_estimate)
        entry["worst_case_half_widths"] = _widths(a.precision)
        entry["d_criterion"] = a.precision.d_criterion
    return entry


def _widths(precision) -> dict:
    """Parameter -> expected 95 % half-width (None: not identified)."""
    return {
        n: (float(w) if ok else None)
        for n, w, ok in zip(
            precision.names, precision.half_widths, precision.identified, strict=True
        )  # fmt: skip
    }


def summary(problem, rivals, costs, budget, assessments, chosen) -> dict:
    """Everything ``plan.json`` holds."""
    from tmpopt.calibration.notes import AICC_MARGIN
    from tmpopt.calibration.planning import DECIDE_PROBABILITY
    from tmpopt.calibration.planning.criteria import REPLICATES
    from tmpopt.calibration.planning.plan import ROBUST_SD, robust_draws

    draws = {m.name: len(robust_draws(m, problem)) for m in rivals.models}
    robust = (
        f"worst case over the estimate and its +-{ROBUST_SD:g} sd draws along the principal "
        f"axes of its covariance "
        f"({', '.join(f'{n}: {k} parameter sets' for n, k in draws.items())})"
        if any(k > 1 for k in draws.values())
        else "at the point estimate only (no intervals were given)"
    )
    return {
        "problem": problem.name,
        "source": rivals.source,
        "rivals": [_rival_entry(m, problem) for m in rivals.models],
        "favoured": rivals.favoured.name,
        "unidentified": list(rivals.unidentified),
        "noise": asdict(rivals.noise),
        "costs_min": asdict(costs),
        "budget_min": budget,
        "decision_rule": (
            f"for each rival taken as the truth, the calibration decides for it when every "
            f"other rival's AICc, and the declared model's, exceeds its own by "
            f"{AICC_MARGIN:g}; the probability is estimated from {REPLICATES} noisy "
            f"replicates (linearised refits); an experiment decides when that probability "
            f"is at least {DECIDE_PROBABILITY:g} for every rival"
        ),
        "robustness": robust,
        "candidates": len(assessments),
        "answer": {k: _entry(chosen.get(k), rivals) for k in (*ANSWERS, "last")},
        "notes": list(rivals.notes),
    }


def _rival_entry(model, problem) -> dict:
    """A rival's free parameters, their values and standard deviations."""
    layout = model.layout(problem)
    parameters = zip(layout.names, model.values, model.sd, layout.free, strict=True)
    return {
        "model": model.name,
        "parameters": {n: {"value": v, "sd": s} for n, v, s, free in parameters if free},
    }


def table(assessments, rivals) -> pd.DataFrame:
    """One row per candidate, ranked by the chance of deciding, then the cost."""
    rows = []
    for a in assessments:
        row = {
            "kind": a.experiment.kind,
            "experiment": a.experiment.describe(),
            "cost_min": round(a.cost, 2),
            "p_decides": a.probability,
            **{f"p_decides_if_{n}": p for n, p in a.by_truth.items()},
            "closest_truth": a.closest[0],
            "closest_rival": a.closest[1],
            "expected_delta_aicc": a.closest[2],
            "d_criterion": a.precision.d_criterion if a.precision else math.nan,
        }
        if a.precision is not None:
            for prefix, precision in (("ci95", a.at_estimate), ("ci95_worst", a.precision)):
                for n, w in _widths(precision).items():
                    row[f"{prefix}_{n}"] = math.nan if w is None else w
        row["notes"] = "; ".join(dict.fromkeys(a.notes))
        rows.append(row)
    frame = pd.DataFrame(rows).sort_values(["p_decides", "cost_min"], ascending=[False, True],
                                           kind="stable")  # fmt: skip
    frame.insert(0, "rank", range(1, len(frame) + 1))
    return frame


def print_answer(summary: dict) -> None:
    """The answer on stdout."""
    print(f"  {summary['candidates']} candidate experiments; {summary['robustness']}")
    for key, (label, _) in ANSWERS.items():
        entry = summary["answer"][key]
        if key == "identifies" and not summary["unidentified"]:
            continue
        if entry is None:
            print(f"  {label}: none of the candidates")
            continue
        print(f"  {label}: {entry['experiment']}")
        print(f"      {entry['cost_min']:.0f} min; P(decides) {entry['probability_decides']:.2f} "
              f"(worst rival as truth)")  # fmt: skip
        widths = entry.get("worst_case_half_widths") or {}
        if widths:
            text = ", ".join(f"{n} +- {w:.3g}" if w is not None else f"{n} not identified"
                             for n, w in widths.items())  # fmt: skip
            print(f"      expected 95 % half-widths of {summary['favoured']} (worst case): {text}")
    for note in summary["notes"]:
        print(f"  note: {note}")
    last = summary["answer"]["last"]
    if last is not None:
        print(f"  ranked last: {last['experiment']} (P(decides) {last['probability_decides']:.2f})")


def write(out, argv, problem, rivals, assessments, chosen, summary) -> None:
    """Every file of the plan, the record templates last."""
    from tmpopt.calibration.planning import DECIDE_PROBABILITY
    from tmpopt.report.plan_plot import plot_plan
    from tmpopt.runtime import files

    files.write_csv(out / "plan.csv", table(assessments, rivals))
    for key, (_, name) in ANSWERS.items():
        if summary["answer"][key] is not None:
            summary["answer"][key]["record"] = name
    files.write_json(out / "plan.json", summary)

    def d(a):
        return a.precision.d_criterion if a.precision else math.nan

    points = [(a.experiment.kind, a.cost, a.probability, d(a)) for a in assessments]
    named = {
        label: (a.cost, a.probability, d(a))
        for key, (label, _) in ANSWERS.items() if (a := chosen.get(key)) is not None
    }  # fmt: skip
    budget = summary["budget_min"]
    files.write_figure(out / "plan.png", plot_plan(points, named, DECIDE_PROBABILITY, budget))
    for key, (_, name) in ANSWERS.items():
        if (a := chosen.get(key)) is not None:
            files.write_csv(out / name, a.experiment.record())
    files.write_json(out / "run.json", files.run_record(argv, problem, source=rivals.source))
