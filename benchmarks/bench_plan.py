"""Benchmark of ``tmpopt plan`` (issue 43): its time on the thesis case, and whether what it
proposes does what it says, on files the plan did not write.

Run from the repository root:

    python benchmarks/bench_plan.py [--replicates 20] [--skip-video]

1. **Time.** ``tmpopt plan problems/nonlinear_jumper_110mm.yaml --from
   results/calibration/nonlinear_jumper`` (every kind: tester, video, summaries) in a fresh
   process, as a user runs it.
2. **Decisions.** For the cheapest experiment that decides and the one the plan ranks last
   (and, with ``--check-precise``, the most precise within the budget: nine 1000 fps
   videos on the thesis case, whose calibrations take tens of minutes), the independent bench
   (``tests/independent/bench.py``: SciPy's LSODA on the Appendix A force law) records it
   once with viscous damping as the truth and once with the distributed sheet mass, at the
   thesis calibration's estimates (C = 0.0957 N s/m, share 1.516); ``select_effects``, the
   calibration's selection, says which effect it names.
3. **Rates.** Over ``--replicates`` bench files of the summaries experiment the plan
   proposes with ``--kinds summaries``, for each truth, how often the calibration names
   it, against the plan's probability.
4. **Widths.** Over ``--replicates`` noisy bench records of the summaries experiment the plan
   proposes with ``--kinds summaries``, and of the video it proposes, the spread of C as
   the calibration fits it (viscous damping as the truth, the only candidate) against the
   plan's expected half-width at the estimate.

Prints the table and writes results/benchmarks/plan.csv (section, name, value, unit).
Nothing here is a test.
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

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
import tmpopt  # noqa: E402
from tests.independent import bench  # noqa: E402
from tests.independent.bench import NONLINEAR, Effects  # noqa: E402
from tmpopt.calibration.data import read_measurements  # noqa: E402
from tmpopt.calibration.selection import select_effects  # noqa: E402
from tmpopt.runtime import files  # noqa: E402

PROBLEM = ROOT / "problems" / "nonlinear_jumper_110mm.yaml"
SOURCE = ROOT / "results" / "calibration" / "nonlinear_jumper"
TRUTHS = {"viscous_damping": Effects(viscous=0.0957), "distributed_mass": Effects(mass_share=1.516)}
#: A hand release scattered by 4 mm gives single jumps the thesis's spread (14 ms).
RELEASE_SCATTER_M = 0.004
rows: list[dict] = []


def record(section: str, name: str, value, unit: str) -> None:
    rows.append({"section": section, "name": name, "value": value, "unit": unit})
    print(f"  {section:<12} {name:<58} {value!s:>12} {unit}")


def plan(out: Path, *extra) -> tuple[dict, float]:
    command = [sys.executable, "-m", "tmpopt", "plan", str(PROBLEM), "--from", str(SOURCE),
               "--out", str(out), *extra]  # fmt: skip
    start = time.perf_counter()
    subprocess.run(command, check=True, cwd=ROOT, capture_output=True)
    return json.loads((out / "plan.json").read_text()), time.perf_counter() - start


def bench_file(entry: dict, truth: Effects, path: Path, seed: int) -> Path:
    """The bench's record of a planned experiment (a summaries or a video entry)."""
    settings = entry["settings"]
    if entry["kind"] == "jump_summaries":
        bench.jump_summaries(NONLINEAR, path, compressions_m=settings["compressions_m"],
                             effects=truth, jumps=settings["jumps"],
                             scatter_m=RELEASE_SCATTER_M, seed=seed)  # fmt: skip
    else:
        compressions = [c for c in settings["compressions_m"] for _ in range(settings["trials"])]
        bench.video_trajectories(NONLINEAR, path, compressions_m=compressions, effects=truth,
                                 fps=settings["fps"], seed=seed)  # fmt: skip
    return path


def decisions(problem, summary: dict, folder: Path, skip_video: bool, precise: bool) -> None:
    for label in ("decides", "precise", "last") if precise else ("decides", "last"):
        entry = summary["answer"][label]
        if entry is None or (skip_video and entry["kind"] == "jump_trajectories"):
            continue
        record(label, entry["experiment"], round(entry["cost_min"], 1), "min")
        record(label, "plan: P(decides)", round(entry["probability_decides"], 3), "-")
        for name, truth in TRUTHS.items():
            path = bench_file(entry, truth, folder / f"{label}_{name}.csv", seed=7)
            selection = select_effects(problem, read_measurements(path), workers=2)
            named = ",".join(selection.selected) or "nothing"
            record(label, f"truth {name}: calibrate names", named, "")


def rates(problem, entry: dict, folder: Path, replicates: int) -> None:
    """How often the calibration names the truth on the bench's files of ``entry``,
    against the plan's probability for that truth."""
    section = "rates"
    record(section, entry["experiment"], round(entry["cost_min"], 1), "min")
    for name, truth in TRUTHS.items():
        right = 0
        for seed in range(replicates):
            path = bench_file(entry, truth, folder / "rate.csv", 300 + seed)
            right += select_effects(problem, read_measurements(path), workers=2).selected == (name,)
        record(section, f"truth {name}: plan P(decides)",
               round(entry["probability_by_truth"][name], 3), "-")  # fmt: skip
        record(section, f"truth {name}: named over {replicates} bench files",
               round(right / replicates, 3), "-")  # fmt: skip


def widths(problem, entry: dict, folder: Path, replicates: int) -> None:
    section = "widths " + ("video" if entry["kind"] == "jump_trajectories" else "summaries")
    expected = entry["expected_half_widths"]["C"]
    estimates = []
    for seed in range(replicates):
        path = bench_file(entry, TRUTHS["viscous_damping"], folder / "replicate.csv", 200 + seed)
        # The calibration's own path: the baseline first, the candidate started from it
        # (a trajectory fit from cold, seed 218, found a wrong optimum at 19.6 mm rms).
        selection = select_effects(problem, read_measurements(path),
                                   candidates=["viscous_damping"], workers=1)  # fmt: skip
        fit = next(c.fit for c in selection.candidates if c.effect == "viscous_damping")
        estimates.append(fit.value("C"))
    spread = 1.96 * float(np.std(estimates, ddof=1))
    record(section, entry["experiment"], round(entry["cost_min"], 1), "min")
    record(section, "plan: expected 95 % half-width of C", f"{expected:.4g}", "N s/m")
    record(section, f"1.96 sd of C over {replicates} bench replicates", f"{spread:.4g}", "N s/m")
    record(section, "mean of C over the replicates", f"{np.mean(estimates):.5g}", "N s/m")
    record(section, "ratio (replicates / plan)", round(spread / expected, 3), "-")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--replicates", type=int, default=20)
    parser.add_argument("--skip-video", action="store_true", help="no video calibrations")
    parser.add_argument(
        "--check-precise",
        action="store_true",
        help="also calibrate the bench's files of the most precise experiment",
    )
    args = parser.parse_args()
    problem = tmpopt.load_problem(PROBLEM)
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        summary, seconds = plan(folder / "plan")
        record("time", "tmpopt plan, thesis case, every kind (target 60 s)", round(seconds, 1), "s")
        record("time", "candidate experiments", summary["candidates"], "")
        decisions(problem, summary, folder, args.skip_video, args.check_precise)
        only, seconds = plan(folder / "summaries", "--kinds", "summaries")
        record("time", "tmpopt plan, thesis case, summaries only", round(seconds, 1), "s")
        decisions(problem, only, folder, args.skip_video, args.check_precise)
        rates(problem, only["answer"]["decides"], folder, args.replicates)
        widths(problem, only["answer"]["decides"], folder, args.replicates)
        if not args.skip_video and summary["answer"]["decides"]["kind"] == "jump_trajectories":
            widths(problem, summary["answer"]["decides"], folder, args.replicates)
    out = ROOT / "results" / "benchmarks" / "plan.csv"
    files.write_csv(out, pd.DataFrame(rows))
    print(f"wrote {out.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
