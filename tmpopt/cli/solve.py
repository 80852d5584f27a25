"""``tmpopt solve``: the design optimum over every N (collocation NLP, or NSGA-II)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from tmpopt.cli import options
from tmpopt.cli.common import load_problem, open_journal, output_folder, progress_bar
from tmpopt.cli.jump_files import (
    check_linear_reference,
    write_linear_reference,
    write_selected_jump,
)


def register(sub) -> None:
    """Add the command to the parser."""
    p = options.problem(sub.add_parser("solve", help="optimise the design (collocation + IPOPT)"))
    p.add_argument("--objective", choices=("airtime", "clearance"), help="default: the problem's")
    p.add_argument(
        "--method",
        choices=("collocation", "nsga2"),
        default="collocation",
        help="collocation NLP (default) or the thesis's NSGA-II over the simulator",
    )
    options.screening(p, starts=3)
    options.seed(p, "the start designs / NSGA-II")
    options.workers(p, None, "the solves")
    p.add_argument("--population", type=int, default=100, help="NSGA-II population")
    p.add_argument("--evaluations", type=int, default=2500, help="NSGA-II evaluations")
    options.linear_reference(p, "the optimum, compressed as far as the optimum")
    p.add_argument(
        "--sensitivity",
        action="store_true",
        help="write sensitivity.csv: the optimum's derivatives by every model parameter and "
        "the prices of its active bounds and of Eq. 2.13/2.14",
    )
    p.add_argument(
        "--evolution",
        type=int,
        default=300,
        help="simulations per N of the differential evolution after the screening "
        "(default 300; 0: the screening samples alone)",
    )
    p.add_argument(
        "--quick",
        action="store_true",
        help="the one-branch search: starts ranked by the ballistic stand-in, no branch "
        "hopping (faster; the optimum may sit on a worse landing branch)",
    )
    p.add_argument(
        "--robust",
        action="store_true",
        help="robust design under the problem's scatter: (writes results/<name>/robust/; "
        "see docs/robust.md)",
    )
    options.robust_statistic(
        p,
        "the statistic the robust design is chosen by (the NLP maximises the CVaR for "
        "cvar, the mean otherwise)",
        "quantile",
    )
    options.scheduler(p, "the Monte Carlo jumps of --robust")
    options.resume(p)
    options.report(p)
    p.set_defaults(func=run, design_reference=True)


@dataclass
class _Outcome:
    """What a method's search leaves for the command's shared end.

    ``point`` is the selected NLP optimum (None for NSGA-II, whose designs are simulated),
    ``record`` the run.json entries, ``written`` the files written so far, ``summary``
    prints the selected design.
    """

    N: int
    design: object
    simulation: object
    record: dict
    written: list[str]
    summary: Callable[[], None]
    point: object = None


def run(args) -> int:
    """Solve the design problem and write design.csv, the optimum's jump and run.json."""
    problem = load_problem(args)
    objective = args.objective or problem.objective
    if args.robust:
        from tmpopt.cli.robust import run_robust

        return run_robust(args, problem, objective)
    out = output_folder(problem, args.out)
    check_linear_reference(args)
    search = _nsga2 if args.method == "nsga2" else _collocation
    return _finish(args, problem, out, search(args, problem, objective, out))


def _collocation(args, problem, objective, out) -> _Outcome:
    """The global search by collocation + IPOPT: design.csv and its record."""
    from tmpopt.design.buildability import with_buildability
    from tmpopt.design.search import SearchOptions, solve_design
    from tmpopt.errors import SolveError
    from tmpopt.runtime import files

    journal = open_journal(out, args.resume)
    options = SearchOptions(starts=args.starts, screen=args.screen, seed=args.seed,
                            evolution=args.evolution, quick=args.quick, workers=args.workers,
                            progress=progress_bar, journal=journal)  # fmt: skip
    result = solve_design(problem, objective, options)
    _print_search(problem, objective, result, args.quick)
    files.write_csv(out / "design.csv", with_buildability(result.to_frame(), problem))
    record = files.run_record(
        args.argv,
        problem,
        method="collocation",
        objective=objective,
        seed=args.seed,
        statuses=[p.ipopt_status for p in result.points],
        search="quick" if args.quick else "global",
        stage_times_s=result.stage_times_s,
        certificate=None if result.certificate is None else result.certificate.to_dict(),
    )
    if result.selected is None:
        files.write_json(out / "run.json", {**record, "status": "no verified design"})
        raise SolveError(
            f"{problem.name}: no solve converged to a verified design (see {out}/design.csv)"
        )
    best = result.selected
    journal.clear()
    return _Outcome(
        best.N, best.design, best.simulation, record, ["design.csv"],
        lambda: _print_selected(problem, best, result.certificate), point=best,
    )  # fmt: skip


def _nsga2(args, problem, objective, out) -> _Outcome:
    """The thesis's NSGA-II over the simulator: design.csv, its evaluations and record."""
    from tmpopt.design.buildability import with_buildability
    from tmpopt.design.nsga2 import best_designs, run_nsga2
    from tmpopt.errors import SolveError
    from tmpopt.runtime import files

    result = run_nsga2(
        problem,
        population=args.population,
        evaluations=args.evaluations,
        seed=args.seed,
        progress=progress_bar,
    )
    best = best_designs(problem, result, objective)
    files.write_csv(out / "design.csv", with_buildability(best.table, problem))
    files.write_csv(out / "nsga2_evaluations.csv", result.to_frame())
    print(
        f"{problem.name}: NSGA-II over the simulator, {len(result.evaluations)} evaluations, "
        f"seed {args.seed}, {result.wall_time_s:.1f} s"
    )
    record = files.run_record(
        args.argv, problem, method="nsga2", seed=args.seed, objective=objective,
        evaluations=len(result.evaluations), population=args.population,
    )  # fmt: skip
    if best.selected_N is None:
        files.write_json(out / "run.json", {**record, "status": "no feasible design"})
        raise SolveError(f"{problem.name}: NSGA-II found no feasible design")
    N = best.selected_N
    design, simulation = best.designs[N]

    def summary() -> None:
        print(
            f"best: N={N}, air-time {simulation.airtime_s:.5f} s, clearance "
            f"{simulation.clearance_m * 1e3:.2f} mm (verified by simulation; NSGA-II)"
        )
        print_buildability(problem, N, design)

    return _Outcome(N, design, simulation, record, ["design.csv", "nsga2_evaluations.csv"],
                    summary)  # fmt: skip


def _finish(args, problem, out, outcome: _Outcome) -> int:
    """Every method's end: the selected jump, the linear reference, the sensitivities,
    run.json, the printed summary and the report."""
    from tmpopt.runtime import files

    write_selected_jump(out, problem, outcome.N, outcome.design, outcome.simulation)
    written = [*outcome.written, "trajectory.csv", "jump.png"]
    if args.linear_reference:
        write_linear_reference(
            out, problem, outcome.N, outcome.design, outcome.simulation,
            "nonlinear optimum", args.linear_reference,
        )  # fmt: skip
    if args.sensitivity and getattr(outcome.point, "warm", None) is None:
        print("no sensitivity.csv: the selected design is simulated, not an NLP optimum")
    elif args.sensitivity:
        _write_sensitivity(out, problem, outcome.point)
    files.write_json(out / "run.json", {**outcome.record, "status": "ok"})
    outcome.summary()
    print(f"wrote {out}/" + ", ".join([*written, "run.json"]))
    if args.report:
        _report(out)
    return 0


def _print_search(problem, objective, result, quick) -> None:
    """The search's stages, the best design of each N and every solve that failed."""
    times = result.stage_times_s
    # The NLP is built inside the screen stage (tmpopt.design.search.optimum): while its workers
    # run, or before its tasks when they run in this process. Its time is in the screen's;
    # the screen, solve and hop stages overlap across N (each time is first task to last).
    within = " (within the screen)" if any(k.startswith("screen") for k in times) else ""
    stages = ", ".join(f"{k} {v:.2f} s{within if k == 'build' else ''}" for k, v in times.items())
    print(
        f"{problem.name}: maximise {objective} by collocation + IPOPT "
        f"({'quick, one branch per start; ' if quick else ''}{len(result.points)} "
        f"solves, {result.wall_time_s:.2f} s wall; stages, which overlap: {stages})"
    )
    for N, point in sorted(result.best_per_N().items()):
        mark = "*" if point is result.selected else " "
        print(
            f" {mark} N={N:<3d} air-time {point.airtime_s:.5f} s  clearance "
            f"{point.clearance_m * 1e3:7.2f} mm  grazing margin "
            f"{point.grazing_margin_m * 1e3:6.2f} mm  ({point.iterations} iterations, "
            f"{point.solve_time_s:.2f} s)"
        )
    for point in (p for p in result.points if not p.success):
        print(f"   N={point.N:<3d} start {point.start_index}: {point.message}")


def _print_selected(problem, best, certificate) -> None:
    """The selected design, its slenderness and the certificate of the search."""
    d = best.design
    print(
        f"selected: N={best.N}, c={d.c * 1e3:.2f} mm, d={d.d * 1e3:.2f} mm, l={d.l * 1e3:.2f} mm, "
        f"m={d.m * 1e3:.2f} mm, alpha={d.alpha_deg:.2f} deg: air-time {best.airtime_s:.5f} s, "
        f"clearance {best.clearance_m * 1e3:.2f} mm (verified by simulation; {best.origin})"
    )
    print_buildability(problem, best.N, d)
    if certificate is not None:
        print(certificate.statement())


def print_buildability(problem, N, design) -> None:
    """The design's footprint and slenderness, and a warning when it is too slender."""
    from tmpopt.design import buildability

    print(buildability.describe(problem, design.geometry(N)))
    warning = buildability.warning(problem, N, design)
    if warning:
        print(f"warning: {warning}")


def _write_sensitivity(out, problem, best) -> None:
    """The optimum's sensitivities (IPOPT multipliers) in sensitivity.csv."""
    from tmpopt.design.sensitivity import sensitivities
    from tmpopt.runtime import files

    table = sensitivities(problem, best)
    files.write_csv(out / "sensitivity.csv", table)
    print(f"sensitivities of the optimal {table.objective.iloc[0]} (of the collocated NLP):")
    for _, row in table[table.active].iterrows():
        print(f"  {row['kind']:<10s} {row['name']:<22s} {row.derivative:+.4g} per {row.unit}")
    print(f"wrote {out}/sensitivity.csv")


def _report(out) -> None:
    """``--report``: the interactive page beside the other files."""
    from tmpopt.cli.report import write_page

    print(f"wrote {write_page(out)}")
