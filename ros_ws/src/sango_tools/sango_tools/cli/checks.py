"""Checks of command-line values that argparse cannot make: each raises UsageError naming the
flag and the value, before any work starts (a result is never computed and then lost on a
path that cannot be written)."""

from __future__ import annotations

import os
from pathlib import Path

from sango_tools.cli.errors import UsageError


def output_file(path: str | None, flag: str) -> None:
    """``path`` (if given) can be written as a file: not a directory, in a directory that
    exists, and opening it for writing works (tried: permission bits do not say it for root
    or for special file systems). An existing file is left as it is; a new one is removed
    again."""
    if not path:
        return
    p = Path(path)
    if p.is_dir():
        raise UsageError(f"{flag} {path}: is a directory, give a file name")
    parent = p.resolve().parent
    if not parent.is_dir():
        raise UsageError(f"{flag} {path}: directory {parent} does not exist")
    target = p.resolve()  # what a write would open (a symlink's target, dangling or not)
    existed = target.exists()
    try:
        with target.open("a" if existed else "x"):
            pass
        if not existed:
            target.unlink()
    except OSError as exc:
        raise UsageError(f"{flag} {path}: cannot be written ({exc.strerror or exc})") from None


def output_dir(path: str | None, flag: str) -> None:
    """``path`` (if given) is a directory or can be made one: not an existing file."""
    if path and Path(path).exists() and not Path(path).is_dir():
        raise UsageError(f"{flag} {path}: exists and is not a directory")


def seed(value: int, flag: str = "--seed") -> None:
    """Seeds are non-negative (numpy's SeedSequence and Gymnasium refuse others)."""
    if value < 0:
        raise UsageError(f"{flag} must be >= 0, got {value}")


def positive(value: float | None, flag: str) -> None:
    """``value`` (if given) is a number > 0 (NaN is not)."""
    if value is not None and not value > 0:
        raise UsageError(f"{flag} must be > 0, got {value}")


def domain_id_from_env() -> int:
    """``$ROS_DOMAIN_ID`` as ROS reads it: unset or empty is 0, else an integer in 0..232."""
    raw = os.environ.get("ROS_DOMAIN_ID", "").strip()
    if not raw:
        return 0
    try:
        value = int(raw)
    except ValueError:
        raise UsageError(f"ROS_DOMAIN_ID must be an integer in 0..232, got {raw!r}") from None
    if not 0 <= value <= 232:
        raise UsageError(f"ROS_DOMAIN_ID must be in 0..232, got {value}")
    return value
