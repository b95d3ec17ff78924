"""The compiled per-step paths of the reward, the metrics and the group views give the same
bits as the numpy code they replace (kept here as the reference)."""

from __future__ import annotations

import itertools
import math
import struct
from dataclasses import fields
from typing import Any

import numpy as np
import pytest

from sango_policy.metrics import (
    GROUP_SPACE_MARGIN_M,
    GROUP_WEIGHT,
    GROUP_ZONE_M,
    INTIMATE_M,
    PERSONAL_M,
    EpisodeStats,
    _personal_space,
    np_sum,
    person_distances,
    step_geometry,
    time_to_collision,
)
from sango_policy.observation import GroupView, ObservationConfig, observation_rows
from sango_policy.reward import RewardConfig, RewardTerms, compute_reward, reward_preset
from sango_policy.world import SangoWorld, WorldConfig, group_views, world_observation_rows
from sango_sim.scenarios import get_scenario


def _same(a: Any, b: Any) -> bool:
    """Equal type and bits (floats: NaN equals NaN, 0.0 differs from -0.0)."""
    if type(a) is not type(b):
        return False
    if isinstance(a, float):
        return struct.pack("<d", a) == struct.pack("<d", b)
    if isinstance(a, np.ndarray):
        return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()
    if isinstance(a, set | tuple | list):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    return bool(a == b)


def _reference_reward(cfg, *, people_dist_m, contact_m, core_mask, boundary_mask, blocked,
                      boundary_dist_m, dist_to_goal_m, prev_dist_to_goal_m, reached_goal,
                      timeout, grouping, group_dist_m=None) -> RewardTerms:  # fmt: skip
    """compute_reward as it was written with numpy."""
    d = np.asarray(people_dist_m, dtype=float)
    touching = d <= contact_m
    core = core_mask & touching if grouping else np.zeros_like(touching)
    n_core = int(core.sum())
    n_plain = int(touching.sum()) - n_core
    near = (d > contact_m) & (d < cfg.eta2_m)
    person_prox = float(np.sum(cfg.person_scale / d[near])) if near.any() else 0.0
    group_prox = 0.0
    if grouping:
        gb = boundary_mask & (d > contact_m) & (d < cfg.eta3_m)
        if gb.any():
            group_prox = -float(np.sum(np.exp(cfg.group_exp / d[gb])))
    delta = dist_to_goal_m - prev_dist_to_goal_m
    personal = 0.0
    if cfg.personal_zone and len(d):
        personal = cfg.personal_zone * float(
            np.sum(np.maximum(0.0, 1.0 - d / cfg.personal_zone_m))
        )
    group_zone = 0.0
    if grouping and cfg.group_zone and group_dist_m is not None and len(group_dist_m):
        g = np.asarray(group_dist_m, dtype=float)
        group_zone = cfg.group_zone * float(np.sum(np.maximum(0.0, 1.0 - g / cfg.group_zone_m)))
    return RewardTerms(
        collision_person=cfg.collision_person * n_plain,
        collision_core=cfg.collision_core * n_core,
        collision_static=cfg.collision_static if blocked == "static" else 0.0,
        collision_boundary=cfg.collision_boundary if blocked == "boundary" else 0.0,
        near_boundary=cfg.near_boundary if boundary_dist_m < cfg.eta1_m else 0.0,
        person_proximity=person_prox,
        group_proximity=group_prox,
        progress=-delta * cfg.zeta if math.isfinite(delta) else 0.0,
        timeout=cfg.timeout if timeout else 0.0,
        goal=cfg.goal if reached_goal else 0.0,
        step=cfg.step,
        personal_zone=personal,
        group_zone=group_zone,
    )


def _reference_add(e: EpisodeStats, *, reward, collision, moved_m, centre_dist, gap, rel_pos,
                   rel_vel, contact_m, group_dist) -> None:  # fmt: skip
    """EpisodeStats.add as it was written with numpy and two kernel calls."""
    e.steps += 1
    e.ret += reward
    e.coll_any += collision != "none"
    e.coll_dyn += collision == "dynamic"
    e.coll_static += collision in ("static", "boundary")
    e.stalled += moved_m <= 1e-9
    e.travelled_m += moved_m
    d = np.ascontiguousarray(centre_dist, dtype=np.float64)
    if len(d):
        nearest, depth, entries, inside, personal, intimate = _personal_space(d, e._in_personal)
        e.human_dist_sum += nearest
        e.human_dist_n += 1
        e.min_gap_m = min(e.min_gap_m, max(0.0, float(gap.min())))
        e._in_personal = inside
        e.discomfort += depth + entries
        e.discomfort_people += depth + entries
        e.personal += personal
        e.intimate += intimate
    in_zone = {gid for gid, gd in group_dist.items() if gd < GROUP_ZONE_M}
    for gid in in_zone:
        e.discomfort += GROUP_WEIGHT * (1.0 - group_dist[gid] / GROUP_ZONE_M)
    e.discomfort += GROUP_WEIGHT * len(in_zone - e._in_group_zone)
    e._in_group_zone = in_zone
    e.group_intrusion += any(gd < GROUP_SPACE_MARGIN_M for gd in group_dist.values())
    e.group_personal += any(gd < PERSONAL_M for gd in group_dist.values())
    e.group_intimate += any(gd < INTIMATE_M for gd in group_dist.values())
    ttc = time_to_collision(
        np.ascontiguousarray(rel_pos, dtype=np.float64),
        np.ascontiguousarray(rel_vel, dtype=np.float64),
        float(contact_m),
    )
    e.min_ttc_s = min(e.min_ttc_s, ttc)


def _reference_group_views(groups, people_xy, agent_xy) -> list[GroupView]:
    vis = [g for g in groups if g.visible]
    sizes = [len(g.members) for g in vis]
    members = np.fromiter(itertools.chain.from_iterable(g.members for g in vis), np.int64)
    rel = people_xy[members] - agent_xy
    d = np.hypot(rel[:, 0], rel[:, 1]).tolist()
    out, a = [], 0
    for g, n in zip(vis, sizes, strict=True):
        out.append(GroupView(g.centroid, g.radius_m, n, min(d[a : a + n], default=math.inf)))
        a += n
    return out


def _stats_same(a: EpisodeStats, b: EpisodeStats) -> bool:
    return all(_same(getattr(a, f.name), getattr(b, f.name)) for f in fields(EpisodeStats))


def _vectors(rng: np.random.Generator) -> list[np.ndarray]:
    out = []
    for n in [*range(0, 140), 255, 256, 257, 383, 384, 385, 1000, 4099]:
        out.append(rng.standard_normal(n))
        out.append(rng.standard_normal(n) * 10.0 ** rng.integers(-20, 20, size=n))
        out.append(np.where(rng.random(n) < 0.7, 0.0, rng.random(n)))
        out.append(rng.choice([1e16, 1.0, -1e16, 3.0, -0.0, 0.5, np.inf], size=n))
    out.append(np.array([np.nan, 1.0]))
    out.append(np.full(9, -0.0))
    return out


def test_np_sum_is_numpys_sum_bit_for_bit() -> None:
    for a in _vectors(np.random.default_rng(0)):
        assert _same(float(np.sum(a)), np_sum(a, len(a))), len(a)
        if len(a) > 3:
            assert _same(float(np.sum(a[:-3])), np_sum(a, len(a) - 3)), len(a)


def _reward_cases(rng: np.random.Generator):
    configs = [RewardConfig(), reward_preset("social"), RewardConfig(person_scale=-7, eta2_m=2)]
    for k in range(600):
        n = int(rng.integers(0, 45))
        # Distances clustered around the thresholds (contact 0.5, 1.2, 1.5, 2.0) and beyond.
        d = rng.choice([0.3, 0.5, 1.0, 1.2, 1.5, 2.0, 3.0], size=n) + rng.normal(0, 0.4, n)
        d = np.abs(d)
        if k % 7 == 0 and n:
            d[rng.integers(n)] = 0.5  # exactly at contact
        yield dict(
            cfg=configs[k % len(configs)],
            people_dist_m=d,
            contact_m=0.5,
            core_mask=rng.random(n) < 0.3,
            boundary_mask=rng.random(n) < 0.4,
            blocked=("none", "static", "boundary")[k % 3],
            boundary_dist_m=float(rng.uniform(0, 2)),
            dist_to_goal_m=float(rng.uniform(0, 20)),
            prev_dist_to_goal_m=float(rng.uniform(0, 20)) if k % 11 else math.inf,
            reached_goal=k % 13 == 0,
            timeout=k % 17 == 0,
            grouping=k % 4 != 0,
            group_dist_m=np.abs(rng.normal(1.0, 1.0, int(rng.integers(0, 12)))),
        )


def test_compute_reward_matches_the_numpy_reward() -> None:
    for case in _reward_cases(np.random.default_rng(1)):
        cfg = case.pop("cfg")
        got, want = compute_reward(cfg, **case), _reference_reward(cfg, **case)
        assert _same(got.total, want.total)
        assert list(got.as_dict()) == [f.name for f in fields(RewardTerms)]
        for k, v in want.as_dict().items():
            assert _same(got.as_dict()[k], v), k


def test_reward_terms_dict_and_total() -> None:
    t = RewardTerms(step=-1.0, progress=0.1, goal=0.2, personal_zone=0.3)
    assert t.as_dict() == {f.name: getattr(t, f.name) for f in fields(RewardTerms)}
    assert list(t.as_dict()) == [f.name for f in fields(RewardTerms)]
    assert _same(t.total, float(sum(getattr(t, f.name) for f in fields(RewardTerms))))
    assert RewardTerms().as_dict() == dict.fromkeys(t.as_dict(), 0.0)


def test_episode_stats_add_matches_the_numpy_metrics() -> None:
    rng = np.random.default_rng(2)
    for episode in range(40):
        got, want = EpisodeStats(dt_s=0.25), EpisodeStats(dt_s=0.25)
        n = int(rng.integers(0, 30)) if episode % 5 else 0
        for _ in range(30):
            gap = rng.normal(1.0, 1.0, n)
            k = int(rng.integers(0, n + 1))
            gd = {int(i): float(abs(rng.normal(1.0, 1.0))) for i in rng.integers(0, 6, 3)}
            if rng.random() < 0.3:
                gd = {}
            kw = dict(
                reward=float(rng.normal()),
                collision=str(rng.choice(["none", "dynamic", "static", "boundary"])),
                moved_m=float(rng.choice([0.0, 0.25, 0.35])),
                centre_dist=gap + 0.5,
                gap=gap,
                rel_pos=rng.normal(0, 3, (k, 2)),
                rel_vel=rng.normal(0, 1, (k, 2)),
                contact_m=0.5,
                group_dist=gd,
            )
            got.add(**kw)
            _reference_add(want, **kw)
            assert _stats_same(got, want)
    e, ref = EpisodeStats(), EpisodeStats()
    for gd in ({1: math.nan, 2: 0.1}, {1: 0.2, 2: math.nan}, {}):
        kw = dict(reward=0.0, collision="none", moved_m=0.0, centre_dist=np.zeros(0),
                  gap=np.zeros(0), rel_pos=np.zeros((0, 2)), rel_vel=np.zeros((0, 2)),
                  contact_m=0.5, group_dist=gd)  # fmt: skip
        e.add(**kw)
        _reference_add(ref, **kw)
        assert _stats_same(e, ref)


def test_step_geometry_and_person_distances_match_numpy() -> None:
    rng = np.random.default_rng(3)
    for n in (0, 1, 7, 30):
        pos, vel = rng.normal(5, 3, (n, 2)), rng.normal(0, 1, (n, 2))
        gap = rng.normal(1, 1, n)
        view = np.flatnonzero(rng.random(n) < 0.5)
        before = rng.uniform(0, 10, 2)
        after = before + rng.choice([-0.25, 0.0, 0.25], 2)
        agent_vel = (after - before) / 0.25
        centre, moved, rel_pos, rel_vel = step_geometry(
            gap, 0.5, before, after, pos, vel, view, agent_vel
        )
        assert _same(centre, gap + 0.5)
        assert _same(moved, float(np.hypot(*(after - before))))
        assert _same(rel_pos, pos[view] - after)
        assert _same(rel_vel, vel[view] - agent_vel)
        ax, ay = after.tolist()
        assert _same(person_distances(pos, ax, ay), np.hypot(*(pos - after).T))


def test_group_views_match_the_numpy_views() -> None:
    world = SangoWorld(get_scenario("env-2").config, seed=4)
    seen = 0
    for k in range(60):
        world.step(k % 9)
        s = world.sim
        got = group_views(world.groups, s.crowd.pos, s.agent_xy)
        want = _reference_group_views(world.groups, s.crowd.pos, s.agent_xy)
        assert [g.__dict__ for g in got] == [g.__dict__ for g in want]
        assert all(_same(g.nearest_member_m, w.nearest_member_m) for g, w in zip(got, want))
        seen += len(got)
    assert seen > 0


@pytest.mark.parametrize("grouping", [True, False])
def test_world_step_reward_and_metrics_match_the_numpy_path(grouping: bool) -> None:
    """Every step of a world: its reward terms and statistics against the reference code fed
    as the world used to feed it."""
    cfg = WorldConfig(grouping=grouping, reward=reward_preset("social"))
    world = SangoWorld(get_scenario("env-1").config, cfg, seed=5)
    ref = EpisodeStats(dt_s=world.sim.config.dt_s, shortest_m=world.sim.shortest_path_m)
    rng = np.random.default_rng(5)
    for _ in range(80):
        s = world.sim
        before = s.agent_xy.copy()
        info, terms = world.step(int(rng.integers(9)))
        contact = s.config.agent.radius_m + s.crowd.radius_m
        core = np.zeros(s.crowd.n, dtype=bool)
        boundary = np.zeros(s.crowd.n, dtype=bool)
        for g in world.groups:
            if g.visible:
                core[list(g.core)] = True
                boundary[list(g.boundary)] = True
        gd = world.group_distances()
        want = _reference_reward(
            cfg.reward,
            people_dist_m=info.people_gap_m + contact,
            contact_m=contact,
            core_mask=core,
            boundary_mask=boundary,
            blocked=info.blocked,
            boundary_dist_m=info.boundary_dist_m,
            dist_to_goal_m=info.geo_dist_to_goal_m,
            prev_dist_to_goal_m=info.prev_geo_dist_to_goal_m,
            reached_goal=info.reached_goal,
            timeout=info.timeout,
            grouping=grouping,
            group_dist_m=np.fromiter(gd.values(), float, len(gd)),
        )
        assert all(_same(terms.as_dict()[k], v) for k, v in want.as_dict().items())
        view = info.in_view
        _reference_add(
            ref,
            reward=want.total,
            collision=info.collision,
            moved_m=float(np.hypot(*(s.agent_xy - before))),
            centre_dist=info.people_gap_m + contact,
            gap=info.people_gap_m,
            rel_pos=s.crowd.pos[view] - s.agent_xy,
            rel_vel=s.crowd.vel[view] - s.agent_vel,
            contact_m=contact,
            group_dist=gd,
        )
        ref.outcome = world.stats.outcome
        assert _stats_same(world.stats, ref)


_OBS_CASES = [
    ("env-1", True, ObservationConfig()),
    ("env-2", True, ObservationConfig(move_features=True)),
    ("env-3", False, ObservationConfig()),
    ("env-2", False, ObservationConfig(relative_velocity=False, move_features=True)),
    ("cog-complex", True, ObservationConfig(k_people=3, k_groups=1, scan_bins=36)),
    ("cog-simple", True, ObservationConfig(relative_velocity=False)),
]


@pytest.mark.parametrize(("scenario", "grouping", "obs_cfg"), _OBS_CASES)
def test_world_observation_rows_match_the_observation_input_route(
    scenario: str, grouping: bool, obs_cfg: ObservationConfig
) -> None:
    """The rows packed straight from the simulators against the generic route (an
    ObservationInput per world, as the ROS node builds it): the same bits, one world at a
    time and three at once, right after a reset (no velocity yet) and along episodes."""
    cfg = WorldConfig(grouping=grouping, observation=obs_cfg)
    worlds = [SangoWorld(get_scenario(scenario).config, cfg, seed=s) for s in (1, 2, 3)]
    rng = np.random.default_rng(7)
    grouped = 0
    for k in range(90):
        want = observation_rows([w.observation_input() for w in worlds], obs_cfg, grouping)
        got = world_observation_rows(worlds, obs_cfg, grouping)
        assert got.dtype == want.dtype and got.shape == want.shape
        assert got.tobytes() == want.tobytes()
        for e, w in enumerate(worlds):
            one = w.observe()
            assert np.concatenate(list(one.values())).tobytes() == want[e].tobytes()
        grouped += sum(g.visible for w in worlds for g in w.groups)
        for w in worlds:
            info, _ = w.step(int(rng.integers(9)))
            if info.reached_goal or info.timeout or k % 31 == 30:
                w.begin(int(rng.integers(1000)))
    assert grouped > 0
