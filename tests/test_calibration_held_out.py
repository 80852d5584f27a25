"""The held-out errors of a video's folds taken from the full fit's linearization
(tmpopt.calibration.trajectory.held_out) against the folds solved as nonlinear fits, on
videos of the independent bench (tests/independent/bench.py: SciPy's LSODA on the
Appendix A force law, a camera's clock, marker offsets, dropped frames)."""

from __future__ import annotations

import numpy as np
import pytest

import tmpopt
from tmpopt.calibration.data import read_measurements
from tmpopt.calibration.effects import LIBRARY
from tmpopt.calibration.fitters import TrajectoriesFitter, fitter_for
from tmpopt.calibration.identified import cross_validation_rmse, fit_identified
from tmpopt.calibration.trajectory import held_out
from tmpopt.calibration.trajectory.trials import tracking_noise

from .conftest import PROBLEMS
from .independent import bench
from .independent.bench import NONLINEAR, Effects


@pytest.fixture(scope="module")
def nonlinear():
    return tmpopt.load_problem(PROBLEMS / "nonlinear_jumper_110mm.yaml")


def _solved_folds(monkeypatch, fitter, problem, data, effects, full) -> float:
    """The held-out RMSE with every fold fitted (the linearization switched off)."""
    with monkeypatch.context() as patch:
        patch.setattr(TrajectoriesFitter, "linearized_held_out", lambda *args: None)
        return cross_validation_rmse(fitter, problem, data, effects, fitter.folds(data), full)


def test_a_fitting_models_linearized_folds_are_its_solved_folds(nonlinear, tmp_path, monkeypatch):
    bench.video_trajectories(
        NONLINEAR, tmp_path / "video.csv", effects=Effects(viscous=0.0657), fps=300.0, seed=31
    )
    data = read_measurements(tmp_path / "video.csv")
    fitter, effects = fitter_for(data), (LIBRARY["viscous_damping"],)
    full = fit_identified(fitter, nonlinear, data, effects)
    linearized = held_out.linearized_held_out_rmse(nonlinear, data, full, fitter.folds(data))
    assert linearized is not None  # every check passed on a model that fits to the noise
    solved = _solved_folds(monkeypatch, fitter, nonlinear, data, effects, full)
    # Measured on the matrix's videos: 0.14 % at most where the checks pass.
    assert abs(linearized - solved) <= 0.005 * solved
    # What the selection computes is the linearized one.
    assert cross_validation_rmse(
        fitter, nonlinear, data, effects, fitter.folds(data), full
    ) == pytest.approx(linearized, rel=1e-12)


def test_a_misfitting_models_folds_are_solved_where_its_linearization_is_off(
    nonlinear, tmp_path, monkeypatch
):
    # A 3 degree rest-angle shift that the declared model lacks: it misfits by tens of
    # noise levels, and its folds move far from the full fit.
    bench.video_trajectories(
        NONLINEAR, tmp_path / "shift.csv", effects=Effects(rest_shift_deg=3.0), seed=32
    )
    data = read_measurements(tmp_path / "shift.csv")
    fitter = fitter_for(data)
    full = fit_identified(fitter, nonlinear, data, ())
    noise = tracking_noise(data)
    assert full.rmse > 10 * noise
    steps = held_out.fold_steps(nonlinear, data, full, fitter.folds(data))
    assert not all(held_out.accepted(checks, noise) for _, checks in steps)
    assert held_out.linearized_held_out_rmse(nonlinear, data, full, fitter.folds(data)) is None
    # The refusal was warranted: the unchecked linearized held-out error is off the solved
    # folds' by more than the selection's 10 % margin (measured: 38-41 % on such videos).
    unchecked = float(np.sqrt(np.mean(np.concatenate([r**2 for r, _ in steps]))))
    solved = _solved_folds(monkeypatch, fitter, nonlinear, data, (), full)
    assert abs(unchecked - solved) > 0.10 * solved
