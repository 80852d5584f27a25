"""Benchmark of ``tmpopt calibrate`` (issue: close the loop with measured data).

Run from the repository root:

    python benchmarks/bench_calibrate.py

Times the whole command (a fresh process, imports included) on the two sizes the issue
names: a 2000-row tester file (four cycles at four rates, a 5 % loss factor, 0.01 N of
noise) and a 150-frame trajectory (the nonlinear jumper from 0.110 m filmed at
300 frames/s, C = 0.0657 N s/m, 0.5 mm of noise). Prints a table and writes
results/benchmarks/calibrate.csv (section, name, value, unit). Nothing here is a test.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

import tmpopt
from tmpopt.model import forcelaw
from tmpopt.runtime import files

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from tests.synthetic import write_trajectory  # noqa: E402

rows: list[dict] = []


def record(section: str, name: str, value, unit: str) -> None:
    rows.append({"section": section, "name": name, "value": value, "unit": unit})
    print(f"  {section:<12} {name:<34} {value!s:>14} {unit}")


def tester_file(path: Path) -> None:
    problem = tmpopt.load_problem(ROOT / "problems" / "nonlinear_jumper.yaml")
    geometry, crease = problem.geometry(), problem.crease_model()
    rng = np.random.default_rng(0)
    parts, t0 = [], 0.0
    for cycle, duration in enumerate((10.0, 20.0, 40.0, 80.0)):
        t = np.linspace(0.0, duration, 500)
        u = 0.100 * (1 - np.abs(2 * t / duration - 1))
        s = math.sin(crease.theta_M0) - u / (geometry.N * geometry.d)
        elastic = np.asarray(forcelaw.force(s, geometry, crease), float).ravel()
        force = elastic * (1 + 0.05 * np.sign(np.gradient(u, t))) + 0.01 * rng.standard_normal(
            t.size
        )
        parts.append(pd.DataFrame({"time_s": t0 + t, "displacement_m": u, "force_N": force,
                                   "cycle": cycle}))  # fmt: skip
        t0 += duration + 1.0
    pd.concat(parts, ignore_index=True).to_csv(path, index=False)


def trajectory_file(path: Path, problem_path: Path) -> None:
    from tmpopt.numerics.simulate import SimulationSettings, simulate

    problem = tmpopt.load_problem(problem_path).with_updates({"jumper.damping_Ns_m": 0.0657})
    result = simulate(problem, SimulationSettings(rtol=1e-11, atol=1e-13))
    t = np.arange(0.0, result.landing_time_s, 1 / 300)[:150]
    states = result.states_at(t)
    write_trajectory(path, t, states["y1_m"], states["y2_m"], 0.5e-3, 0)


def run(section: str, problem: Path, data: Path, out: Path) -> None:
    began = time.perf_counter()
    done = subprocess.run(
        [sys.executable, "-m", "tmpopt", "calibrate", str(problem), str(data)]
        + ["--out", str(out)],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    elapsed = time.perf_counter() - began
    if done.returncode:
        raise SystemExit(done.stderr)
    report = json.loads((out / "calibration.json").read_text())
    record(section, "rows", len(pd.read_csv(data)), "-")
    record(section, "whole command", round(elapsed, 1), "s")
    record(section, "models fitted", 1 + len(report["candidates"]), "-")
    record(section, "selected", " ".join(report["selected_effects"]) or "none", "-")
    record(section, "error before", f"{report['error_before']:.4g}", report["unit"])
    record(section, "error after", f"{report['error_after']:.4g}", report["unit"])


def main() -> None:
    with tempfile.TemporaryDirectory() as folder:
        folder = Path(folder)
        print("tmpopt calibrate, whole command (target < 30 s each)")
        tester_file(folder / "cycles.csv")
        run("tester", ROOT / "problems" / "nonlinear_jumper.yaml", folder / "cycles.csv",
            folder / "tester")  # fmt: skip
        problem = ROOT / "problems" / "nonlinear_jumper_110mm.yaml"
        free = folder / "jumper.yaml"
        # The trajectory case fits the crease stiffness too (calibrate.free default).
        free.write_text(problem.read_text().replace("calibrate: {free: []}", ""))
        trajectory_file(folder / "trajectory.csv", free)
        run("trajectory", free, folder / "trajectory.csv", folder / "trajectory")
    files.write_csv(ROOT / "results" / "benchmarks" / "calibrate.csv", pd.DataFrame(rows))
    print("wrote results/benchmarks/calibrate.csv")


if __name__ == "__main__":
    main()
