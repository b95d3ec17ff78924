"""The baselines' move check looks cells up in scalar arithmetic; it must pick the cells the
array expression ``agent_xy + move * k * res`` picks, near walls and the grid's edge too."""

import numpy as np

from sango_policy.agents.baselines import _safe
from sango_sim.actions import KING_MOVES
from sango_sim.scenarios import scenario_config
from sango_sim.simulator import Simulator
from sango_sim.worlds.grid import FREE


def _safe_on_arrays(sim, action, margin_m):
    res, step = sim.grid.resolution_m, sim.config.agent.step_cells
    d = KING_MOVES[action]
    for k in range(1, step + 1):
        if int(sim.grid.kind_at(sim.agent_xy + d * k * res)[0]) != FREE:
            return False
    p = sim.agent_xy + d * step * res
    gap = np.hypot(*(sim.crowd.pos - p).T) - sim.config.agent.radius_m - sim.crowd.radius_m
    return bool(len(gap) == 0 or gap.min() > margin_m)


def test_scalar_move_check_matches_the_array_one():
    rng = np.random.default_rng(0)
    checked = blocked = 0
    for name in ("env-1", "cog-complex"):
        sim = Simulator(scenario_config(name), seed=1)
        sim.reset(seed=2)
        w, h = sim.grid.width_m, sim.grid.height_m
        # Uniform points, points on cell edges (where rounding would show) and points just
        # inside and outside the grid.
        res = sim.grid.resolution_m
        edges = rng.integers(0, 40, size=(200, 2)) * res
        pts = np.concatenate(
            [
                rng.uniform([-0.5, -0.5], [w + 0.5, h + 0.5], size=(400, 2)),
                edges,
                np.array([[w - 1e-9, h / 2], [1e-12, h / 2], [w / 2, h - res / 2]]),
            ]
        )
        for xy in pts:
            sim.agent_xy = np.asarray(xy, dtype=float)
            for a in range(len(KING_MOVES)):
                got, want = _safe(sim, a, 0.15), _safe_on_arrays(sim, a, 0.15)
                assert got == want, (name, xy, a)
                checked += 1
                blocked += not want
    assert 0 < blocked < checked  # both outcomes were exercised
