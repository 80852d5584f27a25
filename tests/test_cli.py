"""The command line: outputs, exit codes, one-line errors, atomic writes."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pandas as pd
import pytest

from tmpopt.cli import main
from tmpopt.runtime import files

from .conftest import PROBLEMS

NONLINEAR = str(PROBLEMS / "nonlinear_jumper.yaml")


def test_simulate_writes_summary_trajectory_plot_and_record(tmp_path, capsys):
    assert main(["simulate", NONLINEAR, "--out", str(tmp_path)]) == 0
    printed = capsys.readouterr().out
    assert "air-time" in printed and "0.5785" in printed
    summary = pd.read_csv(tmp_path / "summary.csv")
    assert summary.loc[0, "airtime_s"] == pytest.approx(0.578566, abs=1e-6)
    trajectory = pd.read_csv(tmp_path / "trajectory.csv")
    assert set(trajectory["phase"]) == {"prejump", "flight"}
    assert (tmp_path / "jump.png").stat().st_size > 10_000
    record = (tmp_path / "run.json").read_text()
    assert '"casadi"' in record and '"nonlinear_jumper"' in record


def test_set_overrides_reach_the_model(tmp_path):
    assert (
        main(["simulate", NONLINEAR, "--out", str(tmp_path), "--set", "jumper.damping_Ns_m=0.0657"])
        == 0
    )
    damped = pd.read_csv(tmp_path / "summary.csv").loc[0, "airtime_s"]
    assert damped < 0.56


def test_force_writes_curve(tmp_path):
    assert main(["force", NONLINEAR, "--out", str(tmp_path), "--samples", "101"]) == 0
    curve = pd.read_csv(tmp_path / "force.csv")
    assert len(curve) == 101
    assert (tmp_path / "run.json").exists()
    assert curve["force_N"].iloc[-1] == pytest.approx(5.5996, abs=1e-4)
    assert (curve["main_fold_N"] + curve["sub_fold_N"] - curve["force_N"]).abs().max() < 1e-12


@pytest.mark.parametrize(
    "args, code, words",
    [
        (["simulate", "missing.yaml"], 2, "no such problem file"),
        (["simulate", NONLINEAR, "--set", "tmp.alpha_deg=95"], 2, "tmp.alpha_deg"),
        (["simulate", NONLINEAR, "--set", "tmp.N"], 2, "KEY=VALUE"),
        (
            [
                "simulate",
                str(PROBLEMS / "linear_jumper.yaml"),
                "--set",
                "compression={displacement_m: 0.11}",
            ],
            3,
            "full extension",
        ),
    ],
)
def test_errors_are_one_line_with_documented_codes(tmp_path, capsys, args, code, words):
    assert main([*args, "--out", str(tmp_path)]) == code
    err = capsys.readouterr().err
    assert words in err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1


def test_failed_run_leaves_previous_results_untouched(tmp_path):
    assert main(["simulate", NONLINEAR, "--out", str(tmp_path)]) == 0
    before = (tmp_path / "summary.csv").read_bytes()
    assert (
        main(
            [
                "simulate",
                NONLINEAR,
                "--out",
                str(tmp_path),
                "--set",
                "jumper.attached_mass_kg=[0.0177, 2.0]",
            ]
        )
        == 3
    )
    assert (tmp_path / "summary.csv").read_bytes() == before


def test_atomic_write_keeps_old_file_when_the_writer_fails(tmp_path):
    target = tmp_path / "table.csv"
    target.write_text("old\n")

    def broken(path):
        path.write_text("half")
        raise RuntimeError("disk on fire")

    with pytest.raises(RuntimeError):
        files.atomic_write(target, broken)
    assert target.read_text() == "old\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["table.csv"]


def test_verbose_shows_the_traceback_and_the_entry_point_runs():
    proc = subprocess.run(
        [sys.executable, "-m", "tmpopt", "-v", "simulate", "missing.yaml"],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 2
    assert "Traceback" in proc.stderr and "no such problem file" in proc.stderr


def test_a_closed_output_pipe_still_writes_every_result(tmp_path):
    # ``tmpopt simulate ... | head -0``: the reader is gone before the first line is
    # printed, so every print meets a closed pipe, however fast the machine is.
    out = tmp_path / "out"
    read_end, write_end = os.pipe()
    os.close(read_end)
    try:
        proc = subprocess.run(
            [sys.executable, "-m", "tmpopt", "simulate", NONLINEAR, "--out", str(out)],
            stdout=write_end,
            stderr=subprocess.PIPE,
            timeout=600,
        )
    finally:
        os.close(write_end)
    stderr = proc.stderr
    assert proc.returncode == 0, stderr.decode()
    assert b"Error" not in stderr
    assert {p.name for p in out.iterdir()} == {
        "summary.csv",
        "trajectory.csv",
        "jump.png",
        "run.json",
    }


def test_solve_by_nsga2_ends_as_the_collocation_does(tmp_path, capsys):
    out = tmp_path / "nsga2"
    argv = ["solve", str(PROBLEMS / "thesis_optimum.yaml"), "--method", "nsga2",
            "--population", "10", "--evaluations", "30", "--out", str(out), "--report"]  # fmt: skip
    assert main(argv) == 0
    printed = capsys.readouterr().out
    for name in ("design.csv", "nsga2_evaluations.csv", "trajectory.csv", "jump.png",
                 "run.json", "report.html"):  # fmt: skip
        assert (out / name).is_file(), name
    record = json.loads((out / "run.json").read_text())
    assert record["status"] == "ok" and record["method"] == "nsga2"
    assert record["evaluations"] == 30
    assert f"wrote {out}/report.html" in printed
    assert "footprint" in printed  # the shared summary, with the buildability line
