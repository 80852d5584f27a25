"""``tmpopt reproduce``: the thesis's numbers beside tmpopt's."""

from __future__ import annotations

from pathlib import Path

from tmpopt.cli.common import progress_bar


def register(sub) -> None:
    """Add the command to the parser."""
    p = sub.add_parser("reproduce", help="thesis numbers beside tmpopt's")
    p.add_argument("--problems", default="problems", help="folder of the shipped problem files")
    p.add_argument("--out", default="results", help="output folder (default results/)")
    p.set_defaults(func=run)


def run(args) -> int:
    """Evaluate every case and write thesis_reproduction.csv and run.json."""
    from tmpopt.report.reproduction import markdown_table, reproduction_table
    from tmpopt.runtime import files

    table = reproduction_table(args.problems, progress=progress_bar)
    out = Path(args.out)
    files.write_csv(out / "thesis_reproduction.csv", table)
    files.write_json(out / "run.json", files.run_record(args.argv, problems=str(args.problems)))
    print(markdown_table(table))
    print(f"wrote {out}/thesis_reproduction.csv, run.json")
    return 0
