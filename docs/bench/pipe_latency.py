"""Pipe round trip between two processes, blocking vs polling (why vec_env.py polls).

Usage: .venv/bin/python docs/bench/pipe_latency.py
Prints the round-trip overhead in microseconds for a helper that does 0, 0.5 and 2 ms of
work per message, once with blocking ``recv`` on both sides and once with the polling
``_recv`` that ``sango_policy.vec_env`` uses.
"""

from __future__ import annotations

import multiprocessing as mp
import time
from typing import Any

from sango_policy.vec_env import _recv


def _busy(seconds: float) -> None:
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        pass


def _echo(conn: Any, polled: bool) -> None:
    while True:
        x = _recv(conn) if polled else conn.recv()
        if x is None:
            return
        _busy(x)
        conn.send(x)


def main() -> None:
    ctx = mp.get_context("fork")
    for polled in (False, True):
        mine, theirs = ctx.Pipe()
        p = ctx.Process(target=_echo, args=(theirs, polled), daemon=True)
        p.start()
        for work in (0.0, 0.0005, 0.002):
            n = 500
            t0 = time.perf_counter()
            for _ in range(n):
                mine.send(work)
                _recv(mine) if polled else mine.recv()
            overhead = (time.perf_counter() - t0) / n - work
            kind = "polled" if polled else "blocking"
            print(f"{kind:8s} helper work {work * 1e3:.1f} ms: round trip {overhead * 1e6:.0f} us")
        mine.send(None)
        p.join()


if __name__ == "__main__":
    main()
