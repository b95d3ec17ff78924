"""User-facing errors of the simulator; the CLI prints them as one `error:` line."""


class SimError(Exception):
    """Base class for every error the simulator reports to a user."""


class ConfigError(SimError, ValueError):
    """A configuration value is invalid; the message names the parameter."""


class BlueprintError(SimError):
    """A blueprint image is missing, unreadable, or yields no usable world; names the file."""


class PlacementError(SimError):
    """Start, goal, people or obstacles cannot be placed (too many, or unreachable)."""
