"""The one argument parser of ``tmpopt``: each command module registers itself."""

from __future__ import annotations

import argparse

from tmpopt.cli import (
    calibrate,
    calibrate_batch,
    check,
    fit_linear,
    pareto,
    pattern,
    plan,
    report,
    reproduce,
    scatter,
    simulate,
    solve,
    sweep,
)

#: Exit codes of the command line (documented in the README).
EXIT_CODES = {
    0: "success",
    1: "internal error (a bug: please report it with the output of -v)",
    2: "bad input: a problem file, data file or option is invalid",
    3: "a simulation or solve did not succeed or did not verify",
    4: "a result file could not be written",
    130: "interrupted (Ctrl-C); finished results are kept",
}
#: The command modules, in the order ``tmpopt --help`` lists them.
COMMANDS = (
    check, simulate, solve, pareto, fit_linear, sweep, calibrate, calibrate_batch, scatter, plan,
    reproduce, pattern, report,
)  # fmt: skip


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``tmpopt`` command."""
    parser = argparse.ArgumentParser(
        prog="tmpopt",
        description="Optimal design of Tachi-Miura polyhedron origami spring jumpers.",
        epilog="Exit codes: " + "; ".join(f"{k} {v}" for k, v in EXIT_CODES.items()),
    )
    parser.add_argument("-v", "--verbose", action="store_true", help="show tracebacks")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for command in COMMANDS:
        command.register(sub)
    return parser
