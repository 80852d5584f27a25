"""``tmpopt calibrate-batch``: every calibration of a listing, in one command.

Each row of the listing (:mod:`tmpopt.cli.run_listing`) is one ``tmpopt calibrate``, with
the same files written to its own folder and what it printed kept in
``calibrate.txt`` there. The runs share one process's imports and spread over the
workers, which is what makes a bench's files a matter of seconds each: a fresh
``tmpopt calibrate`` spends 1.5-2 s importing before it reads a file. Each run spreads its
candidates over as many workers again: its fits before and between the candidates' rounds
are serial, and a long run that ends the listing would otherwise have one core (measured on
the matrix's 16 videos of one seed, two runs at a time: 188 s with each run's candidates on
two workers, 263 s on one, 201 s with the runs one at a time on two). A run that fails is
said and the others go on; ``runs.csv`` holds one row per finished run, written as each
finishes.
"""

from __future__ import annotations

import io
import math
import os
import sys
import time
from contextlib import contextmanager, redirect_stderr, redirect_stdout
from pathlib import Path

from tmpopt.cli import options


def register(sub) -> None:
    """Add the command to the parser."""
    p = sub.add_parser(
        "calibrate-batch",
        help="every tmpopt calibrate of a listing (a CSV of problem, data files and options)",
    )
    p.add_argument(
        "listing",
        help="CSV with the columns problem, data (one file, or a tracker's two separated by "
        "';') and optionally name, out and options (tmpopt calibrate's options); paths "
        "relative to the listing's folder",
    )
    p.add_argument(
        "--out", help="output folder of runs.csv and of the runs without an out "
        "(default results/calibrate-batch/<listing name>/)",
    )  # fmt: skip
    options.workers(p, 2, "the runs, and of each run over its candidates")
    p.set_defaults(func=run)


def run(args) -> int:
    """Calibrate every run of the listing; write each run's files and ``runs.csv``."""
    # Imported here, before the workers fork, so that no run imports them again.
    import tmpopt.calibration.report
    import tmpopt.calibration.selection
    import tmpopt.report.plot  # noqa: F401
    from tmpopt.cli.run_listing import read_listing
    from tmpopt.runtime import files
    from tmpopt.runtime.parallel import run_tasks

    listing = Path(args.listing)
    out = Path(args.out) if args.out else Path("results", "calibrate-batch", listing.stem)
    runs = read_listing(listing, out)
    parsed = _parsed_options(listing, runs, args.workers)
    spread = max(1, min(args.workers, len(runs)))
    print(f"{listing}: {len(runs)} calibration(s), {spread} at a time; each run's output "
          "in its folder, with what it printed in calibrate.txt")  # fmt: skip
    rows: dict[int, dict] = {}
    began = time.perf_counter()

    def finished(i: int, row: dict) -> None:
        rows[i] = row
        print(f"[{len(rows):>{len(str(len(runs)))}}/{len(runs)}] {_line(row)}", flush=True)
        files.write_csv(out / "runs.csv", _table(rows))

    tasks = [
        (r.name, r.argv(args.workers), a, r.out, r.folder)
        for r, a in zip(runs, parsed, strict=True)
    ]
    length = {r.name: _expected_length(r, a) for r, a in zip(runs, parsed, strict=True)}
    run_tasks(_calibrate, tasks, workers=spread, on_result=finished,
              longest_first=lambda task: length[task[0]])  # fmt: skip
    failed = [rows[i] for i in sorted(rows) if rows[i]["exit_code"]]
    record = files.run_record(args.argv, listing=str(listing), runs=len(runs),
                              failed=len(failed))  # fmt: skip
    files.write_json(out / "run.json", record)
    print(f"{len(runs) - len(failed)} of {len(runs)} run(s) calibrated in "
          f"{time.perf_counter() - began:.1f} s; wrote {out}/runs.csv, run.json")  # fmt: skip
    if failed:
        names = ", ".join(f"{r['name']} (exit {r['exit_code']})" for r in failed)
        print(f"tmpopt calibrate-batch: failed: {names}; see runs.csv", file=sys.stderr)
        return failed[0]["exit_code"]
    return 0


#: How long a run of each kind of data takes, as an order: videos (multiple shooting,
#: minutes for a light jumper), then summaries (a jump simulated per value), then cycles.
KIND_ORDER = {"jump_trajectories": 2, "jump_summaries": 1, "tester_cycles": 0}


def _expected_length(run, args) -> float:
    """An order of the runs' lengths, to start the longest first: a run started last that
    takes long leaves the other workers idle (measured: the matrix's light jumper, 226
    frames, last of its 16 videos: 75 s of a 129 s batch). Videos before summaries before
    cycles, the most rows first (the rows correlate 0.6 with a video's time over the
    matrix's 32). The data are read as the run will read them (4 ms a run); a run whose
    files cannot be read goes first, to fail at once."""
    from tmpopt.calibration.data import read_measurements
    from tmpopt.cli.common import data_spec, load_problem, measurement_files

    try:
        with _working_in(run.folder):
            problem = load_problem(args)
            data = read_measurements(measurement_files(args.data), data_spec(args, problem))
        return KIND_ORDER.get(data.kind, 0) * 1e9 + len(data.frame)
    except Exception:  # noqa: BLE001 - the run itself will say what is wrong
        return math.inf


@contextmanager
def _working_in(folder: Path):
    """The working directory ``folder`` for the block, the old one back after it (a run's
    paths, its options' too, are its listing folder's)."""
    here = os.getcwd()
    os.chdir(folder)
    try:
        yield
    finally:
        os.chdir(here)


def _calibrate_parser():
    """A parser of ``tmpopt calibrate`` alone (the whole command line's would import this
    module again)."""
    import argparse

    from tmpopt.cli import calibrate

    parser = argparse.ArgumentParser(prog="tmpopt")
    calibrate.register(parser.add_subparsers(dest="command", required=True))
    return parser


def _parsed_options(listing: Path, runs, workers: int) -> list:
    """Every run's ``tmpopt calibrate`` command line parsed (its candidates on
    ``workers``) before any run starts: argparse's refusal would end a worker, not say
    which line it was.

    Returns
    -------
    list of argparse.Namespace
        Per run, its parsed command line (the worker runs it as it is).

    Raises
    ------
    ProblemError
        Naming each line whose options ``tmpopt calibrate`` refuses, with argparse's reason.
    """
    from tmpopt.errors import ProblemError

    parser, refused, parsed = _calibrate_parser(), [], []
    for r in runs:
        said = io.StringIO()
        try:
            with redirect_stderr(said):
                parsed.append(parser.parse_args(r.argv(workers)))
        except SystemExit:
            reason = said.getvalue().strip().splitlines()[-1:] or ["refused"]
            refused.append(f"line {r.line} ({r.name}): {reason[0].partition('error: ')[2]}")
    if refused:
        raise ProblemError(f"{listing}: options tmpopt calibrate refuses: " + "; ".join(refused))
    return parsed


def _calibrate(task) -> dict:
    """One run: ``tmpopt calibrate`` in the listing's folder with its output in
    ``calibrate.txt``, and its row of ``runs.csv`` (module-level: forked workers call it)."""
    from tmpopt.cli.running import run_command

    name, argv, args, out, folder = task
    began = time.perf_counter()
    try:
        out.mkdir(parents=True, exist_ok=True)
        with _working_in(folder), open(out / "calibrate.txt", "w", encoding="utf-8") as log:
            with redirect_stdout(log), redirect_stderr(log):
                args.argv = ["tmpopt", *argv]
                code = run_command(args)
    except OSError as exc:  # its folder cannot be written: this run fails, not the batch
        from tmpopt.runtime.files import OutputError

        message = f"tmpopt: error: cannot write {out}: {exc}"
        return {"name": name, "exit_code": OutputError.exit_code, "wall_time_s": 0.0,
                "out": str(out), "message": message}  # fmt: skip
    wall = time.perf_counter() - began
    return _row(name, argv, out, code, wall)


def _row(name: str, argv: list[str], out: Path, code: int, wall: float) -> dict:
    """A run's row: how it ended, what it selected, its errors and its estimate."""
    import json
    import shlex

    from tmpopt.cli.run_listing import shown

    row = {"name": name, "exit_code": code, "wall_time_s": round(wall, 2),
           "out": shown(out, Path.cwd()), "command": shlex.join(["tmpopt", *argv])}  # fmt: skip
    if code:
        said = (out / "calibrate.txt").read_text(encoding="utf-8").strip().splitlines()
        errors = [text for text in said if text.startswith("tmpopt:")]
        return {**row, "message": (errors or said or [""])[-1]}
    report = json.loads((out / "calibration.json").read_text())
    row.update(
        data_kind=report["data_kind"],
        selected_effects="+".join(report["selected_effects"]) or "none",
        rivals="+".join(report["rivals"]),
        residual_consistent_with_noise=report["residual_consistent_with_noise"],
        estimate=report["estimate"],
        error_unit=report["unit"],
        **_flat("error_before", report["error_before"]),
        **_flat("error_after", report["error_after"]),
    )
    # The estimate's parameters, then its nuisances ("parameters" holds both); a value on
    # a bound is no estimate, and said beside the table's numbers.
    bounds = [f"{k} ({e['at_bound']})" for k, e in report["parameters"].items()
              if e.get("at_bound")]  # fmt: skip
    row["on_a_bound"] = ", ".join(bounds)
    row["notes"] = " | ".join(report["notes"])  # what the terminal said, for the table
    for key, entry in report["parameters"].items():
        row[f"{key} [{entry['unit']}]"] = entry["value"]
        row[f"{key} ci95 [{entry['unit']}]"] = entry["ci95_half_width"]
    return row


def _flat(prefix: str, error) -> dict:
    """An error, or a summary's dict of errors, as columns."""
    if isinstance(error, dict):
        return {f"{prefix}_{k}": v for k, v in error.items()}
    return {prefix: error}


def _table(rows: dict[int, dict]):
    """``runs.csv``: the finished runs in the listing's order."""
    import pandas as pd

    return pd.DataFrame([rows[i] for i in sorted(rows)])


def _line(row: dict) -> str:
    """A finished run in one line."""
    head = f"{row['wall_time_s']:6.1f} s  exit {row['exit_code']}  {row['name']}: "
    if row["exit_code"]:
        return head + row["message"]
    rivals = f", rivals {row['rivals'].replace('+', ', ')}" if row["rivals"] else ""
    white = "white" if row["residual_consistent_with_noise"] else "not white"
    return head + f"selected {row['selected_effects']}{rivals}; residual {white}"
