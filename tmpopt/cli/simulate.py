"""``tmpopt simulate`` and ``tmpopt force``: one jump, one force-displacement curve."""

from __future__ import annotations

from tmpopt.cli import options
from tmpopt.cli.common import load_problem, output_folder, print_rows


def register(sub) -> None:
    """Add both commands to the parser."""
    p = options.problem(sub.add_parser("simulate", help="simulate the two-phase jump"))
    p.set_defaults(func=run_simulate)
    p = options.problem(
        sub.add_parser("force", help="force-displacement curve (Figure 2.2)"),
        default_out="results/<problem name>/force/",
    )
    p.add_argument("--samples", type=int, default=2000, help="number of displacements")
    p.set_defaults(func=run_force)


def run_simulate(args) -> int:
    """Simulate the problem's jump and write its summary, trajectory and figure."""
    from tmpopt.numerics.simulate import JumpModel, simulate
    from tmpopt.report import plot
    from tmpopt.runtime import files

    problem = load_problem(args)
    result = simulate(problem)
    model = JumpModel.from_problem(problem)
    out = output_folder(problem, args.out)
    print(
        f"{problem.name}: simulated jump (main_fold_factor {problem.crease.main_fold_factor:g}, "
        f"C = {problem.jumper.damping_Ns_m:g} N s/m)"
    )
    print_rows(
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
    files.write_csv(out / "summary.csv", result.to_frame())
    files.write_csv(out / "trajectory.csv", result.trajectory.to_frame())
    files.write_figure(out / "jump.png", fig)
    files.write_json(out / "run.json", files.run_record(args.argv, problem, status=result.status))
    print(f"wrote {out}/summary.csv, trajectory.csv, jump.png, run.json")
    return 0


def run_force(args) -> int:
    """Sample the force law to the release compression."""
    from tmpopt.numerics.forcecurve import force_curve
    from tmpopt.report import plot
    from tmpopt.runtime import files

    problem = load_problem(args)
    curve = force_curve(problem, n_samples=args.samples)
    # Its own folder, with its own run.json (tmpopt simulate writes one beside its files).
    out = output_folder(problem, args.out, "force")
    print(f"{problem.name}: force-displacement to u = {curve.final_displacement_m * 1e3:.2f} mm")
    print_rows(
        [
            ("final force", f"{curve.final_force_N:.4f} N"),
            ("stored energy", f"{curve.stored_energy_J * 1e3:.3f} mJ"),
            ("energy ratio to ideal linear spring", f"{curve.energy_ratio_to_ideal:.4f}"),
        ]
    )
    fig, ax = plot.new_figure()
    plot.plot_force_curve(ax, curve, title=problem.name)
    files.write_csv(out / "force.csv", curve.to_frame())
    files.write_figure(out / "force.png", fig)
    files.write_json(out / "run.json", files.run_record(args.argv, problem, samples=args.samples))
    print(f"wrote {out}/force.csv, force.png, run.json")
    return 0
