"""The errors that the command line turns into one line and exit status 2 (compare.cli.main);
SceneError, OutputError and radial.SolverOptionError are the others."""

__all__ = ["UsageError", "EnvironmentFailure"]


class UsageError(Exception):
    """Bad command-line input: printed as one line, exit status 2."""


class EnvironmentFailure(Exception):
    """The machine failed the command (a worker process killed, out of memory): one line,
    exit status 2, like a full disk."""
