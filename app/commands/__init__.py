"""CLI subcommands; every module here is registered by ``app.cli``."""


class UsageError(Exception):
    """A user's mistake a handler found (unknown name, unreadable input): printed as one line, exit 2."""
