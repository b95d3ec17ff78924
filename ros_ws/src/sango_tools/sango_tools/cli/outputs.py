"""Writing the files a command's output flags name (``--json``, ``--trajectories``, ...).

:func:`replacing` writes a new file beside the one it is for and puts it in place only when
the writing block ends without an error: a run that fails or is stopped leaves an existing
file as it was, and no partial one. A symlink is followed (its target is replaced, with its
permission bits kept); what exists and is not a regular file (a FIFO, a terminal,
``/dev/stdout``) is written directly, since it cannot be replaced. :func:`write_text` is
the same for a text known at once.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TextIO


def is_special(path: str | Path) -> bool:
    """Whether ``path`` exists (following symlinks) and is not a regular file: written
    directly, never replaced (and not opened by the checks, a FIFO's reader would see an
    end of file)."""
    p = Path(path)
    return p.exists() and not p.is_file()


@contextmanager
def replacing(path: str | Path) -> Iterator[TextIO]:
    """A text stream for the new content of ``path``, put in place when the block ends
    without an exception (see the module's docstring)."""
    if is_special(path):
        with open(path, "w") as direct:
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
        partial.replace(target)
    finally:
        partial.unlink(missing_ok=True)


def write_text(path: str | Path, text: str) -> None:
    """``text`` as the content of ``path``, as :func:`replacing` writes it."""
    with replacing(path) as f:
        f.write(text)
