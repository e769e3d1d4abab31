"""One error hierarchy for tactcli.

Every error carries its remedy in its message; the CLI prints it as one line on
stderr and exits with `exit_code` (2 for bad input, 1 for a run that failed).
"""


class TactcliError(Exception):
    """Base class: a problem tactcli can explain to its user."""

    exit_code = 1


class UsageError(TactcliError):
    """Bad options or arguments: the user can fix the command line."""

    exit_code = 2


class FormatError(TactcliError):
    """An input file is not what the stage needs (missing field, wrong shape, ...)."""

    exit_code = 2


class OutputExistsError(UsageError):
    """The output file exists and --force was not given."""


class IncompatibleError(UsageError):
    """Two inputs disagree (classes, taxels, bins)."""


class RunError(TactcliError):
    """A run failed part-way (device, interrupted run that cannot resume, ...)."""

    exit_code = 1


class StageError(RunError):
    """A pipeline stage failed: its own last error line, exit code 2 like the stage's."""

    exit_code = 2
