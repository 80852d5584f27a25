"""Jumps per second of this tree's batch simulator against an older tree's jump-by-jump
simulator (issue 38's throughput targets), in alternating processes.

Run from the repository root:

    git worktree add /tmp/start b4f5100   # the commit issue 38 started from
    python benchmarks/bench_throughput.py --baseline /tmp/start [--rounds 3]

Each round runs two fresh processes, one per tree, one after the other: the baseline
simulates every jump with its ``simulate_model``, this tree with ``simulate_batch``.
This machine's speed swings by 2x between hours, so only the ratio of runs made in the
same minutes says anything. The jumps, the same in both trees:

* screening: 300 Latin-hypercube designs of problems/thesis_optimum.yaml (seed 0) at
  N = 6 and at N = 10, at the screening tolerance;
* Monte Carlo: 300 scattered jumpers of the thesis optimum
  (problems/thesis_optimum_scatter.yaml, seed 1, N = 10) at the verification tolerance.

Each process times its cases three times after a warm-up and reports the medians, and
the sum of its air-times (equal to 1e-9 between the trees). Prints a table and writes
results/benchmarks/throughput.csv (section, name, value, unit). Nothing here is a test.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
from worktrees import short_commit

ROOT = Path(__file__).resolve().parents[1]
CASES = ("screening N=6", "screening N=10", "monte_carlo N=10")


def measure(tree: Path, batched: bool) -> dict:
    """In this process, on ``tree``'s code: ``{case: [jumps/s median, air-time sum]}``."""
    sys.path.insert(0, str(tree))
    from dataclasses import replace

    import numpy as np

    import tmpopt

    try:  # the layout since issue 41, then the one before it
        from tmpopt.design.robust.scatter import draw, scattered
        from tmpopt.design.search.samples import SCREEN_SETTINGS
        from tmpopt.design.search.starts import sample_feasible
    except ImportError:
        from tmpopt.design.probes import SCREEN_SETTINGS
        from tmpopt.design.scatter import draw, scattered
        from tmpopt.design.starts import sample_feasible
    from tmpopt.model.design import Design
    from tmpopt.numerics.simulate import JumpModel, SimulationSettings, simulate_model

    assert Path(tmpopt.__file__).is_relative_to(tree), tmpopt.__file__
    thesis = tmpopt.load_problem(tree / "problems" / "thesis_optimum.yaml")
    screen = replace(SCREEN_SETTINGS, max_time_s=thesis.simulation.max_time_s)
    designs = sample_feasible(thesis, 300, 0)
    jumps = [[JumpModel.from_design(thesis, N, d) for d in designs] for N in (6, 10)]
    scatter = tmpopt.load_problem(tree / "problems" / "thesis_optimum_scatter.yaml")
    optimum = Design(0.02, 0.0370, 0.040, 0.02, 31.6)
    jumpers = [JumpModel.from_design(scattered(scatter, v), 10, optimum)
               for v in draw(scatter, 300, seed=1)]  # fmt: skip
    settings = (screen, screen, SimulationSettings.from_problem(scatter))
    out = {}
    for case, models, setting in zip(CASES, (*jumps, jumpers), settings, strict=True):
        if batched:
            from tmpopt.numerics.batch import simulate_batch

            def run(models=models, setting=setting):
                return simulate_batch(models, setting).airtime_s
        else:

            def run(models=models, setting=setting):
                return np.array([simulate_model(m, setting).airtime_s for m in models])

        run()
        rates = []
        for _ in range(3):
            began = time.perf_counter()
            airtimes = run()
            rates.append(len(models) / (time.perf_counter() - began))
        out[case] = [statistics.median(rates), float(np.nansum(airtimes))]
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", type=Path, required=True)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--measure", type=Path, help=argparse.SUPPRESS)  # a child process
    parser.add_argument("--batched", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.measure:
        print(json.dumps(measure(args.measure.resolve(), args.batched)))
        return 0
    trees = {"baseline": (args.baseline.resolve(), False), "this tree": (ROOT, True)}
    rates = {label: {case: [] for case in CASES} for label in trees}
    sums = {}
    for _ in range(args.rounds):
        for label, (tree, batched) in trees.items():
            command = [sys.executable, __file__, "--baseline", str(args.baseline),
                       "--measure", str(tree), *(["--batched"] if batched else [])]  # fmt: skip
            done = subprocess.run(command, capture_output=True, text=True, check=True, cwd="/")
            for case, (rate, total) in json.loads(done.stdout.splitlines()[-1]).items():
                rates[label][case].append(rate)
                sums[label, case] = total
    rows = []
    print(f"{'case':<18}{'baseline':>12}{'this tree':>12}{'ratio':>8}  (jumps/s, medians)")
    for case in CASES:
        base, this = (statistics.median(rates[label][case]) for label in trees)
        print(f"{case:<18}{base:>12.0f}{this:>12.0f}{this / base:>8.2f}")
        for label in trees:
            for i, value in enumerate(rates[label][case]):
                rows.append(dict(section=case, name=f"{label} round {i + 1}", value=value,
                                 unit="jumps/s"))  # fmt: skip
            rows.append(dict(section=case, name=f"{label} air-time sum",
                             value=sums[label, case], unit="s"))  # fmt: skip
        rows.append(dict(section=case, name="ratio of the medians", value=this / base, unit="x"))
    rows.append(dict(section="setup", name="baseline", value=short_commit(args.baseline),
                     unit="-"))  # fmt: skip
    sys.path.insert(0, str(ROOT))
    from tmpopt.runtime import files

    target = ROOT / "results" / "benchmarks" / "throughput.csv"
    files.write_csv(target, pd.DataFrame(rows))
    print(f"wrote {target.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
