"""The errors that the command line turns into one line and exit status 2 (compare.cli.main);
SceneError, OutputError and radial.SolverOptionError are the others."""

__all__ = ["UsageError"]


class UsageError(Exception):
    """Bad command-line input: printed as one line, exit status 2."""
