"""The thesis-reproduction report: the thesis's printed numbers beside tmpopt's.

Each row evaluates one quantity of the design document with tmpopt's model,
under both main-fold factors (1.0 as printed in Eq. 2.1; 0.4 as in the code of
Appendix A). Nothing is tuned: where the numbers differ, the report shows it.
The cases, with the thesis values copied from the tables they name, are data:
``reproduction_cases.yaml`` beside this module.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import pandas as pd
import yaml

from tmpopt.errors import SolveError
from tmpopt.model import forcelaw
from tmpopt.model import geometry as geo
from tmpopt.model.damping import equivalent_damping
from tmpopt.model.problem import Problem, load_problem
from tmpopt.numerics.forcecurve import force_curve
from tmpopt.numerics.simulate import simulate
from tmpopt.runtime.progress import silent

#: The cases, one per reproduced quantity (data, not code).
CASES_FILE = Path(__file__).with_name("reproduction_cases.yaml")
MAIN_FOLD_FACTORS = (1.0, 0.4)


@dataclass(frozen=True)
class Case:
    """One reproduced quantity: where it is printed, its value, and how tmpopt gets it.

    ``spec`` holds the evaluator's name (``evaluate``) and its arguments, as written in
    :data:`CASES_FILE`.
    """

    source: str
    case: str
    quantity: str
    unit: str
    thesis: float
    spec: dict
    note: str = ""

    def compute(self, problems_dir: Path, main_fold_factor: float) -> float:
        """tmpopt's value under one main-fold factor."""
        problem = load_problem(Path(problems_dir) / self.spec["problem"]).with_updates(
            {"crease.main_fold_factor": main_fold_factor, **self.spec.get("updates", {})}
        )
        return EVALUATORS[self.spec["evaluate"]](problem, self.spec)


def _jump(problem: Problem, spec: dict) -> float:
    return getattr(simulate(problem), spec["result"]) * spec.get("scale", 1.0)


def _force_curve(problem: Problem, spec: dict) -> float:
    return getattr(force_curve(problem), spec["result"])


def _equivalent_damping(problem: Problem, spec: dict) -> float:
    m1, m2 = problem.masses()
    stiffness = force_curve(problem).linear_stiffness_N_m
    return equivalent_damping(m1, m2, stiffness, efficiency=spec["efficiency"]).damping_Ns_m


def _crease_length(problem: Problem, spec: dict) -> float:
    main, sub = forcelaw.crease_lengths(problem.geometry())
    return float(main if spec["fold"] == "main" else sub) * 1e3


def _sheet_weight(problem: Problem, spec: dict) -> float:
    # Appendix C's sheet mass with its own thickness and density, whatever the problem says.
    return float(geo.sheet_mass(problem.geometry(), 0.000127, 1383.9952)) * 9.81


#: How a case is computed, by the ``evaluate`` name of the cases file.
EVALUATORS = {
    "jump": _jump,
    "force_curve": _force_curve,
    "equivalent_damping": _equivalent_damping,
    "crease_length": _crease_length,
    "sheet_weight": _sheet_weight,
}


def load_cases(path: str | Path = CASES_FILE) -> list[Case]:
    """The reproduced quantities of a cases file (default: the shipped one)."""
    raw = yaml.safe_load(Path(path).read_text(encoding="utf-8"))["cases"]
    cases = []
    for entry in raw:
        entry = dict(entry)
        fields = {k: entry.pop(k) for k in ("source", "case", "quantity", "unit")}
        thesis = entry.pop("thesis")
        note = entry.pop("note", "")
        cases.append(
            Case(
                **fields,
                thesis=math.nan if thesis is None else float(thesis),
                spec=entry,
                note=note,
            )
        )
    return cases


def reproduction_table(problems_dir: str | Path = "problems", progress=None) -> pd.DataFrame:
    """Evaluate every case under both main-fold factors.

    Parameters
    ----------
    problems_dir : str or Path
        Folder with the shipped problem files.
    progress : tmpopt.runtime.progress.ProgressFactory, optional
        Shows the cases as they are evaluated.

    Returns
    -------
    pandas.DataFrame
        Columns source, case, quantity, unit, thesis, tmpopt_mff_1.0,
        tmpopt_mff_0.4, rel_diff_mff_1.0, rel_diff_mff_0.4, note.
    """
    cases = load_cases()
    rows = []
    bar = (progress or silent)("cases", len(cases))
    for case in cases:
        bar.update()
        row = {
            "source": case.source,
            "case": case.case,
            "quantity": case.quantity,
            "unit": case.unit,
            "thesis": case.thesis,
        }
        notes = [case.note] if case.note else []
        for mff in MAIN_FOLD_FACTORS:
            try:
                value = case.compute(problems_dir, mff)
            except SolveError as exc:
                # A design that leaves the model's domain is a finding, not a crash.
                value = math.nan
                notes.append(f"factor {mff:g}: {exc}")
            row[f"tmpopt_mff_{mff:.1f}"] = value
            row[f"rel_diff_mff_{mff:.1f}"] = (
                (value - case.thesis) / case.thesis if case.thesis == case.thesis else math.nan
            )
        row["note"] = "; ".join(notes)
        rows.append(row)
    bar.close()
    return pd.DataFrame(rows)


def markdown_table(frame: pd.DataFrame) -> str:
    """The reproduction table as Markdown, for the README."""
    header = "| source | case | quantity | thesis | tmpopt (factor 1.0) | tmpopt (factor 0.4) |"
    lines = [header, "|---|---|---|---|---|---|"]
    for _, r in frame.iterrows():

        def fmt(value, rel=None):
            if value != value:
                return "-"
            text = f"{value:.4g}"
            if rel is not None and rel == rel:
                text += f" ({rel:+.1%})"
            return text

        lines.append(
            f"| {r['source']} | {r['case']} | {r['quantity']} [{r['unit']}] | {fmt(r['thesis'])} | "
            f"{fmt(r['tmpopt_mff_1.0'], r['rel_diff_mff_1.0'])} | "
            f"{fmt(r['tmpopt_mff_0.4'], r['rel_diff_mff_0.4'])} |"
        )
    return "\n".join(lines)
