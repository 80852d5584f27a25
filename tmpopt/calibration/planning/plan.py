"""The plan: every candidate experiment judged by both criteria, over the rivals'
uncertainty, and the answer a user reads.

For each candidate (:mod:`~tmpopt.calibration.planning.experiments`) and each rival taken
as the truth, every other rival and the declared model are fitted to the truth's
prediction (:func:`~tmpopt.calibration.planning.criteria.fit_to`). The fits are made once
per experiment *shape* (a tester's depth and rates, a set of release compressions) and
shared by the candidates that differ only in how much they record: more jumps per
compression scale every weight alike and move no optimum; a camera's frame rate samples
the same misfit curve more or less densely (the misfit is a Riemann sum of one curve),
which moves the optimum little, so the densest sampling's optimum serves the sparser
ones, whose misfit it bounds from above. Those candidates cost no further simulation.

*Robustness.* Each criterion is the worst case over :func:`robust_draws`: the estimate
and, along each principal axis of its covariance, the estimate moved by ``ROBUST_SD``
standard deviations either way. The rivals' linearised refits are reused at each draw.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from tmpopt.calibration.effects import LIBRARY, SCALES
from tmpopt.calibration.opt_in import OPT_IN_NUISANCES
from tmpopt.calibration.planning.criteria import (
    Model,
    Precision,
    Replicates,
    fit_to,
    precision,
    shifted_residual,
)
from tmpopt.calibration.planning.experiments import (
    Costs,
    CyclesExperiment,
    SummaryExperiment,
    candidates,
)
from tmpopt.calibration.planning.predictions import Predictor, jump
from tmpopt.calibration.planning.rivals import Rivals
from tmpopt.errors import DataError, ProblemError
from tmpopt.runtime.parallel import run_tasks

#: A plan decides when the calibration would decide for every rival taken as the truth
#: with at least this probability (worst case over the draws).
DECIDE_PROBABILITY = 0.9
#: Standard deviations of the robust draws' offsets from the estimate.
ROBUST_SD = 2.0
#: Release compressions tried for the jump candidates' range, as multiples of the
#: problem's.
JUMP_RANGE = tuple(np.round(np.arange(0.4, 1.61, 0.1), 2))
#: Release scatters either side of a jump candidate's compression at which every rival's
#: jump must land too.
RELEASE_MARGIN = 3.0
#: How much the air-time's slope may differ either side of a jump candidate's compression
#: (over RELEASE_MARGIN release scatters) before it counts as a step between branches.
BRANCH_TOLERANCE = 0.5
#: The lowest a jump candidate's lower mass may come to the ground between its lift-off
#: and its landing [m].
GRAZING_MARGIN_M = 0.010
#: Deepest tester cycle, as a share of the compression that folds the bellow flat.
TESTER_FLAT_SHARE = 0.75
#: A pulled tester cycle extends the bellow until its main fold is this far past the
#: upper stiffening onset theta_2 [rad] (no compression reaches theta_2: the fold angles
#: fall as the bellow is compressed), and never beyond this fold state.
PULL_PAST_THETA_2 = math.radians(4.0)
MAX_PULLED_FOLD_STATE = 0.99


@dataclass
class Assessment:
    """One candidate judged: the worst-case probability of deciding, per truth, and the
    favoured model's expected precision (worst case over the draws)."""

    experiment: object
    cost: float
    probability: float
    by_truth: dict = field(default_factory=dict)
    closest: tuple = ("", "", math.nan)  # (truth, rival, expected delta AICc)
    precision: Precision | None = None  # the worst case over the draws
    at_estimate: Precision | None = None  # at the favoured model's estimate
    notes: list = field(default_factory=list)

    @property
    def decides(self) -> bool:
        """Whether the calibration would decide (:data:`DECIDE_PROBABILITY`)."""
        return self.probability >= DECIDE_PROBABILITY


def robust_draws(model: Model, problem) -> list[Model]:
    """The estimate and, along each principal axis of its covariance (each parameter's own
    axis when its values are independent), the estimate moved ``ROBUST_SD`` standard
    deviations either way, inside the parameters' bounds."""
    layout = model.layout(problem)
    sd = np.asarray(model.sd, float)
    if not (sd > 0).any():
        return [model]
    correlation = np.eye(sd.size) if model.correlation is None else np.array(model.correlation)
    variances, axes = np.linalg.eigh(np.outer(sd, sd) * correlation)
    draws = [model]
    for variance, axis in zip(variances, axes.T, strict=True):
        if variance <= 1e-12 * float(np.max(variances)):
            continue
        for sign in (-1, 1):
            moved = np.asarray(model.values) + sign * ROBUST_SD * np.sqrt(variance) * axis
            moved = np.clip(moved, layout.lower, layout.upper)
            draws.append(model.moved(moved - np.asarray(model.values)))
    return draws


def _declared(like: Model, nuisances: tuple[str, ...] = ()) -> Model:
    """The declared model with the scales of ``like`` (the calibration's baseline), and
    ``nuisances`` opt-in nuisances."""
    n = len(SCALES)  # the scales lead every layout (tmpopt.calibration.layout)
    return Model((), like.values[:n], like.sd[:n], nuisances)


def _applies(model: Model, kind: str) -> bool:
    return all(kind in LIBRARY[e].applies_to for e in model.effects)


def _shape(experiment):
    """What fixes the rivals' optima (see the module docstring)."""
    if isinstance(experiment, CyclesExperiment):
        return ("tester", experiment.depth_m, experiment.rates_m_s, experiment.extension_m)
    return (experiment.kind, experiment.compressions_m)


def assess(problem, experiment, rivals: Rivals, costs: Costs, optima: dict) -> Assessment:
    """Both criteria for one candidate; ``optima`` caches the rivals' refits by shape."""
    out = Assessment(experiment, experiment.cost(costs), 1.0)
    kind = experiment.kind
    for truth in rivals.models:
        if not _applies(truth, kind):
            out.by_truth[truth.name] = 0.0
            out.notes.append(f"{truth.name} does not act on {kind.replace('_', ' ')}")
            continue
        predictor = Predictor(problem, experiment, rivals.noise, (truth.effects, truth.values))
        data = predictor(truth)[0]
        if not (np.isfinite(data).all() and np.isfinite(predictor.sigma).all()):
            out.by_truth[truth.name] = 0.0
            out.notes.append(f"{truth.name}: the jump does not land")
            continue
        own = fit_to(predictor, truth, data, problem, exact=True)
        competitors = [m for m in rivals.models if m is not truth and _applies(m, kind)]
        competitors.append(_declared(truth))
        # The opt-in nuisances the selection tries like effects (a tester's zero).
        competitors += [
            _declared(truth, (n,))
            for n in OPT_IN_NUISANCES.get(kind, {}) if n not in problem.calibrate.nuisance
        ]  # fmt: skip
        fits = []
        for rival in competitors:
            key = (_shape(experiment), truth.name, rival.name)
            fits.append(fit_to(predictor, rival, data, problem, at=optima.get(key)))
            optima[key] = fits[-1].x
        replicates = Replicates(own, fits, predictor.known_noise)
        worst = replicates.outcome()
        draws = robust_draws(truth, problem)
        at_estimate = (
            precision(own, problem, predictor.known_noise) if truth is rivals.favoured else None
        )
        widths = at_estimate
        for draw in draws[1:]:
            moved = predictor(draw)[0]
            shifted = [shifted_residual(f, moved, predictor.sigma) for f in fits]
            worst = min(worst, replicates.outcome(shifted), key=_severity)
            if widths is not None and np.isfinite(moved).all():
                widths = _wider(widths, precision(
                    fit_to(predictor, draw, moved, problem, exact=True), problem,
                    predictor.known_noise,
                ))  # fmt: skip
        out.by_truth[truth.name] = worst["probability"]
        for name, entry in worst["rivals"].items():
            if not out.closest[0] or entry["expected_delta_aicc"] < out.closest[2]:
                out.closest = (truth.name, name, entry["expected_delta_aicc"])
        if widths is not None:
            out.precision, out.at_estimate = widths, at_estimate
    out.probability = min(out.by_truth.values(), default=0.0)
    return out


def _severity(outcome: dict) -> tuple:
    """How bad a draw's outcome is: its probability of deciding, then its closest rival's
    expected AICc difference (so that ties between draws fall the same way whatever
    order they come in)."""
    closest = min((r["expected_delta_aicc"] for r in outcome["rivals"].values()), default=0.0)
    return outcome["probability"], closest


def _wider(a: Precision, b: Precision) -> Precision:
    """The worse of two precisions of the same parameters, parameter by parameter."""
    widths = np.fmax(a.half_widths, b.half_widths)
    widths[np.isnan(a.half_widths) | np.isnan(b.half_widths)] = np.nan
    identified = tuple(x and y for x, y in zip(a.identified, b.identified, strict=True))
    d = math.nan if math.isnan(a.d_criterion) or math.isnan(b.d_criterion) else max(
        a.d_criterion, b.d_criterion
    )  # fmt: skip
    return Precision(a.names, widths, identified, d)


def jump_range(problem, rivals: Rivals) -> tuple[float, float]:
    """The lowest and highest release compressions [m] around the problem's at which
    every rival's jump lands smoothly (:func:`_smooth`), released anywhere within
    :data:`RELEASE_MARGIN` release scatters of it (a jump from the top of the range,
    released 4 mm deeper, reached full extension in flight on the bench)."""
    declared = problem.compression_m()
    margin = RELEASE_MARGIN * rivals.noise.release_scatter_m
    lands = {}
    for factor in JUMP_RANGE:
        c = round(float(factor * declared), 4)
        try:  # a compression the problem file could not hold is no candidate
            for x in (c - margin, c + margin):
                problem.with_updates({"compression": {"displacement_m": x}})
        except ProblemError:
            continue
        lands[c] = all(_smooth(problem, m, c, margin) for m in rivals.models)
    ok = sorted(c for c, good in lands.items() if good)
    if not ok:
        raise DataError("no release compression lets every rival's jump land")
    around = [
        c for c in ok if all(lands[x] for x in lands if min(c, declared) <= x <= max(c, declared))
    ]
    return min(around or ok), max(around or ok)


def _smooth(problem, model: Model, c: float, margin: float) -> bool:
    """Whether ``model``'s jump lands from ``c - margin`` to ``c + margin``, its lower
    mass kept :data:`GRAZING_MARGIN_M` off the ground in flight, with an air-time whose
    slope is the same, within :data:`BRANCH_TOLERANCE`, on both sides.

    Near some compressions the lower mass lands at another point of its oscillation and
    the air-time steps (the thesis jumper with a heavier sheet: 20 ms between 162.5 and
    165 mm, its lower mass 2.8 mm off the ground at 165 mm): a hand release there
    scatters its jumps over two branches, and no smooth noise model holds.
    """
    jumps = [jump(problem, model.effects, model.values, x) for x in (c - margin, c, c + margin)]
    if any(j is None for j in jumps):
        return False
    # A local minimum of the lower mass near the ground is a landing branch about to
    # change (NaN: no interior minimum).
    if any(j.grazing_margin_m < GRAZING_MARGIN_M for j in jumps):
        return False
    left = jumps[1].airtime_s - jumps[0].airtime_s
    right = jumps[2].airtime_s - jumps[1].airtime_s
    return abs(right - left) <= BRANCH_TOLERANCE * max(abs(left), abs(right))


def tester_depth(problem, rivals: Rivals) -> float:
    """The deepest tester cycle [m]: a share of folding flat, for the flattest rival."""
    geometry = problem.geometry()
    theta = problem.crease_model().theta_M0
    shifts = [dict(zip(m.layout(problem).names, m.values, strict=True)).get("delta_theta_M0", 0.0)
              for m in rivals.models]  # fmt: skip
    flat = min(geometry.N * geometry.d * math.sin(theta + s) for s in shifts)
    return TESTER_FLAT_SHARE * flat


def tester_extension(problem) -> float:
    """How far a pulled tester cycle extends the bellow beyond rest [m]."""
    geometry, crease = problem.geometry(), problem.crease_model()
    target = min(math.sin(crease.theta_2 + PULL_PAST_THETA_2), MAX_PULLED_FOLD_STATE)
    return max(geometry.N * geometry.d * (target - math.sin(crease.theta_M0)), 0.0)


def _assess_group(task):
    problem, group, rivals, costs = task
    optima: dict = {}
    return [assess(problem, e, rivals, costs, optima) for e in group]


def plan_experiments(problem, rivals: Rivals, kinds, costs: Costs | None = None, workers=1,
                     progress=None) -> list[Assessment]:  # fmt: skip
    """Every candidate experiment of ``kinds`` assessed, in the candidates' order.

    The candidates of one shape run in one task (they share the rivals' refits), the
    densest first, so that the others reuse its optima.
    """
    experiments = candidates(
        kinds, tester_depth(problem, rivals), jump_range(problem, rivals),
        problem.compression_m(), tester_extension(problem),
    )  # fmt: skip
    costs = costs or Costs()
    groups: dict = {}
    for e in experiments:
        groups.setdefault(_shape(e), []).append(e)
    ordered = [sorted(g, key=_density, reverse=True) for g in groups.values()]
    results = run_tasks(
        _assess_group, [(problem, g, rivals, costs) for g in ordered], workers=workers,
        progress=progress, stage="plan", description="experiment shapes",
    )  # fmt: skip
    flat = [a for group in results for a in group]
    order = {e: i for i, e in enumerate(experiments)}
    return sorted(flat, key=lambda a: order[a.experiment])


def _density(experiment) -> float:
    if isinstance(experiment, SummaryExperiment):
        return experiment.jumps
    return getattr(experiment, "fps", 0.0) * getattr(experiment, "trials", 1)


def answer(assessments: list[Assessment], budget: float, unidentified=()) -> dict:
    """The experiments a user reads: the cheapest that decides, the most precise within
    the budget, and (when some parameter was not identified) the cheapest that
    identifies every parameter."""
    deciding = [a for a in assessments if a.decides]
    cheapest = min(deciding, key=lambda a: a.cost) if deciding else None
    affordable = [
        a for a in assessments
        if a.cost <= budget and a.precision is not None and all(a.precision.identified)
    ]  # fmt: skip
    precise = (
        min(affordable, key=lambda a: (a.precision.d_criterion, a.cost)) if affordable else None
    )
    identifying = None
    if unidentified:
        full = [a for a in assessments if a.precision is not None and all(a.precision.identified)]
        identifying = min(full, key=lambda a: a.cost) if full else None
    ranked = sorted(assessments, key=lambda a: (-a.probability, a.cost))
    return {
        "decides": cheapest,
        "precise": precise,
        "identifies": identifying,
        "last": ranked[-1] if ranked else None,
    }
