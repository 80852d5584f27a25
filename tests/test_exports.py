"""Measurement files as instruments export them (tests/independent/exports.py writes them
from the bench's SI tables): each form reads as the SI file does, to rounding, and gives
the same calibration; a file the reader cannot decide is refused with exit 2, naming the
column, and never read at a wrong scale."""

from __future__ import annotations

import json

import numpy as np
import pytest

from tests.independent import bench, exports
from tmpopt.calibration.data import read_measurements
from tmpopt.cli import main
from tmpopt.model.problem import data_spec_from_dict

from .conftest import PROBLEMS

PROBLEM = str(PROBLEMS / "nonlinear_jumper_110mm.yaml")
TESTER_FORMS = ("bluehill", "testxpert", "tension_positive", "crosshead")


@pytest.fixture(scope="module")
def bench_files(tmp_path_factory):
    """One measurement of each kind, in SI, from the independent bench (another
    integrator, an untared load cell, a hysteresis loss and viscous damping)."""
    folder = tmp_path_factory.mktemp("bench")
    tester = bench.tester_cycles(
        bench.NONLINEAR, folder / "tester.csv", effects=bench.Effects(eta=0.04),
        force_offset_N=0.05, sample_hz=20.0, seed=3,
    )  # fmt: skip
    video, _ = bench.video_trajectories(
        bench.NONLINEAR, folder / "video.csv", fps=120.0, effects=bench.Effects(viscous=0.08),
        seed=4,
    )  # fmt: skip
    jumps = bench.jump_summaries(
        bench.NONLINEAR, folder / "jumps.csv", compressions_m=(0.09, 0.12), jumps=3, seed=1
    )
    return {"folder": folder, "tester": tester, "video": video, "jumps": jumps}


def _export(bench_files, form: str):
    """Write one form; return the paths to read and the options that go with them."""
    folder = bench_files["folder"]
    if form in TESTER_FORMS:
        path = folder / f"{form}.txt"
        getattr(exports, form)(bench_files["tester"], path)
        # The crosshead's reading at zero compression, as a user reads it off the tester.
        return [str(path)], (["--zero", "212.5"] if form == "crosshead" else [])
    if form == "tracker_groups":
        path = folder / "tracker.csv"
        exports.tracker_groups(bench_files["video"], path)
        return [str(path)], []
    if form == "tracker_per_mass":
        lower, upper = folder / "lower.csv", folder / "upper.csv"
        exports.tracker_per_mass(bench_files["video"], lower, upper)
        return [str(upper), str(lower)], []
    path = folder / "sheet.csv"
    exports.summary_sheet(bench_files["jumps"], path)
    return [str(path)], []


SI_FILE = {
    **dict.fromkeys(TESTER_FORMS, "tester.csv"),
    "tracker_groups": "video.csv",
    "tracker_per_mass": "video.csv",
    "summary_sheet": "jumps.csv",
}


def _frame_difference(reading, si, dropped=()):
    keep = np.ones(len(si.frame), dtype=bool)
    keep[list(dropped)] = False
    out = {}
    for column in si.frame.columns:
        if column in ("phase", "trial", "cycle"):
            continue
        expected = si.frame[column].to_numpy()[keep]
        got = reading.frame[column].to_numpy()
        assert got.shape == expected.shape, column
        out[column] = float(np.max(np.abs(got - expected)) / np.max(np.abs(expected)))
    return out


@pytest.mark.parametrize("form", [*TESTER_FORMS, "tracker_groups", "summary_sheet"])
def test_each_export_reads_as_the_si_file(bench_files, form):
    paths, options = _export(bench_files, form)
    data = None
    if options:
        data = data_spec_from_dict({"tester": {"displacement_zero": 212.5}}, "test")
    reading = read_measurements(paths[0], data)
    si = read_measurements(bench_files["folder"] / SI_FILE[form])
    assert reading.kind == si.kind
    assert max(_frame_difference(reading, si).values()) < 1e-12


def test_a_tension_positive_tester_is_negated_and_said_so(bench_files):
    paths, _ = _export(bench_files, "tension_positive")
    notes = " ".join(read_measurements(paths[0]).reading.notes)
    assert "'Load (N)' reads compression negative" in notes
    assert "'Extension (mm)' read as an extension that reads compression negative" in notes


def test_a_crosshead_position_is_taken_from_its_first_sample_unless_told(bench_files):
    paths, _ = _export(bench_files, "crosshead")
    reading = read_measurements(paths[0])
    assert "crosshead position" in " ".join(reading.reading.notes)
    si = read_measurements(bench_files["folder"] / "tester.csv").frame.displacement_m
    # Zero compression at the first sample: the SI compression less the first sample's.
    np.testing.assert_allclose(reading.frame.displacement_m, si - si[0], rtol=0, atol=1e-15)
    assert si[0] != 0.0  # the bench's log starts at an arbitrary phase, so this is a test


def test_a_tracker_export_takes_the_lower_track_by_its_height(bench_files):
    paths, _ = _export(bench_files, "tracker_groups")
    reading = read_measurements(paths[0]).reading
    # The export writes the upper mass's group first (mass B): it must still be y2.
    assert reading.sources["y1_m"] == "mass A y (cm)"
    assert reading.sources["y2_m"] == "mass B y (cm)"
    assert "lower mass: 'mass A y (cm)', upper mass: 'mass B y (cm)'" in reading.notes[0]


def test_one_file_per_mass_is_merged_on_the_frames_both_tracked(bench_files):
    paths, _ = _export(bench_files, "tracker_per_mass")
    reading = read_measurements(paths)  # the upper mass's file first
    si = read_measurements(bench_files["folder"] / "video.csv")
    assert max(_frame_difference(reading, si, dropped=(5, 9)).values()) < 1e-12
    assert "2 frames tracked in only one of the two files were dropped" in reading.reading.notes


def test_a_tracker_axis_that_points_down_is_refused_until_said(bench_files, tmp_path, capsys):
    video = bench_files["video"]
    path = tmp_path / "xypts.csv"
    exports.tracker_image_rows(video, path)
    # Its heights have no unit, and 20-48 could be cm or mm: that is refused first.
    err = _refused(capsys, ["check-data", str(path), "--frame-rate", "120"])
    assert "cannot tell the unit of column 'pt1_cam1_Y' and 'pt2_cam1_Y'" in err
    options = ["check-data", str(path), "--frame-rate", "120", "--unit", "height=cm"]
    err = _refused(capsys, options)
    assert "axis seems to point down" in err and "height_sign: -1" in err
    assert main([*options, "--sign", "height=-1"]) == 0
    section = {"height_sign": -1, "frame_rate_hz": 120, "units": {"height": "cm"}}
    spec = data_spec_from_dict({"trajectories": section}, "t")
    frame = read_measurements(path, spec).frame
    # Frames at 120 fps from frame 0; heights from the lower mass's resting level, not the
    # image's edge: the same as the SI file's but for one constant, the same for both.
    np.testing.assert_allclose(np.diff(frame.time_s), np.diff(video.time_s), atol=1e-12)
    shift = frame.y1_m - video.y1_m
    np.testing.assert_allclose(shift, shift[0], atol=1e-12)
    np.testing.assert_allclose(frame.y2_m - video.y2_m, shift[0], atol=1e-12)


def _calibration(paths, out, options, candidates) -> dict:
    argv = ["calibrate", PROBLEM, *paths, "--out", str(out), "--workers", "1",
            "--candidates", candidates, *options]  # fmt: skip
    assert main(argv) == 0
    return json.loads((out / "calibration.json").read_text())


def _assert_same_calibration(got: dict, expected: dict) -> None:
    assert got["selected_effects"] == expected["selected_effects"]
    assert got["partial_effects"] == expected["partial_effects"]
    assert got["parameters"].keys() == expected["parameters"].keys()
    for name, entry in expected["parameters"].items():
        np.testing.assert_allclose(got["parameters"][name]["value"], entry["value"], rtol=1e-9)
    for key in ("error_before", "error_after", "cv_error_before", "cv_error_after"):
        _assert_close(got[key], expected[key])
    assert got["notes"] == expected["notes"]


def _assert_close(got, expected) -> None:
    """Numbers to 1e-9 relative, in a number or a dict of them (the summaries' errors)."""
    if isinstance(expected, dict):
        assert got.keys() == expected.keys()
        for key in expected:
            _assert_close(got[key], expected[key])
    else:
        np.testing.assert_allclose(got, expected, rtol=1e-9)


CANDIDATES = {"tester.csv": "hysteresis", "video.csv": "viscous_damping",
              "jumps.csv": "viscous_damping"}  # fmt: skip


@pytest.fixture(scope="module")
def si_calibrations(bench_files):
    """The SI files' calibrations, made once a process."""
    cache = {}

    def get(name):
        if name not in cache:
            out = bench_files["folder"] / f"si_{name}"
            path = str(bench_files["folder"] / name)
            cache[name] = _calibration([path], out, [], CANDIDATES[name])
        return cache[name]

    return get


@pytest.mark.slow
@pytest.mark.parametrize("form", list(SI_FILE))
def test_each_export_calibrates_as_the_si_file(bench_files, si_calibrations, form):
    paths, options = _export(bench_files, form)
    si_name = SI_FILE[form]
    got = _calibration(paths, bench_files["folder"] / f"out_{form}", options, CANDIDATES[si_name])
    expected = si_calibrations(si_name)
    if form == "tracker_per_mass":
        # Two frames fewer (the upper file lacks them): the same effect, close parameters.
        assert got["selected_effects"] == expected["selected_effects"]
        return
    _assert_same_calibration(got, expected)
    if si_name != "jumps.csv":
        assert expected["selected_effects"], "the bench's effect must be found for this to test"


# --- files the reader cannot decide ----------------------------------------------------


def _write(path, text: str) -> str:
    path.write_text(text)
    return str(path)


def _refused(capsys, argv) -> str:
    capsys.readouterr()
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return err


def test_a_height_without_a_unit_that_fits_cm_and_mm_is_refused(tmp_path, capsys):
    t = np.arange(60) / 240
    y1 = 1.0 + 0.2 * np.sin(t * 9) ** 2
    body = "\n".join(f"{a:.5f},{b:.4f},{b + 14:.4f}" for a, b in zip(t, y1, strict=True))
    path = _write(tmp_path / "video.csv", "t (s),lower,upper height\n" + body + "\n")
    err = _refused(capsys, ["check-data", path])
    assert "'lower' and 'upper height'" in err and "cm" in err and "mm" in err
    assert "units: {height: <unit>}" in err  # the data: line that would decide
    # Said, it reads at the scale given, and only then.
    assert main(["check-data", path, "--unit", "height=cm"]) == 0
    data = read_measurements(path, data_spec_from_dict({"trajectories": {
        "units": {"height": "mm"}}}, "t"))  # fmt: skip
    np.testing.assert_allclose(data.frame.y2_m.max(), (y1.max() + 14) * 1e-3, rtol=1e-4)


def test_an_unknown_unit_is_refused_naming_the_column(tmp_path, capsys):
    path = _write(tmp_path / "t.csv", "Time (s),Extension (mm),Load (furlongs)\n0,0,0\n1,1,1\n")
    err = _refused(capsys, ["check-data", path])
    assert "'Load (furlongs)'" in err and "'furlongs'" in err and "units: {force" in err


def test_two_candidate_force_columns_are_refused(tmp_path, capsys):
    text = "Time (s),Extension (mm),Load (N),Standard force (N)\n0,0,0,0\n1,1,1,1\n2,2,2,2\n"
    path = _write(tmp_path / "t.csv", text)
    err = _refused(capsys, ["check-data", path])
    assert "'Load (N)' and 'Standard force (N)'" in err
    assert main(["check-data", path, "--column", "force=Standard force"]) == 0


def test_a_mapping_naming_a_missing_column_is_refused(tmp_path, capsys):
    path = _write(tmp_path / "t.csv", "Time (s),Extension (mm),Load (N)\n0,0,0\n1,1,1\n")
    err = _refused(capsys, ["check-data", path, "--column", "force=Standard force"])
    assert "data.tester.force names column 'Standard force', which the file lacks" in err
    assert "'Load (N)'" in err


def test_the_data_section_is_validated_with_key_paths(tmp_path):
    from tmpopt.errors import ProblemError

    with pytest.raises(ProblemError, match=r"tester\.units\.force must be a unit of force"):
        data_spec_from_dict({"tester": {"units": {"force": "mm"}}}, "p")
    with pytest.raises(ProblemError, match=r"trajectories\.height_sign must be 1 or -1"):
        data_spec_from_dict({"trajectories": {"height_sign": 2}}, "p")


def test_a_problem_files_data_section_reads_a_file_its_headers_cannot(tmp_path):
    import yaml

    raw = yaml.safe_load(open(PROBLEM))
    units = {"time": "s", "displacement": "mm", "force": "N"}
    raw["data"] = {
        "tester": {"time": "Zeit", "displacement": "Weg", "force": "Kraft", "units": units}
    }
    problem = tmp_path / "p.yaml"
    problem.write_text(yaml.safe_dump(raw))
    path = _write(tmp_path / "t.csv", "Zeit;Weg;Kraft\n0,5;1,5;2,5\n1,0;3,0;4,0\n1,5;2,0;3,0\n")
    from tmpopt.model.problem import load_problem

    frame = read_measurements(path, load_problem(problem).data).frame
    np.testing.assert_allclose(frame.displacement_m, [1.5e-3, 3e-3, 2e-3])
    np.testing.assert_allclose(frame.force_N, [2.5, 4.0, 3.0])
    np.testing.assert_allclose(frame.time_s, [0.5, 1.0, 1.5])
