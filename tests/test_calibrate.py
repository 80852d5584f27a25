"""The baseline fit of tester cycles: recovering known scales, and a residual analysis that
sees an undeclared hysteresis and sees nothing in clean data."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

import tmpopt
from tmpopt.calibration.data import read_measurements
from tmpopt.calibration.selection import cycle_efficiency, fit_baseline, ljung_box, residual_report
from tmpopt.model import forcelaw

from .conftest import PROBLEMS


@pytest.fixture(scope="module")
def problem():
    return tmpopt.load_problem(PROBLEMS / "nonlinear_jumper.yaml")


def synthetic_cycles(
    problem, tmp_path, kM_scale, kS_scale, loss=0.0, noise=0.0, seed=0, viscous=0.0,
    friction=0.0, drift=0.0, name="cycles.csv",
):  # fmt: skip
    """Tester cycles from the force law of ``problem``: scaled crease stiffness; an optional
    rate-independent loss factor (force above the elastic one when loading, below when
    unloading), viscous force ``viscous * du/dt``, Coulomb force ``friction`` opposing
    the motion, a load-cell drift of ``drift`` newtons over the whole test (outside the
    library); white noise [N]. Three cycles to 100 mm at three rates."""
    geometry, crease = problem.geometry(), problem.crease_model()
    scaled = forcelaw.Crease(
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
        elastic = np.asarray(forcelaw.force(s, geometry, scaled), float).ravel()
        rate = np.gradient(u, t)
        direction = np.sign(rate)
        force = (
            elastic * (1 + loss * direction)
            + viscous * rate
            + friction * direction
            + drift * (t0 + t) / 73.0
            + noise * rng.standard_normal(t.size)
        )
        rows.append(
            pd.DataFrame({"time_s": t0 + t, "displacement_m": u, "force_N": force, "cycle": cycle})
        )
        t0 += duration + 1.0
    path = tmp_path / name
    pd.concat(rows, ignore_index=True).to_csv(path, index=False)
    return read_measurements(path)


def test_known_scales_are_recovered_from_noiseless_cycles(problem, tmp_path):
    data = synthetic_cycles(problem, tmp_path, 1.3, 0.7)
    fit = fit_baseline(problem, data)
    np.testing.assert_allclose(fit.values, [1.3, 0.7], rtol=1e-8)
    assert np.max(np.abs(fit.residual)) < 1e-8


def test_noisy_cycles_give_honest_confidence_intervals(problem, tmp_path):
    data = synthetic_cycles(problem, tmp_path, 1.3, 0.7, noise=0.02, seed=4)
    fit = fit_baseline(problem, data)
    assert np.all(np.abs(fit.values - [1.3, 0.7]) < fit.ci95)  # the truth inside the 95 % CI
    report = residual_report(data, fit.residual)
    assert report["ljung_box_p"] > 0.01  # white noise looks white
    assert abs(report["corr_velocity_sign"]) < 0.2


def test_an_undeclared_hysteresis_shows_in_the_residual(problem, tmp_path):
    data = synthetic_cycles(problem, tmp_path, 1.0, 1.0, loss=0.05, noise=0.005, seed=1)
    fit = fit_baseline(problem, data)
    report = residual_report(data, fit.residual)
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


def test_calibrate_command_writes_the_report(problem, tmp_path):
    import json

    from tmpopt.cli import main

    data = synthetic_cycles(problem, tmp_path, 1.2, 0.9, loss=0.03, noise=0.005)
    out = tmp_path / "out"
    new = tmp_path / "calibrated.yaml"
    code = main(
        ["calibrate", str(PROBLEMS / "nonlinear_jumper.yaml"), str(data.path), "--out", str(out),
         "--write-problem", str(new)]
    )  # fmt: skip
    assert code == 0
    assert {p.name for p in out.iterdir()} == {
        "calibration.json",
        "calibration.csv",
        "residuals.csv",
        "fit.png",
        "residuals.png",
        "efficiency.csv",
        "run.json",
    }
    report = json.loads((out / "calibration.json").read_text())
    assert report["data_kind"] == "cycles"
    assert report["selected_effects"] == ["hysteresis"]
    assert set(report["parameters"]) == {"kM_scale", "kS_scale", "eta"}
    assert abs(report["parameters"]["eta"]["value"] - 0.03) < 0.002
    assert report["error_after"] < 0.5 * report["error_before"]
    assert report["residual_consistent_with_noise"] is True
    assert report["baseline"]["residual"]["corr_velocity_sign"] > 0.5
    assert {c["effect"] for c in report["candidates"]} >= {"hysteresis", "viscous_damping"}
    models = pd.read_csv(out / "calibration.csv")
    assert models.model.iloc[0] == "baseline" and len(models) == 1 + len(report["candidates"])
    # The corrected problem carries the refitted stiffness; hysteresis has no design term.
    written = tmpopt.load_problem(new)
    assert written.name == "nonlinear_jumper_calibrated"
    np.testing.assert_allclose(
        written.crease.kM_hat, problem.crease.kM_hat * report["parameters"]["kM_scale"]["value"]
    )
    assert "hysteresis" in new.read_text().splitlines()[1]


def test_calibrate_refuses_a_trajectory_too_short_to_fit(problem, tmp_path, capsys):
    from tmpopt.cli import main

    path = tmp_path / "jump.csv"
    pd.DataFrame({"time_s": [0.0, 0.1], "y1_m": [0.0, 0.1], "y2_m": [0.2, 0.3]}).to_csv(
        path, index=False
    )
    assert main(["calibrate", str(PROBLEMS / "nonlinear_jumper.yaml"), str(path)]) == 2
    assert "fewer than 3 frames" in capsys.readouterr().err


TESTER_NOISE_N = 0.01
#: Noise seed of the cases below. Not 1: the first 301 normals of default_rng(1) fail the
#: Ljung-Box test themselves (p = 0.0007, a 1-in-1400 draw), so any correct fit to them
#: would be called not white.
CYCLE_SEED = 0
CYCLE_CASES = {
    # effect: (calibrate.free, synthetic_cycles arguments, problem updates, truth)
    "viscous_damping": (None, {"viscous": 20.0}, {}, {"C": 20.0}),
    "hysteresis": (None, {"loss": 0.05}, {}, {"eta": 0.05}),
    "coulomb_friction": (None, {"friction": 0.1}, {}, {"F_c": 0.1}),
    # The compression from 60 deg to 30 deg crosses the lower fold limit only: its shift is
    # what cycles can show (with the stiffness measured separately, free: []).
    "fold_limit": ([], {}, {"crease.fold_limits_deg": [34, 70]}, {"delta_theta_1": -4}),
    "rest_angle": ([], {}, {"crease.theta_M0_deg": 62}, {"delta_theta_M0": 2}),
}


@pytest.mark.slow
@pytest.mark.parametrize("effect", list(CYCLE_CASES))
def test_an_undeclared_effect_is_found_in_tester_cycles(problem, tmp_path, effect):
    from tmpopt.calibration.selection import select_effects

    free, arguments, updates, truth = CYCLE_CASES[effect]
    declared = problem if free is None else problem.with_updates({"calibrate.free": free})
    source = declared.with_updates(updates) if updates else declared
    data = synthetic_cycles(
        source, tmp_path, 1.0, 1.0, noise=TESTER_NOISE_N, seed=CYCLE_SEED, **arguments
    )
    selection = select_effects(declared, data, workers=2)
    assert selection.selected == (effect,), selection.notes
    assert selection.consistent_with_noise
    final = selection.final
    for name, value in truth.items():
        value = math.radians(value) if name.startswith("delta_") else value
        i = final.names.index(name)
        assert abs(final.values[i] - value) <= final.ci95[i], (name, final.values[i], value)
        assert abs(final.values[i] - value) <= 0.2 * abs(value)
    assert final.rmse <= 1.3 * TESTER_NOISE_N
    assert selection.baseline.rmse > 2 * TESTER_NOISE_N


@pytest.mark.slow
def test_two_effects_at_once_are_both_found(problem, tmp_path):
    from tmpopt.calibration.selection import select_effects

    data = synthetic_cycles(
        problem, tmp_path, 1.0, 1.0, loss=0.05, viscous=20.0, noise=TESTER_NOISE_N, seed=2
    )
    selection = select_effects(problem, data, workers=2)
    assert set(selection.selected) == {"hysteresis", "viscous_damping"}
    assert selection.consistent_with_noise
    assert abs(selection.final.value("eta") - 0.05) < 0.2 * 0.05
    assert abs(selection.final.value("C") - 20.0) < 0.2 * 20.0


@pytest.mark.slow
def test_a_drift_outside_the_library_is_not_forced_onto_an_effect(problem, tmp_path):
    from tmpopt.calibration.selection import select_effects

    data = synthetic_cycles(problem, tmp_path, 1.0, 1.0, drift=0.1, noise=TESTER_NOISE_N, seed=3)
    selection = select_effects(problem, data, workers=2)
    assert not selection.consistent_with_noise
    assert any("not consistent with noise" in note for note in selection.notes)


@pytest.mark.slow
def test_selection_claims_nothing_in_clean_data(problem, tmp_path):
    from tmpopt.calibration.selection import select_effects

    data = synthetic_cycles(problem, tmp_path, 1.1, 0.95, noise=0.01, seed=5)
    selection = select_effects(problem, data, workers=2)
    assert selection.selected == ()
    assert "none selected" in selection.notes[0]


def test_free_empty_fixes_the_declared_stiffness(problem, tmp_path):
    fixed = problem.with_updates({"calibrate.free": []})
    data = synthetic_cycles(fixed, tmp_path, 1.0, 1.0, loss=0.05, noise=0.01, seed=3)
    baseline = fit_baseline(fixed, data)
    assert baseline.names == () and baseline.status == "nothing to fit"
    only_kS = fit_baseline(problem.with_updates({"calibrate.free": ["kS_scale"]}), data)
    assert only_kS.names == ("kS_scale",)


def test_unknown_free_parameter_is_a_problem_error(problem):
    with pytest.raises(tmpopt.ProblemError, match="calibrate.free"):
        problem.with_updates({"calibrate.free": ["stiffness"]})
