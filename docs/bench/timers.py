"""Wall-time accounts for the bench scripts beside this file (they import it as ``timers``).

``Timers.wrap(owner, name, label)`` replaces ``owner.name`` (a method or a module's function)
by a wrapper that adds each call's time to ``spent[label]``. By default a call timed inside
another timed call counts for its own label only: the outer label gets its time without the
inner one, so the labels add up to the time spent in all of them (the learner's wait for a
helper minus the work it does meanwhile, for instance); ``Timers(inclusive=True)`` counts
it in both (a breakdown whose rows nest). Wrap before the objects that use a method are
built when they look it up once (bound methods kept aside).
"""

from __future__ import annotations

import time
from collections import defaultdict
from typing import Any


class Timers:
    def __init__(self, inclusive: bool = False) -> None:
        self.spent: dict[str, float] = defaultdict(float)
        self.inclusive = inclusive
        self._inner: list[float] = []  # per timed call in progress: its timed calls' time

    def clear(self) -> None:
        self.spent.clear()

    def wrap(self, owner: Any, name: str, label: str) -> None:
        f = getattr(owner, name)
        spent, inner, inclusive = self.spent, self._inner, self.inclusive

        def wrapper(*a: Any, **k: Any) -> Any:
            inner.append(0.0)
            t0 = time.perf_counter()
            try:
                return f(*a, **k)
            finally:
                took = time.perf_counter() - t0
                nested = inner.pop()
                spent[label] += took if inclusive else took - nested
                if inner:
                    inner[-1] += took

        setattr(owner, name, wrapper)
