"""User-facing errors of the simulator; the CLI prints them as one `error:` line."""


class SimError(Exception):
    """Base class for every error the simulator reports to a user."""


class ConfigError(SimError, ValueError):
    """A configuration value is invalid; the message names the parameter."""


class BlueprintError(SimError):
    """A blueprint image is missing, unreadable, or yields no usable world; names the file."""


class PlacementError(SimError):
    """Start, goal, people or obstacles cannot be placed (too many, or unreachable)."""


def interrupted(exc: BaseException) -> bool:
    """Whether ``exc`` comes of a Ctrl-C (KeyboardInterrupt in its chain of causes).

    A SIGINT that arrives while Python is inside a numba kernel raises KeyboardInterrupt as
    the kernel returns, and CPython reports that as a SystemError ("returned a result with an
    exception set") caused by the KeyboardInterrupt: a stop, not a failure, for the CLI, for
    training's checkpoint on a stop and for the ROS nodes (``sango_msgs_py.runtime``)."""
    seen: set[int] = set()
    e: BaseException | None = exc
    while e is not None and id(e) not in seen:
        if isinstance(e, KeyboardInterrupt):
            return True
        seen.add(id(e))
        e = e.__cause__ or e.__context__
    return False
