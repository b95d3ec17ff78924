"""Ctrl-C and SIGTERM ask a node process to stop, from its first line to its last.

Python's own SIGINT handler raises KeyboardInterrupt wherever the interpreter is. In a node
that can be halfway through importing numba (a traceback, exit -2), or inside a Python call
made from C++ by pybind11 while the node spins, which cannot pass the exception on and aborts
the process (exit -6). A node's entry point therefore installs :class:`StopSignals` before
anything heavy is imported. What a signal does then depends on the phase:

- while the node's module imports, it records the stop; the entry point exits 0 once the
  import is done, without starting the node;
- while the node is built (:meth:`StopSignals.interruptible`: a world's first build can
  compile kernels for tens of seconds), it raises KeyboardInterrupt at once, and the node
  stops with exit 0;
- while the node spins, rclpy's own handlers, which ``rclpy.init`` installs and which call
  the handlers found before them, shut the context down and the spin returns; the signal
  only records the stop.

A second signal (SIGINT or SIGTERM) raises KeyboardInterrupt, for a node that does not stop.
This module imports only the standard library, so installing it costs next to nothing.
"""

from __future__ import annotations

import contextlib
import importlib
import signal
from collections.abc import Iterator, Sequence
from types import FrameType


class StopSignals:
    """Records SIGINT and SIGTERM; raises KeyboardInterrupt only for a second one or within
    :meth:`interruptible` (see the module docstring)."""

    def __init__(self) -> None:
        self.received: list[int] = []
        self._raise = False  # within interruptible()

    def install(self) -> StopSignals:
        """Handle SIGINT and SIGTERM from now on (the main thread only, as Python requires)."""
        signal.signal(signal.SIGINT, self._on_signal)
        signal.signal(signal.SIGTERM, self._on_signal)
        return self

    def _on_signal(self, signum: int, frame: FrameType | None) -> None:
        again = bool(self.received)
        self.received.append(signum)
        if again or self._raise:
            raise KeyboardInterrupt  # asked twice, or in a phase a stop may interrupt

    @contextlib.contextmanager
    def interruptible(self) -> Iterator[None]:
        """Within it a stop raises KeyboardInterrupt at once (one asked for already, too)."""
        self._raise = True
        try:
            if self.received:
                raise KeyboardInterrupt
            yield
        finally:
            self._raise = False

    def __bool__(self) -> bool:
        """Whether a stop was asked for."""
        return bool(self.received)


def launch(module: str, factory: str, name: str, args: Sequence[str] | None = None) -> int:
    """A node's console-script entry: install :class:`StopSignals`, import ``module`` (the
    node's, with its heavy imports), and run its ``factory`` with
    :func:`~sango_msgs_py.runtime.run_node`. A stop asked for during the import exits 0
    without starting the node; a second Ctrl-C then exits 130 without a traceback."""
    stop = StopSignals().install()
    try:
        node_module = importlib.import_module(module)
        if stop:
            return 0
        from sango_msgs_py.runtime import run_node

        return run_node(getattr(node_module, factory), name, args, stop=stop)
    except KeyboardInterrupt:
        return 130  # 128 + SIGINT, as a shell reports a process Ctrl-C ended
