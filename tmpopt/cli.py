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

import numpy as np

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


def cmd_check(args) -> int:
    problem = _load(args)
    geometry = problem.geometry()
    m1, m2 = problem.masses()
    print(f"{problem.name}: valid problem file")
    _print_rows(
        [
            (
                "design",
                f"N={geometry.N}, c={problem.tmp.c * 1e3:.2f} mm, "
                f"d={problem.tmp.d * 1e3:.2f} mm, l={problem.tmp.l * 1e3:.2f} mm, "
                f"m={problem.tmp.m * 1e3:.2f} mm, alpha={problem.tmp.alpha_deg:g} deg",
            ),
            ("end masses m1, m2", f"{m1 * 1e3:.3f} g, {m2 * 1e3:.3f} g"),
            ("compression at release", f"{problem.compression_m() * 1e3:.2f} mm"),
            ("design bounds N", f"{problem.design.N[0]}..{problem.design.N[1]}"),
        ]
    )
    return 0


def cmd_check_data(args) -> int:
    from tmpopt.data import read_measurements

    data = read_measurements(args.data)
    frame = data.frame
    print(f"{data.path}: {data.kind.replace('_', ' ')}, {len(frame)} rows")
    rows = [("groups", ", ".join(f"{g:g}" for g in data.groups))]
    if "time_s" in frame:
        rows.append(("time", f"{frame.time_s.min():g} to {frame.time_s.max():g} s"))
    if data.kind == "tester_cycles":
        counts = frame.phase.value_counts()
        rows.append(
            (
                "samples",
                ", ".join(f"{counts.get(k, 0)} {k}" for k in ("loading", "unloading", "hold")),
            )
        )
        rows.append(("max compression", f"{frame.displacement_m.max() * 1e3:.2f} mm"))
    _print_rows(rows)
    return 0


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
    # Its own folder, with its own run.json (tmpopt simulate writes one beside its files).
    out = Path(args.out) if args.out else Path("results") / problem.name / "force"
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
    io.write_json(out / "run.json", io.run_record(args.argv, problem, samples=args.samples))
    print(f"wrote {out}/force.csv, force.png, run.json")
    return 0


def _journal(out: Path, resume: bool):
    """The task journal of an output folder: fresh, or the interrupted run's (--resume)."""
    from tmpopt.journal import Journal

    journal = Journal(out / "partial")
    if not resume:
        journal.clear()
    elif len(journal):
        print(f"resuming: {len(journal)} finished tasks in {journal.folder}")
    else:
        print(f"--resume: nothing to resume in {journal.folder}; starting afresh")
    return journal


def _bar(description: str):
    from tqdm import tqdm

    def wrap(iterable=None, total=None):
        if iterable is None:
            return tqdm(total=total, desc=description, leave=False)
        return tqdm(iterable, total=total, desc=description, leave=False)

    return wrap


def _write_selected_jump(out: Path, problem, N: int, design, simulation) -> None:
    from tmpopt import io, plot
    from tmpopt.design import jump_model

    fig, ax = plot.new_figure()
    model = jump_model(problem, N, design)
    plot.plot_jump(
        ax, simulation, rest_height_m=model.rest_height, title=f"{problem.name}: N = {N}"
    )
    io.write_csv(out / "trajectory.csv", simulation.trajectory.to_frame())
    io.write_figure(out / "jump.png", fig)


def cmd_solve(args) -> int:
    from tmpopt import io
    from tmpopt.errors import SolveError

    problem = _load(args)
    objective = args.objective or problem.objective
    out = _default_out(problem, args.out)
    if args.method == "nsga2":
        return _solve_nsga2(args, problem, objective, out)
    _check_linear_reference(args)
    from tmpopt.design import solve_design

    journal = _journal(out, args.resume)
    result = solve_design(
        problem,
        objective,
        starts=args.starts,
        screen=args.screen,
        seed=args.seed,
        workers=args.workers,
        progress=_bar("solves"),
        journal=journal,
    )
    frame = result.to_frame()
    print(
        f"{problem.name}: maximise {objective} by collocation + IPOPT "
        f"({len(result.points)} solves, {result.wall_time_s:.2f} s wall)"
    )
    for N, point in sorted(result.best_per_N().items()):
        mark = "*" if point is result.selected else " "
        print(
            f" {mark} N={N:<3d} air-time {point.airtime_s:.5f} s  clearance "
            f"{point.clearance_m * 1e3:7.2f} mm  grazing margin "
            f"{point.grazing_margin_m * 1e3:6.2f} mm  ({point.iterations} iterations, "
            f"{point.solve_time_s:.2f} s)"
        )
    failed = [p for p in result.points if not p.success]
    for point in failed:
        print(f"   N={point.N:<3d} start {point.start_index}: {point.message}")
    io.write_csv(out / "design.csv", frame)
    record = io.run_record(
        args.argv,
        problem,
        objective=objective,
        seed=args.seed,
        statuses=[p.ipopt_status for p in result.points],
    )
    if result.selected is None:
        io.write_json(out / "run.json", {**record, "status": "no verified design"})
        raise SolveError(
            f"{problem.name}: no solve converged to a verified design (see {out}/design.csv)"
        )
    best = result.selected
    _write_selected_jump(out, problem, best.N, best.design, best.simulation)
    journal.clear()
    if args.linear_reference:
        _write_linear_reference(
            out,
            problem,
            best.N,
            best.design,
            best.simulation,
            "nonlinear optimum",
            args.linear_reference,
        )
    if args.sensitivity:
        _write_sensitivity(out, problem, best)
    io.write_json(out / "run.json", {**record, "status": "ok"})
    d = best.design
    print(
        f"selected: N={best.N}, c={d.c * 1e3:.2f} mm, d={d.d * 1e3:.2f} mm, l={d.l * 1e3:.2f} mm, "
        f"m={d.m * 1e3:.2f} mm, alpha={d.alpha_deg:.2f} deg: air-time {best.airtime_s:.5f} s, "
        f"clearance {best.clearance_m * 1e3:.2f} mm (verified by simulation)"
    )
    print(f"wrote {out}/design.csv, trajectory.csv, jump.png, run.json")
    return 0


def _check_linear_reference(args) -> None:
    """Read a --linear-reference table now, so that a bad file fails before the long run."""
    if args.linear_reference:
        from tmpopt.linear_fit import read_fitted_design

        read_fitted_design(args.linear_reference)


def _write_sensitivity(out: Path, problem, best) -> None:
    """The optimum's sensitivities (IPOPT multipliers) in sensitivity.csv."""
    from tmpopt import io
    from tmpopt.sensitivity import sensitivities

    table = sensitivities(problem, best)
    io.write_csv(out / "sensitivity.csv", table)
    print(f"sensitivities of the optimal {table.objective.iloc[0]} (of the collocated NLP):")
    for _, row in table[table.active].iterrows():
        print(f"  {row['kind']:<10s} {row['name']:<22s} {row.derivative:+.4g} per {row.unit}")
    print(f"wrote {out}/sensitivity.csv")


def _write_linear_reference(
    out: Path, problem, N: int, design, simulation, label: str, fit_csv: str
) -> None:
    """The fitted linear TMP's jump beside a nonlinear design (Table 3.8, in simulation)."""
    import pandas as pd

    from tmpopt import io, plot
    from tmpopt.design import jump_model
    from tmpopt.linear_fit import linear_reference_problem
    from tmpopt.simulate import JumpModel, SimulationSettings, simulate_model

    nonlinear_model = jump_model(problem, N, design)
    linear = linear_reference_problem(problem, fit_csv)
    linear_model = JumpModel.from_problem(linear)
    if (
        abs(linear_model.compression - nonlinear_model.compression)
        > 0.01 * nonlinear_model.compression
    ):
        print(
            f"  note: the linear TMP was fitted for a {linear_model.compression * 1e3:.2f} mm "
            f"compression, the optimum is compressed {nonlinear_model.compression * 1e3:.2f} mm; "
            "for a like-for-like comparison, fit with the optimum as the tmp design"
        )
    linear_jump = simulate_model(linear_model, SimulationSettings.from_problem(problem))
    rows = []
    for name, model, jump in (
        (label, nonlinear_model, simulation),
        ("fitted linear TMP", linear_model, linear_jump),
    ):
        g = model.geometry
        rows.append(
            {
                "jumper": name,
                "N": g.N,
                "c": g.c,
                "d": g.d,
                "l": g.l,
                "m": g.m,
                "alpha_deg": float(np.degrees(g.alpha)),
                "kM_hat": model.crease.kM_hat,
                "kS_hat": model.crease.kS_hat,
                "compression_m": model.compression,
                "release_force_N": jump.release_force_N,
                "stored_energy_J": jump.ledger.stored_J,
                "airtime_s": jump.airtime_s,
                "clearance_m": jump.clearance_m,
                "status": jump.status,
            }
        )
        print(
            f"  {name:<18s} N={g.N:<3d} compressed {model.compression * 1e3:.2f} mm: "
            + (
                f"air-time {jump.airtime_s:.5f} s, clearance {jump.clearance_m * 1e3:.2f} mm"
                if jump.success
                else f"{jump.status}: {jump.message}"
            )
        )
    io.write_csv(out / "linear_reference.csv", pd.DataFrame(rows))
    fig, axes = plot.new_figure(ncols=2, width=11.0)
    plot.plot_jump(axes[0], simulation, title=f"{label}, N = {N}")
    if linear_jump.trajectory.time_s.size:
        plot.plot_jump(
            axes[1], linear_jump, title=f"fitted linear TMP, N = {linear_model.geometry.N}"
        )
    io.write_figure(out / "linear_reference.png", fig)
    print(f"wrote {out}/linear_reference.csv, linear_reference.png")


def _solve_nsga2(args, problem, objective, out: Path) -> int:
    import pandas as pd

    from tmpopt import io
    from tmpopt.design import simulate_design
    from tmpopt.errors import SolveError
    from tmpopt.nsga2 import run_nsga2

    result = run_nsga2(
        problem,
        population=args.population,
        evaluations=args.evaluations,
        seed=args.seed,
        progress=_bar("evaluations"),
    )
    rows, best_rows = [], {}
    for e in result.evaluations:
        if e.feasible:
            value = e.airtime_s if objective == "airtime" else e.clearance_m
            if e.N not in best_rows or value > best_rows[e.N][0]:
                best_rows[e.N] = (value, e)
    selected_N = max(best_rows, key=lambda n: best_rows[n][0]) if best_rows else None
    simulations = {}
    for N, (_, e) in sorted(best_rows.items()):
        sim = simulate_design(problem, N, e.design)  # reference tolerances
        simulations[N] = sim
        rows.append(
            {
                "N": N,
                **e.design.as_dict(),
                "objective": objective,
                "airtime_s": sim.airtime_s,
                "clearance_m": sim.clearance_m,
                "verified": sim.success,
                "ipopt_status": "nsga2",
                "iterations": len(result.evaluations),
                "solve_time_s": result.wall_time_s,
                "selected": N == selected_N,
            }
        )
    io.write_csv(out / "design.csv", pd.DataFrame(rows))
    io.write_csv(out / "nsga2_evaluations.csv", result.to_frame())
    print(
        f"{problem.name}: NSGA-II over the simulator, {len(result.evaluations)} evaluations, "
        f"seed {args.seed}, {result.wall_time_s:.1f} s"
    )
    if selected_N is None:
        raise SolveError(f"{problem.name}: NSGA-II found no feasible design")
    e = best_rows[selected_N][1]
    _write_selected_jump(out, problem, selected_N, e.design, simulations[selected_N])
    io.write_json(
        out / "run.json",
        io.run_record(args.argv, problem, method="nsga2", seed=args.seed, objective=objective),
    )
    sim = simulations[selected_N]
    print(
        f"best: N={selected_N}, air-time {sim.airtime_s:.5f} s, clearance "
        f"{sim.clearance_m * 1e3:.2f} mm"
    )
    print(f"wrote {out}/design.csv, nsga2_evaluations.csv, trajectory.csv, jump.png, run.json")
    return 0


def cmd_pareto(args) -> int:
    from tmpopt import io, plot
    from tmpopt.errors import SolveError
    from tmpopt.pareto import trace_front
    from tmpopt.simulate import JumpModel, SimulationSettings, simulate_model

    problem = _load(args)
    _check_linear_reference(args)
    # Its own folder: tmpopt solve writes run.json and the jump beside its design.csv.
    out = Path(args.out) if args.out else Path("results") / problem.name / "pareto"
    journal = _journal(out, args.resume)
    result = trace_front(
        problem,
        journal=journal,
        points=args.points,
        seed=args.seed,
        population=args.population,
        generations=args.generations,
        starts=args.starts,
        screen=args.screen,
        workers=args.workers,
        scheduler=args.scheduler,
        progress=_bar,
    )
    summary = result.summary_frame()
    counts = summary.iloc[0].fillna(0)
    print(
        f"{problem.name}: air-time / clearance front, {len(result.epsilons)} clearance bounds "
        f"x {len({e.N for e in result.sweep})} values of N, seed {args.seed}, "
        f"{sum(result.stage_times_s.values()):.1f} s wall"
    )
    print(
        f"  sweep: {counts.optimal:.0f} optimal, {counts.infeasible_epsilon:.0f} infeasible "
        f"epsilon, {counts.solver_failed:.0f} solver failures, {counts.not_verified:.0f} not "
        f"verified ({counts.evaluations_or_solves:.0f} NLP solves)"
    )
    for label, index in (("air-time end", 0), ("clearance end", -1)):
        if result.front:
            entry = result.front[index]
            p = entry.point
            print(
                f"  {label:<13s} N={entry.N:<3d} air-time {p.airtime_s:.5f} s  clearance "
                f"{p.clearance_m * 1e3:.2f} mm"
            )
    if result.knee is not None:
        entry = result.front[result.knee]
        print(
            f"  {'knee':<13s} N={entry.N:<3d} air-time {entry.point.airtime_s:.5f} s  "
            f"clearance {entry.point.clearance_m * 1e3:.2f} mm"
        )
    print(
        f"  hypervolume (reference {result.reference[0]:.4f} s, "
        f"{result.reference[1] * 1e3:.2f} mm): epsilon front {result.hypervolume_epsilon:.4e} "
        f"s m ({len(result.front)} points), NSGA-II front {result.hypervolume_nsga2:.4e} s m "
        f"({len(result.nsga2_front)} points, {len(result.nsga2.evaluations)} evaluations)"
    )
    reference = simulate_model(
        JumpModel.from_problem(problem), SimulationSettings.from_problem(problem)
    )
    marker = (
        (
            f"the problem's tmp design (N = {problem.tmp.N})",
            reference.airtime_s,
            reference.clearance_m,
        )
        if reference.success
        else None
    )
    fig, axes = plot.new_figure(ncols=2, width=11.0)
    plot.plot_front(axes, result, marker, title=problem.name)
    io.write_csv(out / "front.csv", result.front_frame())
    io.write_csv(out / "sweep.csv", result.sweep_frame())
    io.write_csv(out / "nsga2_evaluations.csv", result.nsga2.to_frame())
    io.write_csv(out / "summary.csv", summary)
    io.write_figure(out / "front.png", fig)
    record = io.run_record(
        args.argv,
        problem,
        seed=args.seed,
        points=args.points,
        statuses=[e.outcome.status for e in result.sweep],
        stage_times_s=result.stage_times_s,
    )
    if not result.front:
        io.write_json(out / "run.json", {**record, "status": "no verified front point"})
        raise SolveError(f"{problem.name}: no point of the front verified (see {out}/sweep.csv)")
    io.write_json(out / "run.json", {**record, "status": "ok"})
    journal.clear()
    print(
        f"wrote {out}/front.csv, sweep.csv, summary.csv, nsga2_evaluations.csv, front.png, run.json"
    )
    if args.linear_reference:
        from tmpopt.design import simulate_design

        entry = result.front[result.knee if result.knee is not None else 0]
        design = entry.point.design
        label = "knee of the front" if result.knee is not None else "air-time end of the front"
        simulation = simulate_design(problem, entry.N, design)
        _write_linear_reference(
            out, problem, entry.N, design, simulation, label, args.linear_reference
        )
    return 0


def cmd_fit_linear(args) -> int:
    from tmpopt import io, plot
    from tmpopt.linear_fit import THESIS_DESIGNS, fit_linear

    problem = _load(args)
    out = _default_out(problem, args.out)
    result = fit_linear(problem, args.norm, progress=_bar("fits"))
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
    from tmpopt.linear_fit import linear_crease

    io.write_csv(out / "linear_fit.csv", result.to_frame(linear_crease(problem)))
    io.write_figure(out / "linear_fit.png", fig)
    io.write_json(
        out / "run.json",
        io.run_record(
            args.argv, problem, norm=result.norm, statuses=[p.status for p in result.fits]
        ),
    )
    print(f"wrote {out}/linear_fit.csv, linear_fit.png, run.json")
    return 0


def _parse_values(args, problem) -> dict[str, list[float]]:
    from tmpopt.errors import ProblemError
    from tmpopt.sweep import PARAMETERS, default_values

    if args.all:
        if args.param or args.values or args.range:
            raise ProblemError("--all sweeps every parameter: leave out --param/--values/--range")
        return {p: default_values(problem, p) for p in PARAMETERS}
    if not args.param:
        raise ProblemError("give --param NAME (one of N, c, d, l, m, alpha_deg) or --all")
    if args.param not in PARAMETERS:
        raise ProblemError(f"--param must be one of {', '.join(PARAMETERS)}, got {args.param!r}")
    if args.values and args.range:
        raise ProblemError("give --values or --range, not both")
    try:
        if args.values:
            values = [float(v) for v in args.values.split(",")]
        elif args.range:
            low, high, count = args.range.split(":")
            values = list(np.linspace(float(low), float(high), int(count)))
        else:
            return {args.param: default_values(problem, args.param)}
    except ValueError:
        raise ProblemError(
            "--values is a comma-separated list (e.g. 0.02,0.03) and --range is LOW:HIGH:COUNT "
            f"(e.g. 0.02:0.04:5), got {args.values or args.range!r}"
        ) from None
    if args.param == "N":
        if any(v != int(v) for v in values):
            raise ProblemError(f"N takes whole numbers, got {values}")
        values = [int(v) for v in values]
    return {args.param: values}


def cmd_sweep(args) -> int:
    from tmpopt import io, plot
    from tmpopt.sweep import run_sweep, sweep_frame

    problem = _load(args)
    out = Path(args.out) if args.out else Path("results") / problem.name / "sweep"
    values = _parse_values(args, problem)
    points = run_sweep(
        problem,
        values,
        response=args.response,
        base=args.base,
        workers=args.workers or 1,
        progress=_bar("designs"),
    )
    frame = sweep_frame(points)
    print(f"{problem.name}: parameter sweep, others at {args.base}, {len(points)} designs")
    columns = ["parameter", "value", "final_force_N", "stored_energy_J", "energy_ratio_to_ideal"]
    if args.response == "jump":
        columns += ["airtime_s", "clearance_m"]
    print(frame[[*columns, "violates"]].to_string(index=False))
    io.write_csv(out / "sweep.csv", frame)
    written = ["sweep.csv"]
    if args.all:
        fig, axes = plot.new_figure(ncols=3, width=14.0, height=4.2)
        fig2, axes2 = plot.new_figure(ncols=3, width=14.0, height=4.2)
        plot.plot_sweep([*axes, *axes2], points, list(values))
        io.write_figure(out / "sweep_all_1.png", fig)
        io.write_figure(out / "sweep_all_2.png", fig2)
        written += ["sweep_all_1.png", "sweep_all_2.png"]
    else:
        (parameter,) = values
        fig, ax = plot.new_figure()
        plot.plot_sweep([ax], points, [parameter])
        io.write_figure(out / f"sweep_{parameter}.png", fig)
        written.append(f"sweep_{parameter}.png")
    io.write_json(
        out / "run.json",
        io.run_record(args.argv, problem, values=values, base=args.base, response=args.response),
    )
    print(f"wrote {out}/" + ", ".join([*written, "run.json"]))
    return 0


def cmd_calibrate(args) -> int:
    import pandas as pd
    from tqdm import tqdm

    from tmpopt import io, plot
    from tmpopt.calibrate import cycle_efficiency, select_effects
    from tmpopt.calibration_report import (
        claimed_effects,
        error_of,
        models_frame,
        report,
        write_problem,
    )
    from tmpopt.data import read_measurements
    from tmpopt.effects import LIBRARY
    from tmpopt.errors import ProblemError

    problem = _load(args)
    data = read_measurements(args.data)
    candidates = None
    if args.candidates:
        candidates = [c.strip() for c in args.candidates.split(",") if c.strip()]
        unknown = [c for c in candidates if c not in LIBRARY]
        if unknown:
            raise ProblemError(
                f"unknown effect(s) {', '.join(unknown)}; the library has {', '.join(LIBRARY)}"
            )
    out = Path(args.out) if args.out else Path("results") / problem.name / "calibration"
    free = ", ".join(problem.calibrate.free) or "nothing (calibrate.free: [])"
    print(
        f"{problem.name}: calibrating against {data.path} ({data.kind.replace('_', ' ')}, "
        f"{len(data.frame)} rows, {len(data.groups)} group(s)); declared parameters free: {free}"
    )
    with tqdm(desc="fits", unit="model", leave=False) as bar:

        def tick(label):
            bar.set_postfix_str(label)
            bar.update()

        selection = select_effects(
            problem, data, candidates=candidates, progress=tick, workers=args.workers
        )
    final, baseline = selection.final, selection.baseline
    claimed = claimed_effects(selection)
    extra = {}
    if data.kind == "tester_cycles":
        efficiency = cycle_efficiency(data)
        extra["efficiency"] = efficiency.to_dict(orient="records")
    summary = report(problem, data, selection, extra)

    def error_text(error):
        if isinstance(error, dict):
            return f"{error['airtime_s'] * 1e3:.2f} ms, {error['clearance_m'] * 1e3:.2f} mm"
        return f"{error:.4g} {final.unit}"

    rows = [("model", "effects", "error", "AICc", "held-out error", "evidence")]
    rows.append(
        (
            "baseline",
            "-",
            error_text(error_of(data, baseline)),
            f"{baseline.aicc:.1f}",
            f"{selection.baseline_cv_rmse:.4g}",
            "declared model",
        )
    )
    for c in selection.candidates:
        rows.append(
            (
                f"round {c.round}",
                c.effect,
                "-" if c.fit is None else error_text(error_of(data, c.fit)),
                "-" if c.fit is None else f"{c.fit.aicc:.1f}",
                f"{c.cv_rmse:.4g}",
                c.message,
            )
        )
    widths = [max(len(str(r[i])) for r in rows) for i in range(5)]
    for r in rows:
        print(
            "  " + "  ".join(str(v).ljust(w) for v, w in zip(r, widths, strict=False)) + "  " + r[5]
        )
    for note in selection.notes:
        print(f"  note: {note}")
    print(f"  selected: {', '.join(claimed) or 'none'}")
    for name, value, half, unit in zip(
        final.names, final.values, final.ci95, final.units or ("",) * final.k, strict=True
    ):
        print(f"    {name:<24s} {value:.5g} +- {half:.2g} {unit} (95 %)")
    print(
        f"  error before {error_text(summary['error_before'])}, after "
        f"{error_text(summary['error_after'])}; residual consistent with noise: "
        f"{'yes' if selection.consistent_with_noise else 'no'} ({selection.whiteness_test})"
    )
    written = ["calibration.json", "calibration.csv", "residuals.csv", "fit.png", "residuals.png"]
    if args.write_problem:
        if not claimed:
            print(
                "  --write-problem: no effect claimed; the file holds the refitted declared model"
            )
        note = ", ".join(claimed) or "no effect claimed; declared parameters refitted"
        left_out = write_problem(args.problem, problem, final, Path(args.write_problem), note)
        for effect in left_out:
            print(f"  --write-problem: {effect} has no term in the design model and is left out")
        summary["written_problem"] = str(args.write_problem)
        print(f"  wrote {args.write_problem}")
    if args.predict:
        from tmpopt.calibration_report import predict_other
        from tmpopt.problem import load_problem

        other = load_problem(args.predict[0])
        other_data = read_measurements(args.predict[1])
        prediction = predict_other(problem, final, other, other_data)
        summary["prediction"] = prediction
        print(f"  out of sample: {other.name} predicted with {', '.join(claimed) or 'no effect'}")
        for label in ("declared_model", "corrected_model"):
            entry = prediction[label]
            if "percent_error" in entry:
                e = entry["percent_error"]
                print(
                    f"    {label.replace('_', ' '):<16s} air-time {entry['airtime_s']:.4f} s "
                    f"({e['airtime_s']:+.1f} %), clearance {entry['clearance_m'] * 1e3:.1f} mm "
                    f"({e['clearance_m']:+.1f} %)"
                )
            else:
                print(f"    {label.replace('_', ' '):<16s} failed: {entry['message']}")
    io.write_json(out / "calibration.json", summary)
    io.write_csv(out / "calibration.csv", models_frame(data, selection))
    n = len(data.frame)
    columns = {
        "model_before": baseline.model,
        "residual_before": baseline.residual,
        "model_after": final.model,
        "residual_after": final.residual,
    }
    if data.kind == "tester_cycles":
        residuals = data.frame.assign(**columns)
    else:
        quantity = (
            ("y1_m", "y2_m") if data.kind == "jump_trajectories" else ("airtime_s", "clearance_m")
        )
        frame = data.frame.reset_index(drop=True)
        parts = []
        for i, q in enumerate(quantity):
            part = frame.assign(quantity=q, measured=frame[q].to_numpy())
            for key, values in columns.items():
                part[key] = values[i * n : (i + 1) * n]
            parts.append(part)
        residuals = pd.concat(parts, ignore_index=True)
    io.write_csv(out / "residuals.csv", residuals)
    if data.kind == "tester_cycles":
        io.write_csv(out / "efficiency.csv", efficiency)
        written.append("efficiency.csv")
    ncols = 2 if data.kind == "jump_summaries" else 1
    fig, axes = plot.new_figure(ncols=ncols)
    plot.plot_calibration_fit(axes, data, baseline, final, ", ".join(claimed))
    io.write_figure(out / "fit.png", fig)
    fig, axes = plot.new_figure(ncols=2, width=10)
    plot.plot_calibration_residuals(axes, data, baseline, final)
    io.write_figure(out / "residuals.png", fig)
    io.write_json(
        out / "run.json",
        io.run_record(args.argv, problem, data=str(data.path), selected=list(claimed)),
    )
    print(f"wrote {out}/" + ", ".join([*written, "run.json"]))
    return 0


def cmd_reproduce(args) -> int:
    from tqdm import tqdm

    from tmpopt import io
    from tmpopt.reproduction import markdown_table, reproduction_table

    table = reproduction_table(args.problems, progress=lambda cases: tqdm(cases, desc="cases"))
    out = Path(args.out)
    io.write_csv(out / "thesis_reproduction.csv", table)
    io.write_json(out / "run.json", io.run_record(args.argv, problems=str(args.problems)))
    print(markdown_table(table))
    print(f"wrote {out}/thesis_reproduction.csv, run.json")
    return 0


class _PipeTolerantStream:
    """stdout that stops writing, instead of failing, when its reader goes away.

    With ``tmpopt solve ... | head`` the pipe closes after a few lines; the command must
    still write its result files, which it does after printing.
    """

    def __init__(self, stream):
        self._stream = stream
        self._closed = False

    def write(self, text):
        if not self._closed:
            try:
                return self._stream.write(text)
            except BrokenPipeError:
                self._close()
        return len(text)

    def flush(self):
        if not self._closed:
            try:
                self._stream.flush()
            except BrokenPipeError:
                self._close()

    def _close(self):
        import os

        self._closed = True
        # Point the descriptor at devnull so that the interpreter's final flush is quiet.
        os.dup2(os.open(os.devnull, os.O_WRONLY), self._stream.fileno())

    def __getattr__(self, name):
        return getattr(self._stream, name)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``tmpopt`` command."""
    parser = argparse.ArgumentParser(
        prog="tmpopt",
        description="Optimal design of Tachi-Miura polyhedron origami spring jumpers.",
        epilog="Exit codes: " + "; ".join(f"{k} {v}" for k, v in EXIT_CODES.items()),
    )
    parser.add_argument("-v", "--verbose", action="store_true", help="show tracebacks")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    def with_problem(p, default_out="results/<problem name>/"):
        p.add_argument("problem", help="YAML problem file")
        p.add_argument("--out", help=f"output folder (default {default_out})")
        p.add_argument(
            "--set",
            action="append",
            metavar="KEY=VALUE",
            help="override a problem key, e.g. --set tmp.N=10 (repeatable)",
        )
        return p

    p = sub.add_parser("check", help="validate a problem file and print what it resolves to")
    p.add_argument("problem", help="YAML problem file")
    p.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a key")
    p.set_defaults(func=cmd_check)
    p = sub.add_parser("check-data", help="check a measurement CSV (tester cycles or jumps)")
    p.add_argument("data", help="CSV file of tester cycles, jump trajectories or jump summaries")
    p.set_defaults(func=cmd_check_data)
    p = with_problem(sub.add_parser("simulate", help="simulate the two-phase jump"))
    p.set_defaults(func=cmd_simulate)
    p = with_problem(
        sub.add_parser("force", help="force-displacement curve (Figure 2.2)"),
        default_out="results/<problem name>/force/",
    )
    p.add_argument("--samples", type=int, default=2000, help="number of displacements")
    p.set_defaults(func=cmd_force)
    p = with_problem(sub.add_parser("solve", help="optimise the design (collocation + IPOPT)"))
    p.add_argument("--objective", choices=("airtime", "clearance"), help="default: the problem's")
    p.add_argument(
        "--method",
        choices=("collocation", "nsga2"),
        default="collocation",
        help="collocation NLP (default) or the thesis's NSGA-II over the simulator",
    )
    p.add_argument("--starts", type=int, default=3, help="NLP start designs per N (default 3)")
    p.add_argument(
        "--screen",
        type=int,
        default=300,
        help="designs screened per N to choose the starts (default 300; 0: no screen)",
    )
    p.add_argument("--seed", type=int, default=0, help="seed of start designs / NSGA-II")
    p.add_argument("--workers", type=int, default=None, help="worker processes (default: cores)")
    p.add_argument("--population", type=int, default=100, help="NSGA-II population")
    p.add_argument("--evaluations", type=int, default=2500, help="NSGA-II evaluations")
    p.add_argument(
        "--linear-reference",
        metavar="LINEAR_FIT.csv",
        help="also simulate the best fitted linear TMP of a tmpopt fit-linear table, "
        "compressed as far as the optimum (Table 3.8)",
    )
    p.add_argument(
        "--sensitivity",
        action="store_true",
        help="write sensitivity.csv: the optimum's derivatives by every model parameter and "
        "the prices of its active bounds and of Eq. 2.13/2.14",
    )
    p.add_argument(
        "--resume",
        action="store_true",
        help="continue an interrupted run from the finished tasks in OUT/partial/",
    )
    p.set_defaults(func=cmd_solve)
    p = with_problem(
        sub.add_parser("pareto", help="air-time / clearance front (NSGA-II seeds + epsilon sweep)"),
        default_out="results/<problem name>/pareto/",
    )
    p.add_argument("--points", type=int, default=21, help="clearance bounds swept (default 21)")
    p.add_argument("--seed", type=int, default=0, help="seed of NSGA-II and the start screening")
    p.add_argument("--workers", type=int, default=None, help="worker processes (default: cores)")
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="run the NLP solves on a Dask scheduler, e.g. tcp://host:8786 (tmpopt[cluster])",
    )
    p.add_argument("--population", type=int, default=40, help="NSGA-II population (default 40)")
    p.add_argument("--generations", type=int, default=20, help="NSGA-II generations (default 20)")
    p.add_argument(
        "--starts", type=int, default=1, help="screened starts per N for the two ends (default 1)"
    )
    p.add_argument("--screen", type=int, default=300, help="designs screened per N (default 300)")
    p.add_argument(
        "--linear-reference",
        metavar="LINEAR_FIT.csv",
        help="also simulate the best fitted linear TMP of a tmpopt fit-linear table beside "
        "the knee of the front",
    )
    p.add_argument(
        "--resume",
        action="store_true",
        help="continue an interrupted run from the finished tasks in OUT/partial/",
    )
    p.set_defaults(func=cmd_pareto)
    p = with_problem(
        sub.add_parser("fit-linear", help="design a linear TMP for comparison (Eq. 2.15)")
    )
    p.add_argument(
        "--norm", choices=("l1", "l2", "linf"), help="fit norm (default: linear_fit.norm, l1)"
    )
    p.set_defaults(func=cmd_fit_linear)
    p = with_problem(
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
    p.add_argument("--workers", type=int, default=1, help="processes over the values")
    p.set_defaults(func=cmd_sweep)
    p = with_problem(
        sub.add_parser(
            "calibrate",
            help="fit the model to measurements, find the effect it lacks, report before/after",
        ),
        default_out="results/<problem name>/calibration/",
    )
    p.add_argument(
        "data",
        help="measurement CSV: tester cycles (time_s, displacement_m, force_N), jump "
        "trajectories (time_s, y1_m, y2_m) or jump summaries (airtime_s, clearance_m)",
    )
    p.add_argument(
        "--candidates",
        help="comma-separated effects to try (default: every library effect for the data)",
    )
    p.add_argument(
        "--workers", type=int, default=2, help="processes over the candidates (default 2)"
    )
    p.add_argument(
        "--predict",
        nargs=2,
        metavar=("OTHER.yaml", "OTHER_JUMPS.csv"),
        help="out of sample: predict another jumper's jump summaries with the fitted effects",
    )
    p.add_argument(
        "--write-problem",
        metavar="NEW.yaml",
        help="write the problem with the fitted parameters, for tmpopt solve/pareto",
    )
    p.set_defaults(func=cmd_calibrate)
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
    if not isinstance(sys.stdout, _PipeTolerantStream):
        sys.stdout = _PipeTolerantStream(sys.stdout)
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
