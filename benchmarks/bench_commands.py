"""Issue 38's whole commands, this tree against an older one, in turns.

Run from the repository root:

    git worktree add /tmp/base <commit>        # the code to compare with
    python benchmarks/bench_commands.py --baseline /tmp/base [--rounds 2] [--only TEXT]

Each command runs as a new user runs it (``python -m tmpopt ...``, a fresh process,
imports included) in each tree, alternately, ``--rounds`` times warm after one run that
fills the tree's own cache of compiled functions (timed too: a new machine's first run).
This machine's speed swings by 2x between hours, so only the ratio of two trees measured
in one run says anything. The commands:

* ``solve problems/thesis_optimum.yaml`` (screen, NLP solves, certificate);
* ``solve ... --method nsga2`` (population 100, 2500 evaluations);
* ``pareto problems/thesis_optimum.yaml --points 21``;
* ``solve problems/thesis_optimum_scatter.yaml --robust``.

Each run's answer is checked against the other tree's: the optimum's air-time (solve,
NSGA-II, the robust design's) or the front's points. Prints a table and writes
results/benchmarks/commands.csv (section, name, value, unit). Nothing here is a test.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from worktrees import short_commit  # noqa: E402

from tmpopt.runtime import files  # noqa: E402

#: ``(section, arguments, file whose numbers must agree, its columns)``.
COMMANDS = (
    ("solve", ["solve", "problems/thesis_optimum.yaml"], "design.csv", ("N", "airtime_s")),
    ("nsga2", ["solve", "problems/thesis_optimum.yaml", "--method", "nsga2"], "design.csv",
     ("N", "airtime_s")),
    ("pareto", ["pareto", "problems/thesis_optimum.yaml", "--points", "21"], "front.csv",
     ("airtime_s", "clearance_m")),
    ("robust", ["solve", "problems/thesis_optimum_scatter.yaml", "--robust"], "robust.csv",
     ("N", "airtime_s")),
)  # fmt: skip

rows: list[dict] = []


def record(section: str, name: str, value, unit: str) -> None:
    rows.append({"section": section, "name": name, "value": value, "unit": unit})
    print(f"  {section:<8} {name:<40} {value!s:>14} {unit}", flush=True)


def timed(tree: Path, arguments, out: Path, cache: Path) -> float:
    """One command of ``tree``'s code in a fresh process: its wall time [s]."""
    began = time.perf_counter()
    done = subprocess.run(
        [sys.executable, "-m", "tmpopt", *arguments, "--out", str(out)],
        capture_output=True, text=True, cwd=tree,  # python -m puts the tree first
        env={**os.environ, "TMPOPT_CACHE_DIR": str(cache)},
    )  # fmt: skip
    elapsed = time.perf_counter() - began
    if done.returncode:
        raise SystemExit(f"{tree}: {' '.join(arguments)}: {done.stderr[-2000:]}")
    return elapsed


def answer(out: Path, name: str, columns) -> pd.DataFrame:
    """The numbers of the command's answer file that both trees must agree on: a design
    table's best value per N (its other rows are the starts, which a screening may
    choose differently), a front's points."""
    frame = pd.read_csv(out / name)
    frame = frame[[c for c in columns if c in frame.columns]]
    if "N" in frame.columns:
        frame = frame.groupby("N").max()
    return frame.reset_index(drop=True)


def run(section, arguments, name, columns, trees, rounds, folder) -> None:
    times = {label: [] for label in trees}
    answers = {}
    for label, tree in trees.items():
        cache = folder / f"cache-{label}"
        cold = timed(tree, arguments, folder / f"{section}-{label}", cache)
        record(section, f"{label}: first run (empty cache)", round(cold, 2), "s")
        answers[label] = answer(folder / f"{section}-{label}", name, columns)
    for _ in range(rounds):
        for label, tree in trees.items():
            out = folder / f"{section}-{label}"
            times[label].append(timed(tree, arguments, out, folder / f"cache-{label}"))
    for label in trees:
        record(section, f"{label}: warm, median of {rounds}",
               round(statistics.median(times[label]), 2), "s")  # fmt: skip
    if "baseline" in trees:
        ratio = statistics.median(times["baseline"]) / statistics.median(times["this tree"])
        record(section, "speed-up, warm", round(ratio, 2), "x")
        a, b = answers["this tree"], answers["baseline"]
        same = a.shape == b.shape and bool(((a - b).abs() <= 1e-6).all().all())
        record(section, f"{name} within 1e-6 of the baseline's", same, "bool")
        if a.shape == b.shape:
            record(section, f"{name} largest difference", float((a - b).abs().max().max()), "-")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", type=Path, help="a worktree of the code to compare with")
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--only", default="", help="run the commands whose section has this")
    args = parser.parse_args(argv)
    trees = {"this tree": ROOT}
    if args.baseline:
        trees["baseline"] = args.baseline.resolve()
        record("setup", "baseline", short_commit(trees["baseline"]), "-")
    with tempfile.TemporaryDirectory() as folder:
        for section, arguments, name, columns in COMMANDS:
            if args.only in section:
                run(section, arguments, name, columns, trees, args.rounds, Path(folder))
    target = ROOT / "results" / "benchmarks" / "commands.csv"
    files.write_csv(target, pd.DataFrame(rows))
    print(f"wrote {target.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
