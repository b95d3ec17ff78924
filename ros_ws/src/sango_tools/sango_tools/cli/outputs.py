"""Writing the files a command's output flags name (``--json``, ``--trajectories``, ...).

:func:`replacing` writes a new file beside the one it is for and puts it in place only when
the writing block ends without an error: a run that fails or is stopped leaves an existing
file as it was, and no partial one. A symlink is followed (its target is replaced, with its
permission bits kept; a new file gets the umask's). What cannot be replaced is appended to
instead: a path that exists and is not a regular file (a FIFO, a terminal), and any path
under ``/dev`` or ``/proc`` (``/dev/stdout`` is the shell's redirection target, a file that
``>> log`` means to append to). :func:`write_text` is the same for a text known at once.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TextIO

_STREAMS = ("/dev/", "/proc/")
"""Paths that name a process's streams or devices, never a file to replace."""


def is_special(path: str | Path) -> bool:
    """Whether ``path`` is written in place (appended to), never replaced: it exists and is
    not a regular file, or it lies under ``/dev`` or ``/proc``. The checks do not open such a
    path (a FIFO's reader would see an end of file)."""
    p = Path(path)
    return str(p.absolute()).startswith(_STREAMS) or (p.exists() and not p.is_file())


def _umask() -> int:
    """The process's umask, read without changing it where Linux shows it (``Umask:`` in
    ``/proc/self/status``): setting it to read it back would leave it 0 for a moment, and a
    file another thread creates meanwhile (a bag recorder's, a log) would get mode 0666."""
    try:
        with open("/proc/self/status", encoding="ascii", errors="replace") as status:
            for line in status:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    mask = os.umask(0)  # no /proc: the only portable way, briefly 0
    os.umask(mask)
    return mask


@contextmanager
def replacing(path: str | Path) -> Iterator[TextIO]:
    """A text stream for the new content of ``path``, put in place when the block ends
    without an exception (see the module's docstring)."""
    if is_special(path):
        with open(path, "a") as direct:
            yield direct
        return
    target = Path(path).resolve()  # a symlink's target, dangling or not
    fd, name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".partial", dir=target.parent)
    partial = Path(name)
    try:
        with os.fdopen(fd, "w") as f:
            yield f
        if target.exists():
            shutil.copymode(target, partial)
        else:  # mkstemp made it 0600: a new file gets what open() would have given it
            partial.chmod(0o666 & ~_umask())
        partial.replace(target)
    finally:
        partial.unlink(missing_ok=True)


def write_text(path: str | Path, text: str) -> None:
    """``text`` as the content of ``path``, as :func:`replacing` writes it."""
    with replacing(path) as f:
        f.write(text)
