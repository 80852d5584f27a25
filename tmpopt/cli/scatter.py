"""``tmpopt scatter``: a batch of built jumpers of one design, each measured once: one model
for all, each bellow's fit, the population's measured scatter, and a problem for it."""

from __future__ import annotations

from pathlib import Path

from tmpopt.cli import options
from tmpopt.cli.common import data_spec, load_problem, output_folder, progress_bar

#: Fewer jumpers than this give no spread worth the name.
MIN_JUMPERS = 3


def register(sub) -> None:
    """Add the command to the parser."""
    p = options.problem(
        sub.add_parser(
            "scatter",
            help="measure the fabrication scatter from a batch of built jumpers (one file each)",
        ),
        default_out="results/<problem name>/scatter/",
    )
    p.add_argument(
        "data",
        nargs="+",
        help=f"one measurement file per built jumper of the problem's design (at least "
        f"{MIN_JUMPERS}; any kind tmpopt calibrate reads, kinds may be mixed)",
    )
    p.add_argument(
        "--candidates",
        help="comma-separated effects to try (default: every library effect for the data)",
    )
    options.workers(p, 2, "the files' fits")
    p.add_argument(
        "--write-problem",
        metavar="NEW.yaml",
        help="write the problem with the measured scatter: section (and the nominal values "
        "the batch moved), for tmpopt solve --robust",
    )
    options.data_mapping(p)
    p.set_defaults(func=run)


def run(args) -> int:
    """Fit the batch; write scatter.csv, scatter.json, scatter.png, jumpers/, run.json."""
    from tmpopt.calibration.builds import fit_batch, population_of
    from tmpopt.calibration.builds.pooled import check_design
    from tmpopt.calibration.data import read_measurements
    from tmpopt.calibration.effects import parse_candidates
    from tmpopt.errors import DataError
    from tmpopt.runtime import files

    problem = load_problem(args)
    if len(args.data) < MIN_JUMPERS:
        raise DataError(
            f"a batch needs at least {MIN_JUMPERS} jumpers, one file each; got "
            f"{len(args.data)}: {', '.join(args.data)}"
        )
    stems = [Path(p).stem for p in args.data]
    if len(set(stems)) < len(stems):
        raise DataError(
            "two files of the batch have the same name (less its extension): each names its "
            "jumper, in scatter.csv and jumpers/"
        )
    spec = data_spec(args, problem)
    datasets = []
    for path in args.data:
        data = read_measurements(path, spec)  # a refusal names the file
        check_design(problem, data)
        datasets.append(data)
    out = output_folder(problem, args.out, "scatter")
    kinds = sorted({d.kind.replace("_", " ") for d in datasets})
    print(f"{problem.name}: a batch of {len(datasets)} jumpers ({', '.join(kinds)})")

    def keep(index, fit):  # each jumper's declared-model fit, kept if a later file fails
        files.write_csv(out / "jumpers" / f"{Path(args.data[index]).stem}_declared.csv",
                        fit.to_frame())  # fmt: skip

    batch = fit_batch(problem, datasets, parse_candidates(args.candidates),
                      workers=args.workers, progress=progress_bar, on_fitted=keep)  # fmt: skip
    populations, correlation = population_of(batch)
    _print_batch(batch, populations)
    summary = _summary(problem, batch, populations, correlation)
    for path, fit in zip(args.data, batch.fits, strict=True):
        files.write_csv(out / "jumpers" / f"{Path(path).stem}.csv", fit.to_frame())
    files.write_csv(out / "scatter.csv", _table(batch, populations))
    files.write_json(out / "scatter.json", summary)
    _figure(out / "scatter.png", batch, populations)
    files.write_json(out / "run.json", files.run_record(args.argv, problem, data=args.data,
                                                        effects=list(batch.effects)))  # fmt: skip
    print(f"wrote {out}/scatter.csv, scatter.json, scatter.png, jumpers/, run.json")
    if args.write_problem:  # last: a problem that cannot be written loses none of the above
        _write_problem(args, problem, batch, populations, summary)
        files.write_json(out / "scatter.json", summary)
    return 0


def _print_batch(batch, populations) -> None:
    for c in batch.candidates:
        verdict = "decisive" if c.decisive else "not decisive"
        delta = "n/a (a fit failed)" if c.failed else f"{c.delta_aicc:.1f}"
        print(f"  round {c.round}  {c.effect:<18s} batch delta AICc {delta:>10}  {verdict}")
    print(f"  the batch's model: declared + {', '.join(batch.effects) or 'nothing'}")
    print(f"  ({batch.rule})")
    for note in batch.notes:
        print(f"  note: {note}")
    print("  population (95 % intervals; sd: between jumpers, estimation error removed):")
    for pop in populations:
        e = pop.estimate
        if e is None:
            print(f"    {pop.name:<16s} no population: {'; '.join(pop.left_out)}")
            continue
        told = "" if e.distinguishable else "  (not told apart from zero)"
        moved = f"  (differs from the declared {pop.declared:g})" if pop.mean_differs else ""
        print(
            f"    {pop.name:<16s} mean {e.mean:.5g} +- {e.mean_half_width:.2g}{moved}; "
            f"sd {e.sd:.3g} [{e.sd_low:.3g}, {e.sd_high:.3g}] {pop.unit}{told}; "
            f"raw spread {e.raw_sd:.3g}, own errors {e.mean_standard_error:.3g}, k = {e.k}"
        )


def _population_record(pop) -> dict:
    from dataclasses import asdict

    record = {"parameter": pop.name, "unit": pop.unit, "declared": pop.declared,
              "jumpers_used": len(pop.used), "left_out": list(pop.left_out)}  # fmt: skip
    if pop.estimate is not None:
        record.update(asdict(pop.estimate))
        record.update(distinguishable=pop.estimate.distinguishable, mean_differs=pop.mean_differs)
    return record


def _summary(problem, batch, populations, correlation) -> dict:
    kept = [p.name for p in populations if p.estimate is not None]
    return {
        "problem": problem.name,
        "files": [str(p) for p in batch.paths],
        "effects": list(batch.effects),
        "selection_rule": batch.rule,
        "notes": list(batch.notes),
        "candidates": [
            {
                "round": c.round,
                "effect": c.effect,
                "batch_delta_aicc": c.delta_aicc,
                "per_file_delta_aicc": list(c.per_file),
                "decisive": c.decisive,
                "failed": list(c.failed),
            }  # fmt: skip
            for c in batch.candidates
        ],
        "population": [_population_record(p) for p in populations],
        "correlation": {"parameters": kept, "matrix": correlation.tolist()},
        "method": "random effects: REML sd, Hartung-Knapp mean interval, Q-profile sd "
        "interval (tmpopt.calibration.builds.population)",
    }


def _table(batch, populations):
    """scatter.csv: a row per jumper and parameter, then a row per population."""
    import pandas as pd

    rows = []
    for path, fit in zip(batch.paths, batch.fits, strict=True):
        for i in fit.physical():
            rows.append(
                {"row": "jumper", "jumper": path.name, "parameter": fit.names[i],
                 "unit": fit.units[i], "value": fit.values[i],
                 "ci95_half_width": fit.ci95[i], "note": fit.ci_reason(i) or ""}
            )  # fmt: skip
    for pop in populations:
        record = _population_record(pop)
        record["left_out"] = "; ".join(record["left_out"])
        rows.append({"row": "population", "jumper": "", **record})
    return pd.DataFrame(rows)


def _figure(path, batch, populations) -> None:
    """scatter.png: each parameter's per-jumper estimates and the population's band."""
    from tmpopt.report import population_plot
    from tmpopt.runtime import files

    panels = []
    for pop in populations:
        points = []
        for path_, fit in zip(batch.paths, batch.fits, strict=True):
            k = fit.names.index(pop.name)
            points.append((path_.stem, float(fit.values[k]), float(fit.ci95[k])))
        panels.append((pop.name, pop.unit, points, pop.estimate))
    files.write_figure(path, population_plot.plot_population(panels))


def _write_problem(args, problem, batch, populations, summary) -> None:
    from tmpopt.calibration.builds import scatter_problem

    note = f"{len(batch.fits)} jumpers, declared + {', '.join(batch.effects) or 'nothing'}"
    comments = scatter_problem(args.problem, problem, populations, Path(args.write_problem), note)
    for comment in comments:
        print(f"  --write-problem: {comment}")
    summary["written_problem"] = str(args.write_problem)
    print(f"  wrote {args.write_problem}")
