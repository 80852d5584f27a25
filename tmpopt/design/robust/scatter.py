"""Fabrication scatter: drawing scattered jumpers, and the Monte Carlo check of a design.

A problem's ``scatter:`` section gives, per key, a normal spread around the key's
value (absolute ``sd`` or ``relative_sd``). A draw is truncated at 3 sd and redrawn
until it is inside the key's valid range (:data:`VALID`: a positive thickness, a folding
ratio in (0, 1)), so every sample is a jumper that could be built. Draws are made from
one NumPy generator per seed, sample by sample, so the same seed gives the same jumpers
on any machine and for any number of workers.

The Monte Carlo check simulates a design's jump for every sample at the verification
tolerance (:data:`tmpopt.numerics.jumpmodel.SimulationSettings` defaults) in chunks of
:data:`CHUNK` samples, each chunk one batch (:func:`tmpopt.numerics.batch.
simulate_batch`), on local processes or a Dask cluster
(:func:`tmpopt.runtime.parallel.run_tasks`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd

from tmpopt.design.search.samples import EXTENSION_TOLERANCE
from tmpopt.errors import ProblemError
from tmpopt.model.design import Design
from tmpopt.numerics.batch import simulate_batch
from tmpopt.numerics.simulate import JumpModel
from tmpopt.numerics.simulate import prepare as prepare_simulator
from tmpopt.runtime.parallel import run_tasks

#: A draw is truncated at this many standard deviations.
TRUNCATE_SD = 3.0
#: Redraws allowed before a key's scatter is declared impossible to satisfy.
MAX_REDRAWS = 100
#: Monte Carlo samples per task.
CHUNK = 100
#: The Monte Carlo draws use the seed after the scenarios' (fresh samples, never the NLP's).
MONTE_CARLO_SEED_OFFSET = 1


def require_scatter(problem) -> None:
    """Raise a ProblemError unless the problem's ``scatter:`` scatters at least one key."""
    if not problem.scatter.spreads():
        raise ProblemError("--robust needs a scatter: section with parameters to scatter")


def nominal_value(problem, key: str) -> float:
    """The value of a scatterable key (``jumper.attached_mass_kg.0`` indexes the pair)."""
    raw = problem.model_dump(mode="python")
    node = raw
    for part in key.split("."):
        node = node[int(part)] if isinstance(node, list | tuple) else node[part]
    if node is None:
        raise ProblemError(f"scatter.parameters.{key}: the problem does not set {key}")
    return float(node)


#: The open range of a scattered key's valid values (default: positive).
VALID = {
    "compression.folding_ratio": (0.0, 1.0),
    "crease.theta_M0_deg": (0.0, 90.0),
    "jumper.damping_Ns_m": (-1e-300, math.inf),  # zero damping is valid
}


def draw(problem, count: int, seed: int) -> list[dict]:
    """``count`` scattered draws of the problem's ``scatter:`` keys (key -> value each)."""
    spec = problem.scatter.spreads()
    rng = np.random.default_rng(seed)
    nominal = {key: nominal_value(problem, key) for key in spec}
    draws = []
    for _ in range(count):
        values = {}
        for key, spread in spec.items():
            sd = spread.sd if spread.sd is not None else spread.relative_sd * abs(nominal[key])
            for _attempt in range(MAX_REDRAWS):
                z = rng.standard_normal()
                if abs(z) > TRUNCATE_SD:
                    continue
                value = nominal[key] + sd * z
                low, high = VALID.get(key, (0.0, math.inf))
                if low < value < high:
                    values[key] = value
                    break
            else:
                raise ProblemError(
                    f"scatter.parameters.{key}: no valid value in {MAX_REDRAWS} draws"
                )
        draws.append(values)
    return draws


def scattered(problem, values: dict):
    """The problem with one draw's values (validated like any problem)."""
    updates, pair = {}, list(problem.jumper.attached_mass_kg)
    for key, value in values.items():
        if key.startswith("jumper.attached_mass_kg."):
            pair[int(key.rsplit(".", 1)[1])] = value
            updates["jumper.attached_mass_kg"] = list(pair)
        else:
            updates[key] = value
    return problem.with_updates(updates)


def _chunk_task(task) -> list[dict]:
    problem, N, design, draws, first = task
    models = [JumpModel.from_design(scattered(problem, values), N, design) for values in draws]
    # One batch (within 1e-9 of jump by jump at this tolerance; each jump's numbers
    # independent of the others in its batch, so of the chunking and the workers).
    jumps = simulate_batch(models)
    return [
        {
            "sample": first + k,
            **values,
            "status": jumps.status[k],
            "airtime_s": jumps.airtime_s[k],
            "clearance_m": jumps.clearance_m[k],
            "max_fold_state": jumps.max_fold_state[k],
        }
        for k, values in enumerate(draws)
    ]


@dataclass(frozen=True)
class MonteCarlo:
    """The Monte Carlo jumps of one design: ``frame`` has one row per sample (the drawn
    values, ``status``, ``airtime_s``, ``clearance_m``, ``max_fold_state``); ``limit`` is
    the problem's extension limit (``solver.max_fold_state``)."""

    N: int
    design: Design
    frame: pd.DataFrame
    limit: float = 1.0

    @property
    def landed_mask(self) -> np.ndarray:
        """Which jumps landed (the others failed), sample by sample."""
        return (self.frame.status == "landed").to_numpy()

    def landed(self, column: str) -> np.ndarray:
        """A column's values over the jumps that landed."""
        return self.frame[column].to_numpy()[self.landed_mask]

    @property
    def failed_share(self) -> float:
        """The share of jumps that did not land [-]."""
        return float(np.mean(~self.landed_mask))


def monte_carlo(problem, N: int, design: Design, samples=None, seed=None, workers=1,
                scheduler=None, progress=None) -> MonteCarlo:  # fmt: skip
    """Simulate ``samples`` fresh scattered jumpers of one design (default: the problem's
    ``scatter.samples`` with ``scatter.seed`` + :data:`MONTE_CARLO_SEED_OFFSET`)."""
    samples = problem.scatter.samples if samples is None else samples
    seed = problem.scatter.seed + MONTE_CARLO_SEED_OFFSET if seed is None else seed
    draws = draw(problem, samples, seed)
    tasks = [(problem, N, design, draws[i : i + CHUNK], i) for i in range(0, samples, CHUNK)]
    prepare_simulator(problem)  # compiled once here, not in each forked worker
    chunks = run_tasks(_chunk_task, tasks, workers=workers, scheduler=scheduler,
                       progress=progress, description=f"Monte Carlo, N={N}, {samples} jumpers "
                       f"in chunks of {CHUNK}")  # fmt: skip
    frame = pd.DataFrame([row for chunk in chunks for row in chunk])
    return MonteCarlo(N, design, frame, problem.solver.max_fold_state)


def oscillation_period(result) -> float:
    """The bellow's period in flight [s]: the median time between peaks of its height."""
    frame = result.trajectory.to_frame()
    flight = frame[frame.phase == "flight"]
    h = (flight.y2_m - flight.y1_m).to_numpy()
    t = flight.time_s.to_numpy()
    peaks = np.flatnonzero((h[1:-1] > h[:-2]) & (h[1:-1] >= h[2:])) + 1
    return float(np.median(np.diff(t[peaks]))) if peaks.size > 1 else math.nan


def statistics(mc: MonteCarlo, nominal, column: str = "airtime_s") -> dict:
    """Mean, 5/10/50 % quantiles and standard deviation of a Monte Carlo column over the
    jumps that landed, the share that failed, the share that touched down early (an
    air-time more than one bellow period below the nominal design's) and the share that
    landed beyond the extension limit (outside the domain the design NLP keeps), with the
    Monte Carlo standard errors of the mean and of the 10 % quantile."""
    frame = mc.frame
    landed = mc.landed(column)
    n = len(frame)
    period = oscillation_period(nominal)
    early = frame.airtime_s.to_numpy() < nominal.airtime_s - period
    beyond = frame.max_fold_state.to_numpy() > mc.limit + EXTENSION_TOLERANCE
    out = {
        "samples": n,
        "mean": float(np.mean(landed)) if landed.size else math.nan,
        "std": float(np.std(landed, ddof=1)) if landed.size > 1 else math.nan,
        "q05": float(np.quantile(landed, 0.05)) if landed.size else math.nan,
        "q10": float(np.quantile(landed, 0.10)) if landed.size else math.nan,
        "q50": float(np.quantile(landed, 0.50)) if landed.size else math.nan,
        "failed_share": mc.failed_share,
        "early_share": float(np.mean(early & mc.landed_mask)),
        "beyond_limit_share": float(np.mean(beyond & mc.landed_mask)),
        "period_s": period,
        "nominal": float(getattr(nominal, column)),
    }
    out["mean_se"] = out["std"] / math.sqrt(max(landed.size, 1))
    out["q10_se"] = _quantile_se(landed, 0.10)
    return out


def _quantile_se(values: np.ndarray, q: float, boots: int = 400) -> float:
    """The standard error of a sample quantile, by a seeded bootstrap."""
    if values.size < 10:
        return math.nan
    picks = _bootstrap_picks(values.size, boots)
    return float(np.std(np.quantile(values[picks], q, axis=1), ddof=1))


def _bootstrap_picks(n: int, boots: int) -> np.ndarray:
    """``boots`` resamples of ``n`` indices with replacement, always the same (seeded)."""
    return np.random.default_rng(12345).integers(0, n, size=(boots, n))


def paired_quantile_difference(
    a: MonteCarlo, b: MonteCarlo, q: float, column: str = "airtime_s", boots: int = 400
) -> tuple[float, float]:
    """The difference of two designs' ``q`` quantiles (``a`` - ``b``) over the jumps that
    landed, and its standard error by a seeded bootstrap that resamples the same jumpers
    for both (their Monte Carlo draws are the same, sample by sample)."""
    if not a.frame["sample"].equals(b.frame["sample"]):
        raise ValueError("a paired difference needs the same samples in both")
    # NaN where a jump failed: the same rows in both, whichever failed.
    values = [np.where(mc.landed_mask, mc.frame[column].to_numpy(), np.nan) for mc in (a, b)]
    diff = float(np.nanquantile(values[0], q) - np.nanquantile(values[1], q))
    if values[0].size < 10:
        return diff, math.nan
    picks = _bootstrap_picks(values[0].size, boots)
    tails = [np.nanquantile(v[picks], q, axis=1) for v in values]
    spread = tails[0] - tails[1]
    return diff, float(np.std(spread, ddof=1))


def sample_statistic(values: np.ndarray, statistic: str, level: float) -> float:
    """A statistic of Monte Carlo values: their mean, their lower ``level`` quantile, or
    their CVaR at ``level`` (the mean of the lowest ``level`` share); NaN without values."""
    values = np.sort(values[np.isfinite(values)])
    if not values.size:
        return float("nan")
    if statistic == "mean":
        return float(np.mean(values))
    if statistic == "quantile":
        return float(np.quantile(values, level))
    return float(np.mean(values[: max(1, int(np.ceil(level * values.size)))]))
