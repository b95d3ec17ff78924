"""The ``sango`` command line (README, "Command line")."""
