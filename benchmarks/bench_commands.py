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

Each run's answer is checked against the other tree's: the best air-time per N (solve,
NSGA-II), the front's points, or the robust design and its Monte Carlo statistics (the
mean and the 10 % quantile, in their standard errors). ``--only TEXT`` runs the commands
whose section has it and keeps the other sections of an earlier run against the same
baseline in the CSV. Prints a table and writes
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

#: ``(section, arguments, file whose numbers must agree, its columns, their key)``: the
#: key ``"N"`` compares each N's best value (a design table's other rows are the starts,
#: which a screening may choose differently), a list of columns aligns the rows by them,
#: None compares the rows in order (a front's points).
COMMANDS = (
    ("solve", ["solve", "problems/thesis_optimum.yaml"], "design.csv", ("N", "airtime_s"), "N"),
    ("nsga2", ["solve", "problems/thesis_optimum.yaml", "--method", "nsga2"], "design.csv",
     ("N", "airtime_s"), "N"),
    ("pareto", ["pareto", "problems/thesis_optimum.yaml", "--points", "21"], "front.csv",
     ("airtime_s", "clearance_m"), None),
    ("robust", ["solve", "problems/thesis_optimum_scatter.yaml", "--robust"], "robust.csv",
     ("design", "statistic", "N", "c", "d", "l", "m", "alpha_deg", "value"),
     ["design", "statistic"]),
)  # fmt: skip
#: The Monte Carlo statistics of robust.csv compared in their own standard errors.
STANDARD_ERRORS = {"mean": "mean_se", "q10": "q10_se"}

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


def answer(out: Path, name: str, columns, key) -> pd.DataFrame:
    """The numbers of the command's answer file that both trees must agree on (see
    :data:`COMMANDS`); refuses a file without them, so that a check never compares
    nothing."""
    frame = pd.read_csv(out / name)
    missing = [c for c in columns if c not in frame.columns]
    if missing:
        raise SystemExit(f"{out / name} has no column {', '.join(missing)}")
    frame = frame[list(columns)]
    if key == "N":
        return frame.groupby("N").max().reset_index(drop=True)
    if key:
        return frame.set_index(key)
    return frame


def run(section, arguments, name, columns, key, trees, rounds, folder) -> None:
    times = {label: [] for label in trees}
    answers = {}
    for label, tree in trees.items():
        cache = folder / f"cache-{label}"
        cold = timed(tree, arguments, folder / f"{section}-{label}", cache)
        record(section, f"{label}: first run (empty cache)", round(cold, 2), "s")
        answers[label] = answer(folder / f"{section}-{label}", name, columns, key)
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
        compare(section, name, answers["this tree"], answers["baseline"])


def compare(section: str, name: str, a: pd.DataFrame, b: pd.DataFrame) -> None:
    """Record whether the two trees' answers agree to 1e-6, and by how much they differ
    (robust.csv: the design to 1e-6, and its Monte Carlo statistics in their standard
    errors)."""
    if not a.index.equals(b.index) or a.shape != b.shape:
        record(section, f"{name} the same rows as the baseline's", False, "bool")
        return
    difference = (a - b).abs()
    if section == "robust":
        design = difference.loc["robust", ["N", "c", "d", "l", "m", "alpha_deg"]]
        worst = float(design.max().max())
        record(section, "robust design within 1e-6 of the baseline's", worst <= 1e-6, "bool")
        record(section, "robust design largest difference", worst, "-")
        for statistic, se in STANDARD_ERRORS.items():
            for design_name in ("robust", "nominal"):
                gap = difference.loc[(design_name, statistic), "value"]
                units = gap / float(a.loc[(design_name, se), "value"])
                record(section, f"{design_name} {statistic}: difference in standard errors",
                       round(units, 4), "-")  # fmt: skip
        return
    worst = float(difference.max().max())
    record(section, f"{name} within 1e-6 of the baseline's", worst <= 1e-6, "bool")
    record(section, f"{name} largest difference", worst, "-")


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
        for section, arguments, name, columns, key in COMMANDS:
            if args.only in section:
                run(section, arguments, name, columns, key, trees, args.rounds, Path(folder))
    target = ROOT / "results" / "benchmarks" / "commands.csv"
    files.write_csv(target, merged(target, pd.DataFrame(rows)))
    print(f"wrote {target.relative_to(ROOT)}")
    return 0


def merged(target: Path, new: pd.DataFrame) -> pd.DataFrame:
    """``new`` with the rows of ``target`` (an earlier run) for the sections not run now,
    when both runs compared against the same baseline commit (``--only`` then replaces its
    sections and keeps the others); ``new`` alone otherwise."""
    if not target.exists():
        return new
    old = pd.read_csv(target)

    def baseline(frame):
        picked = frame[(frame.section == "setup") & (frame.name == "baseline")].value
        return picked.iloc[0] if len(picked) else None

    if baseline(old) != baseline(new):
        return new
    kept = old[~old.section.isin(set(new.section))]
    return pd.concat([new[new.section == "setup"], kept, new[new.section != "setup"]])


if __name__ == "__main__":
    raise SystemExit(main())
