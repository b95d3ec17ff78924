"""The ``sango`` command line (CONTRACTS.md)."""
