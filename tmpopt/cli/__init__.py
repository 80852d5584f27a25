"""The ``tmpopt`` command line: one module per command, each parsing its options, calling
one library function and printing.

Errors that tmpopt raises on purpose become a one-line message and a documented exit
code (:data:`tmpopt.cli.parser.EXIT_CODES`); ``-v`` shows the traceback instead.
"""

from __future__ import annotations

import sys
import traceback
import warnings
from collections.abc import Sequence

from tmpopt.cli.common import PipeTolerantStream
from tmpopt.cli.parser import EXIT_CODES, build_parser
from tmpopt.errors import DesignWarning, TmpoptError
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
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("default", DesignWarning)
            warnings.showwarning = _show_warning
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


_default_showwarning = warnings.showwarning


def _show_warning(message, category, filename, lineno, file=None, line=None):
    """A DesignWarning as one line, ``warning: ...``, on stderr; others as Python shows them."""
    if issubclass(category, DesignWarning):
        print(f"warning: {message}", file=sys.stderr)
    else:
        _default_showwarning(message, category, filename, lineno, file, line)
