"""A batch of hand-made bellows of one design, each with its own fabrication error, each
measured once on the bench (:mod:`tests.independent.bench`): nothing here calls tmpopt.

    python -m tests.independent.builds problems/data/builds   # the docs' example batch

Each jumper's crease stiffness per length is the design's times ``1 + z sd`` (kM and kS
apart), its resting main-fold angle the design's plus ``z sd_deg``, with standard normal
draws ``z`` from one NumPy generator per seed.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import pandas as pd

from tests.independent import bench
from tests.independent.appendix_a import Bellow
from tests.independent.bench import NONLINEAR


@dataclass(frozen=True)
class Population:
    """The truth of a batch: relative sd of kM and kS [-], sd of the rest angle [deg],
    and the population means of the stiffness scales [-] and the rest-angle shift [deg]."""

    kM_sd: float = 0.10
    kS_sd: float = 0.10
    rest_sd_deg: float = 2.0
    kM_mean: float = 1.0
    kS_mean: float = 1.0
    rest_mean_deg: float = 0.0


def batch_of_builds(design: Bellow, folder, count: int, population=Population(), seed=0,
                    kind: str = "tester", **bench_options) -> pd.DataFrame:  # fmt: skip
    """Write one bench file per jumper into ``folder`` (``jumper_00.csv`` ...) and return
    the truth: a row per jumper with its file, kM and kS scales and rest-angle shift."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(seed)
    rows = []
    for j in range(count):
        kM = population.kM_mean + population.kM_sd * rng.standard_normal()
        kS = population.kS_mean + population.kS_sd * rng.standard_normal()
        shift = population.rest_mean_deg + population.rest_sd_deg * rng.standard_normal()
        bellow = replace(design, km_pul=design.km_pul * kM, ks_pul=design.ks_pul * kS)
        effects = bench.Effects(rest_shift_deg=shift)
        path = folder / f"jumper_{j:02d}.csv"
        noise_seed = int(rng.integers(2**31))
        if kind == "tester":
            bench.tester_cycles(bellow, path, effects=effects, seed=noise_seed, **bench_options)
        elif kind == "video":
            table, _ = bench.video_trajectories(bellow, path, effects=effects, seed=noise_seed,
                                                **bench_options)  # fmt: skip
        else:
            raise ValueError(f"unknown kind {kind!r}")
        rows.append({"file": path.name, "kM_scale": kM, "kS_scale": kS,
                     "delta_theta_M0_deg": shift})  # fmt: skip
    return pd.DataFrame(rows)


def write_example(folder) -> pd.DataFrame:
    """The batch of the docs' "Scatter measured from a batch of builds" page: eight bellows
    of the Table 3.4 design with the issue's population, an untared load cell on each; the
    first four as tmpopt's CSV, the last four as a Zwick testXpert export (semicolons,
    decimal commas, units in brackets). Writes ``truth.csv`` beside them."""
    from tests.independent import exports

    folder = Path(folder)
    truth = batch_of_builds(NONLINEAR, folder, 8, Population(), seed=0, force_offset_N=0.02)
    for row in truth.itertuples():
        if int(row.file[7:9]) >= 4:
            path = folder / row.file
            exports.testxpert(pd.read_csv(path), path.with_suffix(".txt"))
            path.unlink()
            truth.loc[row.Index, "file"] = path.with_suffix(".txt").name
    truth.to_csv(folder / "truth.csv", index=False)
    return truth


if __name__ == "__main__":
    import sys

    print(write_example(sys.argv[1]))
