"""Is ``tmpopt solve`` ever beaten by a random search or by NSGA-II? (issue 21)

Run from the repository root:

    python benchmarks/bench_design_global.py              # every problem (~10 min here)
    python benchmarks/bench_design_global.py --problems heavy_airtime --random 300

For every problem file in ``benchmarks/design_problems/`` (and the thesis's
``problems/thesis_optimum.yaml``):

* ``tmpopt solve`` as a user runs it (a fresh process, the whole command timed), and
  ``tmpopt solve --quick`` (the one-branch search);
* a random search: ``--random`` designs (default 1000) drawn uniformly (seeded NumPy, N
  uniform over its range) among those meeting the bounds and Eq. 2.13/2.14, each simulated
  at the problem's own (verification) tolerance;
* NSGA-II (pymoo; population 100, 2500 evaluations, seed 0), its best design re-simulated
  at the verification tolerance;
* a local check of the selected optimum: each continuous variable moved by 0.3 % of its
  range both ways (within the bounds and Eq. 2.13/2.14), simulated.

Every simulator-based method counts a design only if its jump completes within the
extension limit (``solver.max_fold_state`` on the simulated peak fold state) that the
design NLP enforces: :func:`tmpopt.design.search.samples.within_extension_limit` says why.

Prints a table and writes results/benchmarks/design_global.csv: per problem, each method's
best value, N and wall time, the margins, the local check and the stages of the solve.
Targets: solve >= max(random, NSGA-II) - 1e-4 s (or 0.1 mm); no 0.3 % perturbation better
by more than 2e-4 s (0.2 mm). Nothing here is a test.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

import tmpopt
from tmpopt.design.nsga2 import run_nsga2
from tmpopt.design.search.samples import perturbations, within_extension_limit
from tmpopt.model.design import Design, bounds_arrays
from tmpopt.numerics.simulate import simulate_design
from tmpopt.runtime import files

ROOT = Path(__file__).resolve().parents[1]
PROBLEMS = sorted((ROOT / "benchmarks" / "design_problems").glob("*.yaml"))
THESIS = ROOT / "problems" / "thesis_optimum.yaml"
OUTPUT = ROOT / "results" / "benchmarks" / "design_global.csv"
#: The issue's tolerances: ties within these are ties [s or m].
TIE = {"airtime": 1e-4, "clearance": 1e-4}
LOCAL_LIMIT = {"airtime": 2e-4, "clearance": 2e-4}


def value_of(result, objective: str) -> float:
    return result.airtime_s if objective == "airtime" else result.clearance_m


def feasible_value(problem, N: int, design: Design, objective: str) -> float:
    """The verified objective of a design, or NaN when its jump does not count."""
    result = simulate_design(problem, N, design)
    if not result.success or not within_extension_limit(problem, result):
        return float("nan")
    return value_of(result, objective)


def run_solve(path: Path, quick: bool, out: Path) -> dict:
    command = [sys.executable, "-m", "tmpopt", "solve", str(path), "--out", str(out)]
    began = time.perf_counter()
    done = subprocess.run(command + (["--quick"] if quick else []), capture_output=True,
                          text=True, cwd=ROOT)  # fmt: skip
    wall = time.perf_counter() - began
    if done.returncode:
        return {"wall_s": wall, "error": done.stderr.strip().splitlines()[-1]}
    table = pd.read_csv(out / "design.csv")
    row = table[table.selected].iloc[0]
    record = json.loads((out / "run.json").read_text())
    return {
        "wall_s": wall,
        "N": int(row.N),
        "design": Design.from_values(row),
        "origin": row.origin,
        "stages": record.get("stage_times_s", {}),
        "certificate": record.get("certificate") or {},
        "solves": len(table),
    }


def random_search(problem, objective: str, count: int, seed: int):
    """The best of ``count`` feasible uniform random designs (each simulated)."""
    rng = np.random.default_rng(seed)
    lower, upper = bounds_arrays(problem)
    n_low, n_high = problem.design.N
    best, simulated, began = (float("-inf"), None, None), 0, time.perf_counter()
    while simulated < count:
        design = Design.from_values(rng.uniform(lower, upper))
        if design.violations():
            continue
        N = int(rng.integers(n_low, n_high + 1))
        simulated += 1
        value = feasible_value(problem, N, design, objective)
        if value == value and value > best[0]:
            best = (value, N, design)
    return best, time.perf_counter() - began


def nsga2_search(problem, objective: str):
    began = time.perf_counter()
    result = run_nsga2(problem, population=100, evaluations=2500, seed=0, workers=1)
    best = result.best(objective)
    if best is None:
        return (float("nan"), None, None), time.perf_counter() - began
    return (feasible_value(problem, best.N, best.design, objective), best.N, best.design), (
        time.perf_counter() - began
    )


def local_gain(problem, N: int, design: Design, value: float, objective: str) -> float:
    gains = [
        feasible_value(problem, N, d, objective) - value
        for d in perturbations(problem, design, 0.003)
    ]
    gains = [g for g in gains if g == g]
    return max(gains) if gains else float("nan")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--problems", default="", help="comma-separated names (default all)")
    parser.add_argument("--random", type=int, default=1000, help="random designs per problem")
    parser.add_argument("--output", type=Path, default=OUTPUT)
    args = parser.parse_args()
    paths = [*PROBLEMS, THESIS]
    if args.problems:
        paths = [p for p in paths if p.stem in args.problems.split(",")]
    rows = []
    header = (
        f"{'problem':<26}{'obj':<10}{'solve':>10}{'quick':>10}{'random':>10}{'NSGA-II':>10}"
        f"{'margin':>10}{'local':>10}{'solve s':>9}{'quick s':>9}{'rand s':>8}{'nsga s':>8}"
    )
    print(header)
    for path in paths:
        problem = tmpopt.load_problem(path)
        objective = problem.objective
        scale = 1.0 if objective == "airtime" else 1e3
        with tempfile.TemporaryDirectory() as folder:
            solve = run_solve(path, False, Path(folder) / "solve")
            quick = run_solve(path, True, Path(folder) / "quick")
        (r_value, r_N, r_design), r_wall = random_search(problem, objective, args.random, 0)
        (n_value, n_N, n_design), n_wall = nsga2_search(problem, objective)
        row = {"problem": problem.name, "objective": objective,
               "unit": "s" if objective == "airtime" else "m"}  # fmt: skip
        for label, run in (("solve", solve), ("quick", quick)):
            if "error" in run:
                row[f"{label}_error"] = run["error"]
                row[f"{label}_value"] = float("nan")
            else:
                row[f"{label}_value"] = feasible_value(problem, run["N"], run["design"], objective)
                row[f"{label}_N"] = run["N"]
                row[f"{label}_origin"] = run["origin"]
            row[f"{label}_wall_s"] = round(run["wall_s"], 2)
        row.update(
            random_value=r_value, random_N=r_N, random_designs=args.random,
            random_wall_s=round(r_wall, 2), nsga2_value=n_value, nsga2_N=n_N,
            nsga2_wall_s=round(n_wall, 2),
        )  # fmt: skip
        rival = np.nanmax([r_value, n_value])
        row["margin_vs_best_other"] = row["solve_value"] - rival
        row["solve_at_least_as_good"] = bool(row["margin_vs_best_other"] >= -TIE[objective])
        if "error" not in solve:
            gain = local_gain(problem, solve["N"], solve["design"], row["solve_value"], objective)
            row["local_gain"] = gain
            row["locally_optimal"] = bool(not gain > LOCAL_LIMIT[objective])
            row.update({f"stage_{k}_s": round(v, 3) for k, v in solve["stages"].items()})
            certificate = solve["certificate"]
            row["certificate_margin"] = certificate.get("margin")
            row["certificate_replaced"] = certificate.get("replaced", "")
            row["solve_rows"] = solve["solves"]
        rows.append(row)
        print(
            f"{problem.name:<26}{objective:<10}{row['solve_value'] * scale:>10.5f}"
            f"{row['quick_value'] * scale:>10.5f}{r_value * scale:>10.5f}{n_value * scale:>10.5f}"
            f"{row['margin_vs_best_other'] * scale:>10.2e}"
            f"{row.get('local_gain', np.nan) * scale:>10.1e}"
            f"{row['solve_wall_s']:>9.1f}{row['quick_wall_s']:>9.1f}{r_wall:>8.1f}{n_wall:>8.1f}",
            flush=True,
        )
        files.write_csv(args.output, pd.DataFrame(rows))
    frame = pd.DataFrame(rows)
    print(
        f"solve at least as good as random search and NSGA-II (within 1e-4 s / 0.1 mm): "
        f"{int(frame.solve_at_least_as_good.sum())} of {len(frame)}; locally optimal: "
        f"{int(frame.get('locally_optimal', pd.Series(dtype=bool)).sum())} of {len(frame)}"
    )
    print(f"wrote {args.output}")


if __name__ == "__main__":
    main()
