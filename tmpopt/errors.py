"""The exception hierarchy of tmpopt.

Every error a user can cause or meet derives from :class:`TmpoptError`, so
the command line can turn each into a one-line message and an exit code
without catching unrelated bugs.
"""

from __future__ import annotations


class TmpoptError(Exception):
    """Base class of every error tmpopt raises on purpose.

    Attributes
    ----------
    exit_code : int
        The process exit code the command line uses for this error.
    """

    exit_code = 1


class ProblemError(TmpoptError, ValueError):
    """A problem file or a parameter value is invalid; the message names the key."""

    exit_code = 2


class DataError(TmpoptError, ValueError):
    """A measured-data file is invalid; the message names the row and column."""

    exit_code = 2


class ModelDomainError(TmpoptError):
    """The model left its physical domain, e.g. the bellow reached full extension h = N d."""

    exit_code = 3


class SolveError(TmpoptError):
    """A simulation or optimisation did not succeed, or its result did not verify."""

    exit_code = 3


class DesignWarning(UserWarning):
    """A given design is accepted though it violates a fabrication constraint by more than
    the tolerance of a written-down design (within fabrication accuracy, or as the
    reference design of a design problem); the command line prints it as a warning."""
