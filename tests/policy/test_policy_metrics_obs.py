"""Metric helpers and the observation builder on hand-made states."""

import numpy as np
import pytest

from sango_policy.metrics import TTC_CAP_S, EpisodeStats, summarise, time_to_collision
from sango_policy.observation import (
    GroupView,
    ObservationConfig,
    ObservationInput,
    build_observation,
    observation_space,
)


def test_time_to_collision_head_on_and_parallel() -> None:
    # person 5 m ahead closing at 1 m/s, contact at 0.6 m -> 4.4 s
    assert time_to_collision(np.array([[5.0, 0.0]]), np.array([[-1.0, 0.0]]), 0.6) == (
        pytest.approx(4.4)
    )
    assert time_to_collision(np.array([[5.0, 0.0]]), np.array([[0.0, 1.0]]), 0.6) == TTC_CAP_S
    assert time_to_collision(np.array([[0.5, 0.0]]), np.zeros((1, 2)), 0.6) == 0.0
    assert time_to_collision(np.zeros((0, 2)), np.zeros((0, 2)), 0.6) == TTC_CAP_S


def test_discomfort_counts_depth_and_crossings() -> None:
    e = EpisodeStats(dt_s=0.5)
    kw = dict(reward=-1.0, collision="none", moved_m=0.5, gap=np.array([0.0]),
              rel_pos=np.array([[0.6, 0.0]]), rel_vel=np.zeros((1, 2)), contact_m=0.6)  # fmt: skip
    e.add(centre_dist=np.array([0.6]), group_dist={}, **kw)
    assert e.discomfort == pytest.approx((1 - 0.6 / 1.2) + 1)  # depth + one crossing
    e.add(centre_dist=np.array([0.6]), group_dist={}, **kw)  # still inside: no new crossing
    assert e.discomfort == pytest.approx(2 * (1 - 0.6 / 1.2) + 1)
    e.add(centre_dist=np.array([5.0]), group_dist={3: 0.0}, **kw)  # inside a group's space
    assert e.group_intrusion == 1
    assert e.discomfort == pytest.approx(2 * 0.5 + 1 + 2 * 1.0 + 2)
    e.outcome = "goal"
    m = summarise([e])
    assert m["success_pct"] == 100.0 and m["personal_space_time_s"] == pytest.approx(1.0)


def _inp(**kw) -> ObservationInput:
    base = dict(agent_xy=np.array([5.0, 5.0]), goal_xy=np.array([9.0, 8.0]),
                waypoint_xy=np.array([6.0, 5.0]), world_size_m=(10.0, 10.0),
                scan=np.full(360, 8.0), static_scan=np.full(360, 8.0), scan_angle_min=0.0,
                people_xy=np.zeros((0, 2)), people_vel=np.zeros((0, 2)), groups=[])  # fmt: skip
    base.update(kw)
    return ObservationInput(**base)


def test_observation_fits_space_and_encodes_people_and_groups() -> None:
    cfg = ObservationConfig()
    scan = np.full(360, 8.0)
    scan[90] = 2.0
    people = np.array([[7.0, 5.0], [5.0, 6.0], [20.0, 20.0]])
    groups = [GroupView((5.0, 8.0), 0.8, 3, 2.5)]
    obs = build_observation(
        _inp(scan=scan, static_scan=scan, people_xy=people, people_vel=np.ones((3, 2)),
             groups=groups), cfg, True,
    )  # fmt: skip
    assert observation_space(cfg, True).contains(obs)
    ppl = obs["people"].reshape(-1, 6)
    assert ppl[:, 5].sum() == 2  # the third person is out of view
    assert ppl[0, 0] == pytest.approx(1.0 / 8.0)  # nearest first: (5, 6) is 1 m away
    assert ppl[1, 1] == pytest.approx(1.0)  # (7, 5) straight along +x
    assert obs["groups"].reshape(-1, 6)[0, 0] == pytest.approx(3.0 / 8.0)
    st = obs["static"].reshape(-1, 3)
    assert st[2, 0] == pytest.approx(2.0 / 8.0) and st[2, 2] == pytest.approx(1.0)
    assert obs["goal"][2] == pytest.approx(5.0 / np.hypot(10, 10), rel=1e-6)
    assert "groups" not in build_observation(_inp(), cfg, False)


def test_observation_survives_nan_scan() -> None:
    scan = np.full(360, np.nan)
    obs = build_observation(_inp(scan=scan, static_scan=scan), ObservationConfig(), True)
    assert all(np.isfinite(v).all() for v in obs.values())


def _moves_reference(inp: ObservationInput, grouping: bool) -> np.ndarray:
    """The ``moves`` entry computed move by move and step by step in numpy."""
    from sango_sim.actions import KING_MOVES

    pers, grp = np.zeros(9), np.zeros(9)
    for a, (dx, dy) in enumerate(KING_MOVES):
        for h in (1, 2):
            robot = inp.agent_xy + np.array([dx, dy]) * inp.step_m * h
            people = inp.people_xy + inp.people_vel * inp.dt_s * h
            d = np.hypot(*(people - robot).T)
            pers[a] = max(pers[a], 0.5 * np.clip(1 - d / 1.2, 0, None).sum())
            g = [max(0.0, np.hypot(*(np.array(v.centroid) - robot)) - v.radius_m)
                 for v in inp.groups]  # fmt: skip
            grp[a] = max(grp[a], 0.5 * sum(max(0.0, 1 - x / 1.5) for x in g))
    out = np.concatenate([pers, grp]) if grouping else pers
    return np.clip(out, 0, 1).astype(np.float32)


@pytest.mark.parametrize("grouping", [True, False])
def test_move_features_predict_each_king_moves_intrusion(grouping: bool) -> None:
    """Each move's entry is the predicted zone intrusion over two steps (people at constant
    velocity, the robot repeating the move); the move towards a person scores highest."""
    cfg = ObservationConfig(move_features=True)
    people = np.array([[5.0, 6.0], [6.2, 4.0], [9.0, 9.0]])
    vel = np.array([[0.0, 0.0], [-0.4, 0.5], [1.0, 0.0]])
    groups = [GroupView((3.5, 5.0), 0.6, 2, 1.0)]
    inp = _inp(people_xy=people, people_vel=vel, groups=groups, step_m=0.5, dt_s=0.5)
    obs = build_observation(inp, cfg, grouping)
    assert observation_space(cfg, grouping).contains(obs)
    np.testing.assert_allclose(obs["moves"], _moves_reference(inp, grouping), rtol=0, atol=1e-6)
    assert int(np.argmax(obs["moves"][:9])) == 0  # "up": straight into the person at (5, 6)
    if grouping:
        assert int(np.argmax(obs["moves"][9:])) == 2  # "left": into the group at (3.5, 5)
    with pytest.raises(ValueError, match="step_m"):
        build_observation(_inp(people_xy=people, people_vel=vel), cfg, grouping)
