"""The clairvoyant planner: its premise (people ignore the robot), its plans replayed through
the real metrics, and its bound against real agents."""

import dataclasses

import numpy as np
import pytest

from sango_policy.agents.baselines import WaypointAgent
from sango_policy.agents.greedy import GreedyAgent
from sango_policy.agents.predictive import PredictiveAgent
from sango_policy.analysis.clairvoyant import plan, replay
from sango_policy.episode import run_episode
from sango_policy.errors import PolicyError
from sango_policy.pretrain import collect_demos
from sango_policy.world import SangoWorld, WorldConfig
from sango_sim.scenarios import get_scenario
from sango_sim.simulator import Simulator


def _cfg(name: str = "env-2"):
    return get_scenario(name).config


def test_people_move_the_same_whatever_the_robot_does() -> None:
    """The premise of the planner: with the default (invisible robot) people."""
    a, b = Simulator(_cfg(), seed=4), Simulator(_cfg(), seed=4)
    a.reset(4)
    b.reset(4)
    moves = np.random.default_rng(0).integers(0, 9, 60)
    for m in moves.tolist():
        a.step(8)
        b.step(m)
        np.testing.assert_array_equal(a.crowd.pos, b.crowd.pos)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_plan_replays_to_the_goal_with_the_planned_discomfort(seed) -> None:
    cfg = _cfg()
    p = plan(cfg, seed)
    stats = replay(cfg, p)
    assert stats.outcome == "goal" and stats.steps == p.steps == len(p.actions)
    assert stats.discomfort_people == pytest.approx(p.cost, abs=1e-9)


def test_the_bound_is_below_every_successful_baseline_episode() -> None:
    cfg = _cfg("env-1")
    checked = 0
    for seed in range(6):
        bound = plan(cfg, seed).cost
        for agent in (WaypointAgent(), GreedyAgent()):
            world = SangoWorld(cfg, WorldConfig(grouping=False), seed=seed)
            res = run_episode(world, agent, seed=seed)
            if res.outcome == "goal":
                assert bound <= res.stats.discomfort_people + 1e-9
                checked += 1
    assert checked >= 4


def test_a_deadline_can_only_raise_the_cost_and_step_cost_shortens_paths() -> None:
    cfg = _cfg()
    free = plan(cfg, 1)
    tight = plan(cfg, 1, deadline=free.steps - 1)
    assert not tight.actions or tight.cost >= free.cost
    hurried = plan(cfg, 1, step_cost=2.0)
    assert hurried.steps <= free.steps


def test_group_aware_plans_keep_out_of_group_zones() -> None:
    cfg = _cfg("env-3")
    people_only = [replay(cfg, plan(cfg, s)) for s in range(4)]
    with_groups = [replay(cfg, plan(cfg, s, groups=True)) for s in range(4)]
    g0 = sum(e.discomfort - e.discomfort_people for e in people_only)
    g1 = sum(e.discomfort - e.discomfort_people for e in with_groups)
    assert all(e.outcome == "goal" for e in with_groups)
    assert g1 < g0


def test_people_who_react_are_refused() -> None:
    cfg = _cfg()
    cfg = dataclasses.replace(cfg, people=dataclasses.replace(cfg.people, react_to_robot=True))
    with pytest.raises(PolicyError, match="react_to_robot"):
        plan(cfg, 0)


def test_clairvoyant_demonstrations_are_goal_reaching_king_moves() -> None:
    obs, act = collect_demos(("env-2",), True, 120, 0, demonstrator="clairvoyant")
    assert len(act) == 120 and set(act.tolist()) <= set(range(9))
    assert {"agent", "groups"} <= set(obs) and len(obs["agent"]) == 120


def _run_predictive(cfg, seed, groups):
    world = SangoWorld(cfg, WorldConfig(grouping=True), seed=seed)
    return run_episode(world, PredictiveAgent(groups=groups), seed=seed)


def test_predictive_planner_reaches_the_goal_and_group_awareness_keeps_out_of_groups() -> None:
    cfg = _cfg("env-2")
    plain = [_run_predictive(cfg, s, False) for s in range(5)]
    aware = [_run_predictive(cfg, s, True) for s in range(5)]
    assert sum(r.outcome == "goal" for r in plain + aware) >= 9
    zone = [
        sum(r.stats.discomfort - r.stats.discomfort_people for r in rs) for rs in (plain, aware)
    ]
    assert zone[1] < zone[0]
    again = _run_predictive(cfg, 2, True)
    assert again.stats.discomfort == aware[2].stats.discomfort  # deterministic


def test_predictive_demonstrations() -> None:
    obs, act = collect_demos(("env-1",), False, 60, 0, demonstrator="predictive")
    assert len(act) == 60 and set(act.tolist()) <= set(range(9)) and "groups" not in obs


def test_planner_parameters_are_checked() -> None:
    with pytest.raises(PolicyError, match="deadline"):
        plan(_cfg(), 0, deadline=0)
    with pytest.raises(PolicyError, match="step_cost"):
        PredictiveAgent(step_cost=0.0)
    with pytest.raises(PolicyError, match="horizon"):
        PredictiveAgent(horizon=0)
