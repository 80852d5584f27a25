"""Options that several commands share, each defined once (every command keeps its own
default where it has one)."""

from __future__ import annotations

import argparse


def problem(parser: argparse.ArgumentParser, default_out: str = "results/<problem name>/"):
    """The problem file, ``--out`` and ``--set``."""
    parser.add_argument("problem", help="YAML problem file")
    parser.add_argument("--out", help=f"output folder (default {default_out})")
    overrides(parser)
    return parser


def overrides(parser: argparse.ArgumentParser) -> None:
    """``--set KEY=VALUE`` (repeatable)."""
    parser.add_argument(
        "--set",
        action="append",
        metavar="KEY=VALUE",
        help="override a problem key, e.g. --set tmp.N=10 (repeatable)",
    )


def workers(parser: argparse.ArgumentParser, default: int | None, what: str) -> None:
    """``--workers W``: local processes; ``default`` None means the available cores."""
    shown = "cores" if default is None else str(default)
    parser.add_argument(
        "--workers", type=int, default=default, help=f"processes over {what} (default {shown})"
    )


def seed(parser: argparse.ArgumentParser, what: str) -> None:
    """``--seed S``."""
    parser.add_argument("--seed", type=int, default=0, help=f"seed of {what} (default 0)")


def resume(parser: argparse.ArgumentParser) -> None:
    """``--resume``: continue from the task journal of an interrupted run."""
    parser.add_argument(
        "--resume",
        action="store_true",
        help="continue an interrupted run from the finished tasks in OUT/partial/",
    )


def scheduler(parser: argparse.ArgumentParser, what: str) -> None:
    """``--scheduler ADDRESS``: a Dask scheduler to run on."""
    parser.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help=f"run {what} on a Dask scheduler, e.g. tcp://host:8786 (tmpopt[cluster])",
    )


def linear_reference(parser: argparse.ArgumentParser, beside: str) -> None:
    """``--linear-reference LINEAR_FIT.csv``."""
    parser.add_argument(
        "--linear-reference",
        metavar="LINEAR_FIT.csv",
        help=f"also simulate the best fitted linear TMP of a tmpopt fit-linear table beside "
        f"{beside} (Table 3.8)",
    )


def screening(parser: argparse.ArgumentParser, starts: int, what: str = "") -> None:
    """``--starts K`` and ``--screen S`` of the design NLP (``what``: e.g. " for the ends")."""
    parser.add_argument(
        "--starts", type=int, default=starts, help=f"NLP starts per N{what} (default {starts})"
    )
    parser.add_argument(
        "--screen",
        type=int,
        default=300,
        help="designs screened per N to choose the starts (default 300; 0: no screen)",
    )


def robust_statistic(parser: argparse.ArgumentParser, what: str, default: str) -> None:
    """``--statistic`` and ``--level`` of ``--robust``."""
    parser.add_argument(
        "--statistic",
        choices=("mean", "quantile", "cvar"),
        default=default,
        help=f"--robust: {what} (default {default})",
    )
    parser.add_argument(
        "--level",
        type=float,
        default=0.1,
        help="--robust: the lower tail share of quantile and cvar (default 0.1)",
    )


def report(parser: argparse.ArgumentParser) -> None:
    """``--report``: also write report.html, the interactive page of the results."""
    parser.add_argument(
        "--report", action="store_true", help="also write report.html (tmpopt report)"
    )


def data_mapping(parser: argparse.ArgumentParser) -> None:
    """``--column``, ``--unit``, ``--sign``, ``--zero``, ``--frame-rate``: the ``data:``
    section of the problem file on the command line (they take precedence over it)."""
    group = parser.add_argument_group(
        "reading the measurement file (the problem file's data: section, on the command line)"
    )
    group.add_argument(
        "--column",
        action="append",
        metavar="QUANTITY=NAME",
        help="the file's column of a quantity, e.g. --column force='Standard force' "
        "(time, displacement, force, cycle, lower, upper, frame, trial, airtime, clearance, "
        "airtime_std, clearance_std, trials, compression; repeatable)",
    )
    group.add_argument(
        "--unit",
        action="append",
        metavar="QUANTITY=UNIT",
        help="the unit of a quantity's column, e.g. --unit displacement=mm (height for both "
        "tracked heights; repeatable)",
    )
    group.add_argument(
        "--sign",
        action="append",
        metavar="QUANTITY=-1",
        help="-1 where a column reads against tmpopt's convention: force (compression "
        "negative), displacement (falls as the bellow is compressed), height (axis down)",
    )
    group.add_argument(
        "--zero",
        type=float,
        metavar="READING",
        help="the displacement column's reading at zero compression, in its unit",
    )
    group.add_argument(
        "--frame-rate", type=float, metavar="HZ", help="frames/s, for a tracker file with frames"
    )
