"""Checks of command-line values that argparse cannot make: each raises UsageError naming the
flag and the value, before any work starts (a result is never computed and then lost on a
path that cannot be written)."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from sango_tools.cli.errors import UsageError
from sango_tools.cli.outputs import is_special

_INPUTS = ("policy", "config", "blueprint", "bag")
"""The command-line flags that name files a command reads."""
_OUTPUTS = ("json", "trajectories", "gif", "out")
"""... and the ones that name files it writes."""


def _same(a: str, b: str) -> bool:
    """Whether paths ``a`` and ``b`` are one file (or would be, once written)."""
    try:
        return os.path.samefile(a, b)
    except OSError:
        return Path(a).resolve() == Path(b).resolve()


def _shipped(target: Path) -> str | None:
    """What ``target`` is when it is a file SANGO ships and reads when no flag names another
    (a model the policy falls back to, a blueprint a scenario is built from), else None.
    The comparison with ``--policy`` and the other inputs cannot see these: their flags are
    not given then."""
    from sango_policy.models import models_dir
    from sango_sim.worlds.blueprint import shipped_blueprint

    if not target.is_file():
        return None
    shipped = (
        (models_dir(), "a shipped model"),
        (shipped_blueprint("world-1").parent, "a shipped blueprint"),
    )
    for folder, what in shipped:
        if target.parent == folder.resolve():
            return what
    return None


def output_file(
    path: str | None, flag: str, args: Any = None, written: tuple[str, ...] = ()
) -> None:
    """``path`` (if given) can be written as a file: not a directory, in a directory that
    exists, and opening it for writing works (tried: permission bits do not say it for root
    or for special file systems). An existing file is left as it is; a new one is removed
    again. With the command's ``args``, it is also none of the files the command reads
    (``--policy``, ``--config``, ...) and none of its other outputs (``written`` names flags
    of ``_INPUTS`` the command writes instead, such as demo's ``--bag``). It is never one of
    the files SANGO ships (the models, the blueprints), which commands read when no flag
    names their input. What is written in
    place (``outputs.is_special``: a FIFO, ``/dev/stdout``) is only checked for write
    permission: opening a FIFO here would end its reader's input."""
    if not path:
        return
    p = Path(path)
    if args is not None:
        for name in (*_INPUTS, *_OUTPUTS):
            other = getattr(args, name, None)
            other_flag = "--" + name
            if not isinstance(other, str) or not other or other_flag == flag:
                continue
            if _same(path, other):
                what = "reads" if name in _INPUTS and name not in written else "also writes"
                raise UsageError(f"{flag} {path}: is the file the command {what} ({other_flag})")
    if p.is_dir():
        raise UsageError(f"{flag} {path}: is a directory, give a file name")
    if is_special(p):  # a FIFO, a terminal, /dev/stdout: appended to, opened only then
        if not p.exists():
            raise UsageError(f"{flag} {path}: no such file, device or stream")
        if not os.access(p, os.W_OK):
            raise UsageError(f"{flag} {path}: cannot be written (permission denied)")
        return
    parent = p.resolve().parent
    if not parent.is_dir():
        raise UsageError(f"{flag} {path}: directory {parent} does not exist")
    target = p.resolve()  # what a write would open (a symlink's target, dangling or not)
    shipped = _shipped(target)
    if shipped:
        raise UsageError(
            f"{flag} {path}: is {shipped}, which commands read when no flag names another; "
            "write elsewhere"
        )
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
