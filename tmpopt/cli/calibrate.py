"""``tmpopt calibrate``: fit the model to measurements, find the effect it lacks, report."""

from __future__ import annotations

from pathlib import Path

from tmpopt.cli import options
from tmpopt.cli.common import (
    data_spec,
    load_problem,
    measurement_files,
    output_folder,
    progress_bar,
)


def register(sub) -> None:
    """Add the command to the parser."""
    p = options.problem(
        sub.add_parser(
            "calibrate",
            help="fit the model to measurements, find the effect it lacks, report before/after",
        ),
        default_out="results/<problem name>/calibration/",
    )
    p.add_argument(
        "data",
        nargs="+",
        help="measurement file: a tester's export (time, displacement, force), a tracker's "
        "(time and the two masses' heights; or two files, one per mass), a summary sheet "
        "(air-time, clearance), as exported or in tmpopt's own CSV (tmpopt check-data shows "
        "how it is read)",
    )
    p.add_argument(
        "--candidates",
        help="comma-separated effects to try (default: every library effect for the data)",
    )
    options.workers(p, 2, "the candidates")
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
    options.report(p)
    options.data_mapping(p)
    p.set_defaults(func=run)


def run(args) -> int:
    """Calibrate and write calibration.json/.csv, residuals.csv, the figures, run.json."""
    from tmpopt.calibration.data import read_measurements
    from tmpopt.calibration.effects import parse_candidates
    from tmpopt.calibration.report import (
        claimed_effects,
        efficiency,
        estimate_of,
        models_frame,
        report,
        residuals_frame,
    )
    from tmpopt.calibration.selection import select_effects
    from tmpopt.report import plot
    from tmpopt.runtime import files

    problem = load_problem(args)
    data = read_measurements(measurement_files(args.data), data_spec(args, problem))
    candidates = parse_candidates(args.candidates)
    out = output_folder(problem, args.out, "calibration")
    free = ", ".join(problem.calibrate.free) or "nothing (calibrate.free: [])"
    print(
        f"{problem.name}: calibrating against {data.path} ({data.kind.replace('_', ' ')}, "
        f"{len(data.frame)} rows, {len(data.groups)} group(s)); declared parameters free: {free}"
    )
    for note in data.reading.notes:
        print(f"  read: {note}")
    selection = select_effects(
        problem, data, candidates=candidates, progress=progress_bar, workers=args.workers
    )
    final, baseline = selection.final, selection.baseline
    claimed = claimed_effects(selection)
    estimate = estimate_of(selection)  # the baseline when the final model is partial
    extra = {"reading": _reading_record(data.reading)}
    if data.kind == "tester_cycles":
        cycles = efficiency(data, selection)
        extra["efficiency"] = cycles.to_dict(orient="records")
    summary = report(problem, data, selection, extra)
    _print_selection(data, selection, claimed, estimate)
    written = ["calibration.json", "calibration.csv", "residuals.csv", "fit.png", "residuals.png"]
    if not estimate.fitted and (args.write_problem or args.predict):
        # The final model explains the data only in part and the declared model could not
        # be fitted: there are no parameters to write or to predict with.
        print("  --write-problem, --predict: skipped: no effect is claimed and the declared "
              "model could not be fitted, so no parameters are estimated")  # fmt: skip
    elif args.write_problem:
        _write_problem(args, problem, estimate, claimed, summary)
    if args.predict and estimate.fitted:
        summary["prediction"] = _predict(args, problem, estimate, claimed)
    files.write_json(out / "calibration.json", summary)
    files.write_csv(out / "calibration.csv", models_frame(data, selection))
    files.write_csv(out / "residuals.csv", residuals_frame(data, baseline, final))
    if data.kind == "tester_cycles":
        files.write_csv(out / "efficiency.csv", cycles)
        written.append("efficiency.csv")
    ncols = 2 if data.kind == "jump_summaries" else 1
    fig, axes = plot.new_figure(ncols=ncols)
    plot.plot_calibration_fit(axes, data, baseline, final, ", ".join(claimed))
    files.write_figure(out / "fit.png", fig)
    fig, axes = plot.new_figure(ncols=2, width=10)
    plot.plot_calibration_residuals(axes, data, baseline, final)
    files.write_figure(out / "residuals.png", fig)
    files.write_json(
        out / "run.json",
        files.run_record(args.argv, problem, data=str(data.path), selected=list(claimed)),
    )
    print(f"wrote {out}/" + ", ".join([*written, "run.json"]))
    if args.report:
        _report(out)
    return 0


def _print_selection(data, selection, claimed, estimate) -> None:
    """The candidates' table, the notes, the claim, the intervals (of the ``estimate``,
    and of a partial model apart) and the errors."""
    from tmpopt.calibration.fitters import fitter_for
    from tmpopt.calibration.report import candidate_rows, error_before, error_of, interval_text

    fitter, final = fitter_for(data), selection.final
    rows = candidate_rows(data, selection)
    widths = [max(len(str(r[i])) for r in rows) for i in range(5)]
    for r in rows:
        print(
            "  " + "  ".join(str(v).ljust(w) for v, w in zip(r, widths, strict=False)) + "  " + r[5]
        )
    for note in selection.notes:
        print(f"  note: {note.text}")
    print(f"  selected: {', '.join(claimed) or 'none'}")
    models = [("", estimate)]
    if estimate is not final:
        models.append((f"partial model with {', '.join(selection.selected)}: ", final))
    tables = [
        (f"{prefix}{label}", fit, indices)
        for prefix, fit in models
        for label, indices in (("parameters", fit.physical()), ("nuisances", fit.nuisances()))
    ]
    for label, fit, indices in tables:
        if indices:
            print(f"  {label} (95 % intervals):")
        for i in indices:
            print(
                f"    {fit.names[i]:<24s} {fit.values[i]:.6g} {fit.units[i]} "
                f"{interval_text(fit, i)}"
            )
    before, reason = error_before(data, selection)
    before_text = (
        fitter.error_text(error_of(data, selection.baseline))
        if reason is None
        else (f"n/a ({reason})")
    )
    print(
        f"  error before {before_text}, after "
        f"{fitter.error_text(error_of(data, final)) if final.fitted else 'n/a (no model fitted)'}; "
        f"residual consistent with noise: {'yes' if selection.consistent_with_noise else 'no'} "
        f"({selection.whiteness_test})"
    )


def _write_problem(args, problem, final, claimed, summary) -> None:
    """``--write-problem``: the calibrated problem file (effects without a design-model
    term are left out, and said so)."""
    from tmpopt.calibration.report import write_problem

    if not claimed:
        print("  --write-problem: no effect claimed; the file holds the refitted declared model")
    note = ", ".join(claimed) or "no effect claimed; declared parameters refitted"
    left_out = write_problem(args.problem, problem, final, Path(args.write_problem), note)
    for effect in left_out:
        print(f"  --write-problem: {effect} has no term in the design model and is left out")
    summary["written_problem"] = str(args.write_problem)
    print(f"  wrote {args.write_problem}")


def _predict(args, problem, final, claimed) -> dict:
    from tmpopt.calibration.data import read_measurements
    from tmpopt.calibration.report import predict_other
    from tmpopt.model.problem import load_problem as load

    other = load(args.predict[0])
    jumps = read_measurements(args.predict[1], other.data)
    prediction = predict_other(problem, final, other, jumps)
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
    return prediction


def _report(out) -> None:
    """``--report``: the interactive page beside the other files."""
    from tmpopt.cli.report import write_page

    print(f"wrote {write_page(out)}")


def _reading_record(reading) -> dict:
    """How the file was read, for calibration.json: layout, columns and conversions."""
    return {
        "kind": reading.kind,
        "layout": reading.layout,
        "columns": {column: reading.describe(column) for column in reading.sources},
        "converted": list(reading.notes),
    }
