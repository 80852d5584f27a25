"""``tmpopt check`` and ``tmpopt check-data``: validate an input and say what it holds."""

from __future__ import annotations

from tmpopt.cli import options
from tmpopt.cli.common import data_spec, load_problem, measurement_files, print_rows


def register(sub) -> None:
    """Add both commands to the parser."""
    p = sub.add_parser("check", help="validate a problem file and print what it resolves to")
    p.add_argument("problem", help="YAML problem file")
    options.overrides(p)
    p.set_defaults(func=run_check)
    p = sub.add_parser(
        "check-data",
        help="check a measurement file and show how each column is read (unit, sign)",
    )
    p.add_argument(
        "data",
        nargs="+",
        help="a tester's or tracker's export, a summary sheet, or tmpopt's own CSV; a "
        "tracker's two files, one per mass",
    )
    p.add_argument(
        "--problem", metavar="PROBLEM.yaml", help="read with the data: section of this problem"
    )
    options.data_mapping(p)
    p.set_defaults(func=run_check_data)


def run_check(args) -> int:
    """Validate a problem file."""
    problem = load_problem(args)
    geometry = problem.geometry()
    m1, m2 = problem.masses()
    t = problem.tmp
    print(f"{problem.name}: valid problem file")
    print_rows(
        [
            (
                "design",
                f"N={geometry.N}, c={t.c * 1e3:.2f} mm, d={t.d * 1e3:.2f} mm, "
                f"l={t.l * 1e3:.2f} mm, m={t.m * 1e3:.2f} mm, alpha={t.alpha_deg:g} deg",
            ),
            ("end masses m1, m2", f"{m1 * 1e3:.3f} g, {m2 * 1e3:.3f} g"),
            ("compression at release", f"{problem.compression_m() * 1e3:.2f} mm"),
            ("design bounds N", f"{problem.design.N[0]}..{problem.design.N[1]}"),
        ]
    )
    return 0


def run_check_data(args) -> int:
    """Recognise and check a measurement file."""
    from tmpopt.calibration.data import read_measurements
    from tmpopt.model.problem import load_problem as load

    problem = load(args.problem) if args.problem else None
    data = read_measurements(measurement_files(args.data), data_spec(args, problem))
    print(f"{' + '.join(args.data)}: {data.kind.replace('_', ' ')}, {len(data.frame)} rows")
    print_rows(data.summary_rows())
    return 0
