"""The ``tmpopt`` command line: one module per command, each parsing its options, calling
one library function and printing.

Errors that tmpopt raises on purpose become a one-line message and a documented exit
code (:data:`tmpopt.cli.parser.EXIT_CODES`); ``-v`` shows the traceback instead
(:mod:`tmpopt.cli.running`).
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

from tmpopt.cli.common import PipeTolerantStream
from tmpopt.cli.parser import EXIT_CODES, build_parser
from tmpopt.cli.running import run_command
from tmpopt.runtime.threads import one_blas_thread_per_process

__all__ = ["EXIT_CODES", "build_parser", "main"]


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the exit code."""
    argv = list(sys.argv[1:] if argv is None else argv)
    one_blas_thread_per_process()  # before any solver loads its BLAS (see the module)
    args = build_parser().parse_args(argv)
    args.argv = ["tmpopt", *argv]
    if not isinstance(sys.stdout, PipeTolerantStream):
        sys.stdout = PipeTolerantStream(sys.stdout)
    return run_command(args)
