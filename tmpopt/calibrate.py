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
from dataclasses import dataclass, replace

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
class ModelFit:
    """A least-squares fit: the parameters with 95 % confidence intervals and their
    correlation, the residual at every sample (a prediction where a sample was held
    out), and the fit's size for information criteria."""

    effects: tuple[str, ...]
    names: tuple[str, ...]
    values: np.ndarray
    ci95: np.ndarray  # half-widths
    correlation: np.ndarray
    residual_N: np.ndarray  # measured - model, at every sample
    model_N: np.ndarray
    rss: float  # over the fitted samples [N^2]
    n: int
    status: str

    @property
    def k(self) -> int:
        return len(self.values)

    @property
    def aicc(self) -> float:
        """Corrected Akaike information criterion of a Gaussian least-squares fit."""
        n, k = self.n, self.k
        return n * math.log(max(self.rss, 1e-300) / n) + 2 * k + 2 * k * (k + 1) / max(n - k - 1, 1)

    def to_frame(self) -> pd.DataFrame:
        return pd.DataFrame(
            {
                "parameter": self.names,
                "value": self.values,
                "ci95_low": self.values - self.ci95,
                "ci95_high": self.values + self.ci95,
            }
        )


def _model(problem: Problem, data: Measurements, effects):
    """The tester force at every sample as a CasADi function of the free parameters."""
    geometry, crease = problem.geometry(), problem.crease_model()
    u = data.frame.displacement_m.to_numpy()
    names = list(SCALES) + [p.name for e in effects for p in e.parameters]
    x = ca.SX.sym("x", len(names))
    theta_M0, theta_1, theta_2 = crease.theta_M0, crease.theta_1, crease.theta_2
    offset = len(SCALES)
    slices = []
    for effect in effects:
        values = x[offset : offset + len(effect.parameters)]
        slices.append(values)
        offset += len(effect.parameters)
        theta_M0, theta_1, theta_2 = effect.crease_parameters(values, theta_M0, theta_1, theta_2)
    flat = geometry.N * geometry.d * math.sin(crease.theta_M0)
    if u.max() >= flat:
        raise DataError(
            f"the data compress the bellow by up to {u.max() * 1e3:.1f} mm, beyond folding "
            f"flat for the problem's design ({flat * 1e3:.1f} mm)"
        )
    scaled = replace(
        crease,
        kM_hat=crease.kM_hat * x[0],
        kS_hat=crease.kS_hat * x[1],
        theta_M0=theta_M0,
        theta_1=theta_1,
        theta_2=theta_2,
    )
    # fmax keeps s inside (0, 1) while a rest-angle shift is being explored.
    s = ca.fmax(ca.sin(theta_M0) - ca.DM(u) / (geometry.N * geometry.d), 1e-3)
    elastic = tmp.ForceLaw(geometry, scaled).force(s)
    rate = data.compression_rate_m_s
    force = elastic
    for effect, values in zip(effects, slices, strict=True):
        force = force + effect.force_term(values, elastic, rate, np.sign(rate))
    free = set(problem.calibrate.free)
    bounds = [SCALE_BOUNDS if name in free else (1.0, 1.0) for name in SCALES] + [
        (p.lower, p.upper) for e in effects for p in e.parameters
    ]
    starts = [1.0] * len(SCALES) + [p.start for e in effects for p in e.parameters]
    return tuple(names), x, force, np.array(bounds), np.array(starts)


def fit_model(problem: Problem, data: Measurements, effects=(), fit_rows=None) -> ModelFit:
    """Least-squares fit of the crease scales and the effects' parameters to tester cycles.

    Parameters
    ----------
    problem : Problem
    data : Measurements
        Tester cycles.
    effects : sequence of tmpopt.effects.Effect
    fit_rows : boolean array, optional
        The samples to fit (default all); the residual is reported at every sample.

    Raises
    ------
    DataError
        When the data are not tester cycles or compress beyond the model's domain.
    SolveError
        When IPOPT does not converge.
    """
    if data.kind != "tester_cycles":
        raise DataError(f"{data.path}: the baseline fit takes tester cycles, not {data.kind}")
    effects = tuple(effects)
    for effect in effects:
        if data.kind not in effect.applies_to:
            raise DataError(f"{effect.name} does not apply to {data.kind}")
    measured = data.frame.force_N.to_numpy()
    names, x, force, bounds, starts = _model(problem, data, effects)
    rows = np.ones(len(measured), bool) if fit_rows is None else np.asarray(fit_rows, bool)
    if not (bounds[:, 0] < bounds[:, 1]).any():
        # Nothing to fit (calibrate.free is empty and no effect): the declared model as is.
        model = np.asarray(ca.Function("model", [x], [force])(starts)).ravel()
        r = measured - model
        return ModelFit(
            (),
            (),
            np.zeros(0),
            np.zeros(0),
            np.zeros((0, 0)),
            r,
            model,
            float(r[rows] @ r[rows]),
            int(rows.sum()),
            "nothing to fit",
        )
    residual = ca.DM(measured[rows]) - force[np.flatnonzero(rows).tolist()]
    solver = ca.nlpsol(
        "calibration_fit",
        "ipopt",
        {"x": x, "f": 0.5 * ca.sumsqr(residual)},
        {
            "print_time": False,
            "ipopt": {"print_level": 0, "sb": "yes", "tol": 1e-12, "max_iter": 500},
        },
    )
    solution = solver(x0=starts, lbx=bounds[:, 0], ubx=bounds[:, 1])
    status = solver.stats()["return_status"]
    if status not in ("Solve_Succeeded", "Solved_To_Acceptable_Level"):
        raise SolveError(f"the calibration fit ({', '.join(names)}) did not converge: {status}")
    # Report only what was fitted: a scale fixed by calibrate.free is not a parameter.
    keep = np.flatnonzero(bounds[:, 0] < bounds[:, 1])
    values = np.asarray(solution["x"]).ravel()
    model_fn = ca.Function("model", [x], [force, ca.jacobian(force, x)])
    model, jacobian = (np.asarray(v) for v in model_fn(values))
    jacobian, values, names = jacobian[:, keep], values[keep], tuple(names[i] for i in keep)
    model = model.ravel()
    r = measured - model
    dof = max(int(rows.sum()) - len(values), 1)
    rss = float(r[rows] @ r[rows])
    J = jacobian[rows]
    try:
        covariance = (rss / dof) * np.linalg.inv(J.T @ J)
        sd = np.sqrt(np.clip(np.diag(covariance), 0, None))
        correlation = covariance / np.outer(np.where(sd > 0, sd, 1), np.where(sd > 0, sd, 1))
    except np.linalg.LinAlgError:  # a parameter the data do not determine at all
        sd = np.full(len(values), np.inf)
        correlation = np.full((len(values), len(values)), np.nan)
    return ModelFit(
        effects=tuple(e.name for e in effects),
        names=names,
        values=values,
        ci95=stats.t.ppf(0.975, dof) * sd,
        correlation=correlation,
        residual_N=r,
        model_N=model,
        rss=rss,
        n=int(rows.sum()),
        status=status,
    )


def fit_baseline(problem: Problem, data: Measurements) -> ModelFit:
    """The declared model with its crease-stiffness scales free (no effect added)."""
    return fit_model(problem, data)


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
    velocity = data.compression_rate_m_s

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


# --- which effect is missing -----------------------------------------------------------------

#: Evidence needed to add an effect: AICc lower by at least this much (decisive on the usual
#: scale, a likelihood ratio above e^5) and a held-out-cycle RMSE lower by this fraction.
AICC_MARGIN = 10.0
CV_GAIN = 0.10
#: Parameters correlated more strongly than this cannot be told apart by the data.
CONFOUNDED = 0.95


def cross_validation_rmse(problem: Problem, data: Measurements, effects=()) -> float:
    """RMSE on each cycle when fitted to all the others (leave one cycle out) [N]."""
    cycles = data.groups
    if len(cycles) < 2:
        return math.nan
    squared = []
    for cycle in cycles:
        held_out = (data.frame.cycle == cycle).to_numpy()
        fit = fit_model(problem, data, effects, fit_rows=~held_out)
        squared.append(fit.residual_N[held_out] ** 2)
    return float(np.sqrt(np.mean(np.concatenate(squared))))


@dataclass(frozen=True)
class Candidate:
    """One candidate effect tried on top of the effects selected before it."""

    round: int
    effect: str
    fit: ModelFit | None
    delta_aicc: float
    cv_rmse_N: float
    decisive: bool
    confounded_with: tuple[str, ...]
    message: str


@dataclass(frozen=True)
class Selection:
    """The outcome of forward selection: the baseline, every candidate, the final model."""

    baseline: ModelFit
    baseline_cv_rmse_N: float
    candidates: tuple[Candidate, ...]
    final: ModelFit
    final_cv_rmse_N: float
    notes: tuple[str, ...]

    @property
    def selected(self) -> tuple[str, ...]:
        return self.final.effects

    def candidates_frame(self) -> pd.DataFrame:
        return pd.DataFrame(
            [
                {
                    "round": c.round,
                    "effect": c.effect,
                    "delta_aicc": c.delta_aicc,
                    "cv_rmse_N": c.cv_rmse_N,
                    "decisive": c.decisive,
                    "confounded_with": " ".join(c.confounded_with),
                    "parameters": ""
                    if c.fit is None
                    else "; ".join(
                        f"{n} = {v:.4g} +- {h:.2g}"
                        for n, v, h in zip(c.fit.names, c.fit.values, c.fit.ci95, strict=True)
                    ),
                    "message": c.message,
                }
                for c in self.candidates
            ]
        )


def select_effects(
    problem: Problem, data: Measurements, candidates=None, max_effects: int = 2
) -> Selection:
    """Forward selection of the effects the declared model lacks.

    In each round every applicable candidate is added in turn to the effects selected
    so far and refitted. A candidate is decisive when the AICc falls by at least
    :data:`AICC_MARGIN` and the leave-one-cycle-out RMSE by at least :data:`CV_GAIN`.
    The most decisive one is selected, unless its parameters are correlated beyond
    :data:`CONFOUNDED` with the others', in which case the data cannot tell them apart
    and the report says so instead of claiming either. None is selected when none is
    decisive.
    """
    from tmpopt.effects import LIBRARY

    pool = [LIBRARY[name] for name in (candidates or LIBRARY)]
    pool = [e for e in pool if data.kind in e.applies_to]
    baseline = fit_model(problem, data)
    current, current_cv = baseline, cross_validation_rmse(problem, data)
    chosen: list = []
    tried: list[Candidate] = []
    notes: list[str] = []
    for round_ in range(1, max_effects + 1):
        results = []
        for effect in (e for e in pool if e not in chosen):
            try:
                fit = fit_model(problem, data, [*chosen, effect])
                cv = cross_validation_rmse(problem, data, [*chosen, effect])
            except SolveError as exc:
                tried.append(
                    Candidate(round_, effect.name, None, math.nan, math.nan, False, (), str(exc))
                )
                continue
            delta = fit.aicc - current.aicc
            better_cv = math.isnan(current_cv) or cv <= (1 - CV_GAIN) * current_cv
            decisive = delta <= -AICC_MARGIN and better_cv
            new = range(fit.k - len(effect.parameters), fit.k)
            confounded = sorted(
                {
                    fit.names[j]
                    for i in new
                    for j in range(fit.k)
                    if j not in new and abs(fit.correlation[i, j]) > CONFOUNDED
                }
            )
            message = (
                "decisive"
                if decisive
                else f"not decisive (delta AICc {delta:.1f}, held-out RMSE {cv:.4g} N vs "
                f"{current_cv:.4g} N)"
            )
            candidate = Candidate(
                round_, effect.name, fit, delta, cv, decisive, tuple(confounded), message
            )
            tried.append(candidate)
            results.append((candidate, effect))
        decisive = [r for r in results if r[0].decisive]
        if not decisive:
            if round_ == 1:
                notes.append("no candidate effect is supported decisively: none selected")
            break
        best, effect = min(decisive, key=lambda r: r[0].delta_aicc)
        if best.confounded_with:
            notes.append(
                f"{best.effect} improves the fit decisively but is confounded with "
                f"{', '.join(best.confounded_with)} (correlation above {CONFOUNDED}): these data "
                "cannot tell them apart, so neither is claimed"
            )
            break
        chosen.append(effect)
        current, current_cv = best.fit, best.cv_rmse_N
    return Selection(
        baseline,
        cross_validation_rmse(problem, data),
        tuple(tried),
        current,
        current_cv,
        tuple(notes),
    )
