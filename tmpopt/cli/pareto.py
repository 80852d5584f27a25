"""``tmpopt pareto``: the air-time / clearance front (NSGA-II seeds, epsilon sweep)."""

from __future__ import annotations

from tmpopt.cli import options
from tmpopt.cli.common import load_problem, open_journal, output_folder, progress_bar
from tmpopt.cli.jump_files import check_linear_reference, write_linear_reference


def register(sub) -> None:
    """Add the command to the parser."""
    p = options.problem(
        sub.add_parser("pareto", help="air-time / clearance front (NSGA-II seeds + epsilon sweep)"),
        default_out="results/<problem name>/pareto/",
    )
    p.add_argument("--points", type=int, default=21, help="clearance bounds swept (default 21)")
    options.seed(p, "NSGA-II and the start screening")
    options.workers(p, None, "the solves")
    options.scheduler(p, "the NLP solves")
    p.add_argument("--population", type=int, default=40, help="NSGA-II population (default 40)")
    p.add_argument("--generations", type=int, default=20, help="NSGA-II generations (default 20)")
    options.screening(p, starts=2, what=" and objective for the two ends")
    p.add_argument(
        "--evolution",
        type=int,
        default=300,
        help="simulations per N and objective of the evolution after the screening (default 300)",
    )
    p.add_argument(
        "--reference",
        type=_reference,
        help="hypervolume reference point AIRTIME_S,CLEARANCE_M (default: 10 %% below the "
        "fronts; give one to compare runs)",
    )
    p.add_argument(
        "--robust",
        action="store_true",
        help="also rank the front's designs by robust statistics under the problem's "
        "scatter:, and trace the robust front with the robust NLP (robust_front.csv, "
        "robust_nlp_front.csv, robust_front.png; see docs/robust.md)",
    )
    p.add_argument(
        "--robust-points",
        type=int,
        default=6,
        help="--robust: points per N of the robust front traced by the robust NLP, its two "
        "ends included (default 6; 0: only rank the front's designs)",
    )
    options.robust_statistic(p, "the statistic of each objective", "mean")
    options.linear_reference(p, "the knee of the front")
    options.resume(p)
    options.report(p)
    p.set_defaults(func=run, design_reference=True)


def _reference(text: str) -> tuple[float, float]:
    """``AIRTIME_S,CLEARANCE_M`` as a pair of floats (argparse type)."""
    import argparse

    try:
        airtime, clearance = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected AIRTIME_S,CLEARANCE_M (two numbers), got {text!r}"
        ) from None
    return airtime, clearance


def run(args) -> int:
    """Trace the front and write front.csv, sweep.csv, summary.csv, the figure, run.json."""
    import time

    from tmpopt.design.buildability import with_buildability
    from tmpopt.design.front.trace import trace_front
    from tmpopt.design.search import SearchOptions
    from tmpopt.errors import SolveError
    from tmpopt.numerics.simulate import simulate_design
    from tmpopt.report import plot
    from tmpopt.runtime import files

    problem = load_problem(args)
    check_linear_reference(args)
    if args.robust:
        _check_robust(problem, args)
    # Its own folder: tmpopt solve writes run.json and the jump beside its design.csv.
    out = output_folder(problem, args.out, "pareto")
    journal = open_journal(out, args.resume)
    options = SearchOptions(starts=args.starts, screen=args.screen, seed=args.seed,
                            evolution=args.evolution, workers=args.workers,
                            scheduler=args.scheduler, progress=progress_bar,
                            journal=journal)  # fmt: skip
    result = trace_front(problem, options, points=args.points, population=args.population,
                         generations=args.generations, reference=args.reference)  # fmt: skip
    summary = result.summary_frame()
    _print_front(problem, result, summary, args.seed)
    marker = _tmp_marker(problem)
    fig, axes = plot.new_figure(ncols=2, width=11.0)
    plot.plot_front(axes, result, marker, title=problem.name)
    files.write_csv(out / "front.csv", with_buildability(result.front_frame(), problem))
    files.write_csv(out / "sweep.csv", result.sweep_frame())
    files.write_csv(out / "nsga2_evaluations.csv", result.nsga2.to_frame())
    files.write_csv(out / "summary.csv", summary)
    files.write_figure(out / "front.png", fig)
    record = files.run_record(
        args.argv,
        problem,
        seed=args.seed,
        points=args.points,
        statuses=[e.outcome.status for e in result.sweep],
        stage_times_s=result.stage_times_s,
    )
    if not result.front:
        files.write_json(out / "run.json", {**record, "status": "no verified front point"})
        raise SolveError(f"{problem.name}: no point of the front verified (see {out}/sweep.csv)")
    files.write_json(out / "run.json", {**record, "status": "ok"})
    journal.clear()
    print(
        f"wrote {out}/front.csv, sweep.csv, summary.csv, nsga2_evaluations.csv, front.png, run.json"
    )
    if args.robust:
        began = time.perf_counter()
        _write_robust_front(out, problem, result, args)
        record["stage_times_s"] = {**record["stage_times_s"],
                                   "robust_front": time.perf_counter() - began}  # fmt: skip
        files.write_json(out / "run.json", {**record, "status": "ok"})
    if args.linear_reference:
        entry = result.front[result.knee if result.knee is not None else 0]
        design = entry.point.design
        label = "knee of the front" if result.knee is not None else "air-time end of the front"
        simulation = simulate_design(problem, entry.N, design)
        write_linear_reference(
            out, problem, entry.N, design, simulation, label, args.linear_reference
        )
    if args.report:
        _report(out)
    return 0


def _check_robust(problem, args) -> None:
    """Refuse --robust before the front is traced, not after."""
    from tmpopt.design.robust.scatter import require_scatter
    from tmpopt.errors import ProblemError

    require_scatter(problem)
    if not 0.0 < args.level < 1.0:
        raise ProblemError(f"--level must be in (0, 1), got {args.level}")
    if args.robust_points == 1 or args.robust_points < 0:
        raise ProblemError(f"--robust-points must be 0 or at least 2, got {args.robust_points}")


def _write_robust_front(out, problem, result, args) -> None:
    """robust_front.csv, robust_nlp_front.csv and robust_front.png: the front's designs
    under scatter, and the robust front traced by the robust NLP."""
    from tmpopt.design.robust.front import robust_front
    from tmpopt.design.robust.nlp_front import robust_nlp_front
    from tmpopt.report import plot
    from tmpopt.runtime import files

    # None, --workers not given: the available cores, as its help says (run_tasks).
    run = {"workers": args.workers, "scheduler": args.scheduler, "progress": progress_bar}
    table = robust_front(problem, result, args.statistic, args.level, **run)
    files.write_csv(out / "robust_front.csv", table)
    traced, written = None, "robust_front.csv"
    if args.robust_points:
        traced = robust_nlp_front(problem, result, args.robust_points, args.statistic,
                                  args.level, **run)  # fmt: skip
        files.write_csv(out / "robust_nlp_front.csv", traced)
        written += ", robust_nlp_front.csv"
    fig, axes = plot.new_figure(ncols=2, width=11.0)
    plot.plot_robust_front(axes, table, title=problem.name, traced=traced)
    files.write_figure(out / "robust_front.png", fig)
    kept = table[table.robust_nondominated]
    what = f"{args.statistic}{'' if args.statistic == 'mean' else f' at {args.level:g}'}"
    print(f"  robust ({what}, {problem.scatter.samples} jumps each): {len(kept)} of "
          f"{len(table)} front designs non-dominated")  # fmt: skip
    if traced is not None:
        print(f"  robust NLP front: {len(traced)} points, best air-time {what} "
              f"{traced.airtime_statistic_s.max():.5f} s, best clearance {what} "
              f"{traced.clearance_statistic_m.max() * 1e3:.2f} mm")  # fmt: skip
    print(f"  wrote {out}/{written}, robust_front.png")


def _print_front(problem, result, summary, seed) -> None:
    counts = summary.iloc[0].fillna(0)
    print(
        f"{problem.name}: air-time / clearance front, {len(result.epsilons)} clearance bounds "
        f"x {len({e.N for e in result.sweep})} values of N, seed {seed}, "
        f"{sum(result.stage_times_s.values()):.1f} s wall"
    )
    print(
        f"  sweep: {counts.optimal:.0f} optimal, {counts.infeasible_epsilon:.0f} infeasible "
        f"epsilon, {counts.solver_failed:.0f} solver failures, {counts.not_verified:.0f} not "
        f"verified ({counts.evaluations_or_solves:.0f} NLP solves)"
    )
    print(
        f"  front: {counts.distinct_points:.0f} distinct points, "
        f"{counts.dominated_by_own_designs:.0f} dominated by the run's own designs; "
        f"{counts.repairs:.0f} re-solved, {counts.fills:.0f} gaps filled"
    )
    named = [("air-time end", 0), ("clearance end", -1)] if result.front else []
    if result.knee is not None:
        named.append(("knee", result.knee))
    for label, index in named:
        entry = result.front[index]
        p = entry.point
        print(
            f"  {label:<13s} N={entry.N:<3d} air-time {p.airtime_s:.5f} s  clearance "
            f"{p.clearance_m * 1e3:.2f} mm"
        )
    print(
        f"  hypervolume (reference {result.reference[0]:.4f} s, "
        f"{result.reference[1] * 1e3:.2f} mm): epsilon front {result.hypervolume_epsilon:.4e} "
        f"s m ({len(result.front)} points), NSGA-II front {result.hypervolume_nsga2:.4e} s m "
        f"({len(result.nsga2_front)} points, {len(result.nsga2.evaluations)} evaluations)"
    )


def _tmp_marker(problem):
    """The problem's own ``tmp:`` design on the figure of the front (None if it fails)."""
    from tmpopt.numerics.simulate import JumpModel, SimulationSettings, simulate_model

    reference = simulate_model(
        JumpModel.from_problem(problem), SimulationSettings.from_problem(problem)
    )
    if not reference.success:
        return None
    label = f"the problem's tmp design (N = {problem.tmp.N})"
    return label, reference.airtime_s, reference.clearance_m


def _report(out) -> None:
    """``--report``: the interactive page beside the other files."""
    from tmpopt.cli.report import write_page

    print(f"wrote {write_page(out)}")
