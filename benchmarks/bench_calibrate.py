"""Benchmark of ``tmpopt calibrate`` (issue: close the loop with measured data).

Run from the repository root:

    python benchmarks/bench_calibrate.py

Times the whole command (a fresh process, imports included) on the three sizes the issue
names, all written by the independent bench of ``tests/independent/bench.py`` (SciPy's
LSODA on the Appendix A force law, nothing from tmpopt): a 2000-row tester log (four
cycles at four rates on the tester's own clock, a 5 % loss factor, an untared load cell,
0.01 N of noise), the same log at 93.4 Hz (7009 rows), and a 150-frame video of the
nonlinear jumper from 0.110 m (C = 0.0657 N s/m, camera clock, frames at rest, marker
offsets, dropped frames, 0.5 mm of noise). Prints a table and writes
results/benchmarks/calibrate.csv (section, name, value, unit). Nothing here is a test.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pandas as pd

from tmpopt.runtime import files

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from tests.independent import bench  # noqa: E402
from tests.independent.bench import NONLINEAR, Effects  # noqa: E402

#: The tester's sampling rate that gives the issue's 2000 rows over four cycles [Hz].
TESTER_HZ = 2000 / 75.0
#: The rate of the issue's 7000-row four-rate file (7009 rows; as bench_calibrate_matrix).
LONG_TESTER_HZ = 93.4
VIDEO_FRAMES = 150

rows: list[dict] = []


def record(section: str, name: str, value, unit: str) -> None:
    rows.append({"section": section, "name": name, "value": value, "unit": unit})
    print(f"  {section:<12} {name:<34} {value!s:>14} {unit}")


def tester_file(path: Path, sample_hz: float = TESTER_HZ) -> None:
    bench.tester_cycles(NONLINEAR, path, effects=Effects(eta=0.05), sample_hz=sample_hz,
                        force_offset_N=0.02, seed=11)  # fmt: skip


def trajectory_file(path: Path) -> None:
    """The first 150 frames of a 300 frames/s video (rest, release, flight)."""
    table, _ = bench.video_trajectories(
        NONLINEAR, path, compressions_m=(0.110,), effects=Effects(viscous=0.0657), fps=300.0,
        seed=12,
    )  # fmt: skip
    table.iloc[:VIDEO_FRAMES].to_csv(path, index=False)


def timed(problem: Path, data: Path, out: Path, cache: Path) -> tuple[float, dict]:
    """One ``tmpopt calibrate`` in a fresh process with its compiled functions in ``cache``:
    its wall time [s] and its report."""
    began = time.perf_counter()
    done = subprocess.run(
        [sys.executable, "-m", "tmpopt", "calibrate", str(problem), str(data)]
        + ["--out", str(out)],
        capture_output=True,
        text=True,
        cwd=ROOT,
        env={**os.environ, "TMPOPT_CACHE_DIR": str(cache)},
    )
    elapsed = time.perf_counter() - began
    if done.returncode:
        raise SystemExit(done.stderr)
    return elapsed, json.loads((out / "calibration.json").read_text())


def run(section: str, problem: Path, data: Path, out: Path) -> None:
    """The command twice: with an empty cache of compiled functions (a new machine's first
    run, which compiles them), then with the cache it filled."""
    cache = out.parent / f"{section}-cache"
    cold, first = timed(problem, data, out, cache)
    warm, report = timed(problem, data, out, cache)
    if first["selected_effects"] != report["selected_effects"]:
        raise SystemExit(f"{section}: the cold and warm runs selected different effects")
    record(section, "rows", len(pd.read_csv(data)), "-")
    record(section, "whole command, empty cache", round(cold, 1), "s")
    record(section, "whole command", round(warm, 1), "s")
    record(section, "models fitted", 1 + len(report["candidates"]), "-")
    record(section, "selected", " ".join(report["selected_effects"]) or "none", "-")
    record(section, "error before", f"{report['error_before']:.4g}", report["unit"])
    record(section, "error after", f"{report['error_after']:.4g}", report["unit"])


def main() -> None:
    with tempfile.TemporaryDirectory() as folder:
        folder = Path(folder)
        print("tmpopt calibrate, whole command (targets: 5 s the tester, 15 s the 7009-row "
              "tester, 10 s the video)")  # fmt: skip
        tester_file(folder / "cycles.csv")
        run("tester", ROOT / "problems" / "nonlinear_jumper.yaml", folder / "cycles.csv",
            folder / "tester")  # fmt: skip
        tester_file(folder / "cycles_7000.csv", LONG_TESTER_HZ)
        run("tester_7000", ROOT / "problems" / "nonlinear_jumper.yaml",
            folder / "cycles_7000.csv", folder / "tester_7000")  # fmt: skip
        trajectory_file(folder / "trajectory.csv")
        run("trajectory", ROOT / "problems" / "nonlinear_jumper_110mm.yaml",
            folder / "trajectory.csv", folder / "trajectory")  # fmt: skip
    files.write_csv(ROOT / "results" / "benchmarks" / "calibrate.csv", pd.DataFrame(rows))
    print("wrote results/benchmarks/calibrate.csv")


if __name__ == "__main__":
    main()
