"""What the simulator keeps between episodes and builds lazily changes no episode: kept flow
fields and static scans, noisy fields built on first need, and the flow-field kernel's exact
result (distances and tie-breaking)."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from numpy.typing import NDArray

from sango_sim import kernels
from sango_sim.pedestrians import ASTAR
from sango_sim.pedestrians import crowd as crowd_module
from sango_sim.planning import plan_grid
from sango_sim.planning.flow import _OFFS, _STEP, FlowField
from sango_sim.scenarios import get_scenario
from sango_sim.simulator import Simulator

MOVES = np.random.default_rng(0).integers(0, 9, 120)


def _episode(sim: Simulator, seed: int) -> list[NDArray[Any]]:
    """Everything an episode produces, step by step, for a fixed seed and fixed moves."""
    sim.reset(seed)
    out: list[NDArray[Any]] = [
        sim.agent_xy,
        sim.goal_xy,
        sim.crowd.pos,
        sim.last_scan,
        sim.last_static_scan,
    ]
    for a in MOVES:
        info = sim.step(int(a))
        out += [sim.agent_xy, sim.crowd.pos, sim.crowd.vel, sim.last_scan]
        out += [sim.last_static_scan, np.array([info.geo_dist_to_goal_m]), sim.waypoint()]
    out.append(sim.rng.integers(2**62, size=4))  # where the random stream is
    return [np.array(x) for x in out]


def _counted(fn: Callable[..., Any], calls: list[str]) -> Callable[..., Any]:
    """``fn``, recording each call in ``calls``."""

    def counted(*args: Any) -> Any:
        calls.append(fn.__name__)
        return fn(*args)

    return counted


def test_warm_caches_give_the_cold_episode(monkeypatch: pytest.MonkeyPatch) -> None:
    """An episode replayed on a simulator whose caches hold all its unit-cost fields and
    static scans is the episode a fresh simulator (empty caches) runs, array for array."""
    cfg = get_scenario("env-1").config
    warm = Simulator(cfg, seed=0)
    _episode(warm, 7)
    built: list[str] = []
    for module, name in ((plan_grid, "FlowField"), (kernels, "grid_ranges")):
        monkeypatch.setattr(module, name, _counted(getattr(module, name), built))
    replay = _episode(warm, 7)
    assert built == []  # every one was kept
    monkeypatch.undo()
    cold = _episode(Simulator(cfg, seed=0), 7)
    assert len(replay) == len(cold)
    for a, b in zip(replay, cold, strict=True):
        np.testing.assert_array_equal(a, b)


def test_static_scans_are_the_kernels_and_cannot_be_corrupted() -> None:
    sim = Simulator(get_scenario("env-1").config, seed=3)
    lidar, o = sim.lidar, sim.agent_xy.copy()
    args = (lidar.dirs, lidar.radii, lidar._occ, lidar._clear, lidar._res, lidar.cfg.range_m)
    direct = kernels.grid_ranges(float(o[0]), float(o[1]), *args)
    first = lidar.grid_ranges(o)
    np.testing.assert_array_equal(first, direct)
    first[:] = -1.0  # a caller writing into its ranges
    sim.last_static_scan[:] = -1.0
    np.testing.assert_array_equal(lidar.grid_ranges(o), direct)
    full, static = lidar.scan_both(o, sim.crowd.pos, sim.crowd.radius_m)
    np.testing.assert_array_equal(static, direct)
    assert static.flags.writeable and not np.shares_memory(full, static)


def test_every_flow_row_the_people_read_is_built(monkeypatch: pytest.MonkeyPatch) -> None:
    """Before each call of the compiled crowd step (whose preferred velocities read them),
    the row every walking person reads holds its field: the unit-cost one, or for noisy A*
    the field of the costs drawn at reset. dest_k changes only between those calls (the
    arrivals' new destinations, drawn in Python, which builds a noisy field when a noisy-A*
    person first heads there)."""
    sim = Simulator(get_scenario("env-2").config, seed=1)
    crowd = sim.crowd
    plan = crowd.plan
    clean = {
        k: FlowField(plan.free, cell, None).next_flat for k, cell in enumerate(crowd._dest_cells)
    }
    noisy: dict[int, np.ndarray] = {}
    original = crowd_module.crowd_step
    checked = 0

    def check(*args: Any) -> Any:
        nonlocal checked
        for i in np.nonzero(~crowd.standing)[0]:
            k = int(crowd.dest_k[i])
            if crowd.model[i] == ASTAR:
                if k not in noisy:
                    noisy[k] = FlowField(
                        plan.free, crowd._dest_cells[k], crowd._noise[k]
                    ).next_flat
                np.testing.assert_array_equal(crowd._next_all[2 * k + 1], noisy[k])
            else:
                np.testing.assert_array_equal(crowd._next_all[2 * k], clean[k])
            checked += 1
        return original(*args)

    monkeypatch.setattr(crowd_module, "crowd_step", check)
    arrivals = crowd.arrivals
    for _ in range(150):
        sim.step(8)
    assert crowd.arrivals > arrivals and checked > 0  # destinations changed on the way


@pytest.mark.parametrize("seed", range(6))
def test_flow_field_is_the_exact_fixpoint_with_first_move_ties(seed: int) -> None:
    """Exactly (no tolerance): each reachable cell's distance is the least of dist + weight
    over its moves, and its next cell the first move in _OFFS order reaching that least; on
    half-integer costs many moves tie. What any order of settling cells must give."""
    rng = np.random.default_rng(seed)
    rows, cols = 23, 31
    free = rng.random((rows, cols)) > 0.2
    cost = 1.0 + rng.integers(0, 3, (rows, cols)) / 2 if seed % 2 else np.ones((rows, cols))
    dest = (int(rng.integers(rows)), int(rng.integers(cols)))
    free[dest] = True
    f = FlowField(free, dest, cost)
    assert f.reachable.sum() > rows * cols // 2
    for r, c in zip(*np.nonzero(f.reachable), strict=True):
        if (r, c) == dest:
            assert f.next_flat[r * cols + c] == r * cols + c
            continue
        best, arg = math.inf, -1
        for (dr, dc), step in zip(_OFFS, _STEP, strict=True):
            nr, nc = r + dr, c + dc
            if not (0 <= nr < rows and 0 <= nc < cols and free[nr, nc]):
                continue
            if dr and dc and not (free[r + dr, c] and free[r, c + dc]):
                continue
            via = f.dist[nr, nc] + step * 0.5 * (cost[r, c] + cost[nr, nc])
            if via < best:
                best, arg = via, nr * cols + nc
        assert f.dist[r, c] == best and f.next_flat[r * cols + c] == arg
    unreachable = np.flatnonzero(~f.reachable)
    np.testing.assert_array_equal(f.next_flat[unreachable], unreachable)
