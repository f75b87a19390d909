"""Exceptions that the CLI turns into one-line messages and exit codes."""


class DemwfError(Exception):
    """Base class; ``exit_code`` is what the CLI returns."""

    exit_code = 1


class InputError(DemwfError, ValueError):
    """Bad user input: the message names the field and the allowed range."""

    exit_code = 2


class EngineError(DemwfError, RuntimeError):
    """An engine could not run a scene or the run failed (message says why and where the log is)."""

    exit_code = 3
