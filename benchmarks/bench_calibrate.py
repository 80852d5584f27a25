"""Benchmark of ``tmpopt calibrate`` on the tester logs and videos of issues 38 and 40.

Run from the repository root:

    python benchmarks/bench_calibrate.py                       # this tree
    python benchmarks/bench_calibrate.py --baseline /tmp/base  # and a worktree, in turns

Times the whole command (a fresh process, imports included) on files written by the
independent bench of ``tests/independent/bench.py`` (SciPy's LSODA on the Appendix A force
law, nothing from tmpopt):

* a 2000-row tester log (four cycles at four rates on the tester's own clock, a 5 % loss
  factor, an untared load cell, 0.01 N of noise), and the same log at 93.4 Hz (7009 rows);
* videos of the nonlinear jumper released from 0.110 m (C = 0.0657 N s/m, camera clock,
  frames at rest, marker offsets, dropped frames, 0.5 mm of noise): the first 150 frames
  at 300 frames/s and the first 300 at 500 frames/s, each with the crease stiffness held
  as measured (``problems/nonlinear_jumper_110mm.yaml``, ``calibrate.free: []``) and free
  (the same file without that line: kM_scale and kS_scale fitted).

Each case runs once with an empty cache of compiled functions (a new machine's first run)
and then warm. With ``--baseline`` (a ``git worktree`` of an older commit) every case runs
in both trees, alternately, and the table gives their warm times and the ratio: this
machine's speed swings by 2x between hours, so only a ratio measured in one run says
anything. Last, a bench's afternoon: ten 150-frame videos of the same jumper (other noise
seeds), stiffness held, calibrated by one ``tmpopt calibrate-batch`` of this tree, and by
ten fresh ``tmpopt calibrate`` in each tree, every tree's compiled functions warm. Prints
the table and writes results/benchmarks/calibrate.csv (section, name, value, unit).
Nothing here is a test.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pandas as pd
import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from worktrees import short_commit  # noqa: E402

from tests.independent import bench  # noqa: E402
from tests.independent.bench import NONLINEAR, Effects  # noqa: E402
from tmpopt.runtime import files  # noqa: E402

#: The tester's sampling rate that gives the issue's 2000 rows over four cycles [Hz].
TESTER_HZ = 2000 / 75.0
#: The rate of the issue's 7000-row four-rate file (7009 rows; as bench_calibrate_matrix).
LONG_TESTER_HZ = 93.4
#: The videos: (frames kept, frame rate [1/s]).
VIDEOS = ((150, 300.0), (300, 500.0))

rows: list[dict] = []


def record(section: str, name: str, value, unit: str) -> None:
    rows.append({"section": section, "name": name, "value": value, "unit": unit})
    print(f"  {section:<22} {name:<30} {value!s:>14} {unit}")


def tester_file(path: Path, sample_hz: float) -> None:
    bench.tester_cycles(NONLINEAR, path, effects=Effects(eta=0.05), sample_hz=sample_hz,
                        force_offset_N=0.02, seed=11)  # fmt: skip


def video_file(path: Path, frames: int, fps: float) -> None:
    """The first ``frames`` frames of a video (rest, release, flight)."""
    table, _ = bench.video_trajectories(
        NONLINEAR, path, compressions_m=(0.110,), effects=Effects(viscous=0.0657), fps=fps,
        seed=12,
    )  # fmt: skip
    table.iloc[:frames].to_csv(path, index=False)


def stiffness_free(folder: Path) -> Path:
    """problems/nonlinear_jumper_110mm.yaml without ``calibrate.free: []``."""
    problem = yaml.safe_load((ROOT / "problems" / "nonlinear_jumper_110mm.yaml").read_text())
    problem.pop("calibrate")
    path = folder / "nonlinear_jumper_110mm_free.yaml"
    path.write_text(yaml.safe_dump(problem))
    return path


def timed(tree: Path, problem: Path, data: Path, out: Path, cache: Path) -> tuple[float, dict]:
    """One ``tmpopt calibrate`` of ``tree``'s code in a fresh process, its compiled
    functions in ``cache``: its wall time [s] and its report."""
    began = time.perf_counter()
    done = subprocess.run(
        [sys.executable, "-m", "tmpopt", "calibrate", str(problem), str(data), "--out", str(out)],
        capture_output=True,
        text=True,
        cwd=tree,  # python -m puts the working directory first on the path
        env={**os.environ, "TMPOPT_CACHE_DIR": str(cache)},
    )
    elapsed = time.perf_counter() - began
    if done.returncode:
        raise SystemExit(f"{tree}: {done.stderr}")
    return elapsed, json.loads((out / "calibration.json").read_text())


def run(section: str, problem: Path, data: Path, folder: Path, trees: dict) -> None:
    """The command in each tree: with an empty cache, then warm (in turns)."""
    reports, warm = {}, {}
    for label, tree in trees.items():  # the cold runs, which fill each tree's cache
        cold, reports[label] = timed(tree, problem, data, folder / f"{section}-{label}",
                                     folder / f"{section}-{label}-cache")  # fmt: skip
        record(section, f"{label}: empty cache", round(cold, 1), "s")
    for label, tree in trees.items():
        warm[label], report = timed(tree, problem, data, folder / f"{section}-{label}",
                                    folder / f"{section}-{label}-cache")  # fmt: skip
        if report["selected_effects"] != reports[label]["selected_effects"]:
            raise SystemExit(f"{section}: {label}'s cold and warm runs selected differently")
        record(section, f"{label}: warm", round(warm[label], 1), "s")
    report = reports["this tree"]
    record(section, "rows", len(pd.read_csv(data)), "-")
    record(section, "models fitted", 1 + len(report["candidates"]), "-")
    for label, other in reports.items():
        record(section, f"{label}: selected", " ".join(other["selected_effects"]) or "none", "-")
    record(section, "error before", f"{report['error_before']:.4g}", report["unit"])
    record(section, "error after", f"{report['error_after']:.4g}", report["unit"])
    if "baseline" in warm:
        record(section, "speed-up, warm", round(warm["baseline"] / warm["this tree"], 2), "x")


#: The noise seeds of the bench's afternoon of videos.
AFTERNOON_SEEDS = tuple(range(12, 22))


def afternoon(folder: Path, problem: Path, trees: dict) -> None:
    """Ten held 150-frame videos: one calibrate-batch here, ten fresh commands in each tree
    (in turns: the batch, then each tree's ten), the same selections asked of all. Each
    tree's compiled functions are those its 150-frame held video left in its cache (a
    researcher's machine compiles them once: cold, the first run's compile is most of the
    ten's difference)."""
    frames, fps = VIDEOS[0]
    cache = {label: folder / f"video_{frames}_held-{label}-cache" for label in trees}
    listing = ["problem,data,name"]
    for seed in AFTERNOON_SEEDS:
        table, _ = bench.video_trajectories(
            NONLINEAR, folder / f"afternoon_{seed}.csv", compressions_m=(0.110,),
            effects=Effects(viscous=0.0657), fps=fps, seed=seed,
        )  # fmt: skip
        table.iloc[:frames].to_csv(folder / f"afternoon_{seed}.csv", index=False)
        listing.append(f"{problem},{folder / f'afternoon_{seed}.csv'},seed{seed}")
    (folder / "afternoon.csv").write_text("\n".join(listing) + "\n")
    began = time.perf_counter()
    done = subprocess.run(
        [sys.executable, "-m", "tmpopt", "calibrate-batch", str(folder / "afternoon.csv"),
         "--out", str(folder / "afternoon-batch")],
        capture_output=True, text=True, cwd=ROOT,
        env={**os.environ, "TMPOPT_CACHE_DIR": str(cache["this tree"])},
    )  # fmt: skip
    batch = time.perf_counter() - began
    if done.returncode:
        raise SystemExit(f"calibrate-batch: {done.stderr}{done.stdout}")
    runs = pd.read_csv(folder / "afternoon-batch" / "runs.csv").set_index("name")
    section = "ten_videos_150_held"
    record(section, "this tree: calibrate-batch", round(batch, 1), "s")
    walls = {}
    for label, tree in trees.items():
        walls[label] = 0.0
        for seed in AFTERNOON_SEEDS:
            wall, report = timed(tree, problem, folder / f"afternoon_{seed}.csv",
                                 folder / f"afternoon-{label}-{seed}",
                                 cache[label])  # fmt: skip
            walls[label] += wall
            ours = runs.loc[f"seed{seed}", "selected_effects"]
            if (" ".join(report["selected_effects"]) or "none") != ours.replace("+", " "):
                raise SystemExit(f"{section}: seed {seed}: {label} selected otherwise")
        record(section, f"{label}: ten commands", round(walls[label], 1), "s")
    record(section, "selected (all)", " ".join(sorted(set(runs.selected_effects))), "-")
    if "baseline" in walls:
        record(section, "speed-up, batch", round(walls["baseline"] / batch, 2), "x")


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", type=Path, help="a worktree of the code to compare with")
    args = parser.parse_args(argv)
    trees = {"this tree": ROOT}
    if args.baseline:
        trees["baseline"] = args.baseline.resolve()
        record("setup", "baseline", short_commit(trees["baseline"]), "-")
    with tempfile.TemporaryDirectory() as folder:
        folder = Path(folder)
        nonlinear = ROOT / "problems" / "nonlinear_jumper.yaml"
        for section, rate in (("tester", TESTER_HZ), ("tester_7000", LONG_TESTER_HZ)):
            tester_file(folder / f"{section}.csv", rate)
            run(section, nonlinear, folder / f"{section}.csv", folder, trees)
        held = ROOT / "problems" / "nonlinear_jumper_110mm.yaml"
        free = stiffness_free(folder)
        for frames, fps in VIDEOS:
            data = folder / f"video_{frames}.csv"
            video_file(data, frames, fps)
            run(f"video_{frames}_held", held, data, folder, trees)
            run(f"video_{frames}_free", free, data, folder, trees)
        afternoon(folder, held, trees)
    files.write_csv(ROOT / "results" / "benchmarks" / "calibrate.csv", pd.DataFrame(rows))
    print("wrote results/benchmarks/calibrate.csv")


if __name__ == "__main__":
    main()
