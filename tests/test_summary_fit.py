"""Calibration against jump summaries (air-time and clearance, Table 3.7)."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

import tmpopt
from tmpopt.calibration.data import read_measurements
from tmpopt.calibration.effects import LIBRARY
from tmpopt.calibration.summaries import fit_summaries
from tmpopt.numerics.simulate import SimulationSettings, simulate

from .conftest import PROBLEMS


@pytest.fixture(scope="module")
def problem():
    return tmpopt.load_problem(PROBLEMS / "nonlinear_jumper_110mm.yaml")


def summaries(path, airtime, clearance, airtime_std=0.004, clearance_std=0.004, trials=10):
    pd.DataFrame(
        {
            "airtime_s": [airtime],
            "clearance_m": [clearance],
            "airtime_std_s": [airtime_std],
            "clearance_std_m": [clearance_std],
            "trials": [trials],
        }
    ).to_csv(path, index=False)
    return read_measurements(path)


def test_the_declared_summary_model_is_the_simulated_jump(problem, tmp_path):
    """Nothing free (free: []): the collocated model's air-time and clearance are the
    reference simulator's, a second method, to the collocation's accuracy."""
    data = summaries(tmp_path / "j.csv", 0.461, 0.2597)
    fit = fit_summaries(problem, data)
    reference = simulate(problem, SimulationSettings(rtol=1e-11, atol=1e-13))
    assert fit.names == ()
    np.testing.assert_allclose(fit.model, [reference.airtime_s, reference.clearance_m], rtol=5e-4)
    # The chi-square, by hand: residuals in standard errors, std / sqrt(trials).
    standard_error = 0.004 / np.sqrt(10)
    chi2 = ((0.461 - fit.model[0]) / standard_error) ** 2 + (
        (0.2597 - fit.model[1]) / standard_error
    ) ** 2
    np.testing.assert_allclose(fit.rss, chi2, rtol=1e-9)
    np.testing.assert_allclose(fit.residual, [0.461 - fit.model[0], 0.2597 - fit.model[1]])


@pytest.mark.slow
def test_damping_is_recovered_from_summaries(problem, tmp_path):
    truth = 0.0657
    jump = simulate(problem.with_updates({"jumper.damping_Ns_m": truth}))
    data = summaries(tmp_path / "j.csv", jump.airtime_s, jump.clearance_m)
    fit = fit_summaries(problem, data, [LIBRARY["viscous_damping"]])
    value, half = fit.value("C"), fit.ci95[0]
    assert abs(value - truth) <= half and abs(value - truth) <= 0.2 * truth
    assert fit.rss < 1e-3  # the jump itself, so chi-square ~ 0


@pytest.mark.slow
def test_two_numbers_cannot_tell_damping_from_a_lighter_bellow(problem, tmp_path):
    """Damping and a smaller moving mass both lower air-time and clearance; one jumper's
    two averages cannot tell them apart, and the report says so instead of claiming one."""
    from tmpopt.calibration.selection import select_effects

    jump = simulate(problem.with_updates({"jumper.damping_Ns_m": 0.0657}))
    data = summaries(tmp_path / "j.csv", jump.airtime_s, jump.clearance_m, 0.014, 0.0143)
    selection = select_effects(problem, data, workers=2)
    assert selection.selected == ()
    assert any("cannot tell them apart" in note for note in selection.notes)
    fold = next(c for c in selection.candidates if c.effect == "fold_limit")
    assert fold.fit is None and "not identifiable" in fold.message


@pytest.mark.slow
def test_calibrate_predicts_the_other_jumper_out_of_sample(tmp_path):
    from tmpopt.cli import main

    out = tmp_path / "out"
    code = main(
        [
            "calibrate",
            str(PROBLEMS / "nonlinear_jumper_110mm.yaml"),
            str(PROBLEMS / "data" / "nonlinear_jumper_jumps.csv"),
            "--candidates",
            "viscous_damping",
            "--out",
            str(out),
            "--predict",
            str(PROBLEMS / "linear_jumper_110mm.yaml"),
            str(PROBLEMS / "data" / "linear_jumper_jumps.csv"),
        ]
    )
    assert code == 0
    report = json.loads((out / "calibration.json").read_text())
    assert report["data_kind"] == "jumps"
    assert report["selected_effects"] == ["viscous_damping"]
    C = report["parameters"]["C"]["value"]
    prediction = report["prediction"]
    assert prediction["applied"] == {"jumper.damping_Ns_m": pytest.approx(C)}
    corrected = prediction["corrected_model"]
    linear = tmpopt.load_problem(PROBLEMS / "linear_jumper_110mm.yaml")
    direct = simulate(linear.with_updates({"jumper.damping_Ns_m": C}))
    assert corrected["airtime_s"] == pytest.approx(direct.airtime_s, rel=1e-9)
    assert report["error_after"]["airtime_s"] < report["error_before"]["airtime_s"]
