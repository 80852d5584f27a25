"""Measured-data files: the three kinds are recognised, and bad data is rejected with the
line and column named (a fuzz test over corrupted files), never fitted."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tmpopt.calibration.data import read_measurements
from tmpopt.cli import main
from tmpopt.errors import DataError


def make_tester_cycles(cycles=2) -> pd.DataFrame:
    """Triangle-wave compression to 110 mm at two rates, a force that lags (hysteresis)."""
    rows = []
    t0 = 0.0
    for k in range(cycles):
        duration = 20.0 * (k + 1)
        t = np.linspace(0.0, duration, 201)
        u = 0.110 * (1 - np.abs(2 * t / duration - 1))
        loading = np.gradient(u, t) > 0
        force = 40.0 * u * (1.1 * loading + 0.9 * ~loading)
        rows.append(
            pd.DataFrame({"time_s": t0 + t, "displacement_m": u, "force_N": force, "cycle": k})
        )
        t0 += duration + 1.0
    return pd.concat(rows, ignore_index=True)


def make_trajectories() -> pd.DataFrame:
    t = np.arange(0.0, 0.6, 1 / 240)
    y1 = np.where(t < 0.04, 0.0, 2.0 * (t - 0.04) - 4.9 * (t - 0.04) ** 2).clip(0)
    return pd.DataFrame({"time_s": t, "y1_m": y1, "y2_m": y1 + 0.15, "trial": 1})


def make_summaries() -> pd.DataFrame:
    return pd.DataFrame(
        {"trial": [1, 2, 3], "airtime_s": [0.49, 0.50, 0.495], "clearance_m": [0.31, 0.32, 0.315]}
    )


KINDS = {
    "tester_cycles": make_tester_cycles,
    "jump_trajectories": make_trajectories,
    "jump_summaries": make_summaries,
}


@pytest.mark.parametrize("kind", list(KINDS))
def test_each_kind_is_recognised_from_its_columns(kind, tmp_path):
    path = tmp_path / "data.csv"
    KINDS[kind]().to_csv(path, index=False)
    data = read_measurements(path)
    assert data.kind == kind


def test_loading_and_unloading_are_told_apart_from_the_time_series(tmp_path):
    path = tmp_path / "cycles.csv"
    frame = make_tester_cycles()
    frame.to_csv(path, index=False)
    data = read_measurements(path)
    assert data.groups == [0, 1]
    rising = np.gradient(frame.displacement_m, frame.time_s) > 0
    inner = (frame.displacement_m > 1e-3) & (frame.displacement_m < 0.109)  # away from turns
    assert (data.frame.phase[inner & rising] == "loading").all()
    assert (data.frame.phase[inner & ~rising] == "unloading").all()


corruptions = st.sampled_from(
    ["drop", "nan", "text", "shuffle", "negative", "millimetres", "duplicate time"]
)


@settings(
    max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    kind=st.sampled_from(list(KINDS)),
    corruption=corruptions,
    row=st.integers(0, 2),
    column_pick=st.integers(0, 10),
)
def test_corrupted_data_is_rejected_naming_line_and_column(
    kind, corruption, row, column_pick, tmp_path, capsys
):
    frame = KINDS[kind]().astype(object)
    numeric = [c for c in frame.columns if c not in ("cycle", "trial")]
    column = numeric[column_pick % len(numeric)]
    row = min(row + 1, len(frame) - 1)  # not the first row: time steps need a predecessor
    if corruption == "drop":
        frame = frame.drop(columns=[column])
    elif corruption == "nan":
        frame.loc[row, column] = np.nan
    elif corruption == "text":
        frame.loc[row, column] = "12,3 mm"
    elif corruption == "shuffle":
        if "time_s" not in frame:
            return  # summaries have no time axis
        frame = frame.iloc[np.r_[0, 2, 1, 3 : len(frame)]].reset_index(drop=True)
        column = "time_s"
    elif corruption == "negative":
        if column in ("force_N", "displacement_m"):
            return  # a tester may log slightly negative load or compression near zero
        frame.loc[row, column] = -0.5
    elif corruption == "millimetres":
        if not column.endswith("_m"):
            return
        frame[column] = frame[column].astype(float) * 1e3 + 10.0
    elif corruption == "duplicate time":
        if "time_s" not in frame:
            return
        frame.loc[row, "time_s"] = frame.loc[row - 1, "time_s"]
        column = "time_s"
    path = tmp_path / "data.csv"
    frame.to_csv(path, index=False)
    capsys.readouterr()
    assert main(["check-data", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert column in err
    if corruption not in ("drop", "millimetres"):
        assert "line " in err


def test_a_file_of_no_known_kind_says_what_is_missing(tmp_path):
    path = tmp_path / "odd.csv"
    pd.DataFrame({"time_s": [0, 1], "force_N": [0, 1]}).to_csv(path, index=False)
    with pytest.raises(DataError, match="missing column.*displacement_m"):
        read_measurements(path)
