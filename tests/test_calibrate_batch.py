"""``tmpopt calibrate-batch``: a listing's calibrations are the ones ``tmpopt calibrate``
makes of each row alone, a failed run is said without losing the others, and a listing's
problems are said at once before anything runs."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest
import yaml

from tmpopt.cli import main
from tmpopt.cli.run_listing import read_listing
from tmpopt.errors import ProblemError

from .calibration_checks import bench_problem
from .independent import bench, exports
from .independent.bench import NONLINEAR, WIDE, Effects


@pytest.fixture(scope="module")
def bench_folder(tmp_path_factory):
    """Two bellows' tester logs, each in its own folder under the same file name: one as
    a Bluehill export (units in the header, metadata lines), one in SI columns."""
    folder = tmp_path_factory.mktemp("batch")
    for name, bellow in (("a", NONLINEAR), ("b", WIDE)):
        (folder / name).mkdir()
        raw = bench_problem(bellow, **{"calibrate.free": []}).model_dump(mode="json")
        (folder / name / "problem.yaml").write_text(yaml.safe_dump(raw))
    log = bench.tester_cycles(NONLINEAR, folder / "a" / "si.csv", one_cycle=True, seed=5,
                              effects=Effects(eta=0.05), force_offset_N=0.02)  # fmt: skip
    exports.bluehill(log, folder / "a" / "tester.csv")
    bench.tester_cycles(WIDE, folder / "b" / "tester.csv", one_cycle=True, seed=7)
    # A jumper filmed at 120 frames/s, one tracker export per mass (semicolons, decimal
    # commas, mm; two frames missing from the upper one), damped as the thesis measured.
    (folder / "c").mkdir()
    video, _ = bench.video_trajectories(
        NONLINEAR, folder / "c" / "si.csv", fps=120.0, seed=9, compressions_m=(0.110,),
        effects=Effects(viscous=0.0657),
    )  # fmt: skip
    exports.tracker_per_mass(video, folder / "c" / "lower.csv", folder / "c" / "upper.csv")
    raw = bench_problem(NONLINEAR, **{"calibrate.free": []}).model_dump(mode="json")
    raw["compression"] = {"displacement_m": 0.110}
    (folder / "c" / "problem.yaml").write_text(yaml.safe_dump(raw))
    (folder / "runs.csv").write_text(
        "problem,data,options\n"
        "# a comment line, and a blank line below\n\n"
        "a/problem.yaml,a/tester.csv,--candidates hysteresis --write-problem a/fitted.yaml\n"
        'b/problem.yaml,b/tester.csv,"--candidates hysteresis,fold_limit"\n'
        "c/problem.yaml,c/lower.csv;c/upper.csv,--candidates viscous_damping\n"
    )
    return folder


#: The runs of runs.csv: their data files and candidates.
RUNS = {
    "a_tester": (("a/tester.csv",), "hysteresis"),
    "b_tester": (("b/tester.csv",), "hysteresis,fold_limit"),
    "lower": (("c/lower.csv", "c/upper.csv"), "viscous_damping"),
}


def test_each_run_is_the_calibration_its_row_makes_alone(bench_folder, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # the listing's paths are its folder's, not the caller's
    assert main(["calibrate-batch", str(bench_folder / "runs.csv"), "--out", "batch"]) == 0
    # Its options' paths too (--write-problem a/fitted.yaml): the fitted problem of bellow a.
    fitted = (bench_folder / "a" / "fitted.yaml").read_text()
    assert fitted.startswith("# Written by tmpopt calibrate") and "hysteresis_eta: 0.05" in fitted
    runs = pd.read_csv(tmp_path / "batch" / "runs.csv")
    # Default names: the data file's, with its folder's name where two files share it.
    assert list(runs.name) == list(RUNS) and list(runs.exit_code) == [0, 0, 0]
    for row in runs.itertuples():
        data, candidates = RUNS[row.name]
        alone = tmp_path / f"alone_{row.name}"
        argv = ["calibrate", str(bench_folder / data[0][0] / "problem.yaml"),
                *(str(bench_folder / f) for f in data), "--out", str(alone),
                "--candidates", candidates]  # fmt: skip
        assert main(argv) == 0
        got = json.loads((tmp_path / "batch" / row.name / "calibration.json").read_text())
        expected = json.loads((alone / "calibration.json").read_text())
        assert got["selected_effects"] == expected["selected_effects"]
        assert got["notes"] == expected["notes"]
        for name, entry in expected["parameters"].items():
            np.testing.assert_allclose(got["parameters"][name]["value"], entry["value"],
                                       rtol=1e-9)  # fmt: skip
            # runs.csv carries the same estimate, its unit in the column's name.
            column = f"{name} [{entry['unit']}]"
            np.testing.assert_allclose(runs.loc[row.Index, column], entry["value"], rtol=1e-12)
        np.testing.assert_allclose(row.error_after, expected["error_after"], rtol=1e-12)
        assert (row.notes if isinstance(row.notes, str) else "") == " | ".join(expected["notes"])
        printed = (tmp_path / "batch" / row.name / "calibrate.txt").read_text()
        assert "\r" not in printed  # no progress bar redrawn into the file
        assert f"selected: {', '.join(expected['selected_effects']) or 'none'}" in printed
    # The hysteresis put into bellow a is found, bellow b is clean, jumper c is damped.
    assert list(runs.selected_effects) == ["hysteresis", "none", "viscous_damping"]


def test_a_failed_run_is_said_and_the_others_go_on(bench_folder, tmp_path, capsys):
    listing = bench_folder / "failing.csv"
    (tmp_path / "a_file").write_text("not a folder")
    listing.write_text(
        "problem,data,name,out,options\n"
        "a/problem.yaml,a/tester.csv,wrong,,--candidates nonsense\n"
        f"a/problem.yaml,a/tester.csv,unwritable,{tmp_path / 'a_file' / 'out'},\n"
        "b/problem.yaml,b/tester.csv,right,,--candidates hysteresis\n"
    )
    assert main(["calibrate-batch", str(listing), "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "failed: wrong (exit 2), unwritable (exit 4)" in err
    runs = pd.read_csv(tmp_path / "runs.csv").set_index("name")
    assert (
        runs.loc["wrong", "exit_code"] == 2
        and "unknown effect(s) nonsense" in (runs.loc["wrong", "message"])
    )
    assert runs.loc["unwritable", "exit_code"] == 4
    assert runs.loc["unwritable", "message"].startswith("tmpopt: error: cannot write")
    assert runs.loc["right", "exit_code"] == 0
    assert (tmp_path / "right" / "calibration.json").is_file()


def test_every_problem_of_a_listing_is_said_before_anything_runs(bench_folder, tmp_path, capsys):
    listing = bench_folder / "bad.csv"
    listing.write_text(
        "problem,data,name,options\n"
        "a/problem.yaml,a/missing.csv,one,\n"
        "a/problem.yaml,a/tester.csv;b/tester.csv;a/si.csv,two,\n"
        "a/problem.yaml,a/tester.csv,three,--bogus 3\n"
        "b/problem.yaml,b/tester.csv,three,--out elsewhere\n"
    )
    assert main(["calibrate-batch", str(listing), "--out", str(tmp_path / "out")]) == 2
    text = capsys.readouterr().err
    for said in ("line 2: no file", "missing.csv", "line 3: one data file, or a tracker's two",
                 "line 5: give the output folder in the out column",
                 "line 5: the name three is line 4's too"):  # fmt: skip
        assert said in text, said
    assert not (tmp_path / "out").exists()
    # The options argparse refuses are said once the listing's files are right.
    listing.write_text("problem,data,options\na/problem.yaml,a/tester.csv,--bogus 3\n")
    assert main(["calibrate-batch", str(listing), "--out", str(tmp_path / "out")]) == 2
    assert "line 2 (tester): unrecognized arguments: --bogus 3" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_a_listing_needs_its_columns(tmp_path):
    (tmp_path / "runs.csv").write_text("problem,file\nx.yaml,y.csv\n")
    with pytest.raises(ProblemError, match="missing data; unknown file"):
        read_listing(tmp_path / "runs.csv", tmp_path)


def test_the_longest_runs_start_first(bench_folder, tmp_path):
    from tmpopt.cli.calibrate_batch import _expected_length, _parsed_options

    bench.video_trajectories(NONLINEAR, tmp_path / "video.csv", seed=3)
    (tmp_path / "garbled.csv").write_text("what,ever\n1,2\n")
    problem = bench_folder / "a" / "problem.yaml"
    (tmp_path / "runs.csv").write_text(
        "problem,data\n"
        f"{problem},{bench_folder / 'a' / 'tester.csv'}\n"
        f"{problem},{bench_folder / 'b' / 'tester.csv'}\n"
        f"{problem},{tmp_path / 'video.csv'}\n"
        f"{problem},{tmp_path / 'garbled.csv'}\n"
    )
    runs = read_listing(tmp_path / "runs.csv", tmp_path)
    parsed = _parsed_options(tmp_path / "runs.csv", runs, 1)
    length = [_expected_length(r, a) for r, a in zip(runs, parsed, strict=True)]
    # A video before any tester log, and a file that cannot be read first of all, to fail
    # at once; a tester log by its rows.
    assert length[3] == np.inf and length[2] > max(length[:2])
    assert length[1] == len(pd.read_csv(bench_folder / "b" / "tester.csv"))
