"""CLI subcommands (see :mod:`pbrmodels.shell.cli`)."""
