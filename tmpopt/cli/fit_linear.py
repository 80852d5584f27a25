"""``tmpopt fit-linear``: a TMP fitted to the ideal linear spring (Section 2.5, Eq. 2.15)."""

from __future__ import annotations

from tmpopt.cli import options
from tmpopt.cli.common import load_problem, output_folder, progress_bar


def register(sub) -> None:
    """Add the command to the parser."""
    p = options.problem(
        sub.add_parser("fit-linear", help="design a linear TMP for comparison (Eq. 2.15)")
    )
    p.add_argument(
        "--norm", choices=("l1", "l2", "linf"), help="fit norm (default: linear_fit.norm, l1)"
    )
    options.workers(p, None, "the fits")
    p.set_defaults(func=run)


def run(args) -> int:
    """Fit every N and write linear_fit.csv, the figure and run.json."""
    from tmpopt.design.linear.fit import THESIS_DESIGNS, fit_linear, linear_crease
    from tmpopt.report import plot
    from tmpopt.runtime import files

    problem = load_problem(args)
    out = output_folder(problem, args.out)
    result = fit_linear(problem, args.norm, progress=progress_bar, workers=args.workers)
    ideal = result.ideal
    print(
        f"{problem.name}: linear TMP fitted to the ideal spring F = {ideal.final_force_N:.4f} N "
        f"x u / {ideal.final_displacement_m * 1e3:.2f} mm ({result.norm} norm, "
        f"{ideal.displacements_m.size} samples, {result.wall_time_s:.2f} s wall)"
    )
    best = result.best
    for point in (*result.fits, *result.thesis):
        e = point.evaluation
        mark = "*" if point is best else " "
        d = e.design
        print(
            f" {mark} {point.source:<15s} N={e.N:<3d} c={d.c * 1e3:5.2f} d={d.d * 1e3:5.2f} "
            f"l={d.l * 1e3:5.2f} m={d.m * 1e3:5.2f} mm alpha={d.alpha_deg:5.2f} deg  "
            f"Eq. 2.15 error {e.error_N:9.2f} N  max |error| {e.max_abs_error_N:7.4f} N  "
            f"energy ratio {e.energy_ratio_to_ideal:.4f}"
        )
    thesis_best = min(p.evaluation.error_N for p in result.thesis)
    printed = ", ".join(f"{k.split('_')[1]} {v[2]} N" for k, v in THESIS_DESIGNS.items())
    print(
        f"  tmpopt's Eq. 2.15 error / the better thesis design's, same objective: "
        f"{best.evaluation.error_N / thesis_best:.4f} (Table 2.5 prints {printed})"
    )
    fig, ax = plot.new_figure()
    plot.plot_linear_fit(ax, result, problem, title=problem.name)
    files.write_csv(out / "linear_fit.csv", result.to_frame(linear_crease(problem)))
    files.write_figure(out / "linear_fit.png", fig)
    files.write_json(
        out / "run.json",
        files.run_record(
            args.argv, problem, norm=result.norm, statuses=[p.status for p in result.fits]
        ),
    )
    print(f"wrote {out}/linear_fit.csv, linear_fit.png, run.json")
    return 0
