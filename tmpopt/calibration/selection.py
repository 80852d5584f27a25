"""Which effect the declared model lacks: forward selection on structured evidence.

The baseline is the declared model (its free scales refitted, the bench's nuisances
estimated). In each round every applicable candidate effect is added in turn to the
effects selected so far and refitted (:mod:`tmpopt.calibration.fitters`). A candidate is
decisive when the AICc falls by at least :data:`~tmpopt.calibration.notes.AICC_MARGIN`
and, where the data can be split, the held-out RMSE by at least :data:`CV_GAIN`. The most
decisive one is selected unless it is confounded with the declared parameters or an
earlier effect, or a rival comes as close: then the data cannot tell them apart and
nothing is claimed (:class:`Selection` names the rivals). The opt-in nuisances a problem
file leaves off (:mod:`tmpopt.calibration.opt_in`: a tester's displacement zero) compete in
the rounds too, so that a user need not know their names. Every decision is made on fields,
never on the wording of a note.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from tmpopt.calibration.effects import LIBRARY, SCALES, effect_of
from tmpopt.calibration.fit import CANNOT_BE_FITTED, ModelFit
from tmpopt.calibration.fitters import fitter_for
from tmpopt.calibration.identified import cross_validation_rmse, fit_identified
from tmpopt.calibration.notes import (
    AICC_MARGIN,
    CONFOUNDED,
    CROSS_VALIDATION,
    DROPPED,
    NONE_DECISIVE,
    Note,
    baseline_note,
    closing_notes,
    confounded_note,
    nuisance_lookalike_note,
    nuisance_note,
    rivals_note,
)
from tmpopt.calibration.opt_in import (
    OPT_IN_NUISANCES,
    lookalike,
    nuisance_stands,
    with_nuisance,
)
from tmpopt.calibration.summaries import DECLARED_CANNOT_SIMULATE
from tmpopt.errors import SolveError
from tmpopt.runtime.parallel import run_tasks
from tmpopt.runtime.progress import silent

#: A decisive effect also lowers the held-out RMSE by this fraction (and the AICc by
#: :data:`~tmpopt.calibration.notes.AICC_MARGIN`).
CV_GAIN = 0.10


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
    #: Whether its fit was tried and did not converge from any start.
    failed: bool = False


@dataclass(frozen=True)
class Selection:
    """The outcome of forward selection: the baseline, every candidate, the final model.

    Attributes
    ----------
    rivals : tuple of str
        Effects the data cannot tell apart (confounded, or within the AICc margin of each
        other); none of them is claimed.
    declared_simulates : bool
        False when the declared model could not simulate the experiment (its error is
        then not an error of the declared model: ``error_before`` is null).
    cross_validation : str
        How the held-out errors were made, or why there are none.
    """

    baseline: ModelFit
    baseline_cv_rmse: float
    candidates: tuple[Candidate, ...]
    final: ModelFit
    final_cv_rmse: float
    notes: tuple[Note, ...]
    consistent_with_noise: bool
    whiteness_test: str
    rivals: tuple[str, ...]
    declared_simulates: bool
    cross_validation: str

    @property
    def selected(self) -> tuple[str, ...]:
        """The effects of the final model, in the order they were chosen."""
        return self.final.effects

    @property
    def undecided(self) -> bool:
        """The data hold an effect but cannot say which."""
        return bool(self.rivals)


def _candidate_task(task):
    """Fit one candidate model and its cross-validation (a task for parallel workers).

    ``task[5]``, when not None, is the AICc of the model the candidate extends: a
    candidate whose AICc does not fall by :data:`~tmpopt.calibration.notes.AICC_MARGIN`
    below it is not decisive whatever its held-out error, so that error is not computed
    (NaN). The folds were 40-45 % of a video's selection, measured on the 150-frame video of
    ``bench_calibrate`` (2.7 s of 6.0 s in one process), half of them for such candidates.
    """
    problem, data, names, start, smaller, to_beat = task
    fitter, effects = fitter_for(data), [LIBRARY[n] for n in names]
    warm = smaller if fitter.nested_warm_start else None
    try:
        fit = fit_identified(fitter, problem, data, effects, start=start, warm=warm)
        if to_beat is not None and not fit.aicc - to_beat <= -AICC_MARGIN:
            return fit, math.nan, ""
        cv = cross_validation_rmse(fitter, problem, data, effects, fitter.folds(data), fit)
        return fit, cv, ""
    except SolveError as exc:
        return None, math.nan, str(exc)


def _parameter_count(task) -> int:
    """A candidate task's effect parameters, the stand-in for how long its fit takes
    (measured on a 150-frame video: the fold limit's two took 5.0 s, the round's other
    fits 1.3-2.8 s; handed out first, it no longer starts last)."""
    return sum(len(LIBRARY[name].parameters) for name in task[2])


class _CandidateBar:
    """A run_tasks progress bar that advances the selection's one bar."""

    def __init__(self, bar, round_, count):
        self._bar, self._round, self._count, self._done = bar, round_, count, 0

    def __call__(self, description, total):
        return self

    def update(self, n=1):
        self._done += n
        self._bar.set_postfix_str(f"round {self._round}: {self._done}/{self._count}")
        self._bar.update(n)

    def set_postfix_str(self, text):
        self._bar.set_postfix_str(text)

    def close(self):
        pass


def _confounded_with(fit: ModelFit, names) -> tuple[str, ...]:
    """The declared parameters and earlier effects' parameters the new parameters
    ``names`` correlate with beyond :data:`~tmpopt.calibration.notes.CONFOUNDED` (the
    nuisances are measured conditions, not rivals)."""
    new = [fit.names.index(n) for n in names if n in fit.names]
    others = [j for j in fit.physical() if j not in new]
    return tuple(
        sorted(
            {
                fit.names[j]
                for i in new
                for j in others
                if np.isfinite(fit.correlation[i, j]) and abs(fit.correlation[i, j]) > CONFOUNDED
            }
        )
    )


def _backward(problem, data, chosen, current, current_cv, workers, bar, tried, notes, round_):
    """Backward elimination: drop a chosen effect the others explain the data without.

    Forward selection adds the best effect of each round, and one round's best can be a
    stand-in for an effect whose own fit had not yet found its basin (measured: Coulomb
    friction chosen first on a video with a shifted rest angle, at 12 mm, then the rest
    angle on top of it, at the noise, with F_c = 0.0006 N). Each model without one of the
    chosen effects is refitted from the full model's optimum (a trajectory fit first from
    the full model's solution, the dropped effect left out); an effect goes when the
    full model is not decisively better (AICc by
    :data:`~tmpopt.calibration.notes.AICC_MARGIN`) than the model
    without it. Repeated until none goes.
    """
    while len(chosen) > 1:
        start = dict(zip(current.names, map(float, current.values), strict=True))
        reduced = [tuple(e.name for e in chosen if e is not dropped) for dropped in chosen]
        outcomes = run_tasks(
            _candidate_task,
            # Every held-out error: the model without an effect may become the final one.
            [(problem, data, names, start, current.solution, None) for names in reduced],
            workers=workers,
            progress=_CandidateBar(bar, round_, len(reduced)),
            longest_first=_parameter_count,
        )
        best = None
        for dropped, (fit, cv, _) in zip(chosen, outcomes, strict=True):
            if fit is None:
                continue
            delta = current.aicc - fit.aicc  # > -AICC_MARGIN: the full model is not decisive
            if delta > -AICC_MARGIN and (best is None or fit.aicc < best[1].aicc):
                best = (dropped, fit, cv, delta)
        if best is None:
            break
        dropped, fit, cv, delta = best
        message = (
            f"without {dropped.name}: the model with it is not decisively better (delta "
            f"AICc {-delta:.1f}), so it is dropped"
        )
        tried.append(Candidate(round_, dropped.name, fit, -delta, cv, False, (), message))
        notes.append(Note(DROPPED, f"{dropped.name} was chosen in an earlier round, but the "
                                   f"model of {' + '.join(fit.effects)} explains the data as "
                                   "well without it (backward elimination): dropped"))  # fmt: skip
        chosen = [e for e in chosen if e is not dropped]
        current, current_cv = fit, cv
        round_ += 1
    return chosen, current, current_cv


def _round(problem, data, pool, chosen, current, current_cv, round_, workers, bar):
    """One round of forward selection: every candidate not yet chosen added to the chosen
    ones and refitted (in parallel), judged against the current model. Returns a
    Candidate per effect, those that could not be fitted with ``fit`` None."""
    out = []
    todo = []
    for effect in (e for e in pool if e not in chosen):
        if current.k + len(effect.parameters) >= current.n:
            out.append(
                Candidate(
                    round_, effect.name, None, math.nan, math.nan, False, (),
                    f"not identifiable: {current.k + len(effect.parameters)} parameters "
                    f"for {current.n} measured values",
                )
            )  # fmt: skip
            continue
        todo.append(effect)
    # From round 2 a candidate also starts at the current model's optimum, so that it
    # is never worse than the model it extends.
    start = (
        dict(zip(current.names, map(float, current.values), strict=True)) if round_ > 1 else None
    )
    names = tuple(e.name for e in chosen)
    # Every candidate extends the current model: its fit may start from the current one's
    # solution, the added effect at its null value (tmpopt.calibration.trajectory.fit).
    smaller = current.solution
    to_beat = current.aicc
    tasks = [(problem, data, (*names, effect.name), start, smaller, to_beat) for effect in todo]
    # The opt-in nuisances not yet on, each tried on the chosen effects (nothing added).
    nuisances = [
        n for n in OPT_IN_NUISANCES.get(data.kind, {}) if n not in problem.calibrate.nuisance
    ]
    tasks += [(with_nuisance(problem, n), data, names, start, None, to_beat) for n in nuisances]
    outcomes = run_tasks(
        _candidate_task,
        tasks,
        workers=workers,
        progress=_CandidateBar(bar, round_, len(todo)),
        longest_first=_parameter_count,
    )
    parameters = [tuple(p.name for p in e.parameters) for e in todo]
    parameters += [OPT_IN_NUISANCES[data.kind][n] for n in nuisances]
    labels = [e.name for e in todo] + nuisances
    for label, new, (fit, cv, error) in zip(labels, parameters, outcomes, strict=True):
        if fit is None:
            out.append(Candidate(round_, label, None, math.nan, math.nan, False, (), error, True))
            continue
        delta = fit.aicc - current.aicc
        better_cv = math.isnan(current_cv) or (
            not math.isnan(cv) and cv <= (1 - CV_GAIN) * current_cv
        )
        if label in nuisances:
            # A condition of the bench, not a claim about the bellow: decisive on the AICc
            # with the held-out error no worse (the stiffness absorbs most of a zero
            # offset, so the error falls by less than CV_GAIN: 2 % on a bench log whose
            # AICc fell by 91).
            better_cv = math.isnan(current_cv) or (not math.isnan(cv) and cv <= current_cv)
        decisive = delta <= -AICC_MARGIN and better_cv
        if decisive:
            message = "decisive"
        elif delta > -AICC_MARGIN:  # its held-out error was not needed (_candidate_task)
            message = f"not decisive (delta AICc {delta:.1f})"
        else:
            message = (
                f"not decisive (delta AICc {delta:.1f}, held-out RMSE {cv:.4g} vs {current_cv:.4g})"
            )
        candidate = Candidate(
            round_, label, fit, delta, cv, decisive, _confounded_with(fit, new), message
        )
        out.append(candidate)
    return out


def _baseline(fitter, problem, data, bar):
    """The declared model's fit: the folds, the fit, its held-out error and its notes."""
    bar.set_postfix_str("baseline")
    folds = fitter.folds(data)
    try:
        baseline = fit_identified(fitter, problem, data, ())
    except SolveError as exc:
        # A declared model may not follow a jump that one with an effect more follows (the
        # light jumper near full extension of issue 40, whose force diverges there): it is
        # reported not fitted, its AICc infinite, and each candidate judged on its own fit.
        baseline, baseline_cv = fitter.unfitted(data, f"{CANNOT_BE_FITTED} ({exc})"), math.nan
    else:
        baseline_cv = cross_validation_rmse(fitter, problem, data, (), folds, baseline)
    bar.update()
    notes = [baseline_note(t) for t in baseline.notes]
    if not folds.available:
        notes.append(Note(CROSS_VALIDATION, f"held-out errors {folds.description}"))
    return folds, baseline, baseline_cv, notes


def _forward(fitter, problem, data, pool, baseline, baseline_cv, max_effects, workers, bar, notes):
    """The rounds of forward selection from the baseline: ``(problem, chosen, current,
    current_cv, tried, rivals, last round)``, ``problem`` with the opt-in nuisances taken
    declared, notes appended to ``notes``."""
    current, current_cv = baseline, baseline_cv
    chosen, tried, rivals, rival = [], [], [], None
    previous = (current, current_cv)
    # Rounds for the effects, and one more for each opt-in nuisance that could be taken.
    rounds = max_effects + len(OPT_IN_NUISANCES.get(data.kind, {}))
    for round_ in range(1, rounds + 1):
        if len(chosen) == max_effects:
            break
        if round_ > 1 and rival is None and fitter.whiteness(data, current)[0]:
            break  # nothing left for another effect to explain
        results = _round(problem, data, pool, chosen, current, current_cv, round_, workers, bar)
        tried += results
        results = [c for c in results if c.fit is not None]
        # By the AICc itself, not its fall: against a baseline that could not be fitted
        # every fall is infinite.
        decisive = sorted((c for c in results if c.decisive), key=lambda c: c.fit.aicc)
        if not decisive:
            if round_ == 1:
                notes.append(
                    Note(
                        NONE_DECISIVE, "no candidate effect is supported decisively: none selected"
                    )
                )
            break
        best = decisive[0]
        if best.confounded_with and not nuisance_stands(best, data):
            others = sorted({(effect_of(n) or n) for n in best.confounded_with} - set(SCALES))
            rivals += [best.effect, *others]
            notes.append(confounded_note(best))
            break
        close = [c for c in decisive[1:] if c.fit.aicc - best.fit.aicc < AICC_MARGIN]
        if best.effect not in LIBRARY:  # an opt-in nuisance: a condition of the bench
            if close:  # as like an effect as not: neither is claimed
                rivals += [best.effect, close[0].effect]
                notes.append(rivals_note(best.effect, close[0].effect))
                break
            problem = with_nuisance(problem, best.effect)
            notes.append(nuisance_note(best))
            like = lookalike(results, best)
            if like is not None:
                notes.append(nuisance_lookalike_note(best, like))
            current, current_cv = best.fit, best.cv_rmse
            continue
        rival = close[0].effect if close else None
        previous = (current, current_cv)
        chosen.append(LIBRARY[best.effect])
        current, current_cv = best.fit, best.cv_rmse
    if rival is not None:
        # The last effect chosen had a rival nearly as good, and no later round found a
        # decisive addition to it: the data cannot say which of the two it is.
        dropped = chosen.pop()
        rivals += [dropped.name, rival]
        notes.append(rivals_note(dropped.name, rival))
        current, current_cv = previous
    return problem, chosen, current, current_cv, tried, rivals, round_


def select_effects(problem, data, candidates=None, max_effects=2, progress=None, workers=1):
    """Forward selection of the effects the declared model lacks (see the module).

    Parameters
    ----------
    problem : Problem
    data : Measurements
    candidates : sequence of str, optional
        Effect names to try (default every library effect that applies to the data).
    max_effects : int
        Rounds of selection.
    progress : tmpopt.runtime.progress.ProgressFactory, optional
        One bar over the fits (their number is not known in advance).
    workers : int
        Processes over the candidates of a round.

    Returns
    -------
    Selection
    """
    fitter = fitter_for(data)
    pool = [LIBRARY[n] for n in (candidates or LIBRARY) if data.kind in LIBRARY[n].applies_to]
    bar = (progress or silent)("fits", None)
    folds, baseline, baseline_cv, notes = _baseline(fitter, problem, data, bar)
    declared_simulates = not any(
        t.startswith((DECLARED_CANNOT_SIMULATE, CANNOT_BE_FITTED)) for t in baseline.notes
    )
    problem, chosen, current, current_cv, tried, rivals, round_ = _forward(
        fitter, problem, data, pool, baseline, baseline_cv, max_effects, workers, bar, notes
    )
    if not current.fitted and not any(c.fit is not None for c in tried):
        bar.close()
        failed = "; ".join(f"{c.effect}: {c.message}" for c in tried if c.failed)
        raise SolveError(
            f"{baseline.notes[0]}, and no candidate effect could be fitted either"
            + (f" ({failed})" if failed else "")
        )
    if len(chosen) > 1:
        chosen, current, current_cv = _backward(
            problem, data, chosen, current, current_cv, workers, bar, tried, notes, round_ + 1
        )
    consistent, test = closing_notes(fitter, data, baseline, current, tried, chosen, rivals, notes)
    bar.close()
    return Selection(
        baseline=baseline,
        baseline_cv_rmse=baseline_cv,
        candidates=tuple(tried),
        final=current,
        final_cv_rmse=current_cv,
        notes=tuple(notes),
        consistent_with_noise=consistent,
        whiteness_test=test,
        rivals=tuple(dict.fromkeys(rivals)),
        declared_simulates=declared_simulates,
        cross_validation=folds.description,
    )
