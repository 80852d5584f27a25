"""Files that ``solve`` and ``pareto`` both write: a chosen design's jump, and the fitted
linear TMP's jump beside it."""

from __future__ import annotations

from pathlib import Path


def write_selected_jump(out: Path, problem, N: int, design, simulation) -> None:
    """``trajectory.csv`` and ``jump.png`` of a verified design."""
    from tmpopt.numerics.simulate import JumpModel
    from tmpopt.report import plot
    from tmpopt.runtime import files

    fig, ax = plot.new_figure()
    model = JumpModel.from_design(problem, N, design)
    plot.plot_jump(
        ax, simulation, rest_height_m=model.rest_height, title=f"{problem.name}: N = {N}"
    )
    files.write_csv(out / "trajectory.csv", simulation.trajectory.to_frame())
    files.write_figure(out / "jump.png", fig)


def check_linear_reference(args) -> None:
    """Read a --linear-reference table now, so that a bad file fails before the long run."""
    if args.linear_reference:
        from tmpopt.design.linear.reference import read_fitted_design

        read_fitted_design(args.linear_reference)


def write_linear_reference(out: Path, problem, N: int, design, simulation, label: str, fit_csv):
    """``linear_reference.csv`` and ``.png``: the fitted linear TMP's jump beside a design."""
    from tmpopt.design.linear.reference import compare_with_linear
    from tmpopt.report import plot
    from tmpopt.runtime import files

    comparison = compare_with_linear(problem, N, design, simulation, label, fit_csv)
    if comparison.compression_note:
        print(f"  note: {comparison.compression_note}")
    for name, model, jump in comparison.jumps:
        g = model.geometry
        print(
            f"  {name:<18s} N={g.N:<3d} compressed {model.compression * 1e3:.2f} mm: "
            + (
                f"air-time {jump.airtime_s:.5f} s, clearance {jump.clearance_m * 1e3:.2f} mm"
                if jump.success
                else f"{jump.status}: {jump.message}"
            )
        )
    files.write_csv(out / "linear_reference.csv", comparison.table)
    fig, axes = plot.new_figure(ncols=2, width=11.0)
    (label, _, nonlinear_jump), (_, linear_model, linear_jump) = comparison.jumps
    plot.plot_jump(axes[0], nonlinear_jump, title=f"{label}, N = {N}")
    if linear_jump.trajectory.time_s.size:
        plot.plot_jump(
            axes[1], linear_jump, title=f"fitted linear TMP, N = {linear_model.geometry.N}"
        )
    files.write_figure(out / "linear_reference.png", fig)
    print(f"wrote {out}/linear_reference.csv, linear_reference.png")
