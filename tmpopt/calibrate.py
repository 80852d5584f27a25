"""Calibration against tester cycles: the baseline least-squares fit and its residuals.

The first part of closing the loop with measured data (Section 3.4): the declared
force law of the problem, with scale factors on kM_hat and kS_hat free, is fitted
to a compression tester's force-displacement log by least squares, as one CasADi
NLP solved by IPOPT (the model is symbolic in the scales, so the fit is exact and
its Jacobian gives the confidence intervals). The residual is then examined for
what the model lacks: whiteness (Ljung-Box), correlation with the velocity and its
sign, with the compression and with the cycle, loading against unloading, and the
energy per cycle (the efficiency eta of Eq. 3.1).

The library of candidate effects and their selection build on this.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np
import pandas as pd
from scipy import stats

from tmpopt import tmp
from tmpopt.data import Measurements
from tmpopt.errors import DataError, SolveError
from tmpopt.problem import Problem

#: Free parameters of the baseline fit: multipliers of the declared crease stiffness.
SCALES = ("kM_scale", "kS_scale")
SCALE_BOUNDS = (0.01, 100.0)


@dataclass(frozen=True)
class BaselineFit:
    """The fitted scales with 95 % confidence intervals, and the residual."""

    names: tuple[str, ...]
    values: np.ndarray
    ci95: np.ndarray  # half-widths
    correlation: np.ndarray
    residual_N: np.ndarray  # measured - model
    model_N: np.ndarray
    status: str

    def to_frame(self) -> pd.DataFrame:
        return pd.DataFrame(
            {
                "parameter": self.names,
                "value": self.values,
                "ci95_low": self.values - self.ci95,
                "ci95_high": self.values + self.ci95,
            }
        )


def _model(problem: Problem, displacements_m: np.ndarray):
    """The force at the measured compressions as a CasADi function of the two scales."""
    geometry, crease = problem.geometry(), problem.crease_model()
    scales = ca.SX.sym("scales", 2)
    scaled = tmp.Crease(
        crease.kM_hat * scales[0],
        crease.kS_hat * scales[1],
        crease.theta_M0,
        crease.theta_1,
        crease.theta_2,
        crease.main_fold_factor,
        crease.stiffening,
    )
    s = math.sin(crease.theta_M0) - displacements_m / (geometry.N * geometry.d)
    if np.any(s <= 0):
        flat = geometry.N * geometry.d * math.sin(crease.theta_M0)
        raise DataError(
            f"the data compress the bellow by up to {displacements_m.max() * 1e3:.1f} mm, beyond "
            f"folding flat for the problem's design ({flat * 1e3:.1f} mm)"
        )
    force = tmp.ForceLaw(geometry, scaled).force(ca.DM(s))
    return scales, force


def fit_baseline(problem: Problem, data: Measurements) -> BaselineFit:
    """Least-squares fit of the crease-stiffness scales to tester cycles.

    Raises
    ------
    DataError
        When the data are not tester cycles or compress beyond the model's domain.
    SolveError
        When IPOPT does not converge.
    """
    if data.kind != "tester_cycles":
        raise DataError(f"{data.path}: the baseline fit takes tester cycles, not {data.kind}")
    u = data.frame.displacement_m.to_numpy()
    measured = data.frame.force_N.to_numpy()
    scales, force = _model(problem, u)
    residual = ca.DM(measured) - force
    solver = ca.nlpsol(
        "baseline_fit",
        "ipopt",
        {"x": scales, "f": 0.5 * ca.sumsqr(residual)},
        {"print_time": False, "ipopt": {"print_level": 0, "sb": "yes", "tol": 1e-12}},
    )
    solution = solver(x0=[1.0, 1.0], lbx=SCALE_BOUNDS[0], ubx=SCALE_BOUNDS[1])
    status = solver.stats()["return_status"]
    if status not in ("Solve_Succeeded", "Solved_To_Acceptable_Level"):
        raise SolveError(f"the baseline fit did not converge: {status}")
    values = np.asarray(solution["x"]).ravel()
    model_fn = ca.Function("model", [scales], [force, ca.jacobian(force, scales)])
    model, jacobian = (np.asarray(v) for v in model_fn(values))
    model = model.ravel()
    r = measured - model
    dof = max(len(r) - len(values), 1)
    sigma2 = float(r @ r) / dof
    covariance = sigma2 * np.linalg.inv(jacobian.T @ jacobian)
    sd = np.sqrt(np.diag(covariance))
    return BaselineFit(
        names=SCALES,
        values=values,
        ci95=stats.t.ppf(0.975, dof) * sd,
        correlation=covariance / np.outer(sd, sd),
        residual_N=r,
        model_N=model,
        status=status,
    )


def ljung_box(residual: np.ndarray, lags: int = 10) -> tuple[float, float]:
    """Ljung-Box statistic Q and its p-value for ``lags`` autocorrelations (white: p large)."""
    x = np.asarray(residual, float) - np.mean(residual)
    n = x.size
    denominator = float(x @ x)
    if denominator == 0.0:
        return 0.0, 1.0
    lags = min(lags, n - 1)
    rho = np.array([float(x[k:] @ x[:-k]) / denominator for k in range(1, lags + 1)])
    q = n * (n + 2) * float(np.sum(rho**2 / (n - np.arange(1, lags + 1))))
    return q, float(stats.chi2.sf(q, lags))


def cycle_efficiency(data: Measurements) -> pd.DataFrame:
    """Energy returned over energy stored per cycle (eta, Eq. 3.1): the area under the
    unloading curve over the area under the loading curve."""
    rows = []
    for cycle, part in data.frame.groupby("cycle", sort=True):
        u, F = part.displacement_m.to_numpy(), part.force_N.to_numpy()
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


def residual_report(data: Measurements, residual_N: np.ndarray) -> dict[str, float]:
    """Statistics of a tester-cycle residual that point to a missing effect.

    Returns
    -------
    dict
        ``rmse_N``, ``nrmse`` (over the measured force range), ``ljung_box_q`` and
        ``ljung_box_p`` (10 lags), and the correlation of the residual with the
        velocity (``corr_velocity``), its sign (``corr_velocity_sign``: hysteresis or
        friction), the compression (``corr_displacement``: a stiffness shape the model
        lacks) and the cycle index (``corr_cycle``: drift or rate), and the mean
        residual when loading and unloading [N].
    """
    frame = data.frame
    r = np.asarray(residual_N, float)
    velocity = np.concatenate(
        [
            np.gradient(part.displacement_m.to_numpy(), part.time_s.to_numpy())
            if len(part) > 1
            else np.zeros(len(part))
            for _, part in frame.groupby("cycle", sort=False)
        ]
    )
    order = np.concatenate([part.index for _, part in frame.groupby("cycle", sort=False)])
    velocity = pd.Series(velocity, index=order).loc[frame.index].to_numpy()

    def corr(a):
        a = np.asarray(a, float)
        return float(np.corrcoef(r, a)[0, 1]) if np.std(a) > 0 and np.std(r) > 0 else 0.0

    q, p = ljung_box(r)
    force_range = float(np.ptp(frame.force_N)) or 1.0
    phase = frame.phase.to_numpy()
    return {
        "rmse_N": float(np.sqrt(np.mean(r**2))),
        "nrmse": float(np.sqrt(np.mean(r**2))) / force_range,
        "ljung_box_q": q,
        "ljung_box_p": p,
        "corr_velocity": corr(velocity),
        "corr_velocity_sign": corr(np.sign(velocity)),
        "corr_displacement": corr(frame.displacement_m),
        "corr_cycle": corr(frame.cycle),
        "mean_residual_loading_N": float(np.mean(r[phase == "loading"]))
        if (phase == "loading").any()
        else math.nan,
        "mean_residual_unloading_N": float(np.mean(r[phase == "unloading"]))
        if (phase == "unloading").any()
        else math.nan,
    }
