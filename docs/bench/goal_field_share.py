"""How much of the robot's goal field an episode needs: the share of the field's reachable
cells no farther from the goal than the start (plus the waypoint's 12-cell look-ahead).

Usage: .venv/bin/python docs/bench/goal_field_share.py
A Dijkstra stopped once the start is settled would settle about this share of the cells (and
would have to resume whenever the robot went farther out). Medians and means over 100 episode
starts per scenario; and the number of cells an episode's start and goal are drawn from
(a cache of goal fields kept per goal would rarely hit among that many).
"""

import numpy as np

from sango_sim.scenarios import get_scenario
from sango_sim.simulator import Simulator

for s in ("env-1", "env-2", "env-3"):
    sim = Simulator(get_scenario(s).config, seed=0)
    fr = []
    for seed in range(100):
        sim.reset(seed)
        d = sim.goal_path.field.dist
        fin = np.isfinite(d)
        D = sim.goal_path.geodesic_m(sim.agent_xy) / sim.grid.resolution_m
        fr.append((d[fin] <= D + 12).sum() / fin.sum())
    print(
        s,
        "candidate starts and goals",
        len(sim._world.centers),
        "median frac",
        round(float(np.median(fr)), 3),
        "mean",
        round(float(np.mean(fr)), 3),
    )
