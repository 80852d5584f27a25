"""Benchmark of the epsilon-constraint front against NSGA-II (issue: Pareto fronts).

Run from the repository root:

    python benchmarks/bench_pareto.py

Measures, on problems/thesis_optimum.yaml (N = 6..10, Table 2.2 bounds):

* the whole ``tmpopt pareto`` command (21 points, default seeding) in wall time,
  and whether every front point verified;
* that a second run with the same seed writes a byte-identical front.csv;
* the hypervolume of that front against NSGA-II's after 2500 evaluations
  (population 100, the thesis's budget), both fronts re-simulated at the reference
  tolerance and measured from one reference point, and the time ratio.

Prints a table and writes results/benchmarks/pareto.csv (section, name, value, unit).
Timings are wall-clock on this machine; nothing here is a test.
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

import tmpopt
from tmpopt.design import epsilon as eps_method
from tmpopt.design.nsga2 import run_nsga2
from tmpopt.design.pareto import _seed_front, hypervolume_reference
from tmpopt.runtime import files
from tmpopt.runtime.parallel import default_workers

ROOT = Path(__file__).resolve().parents[1]
PROBLEM = ROOT / "problems" / "thesis_optimum.yaml"
rows: list[dict] = []


def record(section: str, name: str, value: float, unit: str) -> None:
    rows.append({"section": section, "name": name, "value": value, "unit": unit})
    print(f"  {section:<12} {name:<52} {value:>12.6g} {unit}")


def run_pareto(out: Path) -> float:
    began = time.perf_counter()
    subprocess.run(
        [sys.executable, "-m", "tmpopt", "pareto", str(PROBLEM), "--out", str(out)],
        check=True,
        capture_output=True,
    )
    return time.perf_counter() - began


def main() -> None:
    problem = tmpopt.load_problem(PROBLEM)
    with tempfile.TemporaryDirectory() as tmp:
        first, second = Path(tmp) / "first", Path(tmp) / "second"
        print("whole command: tmpopt pareto problems/thesis_optimum.yaml (21 points, seed 0)")
        wall = run_pareto(first)
        record("command", "wall time, first run", wall, "s")
        record("command", "wall time, second run", run_pareto(second), "s")
        identical = (first / "front.csv").read_bytes() == (second / "front.csv").read_bytes()
        record("command", "front.csv byte-identical between the runs", float(identical), "bool")
        front = pd.read_csv(first / "front.csv")
        sweep = pd.read_csv(first / "sweep.csv")
        summary = pd.read_csv(first / "summary.csv").set_index("front")
    eps_front = front[front.source == "epsilon"]
    record("front", "epsilon front points", len(eps_front), "points")
    record("front", "of them verified by simulation", int(eps_front.verified.sum()), "points")
    for status, count in sweep.status.value_counts().items():
        record("front", f"sweep entries {status}", count, "(N, epsilon)")
    record("front", "air-time end", eps_front.airtime_s.max(), "s")
    record("front", "clearance end", eps_front.clearance_m.max() * 1e3, "mm")
    record(
        "front",
        "hypervolume vs the 800-evaluation seeding",
        summary.loc["epsilon", "hypervolume_s_m"] / summary.loc["nsga2", "hypervolume_s_m"],
        "x",
    )

    population, evaluations = 100, 2500
    print(f"NSGA-II over the simulator ({evaluations} evaluations, population {population})")
    nsga2 = run_nsga2(
        problem, population=population, evaluations=evaluations, seed=0, workers=default_workers()
    )
    record("nsga2", "wall time", nsga2.wall_time_s, "s")
    seed_front = _seed_front(problem, nsga2)
    seed_values = np.array([[s.airtime_s, s.clearance_m] for s in seed_front]).reshape(-1, 2)
    eps_values = eps_front[["airtime_s", "clearance_m"]].to_numpy()
    reference = hypervolume_reference(eps_values, seed_values)
    hv_eps = eps_method.hypervolume(eps_values, reference)
    hv_nsga = eps_method.hypervolume(seed_values, reference)
    record("compare", "reference point air-time", reference[0], "s")
    record("compare", "reference point clearance", reference[1] * 1e3, "mm")
    record("compare", "NSGA-II front points (verified)", len(seed_front), "points")
    record("compare", "NSGA-II best air-time", seed_values[:, 0].max(), "s")
    record("compare", "NSGA-II best clearance", seed_values[:, 1].max() * 1e3, "mm")
    record("compare", "hypervolume epsilon front", hv_eps, "s m")
    record("compare", "hypervolume NSGA-II front", hv_nsga, "s m")
    record("compare", "hypervolume ratio epsilon / NSGA-II", hv_eps / hv_nsga, "x")
    record("compare", "time ratio NSGA-II / whole pareto command", nsga2.wall_time_s / wall, "x")

    out = ROOT / "results" / "benchmarks" / "pareto.csv"
    files.write_csv(out, pd.DataFrame(rows))
    print(f"wrote {out.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
