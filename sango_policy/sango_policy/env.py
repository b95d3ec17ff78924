"""Gymnasium bridge: ``sango/COG-v0`` and ``sango/MOSANG-v0`` over the same core as ROS."""

from __future__ import annotations

from collections import deque
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from sango_sim.actions import N_ACTIONS
from sango_sim.config import SimConfig
from sango_sim.params import override
from sango_sim.scenarios import get_scenario
from sango_sim.simulator import Simulator

from .observation import ObservationConfig, observation_space
from .reward import RewardConfig
from .world import SangoWorld, WorldConfig


def scenario_config_with(name: str, overrides: dict[str, Any] | None) -> SimConfig:
    """A scenario's SimConfig with nested overrides applied (errors name the parameter)."""
    cfg = get_scenario(name).config
    return override(cfg, overrides) if overrides else cfg


class StartElsewhere:
    """An episode drawn by a :class:`SangoEnv` (its scenario and seed) whose start another
    process makes (:meth:`SangoEnv.start_elsewhere`): training's helper starts it while the
    learner updates, and its simulator comes back as bytes (``payload``, set when they are
    there: a call that returns them). A reset that comes to it before they do starts it
    itself, the same episode; ``dropped`` then says the bytes are not wanted any more."""

    __slots__ = ("dropped", "k", "payload", "seed")

    def __init__(self, k: int, seed: int) -> None:
        self.k, self.seed = k, seed
        self.payload: Any = None
        self.dropped = False


class SangoEnv(gym.Env[dict[str, Any], np.int64]):
    """Socially aware navigation among (grouped) people with king's moves.

    ## Action space
    ``Discrete(9)``: 0 up, 1 down, 2 left, 3 right, 4 right-up, 5 left-up, 6 right-down,
    7 left-down, 8 stay. A move into a wall, static obstacle or the boundary is refused.

    ## Observation space (``Dict``, every Box in [-1, 1] or [0, 1], float32)
    | key | shape | content |
    |---|---|---|
    | agent | 2 | position / world size |
    | goal | 3 | goal vector / world diagonal, distance / diagonal |
    | waypoint | 2 | vector to the point 1 m along the static shortest path to the goal |
    | scan | 72 | pseudo-LiDAR (360 beams, 8 m) min-pooled, / range |
    | static | 24 | nearest static obstacle point per 45-degree sector: distance, cos, sin |
    | people | 48 | 8 nearest people in view: distance, cos, sin, relative velocity, present |
    | groups | 18 | SANGO only: 3 nearest groups: distance, cos, sin, radius, size, nearest |
    | motion | 2 | the robot's velocity (with ``relative_velocity``, the default) |
    | moves | 9 or 18 | opt-in ``move_features``: each move's predicted zone intrusion |

    With ``relative_velocity`` (the default) people's velocities are relative to the robot's.

    ## Rewards
    A :class:`RewardConfig` (default: the paper's equation 1; ``reward_preset("social")`` is
    the shipped models' objective), see :mod:`sango_policy.reward`; each term is reported in
    ``info["reward_terms"]``. The without-grouping variant drops the group terms and key.

    ## Episode end
    ``terminated`` when the goal is reached, or at contact with a person when the reward's
    ``contact_ends`` is set (training only: evaluation runs the paper's protocol through
    :class:`SangoWorld`, where collisions are counted and never end an episode);
    ``truncated`` at the scenario horizon ``tau``. After either, ``step`` raises
    ``gymnasium.error.ResetNeeded`` until the next ``reset`` (it used to go on stepping).
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 8}

    def __init__(
        self,
        scenario: str = "cog-complex",
        grouping: bool = True,
        render_mode: str | None = None,
        scenarios: tuple[str, ...] | None = None,
        reward: RewardConfig | None = None,
        observation: ObservationConfig | None = None,
        sim_overrides: dict[str, Any] | None = None,
    ) -> None:
        """``sim_overrides``: nested SimConfig values applied to every scenario's config
        (for example ``{"people": {"react_to_robot": True}}``)."""
        names = tuple(scenarios) if scenarios else (scenario,)
        self.scenario_names = names
        self.grouping = grouping
        wcfg = WorldConfig(
            grouping=grouping,
            reward=reward or RewardConfig(),
            observation=observation or ObservationConfig(),
        )
        self.worlds = [
            SangoWorld(scenario_config_with(n, sim_overrides), wcfg, seed=0) for n in names
        ]
        self.world = self.worlds[0]
        self._k = 0  # the running episode's scenario
        # Per scenario, its worlds: more are made when episodes are started ahead while
        # others of that scenario run or wait (prepare_next); they share the first's static
        # world.
        self._pool = [[w] for w in self.worlds]
        # Episodes started ahead, in draw order; a start that failed is kept as its error,
        # raised by the reset that would have started it; one another process starts is a
        # StartElsewhere until a reset comes to it.
        self._prepared: deque[tuple[int, SangoWorld] | Exception | StartElsewhere] = deque()
        self._elsewhere: dict[int, Simulator] = {}  # per scenario, the one start_here uses
        self.sent_starts = 0
        self._ended = False  # the running episode ended: step refuses until a reset
        """Episodes whose simulator another process started and this env loaded."""
        self.observation_space = observation_space(wcfg.observation, grouping)
        self.action_space = gym.spaces.Discrete(N_ACTIONS)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']}")
        self.render_mode = render_mode
        self._renderer: Any = None

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, NDArray[np.float32]], dict[str, Any]]:
        info = self.begin(seed=seed, options=options)
        return self.world.observe(), info

    def begin(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> dict[str, Any]:
        """:meth:`reset` without the observation (:class:`~sango_policy.vec_env.SangoVecEnv`
        observes all its envs in one call); returns the reset's info."""
        if seed is not None:
            self._drop_prepared()  # drawn from the generator the seed replaces
        super().reset(seed=seed)
        started = self._prepared.popleft() if self._prepared else self._start(spare=False)
        if isinstance(started, StartElsewhere):
            started = self._arrive(started)
        if isinstance(started, Exception):
            raise started
        k, world = started
        self._k, self.world = k, world
        self._ended = False
        return {"scenario": self.scenario_names[k]}

    def _start(self, spare: bool) -> tuple[int, SangoWorld]:
        """Draw the next episode's scenario and seed from ``np_random`` and start it on a
        world of that scenario (``spare``: not one that runs or holds an episode)."""
        k = self._draw_scenario()
        world = self._world_of(k, spare)
        world.begin(self._draw_seed())
        return k, world

    def _draw_scenario(self) -> int:
        """The next episode's scenario: the first of its two draws from ``np_random``."""
        return int(self.np_random.integers(len(self.worlds))) if len(self.worlds) > 1 else 0

    def _draw_seed(self) -> int:
        """The next episode's seed: the second draw, after its scenario's."""
        return int(self.np_random.integers(2**31 - 1))

    def _ahead_full(self, ahead: int) -> bool:
        """Whether ``ahead`` episodes are prepared or drawn already, or the last start ahead
        failed (its error waits for its reset)."""
        return len(self._prepared) >= ahead or bool(
            self._prepared and isinstance(self._prepared[-1], Exception)
        )

    def _world_of(self, k: int, spare: bool) -> SangoWorld:
        """A world of scenario ``k`` to start an episode on: with ``spare``, not the running
        one; never one that holds an episode started ahead."""
        held = {id(p[1]) for p in self._prepared if isinstance(p, tuple)}
        busy = {id(self.world), *held} if spare else held
        pool = self._pool[k]
        world = next((w for w in pool if id(w) not in busy), None)
        if world is None:
            first = pool[0]
            world = SangoWorld(first.sim.config, first.cfg, seed=0, static_of=first)
            pool.append(world)
        return world

    def _arrive(self, entry: StartElsewhere, spare: bool = False) -> tuple[int, SangoWorld]:
        """The episode ``entry`` stands for, on a world of its scenario: its simulator as the
        other process started it when the bytes are there, else started here (the same
        episode: it depends only on its scenario and seed)."""
        world = self._world_of(entry.k, spare)
        data = entry.payload() if entry.payload is not None else None
        entry.payload, entry.dropped = None, True
        if data is not None:
            try:
                sim = Simulator.loads_episode(
                    data, static_of=self._pool[entry.k][0].sim, tag=entry.seed
                )
            except Exception:  # not this draw's episode: start it here instead
                sim = None
            if sim is not None:
                world.install(sim)
                self.sent_starts += 1
                return entry.k, world
        world.begin(entry.seed)
        return entry.k, world

    @property
    def starts_elsewhere(self) -> bool:
        """Whether another process can start this env's episodes (:meth:`start_elsewhere`):
        every scenario's world is static, so a started simulator is sent without it."""
        return all(w.sim.static_world for w in self.worlds)

    def start_elsewhere(self, ahead: int) -> StartElsewhere | None:
        """Draw the next episode that seedless resets will start, as :meth:`prepare_next`
        does, for another process to start (:meth:`start_here` there, with this env's
        scenarios); None when ``ahead`` episodes are prepared or drawn already."""
        if self._ahead_full(ahead):
            return None
        k = self._draw_scenario()
        entry = StartElsewhere(k, self._draw_seed())
        self._prepared.append(entry)
        return entry

    def start_here(self, k: int, seed: int, name: str) -> bytes | None:
        """Start the episode (scenario ``k``, ``seed``) that another process's env drew with
        :meth:`start_elsewhere`, and return its simulator as bytes
        (:meth:`~sango_sim.simulator.Simulator.dumps_episode`); None when scenario ``k`` is
        not ``name`` here or its world is not static."""
        if not 0 <= k < len(self.worlds) or self.scenario_names[k] != name:
            return None
        sim = self._elsewhere.get(k)
        if sim is None:
            first = self._pool[k][0].sim
            sim = self._elsewhere[k] = Simulator(first.config, seed=0, static_of=first)
        sim.reset(seed)
        return sim.dumps_episode(tag=seed)

    def _drop_prepared(self) -> None:
        for p in self._prepared:
            if isinstance(p, StartElsewhere):
                p.dropped = True
        self._prepared.clear()

    def prepare_next(self, ahead: int = 1) -> bool:
        """Start the next episode that seedless resets will start, now, on a spare world, so
        that the reset then costs nothing: a helper process that steps envs does this while
        it waits for the learner (:mod:`sango_policy.vec_env`). The episodes are the same:
        the same draws from ``np_random`` in the same order (nothing else draws from it), and
        an episode depends only on its scenario and seed. A seeded reset discards them. False
        when ``ahead`` episodes are prepared already."""
        for i, p in enumerate(self._prepared):
            if isinstance(p, StartElsewhere) and p.payload is None:
                # One another process was to start and has not: start it here now.
                try:
                    self._prepared[i] = self._arrive(p, spare=True)
                except Exception as exc:
                    self._prepared[i] = exc
                return True
        if self._ahead_full(ahead):
            return False
        try:
            self._prepared.append(self._start(spare=True))
        except Exception as exc:  # e.g. a world where no start/goal pair fits
            self._prepared.append(exc)
        return True

    @property
    def prepared_episodes(self) -> int:
        return len(self._prepared)

    @property
    def next_start_ready(self) -> bool:
        """Whether the next seedless reset costs nothing: its episode is started already,
        here or elsewhere (its simulator's bytes are here); otherwise it starts it inline."""
        if not self._prepared:
            return False
        head = self._prepared[0]
        return not isinstance(head, StartElsewhere) or head.payload is not None

    @gym.Env.np_random.setter  # type: ignore[attr-defined, untyped-decorator]
    def np_random(self, value: np.random.Generator) -> None:
        """A new generator: episodes drawn ahead from the old one are dropped."""
        if getattr(self, "_prepared", None):
            self._drop_prepared()
        gym.Env.np_random.fset(self, value)  # type: ignore[attr-defined]

    def step(
        self, action: Any
    ) -> tuple[dict[str, NDArray[np.float32]], float, bool, bool, dict[str, Any]]:
        reward, terminated, truncated, out = self.advance(action)
        obs = self.world.observe()
        if self.render_mode == "human":
            self.render()
        return obs, reward, terminated, truncated, out

    def advance(self, action: Any) -> tuple[float, bool, bool, dict[str, Any]]:
        """:meth:`step` without the observation: (reward, terminated, truncated, info)."""
        if self._ended:  # it went on: another step, and another timeout penalty each time
            raise gym.error.ResetNeeded(
                "SangoEnv.step after the episode ended (terminated or truncated): call reset()"
            )
        a = int(action)
        if a != action:  # 2.7 was taken as move 2
            raise ValueError(f"action must be an int in 0..8, got {action!r}")
        info, terms = self.world.step(a)
        stats = self.world.stats
        out: dict[str, Any] = {
            "scenario": self.scenario_names[self._k],
            "reward_terms": terms.as_dict(),
            "collision": info.collision,
            "reached_goal": info.reached_goal,
        }
        contact_end = self.world.cfg.reward.contact_ends and info.collision == "dynamic"
        terminated = info.reached_goal or contact_end
        truncated = info.timeout and not terminated
        self._ended = bool(terminated or truncated)
        if terminated or truncated:
            out["episode_metrics"] = {
                "discomfort": stats.discomfort,
                "group_intrusion_pct": 100.0 * stats.group_intrusion / max(1, stats.steps),
                "dynamic_collision_pct": 100.0 * stats.coll_dyn / max(1, stats.steps),
                "success": float(info.reached_goal),
                "return": stats.ret,
                "steps": float(stats.steps),
            }
        return terms.total, terminated, truncated, out

    def render(self) -> NDArray[np.uint8] | None:
        if self.render_mode is None:
            return None
        if self._renderer is None:
            from sango_sim.rendering import Renderer

            self._renderer = Renderer(self.render_mode)
        w = self.world
        return self._renderer.draw(w.sim, w.groups, w.previous_groups)

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


def register_envs() -> None:
    """Register the two env ids (idempotent)."""
    for env_id, default in (
        ("sango/COG-v0", "cog-complex"),
        ("sango/MOSANG-v0", "mosang-complex"),
    ):
        if env_id not in gym.registry:
            gym.register(
                id=env_id,
                entry_point="sango_policy.env:SangoEnv",
                kwargs={"scenario": default},
            )
