"""Problem files: the shipped ones load; every kind of bad input names its key."""

from __future__ import annotations

import pytest

import tmpopt
from tmpopt import ProblemError
from tmpopt.model.problem import parse_assignment

from .conftest import PROBLEMS


@pytest.mark.parametrize("name", ["nonlinear_jumper", "linear_jumper", "thesis_optimum"])
def test_shipped_problems_load(name):
    problem = tmpopt.load_problem(PROBLEMS / f"{name}.yaml")
    assert problem.name == name
    assert problem.design.N == (6, 10)
    assert problem.crease.main_fold_factor == 1.0


def test_problem_is_frozen(nonlinear_problem):
    with pytest.raises(Exception, match="frozen"):
        nonlinear_problem.tmp.N = 9


def _mutate(raw, path, value):
    node = raw
    keys = path.split(".")
    for key in keys[:-1]:
        node = node[key]
    if value is _DELETE:
        del node[keys[-1]]
    else:
        node[keys[-1]] = value
    return raw


_DELETE = object()


@pytest.mark.parametrize(
    "path, value, expected",
    [
        ("tmp.N", _DELETE, r"tmp\.N is required"),
        ("tmp.colour", "red", r"tmp\.colour is not a known key"),
        ("tmp.N", 5.5, r"tmp\.N must be a whole number, got 5\.5"),
        ("tmp.d", -0.03, r"tmp\.d must be a positive number, got -0\.03"),
        ("tmp.d", 34.2, r"tmp\.d must be a length in metres .*millimetres"),
        ("tmp.alpha_deg", 95, r"tmp\.alpha_deg must be an angle in \(0, 90\) degrees, got 95"),
        ("tmp.l", 0.030, r"tmp: the design violates Eq\. 2\.14"),
        ("crease.kS_hat", "stiff", r"crease\.kS_hat must be a number, got 'stiff'"),
        ("crease.fold_limits_deg", [70, 38], r"fold_limits_deg must be \[theta_1, theta_2\]"),
        ("compression.folding_ratio", 1.2, r"compression\.folding_ratio must be in \(0, 1\)"),
        ("compression.folding_ratio", 0.2, r"folding_ratio = 0\.2 does not compress"),
        ("objective", "height", r"objective must be .airtime. or .clearance."),
        ("jumper.attached_mass_kg", [0.02], r"jumper\.attached_mass_kg"),
        ("design.c", [0.04, 0.02], r"design\.c must be \[lower, upper\]"),
    ],
)
def test_bad_values_name_the_key(raw_problem, write_problem, path, value, expected):
    path_file = write_problem(_mutate(raw_problem, path, value))
    with pytest.raises(ProblemError, match=expected):
        tmpopt.load_problem(path_file)


def test_design_violating_2_13_is_rejected(raw_problem, write_problem):
    raw_problem["tmp"].update(l=0.006, m=0.001, d=0.04, alpha_deg=20)
    with pytest.raises(ProblemError, match=r"Eq\. 2\.13"):
        tmpopt.load_problem(write_problem(raw_problem))


def test_compression_beyond_the_fold_limit_is_rejected(raw_problem, write_problem):
    raw_problem["compression"] = {"displacement_m": 0.25}  # resting height is 0.237 m
    with pytest.raises(
        ProblemError, match=r"compression\.displacement_m = 0\.25 m reaches the fold"
    ):
        tmpopt.load_problem(write_problem(raw_problem))


def test_both_compressions_is_an_error(raw_problem, write_problem):
    raw_problem["compression"] = {"displacement_m": 0.1, "folding_ratio": 0.75}
    with pytest.raises(ProblemError, match="exactly one of folding_ratio or displacement_m"):
        tmpopt.load_problem(write_problem(raw_problem))


def test_yaml_syntax_error_gives_the_line(write_problem):
    path = write_problem("name: x\ntmp: {N: 8, c: [0.02\n")
    with pytest.raises(ProblemError, match="not valid YAML at line"):
        tmpopt.load_problem(path)


def test_missing_file_and_non_mapping(tmp_path, write_problem):
    with pytest.raises(ProblemError, match="no such problem file"):
        tmpopt.load_problem(tmp_path / "nope.yaml")
    with pytest.raises(ProblemError, match="expected a mapping"):
        tmpopt.load_problem(write_problem("- 1\n- 2\n"))


def test_overrides_apply_before_validation(write_problem, raw_problem):
    path = write_problem(raw_problem)
    problem = tmpopt.load_problem(path, {"tmp.N": 10, "jumper.damping_Ns_m": 0.0657})
    assert problem.tmp.N == 10 and problem.jumper.damping_Ns_m == 0.0657
    with pytest.raises(ProblemError, match=r"tmp\.N must be a whole number"):
        tmpopt.load_problem(path, {"tmp.N": 7.5})
    assert parse_assignment("crease.fold_limits_deg=[30, 75]") == (
        "crease.fold_limits_deg",
        [30, 75],
    )
    with pytest.raises(ProblemError, match="KEY=VALUE"):
        parse_assignment("tmp.N")


def test_with_updates_returns_a_validated_copy(nonlinear_problem):
    changed = nonlinear_problem.with_updates({"compression": {"displacement_m": 0.11}})
    assert changed.compression_m() == 0.11
    assert nonlinear_problem.compression.folding_ratio == 0.75
