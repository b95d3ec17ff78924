"""Ctrl-C and SIGTERM ask a node process to stop, from its first line to its last.

Python's own SIGINT handler raises KeyboardInterrupt wherever the interpreter is. In a node
that can be halfway through importing numba or torch (a traceback, exit -2), or inside a
Python call made from C++ by pybind11, which cannot pass the exception on and aborts the
process (exit -6). A node's entry point therefore installs :class:`StopSignals` before
anything heavy is imported. A signal then only records that a stop was asked for:

- before ``rclpy.init``, the entry point sees it once the node's module is imported and
  exits 0 without starting the node;
- after it, rclpy's own handlers, which ``rclpy.init`` installs and which call the handlers
  found before them, shut the context down, and the node's spin returns.

A second Ctrl-C raises KeyboardInterrupt as Python's handler would, for a node that does not
stop. This module imports only the standard library, so installing it costs next to nothing.
"""

from __future__ import annotations

import importlib
import signal
from collections.abc import Sequence
from types import FrameType


class StopSignals:
    """Records SIGINT and SIGTERM instead of raising; see the module docstring."""

    def __init__(self) -> None:
        self.received: list[int] = []

    def install(self) -> StopSignals:
        """Handle SIGINT and SIGTERM from now on (the main thread only, as Python requires)."""
        signal.signal(signal.SIGINT, self._on_signal)
        signal.signal(signal.SIGTERM, self._on_signal)
        return self

    def _on_signal(self, signum: int, frame: FrameType | None) -> None:
        if self.received and signum == signal.SIGINT:
            raise KeyboardInterrupt  # asked twice: the forceful stop Python's handler gives
        self.received.append(signum)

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
