"""Benchmark of the design NLP against the thesis's NSGA-II approach (issue: Design NLP).

Run from the repository root:

    python benchmarks/bench_solve.py [--quick]

Prints tables and writes results/benchmarks/solve.csv (one row per measurement:
section, name, value, unit). Timings are wall-clock on this machine; nothing here
is a test.

Notes on IPOPT's time per iteration (the ``scaling`` rows; measured at N = 10 from the
thesis start, December 2026; docs/solve.md has the tables):

* The NLP's derivatives are assembled point by point (:mod:`tmpopt.numerics.pointwise`):
  compiled pointwise functions mapped over the collocation points. Before (an SX graph
  differentiated by CasADi below 300 flight intervals, an MX graph with the force law
  mapped above), the functions took 3.8-5.6 ms an iteration at 1x and 174-201 ms at 8x;
  now 2-3 ms and 14-17 ms, linear in the grid.
* IPOPT and MUMPS: MUMPS's QAMD ordering (``mumps_pivot_order`` 6) took 1.8 s a solve at
  8x instead of 3.0-3.5 s with its automatic choice (the symbolic analysis 0.31 s instead
  of 0.75-0.93 s; AMD 3.2 s, AMF 3.4 s, PORD 3.1 s, METIS 3.4 s), and the same iterates at
  1x; but one solve of ``benchmarks/design_problems/wide_clearance.yaml`` then ran for more
  than 8 minutes, inside MUMPS's factorisation when sampled, so the automatic choice
  stays. That choice is QAMD at 1x and METIS at 8x (``mumps_print_level`` 2), whose
  reordering took 0.71-0.85 s of the 8x analysis. Per-interval copies of the variables
  the points share (no Jacobian column over 11 entries) were slower: 2.3x at 1x, 1.7x at
  8x (docs/solve.md).
* ``OMP_NUM_THREADS=1`` / ``OPENBLAS_NUM_THREADS=1`` cut the solve's system time (2.3 s of
  2.8 s at 8x: BLAS threads waiting) but not its wall time; nothing sets them.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

import tmpopt
from tmpopt.design.nsga2 import run_nsga2
from tmpopt.design.search.optimum import solve_design
from tmpopt.design.search.solve import solve_point
from tmpopt.design.search.starts import screened_starts, start_designs
from tmpopt.model.design import Design
from tmpopt.numerics.nlp.jump_nlp import Grid, build_jump_nlp, problem_jump_nlp
from tmpopt.numerics.simulate import simulate_design
from tmpopt.runtime import files

ROOT = Path(__file__).resolve().parents[1]
PROBLEM = ROOT / "problems" / "thesis_optimum.yaml"
rows: list[dict] = []


def record(section: str, name: str, value: float, unit: str) -> None:
    rows.append({"section": section, "name": name, "value": value, "unit": unit})
    print(f"  {section:<14} {name:<46} {value:>12.6g} {unit}")


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--quick", action="store_true", help="small NSGA-II budget, fewer starts")
    args = parser.parse_args()
    problem = tmpopt.load_problem(PROBLEM)
    grid = Grid.from_problem(problem)
    start = Design(0.03, 0.03, 0.03, 0.03, 50.0)  # the middle of the Table 2.2 bounds

    print("build and per-N solve (default grid, start = middle of the bounds)")
    began = time.perf_counter()
    nlp = build_jump_nlp(grid)
    record("build", f"grid {grid.degree}x{grid.intervals_flight}", time.perf_counter() - began, "s")
    problem_jump_nlp(problem, grid)
    best = {}
    for N in range(6, 11):
        times, iterations = [], []
        for _ in range(5):
            point = solve_point(problem, N, "airtime", start)
            times.append(point.solve_time_s)
            iterations.append(point.iterations)
        best[N] = point
        record("solve_per_N", f"N={N} median solve time", statistics.median(times), "s")
        record("solve_per_N", f"N={N} iterations", iterations[0], "-")
        record("solve_per_N", f"N={N} verified", float(point.success), "bool")
        record("solve_per_N", f"N={N} air-time", point.airtime_s, "s")
    del nlp

    print("one solve_point, the whole call (simulated guess, IPOPT, verification), screened starts")
    whole = []
    for N in range(6, 11):
        start_N = screened_starts(problem, N, "airtime", count=1, samples=300)[0]
        solve_point(problem, N, "airtime", start_N)  # warm: the NLP and the steppers exist
        began = time.perf_counter()
        point = solve_point(problem, N, "airtime", start_N)
        whole.append(time.perf_counter() - began)
        record("solve_point", f"N={N} whole call", whole[-1], "s")
        record("solve_point", f"N={N} of it in IPOPT", point.solve_time_s, "s")
    record("solve_point", "median whole call over N = 6..10", statistics.median(whole), "s")

    print("one verification simulation (the simulator's default tolerance, every event)")
    optimum = Design(0.02, 0.036976, 0.04, 0.02, 31.644)
    simulate_design(problem, 10, optimum)
    times = []
    for _ in range(20):
        began = time.perf_counter()
        simulate_design(problem, 10, optimum)
        times.append(time.perf_counter() - began)
    median = statistics.median(times)
    record("verification", "simulate_design at the optimum, median of 20", median, "s")

    print("scaling with the number of flight intervals (N = 10, thesis start)")
    thesis_start = Design(0.0211, 0.0342, 0.0399, 0.0232, 30.0)
    base_time = None
    for factor in (1, 2, 4, 8):
        g = Grid(
            degree=grid.degree,
            intervals_prejump=grid.intervals_prejump * factor,
            intervals_rise=grid.intervals_rise * factor,
            intervals_descent=grid.intervals_descent * factor,
        )
        # A fresh build (the solves below use the process's cached one, built once more).
        began = time.perf_counter()
        build_jump_nlp(g)
        build = time.perf_counter() - began
        nlp = problem_jump_nlp(problem, g)
        times = [solve_point(problem, 10, "airtime", thesis_start, grid=g) for _ in range(3)]
        solve = statistics.median(p.solve_time_s for p in times)
        per_iteration = solve / max(times[0].iterations, 1)
        base_time = base_time or per_iteration
        record("scaling", f"x{factor} ({g.intervals_flight} intervals) build", build, "s")
        record("scaling", f"x{factor} solve time", solve, "s")
        record("scaling", f"x{factor} iterations", times[0].iterations, "-")
        record("scaling", f"x{factor} time per iteration / x1", per_iteration / base_time, "-")
        # Where an iteration goes: CasADi's own timing of the NLP's functions in the last
        # solve, and the rest of the IPOPT call (IPOPT itself, mostly MUMPS).
        stats, last = nlp.solver.stats(), times[-1]
        iterations = max(stats["iter_count"], 1)
        functions = sum(v for k, v in stats.items() if k.startswith("t_wall_nlp"))
        hessian = stats.get("t_wall_nlp_hess_l", 0.0) + stats.get("t_wall_nlp_jac_g", 0.0)
        record("scaling", f"x{factor} NLP functions per iteration", functions / iterations, "s")
        record("scaling", f"x{factor} of it Hessian and Jacobian", hessian / iterations, "s")
        record(
            "scaling",
            f"x{factor} IPOPT and MUMPS per iteration",
            (last.solve_time_s - functions) / iterations,
            "s",
        )
        record(
            "scaling",
            f"x{factor} air-time error vs simulator",
            abs(times[0].nlp_airtime_s - times[0].airtime_s),
            "s",
        )

    print("whole command: tmpopt solve problems/thesis_optimum.yaml (starts 1 and 3, then cold)")
    # The warm runs use the user's compiled cache (filled by the runs above); the cold run
    # an empty one, as a first run on a new machine (it compiles the NLP's pointwise
    # functions and the simulator's steps).
    for starts, label in ((1, "solve --starts 1"), (3, "solve --starts 3"), (3, "solve cold")):
        out = Path(tempfile.mkdtemp(prefix="tmpopt_bench_"))
        env = dict(os.environ)
        if label == "solve cold":
            env["TMPOPT_CACHE_DIR"] = tempfile.mkdtemp(prefix="tmpopt_cold_cache_")
        began = time.perf_counter()
        subprocess.run(
            [sys.executable, "-m", "tmpopt", "solve", str(PROBLEM), "--starts", str(starts),
             "--out", str(out)],
            check=True, capture_output=True, env=env,
        )  # fmt: skip
        record("command", f"{label} wall time", time.perf_counter() - began, "s")
        run = json.loads((out / "run.json").read_text())
        stages = run.get("stage_times_s", {})
        for stage, seconds in stages.items():
            record("command", f"{label} stage {stage}", seconds, "s")
        # The screen's jumps (the certificate counts every simulated design) per second of
        # the stage, which overlaps the build on the other core.
        jumps = run.get("certificate", {}).get("simulated_designs")
        if jumps and stages.get("screen"):
            record("command", f"{label} screen jumps/s", jumps / stages["screen"], "jumps/s")
        frame = pd.read_csv(out / "design.csv")
        best_airtime = frame.loc[frame["selected"], "airtime_s"].iloc[0]
        record("command", f"{label} best air-time", best_airtime, "s")

    print("in-process solve_design (no interpreter start-up, solver already built)")
    for starts in (1, 3):
        result = solve_design(problem, starts=starts)
        record("in_process", f"solve_design starts={starts} wall time", result.wall_time_s, "s")
        record(
            "in_process",
            f"solve_design starts={starts} best air-time",
            result.selected.airtime_s,
            "s",
        )

    print("robustness: 50 random feasible start designs (N = 8)")
    designs = start_designs(problem, 51, seed=11)[1:]
    points = [solve_point(problem, 8, "airtime", d, start_index=i) for i, d in enumerate(designs)]
    record("robustness", "starts", len(points), "-")
    record("robustness", "converged and verified", sum(p.success for p in points), "-")
    record("robustness", "fraction verified", np.mean([p.success for p in points]), "-")
    record("robustness", "best air-time", max(p.airtime_s for p in points if p.success), "s")

    print("thesis design under the same model")
    record("reference", "Table 2.4 design air-time", tmpopt.simulate(problem).airtime_s, "s")

    evaluations = 300 if args.quick else 2500
    population = 40 if args.quick else 100
    print(f"NSGA-II over the simulator ({evaluations} evaluations, population {population})")
    nsga = run_nsga2(problem, population=population, evaluations=evaluations, seed=0)
    nsga_best = nsga.best("airtime")
    record("nsga2", "wall time", nsga.wall_time_s, "s")
    record("nsga2", "best air-time", nsga_best.airtime_s, "s")
    record("nsga2", "best N", nsga_best.N, "-")
    # The collocation's time to an optimum at least as good as NSGA-II's best.
    collocation_best = max(p.airtime_s for p in best.values() if p.success)

    def measured(name):
        return [r for r in rows if r["name"] == name][0]["value"]

    record("headline", "collocation best air-time (5 N, middle start)", collocation_best, "s")
    for name in (
        "solve --starts 1 wall time",
        "solve --starts 3 wall time",
        "solve cold wall time",
        "solve_design starts=1 wall time",
    ):
        record("headline", f"NSGA-II time / {name}", nsga.wall_time_s / measured(name), "x")

    out = ROOT / "results" / "benchmarks" / "solve.csv"
    files.write_csv(out, pd.DataFrame(rows))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
