"""``tmpopt solve --robust``: the robust optimum and its Monte Carlo check."""

from __future__ import annotations

from tmpopt.cli.common import output_folder, progress_bar


def run_robust(args, problem, objective: str) -> int:
    """Write robust.csv, montecarlo.csv, robust_solves.csv, robust_selection.csv,
    robust.png and run.json."""
    from tmpopt.design.buildability import with_buildability
    from tmpopt.design.robust.scatter import paired_quantile_difference
    from tmpopt.design.robust.search import robust_design
    from tmpopt.report import plot
    from tmpopt.runtime import files

    out = output_folder(problem, args.out, "robust")
    result = robust_design(problem, args.statistic, args.level, objective, workers=args.workers,
                           scheduler=args.scheduler, progress=progress_bar)  # fmt: skip
    r, n = result.stats["robust"], result.stats["nominal"]
    unit, scale = ("s", 1.0) if objective == "airtime" else ("mm", 1e3)
    print(
        f"{problem.name}: robust {objective} ({args.statistic}"
        f"{'' if args.statistic == 'mean' else f' at {args.level:g}'}) over "
        f"{problem.scatter.scenarios} scenarios; Monte Carlo {r['samples']} fresh jumps each"
    )
    for name, point, s in (("robust", result.robust, r), ("nominal", result.nominal, n)):
        d = point.design
        print(
            f"  {name:<8s} N={point.N} c={d.c * 1e3:.2f} d={d.d * 1e3:.2f} l={d.l * 1e3:.2f} "
            f"m={d.m * 1e3:.2f} mm alpha={d.alpha_deg:.2f} deg: "
            f"nominal {s['nominal'] * scale:.5f}, "
            f"mean {s['mean'] * scale:.5f} +- {s['mean_se'] * scale:.5f}, q10 "
            f"{s['q10'] * scale:.5f} +- {s['q10_se'] * scale:.5f} {unit}, failed "
            f"{100 * s['failed_share']:.1f} %, early {100 * s['early_share']:.1f} %, beyond "
            f"the extension limit {100 * s['beyond_limit_share']:.1f} %"
        )
    discarded = getattr(result.robust, "discarded", ())
    if discarded:
        print(f"  discarded scenarios (held at the extension limit): {discarded}")
    print(f"  the robust design is the {result.robust_label} (robust_selection.csv)")
    if result.nominal_is_robust:
        print("  the nominal optimum is robust already: no robust NLP optimum beat its "
              f"{args.statistic} on the selection Monte Carlo (robust_selection.csv)")  # fmt: skip
    # The two designs' samples are the same jumpers (the same draws): a paired bootstrap.
    mc = result.monte_carlo
    diff, se = paired_quantile_difference(mc["robust"], mc["nominal"], 0.10, result.column)
    print(f"  10 % quantile, robust - nominal: {diff * scale:+.5f} +- {se * scale:.5f} {unit}")
    files.write_csv(out / "robust.csv", with_buildability(result.robust_frame(), problem))
    files.write_csv(out / "montecarlo.csv", result.montecarlo_frame())
    files.write_csv(out / "robust_solves.csv", result.points_frame())
    files.write_csv(out / "robust_selection.csv", result.selection)
    fig, ax = plot.new_figure()
    plot.plot_robust(ax, result, objective, title=problem.name)
    files.write_figure(out / "robust.png", fig)
    files.write_json(out / "run.json", files.run_record(
        args.argv, problem, statistic=args.statistic, level=args.level,
        stage_times_s=result.stage_times_s, q10_difference=diff, q10_difference_se=se,
        nominal_is_robust=result.nominal_is_robust, robust_design=result.robust_label,
    ))  # fmt: skip
    print(f"wrote {out}/robust.csv, montecarlo.csv, robust_solves.csv, robust_selection.csv, "
          "robust.png, run.json")  # fmt: skip
    return 0
