"""Calibration against jump summaries (Table 3.7's kind of file): rows of air-time and
clearance averaged over ten hand releases each (LSODA from the Appendix A force law, the
release compression scattered by 1 mm), at one release height or at several."""

from __future__ import annotations

import pytest

import tmpopt
from tmpopt.calibration.data import read_measurements
from tmpopt.calibration.selection import select_effects

from .calibration_checks import assert_recovered, assert_valid_json
from .conftest import PROBLEMS
from .independent import bench
from .independent.bench import NONLINEAR, Effects

HEIGHTS = (0.070, 0.085, 0.100, 0.115, 0.130)


@pytest.fixture(scope="module")
def nonlinear():
    return tmpopt.load_problem(PROBLEMS / "nonlinear_jumper_110mm.yaml")


@pytest.mark.parametrize(
    ("effects", "effect", "truth"),
    [
        (Effects(viscous=0.0657), "viscous_damping", {"C": 0.0657}),
        (Effects(mass_share=0.6), "distributed_mass", {"mass_share": 0.6}),
    ],
)
def test_several_release_heights_tell_damping_from_a_lighter_bellow(
    nonlinear, tmp_path, effects, effect, truth
):
    bench.jump_summaries(
        NONLINEAR, tmp_path / "jumps.csv", compressions_m=HEIGHTS, effects=effects,
        scatter_m=0.001, seed=1,
    )  # fmt: skip
    selection = select_effects(nonlinear, read_measurements(tmp_path / "jumps.csv"), workers=2)
    assert selection.selected == (effect,), [n.text for n in selection.notes]
    assert selection.consistent_with_noise
    assert_recovered(selection.final, truth)


def test_one_release_height_cannot_tell_them_apart_and_says_so(nonlinear, tmp_path):
    bench.jump_summaries(
        NONLINEAR, tmp_path / "one.csv", compressions_m=(0.110,), effects=Effects(viscous=0.0657),
        scatter_m=0.001, seed=2,
    )  # fmt: skip
    selection = select_effects(nonlinear, read_measurements(tmp_path / "one.csv"), workers=2)
    assert selection.selected == ()
    assert "viscous_damping" in selection.rivals and "distributed_mass" in selection.rivals


def test_the_thesis_linear_jumper_is_calibrated_from_its_shipped_file(tmp_path, capsys):
    """The declared linear jumper reaches full extension in flight from 0.110 m: the
    before is null with that reason, and the free main-fold scale gives the after."""
    from tmpopt.cli import main

    out = tmp_path / "linear"
    code = main(
        [
            "calibrate",
            str(PROBLEMS / "linear_jumper_110mm.yaml"),
            str(PROBLEMS / "data" / "linear_jumper_jumps.csv"),
            "--out",
            str(out),
        ]
    )
    assert code == 0, capsys.readouterr().err
    report = assert_valid_json(out / "calibration.json")
    assert report["error_before"] is None
    assert "cannot simulate this experiment" in report["error_before_reason"]
    assert "full extension" in report["error_before_reason"]
    after = report["error_after"]
    measured = read_measurements(PROBLEMS / "data" / "linear_jumper_jumps.csv").frame
    # Within the measured spread of single jumps.
    assert after["airtime_s"] <= measured.airtime_std_s.iloc[0]
    assert after["clearance_m"] <= measured.clearance_std_m.iloc[0]
    assert report["parameters"]["kM_scale"]["ci95_half_width"] > 0


def test_the_release_scatter_intervals_hold_the_spread_of_hand_released_jumps(tmp_path):
    """Jumps released by hand, 4 mm off at random (the independent bench), 8 from each of
    three compressions: over 12 such files the fitted C spreads wider than its reported
    interval (the fit takes a row's air-time and clearance errors as independent, and the
    release moves them together); the note's release-scatter half-width is that spread
    within 30 %, the reported one is not (measured: spread 0.0135 N s/m, the note's 0.0130
    on average, the reported 0.0092)."""
    import numpy as np

    from tmpopt.calibration.effects import LIBRARY
    from tmpopt.calibration.fitters import fitter_for
    from tmpopt.calibration.summaries import RELEASE_SCATTER

    problem = tmpopt.load_problem(PROBLEMS / "nonlinear_jumper_110mm.yaml")
    estimates, reported, scatter = [], [], []
    for seed in range(12):
        bench.jump_summaries(
            NONLINEAR, tmp_path / "jumps.csv", compressions_m=(0.100, 0.125, 0.155),
            effects=Effects(viscous=0.0957), jumps=8, scatter_m=0.004, seed=200 + seed,
        )  # fmt: skip
        data = read_measurements(tmp_path / "jumps.csv")
        # Started at the truth, which skips the landing-branch scan (the fit stays on it).
        warm = {"values": np.array([1.0, 1.0, 0.0957])}
        fit = fitter_for(data).fit(problem, data, (LIBRARY["viscous_damping"],), warm=warm)
        estimates.append(fit.value("C"))
        reported.append(fit.ci95[fit.names.index("C")])
        note = next(t for t in fit.notes if t.startswith(RELEASE_SCATTER))
        scatter.append(float(note.split("C +- ")[1].split(" ")[0]))
    spread = 1.96 * np.std(estimates, ddof=1)
    assert np.mean(scatter) == pytest.approx(spread, rel=0.30)
    assert np.mean(reported) < 0.8 * spread
