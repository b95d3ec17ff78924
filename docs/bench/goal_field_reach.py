"""How much of the robot's goal field an episode needs before its first step.

Usage: .venv/bin/python docs/bench/goal_field_reach.py [STARTS]   (default 40)

Per scenario of the training mix: STARTS episode starts (SangoWorld.begin, seeds 1000 on),
and for each the share of the corridor's reachable cells whose geodesic distance to the goal
is at most the start's plus 4 m: what a Dijkstra stopped once the start and a few steps
around it are settled would still have to settle. Prints the grid, the corridor's cells and
the median share and start distance.
"""

from __future__ import annotations

import sys

import numpy as np

from sango_policy.env import scenario_config_with
from sango_policy.world import SangoWorld, WorldConfig


def main() -> int:
    starts = int(sys.argv[1]) if len(sys.argv) > 1 else 40
    for name in ("env-1", "env-2", "env-3"):
        world = SangoWorld(scenario_config_with(name, None), WorldConfig(grouping=True), seed=0)
        share, start_m = [], []
        for s in range(starts):
            world.begin(1000 + s)
            sim = world.sim
            dist = sim.goal_path.field.dist
            res = sim.grid.resolution_m
            d0 = sim.goal_path.geodesic_m(sim.agent_xy) / res
            finite = np.isfinite(dist)
            share.append(float((dist[finite] <= d0 + 4.0 / res).sum() / finite.sum()))
            start_m.append(d0 * res)
        print(
            f"{name}: grid {sim.grid.cells.shape}, corridor {int(finite.sum())} cells; "
            f"settled to the start + 4 m: median {np.median(share):.2f} of them; "
            f"start {np.median(start_m):.1f} m from the goal (median)"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
