"""The CLI's own error type (a module of its own, so ``python -m sango_tools.cli.main`` and
the ``sango`` entry point raise and catch the same class)."""


class UsageError(Exception):
    """Bad command-line usage detected after parsing (a file or value the parser accepted)."""
