"""The ``tmpopt`` command line: argument parsing and printing only.

Every subcommand is a thin call into the Python API. Errors that tmpopt
raises on purpose become a one-line message and a documented exit code
(see :data:`EXIT_CODES`); ``-v`` shows the traceback instead.
"""

from __future__ import annotations

import argparse
import sys
import traceback
from collections.abc import Sequence
from pathlib import Path

from tmpopt.errors import TmpoptError

#: Exit codes of the command line (documented in the README).
EXIT_CODES = {
    0: "success",
    1: "internal error (a bug: please report it with the output of -v)",
    2: "bad input: a problem file, data file or option is invalid",
    3: "a simulation or solve did not succeed or did not verify",
    4: "a result file could not be written",
    130: "interrupted (Ctrl-C); finished results are kept",
}


def _default_out(problem, out: str | None) -> Path:
    return Path(out) if out else Path("results") / problem.name


def _load(args):
    from tmpopt.problem import load_problem, parse_assignment

    overrides = dict(parse_assignment(text) for text in args.set or [])
    return load_problem(args.problem, overrides)


def _print_rows(rows: Sequence[tuple[str, str]]) -> None:
    width = max(len(name) for name, _ in rows)
    for name, value in rows:
        print(f"  {name:<{width}}  {value}")


def cmd_simulate(args) -> int:
    from tmpopt import io, plot
    from tmpopt.simulate import JumpModel, simulate

    problem = _load(args)
    result = simulate(problem)
    model = JumpModel.from_problem(problem)
    out = _default_out(problem, args.out)
    print(
        f"{problem.name}: simulated jump (main_fold_factor {problem.crease.main_fold_factor:g}, "
        f"C = {problem.jumper.damping_Ns_m:g} N s/m)"
    )
    _print_rows(
        [
            ("air-time", f"{result.airtime_s:.5f} s"),
            ("clearance", f"{result.clearance_m * 1e3:.2f} mm"),
            ("lift-off time", f"{result.liftoff_time_s:.5f} s"),
            ("max centre-of-mass height", f"{result.max_com_height_m * 1e3:.2f} mm"),
            ("grazing margin", f"{result.grazing_margin_m * 1e3:.2f} mm"),
            ("stored energy", f"{result.ledger.stored_J * 1e3:.3f} mJ"),
            ("masses m1, m2", f"{result.m1_kg * 1e3:.3f} g, {result.m2_kg * 1e3:.3f} g"),
        ]
    )
    fig, ax = plot.new_figure()
    plot.plot_jump(ax, result, rest_height_m=model.rest_height, title=problem.name)
    io.write_csv(out / "summary.csv", result.to_frame())
    io.write_csv(out / "trajectory.csv", result.trajectory.to_frame())
    io.write_figure(out / "jump.png", fig)
    io.write_json(out / "run.json", io.run_record(args.argv, problem, status=result.status))
    print(f"wrote {out}/summary.csv, trajectory.csv, jump.png, run.json")
    return 0


def cmd_force(args) -> int:
    from tmpopt import io, plot
    from tmpopt.forcecurve import force_curve

    problem = _load(args)
    curve = force_curve(problem, n_samples=args.samples)
    out = _default_out(problem, args.out)
    print(f"{problem.name}: force-displacement to u = {curve.final_displacement_m * 1e3:.2f} mm")
    _print_rows(
        [
            ("final force", f"{curve.final_force_N:.4f} N"),
            ("stored energy", f"{curve.stored_energy_J * 1e3:.3f} mJ"),
            ("energy ratio to ideal linear spring", f"{curve.energy_ratio_to_ideal:.4f}"),
        ]
    )
    fig, ax = plot.new_figure()
    plot.plot_force_curve(ax, curve, title=problem.name)
    io.write_csv(out / "force.csv", curve.to_frame())
    io.write_figure(out / "force.png", fig)
    print(f"wrote {out}/force.csv, force.png")
    return 0


def cmd_reproduce(args) -> int:
    from tqdm import tqdm

    from tmpopt import io
    from tmpopt.reproduction import markdown_table, reproduction_table

    table = reproduction_table(args.problems, progress=lambda cases: tqdm(cases, desc="cases"))
    out = Path(args.out)
    io.write_csv(out / "thesis_reproduction.csv", table)
    print(markdown_table(table))
    print(f"wrote {out}/thesis_reproduction.csv")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``tmpopt`` command."""
    parser = argparse.ArgumentParser(
        prog="tmpopt",
        description="Optimal design of Tachi-Miura polyhedron origami spring jumpers.",
        epilog="Exit codes: " + "; ".join(f"{k} {v}" for k, v in EXIT_CODES.items()),
    )
    parser.add_argument("-v", "--verbose", action="store_true", help="show tracebacks")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    def with_problem(p):
        p.add_argument("problem", help="YAML problem file")
        p.add_argument("--out", help="output folder (default results/<problem name>/)")
        p.add_argument(
            "--set",
            action="append",
            metavar="KEY=VALUE",
            help="override a problem key, e.g. --set tmp.N=10 (repeatable)",
        )
        return p

    p = with_problem(sub.add_parser("simulate", help="simulate the two-phase jump"))
    p.set_defaults(func=cmd_simulate)
    p = with_problem(sub.add_parser("force", help="force-displacement curve (Figure 2.2)"))
    p.add_argument("--samples", type=int, default=2000, help="number of displacements")
    p.set_defaults(func=cmd_force)
    p = sub.add_parser("reproduce", help="thesis numbers beside tmpopt's")
    p.add_argument("--problems", default="problems", help="folder of the shipped problem files")
    p.add_argument("--out", default="results", help="output folder (default results/)")
    p.set_defaults(func=cmd_reproduce)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the exit code."""
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    args = parser.parse_args(argv)
    args.argv = ["tmpopt", *argv]
    try:
        return args.func(args)
    except TmpoptError as exc:
        if args.verbose:
            traceback.print_exc()
        print(f"tmpopt: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print("tmpopt: interrupted; finished results are kept", file=sys.stderr)
        return 130
    except Exception as exc:  # a bug: say so in one line unless -v
        if args.verbose:
            traceback.print_exc()
        print(
            f"tmpopt: internal error: {type(exc).__name__}: {exc} "
            "(rerun with -v for the traceback)",
            file=sys.stderr,
        )
        return 1


if __name__ == "__main__":
    sys.exit(main())
