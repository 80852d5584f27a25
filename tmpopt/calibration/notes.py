"""The notes of a calibration's selection: their kinds, and the texts that say them.

The selection (:mod:`tmpopt.calibration.selection`) decides on fields; a :class:`Note`
carries a kind that code may decide on and a text for a person to read.
"""

from __future__ import annotations

from dataclasses import dataclass

from tmpopt.calibration.effects import LIBRARY, SCALES
from tmpopt.calibration.fit import CANNOT_BE_FITTED, ModelFit
from tmpopt.calibration.summaries import DECLARED_CANNOT_SIMULATE, RELEASE_SCATTER
from tmpopt.calibration.trajectory.solve import MODEL_MISTIMES, STEPS_SHORT

#: Evidence needed to add an effect: AICc lower by at least this much (decisive on the usual
#: scale, a likelihood ratio above e^5) and a held-out RMSE lower by this fraction.
AICC_MARGIN = 10.0
#: Parameters correlated more strongly than this cannot be told apart by the data.
CONFOUNDED = 0.95

#: Kinds of :class:`Note`.
NONE_DECISIVE = "none_decisive"
CONFOUNDED_EFFECT = "confounded"
RIVALS = "rivals"
LOOKS_LIKE_STIFFNESS = "looks_like_stiffness"
NOT_NOISE_UNDECIDED = "not_noise_undecided"
NOT_NOISE_OUTSIDE_LIBRARY = "not_noise_outside_library"
NOT_NOISE_UNFITTED = "not_noise_unfitted"
NOT_IDENTIFIED_PARAMETER = "not_identified"
AT_BOUND = "at_bound"
ESTIMATE = "estimate"
CROSS_VALIDATION = "cross_validation"
MEASUREMENT = "measurement"
DECLARED_MODEL = "declared_model"
DECLARED_MISTIMES = "declared_mistimes"
DROPPED = "dropped"
NUISANCE = "nuisance"
NUISANCE_LOOKALIKE = "nuisance_lookalike"
SCATTER_INTERVALS = "release_scatter_intervals"
COARSE_STEPS = "coarse_steps"


@dataclass(frozen=True)
class Note:
    """One thing the selection wants said: a kind to decide on, a text to print."""

    kind: str
    text: str


def baseline_note(text: str) -> Note:
    """A note of the declared model's fit, as the selection reports it."""
    if text.startswith((DECLARED_CANNOT_SIMULATE, CANNOT_BE_FITTED)):
        return Note(DECLARED_MODEL, text)
    if text.startswith(MODEL_MISTIMES):
        return Note(DECLARED_MISTIMES, f"the declared model: {text}")
    if text.startswith(STEPS_SHORT):
        return Note(COARSE_STEPS, f"the declared model: {text}")
    return Note(MEASUREMENT, text)


def confounded_note(best) -> Note:
    """The note of a decisive effect (a :class:`~tmpopt.calibration.selection.Candidate`)
    that is confounded with other parameters."""
    return Note(
        CONFOUNDED_EFFECT,
        f"{best.effect} improves the fit decisively but is confounded with "
        f"{', '.join(best.confounded_with)} (correlation above {CONFOUNDED}): "
        "these data cannot tell them apart, so neither is claimed",
    )


def nuisance_note(best) -> Note:
    """The note of an opt-in nuisance the selection took (a decisive candidate)."""
    values = "; ".join(
        f"{name} = {best.fit.values[i]:.4g} {best.fit.units[i]}"
        for i, name in enumerate(best.fit.names)
        if i in best.fit.nuisances() and name.startswith(best.effect)
    )
    return Note(
        NUISANCE,
        f"{best.effect} is estimated as a nuisance of the bench ({values}): the fit improves "
        f"decisively with it (delta AICc {best.delta_aicc:.1f}), as when a tester is zeroed at a "
        f"preload; declare calibrate: nuisance: [{best.effect}] to fit it always",
    )


def nuisance_lookalike_note(nuisance, effect) -> Note:
    """The note of an opt-in nuisance taken while an effect (a candidate of the same round,
    decisive or not) fits the data as well or better, its AICc within
    :data:`AICC_MARGIN` of the nuisance's or below: the nuisance is kept, as the bench's
    condition, and the declared parameters the effect is confounded with are estimated
    under it."""
    scales = ", ".join(effect.confounded_with)
    under = (
        f"; {scales} are estimated with the nuisance as the cause and would differ with "
        f"{effect.effect}"
        if scales
        else ""
    )
    return Note(
        NUISANCE_LOOKALIKE,
        f"{effect.effect} fits these data as well as {nuisance.effect} or better (AICc "
        f"{effect.fit.aicc - nuisance.fit.aicc:+.1f} against it): these data cannot tell one "
        f"from the other, and the nuisance is kept as the bench's condition{under}. A crease "
        "stiffness measured otherwise and held (calibrate: free: []) would decide",
    )


def rivals_note(effect: str, rival: str) -> Note:
    """The note of two effects the data cannot tell apart."""
    return Note(
        RIVALS,
        f"{effect} and {rival} explain the data about equally well (AICc within "
        f"{AICC_MARGIN:g} of each other) and neither was decisively improved on: these "
        "data cannot tell them apart, so neither is claimed",
    )


def bound_notes(fit: ModelFit, where: str) -> list[Note]:
    """A note for each declared or effect parameter of ``fit`` that sits on a bound of its
    search (a nuisance on one, a release at the edge of its frames, has its own note)."""
    return [
        Note(
            AT_BOUND,
            f"{fit.names[i]} sits on its {fit.bound_of(i)} bound ({fit.values[i]:.6g}"
            f"{'' if fit.units[i] == '-' else ' ' + fit.units[i]}) in {where}: the fit stopped "
            "at the limit of its search, so the value is that limit, not an estimate, and has "
            "no interval (a declared value far off, or an effect the model lacks, pushes it "
            "there)",
        )
        for i in fit.at_bounds()
        if i in fit.physical()
    ]


def closing_notes(fitter, data, baseline, current, tried, chosen, rivals, notes):
    """The notes on the final model (appended to ``notes``): effects that would look
    like the crease stiffness, parameters held because unidentified, what a residual
    that is not noise means, and the parameters on a bound, of the estimate (the
    baseline when the chosen effects explain the data only in part) and of a partial
    model. Returns the whiteness verdict and its test."""
    for c in tried:
        declared = [n for n in c.confounded_with if n in SCALES]
        effect = c.effect in LIBRARY  # not an opt-in nuisance
        if (
            effect
            and c.round == 1
            and not c.decisive
            and declared
            and c.effect not in current.effects
        ):
            notes.append(
                Note(
                    LOOKS_LIKE_STIFFNESS,
                    f"{c.effect} cannot be told apart from {', '.join(declared)} in these data "
                    f"(correlation above {CONFOUNDED}): a change in it would look like a change "
                    "in the crease stiffness",
                )
            )
    said = {n.text for n in notes}  # the baseline's notes are said already
    notes += [
        Note(SCATTER_INTERVALS, text)
        for text in current.notes
        if text.startswith(RELEASE_SCATTER) and text not in said
    ]
    if current is not baseline:
        notes += [
            Note(COARSE_STEPS, f"the final model: {text}")
            for text in current.notes
            if text.startswith(STEPS_SHORT)
        ]
    for name in current.not_identified():
        notes.append(
            Note(
                NOT_IDENTIFIED_PARAMETER,
                f"{name} is not identified by these data: held at its start value",
            )
        )
    # A final model that is the baseline not fitted (rivals but no claim) has no residual
    # to test, and is not an account of the data.
    consistent, test = (
        fitter.whiteness(data, current) if current.fitted else (False, "no model fitted")
    )
    if not consistent and rivals:
        notes.append(
            Note(
                NOT_NOISE_UNDECIDED,
                f"the residual of the final model is not consistent with noise ({test}): an "
                "effect is missing, but these data cannot say which (see above)",
            )
        )
    elif not consistent and any(c.failed and c.effect in LIBRARY for c in tried):
        failed = sorted({c.effect for c in tried if c.failed and c.effect in LIBRARY})
        notes.append(
            Note(
                NOT_NOISE_UNFITTED,
                f"the residual of the final model is not consistent with noise ({test}): an "
                f"effect is missing, and {', '.join(failed)} could not be fitted to these data "
                "(their fits did not converge), so they cannot say whether the library "
                "describes it",
            )
        )
    elif not consistent:
        partly = f"; {', '.join(e.name for e in chosen)} only partly explain it" if chosen else ""
        notes.append(
            Note(
                NOT_NOISE_OUTSIDE_LIBRARY,
                f"the residual of the final model is not consistent with noise ({test}): the "
                f"data hold an effect the library does not describe{partly}",
            )
        )
    notes += _estimate_notes(baseline, current, chosen, consistent)
    return consistent, test


def _estimate_notes(baseline, current, chosen, consistent: bool) -> list[Note]:
    """Which model the reported parameters come from, when the chosen effects explain the
    data only in part (the declared model's refit, if it could be fitted), and the
    parameters on a bound of each model reported."""
    if not (chosen and not consistent):
        return bound_notes(current, "the final model")
    effects = ", ".join(e.name for e in chosen)
    estimate = (
        "no effect is claimed, so the parameters reported are the declared model's refit"
        if baseline.fitted
        else "no effect is claimed and the declared model could not be fitted, so no "
        "parameters are estimated"
    )
    return [
        Note(ESTIMATE, f"{estimate}; the partial model with {effects} is reported apart"),
        *bound_notes(baseline, "the declared model's refit"),
        *bound_notes(current, f"the partial model with {effects}"),
    ]
