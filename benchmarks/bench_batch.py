"""Throughput of the batch simulator against the jump-by-jump simulator (issue 38).

Run from the repository root:

    python benchmarks/bench_batch.py [--rounds 3]

Both paths run in this process, in turns, on the same jumps: the jump-by-jump path is
``tmpopt.numerics.simulate.simulate_model`` (the code every command used before the
batch, unchanged), the batch ``tmpopt.numerics.batch.simulate_batch``. The two
give the same numbers to the bit (``tests/test_batch_simulate.py``), which this script
checks again on every round. Cases:

* screening: 300 Latin-hypercube designs of problems/thesis_optimum.yaml at N = 6 and
  at N = 10, at the screening tolerance (rtol 1e-8, no kink cuts);
* Monte Carlo: 300 scattered jumpers of the thesis optimum
  (problems/thesis_optimum_scatter.yaml, N = 10) at the verification tolerance (rtol
  1e-11, steps cut at the kinks).

One process each (the commands run two). Prints jumps/s per round and the ratio of the
medians, and writes results/benchmarks/batch_simulate.csv (section, name, value, unit).
Timings are wall-clock on this machine; nothing here is a test.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd

import tmpopt
from tmpopt.design.robust.scatter import draw, scattered
from tmpopt.design.search.samples import SCREEN_SETTINGS
from tmpopt.design.search.starts import sample_feasible
from tmpopt.model.design import Design
from tmpopt.numerics.batch import simulate_batch
from tmpopt.numerics.simulate import JumpModel, SimulationSettings, prepare, simulate_model
from tmpopt.runtime import files

ROOT = Path(__file__).resolve().parents[1]
OPTIMUM = Design(0.02, 0.0370, 0.040, 0.02, 31.6)
COUNT = 300


def cases():
    """``(section, name, models, settings)`` of each measured case."""
    thesis = tmpopt.load_problem(ROOT / "problems" / "thesis_optimum.yaml")
    screen = replace(SCREEN_SETTINGS, max_time_s=thesis.simulation.max_time_s)
    designs = sample_feasible(thesis, COUNT, 0)
    for N in (6, 10):
        models = [JumpModel.from_design(thesis, N, d) for d in designs]
        yield "screening", f"N={N}", models, screen
    scatter = tmpopt.load_problem(ROOT / "problems" / "thesis_optimum_scatter.yaml")
    models = [
        JumpModel.from_design(scattered(scatter, values), 10, OPTIMUM)
        for values in draw(scatter, COUNT, seed=1)
    ]
    yield "monte_carlo", "N=10", models, SimulationSettings.from_problem(scatter)


def one_by_one(models, settings) -> tuple[float, np.ndarray]:
    began = time.perf_counter()
    airtimes = np.array([simulate_model(m, settings).airtime_s for m in models])
    return time.perf_counter() - began, airtimes


def batched(models, settings) -> tuple[float, np.ndarray]:
    began = time.perf_counter()
    airtimes = simulate_batch(models, settings).airtime_s
    return time.perf_counter() - began, airtimes


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args(argv)
    prepare(tmpopt.load_problem(ROOT / "problems" / "thesis_optimum.yaml"))
    rows = []
    print(f"{'case':<22} {'jump by jump':>14} {'batch':>14} {'ratio':>7}  (jumps/s)")
    for section, name, models, settings in cases():
        simulate_batch(models[:2], settings)  # warm both paths once
        simulate_model(models[0], settings)
        rates = {"one_by_one": [], "batch": []}
        for _ in range(args.rounds):
            t_one, a_one = one_by_one(models, settings)
            t_batch, a_batch = batched(models, settings)
            np.testing.assert_array_equal(a_one, a_batch)  # the same jumps, to the bit
            rates["one_by_one"].append(len(models) / t_one)
            rates["batch"].append(len(models) / t_batch)
        medians = {k: statistics.median(v) for k, v in rates.items()}
        ratio = medians["batch"] / medians["one_by_one"]
        print(
            f"{section + ' ' + name:<22} {medians['one_by_one']:>14.0f} "
            f"{medians['batch']:>14.0f} {ratio:>7.2f}"
            f"   rounds: {[round(r) for r in rates['one_by_one']]} / "
            f"{[round(r) for r in rates['batch']]}"
        )
        for path, values in rates.items():
            for i, value in enumerate(values):
                rows.append(dict(section=section, name=f"{name} {path} round {i + 1}",
                                 value=value, unit="jumps/s"))  # fmt: skip
            rows.append(dict(section=section, name=f"{name} {path} median",
                             value=medians[path], unit="jumps/s"))  # fmt: skip
        rows.append(dict(section=section, name=f"{name} ratio", value=ratio, unit="x"))
    out = ROOT / "results" / "benchmarks" / "batch_simulate.csv"
    files.write_csv(out, pd.DataFrame(rows))
    print(f"wrote {out.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
