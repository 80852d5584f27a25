"""``tmpopt sweep``: one-parameter studies (Section 2.3, Table 2.1, Figure 2.4)."""

from __future__ import annotations

from tmpopt.cli import options
from tmpopt.cli.common import load_problem, output_folder, progress_bar


def register(sub) -> None:
    """Add the command to the parser."""
    p = options.problem(
        sub.add_parser("sweep", help="one-parameter studies (Section 2.3, Figure 2.4)"),
        default_out="results/<problem name>/sweep/",
    )
    p.add_argument("--param", help="N, c, d, l, m or alpha_deg")
    p.add_argument("--values", help="comma-separated values (metres, degrees), e.g. 0.02,0.03")
    p.add_argument("--range", help="LOW:HIGH:COUNT, e.g. 0.02:0.04:5 (default: 5 over the bounds)")
    p.add_argument("--all", action="store_true", help="every parameter over its bounds (Table 2.1)")
    p.add_argument("--response", choices=("force", "jump"), default="force")
    p.add_argument(
        "--base",
        choices=("mid", "tmp"),
        default="mid",
        help="fixed values: the middle of the bounds (default) or the problem's tmp design",
    )
    p.add_argument("--robust", action="store_true", help="with --response jump: simulate "
                   "every design for scatter.samples draws of the problem's scatter: section "
                   "and add 10/50/90 %% bands (sweep_<param>_bands.png)")  # fmt: skip
    options.workers(p, 1, "the values (and the Monte Carlo jumps)")
    options.scheduler(p, "the Monte Carlo jumps of --robust")
    options.report(p)
    p.set_defaults(func=run)


def run(args) -> int:
    """Sweep and write sweep.csv, the figures and run.json."""
    import pandas as pd

    from tmpopt.design.sweep import parse_values, run_sweep, sweep_frame
    from tmpopt.errors import ProblemError
    from tmpopt.report import plot
    from tmpopt.runtime import files

    problem = load_problem(args)
    if args.robust and args.response != "jump":
        raise ProblemError("--robust bands the jump: give --response jump")
    if args.robust:
        from tmpopt.design.robust.scatter import require_scatter

        require_scatter(problem)  # before the sweep, not after it
    out = output_folder(problem, args.out, "sweep")
    values = parse_values(problem, args.param, args.values, args.range, args.all)
    points = run_sweep(
        problem,
        values,
        response=args.response,
        base=args.base,
        workers=args.workers or 1,
        progress=progress_bar,
    )
    frame = sweep_frame(points)
    print(f"{problem.name}: parameter sweep, others at {args.base}, {len(points)} designs")
    columns = ["parameter", "value", "final_force_N", "stored_energy_J", "energy_ratio_to_ideal"]
    if args.response == "jump":
        columns += ["airtime_s", "clearance_m"]
    if args.robust:
        from tmpopt.design.sweep_bands import sweep_bands

        bands = sweep_bands(problem, points, workers=args.workers or 1,
                            scheduler=args.scheduler, progress=progress_bar)  # fmt: skip
        frame = pd.concat([frame, bands.drop(columns=["parameter", "value"])], axis=1)
        columns += ["airtime_q10_s", "airtime_q50_s", "airtime_q90_s"]
    print(frame[[*columns, "violates"]].to_string(index=False))
    files.write_csv(out / "sweep.csv", frame)
    written = ["sweep.csv"]
    if args.all:
        fig, axes = plot.new_figure(ncols=3, width=14.0, height=4.2)
        fig2, axes2 = plot.new_figure(ncols=3, width=14.0, height=4.2)
        plot.plot_sweep([*axes, *axes2], points, list(values))
        files.write_figure(out / "sweep_all_1.png", fig)
        files.write_figure(out / "sweep_all_2.png", fig2)
        written += ["sweep_all_1.png", "sweep_all_2.png"]
    else:
        (parameter,) = values
        fig, ax = plot.new_figure()
        plot.plot_sweep([ax], points, [parameter])
        files.write_figure(out / f"sweep_{parameter}.png", fig)
        written.append(f"sweep_{parameter}.png")
    if args.robust:
        written.append(_write_bands(out, problem, frame, list(values)))
    files.write_json(
        out / "run.json",
        files.run_record(args.argv, problem, values=values, base=args.base,
                         response=args.response, robust=args.robust),
    )  # fmt: skip
    print(f"wrote {out}/" + ", ".join([*written, "run.json"]))
    if args.report:
        _report(out)
    return 0


def _write_bands(out, problem, frame, parameters) -> str:
    """The air-time bands of every swept parameter in one figure; returns its name."""
    import numpy as np

    from tmpopt.report import design_plots, plot
    from tmpopt.runtime import files

    name = f"sweep_{parameters[0]}_bands.png" if len(parameters) == 1 else "sweep_all_bands.png"
    fig, axes = plot.new_figure(ncols=len(parameters), width=4.5 * len(parameters), height=4.0)
    axes = list(np.atleast_1d(axes))
    title = f"{problem.name}: {int(frame.scatter_samples.max())} scattered jumps per design"
    design_plots.plot_sweep_bands(axes, frame, parameters, title=title)
    files.write_figure(out / name, fig)
    return name


def _report(out) -> None:
    """``--report``: the interactive page beside the other files."""
    from tmpopt.cli.report import write_page

    print(f"wrote {write_page(out)}")
