"""Monte Carlo throughput of the robust design's check (issue: robust design).

Run from the repository root:

    python benchmarks/bench_robust.py

Simulates fresh scattered jumpers of the thesis optimum (problems/thesis_optimum_scatter.yaml,
N = 10) at the verification tolerance: on one and two local processes, and on a Dask cluster
of one and of two single-threaded workers (a scheduler and its workers started as separate
processes, as on a cluster), each setting three times in turns with the other of its
pair. Prints jumps per second (the medians and every round) and the speed-ups of the
medians. Then it runs the whole ``tmpopt solve problems/thesis_optimum_scatter.yaml
--robust`` once in a fresh process and records its stages (run.json), with jumps/s beside
the two that simulate (the selection's Monte Carlo of every candidate and the final
check). Writes results/benchmarks/robust_speed.csv (section, name, value, unit).
Targets: at least 100 jumps/s on this 2-core machine; 2 Dask workers at least 1.7x as fast
as 1. Timings are wall-clock; nothing here is a test.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

import tmpopt
from tmpopt.design.robust.scatter import monte_carlo
from tmpopt.model.design import Design
from tmpopt.runtime import files

ROOT = Path(__file__).resolve().parents[1]
OPTIMUM = Design(0.02, 0.0370, 0.040, 0.02, 31.6)
SAMPLES = 1000
#: Rounds of each setting, measured in turns: single runs of the same setting moved by up
#: to 40 % within minutes on this machine (and gave speed-ups above 2 on 2 cores).
ROUNDS = 3
rows: list[dict] = []


def record(section: str, name: str, value, unit: str) -> None:
    rows.append({"section": section, "name": name, "value": value, "unit": unit})
    print(f"  {section:<8} {name:<44} {value:>10.4g} {unit}")


def rate(problem, **where) -> float:
    began = time.perf_counter()
    mc = monte_carlo(problem, 10, OPTIMUM, samples=SAMPLES, seed=1, **where)
    elapsed = time.perf_counter() - began
    assert len(mc.frame) == SAMPLES
    return SAMPLES / elapsed


class DaskCluster:
    """A scheduler and ``workers`` single-threaded workers, each a separate process (as on
    a cluster), until the ``with`` block ends."""

    def __init__(self, workers: int):
        self.workers, self.procs = workers, []
        self.folder = tempfile.TemporaryDirectory()

    def __enter__(self) -> str:
        from distributed import Client

        folder = self.folder.name
        scheduler_file = Path(folder) / "scheduler.json"
        self.procs.append(subprocess.Popen(
            [sys.executable, "-m", "distributed.cli.dask_scheduler", "--scheduler-file",
             str(scheduler_file), "--port", "0", "--no-dashboard"], cwd=folder,
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))  # fmt: skip
        while not scheduler_file.exists():
            time.sleep(0.1)
        for _ in range(self.workers):
            self.procs.append(subprocess.Popen(
                [sys.executable, "-m", "distributed.cli.dask_worker", "--scheduler-file",
                 str(scheduler_file), "--nthreads", "1", "--no-dashboard"], cwd=folder,
                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))  # fmt: skip
        address = json.loads(scheduler_file.read_text())["address"]
        with Client(address) as client:
            client.wait_for_workers(self.workers, timeout=120)
        return address

    def __exit__(self, *exc) -> None:
        for proc in reversed(self.procs):
            proc.terminate()
            proc.wait(timeout=60)
        self.folder.cleanup()


def alternate(problem, first: dict, second: dict) -> tuple[list[float], list[float]]:
    """:data:`ROUNDS` rates of each of two settings, measured in turns (first, second,
    first, ...), so that a machine that speeds up or slows down meets both alike."""
    a, b = [], []
    for _ in range(ROUNDS):
        a.append(rate(problem, **first))
        b.append(rate(problem, **second))
    return a, b


def record_pair(section: str, names: tuple[str, str], rates: tuple[list, list]) -> None:
    """Each setting's median rate and its rounds, and the ratio of the medians."""
    medians = [float(np.median(r)) for r in rates]
    for name, median, values in zip(names, medians, rates, strict=True):
        record(section, f"{name} (median of {ROUNDS})", median, "jumps/s")
        for k, value in enumerate(values):
            record(section, f"{name}, round {k + 1}", value, "jumps/s")
    record(section, "speed-up 2 / 1 (medians)", medians[1] / medians[0], "x")


def command_stages() -> None:
    """The robust command's stage times, and the jumps/s of its Monte Carlo stages."""
    with tempfile.TemporaryDirectory() as out:
        began = time.perf_counter()
        subprocess.run(
            [sys.executable, "-m", "tmpopt", "solve", "problems/thesis_optimum_scatter.yaml",
             "--robust", "--out", out],
            check=True, capture_output=True, cwd=ROOT,
        )  # fmt: skip
        record("command", "whole command", time.perf_counter() - began, "s")
        run = json.loads((Path(out) / "run.json").read_text())
        samples = run["problem"]["scatter"]["samples"]  # per candidate in the selection
        candidates = len(pd.read_csv(Path(out) / "robust_selection.csv"))
        checked = len(pd.read_csv(Path(out) / "montecarlo.csv"))
    jumps = {"selection": candidates * samples, "monte_carlo": checked}
    for stage, seconds in run["stage_times_s"].items():
        record("command", f"stage {stage}", seconds, "s")
        if jumps.get(stage):
            record("command", f"stage {stage}: jumps/s", jumps[stage] / seconds, "jumps/s")


def main() -> None:
    problem = tmpopt.load_problem(ROOT / "problems" / "thesis_optimum_scatter.yaml")
    print(f"Monte Carlo of the thesis optimum, {SAMPLES} jumps each, {ROUNDS} rounds in turns")
    rate(problem, workers=1)  # compiled steppers into the cache
    local = alternate(problem, {"workers": 1}, {"workers": 2})
    record_pair("local", ("1 process", "2 processes"), local)
    with DaskCluster(1) as one, DaskCluster(2) as two:
        for address in (one, two):  # warm the workers (imports, compiled steppers)
            rate(problem, scheduler=address)
        dask = alternate(problem, {"scheduler": one}, {"scheduler": two})
    record_pair("dask", ("1 worker", "2 workers"), dask)
    command_stages()
    out = ROOT / "results" / "benchmarks" / "robust_speed.csv"
    files.write_csv(out, pd.DataFrame(rows))
    print(f"wrote {out.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
