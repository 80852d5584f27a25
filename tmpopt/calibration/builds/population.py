"""A population from its members' estimates: random-effects mean and between-member spread.

Each built jumper ``j`` of a batch gives an estimate ``y_j`` of a parameter (its fitted
kM_scale, say) with its own standard error ``s_j``. The model is the random-effects model of
meta-analysis,

    y_j = mu + u_j + e_j,   u_j ~ N(0, tau^2) (the build's own deviation),
                            e_j ~ N(0, s_j^2) (its estimation error),

so that the raw spread of the estimates holds both ``tau`` and the estimation errors. Here
``tau^2`` is estimated by REML (restricted maximum likelihood, which the method of moments
of DerSimonian and Laird approximates), the mean by its weighted average with weights
``1 / (s_j^2 + tau^2)``. With the 5-10 members a batch usually has, intervals from the
normal approximation are too narrow:

* the mean's interval is Hartung-Knapp's: a t interval with ``k - 1`` degrees of freedom on
  the weighted residual variance;
* the interval on ``tau`` is the Q-profile interval (Viechtbauer 2007): the values of
  ``tau^2`` at which the generalised Q statistic ``sum (y_j - mu(tau^2))^2 / (s_j^2 + tau^2)``
  equals the 2.5 % and 97.5 % points of chi^2 with ``k - 1`` degrees of freedom; exact under
  the model, whatever the ``s_j``. When Q at ``tau = 0`` is below the upper point, the
  interval reaches 0: the data cannot tell the scatter from none.

The correlation between two parameters' deviations is estimated by the method of moments:
the sample covariance of the members' estimates less their mean estimation covariance.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import optimize, stats

#: The coverage of every interval.
LEVEL = 0.95


@dataclass(frozen=True)
class RandomEffects:
    """One parameter's population, estimated from ``k`` members.

    Attributes
    ----------
    mean, mean_half_width : float
        The population mean and its interval's half-width (Hartung-Knapp) [the
        parameter's unit].
    sd : float
        The between-member standard deviation ``tau`` (REML) [the parameter's unit].
    sd_low, sd_high : float
        Its Q-profile interval.
    raw_sd : float
        The sample standard deviation of the estimates (scatter and estimation error).
    mean_standard_error : float
        The root mean square of the members' own standard errors.
    k : int
        Members.
    q_statistic, q_p_value : float
        Cochran's Q at ``tau = 0`` and its p-value: the test of no scatter.
    """

    mean: float
    mean_half_width: float
    sd: float
    sd_low: float
    sd_high: float
    raw_sd: float
    mean_standard_error: float
    k: int
    q_statistic: float
    q_p_value: float

    @property
    def distinguishable(self) -> bool:
        """Whether the scatter is told apart from zero (its interval excludes 0)."""
        return self.sd_low > 0.0


def random_effects(values, standard_errors, level: float = LEVEL) -> RandomEffects:
    """The random-effects estimate of one parameter from its members' estimates.

    Parameters
    ----------
    values : array of float
        The members' estimates ``y_j`` (at least 2).
    standard_errors : array of float
        Their standard errors ``s_j`` (positive; the same unit).
    level : float
        The coverage of the intervals.

    Returns
    -------
    RandomEffects
    """
    y = np.asarray(values, float)
    v = np.asarray(standard_errors, float) ** 2
    k = y.size
    if k < 2 or v.size != k:
        raise ValueError("a population needs at least two estimates, each with its error")
    if not np.all(np.isfinite(y)) or not np.all(np.isfinite(v)) or np.any(v <= 0):
        raise ValueError("every estimate needs a finite value and a positive standard error")
    raw = float(np.std(y, ddof=1))
    # tau^2 is searched up to well past the raw variance, which bounds it for any data.
    ceiling = 10.0 * (raw**2 + float(v.max()))
    tau2 = _reml(y, v, ceiling)
    mu, weights = _weighted_mean(y, v, tau2)
    # Hartung-Knapp: the weighted residual variance, t with k - 1 degrees of freedom (never
    # narrower than the model's own variance, the usual truncation).
    spread = float(weights @ (y - mu) ** 2) / (k - 1)
    mean_se = math.sqrt(max(spread, 1.0) / float(weights.sum()))
    t = float(stats.t.ppf(0.5 + level / 2, k - 1))
    q0 = _q(y, v, 0.0)
    low, high = _q_profile(y, v, ceiling, level)
    return RandomEffects(
        mean=mu,
        mean_half_width=t * mean_se,
        sd=math.sqrt(tau2),
        sd_low=math.sqrt(low),
        sd_high=math.sqrt(high),
        raw_sd=raw,
        mean_standard_error=float(np.sqrt(v.mean())),
        k=k,
        q_statistic=q0,
        q_p_value=float(stats.chi2.sf(q0, k - 1)),
    )


def between_correlation(estimates, covariances, sds) -> np.ndarray:
    """The correlation of the members' deviations between parameters (method of moments).

    Parameters
    ----------
    estimates : array, shape (k, p)
        Each member's estimates.
    covariances : array, shape (k, p, p)
        Each member's estimation covariance.
    sds : array, shape (p,)
        The between-member standard deviations; a pair with one of them zero has no
        correlation to estimate (NaN).

    Returns
    -------
    numpy.ndarray, shape (p, p)
        Correlations in [-1, 1] (1 on the diagonal of a scattering parameter), NaN where
        the data cannot carry one.
    """
    estimates = np.asarray(estimates, float)
    between = np.cov(estimates, rowvar=False, ddof=1) - np.mean(covariances, axis=0)
    sds = np.asarray(sds, float)
    p = sds.size
    out = np.full((p, p), np.nan)
    for i in range(p):
        for j in range(p):
            if sds[i] > 0 and sds[j] > 0:
                out[i, j] = np.clip(between[i, j] / (sds[i] * sds[j]), -1.0, 1.0)
    return out


def _weighted_mean(y, v, tau2):
    weights = 1.0 / (v + tau2)
    return float(weights @ y / weights.sum()), weights


def _q(y, v, tau2) -> float:
    """The generalised Q statistic at ``tau2``."""
    mu, weights = _weighted_mean(y, v, tau2)
    return float(weights @ (y - mu) ** 2)


def _reml(y, v, ceiling) -> float:
    """The REML estimate of ``tau^2`` on ``[0, ceiling]``."""

    def negative_restricted_likelihood(tau2):
        mu, weights = _weighted_mean(y, v, tau2)
        return 0.5 * float(
            -np.log(weights).sum() + math.log(weights.sum()) + weights @ (y - mu) ** 2
        )

    found = optimize.minimize_scalar(
        negative_restricted_likelihood, bounds=(0.0, ceiling), method="bounded",
        options={"xatol": 1e-12 * ceiling},
    )  # fmt: skip
    # The bounded search never returns its end points: at the boundary 0 compare directly.
    tau2 = float(found.x)
    if negative_restricted_likelihood(0.0) <= negative_restricted_likelihood(tau2):
        return 0.0
    return tau2


def _q_profile(y, v, ceiling, level) -> tuple[float, float]:
    """The Q-profile interval of ``tau^2``; Q decreases in ``tau^2`` from Q(0)."""
    k = y.size
    upper_point = float(stats.chi2.ppf(0.5 + level / 2, k - 1))  # gives the lower limit
    lower_point = float(stats.chi2.ppf(0.5 - level / 2, k - 1))  # gives the upper limit

    def limit(point):
        if _q(y, v, 0.0) <= point:
            return 0.0
        top = ceiling
        while _q(y, v, top) > point:  # Q tends to (k - 1) s_y^2 / tau^2 -> 0
            top *= 10.0
        return float(optimize.brentq(lambda t2: _q(y, v, t2) - point, 0.0, top, xtol=1e-14))

    return limit(upper_point), limit(lower_point)
