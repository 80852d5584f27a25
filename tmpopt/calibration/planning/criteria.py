"""The two criteria of a plan, for one experiment and one true model.

*Discrimination.* Every rival model (and the declared one) is fitted to the truth's
noise-free prediction of the experiment, its free parameters by least squares and the
bench's nuisances profiled out, as the calibration fits them: its misfit ``lambda`` is
the chi-square it cannot remove, the noncentrality of the test that tells it from the
truth. The calibration decides for the truth when every rival's AICc exceeds the
truth's by :data:`~tmpopt.calibration.notes.AICC_MARGIN`; the probability that it does is
estimated from :data:`REPLICATES` noisy replicates of the data, each model refitted in its
linearisation about its fit (exact for the nuisances, which enter linearly, and to first
order in the parameters). The calibration's second condition, a held-out error 10 % lower,
is not modelled: the planning tests check it by calibrating the bench's files.

*Precision.* The expected 95 % half-widths of the truth's free parameters are those of
the Fisher information ``G'G`` of the weighted predictions (nuisance columns included, so
that what they absorb is not counted as information), judged by the calibration's own
:func:`~tmpopt.numerics.estimation.identify` and
:func:`~tmpopt.numerics.estimation.intervals`. The D-criterion is the geometric mean of
the half-widths, each relative to its parameter's range, of the joint region.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from tmpopt.calibration.effects import LIBRARY
from tmpopt.calibration.layout import model_layout
from tmpopt.calibration.notes import AICC_MARGIN
from tmpopt.numerics.estimation import ESTIMATED, identify, intervals

#: Noisy replicates of an experiment's data behind a probability of deciding.
REPLICATES = 400
#: The weighted residual of a value a model cannot predict (its jump does not land).
FAILED_RESIDUAL = 1e3
#: Relative tolerance of a rival's refit (its misfit lambda is then exact to 1e-8 of it,
#: far below the calibration's AICc margin of 10).
REFIT_TOLERANCE = 1e-8
#: Relative forward-difference step of the sensitivities (the simulation's error, at
#: rtol 1e-10, is far below it).
DIFFERENCE_STEP = 1e-5


@dataclass(frozen=True)
class Model:
    """A model the data may come from: its effects and its full parameter vector.

    ``sd`` holds the standard deviations of the values (0 where a value is held or
    unknown): the robust plan evaluates the criteria at values this far off.
    """

    effects: tuple[str, ...]
    values: tuple[float, ...]
    sd: tuple[float, ...]
    #: Opt-in nuisances this model adds (the selection tries a tester's displacement
    #: zero as a rival of the effects).
    nuisances: tuple[str, ...] = ()
    #: Correlations of the values (a row per value; None: independent).
    correlation: tuple[tuple[float, ...], ...] | None = None

    @property
    def name(self) -> str:
        """The model as reports name it."""
        name = " + ".join(self.effects) if self.effects else "declared model"
        return name + "".join(f" + {n}" for n in self.nuisances)

    def layout(self, problem):
        """Its parameters' layout (:func:`~tmpopt.calibration.layout.model_layout`)."""
        return model_layout(problem, [LIBRARY[n] for n in self.effects])

    def moved(self, deltas) -> Model:
        """The model with its values moved by ``deltas``."""
        return Model(
            self.effects, tuple(np.add(self.values, deltas)), self.sd, self.nuisances,
            self.correlation,
        )  # fmt: skip


@dataclass(frozen=True)
class Fit:
    """A model fitted to a truth's prediction: its misfit and its linearisation there."""

    model: Model
    x: np.ndarray  # the full parameter vector
    predicted: np.ndarray  # its predictions
    misfit: float  # lambda, the chi-square left [-]
    residual: np.ndarray  # weighted, nuisances profiled out
    basis: np.ndarray  # orthonormal basis of the weighted sensitivities and nuisances
    k: int  # parameters the calibration would count (nuisances included)
    sensitivities: np.ndarray  # G: weighted, free parameters then nuisances
    #: The weighted errors' square root (None: independent; Predictor.noise_map).
    noise_map: np.ndarray | None = None
    #: Degrees of freedom of the sds a summaries file reports (its jumps less one), by
    #: which the calibration weights; None: the weights are exact.
    weight_dof: int | None = None


def _weighted(predictor, model, x, data):
    y, nuisance = predictor(model, x)
    r = np.where(np.isfinite(y), (data - y) / predictor.sigma, FAILED_RESIDUAL)
    return r, nuisance / predictor.sigma[:, None], y


def _profiled(r, nuisance):
    if nuisance.shape[1] == 0:
        return r
    return r - nuisance @ np.linalg.lstsq(nuisance, r, rcond=None)[0]


def _sensitivities(predictor, model, x, free, y):
    columns = []
    for i in np.flatnonzero(free):
        h = DIFFERENCE_STEP * max(abs(x[i]), 1e-2)
        step = x.copy()
        step[i] += h
        columns.append((predictor(model, step)[0] - y) / h / predictor.sigma)
    return np.column_stack(columns) if columns else np.zeros((y.size, 0))


def fit_to(predictor, model: Model, data: np.ndarray, problem, *, exact=False, at=None) -> Fit:
    """``model`` fitted to ``data`` (a truth's noise-free prediction).

    ``exact`` when ``model`` is the truth itself, which fits it with no misfit at its own
    values; ``at``, a full parameter vector at which to take the fit as converged (the
    optimum of the same model and truth on an experiment of the same shape).
    """
    layout = model.layout(problem)
    free = layout.free
    x = np.array(model.values if at is None else at, float)
    if free.any() and not exact and at is None:
        lower, upper = layout.lower[free], layout.upper[free]

        def residual(z):
            full = x.copy()
            full[free] = z
            r, nuisance, _ = _weighted(predictor, model, full, data)
            return _profiled(r, nuisance)

        solution = least_squares(
            residual, np.clip(x[free], lower, upper), bounds=(lower, upper), method="trf",
            x_scale="jac", diff_step=DIFFERENCE_STEP, ftol=REFIT_TOLERANCE, xtol=REFIT_TOLERANCE,
            max_nfev=200,
        )  # fmt: skip
        x[free] = solution.x
    r, nuisance, y = _weighted(predictor, model, x, data)
    if exact:
        r = np.zeros_like(r)
    profiled = _profiled(r, nuisance)
    G = np.column_stack([_sensitivities(predictor, model, x, free, y), nuisance])
    basis = np.linalg.qr(G)[0] if G.shape[1] else np.zeros((r.size, 0))
    return Fit(
        model, x, y, float(profiled @ profiled), profiled, basis, G.shape[1], G,
        predictor.noise_map, getattr(predictor, "weight_dof", None),
    )  # fmt: skip


def _aicc(rss: np.ndarray, n: int, k: int, known_noise: bool) -> np.ndarray:
    """The calibration's AICc (:attr:`tmpopt.calibration.fit.ModelFit.aicc`), from the
    chi-square of weighted residuals (with unknown noise the unit cancels)."""
    if known_noise:
        return rss + 2 * k
    return n * np.log(np.maximum(rss, 1e-300) / n) + 2 * k + 2 * k * (k + 1) / max(n - k - 1, 1)


class Replicates:
    """The noisy replicates of one experiment under one truth, against its rivals.

    The noise ``E`` (n values x :data:`REPLICATES`, seeded: the same noise for every
    rival, as in one experiment) and its projections on each model's span are made once;
    a rival's residual sum of squares at any misfit ``d`` is then
    ``|E + d|^2 - |Q'E + Q'd|^2``, so a robust draw, which moves only the misfits, costs
    two products with ``d``.

    A summaries file's sds are themselves estimates from its jumps, and the calibration
    weights by them: with ``weight_dof`` each replicate draws each row's reported sd
    (``sigma sqrt(chi2_dof / dof)``, one factor for a row's air-time and clearance, whose
    spreads both come from the same releases) and refits every model at its own weights.
    On the thesis plan's summaries (10 jumps from each of three compressions) exact
    weights gave the calibration a 0.94 chance of deciding; the bench's files decided in
    4 of 6.
    """

    def __init__(self, truth: Fit, rivals: list[Fit], known_noise: bool, seed: int = 0):
        n = truth.residual.size
        self.truth, self.rivals, self.known_noise, self.n = truth, rivals, known_noise, n
        if truth.noise_map is None:
            self.noise = _noise(n, seed)
        else:  # correlated errors (a summary's release scatter)
            self.noise = truth.noise_map @ _noise(truth.noise_map.shape[1], seed)
        self.scale = None
        if truth.weight_dof:
            rows = n // 2  # air-times, then clearances
            rng = np.random.default_rng(seed + 1)
            factor = np.sqrt(rng.chisquare(truth.weight_dof, (REPLICATES, rows)) / truth.weight_dof)
            self.scale = 1.0 / np.concatenate([factor, factor], axis=1)  # (replicates, n)
            self.bases = [_weighted_bases(f.sensitivities, self.scale) for f in (truth, *rivals)]
            own = _weighted_rss(self.bases[0], self.scale, self.noise)
        else:
            self.squares = np.sum(self.noise**2, axis=0)
            own = self.squares - np.sum((truth.basis.T @ self.noise) ** 2, axis=0)
            self.projected = [rival.basis.T @ self.noise for rival in rivals]
        self.base = _aicc(own, n, truth.k, known_noise)

    def outcome(self, shifted=None) -> dict:
        """How often the calibration would decide for the truth over every rival.

        Parameters
        ----------
        shifted : list of numpy.ndarray, optional
            Each rival's weighted residual at another truth (a robust draw), in place of
            its own.

        Returns
        -------
        dict
            ``probability`` of deciding, and per rival ``expected_delta_aicc`` (the mean
            over the replicates of its AICc less the truth's) and ``misfit`` (lambda).
        """
        decides = np.ones(REPLICATES, bool)
        per_rival = {}
        for i, rival in enumerate(self.rivals):
            d = rival.residual if shifted is None else shifted[i]
            if self.scale is not None:
                rss = _weighted_rss(self.bases[i + 1], self.scale, self.noise + d[:, None])
            else:
                along = self.projected[i] + (rival.basis.T @ d)[:, None]
                rss = self.squares + 2 * (d @ self.noise) + d @ d - np.sum(along**2, axis=0)
            delta = _aicc(rss, self.n, rival.k, self.known_noise) - self.base
            decides &= delta >= AICC_MARGIN
            per_rival[rival.model.name] = {
                "expected_delta_aicc": float(np.mean(delta)),
                "misfit": float(d @ d),
            }
        return {"probability": float(np.mean(decides)), "rivals": per_rival}


def _weighted_bases(G: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """Per replicate, an orthonormal basis of the sensitivities at its weights
    (replicates x n x k)."""
    if G.shape[1] == 0:
        return np.zeros((scale.shape[0], G.shape[0], 0))
    return np.linalg.qr(scale[:, :, None] * G[None])[0]


def _weighted_rss(bases: np.ndarray, scale: np.ndarray, residuals: np.ndarray) -> np.ndarray:
    """Each replicate's residual sum of squares at its weights, its basis fitted out."""
    weighted = scale * residuals.T  # (replicates, n)
    along = np.einsum("rnk,rn->rk", bases, weighted)
    return np.sum(weighted**2, axis=1) - np.sum(along**2, axis=1)


@functools.lru_cache(maxsize=4)
def _noise(n: int, seed: int) -> np.ndarray:
    """Standard normal noise of ``n`` values in :data:`REPLICATES` columns (read only)."""
    noise = np.random.default_rng(seed).standard_normal((n, REPLICATES))
    noise.flags.writeable = False
    return noise


def decision(truth: Fit, rivals: list[Fit], known_noise: bool, shifted=None, seed=0) -> dict:
    """:meth:`Replicates.outcome` of one set of misfits (see :class:`Replicates`)."""
    return Replicates(truth, rivals, known_noise, seed).outcome(shifted)


def shifted_residual(rival: Fit, truth_prediction: np.ndarray, sigma: np.ndarray) -> np.ndarray:
    """A rival's weighted residual at another truth's prediction, refitted in its
    linearisation about its fit to the first truth."""
    d = np.where(np.isfinite(truth_prediction), (truth_prediction - rival.predicted) / sigma,
                 FAILED_RESIDUAL)  # fmt: skip
    d = np.nan_to_num(d, nan=FAILED_RESIDUAL)
    return d - rival.basis @ (rival.basis.T @ d)


@dataclass(frozen=True)
class Precision:
    """Expected 95 % half-widths of a model's free parameters (NaN: not identified)."""

    names: tuple[str, ...]
    half_widths: np.ndarray
    identified: tuple[bool, ...]
    #: Geometric mean of the half-widths relative to their parameters' ranges (of the
    #: joint region); NaN when a parameter is not identified.
    d_criterion: float


def precision(fit: Fit, problem, known_noise: bool) -> Precision:
    """The expected half-widths of ``fit``'s free parameters at its values."""
    layout = fit.model.layout(problem)
    free = np.flatnonzero(layout.free)
    G = fit.sensitivities
    n, k = G.shape
    n_nuisance = k - free.size
    values = np.concatenate([fit.x[free], np.zeros(n_nuisance)])
    lower = np.concatenate([layout.lower[free], np.full(n_nuisance, -np.inf)])
    upper = np.concatenate([layout.upper[free], np.full(n_nuisance, np.inf)])
    status = identify(G, values, lower, upper)
    # Known noise: G is in standard deviations. Unknown: the residual's expected sum of
    # squares is n - k standard deviations, so s^2 = 1.
    ci95, _ = intervals(G, status, float(n - k), n, k, known_noise)
    names = tuple(layout.names[i] for i in free)
    identified = tuple(s == ESTIMATED for s in status[: free.size])
    ranges = layout.upper[free] - layout.lower[free]
    covariance = np.linalg.inv(G.T @ G) if all(s == ESTIMATED for s in status) else None
    if fit.noise_map is not None and covariance is not None:
        # Correlated errors fitted as independent: the least-squares estimate's spread
        # is the sandwich H^-1 G' S G H^-1 (S the weighted errors' covariance), wider
        # than H^-1 when the errors lean along a parameter's direction.
        spread = G.T @ fit.noise_map
        covariance = covariance @ spread @ spread.T @ covariance
        ci95 = 1.96 * np.sqrt(np.diag(covariance))
    widths = ci95[: free.size]
    if covariance is None or free.size == 0:
        d = math.nan
    else:
        # The joint region of the physical parameters, the nuisances marginalised.
        covariance = covariance[: free.size, : free.size]
        scaled = covariance / np.outer(ranges, ranges)
        sign, logdet = np.linalg.slogdet(scaled)
        d = float(1.96 * math.exp(logdet / (2 * free.size))) if sign > 0 else math.nan
    return Precision(names, widths, identified, d)
