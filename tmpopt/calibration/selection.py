"""Closing the loop with measured data (Section 3.4): fit, residual, effect selection.

* :func:`fit_cycles` fits the declared force law (and candidate effects) to a
  compression tester's log by least squares, one CasADi NLP solved by IPOPT; the
  model is algebraic in the parameters, so its Jacobian gives the intervals.
  :func:`fit_model` dispatches to it, to the trajectory fit
  (:mod:`tmpopt.trajectory_fit`) or to the summary fit (:mod:`tmpopt.summary_fit`).
* :func:`residual_report` examines a residual for what the model lacks: whiteness
  (Ljung-Box), correlation with the velocity and its sign, with the compression or
  height and with the cycle or trial, loading against unloading;
  :func:`cycle_efficiency` gives the energy per cycle (eta, Eq. 3.1).
* :func:`select_effects` tries the library's candidate effects
  (:mod:`tmpopt.effects`) by forward selection, claiming one only on decisive,
  unconfounded evidence and saying so when the residual is still not noise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import casadi as ca
import numpy as np
import pandas as pd
from scipy import stats

from tmpopt.calibration.data import Measurements
from tmpopt.calibration.effects import SCALES, parameter_layout
from tmpopt.errors import DataError, SolveError
from tmpopt.model import forcelaw
from tmpopt.model.problem import Problem
from tmpopt.numerics.estimation import ModelFit, implicit_covariance, intervals
from tmpopt.runtime.parallel import run_tasks
from tmpopt.runtime.progress import silent


def _model(problem: Problem, data: Measurements, effects):
    """The tester force at every sample as a CasADi function of the free parameters."""
    geometry, crease = problem.geometry(), problem.crease_model()
    u = data.frame.displacement_m.to_numpy()
    layout = parameter_layout(problem, effects)
    x = ca.SX.sym("x", len(layout.names))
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
    elastic = forcelaw.ForceLaw(geometry, scaled).force(s)
    rate = data.compression_rate_m_s
    force = elastic
    for effect, values in zip(effects, slices, strict=True):
        force = force + effect.force_term(values, elastic, ca.DM(-rate), ca.DM(-np.sign(rate)))
    return layout, x, force


def fit_cycles(problem: Problem, data: Measurements, effects=(), fit_rows=None) -> ModelFit:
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
    from tmpopt.calibration.effects import check_applicable

    effects = check_applicable(data, "tester_cycles", "a tester-cycle fit", effects)
    measured = data.frame.force_N.to_numpy()
    layout, x, force = _model(problem, data, effects)
    bounds, starts = layout.bounds, layout.neutral
    rows = np.ones(len(measured), bool) if fit_rows is None else np.asarray(fit_rows, bool)
    if not (bounds[:, 0] < bounds[:, 1]).any():
        # Nothing to fit (calibrate.free is empty and no effect): the declared model as is.
        model = np.asarray(ca.Function("model", [x], [force])(starts)).ravel()
        r = measured - model
        return ModelFit(
            effects=(),
            names=(),
            values=np.zeros(0),
            ci95=np.zeros(0),
            correlation=np.zeros((0, 0)),
            residual=r,
            model=model,
            rss=float(r[rows] @ r[rows]),
            n=int(rows.sum()),
            status="nothing to fit",
            unit="N",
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
        label = ", ".join(layout.names)
        raise SolveError(f"the calibration fit ({label}) did not converge: {status}")
    # Report only what was fitted: a scale fixed by calibrate.free is not a parameter.
    keep = np.flatnonzero(bounds[:, 0] < bounds[:, 1])
    values = np.asarray(solution["x"]).ravel()
    model_fn = ca.Function("model", [x], [force, ca.jacobian(force, x)])
    model, jacobian = (np.asarray(v) for v in model_fn(values))
    jacobian, values = jacobian[:, keep], values[keep]
    model = model.ravel()
    r = measured - model
    rss = float(r[rows] @ r[rows])
    n = int(rows.sum())
    covariance = implicit_covariance(jacobian[rows], None, range(len(values)), (), rss, n)
    ci95, correlation = intervals(covariance, n - len(values))
    return ModelFit(
        effects=tuple(e.name for e in effects),
        names=tuple(layout.names[i] for i in keep),
        values=values,
        ci95=ci95,
        correlation=correlation,
        residual=r,
        model=model,
        rss=rss,
        n=n,
        status=status,
        unit="N",
        units=tuple(layout.units[i] for i in keep),
    )


def fit_model(
    problem: Problem, data: Measurements, effects=(), fit_rows=None, covariance=True, start=None
):
    """Least-squares fit of the declared model plus ``effects`` to any measured data.

    Tester cycles are fitted by :func:`fit_cycles`, jump trajectories by
    :func:`tmpopt.trajectory_fit.fit_trajectories`, jump summaries by
    :func:`tmpopt.summary_fit.fit_summaries`. ``start`` (parameter name -> value, from a
    smaller model) is a first starting point where the fit has several.
    """
    if data.kind == "tester_cycles":
        return fit_cycles(problem, data, effects, fit_rows)
    if data.kind == "jump_trajectories":
        from tmpopt.calibration.trajectories import fit_trajectories

        return fit_trajectories(problem, data, effects, fit_rows, covariance, start)
    from tmpopt.calibration.summaries import fit_summaries

    return fit_summaries(problem, data, effects, fit_rows)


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


def residual_report(data: Measurements, residual: np.ndarray) -> dict[str, float]:
    """Statistics of a residual that point to a missing effect (units of the data).

    Returns
    -------
    dict
        ``rmse`` and ``nrmse`` (over the measured range), ``ljung_box_q`` and
        ``ljung_box_p`` (10 lags, on the whole series), and correlations:

        * tester cycles: with the compression rate (``corr_velocity``: viscous), its
          sign (``corr_velocity_sign``: hysteresis or friction), the compression
          (``corr_displacement``: a stiffness shape the model lacks), the cycle
          (``corr_cycle``: drift or rate), and the mean residual loading and unloading.
        * trajectories: the residual of the bellow height (y2 - y1) with its rate of
          extension, the rate's sign, the height itself, and the trial; and the mean
          height residual while extending and while compressing.
        * summaries: the RMSE of air-time [s] and clearance [m] separately.
    """
    r = np.asarray(residual, float)
    frame = data.frame
    if data.kind == "jump_summaries":
        n = len(frame)
        airtime, clearance = r[:n], r[n:]
        return {
            "rmse": float(np.sqrt(np.mean(r**2))),
            "rmse_airtime_s": float(np.sqrt(np.mean(airtime**2))),
            "rmse_clearance_m": float(np.sqrt(np.mean(clearance**2))),
        }

    def corr(x, a):
        a = np.asarray(a, float)
        ok = np.isfinite(x) & np.isfinite(a)
        if ok.sum() < 3 or np.std(a[ok]) == 0 or np.std(x[ok]) == 0:
            return 0.0
        return float(np.corrcoef(x[ok], a[ok])[0, 1])

    def mean_where(x, mask):
        mask = mask & np.isfinite(x)
        return float(np.mean(x[mask])) if mask.any() else math.nan

    if data.kind == "tester_cycles":
        velocity = data.compression_rate_m_s
        q, p = ljung_box(r)
        phase = frame.phase.to_numpy()
        rmse = float(np.sqrt(np.mean(r**2)))
        return {
            "rmse": rmse,
            "nrmse": rmse / (float(np.ptp(frame.force_N)) or 1.0),
            "ljung_box_q": q,
            "ljung_box_p": p,
            "corr_velocity": corr(r, velocity),
            "corr_velocity_sign": corr(r, np.sign(velocity)),
            "corr_displacement": corr(r, frame.displacement_m),
            "corr_cycle": corr(r, frame.cycle),
            "mean_residual_loading_N": mean_where(r, phase == "loading"),
            "mean_residual_unloading_N": mean_where(r, phase == "unloading"),
        }
    n = len(frame)
    height_residual = r[n:] - r[:n]
    height = (frame.y2_m - frame.y1_m).to_numpy()
    rate = np.zeros(n)
    for _, part in frame.groupby("trial", sort=False):
        rows = frame.index.get_indexer(part.index)
        rate[rows] = np.gradient(height[rows], part.time_s.to_numpy())
    finite = r[np.isfinite(r)]
    q, p = ljung_box(height_residual[np.isfinite(height_residual)])
    rmse = float(np.sqrt(np.mean(finite**2)))
    return {
        "rmse": rmse,
        "nrmse": rmse / (float(np.ptp(frame.y2_m)) or 1.0),
        "ljung_box_q": q,
        "ljung_box_p": p,
        "corr_velocity": corr(height_residual, rate),
        "corr_velocity_sign": corr(height_residual, np.sign(rate)),
        "corr_height": corr(height_residual, height),
        "corr_trial": corr(height_residual, frame.trial),
        "mean_height_residual_extending_m": mean_where(height_residual, rate > 0),
        "mean_height_residual_compressing_m": mean_where(height_residual, rate < 0),
    }


# --- which effect is missing -----------------------------------------------------------------

#: Evidence needed to add an effect: AICc lower by at least this much (decisive on the usual
#: scale, a likelihood ratio above e^5) and a held-out-cycle RMSE lower by this fraction.
AICC_MARGIN = 10.0
CV_GAIN = 0.10
#: Parameters correlated more strongly than this cannot be told apart by the data.
CONFOUNDED = 0.95


def _group_column(data: Measurements) -> str:
    return "cycle" if data.kind == "tester_cycles" else "trial"


def _value_rows(data: Measurements, rows: np.ndarray) -> np.ndarray:
    """A per-row mask as a mask of the fitted values (trajectories: y1 rows, then y2)."""
    return np.concatenate([rows, rows]) if data.kind == "jump_trajectories" else rows


def cross_validation_rmse(problem: Problem, data: Measurements, effects=()) -> float:
    """RMSE on each cycle or trial when fitted to all the others (leave one out), in the
    data's unit; NaN with a single cycle or trial."""
    groups = data.groups
    if len(groups) < 2:
        return math.nan
    column = _group_column(data)
    squared = []
    for group in groups:
        held_out = (data.frame[column] == group).to_numpy()
        fit = fit_model(problem, data, effects, fit_rows=~held_out, covariance=False)
        values = fit.residual[_value_rows(data, held_out)]
        squared.append(values[np.isfinite(values)] ** 2)
    return float(np.sqrt(np.mean(np.concatenate(squared))))


@dataclass(frozen=True)
class Candidate:
    """One candidate effect tried on top of the effects selected before it."""

    round: int
    effect: str
    fit: ModelFit | None
    delta_aicc: float
    cv_rmse: float
    decisive: bool
    confounded_with: tuple[str, ...]
    message: str


@dataclass(frozen=True)
class Selection:
    """The outcome of forward selection: the baseline, every candidate, the final model."""

    baseline: ModelFit
    baseline_cv_rmse: float
    candidates: tuple[Candidate, ...]
    final: ModelFit
    final_cv_rmse: float
    notes: tuple[str, ...]
    consistent_with_noise: bool = True
    whiteness_test: str = ""

    @property
    def selected(self) -> tuple[str, ...]:
        return self.final.effects


def residual_consistent_with_noise(data: Measurements, fit: ModelFit) -> tuple[bool, str]:
    """Whether a fit's residual looks like measurement noise, and the test that says so.

    Tester cycles and trajectories: the Ljung-Box test (10 lags) on each cycle's or
    trial's residual series (y1 and y2 separately for trajectories), Bonferroni-combined,
    at the 1 % level. Jump summaries: the chi-square test of the residuals in standard
    errors at the 1 % level (a summary has no time series).
    """
    if data.kind == "jump_summaries":
        dof = max(fit.n - fit.k, 1)
        p = float(stats.chi2.sf(fit.rss, dof))
        return p >= 0.01, f"chi-square {fit.rss:.3g} on {dof} dof, p = {p:.3g}"
    column = _group_column(data)
    series = []
    n_rows = len(data.frame)
    for group in data.groups:
        rows = np.flatnonzero((data.frame[column] == group).to_numpy())
        offsets = (0, n_rows) if data.kind == "jump_trajectories" else (0,)
        for offset in offsets:
            r = fit.residual[rows + offset]
            series.append(r[np.isfinite(r)])
    p_values = [ljung_box(r)[1] for r in series if r.size > 11]
    if not p_values:
        return True, "too few samples for a whiteness test"
    p = min(1.0, min(p_values) * len(p_values))
    return p >= 0.01, f"Ljung-Box (10 lags) over {len(p_values)} series, Bonferroni p = {p:.3g}"


def _nuisance(name: str) -> bool:
    return name.startswith("release_height_trial_")


def _parameter_columns(fit: ModelFit, effect) -> list[int]:
    return [fit.names.index(p.name) for p in effect.parameters if p.name in fit.names]


def _candidate_task(task):
    """Fit one candidate model and its cross-validation (a task for parallel workers)."""
    problem, data, effects, start = task
    try:
        fit = fit_model(problem, data, effects, start=start)
        return fit, cross_validation_rmse(problem, data, effects), ""
    except SolveError as exc:
        return None, math.nan, str(exc)


class _CandidateBar:
    """A run_tasks progress bar that advances the selection's one bar, naming the fit."""

    def __init__(self, bar, round_, effects):
        self._bar, self._round, self._effects, self._done = bar, round_, effects, 0

    def __call__(self, description, total):
        return self

    def update(self, n=1):
        self._done += n
        self._bar.set_postfix_str(f"round {self._round}: {self._done}/{len(self._effects)}")
        self._bar.update(n)

    def set_postfix_str(self, text):
        self._bar.set_postfix_str(text)

    def close(self):
        pass


def select_effects(
    problem: Problem,
    data: Measurements,
    candidates=None,
    max_effects: int = 2,
    progress=None,
    workers: int = 1,
) -> Selection:
    """Forward selection of the effects the declared model lacks.

    In each round every applicable candidate is added in turn to the effects selected
    so far and refitted. A candidate is decisive when the AICc falls by at least
    :data:`AICC_MARGIN` and, where there are several cycles or trials, the
    leave-one-out RMSE by at least :data:`CV_GAIN`. The most decisive one is selected,
    unless its parameters are correlated beyond :data:`CONFOUNDED` with the others',
    in which case the data cannot tell them apart and the report says so instead of
    claiming either. None is selected when none is decisive. A candidate that would
    leave no degree of freedom (jump summaries have two values a row) is not tried.

    A second round is only run when the first left a residual that is not noise (or a
    rival to resolve).

    Parameters
    ----------
    progress : tmpopt.runtime.progress.ProgressFactory, optional
        One bar over the fits (their number is not known in advance).
    workers : int
        Processes over the candidates of a round.
    """
    from tmpopt.calibration.effects import LIBRARY

    pool = [LIBRARY[name] for name in (candidates or LIBRARY)]
    pool = [e for e in pool if data.kind in e.applies_to]
    baseline = fit_model(problem, data)
    bar = (progress or silent)("fits", None)
    bar.set_postfix_str("baseline")
    bar.update()
    baseline_cv = cross_validation_rmse(problem, data)
    current, current_cv = baseline, baseline_cv
    chosen: list = []
    tried: list[Candidate] = []
    notes: list[str] = []
    rival, previous = None, (current, current_cv)
    for round_ in range(1, max_effects + 1):
        if round_ > 1 and rival is None and residual_consistent_with_noise(data, current)[0]:
            break  # nothing left for another effect to explain
        results = []
        todo = []
        for effect in (e for e in pool if e not in chosen):
            if current.k + len(effect.parameters) >= current.n:
                tried.append(
                    Candidate(
                        round_, effect.name, None, math.nan, math.nan, False, (),
                        f"not identifiable: {current.k + len(effect.parameters)} parameters "
                        f"for {current.n} measured values",
                    )
                )  # fmt: skip
                continue
            todo.append(effect)
        # From round 2 a candidate also starts at the current model's optimum, so that it
        # is never worse than the model it extends; in round 1 the baseline's optimum adds
        # little to the neutral start and would double the fits' time.
        start = (
            dict(zip(current.names, map(float, current.values), strict=True))
            if round_ > 1
            else None
        )
        tasks = [(problem, data, (*chosen, effect), start) for effect in todo]
        outcomes = run_tasks(
            _candidate_task,
            tasks,
            workers=workers,
            progress=_CandidateBar(bar, round_, todo),
        )
        for effect, (fit, cv, error) in zip(todo, outcomes, strict=True):
            if fit is None:
                tried.append(
                    Candidate(round_, effect.name, None, math.nan, math.nan, False, (), error)
                )
                continue
            delta = fit.aicc - current.aicc
            better_cv = math.isnan(current_cv) or cv <= (1 - CV_GAIN) * current_cv
            decisive = delta <= -AICC_MARGIN and better_cv
            new = _parameter_columns(fit, effect)
            # Confounding with the declared free parameters or another effect; a trial's
            # release height is a measured initial condition, not a rival explanation.
            rivals = [j for j in range(fit.k) if j not in new and not _nuisance(fit.names[j])]
            confounded = sorted(
                {
                    fit.names[j]
                    for i in new
                    for j in rivals
                    if abs(fit.correlation[i, j]) > CONFOUNDED
                }
            )
            message = (
                "decisive"
                if decisive
                else f"not decisive (delta AICc {delta:.1f}, held-out RMSE {cv:.4g} {fit.unit} "
                f"vs {current_cv:.4g} {fit.unit})"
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
        decisive.sort(key=lambda r: r[0].delta_aicc)
        best, effect = decisive[0]
        if best.confounded_with:
            notes.append(
                f"{best.effect} improves the fit decisively but is confounded with "
                f"{', '.join(best.confounded_with)} (correlation above {CONFOUNDED}): these data "
                "cannot tell them apart, so neither is claimed"
            )
            break
        close = [r for r in decisive[1:] if r[0].delta_aicc - best.delta_aicc < AICC_MARGIN]
        rival = close[0][0].effect if close else None
        previous = (current, current_cv)
        chosen.append(effect)
        current, current_cv = best.fit, best.cv_rmse
    if rival is not None:
        # The last effect chosen had a rival nearly as good, and no later round found a
        # decisive addition to it (or had no round left to try): the data cannot say
        # which of the two it is. One place for every way the loop ends.
        dropped = chosen.pop()
        notes.append(
            f"{dropped.name} and {rival} explain the data about equally well (AICc within "
            f"{AICC_MARGIN:g} of each other) and neither was decisively improved on: these "
            "data cannot tell them apart, so neither is claimed"
        )
        current, current_cv = previous
    for c in tried:
        declared = [n for n in c.confounded_with if n in SCALES]
        if c.round == 1 and not c.decisive and declared and c.effect not in current.effects:
            notes.append(
                f"{c.effect} cannot be told apart from {', '.join(declared)} in these data "
                f"(correlation above {CONFOUNDED}): a change in it would look like a change in "
                "the crease stiffness"
            )
    consistent, test = residual_consistent_with_noise(data, current)
    undecided = any("neither is claimed" in note for note in notes)
    if not consistent and undecided:
        notes.append(
            f"the residual of the final model is not consistent with noise ({test}): an effect "
            "is missing, but these data cannot say which (see above)"
        )
    elif not consistent:
        notes.append(
            f"the residual of the final model is not consistent with noise ({test}): the data "
            "hold an effect the library does not describe"
            + (f"; {', '.join(e.name for e in chosen)} only partly explain it" if chosen else "")
        )
    bar.close()
    return Selection(
        baseline, baseline_cv, tuple(tried), current, current_cv, tuple(notes), consistent, test
    )
