"""Fits that hold what the data cannot identify, and their held-out errors.

A parameter the data do not identify (:func:`tmpopt.numerics.estimation.identify`) is
held at its start and the fit repeated without it, so that the value reported is the
start and the other parameters are fitted as if it were declared. The held-out error of
a model is its RMSE on each fold of the data, fitted on the rest.
"""

from __future__ import annotations

import math

import numpy as np

from tmpopt.calibration.fit import ModelFit
from tmpopt.errors import SolveError
from tmpopt.numerics.estimation import NOT_IDENTIFIED


def fit_identified(
    fitter, problem, data, effects, fit_rows=None, covariance=True, start=None, warm=None
):
    """A fit in which every parameter the data do not identify is held at its start.

    The first fit reports which parameters are not identified
    (:func:`tmpopt.numerics.estimation.identify`); where one of them moved from its start,
    the model is refitted with it held there, so that the value reported is the start and
    the other parameters are fitted without it. ``warm`` is passed to the first fit.
    """
    fit = fitter.fit(
        problem, data, effects, fit_rows=fit_rows, covariance=covariance, start=start, warm=warm
    )
    if not covariance:
        return fit
    held = unidentified_at_start(fit)
    if not held:
        return fit
    refit = fitter.fit(problem, data, effects, fit_rows=fit_rows, start=start, held=held)
    # The held parameters are reported with the refit (value = start, no interval).
    names = [*refit.names, *held]
    order = [n for n in fit.names if n in names]
    return _with_held(refit, fit, order, held)


def unidentified_at_start(fit: ModelFit) -> dict:
    """The physical parameters ``fit`` does not identify, at their starts (name -> value):
    what a refit holds."""
    return {
        name: float(start)
        for name, verdict, role, start in zip(
            fit.names, fit.identification, fit.roles, fit.starts, strict=True
        )
        if verdict == NOT_IDENTIFIED and role != "nuisance"
    }


def _with_held(refit: ModelFit, first: ModelFit, order, held) -> ModelFit:
    from dataclasses import replace

    def pick(name, attribute, default):
        if name in refit.names:
            return getattr(refit, attribute)[refit.names.index(name)]
        return default(first.names.index(name))

    def column(attribute, default):
        return np.array([pick(n, attribute, default) for n in order])

    def text(attribute):
        return tuple(pick(n, attribute, lambda i: getattr(first, attribute)[i]) for n in order)

    k = len(order)
    correlation = np.full((k, k), np.nan)
    kept = [i for i, n in enumerate(order) if n in refit.names]
    inner = [refit.names.index(order[i]) for i in kept]
    correlation[np.ix_(kept, kept)] = refit.correlation[np.ix_(inner, inner)]
    identification = tuple(
        NOT_IDENTIFIED if n in held else refit.identification[refit.names.index(n)] for n in order
    )
    return replace(
        refit,
        names=tuple(order),
        units=text("units"),
        roles=text("roles"),
        values=column("values", lambda i: held[first.names[i]]),
        ci95=column("ci95", lambda i: math.nan),
        identification=identification,
        starts=column("starts", lambda i: first.starts[i]),
        lower=column("lower", lambda i: first.lower[i]),
        upper=column("upper", lambda i: first.upper[i]),
        correlation=correlation,
    )


def cross_validation_rmse(fitter, problem, data, effects, folds, full=None) -> float:
    """The RMSE of the held-out values when each fold is fitted to the rest [the data's
    unit]; NaN without folds or when a fold's fit fails. ``full`` is the fit to all the
    data, whose optimum each fold starts from.

    A one-cycle tester log pulled beyond rest informs the upper fold limit only in the
    block of the pull. With that block held out, a fold fitted from the neutral start
    moved the limit's shift by 0.16 rad to fit the noise of the rows kept (their sum of
    squares fell by 0.05 %) and predicted the block 15x worse than the full fit, which
    declined the right effect. So each fold starts from the full fit (its ``solution``),
    and a parameter the fold's fit reports as not identified is held at its start, as in
    :func:`fit_identified` (a tester fit always reports identification; the others skip
    it in a fold).

    Where the fitter can take every fold as one checked step from the full fit's
    linearization (:meth:`~tmpopt.calibration.fitters.Fitter.linearized_held_out`: a
    video of one jump), the folds are not fitted.
    """
    if not folds.available:
        return math.nan
    if full is not None:
        linearized = fitter.linearized_held_out(problem, data, full, folds)
        if linearized is not None:
            return linearized
    squared = []
    warm = None if full is None else full.solution
    for held_out in folds.held_out:
        try:
            fit = fitter.fit(
                problem, data, effects, fit_rows=~held_out, covariance=False, warm=warm
            )
            loose = unidentified_at_start(fit)
            if loose:
                fit = fitter.fit(
                    problem, data, effects, fit_rows=~held_out, covariance=False, held=loose
                )
        except SolveError:
            return math.nan
        values = fit.residual[fitter.value_rows(data, held_out)]
        squared.append(values[np.isfinite(values)] ** 2)
    joined = np.concatenate(squared)
    return float(np.sqrt(np.mean(joined))) if joined.size else math.nan
