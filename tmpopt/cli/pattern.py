"""``tmpopt pattern``: the crease pattern of both sheets, to cut and fold."""

from __future__ import annotations

from tmpopt.cli import options
from tmpopt.cli.common import load_problem, output_folder

FORMATS = ("svg", "dxf", "pdf", "png")


def register(sub) -> None:
    """Add the command to the parser."""
    p = options.problem(
        sub.add_parser("pattern", help="the crease pattern of both sheets (SVG, DXF, PDF, CSV)"),
        default_out="results/<problem name>/pattern/",
    )
    p.add_argument("--design", help="take the design from a design.csv or front.csv instead "
                   "of the problem's tmp:")  # fmt: skip
    p.add_argument("--row", type=int, help="row of --design (0-based; default the selected "
                   "row of a design.csv, the knee of a front.csv)")  # fmt: skip
    p.add_argument("--sheet", default="A4", help="page size: A4, A3, LETTER or WIDTHxHEIGHT "
                   "in mm (default A4)")  # fmt: skip
    p.add_argument("--format", default="svg,dxf,pdf",
                   help="files to write besides pattern.csv: svg, dxf, pdf, png (a preview of the "
                   "first page); default svg,dxf,pdf")  # fmt: skip
    p.set_defaults(func=run)


def run(args) -> int:
    """Write pattern.csv and the requested drawings of the problem's (or a row's) design."""
    from tmpopt.errors import ProblemError
    from tmpopt.model.pattern import sheet_pattern
    from tmpopt.report import pattern_files as pf
    from tmpopt.runtime import files

    formats = [f.strip().lower() for f in args.format.split(",") if f.strip()]
    unknown = sorted(set(formats) - set(FORMATS))
    if unknown:
        raise ProblemError(
            f"--format: unknown {', '.join(unknown)} (choose from svg, dxf, pdf, png)"
        )
    problem = load_problem(args)
    geometry, source = _geometry(problem, args)
    pattern = sheet_pattern(geometry)
    plan = pf.layout(pattern, pf.paper_size(args.sheet))
    frame = pf.lines_frame(pattern, plan)
    out = output_folder(problem, args.out, "pattern")
    print(f"{problem.name}: crease pattern of {source}")
    for text in pf.legend_text(pattern)[:2]:
        print(f"  {text}")
    counts = frame.kind.value_counts()
    print(
        f"  {len(plan.pages)} page(s) of {plan.size[0]:g} x {plan.size[1]:g} mm; lines: "
        + ", ".join(f"{counts.get(k, 0)} {k}" for k in ("cut", "mountain", "valley", "glue"))
    )
    files.write_csv(out / "pattern.csv", frame)
    writers = {"svg": pf.write_svg, "dxf": pf.write_dxf, "pdf": pf.write_pdf, "png": pf.write_png}
    for name in formats:
        files.atomic_write(out / f"pattern.{name}",
                           lambda p, w=writers[name]: w(p, pattern, plan, frame))  # fmt: skip
    theta_M0 = problem.crease_model().theta_M0
    _write_footprint(out / "footprint.png", problem, geometry, theta_M0)
    files.write_json(out / "run.json", files.run_record(args.argv, problem, source=source))
    print(f"wrote {out}/" + ", ".join(["pattern.csv", *(f"pattern.{f}" for f in formats),
                                       "footprint.png", "run.json"]))  # fmt: skip
    return 0


def _write_footprint(path, problem, geometry, theta_M0) -> None:
    """footprint.png: the bellow's plan and side view at rest, with its slenderness."""
    from tmpopt.design.buildability import describe
    from tmpopt.report import design_plots, plot
    from tmpopt.runtime import files

    print(f"  {describe(problem, geometry)}")
    fig, axes = plot.new_figure(ncols=2, width=10.0, height=4.5)
    limit = problem.design.max_slenderness
    design_plots.plot_footprint(
        axes, geometry, theta_M0, limit, title=f"{problem.name}: N = {geometry.N}"
    )
    files.write_figure(path, fig)


def _geometry(problem, args):
    """The bellow to draw and where it came from: the problem's ``tmp:``, or a row of a
    design.csv / front.csv (its selected row or knee by default)."""
    import math

    import pandas as pd

    from tmpopt.errors import ProblemError
    from tmpopt.model.forcelaw import Geometry

    if args.design is None:
        if args.row is not None:
            raise ProblemError("--row needs --design")
        return problem.geometry(), "the problem's tmp:"
    try:
        table = pd.read_csv(args.design)
    except (OSError, ValueError) as exc:
        raise ProblemError(f"--design {args.design}: cannot read it as CSV ({exc})") from None
    missing = [c for c in ("N", "c", "d", "l", "m", "alpha_deg") if c not in table]
    if missing:
        raise ProblemError(f"--design {args.design}: no column {', '.join(missing)}")
    if args.row is None:
        mark = next((c for c in ("selected", "knee") if c in table), None)
        chosen = table.index[table[mark].astype(bool)] if mark else []
        if len(chosen) == 0:
            raise ProblemError(f"--design {args.design}: no selected or knee row; give --row")
        index, how = int(chosen[0]), f"its {mark} row"
    else:
        if not 0 <= args.row < len(table):
            raise ProblemError(f"--row {args.row}: {args.design} has rows 0..{len(table) - 1}")
        index, how = args.row, f"row {args.row}"
    r = table.iloc[index]
    if any(pd.isna(r[c]) for c in ("N", "c", "d", "l", "m", "alpha_deg")):
        raise ProblemError(f"--design {args.design}: {how} has no design (a failed solve?)")
    geometry = Geometry(N=int(r.N), c=float(r.c), d=float(r.d), l=float(r.l), m=float(r.m),
                        alpha=math.radians(float(r.alpha_deg)))  # fmt: skip
    return geometry, f"{args.design}, {how}"
