"""Running a parsed command: its errors as a one-line message and an exit code, its
design warnings as ``warning:`` lines (without the parser, so that a command may run
another: ``tmpopt calibrate-batch`` runs ``tmpopt calibrate``)."""

from __future__ import annotations

import sys
import traceback
import warnings

from tmpopt.errors import DesignWarning, TmpoptError


def run_command(args) -> int:
    """``args.func(args)`` of a parsed command line; its exit code.

    A TmpoptError is printed as ``tmpopt: error: ...`` and returns its exit code; Ctrl-C
    returns 130; any other exception is a bug, said in one line (with the traceback under
    ``-v``, ``args.verbose``) and returns 1.
    """
    verbose = getattr(args, "verbose", False)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("default", DesignWarning)
            warnings.showwarning = _show_warning
            return args.func(args)
    except TmpoptError as exc:
        if verbose:
            traceback.print_exc()
        print(f"tmpopt: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print("tmpopt: interrupted; finished results are kept", file=sys.stderr)
        return 130
    except Exception as exc:  # a bug: say so in one line unless -v
        if verbose:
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
