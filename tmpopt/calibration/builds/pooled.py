"""One model for a batch of built jumpers: effects chosen on the pooled evidence of every
file, then each file fitted with them.

A batch is several bellows of one design, each measured once (a tester log, a video or
jump summaries). Their own deviations from the declared model are what the batch is to
measure, so each file is fitted with its own parameters; but the *model* must be the same
for all, or the spread of a parameter would mix bellows fitted with it and bellows fitted
without. The effects are therefore chosen by forward selection on the pooled AICc: the
files are independent and have their own parameters, so the batch's AICc is the sum of
the files', and adding an effect to every file is decisive when that sum falls by
:data:`~tmpopt.calibration.notes.AICC_MARGIN` or more. Per-file selection, with its folds
and rivals (:mod:`tmpopt.calibration.selection`), answers another question (which effect
does this bellow show) and is not run.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path

from tmpopt.calibration.effects import LIBRARY
from tmpopt.calibration.fit import ModelFit
from tmpopt.calibration.fitters import fitter_for
from tmpopt.calibration.identified import fit_identified
from tmpopt.calibration.notes import AICC_MARGIN
from tmpopt.calibration.reading.headers import parse_header
from tmpopt.errors import DataError, SolveError
from tmpopt.model import units
from tmpopt.model.geometry import FABRICATION_ACCURACY_M
from tmpopt.runtime.parallel import run_tasks
from tmpopt.runtime.progress import silent

#: At most this many effects are added to the batch's model.
MAX_EFFECTS = 2
#: A file's metadata line that names a design dimension: its name as the readers normalise
#: a header (:func:`tmpopt.calibration.reading.headers.parse_header`) -> the ``tmp:`` field.
DESIGN_KEYS = {"n": "N", "c": "c", "d": "d", "l": "l", "m": "m", "alpha": "alpha_deg",
               "alpha deg": "alpha_deg"}  # fmt: skip
#: An angle in a file's metadata differs from the problem's beyond this [deg] (a length
#: beyond :data:`tmpopt.model.geometry.FABRICATION_ACCURACY_M`).
ANGLE_TOLERANCE_DEG = 0.1


@dataclass(frozen=True)
class PooledCandidate:
    """One effect tried on every file on top of the effects chosen before it.

    Attributes
    ----------
    round : int
    effect : str
    delta_aicc : float
        The batch's AICc change (the sum of the files'), NaN when a file's fit failed.
    per_file : tuple of float
        Each file's AICc change, in the batch's order.
    decisive : bool
    failed : tuple of str
        The files whose fit with the effect failed, and why.
    """

    round: int
    effect: str
    delta_aicc: float
    per_file: tuple[float, ...]
    decisive: bool
    failed: tuple[str, ...] = ()


@dataclass(frozen=True)
class BatchFit:
    """The batch's model and each file's fit with it.

    Attributes
    ----------
    paths : tuple of Path
        The files, one per jumper, in the order given.
    effects : tuple of str
        The effects of the batch's model, in the order they were chosen.
    fits : tuple of ModelFit
        Each file's fit with those effects (with intervals).
    baselines : tuple of ModelFit
        Each file's fit of the declared model.
    candidates : tuple of PooledCandidate
        Every effect tried, round by round.
    rule : str
        How the effects were chosen, as the report says it.
    notes : tuple of str
        What the choice could not settle: a rival effect nearly as good as the one chosen.
    """

    paths: tuple[Path, ...]
    effects: tuple[str, ...]
    fits: tuple[ModelFit, ...]
    baselines: tuple[ModelFit, ...]
    candidates: tuple[PooledCandidate, ...]
    rule: str
    notes: tuple[str, ...] = ()


class BatchFileError(DataError):
    """A file of the batch that cannot be fitted; ``path`` names it."""

    def __init__(self, path, message: str):
        super().__init__(f"{path}: {message}")
        self.path = Path(path)


def fit_batch(problem, datasets, candidates=None, max_effects=MAX_EFFECTS, workers=1,
              progress=None, on_fitted=None) -> BatchFit:  # fmt: skip
    """Choose the batch's effects on the pooled AICc and fit every file with them.

    Parameters
    ----------
    problem : Problem
        The declared model of the batch's design.
    datasets : sequence of Measurements
        One per jumper; kinds may be mixed.
    candidates : sequence of str, optional
        Effects to try (default: every library effect that applies to every file).
    max_effects : int
    workers : int
        Processes over the files' fits.
    progress : ProgressFactory, optional
    on_fitted : callable, optional
        ``on_fitted(index, fit)`` for each file's declared-model fit as it is known, so
        that a caller can keep what was fitted when a later file fails.

    Raises
    ------
    BatchFileError
        Naming the first file whose declared-model fit fails.
    """
    datasets = list(datasets)
    names = candidates or list(LIBRARY)
    pool = [n for n in names if all(d.kind in LIBRARY[n].applies_to for d in datasets)]
    bar = (progress or silent)("fits", None)
    bar.set_postfix_str("declared model")
    [baselines] = _fit_all(problem, datasets, [()], [None] * len(datasets), workers, bar)
    if on_fitted is not None:  # before a failure is raised: what was fitted is kept
        for i, (fit, _) in enumerate(baselines):
            if fit is not None:
                on_fitted(i, fit)
    for data, (fit, error) in zip(datasets, baselines, strict=True):
        if fit is None:
            raise BatchFileError(data.path, f"the declared model cannot be fitted: {error}")
    current = [fit for fit, _ in baselines]
    chosen: list[str] = []
    tried: list[PooledCandidate] = []
    notes: list[str] = []
    for round_ in range(1, max_effects + 1):
        bar.set_postfix_str(f"round {round_}")
        todo = [n for n in pool if n not in chosen]
        # One set of tasks for the whole round, every file with every candidate: the
        # workers stay busy across the candidates, and their pool is made once a round.
        rounds = _fit_all(problem, datasets, [(*chosen, e) for e in todo], current, workers, bar)
        results = dict(zip(todo, rounds, strict=True))
        tried += [_candidate(round_, e, results[e], current, datasets) for e in todo]
        this_round = [c for c in tried if c.round == round_ and c.decisive]
        if not this_round:
            break
        best = min(this_round, key=lambda c: c.delta_aicc)
        notes += [
            f"round {round_}: {c.effect} explains the batch nearly as well as {best.effect} "
            f"(batch AICc {c.delta_aicc:.1f} against {best.delta_aicc:.1f}): the batch cannot "
            f"tell them apart, and the population is that of the model with {best.effect}"
            for c in this_round
            if c is not best and c.delta_aicc - best.delta_aicc < AICC_MARGIN
        ]
        chosen.append(best.effect)
        current = [fit for fit, _ in results[best.effect]]
    bar.close()
    rule = (
        f"forward selection on the batch's AICc (the sum of the {len(datasets)} files', each "
        f"with its own parameters): an effect is added to every file when the sum falls by "
        f"at least {AICC_MARGIN:g}, at most {max_effects} effects; tried: {', '.join(pool)}"
    )
    return BatchFit(
        paths=tuple(Path(d.path) for d in datasets),
        effects=tuple(chosen),
        fits=tuple(current),
        baselines=tuple(fit for fit, _ in baselines),
        candidates=tuple(tried),
        rule=rule,
        notes=tuple(notes),
    )


def check_design(problem, data) -> None:
    """Refuse a file whose metadata lines give a design other than the problem's.

    Instruments and notebooks often write the specimen above the header (``N, 8`` or
    ``d (mm), 34.2``). A key is read as a column header is (its unit in brackets, after an
    underscore or as a last word), a value's unit may follow its number; lengths without a
    unit are in metres, but a bare value above 1 is read as millimetres, as no bellow
    dimension is a metre. Angles are in degrees.

    Raises
    ------
    BatchFileError
        Naming the file, the dimension, its value and the problem's.
    """
    design = problem.tmp
    if data.reading is None or design is None:
        return
    for key, value in data.reading.metadata:
        header = parse_header(key.strip().rstrip(":"))
        number = re.match(r"\s*([-+]?[0-9]*[.,]?[0-9]+(?:[eE][-+]?[0-9]+)?)\s*(\S*)", value)
        if not number or header.name not in DESIGN_KEYS:
            continue
        field = DESIGN_KEYS[header.name]
        given = float(number.group(1).replace(",", "."))
        unit = header.unit or units.canonical_unit(number.group(2))
        declared = float(getattr(design, field))
        if field == "N":
            differs = given != declared
        elif field == "alpha_deg":
            differs = abs(given - declared) > ANGLE_TOLERANCE_DEG
        else:
            if unit is not None and units.dimension(unit) == "length":
                given *= units.factor(unit)
            elif given > 1:
                given *= units.factor("mm")
            differs = abs(given - declared) > FABRICATION_ACCURACY_M
        if differs:
            raise BatchFileError(
                data.path,
                f"its metadata give {field} = {given:g}, the problem's design has "
                f"{field} = {declared:g}: a batch is bellows of the problem's one design",
            )


def _candidate(round_, effect, outcomes, current, datasets) -> PooledCandidate:
    failed = tuple(
        f"{d.path}: {error}"
        for d, (fit, error) in zip(datasets, outcomes, strict=True)
        if fit is None
    )
    per_file = tuple(
        math.nan if fit is None else fit.aicc - base.aicc
        for (fit, _), base in zip(outcomes, current, strict=True)
    )
    delta = math.nan if failed else math.fsum(per_file)
    return PooledCandidate(round_, effect, delta, per_file, delta <= -AICC_MARGIN, failed)


def _fit_all(problem, datasets, effect_sets, smaller, workers, bar) -> list[list]:
    """Each file's fit with each of ``effect_sets`` (``(fit, "")`` or ``(None, why)``), one
    list per set, each started from the file's fit of the smaller model in ``smaller``: its
    optimum, and where its fitter can, its solution (so a candidate is never worse than the
    model it extends). One :func:`run_tasks` call for all of them."""
    tasks = [
        (problem, data, tuple(effects), fit)
        for effects in effect_sets
        for data, fit in zip(datasets, smaller, strict=True)
    ]
    outcomes = run_tasks(_fit_task, tasks, workers=workers)
    bar.update(len(tasks))
    n = len(datasets)
    return [outcomes[i * n : (i + 1) * n] for i in range(len(effect_sets))]


def _fit_task(task):
    """One file's fit (a task for parallel workers)."""
    problem, data, names, smaller = task
    fitter = fitter_for(data)
    start = warm = None
    if smaller is not None:
        start = dict(zip(smaller.names, map(float, smaller.values), strict=True))
        warm = smaller.solution if fitter.nested_warm_start else None
    effects = [LIBRARY[n] for n in names]
    try:
        return fit_identified(fitter, problem, data, effects, start=start, warm=warm), ""
    except SolveError as exc:
        return None, str(exc)
