"""``tmpopt plan``: the next experiment, chosen to tell the rival effects apart and to pin
their parameters, with its cost at the bench and the file to record."""

from __future__ import annotations

import math

from tmpopt.cli import options
from tmpopt.cli.common import load_problem, output_folder, progress_bar

#: What --kinds accepts for each data kind.
KIND_NAMES = {
    "tester": "tester_cycles", "tester_cycles": "tester_cycles",
    "video": "jump_trajectories", "jump_trajectories": "jump_trajectories",
    "summaries": "jump_summaries", "jump_summaries": "jump_summaries",
}  # fmt: skip


def register(sub) -> None:
    """Add the command to the parser."""
    p = options.problem(
        sub.add_parser(
            "plan",
            help="choose the next experiment: the cheapest that tells the rival effects apart, "
            "the one that most narrows their intervals",
        ),
        default_out="results/<problem name>/plan/",
    )
    p.add_argument(
        "--from", dest="source", metavar="CALIBRATION_DIR",
        help="a tmpopt calibrate output folder: its selected effects, undecided rivals, "
        "unidentified parameters, values, intervals and noise",
    )  # fmt: skip
    p.add_argument("--effects", help="comma-separated rival effects (without --from)")
    p.add_argument(
        "--values", action="append", metavar="NAME=VALUE",
        help="the size of an effect parameter for --effects (e.g. C=0.1); repeatable",
    )  # fmt: skip
    p.add_argument(
        "--kinds", default="tester,video,summaries",
        help="comma-separated data kinds to plan: tester, video, summaries (default all)",
    )  # fmt: skip
    p.add_argument(
        "--budget", type=float, default=240.0, metavar="MINUTES",
        help="minutes at the bench for the most precise experiment (default 240)",
    )  # fmt: skip
    p.add_argument(
        "--cost", action="append", metavar="NAME=MINUTES",
        help="override a default cost (see docs/planning.md); repeatable",
    )  # fmt: skip
    p.add_argument(
        "--noise", action="append", metavar="NAME=VALUE",
        help="override a noise level: force_N, marker_m, release_scatter_m, and one jump's "
        "reading errors airtime_s, clearance_m",
    )  # fmt: skip
    options.workers(p, 2, "the candidate experiments")
    p.set_defaults(func=run)


def _kinds(text: str) -> list[str]:
    from tmpopt.errors import DataError

    kinds = []
    for name in (t.strip() for t in text.split(",") if t.strip()):
        if name not in KIND_NAMES:
            raise DataError(f"--kinds: unknown kind {name!r}; choose from tester, video, summaries")
        kinds.append(KIND_NAMES[name])
    if not kinds:
        raise DataError("--kinds: name at least one of tester, video, summaries")
    return kinds


def _noise(args):
    from dataclasses import fields, replace

    from tmpopt.calibration.planning import Noise
    from tmpopt.calibration.planning.experiments import number_pairs
    from tmpopt.errors import DataError

    given = number_pairs(args.noise, "--noise")
    names = [f.name for f in fields(Noise)]
    unknown = sorted(set(given) - set(names))
    if unknown:
        raise DataError(f"--noise {unknown[0]}: unknown; the noise levels are {', '.join(names)}")
    for name, value in given.items():
        # A reading error may be 0 (the default); the bench's noise may not.
        if value < 0 or (value == 0 and name in ("force_N", "marker_m", "release_scatter_m")):
            raise DataError(f"--noise {name}={value:g}: a noise level must be positive")
    return lambda base: replace(base, **given)


def run(args) -> int:
    """Plan; write plan.csv, plan.json, plan.png, the files to record and run.json."""
    from dataclasses import replace

    from tmpopt.calibration.planning import (
        Costs,
        Noise,
        answer,
        from_calibration,
        from_effects,
        plan_experiments,
    )
    from tmpopt.calibration.planning.experiments import number_pairs
    from tmpopt.cli import plan_files
    from tmpopt.errors import DataError

    problem = load_problem(args)
    costs = Costs().overridden(args.cost)
    kinds = _kinds(args.kinds)
    with_noise = _noise(args)
    if args.source and args.effects:
        raise DataError("--from and --effects: give one (the rivals come from either)")
    if args.source:
        rivals = from_calibration(problem, args.source)
    else:
        names = [e.strip() for e in (args.effects or "").split(",") if e.strip()]
        rivals = from_effects(problem, names, number_pairs(args.values, "--values"), Noise())
    rivals = replace(rivals, noise=with_noise(rivals.noise))
    if args.budget <= 0 or not math.isfinite(args.budget):
        raise DataError("--budget: give the minutes at the bench, a positive number")
    out = output_folder(problem, args.out, "plan")
    print(f"{problem.name}: planning for {', '.join(m.name for m in rivals.models)} "
          f"({rivals.source})")  # fmt: skip
    assessments = plan_experiments(problem, rivals, kinds, costs, workers=args.workers,
                                   progress=progress_bar)  # fmt: skip
    chosen = answer(assessments, args.budget, rivals.unidentified)
    summary = plan_files.summary(problem, rivals, costs, args.budget, assessments, chosen)
    plan_files.print_answer(summary)
    plan_files.write(out, args.argv, problem, rivals, assessments, chosen, summary)
    print(f"wrote {out}/plan.csv, plan.json, plan.png, record_*.csv, run.json")
    return 0
