"""The one error hierarchy of hintbench.

Every error a user can cause is a `HintbenchError`; the CLI prints its message on one line and
exits with its `exit_code`, never with a traceback. Messages say what to do, not only what broke.
"""

from __future__ import annotations


class HintbenchError(Exception):
    """Base class of every error hintbench raises on purpose."""

    exit_code = 2


class BadInputError(HintbenchError):
    """The input (a file, an id, a path, a flag) is malformed. Exit code 2."""

    exit_code = 2


class ProblemFileError(BadInputError):
    """A problem file is broken; the message names the file, the polygon and the reason."""


class UnknownProblemError(BadInputError):
    """An id that no shipped suite knows; the message lists the closest known ids."""


class PathError(BadInputError):
    """A proposed path is not a list of bounded, finite [x, y] pairs."""


class SolverError(HintbenchError):
    """An engine could not decide (for example z3 returned `unknown`). Never read as 'no collision'."""

    exit_code = 1


class CheckFailedError(HintbenchError):
    """A check the user asked for failed (a verify or replay mismatch). Exit code 1."""

    exit_code = 1


class ReplayMismatch(CheckFailedError):
    """A replay that does not reproduce its recording (exit code 1)."""


class VerifyError(CheckFailedError):
    """A submitted run failed verification (exit code 1)."""


class PlannerError(HintbenchError):
    """The oracle planner found no path, even at its floor clearance (no infeasibility proof)."""

    exit_code = 1
