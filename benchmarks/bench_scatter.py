"""Benchmark of ``tmpopt scatter`` (issue 44): its time on a batch, and the coverage of its
intervals over seeded batches of a known population.

Run from the repository root:

    python benchmarks/bench_scatter.py [--batches 20] [--jumpers 8]

Each batch is written by ``tests/independent/builds.py`` (the independent bench's tester
logs, SciPy's LSODA on the Appendix A force law): ``--jumpers`` bellows of the nonlinear
jumper's design, each with its crease stiffness kM and kS scaled by 1 + 0.10 z and its
resting fold angle shifted by 2 z deg (z standard normal, one seed per batch), an untared
load cell and 0.01 N of noise. Every batch is calibrated by the whole command in a fresh
process (``python -m tmpopt scatter problems/nonlinear_jumper.yaml ...``), and the table
counts, per parameter, how often the 95 % interval of the between-jumper sd holds the
population's (the truth, 0.10, 0.10 and 2 deg) and how often the sd is told apart from
zero.

With ``--end-to-end`` it also closes the loop once, on the docs' batch
(``problems/data/builds/``): ``tmpopt scatter --write-problem`` writes the measured
``scatter:``, ``tmpopt solve NEW.yaml --robust`` designs for it (about 3 minutes), and the
robust design and the nominal optimum are then checked on 2000 fresh jumpers drawn from the
*true* population (kM and kS 10 %, rest angle 2 deg; a seed neither command used), the same
jumpers for both, with a paired bootstrap of the difference of their 10 % quantiles.

Prints the table and writes results/benchmarks/scatter.csv (section, name, value, unit).
Nothing here is a test.
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from tests.independent.bench import NONLINEAR  # noqa: E402
from tests.independent.builds import Population, batch_of_builds  # noqa: E402
from tmpopt.runtime import files  # noqa: E402

TRUTH = {"kM_scale": 0.10, "kS_scale": 0.10, "delta_theta_M0": math.radians(2.0)}
rows: list[dict] = []


def record(section: str, name: str, value, unit: str) -> None:
    rows.append({"section": section, "name": name, "value": value, "unit": unit})
    print(f"  {section:<14} {name:<40} {value!s:>12} {unit}")


def one_batch(folder: Path, seed: int, jumpers: int) -> tuple[float, dict]:
    batch_of_builds(NONLINEAR, folder / "files", jumpers, Population(), seed=seed,
                    force_offset_N=0.02)  # fmt: skip
    began = time.perf_counter()
    done = subprocess.run(
        [sys.executable, "-m", "tmpopt", "scatter", "problems/nonlinear_jumper.yaml",
         *sorted(map(str, (folder / "files").glob("*.csv"))), "--out", str(folder / "out")],
        capture_output=True, text=True, cwd=ROOT,
    )  # fmt: skip
    elapsed = time.perf_counter() - began
    if done.returncode:
        raise SystemExit(f"seed {seed}: {done.stderr}")
    return elapsed, json.loads((folder / "out" / "scatter.json").read_text())


def tmpopt(*arguments: str) -> None:
    done = subprocess.run([sys.executable, "-m", "tmpopt", *arguments], capture_output=True,
                          text=True, cwd=ROOT)  # fmt: skip
    if done.returncode:
        raise SystemExit(f"tmpopt {' '.join(arguments)}: {done.stderr}")


def end_to_end(folder: Path) -> None:
    """Measured scatter -> robust design -> checked on the true population."""
    import tmpopt as api
    from tmpopt.design.robust.scatter import monte_carlo, paired_quantile_difference
    from tmpopt.model.design import Design

    builds = sorted(map(str, (ROOT / "problems" / "data" / "builds").glob("jumper_0*")))
    new = folder / "measured.yaml"
    began = time.perf_counter()
    tmpopt("scatter", "problems/nonlinear_jumper.yaml", *builds, "--out", str(folder / "s"),
           "--write-problem", str(new))  # fmt: skip
    tmpopt("solve", str(new), "--robust", "--out", str(folder / "robust"))
    record("end_to_end", "scatter + solve --robust", round(time.perf_counter() - began), "s")
    designs = pd.read_csv(folder / "robust" / "robust.csv").drop_duplicates("design")
    truth = api.load_problem(ROOT / "problems" / "nonlinear_jumper.yaml").with_updates(
        {"scatter": {"samples": 2000, "seed": 101, "parameters": {
            "crease.kM_hat": {"relative_sd": 0.10}, "crease.kS_hat": {"relative_sd": 0.10},
            "crease.theta_M0_deg": {"sd": 2.0}}}}
    )  # fmt: skip
    runs = {}
    for row in designs.itertuples():
        design = Design(row.c, row.d, row.l, row.m, row.alpha_deg)
        runs[row.design] = monte_carlo(truth, int(row.N), design, workers=2)
        q10 = float(np.quantile(runs[row.design].landed("airtime_s"), 0.10))
        record("end_to_end", f"{row.design} design: q10 air-time on the true population",
               round(q10, 5), "s")  # fmt: skip
    diff, se = paired_quantile_difference(runs["robust"], runs["nominal"], 0.10, "airtime_s")
    record("end_to_end", "q10 robust - nominal (paired, same jumpers)", round(diff, 5), "s")
    record("end_to_end", "its bootstrap standard error", round(se, 5), "s")


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batches", type=int, default=20)
    parser.add_argument("--jumpers", type=int, default=8)
    parser.add_argument("--end-to-end", action="store_true")
    args = parser.parse_args(argv)
    if args.end_to_end:
        with tempfile.TemporaryDirectory() as folder:
            end_to_end(Path(folder))
    times, hits, told, effects = [], {n: [] for n in TRUTH}, {n: [] for n in TRUTH}, []
    for seed in range(args.batches):
        with tempfile.TemporaryDirectory() as folder:
            elapsed, summary = one_batch(Path(folder), seed, args.jumpers)
        times.append(elapsed)
        effects.append("+".join(summary["effects"]) or "none")
        population = {p["parameter"]: p for p in summary["population"]}
        line = []
        for name, sd in TRUTH.items():
            p = population.get(name, {})
            hits[name].append(bool(p and p["sd_low"] <= sd <= p["sd_high"]))
            told[name].append(bool(p and p["distinguishable"]))
            line.append(f"{name} {p.get('sd', math.nan):.3g} [{p.get('sd_low', math.nan):.3g}, "
                        f"{p.get('sd_high', math.nan):.3g}]")  # fmt: skip
        print(f"  batch {seed:>2}: {elapsed:5.1f} s, effects {effects[-1]}; " + "; ".join(line))
    n = args.batches
    if n == 0:
        files.write_csv(ROOT / "results" / "benchmarks" / "scatter.csv", pd.DataFrame(rows))
        return
    record("time", f"one batch of {args.jumpers} tester files (median)",
           round(float(np.median(times)), 1), "s")  # fmt: skip
    record("time", "slowest batch", round(max(times), 1), "s")
    record("model", "batches whose model is declared + rest_angle",
           sum(e == "rest_angle" for e in effects), f"of {n}")  # fmt: skip
    for name in TRUTH:
        covered = sum(hits[name])
        # The binomial standard error of a 95 % coverage over n batches.
        record("coverage", f"{name}: sd interval holds the truth", covered, f"of {n}")
        record("coverage", f"{name}: coverage (nominal 0.95 +- {math.sqrt(0.0475 / n):.2f})",
               round(covered / n, 3), "-")  # fmt: skip
        record("told_apart", f"{name}: sd told apart from zero", sum(told[name]), f"of {n}")
    files.write_csv(ROOT / "results" / "benchmarks" / "scatter.csv", pd.DataFrame(rows))
    print("wrote results/benchmarks/scatter.csv")


if __name__ == "__main__":
    main()
