"""Throughput of the batch simulator against the jump-by-jump simulator (issue 38).

Run from the repository root:

    python benchmarks/bench_batch.py [--rounds 3]

Three paths run in this process, in turns, on the same jumps: jump by jump
(``tmpopt.numerics.simulate.simulate_model``, the code every command used before the
batch), the batch on CasADi's compiled kernel (``tmpopt.numerics.batch.simulate_batch``
with ``LANES`` off, as on a machine without lane code) and the batch with a jump per
SIMD lane (its default, :mod:`tmpopt.numerics.batch.lanes`). The kernel gives the
simulator's numbers to the bit and the lanes within 1e-9 at the verification tolerance
(``tests/test_batch_simulate.py``), which this script checks again on every round. Cases:

* screening: 300 Latin-hypercube designs of problems/thesis_optimum.yaml at N = 6 and
  at N = 10, at the screening tolerance (rtol 1e-8, no kink cuts);
* Monte Carlo: 300 scattered jumpers of the thesis optimum
  (problems/thesis_optimum_scatter.yaml, N = 10) at the verification tolerance (rtol
  1e-11, steps cut at the kinks).

One process each (the commands run two). Prints jumps/s per round and the ratios of the
medians to jump by jump, and writes results/benchmarks/batch_simulate.csv (section,
name, value, unit).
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
from tmpopt.numerics.batch import simulate as batch_simulate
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


def batched(models, settings, lanes: bool) -> tuple[float, np.ndarray]:
    batch_simulate.LANES = lanes
    began = time.perf_counter()
    airtimes = simulate_batch(models, settings).airtime_s
    return time.perf_counter() - began, airtimes


#: The paths: (name in the CSV, column title, how to time it).
PATHS = (
    ("one_by_one", "jump by jump", one_by_one),
    ("batch", "CasADi kernel", lambda m, s: batched(m, s, False)),
    ("lanes", "lanes", lambda m, s: batched(m, s, True)),
)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args(argv)
    prepare(tmpopt.load_problem(ROOT / "problems" / "thesis_optimum.yaml"))
    rows = []
    titles = "".join(f"{title:>15}" for _, title, _ in PATHS)
    print(f"{'case':<22}{titles}{'kernel/jbj':>12}{'lanes/jbj':>11}  (jumps/s)")
    for section, name, models, settings in cases():
        for _, _, timed in PATHS:  # warm every path once
            timed(models[:2], settings)
        rates = {path: [] for path, _, _ in PATHS}
        for _ in range(args.rounds):
            airtimes = {}
            for path, _, timed in PATHS:
                elapsed, airtimes[path] = timed(models, settings)
                rates[path].append(len(models) / elapsed)
            # The kernel is the simulator to the bit; the lanes at the verification
            # tolerance within 1e-9 s (at the screening tolerance their steps follow
            # their own rounding, tests/test_batch_simulate.py).
            np.testing.assert_array_equal(airtimes["one_by_one"], airtimes["batch"])
            if section == "monte_carlo":
                np.testing.assert_allclose(airtimes["lanes"], airtimes["one_by_one"], atol=1e-9)
        medians = {k: statistics.median(v) for k, v in rates.items()}
        ratios = {k: medians[k] / medians["one_by_one"] for k in ("batch", "lanes")}
        columns = "".join(f"{medians[path]:>15.0f}" for path, _, _ in PATHS)
        ratio_columns = f"{ratios['batch']:>12.2f}{ratios['lanes']:>11.2f}"
        print(f"{section + ' ' + name:<22}{columns}{ratio_columns}")
        for path, values in rates.items():
            for i, value in enumerate(values):
                rows.append(dict(section=section, name=f"{name} {path} round {i + 1}",
                                 value=value, unit="jumps/s"))  # fmt: skip
            rows.append(dict(section=section, name=f"{name} {path} median",
                             value=medians[path], unit="jumps/s"))  # fmt: skip
        rows.append(dict(section=section, name=f"{name} ratio", value=ratios["batch"], unit="x"))
        rows.append(dict(section=section, name=f"{name} lanes ratio", value=ratios["lanes"],
                         unit="x"))  # fmt: skip
    out = ROOT / "results" / "benchmarks" / "batch_simulate.csv"
    files.write_csv(out, pd.DataFrame(rows))
    print(f"wrote {out.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
