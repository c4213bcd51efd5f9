"""The error of a command line that cannot be carried out as given."""


class UsageError(ValueError):
    """A command line that cannot be carried out as given (exit status 2, like every
    ``ValueError`` that reaches :func:`skfric.cli.main`)."""
