"""One SANGO step assembled: simulate, group the people in view, reward, observe, measure.

:class:`EpisodeMeter` simulates, tracks groups and measures an episode (docs/METRICS.md) and
nothing else; the sim node measures the graph's episodes with it. :class:`SangoWorld` adds the
reward and the observation: the Gymnasium env, evaluation and rendering all step through it, so
the reward, observation and metrics of a state are computed in exactly one place.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from sango_grouping import Group, GroupingConfig, GroupTracker
from sango_grouping.groups import distance_to_hull
from sango_sim.config import SimConfig
from sango_sim.simulator import Simulator, StepInfo

from .metrics import EpisodeStats, person_distances, step_geometry
from .observation import (
    NO_VIEWS,
    GroupView,
    ObservationConfig,
    ObservationInput,
    observation_layout,
    observe_packed,
    ragged,
)
from .reward import RewardConfig, RewardTerms, compute_reward


@dataclass(frozen=True)
class WorldConfig:
    """Everything besides the simulator that shapes a SANGO step."""

    grouping: bool = True
    reward: RewardConfig = field(default_factory=RewardConfig)
    observation: ObservationConfig = field(default_factory=ObservationConfig)
    grouping_cfg: GroupingConfig = field(default_factory=GroupingConfig)


def _nearest_members(
    vis: list[Group], people_xy: NDArray[np.float64], ax: float, ay: float
) -> list[float]:
    """Each group's nearest member distance from (ax, ay): the first smallest of its members'
    distances, as min over them in member order picks it."""
    d = person_distances(people_xy, ax, ay).tolist()
    inf = math.inf
    return [min(map(d.__getitem__, g.members), default=inf) for g in vis]


def group_views(
    groups: list[Group], people_xy: NDArray[np.float64], agent_xy: NDArray[np.float64]
) -> list[GroupView]:
    """Observation summaries of the visible groups."""
    vis = [g for g in groups if g.visible]
    if not vis:
        return []
    if people_xy.dtype == np.float64 and people_xy.ndim == 2 and agent_xy.shape == (2,):
        # One compiled distance computation over every person (a few dozen: cheaper than
        # gathering the members first), then each group's nearest member.
        ax, ay = agent_xy.astype(np.float64, copy=False).tolist()
        near = _nearest_members(vis, np.ascontiguousarray(people_xy), ax, ay)
        return [
            GroupView(g.centroid, g.radius_m, len(g.members), m)
            for g, m in zip(vis, near, strict=True)
        ]
    # Other dtypes: numpy's promotion rules decide the arithmetic.
    sizes = [len(g.members) for g in vis]
    members = np.fromiter(itertools.chain.from_iterable(g.members for g in vis), np.int64)
    rel = people_xy[members] - agent_xy
    dm = np.hypot(rel[:, 0], rel[:, 1]).tolist()
    out = []
    a = 0
    for g, n in zip(vis, sizes, strict=True):
        out.append(GroupView(g.centroid, g.radius_m, n, min(dm[a : a + n], default=math.inf)))
        a += n
    return out


def observation_input(
    sim: Simulator,
    groups: list[Group],
    lookahead_m: float = ObservationConfig().waypoint_lookahead_m,
) -> ObservationInput:
    """The observation input of a simulator state (the ROS node builds the same from topics)."""
    view = sim.last_info.in_view
    return ObservationInput(
        agent_xy=sim.agent_xy,
        goal_xy=sim.goal_xy,
        waypoint_xy=sim.waypoint(lookahead_m),
        world_size_m=(sim.grid.width_m, sim.grid.height_m),
        scan=sim.last_scan,
        static_scan=sim.last_static_scan,
        scan_angle_min=0.0,
        people_xy=sim.crowd.pos[view],
        people_vel=sim.crowd.vel[view],
        groups=group_views(groups, sim.crowd.pos, sim.agent_xy),
        step_m=sim.config.agent.step_cells * sim.grid.resolution_m,
        dt_s=sim.config.dt_s,
        agent_vel=sim.agent_vel,
    )


def _view_rows(sim: Simulator, groups: list[Group]) -> NDArray[np.float64]:
    """:func:`group_views` of the visible ``groups`` as the observation's (k, 5) rows
    (centroid x, y, radius, size, nearest member distance), the same numbers."""
    vis = [g for g in groups if g.visible]
    if not vis:
        return NO_VIEWS
    ax, ay = sim.agent_xy.tolist()
    near = _nearest_members(vis, sim.crowd.pos, ax, ay)
    rows = [(*g.centroid, g.radius_m, len(g.members), m) for g, m in zip(vis, near, strict=True)]
    return np.array(rows, dtype=np.float64)


def world_observation_rows(
    worlds: Sequence[EpisodeMeter], cfg: ObservationConfig, grouping: bool
) -> NDArray[np.float32]:
    """The observation rows of the worlds' current states, one per world: the rows
    :func:`~sango_policy.observation.observation_rows` builds from each world's
    :func:`observation_input`, bit for bit (tests compare them), packed straight from the
    simulators for the one compiled call (:func:`~sango_policy.observation.observe_packed`).
    What the generic route checks holds by construction here: a simulator's scans have
    beams, and its config has a positive step and time step."""
    lookahead = cfg.waypoint_lookahead_m
    states, scans, statics, pxy, pv, views = [], [], [], [], [], []
    for w in worlds:
        s = w.sim
        grid = s.grid
        states.append(
            [
                *s.agent_xy.tolist(),
                *s.goal_xy.tolist(),
                *s.waypoint(lookahead).tolist(),
                grid.width_m,
                grid.height_m,
                0.0,
                s.config.agent.step_cells * grid.resolution_m,
                s.config.dt_s,
                *s.agent_vel.tolist(),
            ]
        )
        scans.append(s.last_scan)
        statics.append(s.last_static_scan)
        view = s.last_info.in_view
        pxy.append(s.crowd.pos[view])
        pv.append(s.crowd.vel[view])
        views.append(_view_rows(s, w.groups) if grouping or cfg.move_features else NO_VIEWS)
    return observe_packed(
        np.array(states, dtype=np.float64),
        ragged(scans),
        ragged(statics),
        ragged(pxy),
        ragged(pv),
        ragged(views),
        cfg,
        grouping,
    )


_NO_MASK = np.zeros(0, dtype=bool)


class EpisodeMeter:
    """Simulator + group tracker + per-episode statistics: what measuring an episode needs.

    The tracker runs with the metrics' fixed grouping (docs/METRICS.md), so an episode's
    numbers follow one definition whatever a grouping node in the graph is set to. No reward
    is computed here (:meth:`_step_reward` is 0; :class:`SangoWorld` prices the step)."""

    sim: Simulator

    def __init__(
        self,
        sim_cfg: SimConfig,
        grouping_cfg: GroupingConfig | None = None,
        seed: int | None = None,
        static_of: EpisodeMeter | None = None,
    ) -> None:
        """``static_of``: a meter of the same config whose simulator's static world this one
        shares (see :class:`Simulator`)."""
        self.sim = Simulator(sim_cfg, seed=seed, static_of=static_of.sim if static_of else None)
        self.tracker = GroupTracker(grouping_cfg or GroupingConfig())
        self.stats = EpisodeStats()
        self._start_episode()

    @property
    def groups(self) -> list[Group]:
        return self.tracker.current

    @property
    def previous_groups(self) -> list[Group]:
        return self.tracker.previous

    def _track(self) -> None:
        s = self.sim
        self.tracker.update(s.crowd.pos, s.crowd.vel, s.agent_xy, s.t * s.config.dt_s)

    def _start_episode(self) -> None:
        self.tracker.reset()
        self._track()
        self.stats = EpisodeStats(dt_s=self.sim.config.dt_s, shortest_m=self.sim.shortest_path_m)

    def reset(self, seed: int | None = None) -> None:
        self.sim.reset(seed)
        self._start_episode()

    def group_distances(self) -> dict[int, float]:
        """Visible group id -> the robot's distance to the group's hull (0 inside)."""
        xy = self.sim.agent_xy
        return {g.id: distance_to_hull(xy, g.hull) for g in self.groups if g.visible}

    def _step_reward(
        self, info: StepInfo, group_dist: dict[int, float], centre_dist: NDArray[np.float64]
    ) -> float:
        """The step's reward; ``centre_dist``: the centre distance to every person."""
        return 0.0

    def step_unpriced(self, action: int) -> StepInfo:
        """Apply a king move and track the groups, without pricing or measuring the step
        (no reward, nothing added to the statistics): a demonstration step, whose pairs need
        only the state. The episode goes on exactly as under :meth:`step`."""
        info = self.sim.step(action)
        self._track()
        return info

    def step(self, action: int) -> StepInfo:
        """Apply a king move, track the groups, and add the step to the statistics."""
        s = self.sim
        before = s.agent_xy.copy()
        info = s.step(action)
        self._track()
        contact = s.config.agent.radius_m + s.crowd.radius_m
        # In one compiled call: the centre distance to every person (the reward's and the
        # metrics'), the move's length, the people in view relative to the robot.
        centre, moved, rel_pos, rel_vel = step_geometry(
            info.people_gap_m,
            float(contact),
            before,
            s.agent_xy,
            s.crowd.pos,
            s.crowd.vel,
            info.in_view,
            s.agent_vel,
        )
        gd = self.group_distances()
        reward = self._step_reward(info, gd, centre)
        self.stats.add(
            reward=reward,
            collision=info.collision,
            moved_m=moved,
            centre_dist=centre,
            gap=info.people_gap_m,
            rel_pos=rel_pos,
            rel_vel=rel_vel,
            contact_m=contact,
            group_dist=gd,
        )
        if info.reached_goal:
            self.stats.outcome = "goal"
        elif info.timeout:
            self.stats.outcome = "timeout"
        return info


class SangoWorld(EpisodeMeter):
    """An :class:`EpisodeMeter` that also prices each step (reward) and observes it."""

    def __init__(
        self,
        sim_cfg: SimConfig,
        cfg: WorldConfig | None = None,
        seed: int | None = None,
        static_of: SangoWorld | None = None,
    ) -> None:
        self.cfg = cfg or WorldConfig()
        self.last_terms = RewardTerms()
        super().__init__(sim_cfg, self.cfg.grouping_cfg, seed, static_of)

    def reset(self, seed: int | None = None) -> dict[str, NDArray[np.float32]]:  # type: ignore[override]
        self.begin(seed)
        return self.observe()

    def begin(self, seed: int | None = None) -> None:
        """A new episode, not observed (the vectorised env observes all its envs at once)."""
        super().reset(seed)

    def install(self, sim: Simulator) -> None:
        """A new episode whose simulator was started elsewhere
        (:meth:`~sango_sim.simulator.Simulator.loads_episode` on this world's static world):
        what :meth:`begin` does after the simulator's reset."""
        self.sim = sim
        self._start_episode()

    def observation_input(self) -> ObservationInput:
        """What :meth:`observe` builds the observation from."""
        return observation_input(self.sim, self.groups, self.cfg.observation.waypoint_lookahead_m)

    def observe(self) -> dict[str, NDArray[np.float32]]:
        """The observation of the current state (:func:`world_observation_rows`' row)."""
        cfg, grouping = self.cfg.observation, self.cfg.grouping
        row = world_observation_rows((self,), cfg, grouping)[0]
        return {k: row[a:b] for k, (a, b) in observation_layout(cfg, grouping).items()}

    def reward_terms(
        self,
        info: StepInfo,
        cfg: RewardConfig,
        grouping: bool,
        group_dist: dict[int, float] | None = None,
        centre_dist: NDArray[np.float64] | None = None,
    ) -> RewardTerms:
        """The reward terms of the step that gave ``info``, under any reward ``cfg`` and either
        variant (analysis scripts price one path under several objectives with it);
        ``centre_dist``: ``info``'s centre distances when the caller has them."""
        s = self.sim
        n = s.crowd.n
        core = boundary = _NO_MASK
        if grouping:  # without grouping compute_reward reads no mask
            core = np.zeros(n, dtype=bool)
            boundary = np.zeros(n, dtype=bool)
            for g in self.groups:
                if g.visible:
                    # Item by item: a group has a handful of members, where building an
                    # index list and a fancy assignment cost more.
                    for i in g.core:
                        core[i] = True
                    for i in g.boundary:
                        boundary[i] = True
        if group_dist is None:
            group_dist = self.group_distances()
        contact = s.config.agent.radius_m + s.crowd.radius_m
        return compute_reward(
            cfg,
            people_dist_m=info.people_gap_m + contact if centre_dist is None else centre_dist,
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
            group_dist_m=np.fromiter(group_dist.values(), float, len(group_dist)),
        )

    def _step_reward(
        self, info: StepInfo, group_dist: dict[int, float], centre_dist: NDArray[np.float64]
    ) -> float:
        self.last_terms = self.reward_terms(
            info, self.cfg.reward, self.cfg.grouping, group_dist, centre_dist
        )
        return self.last_terms.total

    def step(self, action: int) -> tuple[StepInfo, RewardTerms]:  # type: ignore[override]
        info = super().step(action)
        return info, self.last_terms
