"""What a residual says: whiteness, and the correlations that point to a missing effect.

Each data kind reads its residual differently (:mod:`tmpopt.calibration.fitters` picks
the function): a tester's force residual against the compression rate and its sign, a
trajectory's bellow-height residual against its rate of extension, a summary's per
quantity. :func:`ljung_box` is the whiteness test of the time series; per cycle or trial,
Bonferroni-combined.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
from scipy import special  # chdtrc is chi2.sf, without importing scipy.stats (0.5-0.9 s)

#: A residual is white when the Bonferroni-combined Ljung-Box p-value is at least this.
WHITENESS_LEVEL = 0.01
LJUNG_BOX_LAGS = 10


def ljung_box(residual: np.ndarray, lags: int = LJUNG_BOX_LAGS) -> tuple[float, float]:
    """Ljung-Box statistic Q and its p-value for ``lags`` autocorrelations (white: p large;
    NaN for no residual at all, e.g. a model that could not be fitted)."""
    n = np.size(residual)
    if n == 0:
        return math.nan, math.nan
    x = np.asarray(residual, float) - np.mean(residual)
    denominator = float(x @ x)
    if denominator == 0.0:
        return 0.0, 1.0
    lags = min(lags, n - 1)
    rho = np.array([float(x[k:] @ x[:-k]) / denominator for k in range(1, lags + 1)])
    q = n * (n + 2) * float(np.sum(rho**2 / (n - np.arange(1, lags + 1))))
    return q, float(special.chdtrc(lags, q))


def whiteness(series: list[np.ndarray]) -> tuple[bool, str]:
    """The Ljung-Box test on each series, Bonferroni-combined, at :data:`WHITENESS_LEVEL`."""
    p_values = [ljung_box(r)[1] for r in series if r.size > LJUNG_BOX_LAGS + 1]
    if not p_values:
        return True, "too few samples for a whiteness test"
    p = min(1.0, min(p_values) * len(p_values))
    return (
        p >= WHITENESS_LEVEL,
        f"Ljung-Box ({LJUNG_BOX_LAGS} lags) over {len(p_values)} series, Bonferroni p = {p:.3g}",
    )


def chi_square(rss: float, dof: int) -> tuple[bool, str]:
    """The chi-square test of residuals in standard errors at :data:`WHITENESS_LEVEL`."""
    dof = max(dof, 1)
    p = float(special.chdtrc(dof, rss))
    return p >= WHITENESS_LEVEL, f"chi-square {rss:.3g} on {dof} dof, p = {p:.3g}"


def _corr(x, a) -> float:
    a = np.asarray(a, float)
    ok = np.isfinite(x) & np.isfinite(a)
    if ok.sum() < 3 or np.std(a[ok]) == 0 or np.std(x[ok]) == 0:
        return 0.0
    return float(np.corrcoef(x[ok], a[ok])[0, 1])


def _mean_where(x, mask):
    mask = mask & np.isfinite(x)
    return float(np.mean(x[mask])) if mask.any() else math.nan


def _rmse(r) -> float:
    finite = r[np.isfinite(r)]
    return float(np.sqrt(np.mean(finite**2))) if finite.size else math.nan


def cycles_report(data, residual: np.ndarray) -> dict[str, float]:
    """Tester cycles: ``rmse``, ``nrmse`` (over the measured range), Ljung-Box on the
    series, and correlations with the compression rate (viscous), its sign (hysteresis,
    friction), the compression (a stiffness shape the model lacks), the cycle (drift,
    rate); the mean residual loading and unloading [N]."""
    r = np.asarray(residual, float)
    frame = data.frame
    velocity = data.compression_rate_m_s
    q, p = ljung_box(r)
    phase = frame.phase.to_numpy()
    rmse = _rmse(r)
    return {
        "rmse": rmse,
        "nrmse": rmse / (float(np.ptp(frame.force_N)) or 1.0),
        "ljung_box_q": q,
        "ljung_box_p": p,
        "corr_velocity": _corr(r, velocity),
        "corr_velocity_sign": _corr(r, np.sign(velocity)),
        "corr_displacement": _corr(r, frame.displacement_m),
        "corr_cycle": _corr(r, frame.cycle),
        "mean_residual_loading_N": _mean_where(r, phase == "loading"),
        "mean_residual_unloading_N": _mean_where(r, phase == "unloading"),
    }


def trajectories_report(data, residual: np.ndarray) -> dict[str, float]:
    """Trajectories: ``rmse``, ``nrmse``, Ljung-Box on the bellow-height residual, and its
    correlations with the rate of extension, the rate's sign, the height and the trial;
    the mean height residual while extending and while compressing [m]."""
    r = np.asarray(residual, float)
    frame = data.frame
    n = len(frame)
    height_residual = r[n:] - r[:n]
    height = (frame.y2_m - frame.y1_m).to_numpy()
    rate = np.zeros(n)
    for _, part in frame.groupby("trial", sort=False):
        rows = frame.index.get_indexer(part.index)
        rate[rows] = np.gradient(height[rows], part.time_s.to_numpy())
    q, p = ljung_box(height_residual[np.isfinite(height_residual)])
    rmse = _rmse(r)
    return {
        "rmse": rmse,
        "nrmse": rmse / (float(np.ptp(frame.y2_m)) or 1.0),
        "ljung_box_q": q,
        "ljung_box_p": p,
        "corr_velocity": _corr(height_residual, rate),
        "corr_velocity_sign": _corr(height_residual, np.sign(rate)),
        "corr_height": _corr(height_residual, height),
        "corr_trial": _corr(height_residual, frame.trial),
        "mean_height_residual_extending_m": _mean_where(height_residual, rate > 0),
        "mean_height_residual_compressing_m": _mean_where(height_residual, rate < 0),
    }


def summaries_report(data, residual: np.ndarray) -> dict[str, float]:
    """Summaries: the RMSE of all values, and of the air-time [s] and clearance [m]."""
    r = np.asarray(residual, float)
    n = len(data.frame)
    return {
        "rmse": _rmse(r),
        "rmse_airtime_s": _rmse(r[:n]),
        "rmse_clearance_m": _rmse(r[n:]),
    }


def cycle_efficiency(data, force_offset_N: float = 0.0) -> pd.DataFrame:
    """Energy returned over energy stored per cycle (eta, Eq. 3.1): the area under the
    unloading curve over the area under the loading curve, with the load cell's zero
    offset (``force_offset_N``, as fitted) taken off the forces first."""
    rows = []
    for cycle, part in data.frame.groupby("cycle", sort=True):
        u, F = part.displacement_m.to_numpy(), part.force_N.to_numpy() - force_offset_N
        # Each segment's work, by the direction of that segment (trapezoid rule).
        work = 0.5 * (F[1:] + F[:-1]) * np.diff(u)
        work_in = float(np.sum(work[np.diff(u) > 0]))
        work_out = float(-np.sum(work[np.diff(u) < 0]))
        duration = float(np.ptp(part.time_s))
        rows.append(
            {
                "cycle": cycle,
                "stored_J": work_in,
                "returned_J": work_out,
                "efficiency": work_out / work_in if work_in > 0 else math.nan,
                "mean_rate_m_s": 2 * float(np.ptp(u)) / duration if duration > 0 else math.nan,
            }
        )
    return pd.DataFrame(rows)
