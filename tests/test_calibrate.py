"""The baseline fit of tester cycles: recovering known scales, and a residual analysis that
sees an undeclared hysteresis and sees nothing in clean data."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

import tmpopt
from tmpopt import tmp
from tmpopt.calibrate import cycle_efficiency, fit_baseline, ljung_box, residual_report
from tmpopt.data import read_measurements

from .conftest import PROBLEMS


@pytest.fixture(scope="module")
def problem():
    return tmpopt.load_problem(PROBLEMS / "nonlinear_jumper.yaml")


def synthetic_cycles(problem, tmp_path, kM_scale, kS_scale, loss=0.0, noise=0.0, seed=0):
    """Tester cycles from the model itself: scaled crease stiffness, an optional
    rate-independent loss factor (force above the elastic one when loading, below when
    unloading), optional white noise [N]."""
    geometry, crease = problem.geometry(), problem.crease_model()
    scaled = tmp.Crease(
        crease.kM_hat * kM_scale,
        crease.kS_hat * kS_scale,
        crease.theta_M0,
        crease.theta_1,
        crease.theta_2,
        crease.main_fold_factor,
    )
    rng = np.random.default_rng(seed)
    rows, t0 = [], 0.0
    for cycle, duration in enumerate((10.0, 20.0, 40.0)):
        t = np.linspace(0.0, duration, 301)
        u = 0.100 * (1 - np.abs(2 * t / duration - 1))
        s = math.sin(crease.theta_M0) - u / (geometry.N * geometry.d)
        elastic = np.asarray(tmp.force(s, geometry, scaled), float).ravel()
        direction = np.sign(np.gradient(u, t))
        force = elastic * (1 + loss * direction) + noise * rng.standard_normal(t.size)
        rows.append(
            pd.DataFrame({"time_s": t0 + t, "displacement_m": u, "force_N": force, "cycle": cycle})
        )
        t0 += duration + 1.0
    path = tmp_path / "cycles.csv"
    pd.concat(rows, ignore_index=True).to_csv(path, index=False)
    return read_measurements(path)


def test_known_scales_are_recovered_from_noiseless_cycles(problem, tmp_path):
    data = synthetic_cycles(problem, tmp_path, 1.3, 0.7)
    fit = fit_baseline(problem, data)
    np.testing.assert_allclose(fit.values, [1.3, 0.7], rtol=1e-8)
    assert np.max(np.abs(fit.residual_N)) < 1e-8


def test_noisy_cycles_give_honest_confidence_intervals(problem, tmp_path):
    data = synthetic_cycles(problem, tmp_path, 1.3, 0.7, noise=0.02, seed=4)
    fit = fit_baseline(problem, data)
    assert np.all(np.abs(fit.values - [1.3, 0.7]) < fit.ci95)  # the truth inside the 95 % CI
    report = residual_report(data, fit.residual_N)
    assert report["ljung_box_p"] > 0.01  # white noise looks white
    assert abs(report["corr_velocity_sign"]) < 0.2


def test_an_undeclared_hysteresis_shows_in_the_residual(problem, tmp_path):
    data = synthetic_cycles(problem, tmp_path, 1.0, 1.0, loss=0.05, noise=0.005, seed=1)
    fit = fit_baseline(problem, data)
    report = residual_report(data, fit.residual_N)
    assert report["ljung_box_p"] < 1e-6  # not white
    assert report["corr_velocity_sign"] > 0.5  # above when loading, below when unloading
    assert report["mean_residual_loading_N"] > 0 > report["mean_residual_unloading_N"]
    efficiency = cycle_efficiency(data)
    # A loss factor of 5 %: eta = (1 - 0.05) / (1 + 0.05) in every cycle, whatever the rate.
    np.testing.assert_allclose(efficiency.efficiency, 0.95 / 1.05, rtol=2e-3)


def test_ljung_box_of_a_random_walk_is_not_white():
    rng = np.random.default_rng(0)
    assert ljung_box(rng.standard_normal(500))[1] > 0.01
    assert ljung_box(np.cumsum(rng.standard_normal(500)))[1] < 1e-10


def test_calibrate_command_writes_the_fit_and_the_residual(problem, tmp_path):
    from tmpopt.cli import main

    data = synthetic_cycles(problem, tmp_path, 1.2, 0.9, loss=0.03, noise=0.005)
    out = tmp_path / "out"
    code = main(
        ["calibrate", str(PROBLEMS / "nonlinear_jumper.yaml"), str(data.path), "--out", str(out)]
    )
    assert code == 0
    assert {p.name for p in out.iterdir()} == {
        "fit.csv",
        "residuals.csv",
        "residual_report.csv",
        "efficiency.csv",
        "candidates.csv",
        "selected_fit.csv",
        "run.json",
    }
    report = pd.read_csv(out / "residual_report.csv").iloc[0]
    assert report.corr_velocity_sign > 0.5
    assert list(pd.read_csv(out / "selected_fit.csv").parameter) == ["kM_scale", "kS_scale", "eta"]


def test_calibrate_rejects_jump_data_for_the_baseline_fit(problem, tmp_path, capsys):
    from tmpopt.cli import main

    path = tmp_path / "jump.csv"
    pd.DataFrame({"time_s": [0.0, 0.1], "y1_m": [0.0, 0.1], "y2_m": [0.2, 0.3]}).to_csv(
        path, index=False
    )
    assert main(["calibrate", str(PROBLEMS / "nonlinear_jumper.yaml"), str(path)]) == 2
    assert "takes tester cycles" in capsys.readouterr().err


def viscous_cycles(problem, tmp_path, C, noise=0.005, seed=2):
    """Tester cycles with a viscous force C du/dt added to the declared elastic force."""
    data = synthetic_cycles(problem, tmp_path, 1.0, 1.0, noise=noise, seed=seed)
    frame = data.frame[["time_s", "displacement_m", "force_N", "cycle"]].copy()
    rate = np.concatenate(
        [np.gradient(p.displacement_m, p.time_s) for _, p in frame.groupby("cycle")]
    )
    frame["force_N"] += C * rate
    path = tmp_path / "viscous.csv"
    frame.to_csv(path, index=False)
    return read_measurements(path)


@pytest.mark.slow
def test_selection_finds_an_undeclared_hysteresis_and_only_that(problem, tmp_path):
    from tmpopt.calibrate import select_effects

    data = synthetic_cycles(problem, tmp_path, 1.0, 1.0, loss=0.05, noise=0.01, seed=3)
    selection = select_effects(problem, data)
    assert selection.selected == ("hysteresis",)
    eta = selection.final.values[list(selection.final.names).index("eta")]
    half = selection.final.ci95[list(selection.final.names).index("eta")]
    assert abs(eta - 0.05) < half
    assert selection.final_cv_rmse_N < 0.5 * selection.baseline_cv_rmse_N


@pytest.mark.slow
def test_selection_finds_viscous_damping_from_cycles_at_several_rates(problem, tmp_path):
    from tmpopt.calibrate import select_effects

    data = viscous_cycles(problem, tmp_path, C=20.0)
    assert select_effects(problem, data).selected == ("viscous_damping",)


@pytest.mark.slow
def test_selection_claims_nothing_in_clean_data(problem, tmp_path):
    from tmpopt.calibrate import select_effects

    data = synthetic_cycles(problem, tmp_path, 1.1, 0.95, noise=0.01, seed=5)
    selection = select_effects(problem, data)
    assert selection.selected == ()
    assert "none selected" in selection.notes[0]


@pytest.mark.slow
def test_free_empty_fixes_the_declared_stiffness_and_still_finds_the_effect(problem, tmp_path):
    from tmpopt.calibrate import select_effects

    fixed = problem.with_updates({"calibrate.free": []})
    data = synthetic_cycles(fixed, tmp_path, 1.0, 1.0, loss=0.05, noise=0.01, seed=3)
    baseline = fit_baseline(fixed, data)
    assert baseline.names == () and baseline.status == "nothing to fit"
    selection = select_effects(fixed, data, candidates=["hysteresis", "coulomb_friction"])
    assert selection.selected == ("hysteresis",)
    assert selection.final.names == ("eta",)
    only_kS = fit_baseline(problem.with_updates({"calibrate.free": ["kS_scale"]}), data)
    assert only_kS.names == ("kS_scale",)


def test_unknown_free_parameter_is_a_problem_error(problem):
    with pytest.raises(tmpopt.ProblemError, match="calibrate.free"):
        problem.with_updates({"calibrate.free": ["stiffness"]})
