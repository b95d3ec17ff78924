"""Stamps as integer nanoseconds, so equal steps compare equal exactly."""

from __future__ import annotations

from builtin_interfaces.msg import Time

from .errors import MessageError

NS_PER_S = 1_000_000_000


def to_stamp(ns: int) -> Time:
    """A builtin_interfaces/Time from non-negative integer nanoseconds."""
    ns = int(ns)
    if ns < 0:
        raise MessageError(f"stamp must be >= 0 ns, got {ns}")
    return Time(sec=ns // NS_PER_S, nanosec=ns % NS_PER_S)


def from_stamp(stamp: Time) -> int:
    """Integer nanoseconds of a builtin_interfaces/Time; MessageError before the epoch (a
    negative ``sec``), which no node could stamp its answer with."""
    ns = int(stamp.sec) * NS_PER_S + int(stamp.nanosec)
    if ns < 0:
        raise MessageError(f"stamp must be >= 0 ns, got sec={stamp.sec}, nanosec={stamp.nanosec}")
    return ns


def seconds(ns: int) -> float:
    return ns / NS_PER_S


def check_frame(what: str, frame_id: str, expected: str | None) -> None:
    """Raise MessageError unless ``frame_id`` is ``expected`` (None accepts any)."""
    if expected is not None and frame_id != expected:
        raise MessageError(f"{what}: frame_id must be {expected!r}, got {frame_id!r}")
