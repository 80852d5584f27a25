"""The measured scatter of a batch: each scattering parameter's population, and the
``scatter:`` section and nominal corrections it gives a problem file.

A file's fitted parameters are its bellow's deviations from the declared model: kM_scale
and kS_scale multiply the declared crease stiffness, delta_theta_M0 shifts the resting
fold angle, C adds damping (:func:`tmpopt.calibration.effects.problem_updates`). Their
population (:mod:`~tmpopt.calibration.builds.population`) maps onto the problem's keys:

========================  ==========================  =============================
parameter                 key                         scatter written as
========================  ==========================  =============================
kM_scale                  ``crease.kM_hat``           relative_sd = sd / mean
kS_scale                  ``crease.kS_hat``           relative_sd = sd / mean
delta_theta_M0 [rad]      ``crease.theta_M0_deg``     sd [deg]
C [N s/m]                 ``jumper.damping_Ns_m``     sd [N s/m]
========================  ==========================  =============================

A scatter the data cannot tell from zero (its interval reaches 0) is written as 0, with its
upper limit in a comment, so that a batch of identical jumpers gives the nominal design.
A mean whose interval excludes the declared value (scale 1, shift 0, added damping 0)
moves the declared value. Other effects' parameters (a fold limit, the sheet-mass share,
hysteresis, friction) are reported but have no ``scatter:`` key.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from tmpopt.calibration.builds.pooled import BatchFit
from tmpopt.calibration.builds.population import (
    RandomEffects,
    between_correlation,
    random_effects,
)
from tmpopt.calibration.effects import effect_of, problem_updates
from tmpopt.errors import ProblemError

#: The scattering parameters with a ``scatter:`` key: (key, how the spread is written).
SCATTER_KEYS = {
    "kM_scale": ("crease.kM_hat", "relative"),
    "kS_scale": ("crease.kS_hat", "relative"),
    "delta_theta_M0": ("crease.theta_M0_deg", "degrees"),
    "C": ("jumper.damping_Ns_m", "absolute"),
}
#: The normal quantile of a 95 % interval: a fit's half-width over it is its standard error.
Z95 = 1.959963984540054


@dataclass(frozen=True)
class Population:
    """One parameter of the batch: its population and the jumpers it came from.

    Attributes
    ----------
    name, unit : str
    declared : float
        The value of the declared model (1 for a scale, the effect's null value).
    estimate : RandomEffects or None
        None when fewer than two jumpers have an interval for it.
    used : tuple of int
        The jumpers (batch indices) whose estimate went in.
    left_out : tuple of str
        The jumpers left out, and why (no interval: on a bound or not identified).
    """

    name: str
    unit: str
    declared: float
    estimate: RandomEffects | None
    used: tuple[int, ...]
    left_out: tuple[str, ...]

    @property
    def mean_differs(self) -> bool:
        """Whether the population mean's interval excludes the declared value."""
        e = self.estimate
        return e is not None and abs(e.mean - self.declared) > e.mean_half_width


def population_of(batch: BatchFit) -> tuple[list[Population], np.ndarray]:
    """Every physical parameter's population, and the between-jumper correlation matrix
    of those with a population (NaN where the data cannot carry it)."""
    first = batch.fits[0]
    out = []
    for i in first.physical():
        name = first.names[i]
        values, errors, used, left_out = [], [], [], []
        for j, (fit, path) in enumerate(zip(batch.fits, batch.paths, strict=True)):
            k = fit.names.index(name)
            if not math.isfinite(fit.ci95[k]) or fit.ci95[k] <= 0:
                left_out.append(f"{path.name}: {fit.ci_reason(k) or 'no interval'}")
                continue
            values.append(float(fit.values[k]))
            errors.append(float(fit.ci95[k]) / Z95)
            used.append(j)
        estimate = random_effects(values, errors) if len(values) >= 2 else None
        out.append(Population(name, first.units[i], float(first.starts[i]), estimate,
                              tuple(used), tuple(left_out)))  # fmt: skip
    return out, _correlation(batch, out)


def _correlation(batch: BatchFit, populations) -> np.ndarray:
    """The between-jumper correlations, from the jumpers every parameter used."""
    kept = [p for p in populations if p.estimate is not None]
    p = len(kept)
    common = sorted(set.intersection(*(set(q.used) for q in kept))) if kept else []
    if p < 2 or len(common) < 3:
        return np.full((p, p), np.nan)
    estimates, covariances = [], []
    for j in common:
        fit = batch.fits[j]
        index = [fit.names.index(q.name) for q in kept]
        se = fit.ci95[index] / Z95
        corr = np.nan_to_num(fit.correlation[np.ix_(index, index)], nan=0.0)
        np.fill_diagonal(corr, 1.0)
        estimates.append(fit.values[index])
        covariances.append(corr * np.outer(se, se))
    sds = [q.estimate.sd if q.estimate.distinguishable else 0.0 for q in kept]
    return between_correlation(estimates, covariances, sds)


def scatter_entries(populations, problem) -> tuple[dict, dict, list[str]]:
    """The ``scatter.parameters`` entries, the nominal updates and the file's comments."""
    parameters, nominal, comments = {}, {}, []
    for pop in populations:
        e = pop.estimate
        if e is None or pop.name not in SCATTER_KEYS:
            if e is not None:
                comments.append(f"{pop.name}: measured, but no scatter: key holds it")
            continue
        key, kind = SCATTER_KEYS[pop.name]
        mean = e.mean if pop.mean_differs else pop.declared
        if pop.mean_differs:
            effects = tuple(e for e in (effect_of(pop.name),) if e is not None)
            nominal.update(problem_updates(problem, effects, {pop.name: mean}))
            comments.append(f"{key}: the batch's mean {pop.name} = {e.mean:.6g} +- "
                            f"{e.mean_half_width:.2g} differs from the declared "
                            f"{pop.declared:g}: the declared value moved")  # fmt: skip
        sd = e.sd if e.distinguishable else 0.0
        if not e.distinguishable:
            comments.append(f"{key}: scatter not told apart from zero (95 % upper limit "
                            f"{_spread(kind, e.sd_high, mean):.3g}): written as 0")  # fmt: skip
        entry = "relative_sd" if kind == "relative" else "sd"
        parameters[key] = {entry: float(round(_spread(kind, sd, mean), 6))}
    return parameters, nominal, comments


def _spread(kind: str, sd: float, mean: float) -> float:
    if kind == "relative":
        return sd / abs(mean)
    if kind == "degrees":
        return math.degrees(sd)
    return sd


def scatter_problem(source: Path, problem, populations, target: Path, batch_note: str) -> list:
    """Write ``source`` with the measured ``scatter:`` section (and the nominal values the
    batch moved) as a new problem file, checked by loading it back.

    Returns
    -------
    list of str
        What the file's header says: the moved values, spreads written as 0, parameters
        without a key.
    """
    from tmpopt.calibration.problem_files import set_keys, write_checked

    raw = yaml.safe_load(Path(source).read_text())
    parameters, nominal, comments = scatter_entries(populations, problem)
    if not parameters:
        raise ProblemError(
            "none of the batch's parameters has a scatter: key (kM_scale, kS_scale, "
            "delta_theta_M0, C): no problem file written"
        )
    set_keys(raw, nominal)
    raw["scatter"] = {**(raw.get("scatter") or {}), "parameters": parameters}
    raw["name"] = f"{problem.name}_measured_scatter"
    raw["description"] = f"{problem.description or problem.name}; scatter measured: {batch_note}"
    header = [f"# Written by tmpopt scatter from {source}: {batch_note}.",
              *(f"# {c}." for c in comments)]  # fmt: skip
    write_checked(raw, header, target)
    return comments
