"""``python -m sango_tools.warmup``: compile every numba kernel of the core libraries at once.

The kernels of sango_sim, sango_grouping and sango_policy are compiled on their first call
and cached on disk (``__pycache__`` beside their sources, or ``$NUMBA_CACHE_DIR``), so the
first start after an install spends tens of seconds compiling before a node does anything.
This runs a few steps of every scenario through :class:`sango_policy.world.SangoWorld` (the
simulator, the group tracker, the observation with every optional entry, the metrics), which
calls each kernel with the argument types a run passes, and leaves the cache warm for every
later process: the nodes, ``sango eval``, training. It lives here, at the top of the package
graph, because it needs all three libraries (``python -m sango_sim.warmup`` covers only the
simulator's kernels).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Iterable, Sequence

from sango_sim.warmup import STEPS, timed_warmup

KERNEL_MODULES = (
    "sango_sim.kernels",
    "sango_sim.pedestrians.rvo2",
    "sango_sim.pedestrians.crowd_step",
    "sango_grouping.kernels",
    "sango_grouping.dbscan",
    "sango_policy.metrics",
    "sango_policy.observation",
    "sango_policy.lattice_search",
)
"""The modules holding cached kernels (tests/sim/test_sim_warmup.py checks the list)."""


def warm_up(names: Iterable[str] | None = None, steps: int = STEPS, seed: int = 0) -> None:
    """Step every scenario (or ``names``) ``steps`` times with grouping and all observation
    entries on, observing each step, and summarise the episode's metrics."""
    from sango_policy.metrics import summarise
    from sango_policy.observation import ObservationConfig
    from sango_policy.world import SangoWorld, WorldConfig
    from sango_sim.actions import N_ACTIONS
    from sango_sim.scenarios import SCENARIOS, get_scenario

    cfg = WorldConfig(grouping=True, observation=ObservationConfig(move_features=True))
    for name in names if names is not None else SCENARIOS:
        world = SangoWorld(get_scenario(name).config, cfg, seed=seed)
        world.observe()
        for k in range(steps):
            world.step(k % N_ACTIONS)
            world.observe()
        summarise([world.stats])
    # The tracker calls the fused per-step kernels; DBSCAN and the cluster geometry on their
    # own serve the predictive planner and the grouping API.
    import numpy as np

    from sango_grouping.dbscan import dbscan
    from sango_grouping.groups import groups_from_labels

    pts = np.array([[0.0, 0.0], [1.0, 0.0], [0.5, 0.5]])
    labels, core = dbscan(pts, 1.5, 3)
    groups_from_labels(pts, labels, core, np.arange(len(pts)), 0.0)
    # The warm start's demonstrator (its move check is a kernel of its own).
    from sango_policy.agents.baselines import WaypointAgent

    world = SangoWorld(get_scenario("env-1").config, cfg, seed=seed)
    WaypointAgent().act(world)
    # The predictive planner (the shipped models' demonstrator): its compiled search, window,
    # nearest node and the probe of numpy's dot rounding, with and without group zones.
    from sango_policy.agents.predictive import PredictiveAgent

    for groups in (True, False):
        agent = PredictiveAgent(groups=groups)
        agent.reset(world.sim)
        world.step(agent.act(world))


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m sango_tools.warmup",
        description="Compile (or load from the cache) every numba kernel of sango_sim, "
        "sango_grouping and sango_policy, so the first node start or run does not.",
    )
    parser.add_argument("--steps", type=int, default=STEPS, help="steps per scenario")
    args = parser.parse_args(argv)
    timed_warmup("the numba kernels", lambda n: warm_up(steps=n), args.steps)
    return 0


if __name__ == "__main__":
    sys.exit(main())
