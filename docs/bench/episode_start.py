"""What an episode start costs on the training mix, and what moving a started one would cost.

Usage: .venv/bin/python docs/bench/episode_start.py [STARTS]
(output: docs/bench/episode-start.txt)

Per scenario of the mix (env-1, env-2, env-3): STARTS episode starts (SangoWorld.begin with
new seeds) on a world sharing the scenario's static world, with timers around the robot's
goal field (GoalPath), the crowd (Crowd, and within it its placement and noisy-A* fields),
all as ratios to one env step of the same world (random king moves, measured in the same
run). Then a started world pickled with its static world left out (linked on arrival to the
receiving side's own) and unpickled: its size, both times as ratios to the start, and a
check that the unpickled world steps exactly as one started directly.
"""

from __future__ import annotations

import dataclasses
import io
import pickle
import sys
import time
from typing import Any

import numpy as np
from timers import Timers

from sango_policy.env import scenario_config_with
from sango_policy.world import SangoWorld, WorldConfig
from sango_sim.pedestrians.crowd import Crowd
from sango_sim.planning.goal_path import GoalPath

PARTS = [
    ("robot's goal field (GoalPath)", GoalPath, "__init__"),
    ("crowd (Crowd)", Crowd, "__init__"),
    ("  placement", Crowd, "_place"),
    ("  destinations' fields", Crowd, "_build_fields"),
    ("  noisy-A* fields", Crowd, "_need_noisy"),
]


def _static_tokens(first: SangoWorld) -> tuple[dict[int, str], dict[str, Any]]:
    st = first.sim._world
    objs: dict[str, Any] = {f.name: getattr(st, f.name) for f in dataclasses.fields(st)}
    objs["world"], objs["cells"] = st, first.sim._static_cells
    return {id(v): k for k, v in objs.items()}, objs


class _Out(pickle.Pickler):
    """Pickles a world with its static world's parts as tokens."""

    def __init__(self, f: Any, ids: dict[int, str]) -> None:
        super().__init__(f, protocol=pickle.HIGHEST_PROTOCOL)
        self.ids = ids

    def persistent_id(self, obj: Any) -> str | None:
        return self.ids.get(id(obj))


class _In(pickle.Unpickler):
    """Unpickles one, the tokens linked to this side's static world."""

    def __init__(self, f: Any, objs: dict[str, Any]) -> None:
        super().__init__(f)
        self.objs = objs

    def persistent_load(self, pid: str) -> Any:
        return self.objs[pid]


def main() -> int:
    starts = int(sys.argv[1]) if len(sys.argv) > 1 else 200
    timers = Timers(inclusive=True)  # the rows nest
    for label, owner, name in PARTS:
        timers.wrap(owner, name, label)
    wcfg = WorldConfig(grouping=True)
    rng = np.random.default_rng(0)
    print(f"{starts} episode starts per scenario; times as multiples of one env step")
    for scenario in ("env-1", "env-2", "env-3"):
        cfg = scenario_config_with(scenario, None)
        first = SangoWorld(cfg, wcfg, seed=0)
        w = SangoWorld(cfg, wcfg, seed=0, static_of=first)
        w.begin(1)
        t0, steps = time.perf_counter(), 0
        while steps < 2000:
            info, _ = w.step(int(rng.integers(9)))
            steps += 1
            if info.reached_goal or info.timeout:
                w.begin(int(rng.integers(2**31 - 1)))  # not timed apart: rare against steps
        step_s = (time.perf_counter() - t0) / steps
        timers.clear()
        t0 = time.perf_counter()
        for k in range(starts):
            w.begin(1000 + k)
        start_s = (time.perf_counter() - t0) / starts
        print(f"{scenario}: a start is {start_s / step_s:.1f} env steps")
        for label, *_ in PARTS:
            print(f"  {label:32s} {timers.spent[label] / starts / step_s:5.1f}")

        ids, objs = _static_tokens(first)
        t0 = time.perf_counter()
        for _ in range(20):
            buf = io.BytesIO()
            _Out(buf, ids).dump(w)
        dump_s = (time.perf_counter() - t0) / 20
        data = buf.getvalue()
        t0 = time.perf_counter()
        for _ in range(20):
            moved = _In(io.BytesIO(data), objs).load()
        load_s = (time.perf_counter() - t0) / 20
        twin = SangoWorld(cfg, wcfg, seed=0, static_of=first)
        twin.begin(1000 + starts - 1)  # the episode w holds
        same = True
        for t in range(60):
            a = moved.step(t % 9)[0]
            twin.step(t % 9)
            same &= moved.sim.agent_xy.tobytes() == twin.sim.agent_xy.tobytes()
            same &= moved.sim.crowd.pos.tobytes() == twin.sim.crowd.pos.tobytes()
            if a.reached_goal or a.timeout:
                break
        print(
            f"  moved started: {len(data) / 1e6:.2f} MB; pickling {dump_s / start_s:.2f} of a "
            f"start, unpickling {load_s / start_s:.2f}; steps the same: {same}"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
