"""Benchmark of ``tmpopt pareto`` across seeds, and against NSGA-II (issue: Pareto fronts).

Run from the repository root:

    python benchmarks/bench_pareto.py            # about 10 minutes here
    python benchmarks/bench_pareto.py --quick    # seed 0 at 21 points only

On problems/thesis_optimum.yaml (N = 6..10, Table 2.2 bounds) it runs the whole command,
in a fresh process, for seeds 0-4 at ``--points 11`` and for seed 0 at ``--points 21``,
and records per run: the distinct verified epsilon points (apart by more than 1e-6 s or
1e-6 m), the points a design of the same run dominates, the hypervolume against one fixed
reference point (:data:`REFERENCE`, the same for every run, passed as ``--reference``),
the wall time of the whole command and the stage times of run.json. It repeats the
seed-0 21-point run to check that front.csv is byte-identical, and runs NSGA-II with the
thesis's budget (2500 evaluations, population 100) for the hypervolume and time ratio.

Prints a table and writes results/benchmarks/pareto.csv (section, name, value, unit), with
the per-run rows under section ``run:seed<S>/points<K>``. Timings are wall-clock on this
machine; nothing here is a test.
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
from tmpopt.design.front import epsilon as eps_method
from tmpopt.design.front.epsilon import distinct_count
from tmpopt.design.front.trace import seed_front
from tmpopt.design.nsga2 import run_nsga2
from tmpopt.runtime import files
from tmpopt.runtime.parallel import default_workers

ROOT = Path(__file__).resolve().parents[1]
PROBLEM = ROOT / "problems" / "thesis_optimum.yaml"
OUTPUT = ROOT / "results" / "benchmarks" / "pareto.csv"
#: The fixed hypervolume reference point (air-time [s], clearance [m]): below every point
#: of the problem's front (0.6087-0.6278 s, 500.1-513.9 mm in results/thesis_optimum/).
REFERENCE = (0.600, 0.495)
RUNS = [(seed, 11) for seed in range(5)] + [(0, 21)]
rows: list[dict] = []


def record(section: str, name: str, value, unit: str) -> None:
    rows.append({"section": section, "name": name, "value": value, "unit": unit})
    shown = f"{value:>12.6g}" if isinstance(value, (int, float)) else f"{value!s:>12}"
    print(f"  {section:<18} {name:<48} {shown} {unit}")


def run_pareto(out: Path, seed: int, points: int) -> float:
    """The whole command in a fresh process; its wall time [s]."""
    reference = f"{REFERENCE[0]},{REFERENCE[1]}"
    command = [sys.executable, "-m", "tmpopt", "pareto", str(PROBLEM), "--out", str(out),
               "--seed", str(seed), "--points", str(points), "--reference", reference]  # fmt: skip
    began = time.perf_counter()
    subprocess.run(command, check=True, capture_output=True, cwd=ROOT)
    return time.perf_counter() - began


def record_run(section: str, out: Path, wall: float) -> dict:
    front = pd.read_csv(out / "front.csv")
    summary = pd.read_csv(out / "summary.csv").set_index("front")
    run = json.loads((out / "run.json").read_text())
    points = front[(front.source == "epsilon") & front.verified]
    values = points[["airtime_s", "clearance_m"]].to_numpy()
    distinct = distinct_count(values)
    dominated = int(summary.loc["epsilon"].get("dominated_by_own_designs", 0))
    hv = eps_method.hypervolume(values, np.array(REFERENCE))
    record(section, "distinct verified epsilon points", distinct, "points")
    record(section, "points dominated by the run's own designs", dominated, "points")
    record(section, "hypervolume (fixed reference)", hv, "s m")
    record(section, "whole command", wall, "s")
    for stage, seconds in run["stage_times_s"].items():
        record(section, f"stage {stage}", seconds, "s")
    return {"distinct": distinct, "dominated": dominated, "hv": hv, "wall": wall}


def targets(results: dict) -> None:
    best = max(r["hv"] for r in results.values())
    eleven = [r["wall"] for (seed, k), r in results.items() if k == 11]
    for (seed, k), r in results.items():
        print(f"  seed {seed} points {k}: {r['distinct']} of {k} distinct, {r['dominated']} "
              f"dominated, hypervolume {100 * r['hv'] / best:.2f} % of the best, "
              f"{r['wall']:.1f} s")  # fmt: skip
    record("targets", "runs with every requested point", sum(
        r["distinct"] >= k for (_, k), r in results.items()), "runs")  # fmt: skip
    record("targets", "runs reporting a dominated point",
           sum(r["dominated"] > 0 for r in results.values()), "runs")  # fmt: skip
    record("targets", "worst hypervolume / best", min(r["hv"] for r in results.values()) / best,
           "x")  # fmt: skip
    if eleven:
        record("targets", "slowest / fastest run at 11 points", max(eleven) / min(eleven), "x")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="seed 0 at 21 points only")
    args = parser.parse_args()
    runs = [(0, 21)] if args.quick else RUNS
    problem = tmpopt.load_problem(PROBLEM)
    record("reference", "air-time", REFERENCE[0], "s")
    record("reference", "clearance", REFERENCE[1], "m")
    results = {}
    with tempfile.TemporaryDirectory() as tmp:
        for seed, points in runs:
            out = Path(tmp) / f"seed{seed}_points{points}"
            print(f"tmpopt pareto problems/thesis_optimum.yaml --seed {seed} --points {points}")
            wall = run_pareto(out, seed, points)
            results[seed, points] = record_run(f"run:seed{seed}/points{points}", out, wall)
        again = Path(tmp) / "again"
        print("the seed-0 21-point run again")
        record("command", "wall time, second run", run_pareto(again, 0, 21), "s")
        first = (Path(tmp) / "seed0_points21" / "front.csv").read_bytes()
        identical = first == (again / "front.csv").read_bytes()
        record("command", "front.csv byte-identical between the runs", float(identical), "bool")
        front = pd.read_csv(again / "front.csv")
    targets(results)

    population, evaluations = 100, 2500
    print(f"NSGA-II over the simulator ({evaluations} evaluations, population {population})")
    nsga2 = run_nsga2(
        problem, population=population, evaluations=evaluations, seed=0, workers=default_workers()
    )
    record("nsga2", "wall time", nsga2.wall_time_s, "s")
    nsga_front = seed_front(problem, nsga2)
    nsga_values = np.array([[s.airtime_s, s.clearance_m] for s in nsga_front]).reshape(-1, 2)
    eps_values = front[(front.source == "epsilon") & front.verified][
        ["airtime_s", "clearance_m"]
    ].to_numpy()
    hv_eps = eps_method.hypervolume(eps_values, np.array(REFERENCE))
    hv_nsga = eps_method.hypervolume(nsga_values, np.array(REFERENCE))
    record("compare", "NSGA-II front points (verified)", len(nsga_front), "points")
    record("compare", "NSGA-II best air-time", nsga_values[:, 0].max(), "s")
    record("compare", "NSGA-II best clearance", nsga_values[:, 1].max() * 1e3, "mm")
    record("compare", "hypervolume epsilon front (21 points)", hv_eps, "s m")
    record("compare", "hypervolume NSGA-II front", hv_nsga, "s m")
    record("compare", "hypervolume ratio epsilon / NSGA-II", hv_eps / hv_nsga, "x")
    record("compare", "time ratio NSGA-II / whole pareto command",
           nsga2.wall_time_s / results[0, 21]["wall"], "x")  # fmt: skip
    files.write_csv(OUTPUT, pd.DataFrame(rows))
    print(f"wrote {OUTPUT.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
