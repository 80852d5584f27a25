"""The selection's logic when the declared model cannot be fitted, on a stand-in fitter
whose fits are given (what a fit finds is tested against bench files elsewhere).

Issue 40's light jumper filmed near full extension (``bench_calibrate_matrix.py``, "light,
near full extension", seed 1): the declared model's bellow reaches full extension, where
the force law diverges, and no start of its trajectory fit converged, so calibrate
exited 3. A model with distributed mass fits that file to the noise (mass_share 0.50003,
truth 0.5, measured with the matrix). The calibration must go on without the baseline.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

from tmpopt.calibration import report, selection
from tmpopt.calibration.effects import LIBRARY, TRAJECTORIES
from tmpopt.calibration.fit import CANNOT_BE_FITTED, ModelFit
from tmpopt.calibration.fitters import Folds, TrajectoriesFitter
from tmpopt.calibration.notes import DECLARED_MODEL
from tmpopt.errors import SolveError

#: Rows of the stand-in video (two heights each: 2 x 50 values).
ROWS = 50


class GivenFits(TrajectoriesFitter):
    """A trajectory fitter whose fits are given: residual sums by effects, every other
    model failing to converge."""

    def __init__(self, rss: dict[tuple[str, ...], float]):
        self.rss = rss

    def fit(self, problem, data, effects=(), *, fit_rows=None, covariance=True, start=None,
            held=None, warm=None):  # fmt: skip
        names = tuple(e.name for e in effects)
        if names not in self.rss:
            raise SolveError(f"the trajectory fit ({', '.join(names) or 'baseline'}) did "
                             "not converge: Infeasible_Problem_Detected")  # fmt: skip
        parameters = [p.name for e in effects for p in e.parameters]
        k = len(parameters)
        residual = np.full(2 * ROWS, math.sqrt(self.rss[names] / (2 * ROWS)))
        return ModelFit(
            effects=names, names=tuple(parameters), units=("-",) * k, roles=("effect",) * k,
            values=np.ones(k), ci95=np.full(k, 0.1), identification=("estimated",) * k,
            starts=np.zeros(k), lower=np.full(k, -10.0), upper=np.full(k, 10.0),
            correlation=np.eye(k), residual=residual, model=np.zeros(2 * ROWS),
            rss=self.rss[names], n=2 * ROWS, status="Solve_Succeeded", unit="m",
        )  # fmt: skip

    def folds(self, data):
        return Folds((), "n/a: given fits")

    def whiteness(self, data, fit):
        return True, "given"


@pytest.fixture
def video():
    frame = pd.DataFrame({"time_s": np.arange(ROWS) / 100.0, "trial": 0})
    return SimpleNamespace(kind=TRAJECTORIES, frame=frame, groups=[0])


def _select(monkeypatch, video, rss):
    fitter = GivenFits(rss)
    monkeypatch.setattr(selection, "fitter_for", lambda data: fitter)
    monkeypatch.setattr(report, "fitter_for", lambda data: fitter)
    return selection.select_effects(None, video, max_effects=1)


def test_a_declared_model_that_cannot_be_fitted_leaves_the_candidates_to_decide(monkeypatch, video):
    # Neither candidate has a finite fall of the AICc: the one with the lower AICc wins,
    # and a rival within the margin would have been named (here 2 * 50 * log 2 = 69 apart).
    chosen = _select(monkeypatch, video, {("viscous_damping",): 1e-4, ("distributed_mass",): 5e-5})
    assert chosen.selected == ("distributed_mass",)
    assert not chosen.baseline.fitted and math.isinf(chosen.baseline.aicc)
    assert not chosen.declared_simulates and not chosen.rivals
    (note,) = [n for n in chosen.notes if n.kind == DECLARED_MODEL]
    assert note.text.startswith(CANNOT_BE_FITTED) and "Infeasible_Problem_Detected" in note.text
    before, reason = report.error_before(video, chosen)
    assert before is None and reason == note.text
    failed = {c.effect for c in chosen.candidates if c.failed}
    applicable = {n for n, e in LIBRARY.items() if TRAJECTORIES in e.applies_to}
    assert failed == applicable - {"viscous_damping", "distributed_mass"}
    baseline_row = report.candidate_rows(video, chosen)[1]
    assert baseline_row == ("baseline", "-", "-", "-", "n/a",
                            "declared model: could not be fitted")  # fmt: skip


def test_two_candidates_within_the_margin_are_rivals_even_against_no_baseline(monkeypatch, video):
    # AICc 100 log(rss / 100) + 2 k ...: 2e-5 against 2.1e-5 is 4.9 apart, under the margin.
    chosen = _select(monkeypatch, video, {("viscous_damping",): 2.1e-5, ("hysteresis",): 2e-5})
    assert chosen.selected == () and set(chosen.rivals) == {"viscous_damping", "hysteresis"}
    # The final model is the baseline, not fitted: no account of the data, so not noise.
    assert not chosen.final.fitted and not chosen.consistent_with_noise


def test_when_nothing_can_be_fitted_the_error_names_the_declared_model_and_every_candidate(
    monkeypatch, video
):
    with pytest.raises(SolveError) as raised:
        _select(monkeypatch, video, {})
    text = str(raised.value)
    assert text.startswith(CANNOT_BE_FITTED) and "no candidate effect could be fitted" in text
    for name, effect in LIBRARY.items():
        assert (f"{name}: the trajectory fit ({name})" in text) == (
            TRAJECTORIES in effect.applies_to
        )


class CountedFolds(GivenFits):
    """:class:`GivenFits` with two folds, counting the fold fits of each model."""

    def __init__(self, rss):
        super().__init__(rss)
        self.fold_fits: dict[tuple[str, ...], int] = {}

    def fit(self, problem, data, effects=(), *, fit_rows=None, **options):
        if fit_rows is not None:
            names = tuple(e.name for e in effects)
            self.fold_fits[names] = self.fold_fits.get(names, 0) + 1
        return super().fit(problem, data, effects, fit_rows=fit_rows, **options)

    def folds(self, data):
        first = np.arange(ROWS) < ROWS // 2
        return Folds((first, ~first), "two halves")


def test_a_held_out_error_is_computed_only_where_it_can_decide(monkeypatch, video):
    # A candidate decides only if its AICc falls by 10 (then its held-out error must fall
    # by 10 % too): the folds of the others are not fitted, and their verdicts are those
    # of the AICc alone. 100 log(rss / 100): viscous damping falls by 69, hysteresis by 1.
    fitter = CountedFolds({(): 1e-4, ("viscous_damping",): 5e-5, ("hysteresis",): 0.99e-4})
    monkeypatch.setattr(selection, "fitter_for", lambda data: fitter)
    chosen = selection.select_effects(None, video, max_effects=1)
    assert chosen.selected == ("viscous_damping",)
    assert fitter.fold_fits == {(): 2, ("viscous_damping",): 2}
    by_effect = {c.effect: c for c in chosen.candidates}
    assert math.isnan(by_effect["hysteresis"].cv_rmse)
    assert by_effect["hysteresis"].message == "not decisive (delta AICc 1.0)"
    # A held-out error is the RMSE of the held-out halves: sqrt(rss / 100) here.
    assert by_effect["viscous_damping"].cv_rmse == pytest.approx(math.sqrt(5e-5 / 100))
