"""The thesis-reproduction report: the thesis's printed numbers beside tmpopt's.

Each row evaluates one quantity of the design document with tmpopt's model,
under both main-fold factors (1.0 as printed in Eq. 2.1; 0.4 as in the code of
Appendix A). Nothing is tuned: where the numbers differ, the report shows it.
The thesis values below are copied from the tables named in each row.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from tmpopt.errors import SolveError
from tmpopt.model import forcelaw
from tmpopt.model import geometry as geo
from tmpopt.model.damping import equivalent_damping
from tmpopt.model.problem import Problem, load_problem
from tmpopt.numerics.forcecurve import force_curve
from tmpopt.numerics.simulate import simulate
from tmpopt.runtime.progress import silent

#: Compression of the bellow in the experiments of Chapter 3 [m].
EXPERIMENT_DISPLACEMENT_M = 0.110
MAIN_FOLD_FACTORS = (1.0, 0.4)


@dataclass(frozen=True)
class Case:
    """One reproduced quantity: where it is printed, its value, and how tmpopt gets it."""

    source: str
    case: str
    quantity: str
    unit: str
    thesis: float
    compute: Callable[[float], float]
    note: str = ""


def _variant(base: Problem, mff: float, **updates) -> Problem:
    return base.with_updates({"crease.main_fold_factor": mff, **updates})


def _jump(base: Problem, quantity: str, scale: float = 1.0, **updates):
    def compute(mff: float) -> float:
        return getattr(simulate(_variant(base, mff, **updates)), quantity) * scale

    return compute


def _curve(base: Problem, quantity: str, **updates):
    def compute(mff: float) -> float:
        return getattr(force_curve(_variant(base, mff, **updates)), quantity)

    return compute


def _damping_from_efficiency(base: Problem, efficiency: float):
    def compute(mff: float) -> float:
        problem = _variant(base, mff, compression={"displacement_m": EXPERIMENT_DISPLACEMENT_M})
        m1, m2 = problem.masses()
        curve = force_curve(problem)
        return equivalent_damping(
            m1, m2, curve.linear_stiffness_N_m, efficiency=efficiency
        ).damping_Ns_m

    return compute


def _figure_2_2_lengths():
    g = forcelaw.Geometry(N=8, c=0.03, d=0.03, l=0.03, m=0.03, alpha=math.radians(40))
    main, sub = forcelaw.crease_lengths(g)
    return float(main) * 1e3, float(sub) * 1e3


def build_cases(problems_dir: str | Path) -> list[Case]:
    """All reproduced quantities, using the shipped problem files as the base designs."""
    problems_dir = Path(problems_dir)
    optimum = load_problem(problems_dir / "thesis_optimum.yaml")
    nonlinear = load_problem(problems_dir / "nonlinear_jumper.yaml")
    linear = load_problem(problems_dir / "linear_jumper.yaml")
    main_len, sub_len = _figure_2_2_lengths()
    at_110 = {"compression": {"displacement_m": EXPERIMENT_DISPLACEMENT_M}}
    table_2_3_masses = {"jumper.attached_mass_kg": [0.02, 0.02], "jumper.sheet.mass_share": 0.0}
    cases = [
        Case(
            "Figure 2.2",
            "c=d=l=m=30 mm, alpha=40 deg",
            "main-fold crease length",
            "mm",
            90.0,
            lambda mff: main_len,
        ),
        Case(
            "Figure 2.2",
            "c=d=l=m=30 mm, alpha=40 deg",
            "sub-fold crease length",
            "mm",
            46.6,
            lambda mff: sub_len,
        ),
    ]
    for label, updates, note in (
        ("Appendix C masses, FR 0.75", {}, ""),
        ("Table 2.3 masses (0.02 kg, no sheet), FR 0.75", table_2_3_masses, ""),
    ):
        cases += [
            Case(
                "Table 2.4",
                f"NSGA-II optimum N=10; {label}",
                "air-time",
                "s",
                0.519,
                _jump(optimum, "airtime_s", **updates),
                note,
            ),
            Case(
                "Table 2.4",
                f"NSGA-II optimum N=10; {label}",
                "clearance",
                "mm",
                359.7,
                _jump(optimum, "clearance_m", 1e3, **updates),
                note,
            ),
        ]
    for table_nc, table_c, base, name, C in (
        ("Table 3.9", "Table 3.11", nonlinear, "nonlinear N=8", 0.0657),
        ("Table 3.10", "Table 3.12", linear, "linear N=8", 0.0907),
    ):
        thesis = {
            "nonlinear N=8": ((0.531, 359.9), (0.495, 314.8)),
            "linear N=8": ((0.518, 366.8), (0.484, 293.7)),
        }[name]
        for compression_label, compression in (("FR 0.75", {}), ("u = 0.110 m", at_110)):
            for table, damping, (airtime, clearance) in (
                (table_nc, 0.0, thesis[0]),
                (table_c, C, thesis[1]),
            ):
                updates = {**compression, "jumper.damping_Ns_m": damping}
                case = f"{name}; {compression_label}; C = {damping:g} N s/m"
                cases += [
                    Case(
                        table, case, "air-time", "s", airtime, _jump(base, "airtime_s", **updates)
                    ),
                    Case(
                        table,
                        case,
                        "clearance",
                        "mm",
                        clearance,
                        _jump(base, "clearance_m", 1e3, **updates),
                    ),
                ]
    for base, name, ratio, energy in (
        (nonlinear, "nonlinear N=8", 1.12, 3.63e-4),
        (linear, "linear N=8", 1.02, 3.34e-4),
    ):
        cases += [
            Case(
                "Table 3.5",
                f"{name}; u = 0.110 m",
                "energy ratio to ideal linear spring",
                "-",
                ratio,
                _curve(base, "energy_ratio_to_ideal", **at_110),
                "thesis value is experimental",
            ),
            Case(
                "Table 3.5",
                f"{name}; u = 0.110 m",
                "stored energy",
                "J",
                energy,
                _curve(base, "stored_energy_J", **at_110),
                "thesis prints 'Nm' and an experimental value; it differs by ~1000x",
            ),
        ]
    cases += [
        Case(
            "Figure 3.7 / DESIGN.md",
            "nonlinear N=8",
            "force at u = 0.110 m",
            "N",
            math.nan,
            _curve(nonlinear, "final_force_N", **at_110),
            "no printed value",
        ),
        Case(
            "Figure 3.7 / DESIGN.md",
            "linear N=8",
            "force at u = 0.110 m",
            "N",
            math.nan,
            _curve(linear, "final_force_N", **at_110),
            "no printed value",
        ),
        Case(
            "Eq. 3.6-3.8, Table 3.3",
            "nonlinear N=8; eta = 0.878 (PALEO, 110 mm)",
            "equivalent damping C",
            "N s/m",
            0.0657,
            _damping_from_efficiency(nonlinear, 0.878),
            "k = F(0.110 m) / 0.110 m",
        ),
        Case(
            "Eq. 3.6-3.8, Table 3.3",
            "linear N=8; eta = 0.878 (PALEO, 110 mm)",
            "equivalent damping C",
            "N s/m",
            0.0907,
            _damping_from_efficiency(linear, 0.878),
            "the thesis gives no efficiency for the linear TMP; 0.878 is the nonlinear one",
        ),
        Case(
            "Section 3.2",
            "nonlinear N=8",
            "PET sheet weight",
            "N",
            0.17,
            lambda mff: float(geo.sheet_mass(nonlinear.geometry(), 0.000127, 1383.9952)) * 9.81,
            "Appendix C sheet mass",
        ),
        Case(
            "Section 3.2",
            "linear N=8",
            "PET sheet weight",
            "N",
            0.12,
            lambda mff: float(geo.sheet_mass(linear.geometry(), 0.000127, 1383.9952)) * 9.81,
            "Appendix C sheet mass",
        ),
    ]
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
    cases = build_cases(problems_dir)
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
                value = case.compute(mff)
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
