"""CLI subcommands; every module here is registered by ``app.cli``."""
