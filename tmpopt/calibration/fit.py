"""What every calibration fit returns: :class:`ModelFit`.

Every number in it is finite or NaN, and a NaN always comes with a reason
(:meth:`ModelFit.ci_reason`): a parameter on its bound, one the data do not identify.
The report turns a NaN into ``null`` and the reason; no table ever shows ``inf``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from tmpopt.calibration.layout import NUISANCE
from tmpopt.numerics.estimation import (
    ESTIMATED,
    LOWER_BOUND,
    NOT_IDENTIFIED,
    UPPER_BOUND,
    identify,
    intervals,
)


@dataclass(frozen=True)
class ModelFit:
    """A least-squares fit of a model to measurements.

    Attributes
    ----------
    effects : tuple of str
        The candidate effects in the model (empty for the baseline).
    names, units, roles : tuple of str
        The fitted parameters: declared scales, effect parameters and nuisances
        (:mod:`tmpopt.calibration.layout`).
    values, ci95 : numpy.ndarray
        Values and 95 % confidence half-widths (NaN where there is none:
        :meth:`ci_reason` says why).
    identification : tuple of str
        Per parameter, :func:`tmpopt.numerics.estimation.identify`'s verdict.
    starts : numpy.ndarray
        The neutral start of each parameter (where a not identified one is held).
    lower, upper : numpy.ndarray
        Its bounds.
    correlation : numpy.ndarray
        Correlations of the estimated parameters (NaN rows for the others).
    residual, model : numpy.ndarray
        Measured minus model, and the model, at every measured value (a prediction where
        a value was held out; NaN where the model does not reach, e.g. after a landing).
    rss : float
        Residual sum of squares over the fitted values [unit^2], or the chi-square with
        ``known_noise``.
    n : int
        Number of fitted values.
    status : str
        The solver's status.
    unit : str
        Unit of the residual: ``N`` (tester), ``m`` (trajectories), ``s|m`` (summaries).
    known_noise : bool
        Residuals in standard deviations given with the data (jump summaries).
    notes : tuple of str
        What the fitter found worth saying (samples beyond a physical limit, parameters
        held because the data do not inform them).
    solution : object
        The solver's state at the optimum (see the attribute's comment).
    """

    effects: tuple[str, ...]
    names: tuple[str, ...]
    units: tuple[str, ...]
    roles: tuple[str, ...]
    values: np.ndarray
    ci95: np.ndarray
    identification: tuple[str, ...]
    starts: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    correlation: np.ndarray
    residual: np.ndarray
    model: np.ndarray
    rss: float
    n: int
    status: str
    unit: str
    known_noise: bool = False
    notes: tuple[str, ...] = ()
    #: The solver's own state, for a warm start of a fit of the same model (a fold of
    #: cross-validation); opaque to everyone but the fitter that made it.
    solution: object = field(default=None, repr=False, compare=False)

    @property
    def k(self) -> int:
        """Number of fitted parameters (all of them, nuisances included)."""
        return len(self.values)

    @property
    def fitted(self) -> bool:
        """Whether the model was fitted (:func:`unfitted` makes one that was not)."""
        return self.status != NOT_FITTED

    @property
    def rmse(self) -> float:
        """Root-mean-square residual over every value the model reaches [unit]."""
        finite = self.residual[np.isfinite(self.residual)]
        return float(np.sqrt(np.mean(finite**2))) if finite.size else math.nan

    @property
    def aicc(self) -> float:
        """Corrected Akaike information criterion of a Gaussian least-squares fit.

        With known noise it is ``chi^2 + 2 k``: the likelihood with the variance given,
        which needs no small-sample correction for its estimate.
        """
        n, k = self.n, self.k
        if not math.isfinite(self.rss):
            return math.inf  # not fitted (:func:`unfitted`)
        if self.known_noise:
            return self.rss + 2 * k
        return n * math.log(max(self.rss, 1e-300) / n) + 2 * k + 2 * k * (k + 1) / max(n - k - 1, 1)

    def value(self, name: str) -> float:
        """A parameter's value by name."""
        return float(self.values[self.names.index(name)])

    def ci_reason(self, i: int) -> str | None:
        """Why parameter ``i`` has no interval (None when it has one)."""
        verdict = self.identification[i]
        if verdict == ESTIMATED:
            return None
        if verdict == LOWER_BOUND:
            return f"on its lower bound ({self.lower[i]:.6g})"
        if verdict == UPPER_BOUND:
            return f"on its upper bound ({self.upper[i]:.6g})"
        return f"not identified by these data (held at its start value {self.starts[i]:.6g})"

    def bound_of(self, i: int) -> str | None:
        """``"lower"`` or ``"upper"`` when parameter ``i`` sits on that bound, else None."""
        return {LOWER_BOUND: "lower", UPPER_BOUND: "upper"}.get(self.identification[i])

    def at_bounds(self) -> list[int]:
        """Indices of the parameters that sit on a bound."""
        return [i for i in range(self.k) if self.bound_of(i)]

    def physical(self) -> list[int]:
        """Indices of the declared and effect parameters (not the nuisances)."""
        return [i for i, role in enumerate(self.roles) if role != NUISANCE]

    def nuisances(self) -> list[int]:
        """Indices of the nuisance parameters."""
        return [i for i, role in enumerate(self.roles) if role == NUISANCE]

    def not_identified(self) -> list[str]:
        """Names of the parameters these data do not identify."""
        return [
            n for n, v in zip(self.names, self.identification, strict=True) if v == NOT_IDENTIFIED
        ]

    def to_frame(self) -> pd.DataFrame:
        """One row per parameter: value, interval (or the reason there is none), role."""
        return pd.DataFrame(
            {
                "parameter": self.names,
                "role": self.roles,
                "unit": self.units,
                "value": self.values,
                "ci95_half_width": self.ci95,
                "note": [self.ci_reason(i) or "" for i in range(self.k)],
            }
        )


#: How the note of a model that could not be fitted begins (the declared model's, when no
#: start of its fit converged).
CANNOT_BE_FITTED = "the declared model cannot be fitted to these data"
#: The status of such a model.
NOT_FITTED = "not fitted"


def unfitted(n_values: int, unit: str, known_noise: bool, note: str) -> ModelFit:
    """A model that could not be fitted: no parameters, NaN residuals at its ``n_values``
    values and an infinite residual sum, so that its AICc is infinite and any model that
    can be fitted is better; ``note`` says why."""
    empty = np.zeros(0)
    return ModelFit(
        effects=(), names=(), units=(), roles=(), values=empty, ci95=empty,
        identification=(), starts=empty, lower=empty, upper=empty,
        correlation=np.zeros((0, 0)), residual=np.full(n_values, np.nan),
        model=np.full(n_values, np.nan), rss=math.inf, n=n_values, status=NOT_FITTED,
        unit=unit, known_noise=known_noise, notes=(note,),
    )  # fmt: skip


def assess(G, values, layout_lower, layout_upper, rss, n, known_noise=False):
    """Identification and intervals of a fit's parameters (see :mod:`tmpopt.numerics.
    estimation`): ``(identification, ci95, correlation)``."""
    identification = identify(G, values, layout_lower, layout_upper)
    ci95, correlation = intervals(G, identification, rss, n, len(values), known_noise)
    return tuple(identification), ci95, correlation


def without_intervals(n: int):
    """What :func:`assess` returns for ``n`` parameters whose intervals were not asked
    for (a fold of cross-validation): each ``"estimated"``, NaN intervals and correlations."""
    return ("estimated",) * n, np.full(n, np.nan), np.full((n, n), np.nan)


def bounded_least_squares(residual, jacobian, layout, x0, tol: float, max_nfev: int):
    """SciPy's trust-region least squares over a layout's free parameters, started at
    ``x0`` clipped into their bounds (``ftol = xtol = tol``, ``gtol = 1e-10``)."""
    from scipy.optimize import least_squares

    free = layout.free
    lower, upper = layout.lower[free], layout.upper[free]
    return least_squares(
        residual, np.clip(x0[free], lower, upper), jac=jacobian, bounds=(lower, upper),
        method="trf", x_scale="jac", ftol=tol, xtol=tol, gtol=1e-10, max_nfev=max_nfev,
    )  # fmt: skip
