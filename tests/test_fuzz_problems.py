"""Fuzzing the problem-file reader: corrupted files always give exit code 2 and one line
that names the key (or the line of a YAML syntax error), never a traceback."""

from __future__ import annotations

import copy
from typing import get_args

import pandas as pd
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tmpopt.cli import main
from tmpopt.model.problem import Problem

from .conftest import PROBLEMS

VALID = yaml.safe_load((PROBLEMS / "thesis_optimum.yaml").read_text())


def _paths(node, prefix=()):
    """Every key path of a nested dict (lists are leaves)."""
    for key, value in node.items():
        yield (*prefix, key)
        if isinstance(value, dict):
            yield from _paths(value, (*prefix, key))


PATHS = sorted(_paths(VALID))


def _is_optional(path) -> bool:
    """Whether the schema has a default for the key at ``path`` (pydantic field info)."""
    model = Problem
    for key in path[:-1]:
        annotation = model.model_fields[key].annotation
        model = next(a for a in (annotation, *get_args(annotation)) if isinstance(a, type))
    return not model.model_fields[path[-1]].is_required()


WRONG_TYPES = ["abc", [1, "x"], {"a": 1}, None, True]
OUT_OF_RANGE = [-1.0, 0.0, 1e9, -1e-9, float("nan")]


def _get(raw, path):
    for key in path[:-1]:
        raw = raw[key]
    return raw


mutations = st.one_of(
    st.tuples(st.just("delete"), st.sampled_from(PATHS), st.none()),
    st.tuples(st.just("unknown"), st.sampled_from(PATHS), st.text("abcdefxyz_", min_size=3)),
    st.tuples(st.just("type"), st.sampled_from(PATHS), st.sampled_from(WRONG_TYPES)),
    st.tuples(st.just("range"), st.sampled_from(PATHS), st.sampled_from(OUT_OF_RANGE)),
    st.tuples(st.just("millimetres"), st.sampled_from([("tmp", k) for k in "cdlm"]), st.none()),
)


def _mutate(kind, path, value):
    raw = copy.deepcopy(VALID)
    parent = _get(raw, path)
    key = path[-1]
    if kind == "delete":
        del parent[key]
    elif kind == "unknown":
        parent[f"{key}_{value}"] = 1.0
    elif kind in ("type", "range"):
        parent[key] = value
    elif kind == "millimetres":
        parent[key] = parent[key] * 1e3
    return raw


@settings(
    max_examples=200, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(mutation=mutations)
def test_corrupted_problem_files_are_rejected_with_a_message_naming_the_key(
    mutation, tmp_path, capsys
):
    kind, path, value = mutation
    raw = _mutate(kind, path, value)
    file = tmp_path / "problem.yaml"
    file.write_text(yaml.safe_dump(raw))
    capsys.readouterr()
    code = main(["check", str(file)])
    err = capsys.readouterr().err
    assert "Traceback" not in err and "internal error" not in err
    if code == 0:
        # Only a change the schema accepts may pass: an optional key removed, or a value
        # that is still of the right type and range.
        assert kind in ("delete", "type", "range") and (kind != "delete" or _is_optional(path))
        return
    assert code == 2, err
    assert err.count("\n") == 1 and err.startswith("tmpopt: error: ")
    named = path[-1] if kind != "unknown" else f"{path[-1]}_{value}"
    assert str(named) in err, err


@pytest.mark.parametrize(
    "text",
    [
        "name: x\ntmp: {N: 8, c: 0.02\n",  # unbalanced brace
        "name: x\n  tmp: 1\n bad indent: [\n",
        "\t- not: a mapping\n",
        "",
        "just a string",
        "- a\n- list\n",
    ],
)
def test_yaml_that_is_not_a_problem_is_rejected_in_one_line(text, tmp_path, capsys):
    file = tmp_path / "broken.yaml"
    file.write_text(text)
    assert main(["check", str(file)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(file) in err


@pytest.mark.parametrize("key", ["crease.theta_M0_deg", "tmp.N", "compression.folding_ratio"])
def test_yaml_booleans_are_not_numbers(key, capsys):
    # Found by the fuzz test: "theta_M0_deg: true" was read as 1 degree.
    assert main(["check", str(PROBLEMS / "thesis_optimum.yaml"), "--set", f"{key}=true"]) == 2
    assert f"{key} must be a number, got True" in capsys.readouterr().err


FIT_TABLE = pd.DataFrame(
    [
        {
            "source": "tmpopt",
            "N": 6,
            "c": 0.0202,
            "d": 0.0335,
            "l": 0.0202,
            "m": 0.0202,
            "alpha_deg": 70.0,
            "kM_hat": 0.0946,
            "kS_hat": 0.0186,
            "final_displacement_m": 0.132,
            "best": True,
        },
        {
            "source": "thesis_powell",
            "N": 8,
            "c": 0.034,
            "d": 0.0216,
            "l": 0.0317,
            "m": 0.0391,
            "alpha_deg": 70.0,
            "kM_hat": 0.0946,
            "kS_hat": 0.0186,
            "final_displacement_m": 0.132,
            "best": False,
        },
    ]
)
FIT_COLUMNS = ["N", "c", "d", "l", "m", "alpha_deg", "kM_hat", "kS_hat", "final_displacement_m"]

table_mutations = st.one_of(
    st.tuples(st.just("drop"), st.sampled_from([*FIT_COLUMNS, "best"]), st.none()),
    st.tuples(
        st.just("value"),
        st.sampled_from(FIT_COLUMNS),
        st.sampled_from(["", "nan", "abc", "-1", "0", "1e400", "True"]),
    ),
    st.tuples(st.just("no best"), st.none(), st.none()),
    st.tuples(st.just("shuffle"), st.none(), st.none()),
)


@settings(
    max_examples=100, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(mutation=table_mutations)
def test_corrupted_linear_fit_tables_name_the_column(mutation, tmp_path):
    from tmpopt.design.linear.reference import read_fitted_design
    from tmpopt.errors import DataError

    kind, column, value = mutation
    table = FIT_TABLE.copy().astype(object)
    if kind == "drop":
        table = table.drop(columns=[column])
    elif kind == "value":
        table.loc[0, column] = value
    elif kind == "no best":
        table["best"] = False
    else:
        table = table.iloc[::-1]
    path = tmp_path / "linear_fit.csv"
    table.to_csv(path, index=False)
    if kind == "shuffle":  # row order does not matter: the best row is found by its mark
        N, design, *_ = read_fitted_design(path)
        assert N == 6 and design.d == 0.0335
        return
    with pytest.raises(DataError) as error:
        read_fitted_design(path)
    message = str(error.value)
    assert "\n" not in message
    if kind in ("drop", "value"):
        assert column in message
    if kind == "value":
        assert "line 2" in message
