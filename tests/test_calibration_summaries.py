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
