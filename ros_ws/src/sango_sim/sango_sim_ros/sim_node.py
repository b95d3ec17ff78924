"""``sim_node``: steps a SANGO world and publishes what a robot's sensors would.

Each step applies the last ``cmd_move`` received since the previous step (STAY when none
came: the simulator never waits for a missing node), advances the world by ``dt_s`` and
publishes ``odom``, ``scan``, ``obstacles`` and ``/clock``, all stamped with the simulated
time of the step. Each episode starts by publishing ``map`` and ``goal_pose`` (latched,
stamped with the episode's first step); its first state follows one tick later, so the
latched messages arrive first. A finished episode's outcome and metrics go to ``episode``.

Services: ``~/reset`` (std_srvs/Trigger: end the episode, start the next seed) and
``~/pause`` (std_srvs/SetBool: true pauses, false resumes and clears the loop statistics).
``~/loop_stats`` (std_msgs/String, JSON, 1 Hz) reports steps, missed steps (applied STAY for
want of a command) and the latency from publishing a step to the ``cmd_move/stamp`` echo of
its command.
"""

from __future__ import annotations

import json
import time
from collections import deque
from collections.abc import Sequence
from typing import Any

import numpy as np
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import OccupancyGrid, Odometry
from numpy.typing import NDArray
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import LaserScan, PointCloud2
from std_msgs.msg import Header, String, UInt8
from std_srvs.srv import SetBool, Trigger

from sango_msgs_py import MessageError, names
from sango_msgs_py.commands import move_from_msg, move_stamp_from_msg
from sango_msgs_py.episode import episode_to_msg
from sango_msgs_py.grid_map import map_to_msg
from sango_msgs_py.obstacles import obstacles_to_msg
from sango_msgs_py.odom import goal_to_msg, odom_to_msg, odom_transform
from sango_msgs_py.parameters import (
    ParameterStartError,
    ParameterTable,
    nested,
    specs_from_dataclass,
)
from sango_msgs_py.qos import profile_for
from sango_msgs_py.runtime import (
    NodeStartError,
    WarnThrottle,
    run_node,
    serve_matched,
    steady_timer,
)
from sango_msgs_py.scan import scan_to_msg
from sango_msgs_py.stamps import NS_PER_S, to_stamp
from sango_policy.metrics import summarise
from sango_policy.world import EpisodeMeter
from sango_sim.actions import STAY
from sango_sim.config import SimConfig
from sango_sim.errors import SimError
from sango_sim.params import from_dict
from sango_sim.scenarios import get_scenario
from sango_sim.simulator import Simulator
from sango_sim.warmup import cache_dir, kernel_stats
from sango_sim_ros.config import SimNodeConfig

WARN_EVERY_S = 2.0
START_TRIES = 10
"""Seeds an episode start tries before the node pauses (a world that places no start, goal
or crowd for this many seeds in a row)."""
UNANSWERED_KEPT = 50
STATS_WINDOW = 10_000
"""loop_stats' latency and step-time percentiles are over this many recent cycles (a
list of every cycle since a resume grew without limit and made each report slower)."""


def episode_messages(sim: Simulator, stamp_ns: int) -> tuple[OccupancyGrid, PoseStamped]:
    """``map`` and ``goal_pose`` of the simulator's episode, stamped ``stamp_ns``."""
    return (
        map_to_msg(sim.grid.cells, sim.grid.resolution_m, stamp_ns),
        goal_to_msg(sim.goal_xy, stamp_ns),
    )


def state_messages(
    sim: Simulator, vel_xy: NDArray[np.float64], stamp_ns: int
) -> tuple[Odometry, LaserScan, PointCloud2]:
    """``odom``, ``scan`` and ``obstacles`` of the simulator's current step."""
    return (
        odom_to_msg(sim.agent_xy, vel_xy, stamp_ns),
        scan_to_msg(
            sim.last_scan, sim.config.lidar.range_m, stamp_ns, scan_time_s=sim.config.dt_s
        ),
        obstacles_to_msg(sim.crowd.pos, sim.crowd.vel, sim.crowd.radius_m, stamp_ns),
    )


def _tf_publisher(node: Node) -> tuple[Any, Any]:
    """A ``/tf`` publisher (map -> base_link, for RViz) where tf2_msgs is installed (full ROS
    installs; the PyPI route has no tf2_msgs), else (None, None)."""
    try:
        from tf2_msgs.msg import TFMessage
    except ImportError:
        return None, None
    return node.create_publisher(TFMessage, "/tf", 10), TFMessage


class SimNode(Node):
    """The simulator as a ROS 2 node (see the module docstring for its interface)."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(names.SIM_NODE, **kwargs)
        self.node_params = ParameterTable(
            specs_from_dataclass(SimNodeConfig),
            lambda v: from_dict(SimNodeConfig, nested(v)),
            self._node_config_changed,
        )
        try:
            self.cfg: SimNodeConfig = self.node_params.declare(self)
            scenario = get_scenario(self.cfg.scenario).config
            self.sim_params = ParameterTable(
                specs_from_dataclass(SimConfig, scenario),
                lambda v: from_dict(SimConfig, nested(v)),
                self._sim_config_changed,
                check=self._check_sim_config,
            )
            self.sim_cfg: SimConfig = self.sim_params.declare(self)
        except ParameterStartError as exc:
            raise NodeStartError(str(exc)) from None
        self.executor_kind = self.cfg.executor
        self._warn = WarnThrottle(self.get_logger(), WARN_EVERY_S)
        self._pending_sim_cfg: SimConfig | None = None
        self.next_seed = self.cfg.seed + 1
        try:
            self.world = self._build_world()
        except SimError as exc:  # a world the parameters cannot place a start, goal or crowd in
            raise NodeStartError(str(exc)) from None
        self.episode = 0
        self.episode_seed = self.cfg.seed
        self.episodes_done = 0
        self.dt_ns = round(self.sim_cfg.dt_s * NS_PER_S)
        self.clock_ns = 0
        self.need_reset = False
        self.paused_at: float | None = None  # monotonic time the sim last paused
        self._running = False
        self.running = self.cfg.autostart
        self.state_published = False  # the current step's state is out; a command may come
        self.fresh_move: int | None = None
        self.echoed = False  # the policy echoed the stamp of the step that is out
        self.answer_locked = False  # its answer came with the echo: later commands ignored
        self.publish_wall_ns = 0
        self.unanswered: dict[int, int] = {}  # stamp -> wall ns it was published, recent steps
        self.reset_began = time.monotonic()
        self._reset_stats()

        p = self.create_publisher
        self.pub_odom = p(Odometry, names.ODOM, profile_for(names.ODOM))
        self.pub_scan = p(LaserScan, names.SCAN, profile_for(names.SCAN))
        self.pub_obstacles = p(PointCloud2, names.OBSTACLES, profile_for(names.OBSTACLES))
        self.pub_map = p(OccupancyGrid, names.MAP, profile_for(names.MAP))
        self.pub_goal = p(PoseStamped, names.GOAL_POSE, profile_for(names.GOAL_POSE))
        self.pub_episode = p(String, names.EPISODE, profile_for(names.EPISODE))
        self.pub_stats = p(String, names.LOOP_STATS, profile_for(names.LOOP_STATS))
        self.pub_clock = p(Clock, names.CLOCK, 10) if self.cfg.publish_clock else None
        self.pub_tf, self._tf_type = _tf_publisher(self)
        self.create_subscription(UInt8, names.CMD_MOVE, self._on_move, profile_for(names.CMD_MOVE))
        self.create_subscription(
            Header, names.CMD_MOVE_STAMP, self._on_move_stamp, profile_for(names.CMD_MOVE_STAMP)
        )
        self.create_service(Trigger, names.RESET_SERVICE, self._on_reset)
        self.create_service(SetBool, names.PAUSE_SERVICE, self._on_pause)
        serve_matched(self)
        self.timer = steady_timer(self, 1.0 / self.cfg.rate_hz, self._on_tick)
        steady_timer(self, 1.0, self._publish_stats)
        self._publish_episode_start()
        self.get_logger().info(
            f"{self.cfg.scenario}: {self.world.sim.grid.shape[1]}x{self.world.sim.grid.shape[0]}"
            f" cells, {self.world.sim.crowd.n} people, {self.cfg.rate_hz:g} Hz"
            + (", lockstep" if self.cfg.step_on_command else "")
            + ("" if self.running else ", paused until ~/pause false")
        )

    def _build_world(self) -> EpisodeMeter:
        """The first episode's world, its kernels compiled (or loaded) before it is returned,
        with log lines before and after: a cold numba cache takes tens of seconds here."""
        log = self.get_logger()
        log.info(
            f"starting: loading scenario {self.cfg.scenario} (the first start after an "
            "install compiles the numba kernels, ~30 s; `python -m sango_tools.warmup` "
            "does it ahead)"
        )
        t0 = time.monotonic()
        world = EpisodeMeter(self.sim_cfg, seed=self.cfg.seed)
        # A throwaway copy steps once, so the step and metric kernels are compiled now and
        # not on the first step of the loop (which would stall it for seconds).
        probe = EpisodeMeter(self.sim_cfg, seed=self.cfg.seed)
        probe.step(STAY)
        summarise([probe.stats])
        compiled, loaded = kernel_stats()
        how = (
            f"compiled {compiled} numba kernel signatures into {cache_dir()}; "
            "later starts load them"
            if compiled
            else f"{loaded} numba kernel signatures loaded from the cache"
        )
        log.info(f"world ready in {time.monotonic() - t0:.1f} s ({how})")
        return world

    # ------------------------------------------------------------------ parameters
    def _node_config_changed(self, cfg: SimNodeConfig, changed: set[str]) -> None:
        self.cfg = cfg
        if "rate_hz" in changed:
            self.timer.cancel()
            self.destroy_timer(self.timer)
            self.timer = steady_timer(self, 1.0 / cfg.rate_hz, self._on_tick)
        if "seed" in changed:
            self.next_seed = cfg.seed
        self.get_logger().info(f"parameters {sorted(changed)} set")

    def _check_sim_config(self, cfg: SimConfig) -> None:
        """A change is taken only when the next episode can start with it: its world is
        built with the next episode's seed, so that episode will start. (A later seed that
        could not place its start, goal or crowd is reported when it comes,
        :meth:`_start_episode`.)"""
        try:
            Simulator(cfg, seed=self.next_seed)
        except SimError as exc:
            raise ValueError(str(exc)) from None

    def _sim_config_changed(self, cfg: SimConfig, changed: set[str]) -> None:
        self._pending_sim_cfg = cfg
        self.get_logger().info(f"parameters {sorted(changed)} set; they apply at the next episode")

    # ------------------------------------------------------------------ episodes
    def _start_episode(self) -> None:
        self.need_reset = False
        pending, self._pending_sim_cfg = self._pending_sim_cfg, None
        log = self.get_logger()
        started = False
        if pending is not None:
            try:
                self.world = EpisodeMeter(pending, seed=self.next_seed)
                self.sim_cfg = pending
                self.dt_ns = round(self.sim_cfg.dt_s * NS_PER_S)
                started = True
            except SimError as exc:  # checked with the seed that was next when it was set
                log.error(
                    f"the parameters set during the last episode cannot start episode seed "
                    f"{self.next_seed} ({exc}); it starts with the previous ones"
                )
                try:
                    back = self.sim_params.restore(self, self.sim_cfg)
                    if back:
                        log.error(f"parameters set back: {', '.join(back)}")
                except RuntimeError as err:  # the node runs on; its parameters say otherwise
                    log.error(str(err))
        if not started:
            for _ in range(START_TRIES):
                try:
                    self.world.reset(self.next_seed)
                    break
                except SimError as exc:  # this seed placed no start, goal or crowd
                    log.error(f"episode seed {self.next_seed}: {exc}; trying the next seed")
                    self.next_seed += 1
            else:
                # The world is left half reset: nothing steps or is published until an
                # episode starts (the next ~/reset, or ~/pause false, tries the next seeds).
                log.error(f"no episode started in {START_TRIES} seeds: paused")
                self.running = False
                self.need_reset = True
                return
        self.episode += 1
        self.episode_seed = self.next_seed
        self.next_seed += 1
        self.clock_ns += self.dt_ns
        self._publish_episode_start()

    def _publish_episode_start(self) -> None:
        """Latched map and goal of the new episode; its first state goes out next tick."""
        sim = self.world.sim
        self.episode_start_wall = time.monotonic()
        grid_msg, goal_msg = episode_messages(sim, self.clock_ns)
        self.pub_map.publish(grid_msg)
        self.pub_goal.publish(goal_msg)
        self.state_published = False
        self.fresh_move = None

    def _publish_outcome(self, outcome: str) -> None:
        stats = self.world.stats
        record = {
            "episode": self.episode,
            "scenario": self.cfg.scenario,
            "seed": self.episode_seed,
            "outcome": outcome,
            "steps": int(stats.steps),
            # The graph measures episodes without the training reward: no total_reward.
            "metrics": {k: v for k, v in summarise([stats]).items() if k != "total_reward"},
        }
        self.pub_episode.publish(episode_to_msg(record))

    def _finish_episode(self, outcome: str) -> None:
        self.unanswered.pop(self.clock_ns, None)  # a command for the final state is moot
        self.reset_began = time.monotonic()
        self._publish_outcome(outcome)
        self.episodes_done += 1
        self.get_logger().info(
            f"episode {self.episode} (seed {self.episode_seed}): {outcome} after "
            f"{self.world.stats.steps} steps"
        )
        if self.cfg.auto_reset:
            self._start_episode()
        else:
            self.need_reset = True
            self.running = False
        if self.cfg.max_episodes and self.episodes_done >= self.cfg.max_episodes:
            self.running = False
            self.get_logger().info(f"{self.episodes_done} episodes done; paused")
            self._publish_stats()

    # ------------------------------------------------------------------ stepping
    def _on_tick(self) -> None:
        if not self.running:
            return
        if self.need_reset:
            self._start_episode()
            return
        if not self.state_published:
            now = time.monotonic()
            if now - self.episode_start_wall >= self.cfg.episode_start_delay_s:
                self.stat_episode_gap_s += now - max(self.reset_began, self.stats_since)
                self.stat_episodes += 1
                self._publish_state()
            return
        waited_ns = time.monotonic_ns() - self.publish_wall_ns
        if self.cfg.step_on_command and waited_ns < NS_PER_S / self.cfg.rate_hz:
            return  # lockstep: the command steps the world; STAY only after a full period
        self._advance()

    def _advance(self) -> None:
        """Apply the fresh command (or STAY), step the world, publish, end the episode."""
        t0 = time.monotonic_ns()
        move = self.fresh_move if self.fresh_move is not None else STAY
        if self.fresh_move is None:
            self.stat_missed += 1
        else:
            self.stat_commanded += 1
        self.fresh_move = None
        info = self.world.step(move)
        self.stat_steps += 1
        self.clock_ns += self.dt_ns
        self._publish_state()
        self.step_ms.append((time.monotonic_ns() - t0) / 1e6)
        if self.cfg.pause_after_steps and self.stat_steps >= self.cfg.pause_after_steps:
            self.running = False
            self._publish_stats()
        if info.reached_goal:
            self._finish_episode("goal")
        elif info.timeout:
            self._finish_episode("timeout")

    def _publish_state(self) -> None:
        sim = self.world.sim
        ns = self.clock_ns
        odom, scan, obstacles = state_messages(sim, sim.agent_vel, ns)
        self.publish_wall_ns = time.monotonic_ns()
        self.echoed = False
        self.answer_locked = False
        self.unanswered[ns] = self.publish_wall_ns
        while len(self.unanswered) > UNANSWERED_KEPT:
            del self.unanswered[next(iter(self.unanswered))]
        self.pub_odom.publish(odom)
        if self.pub_tf is not None:
            self.pub_tf.publish(self._tf_type(transforms=[odom_transform(odom)]))
        self.pub_scan.publish(scan)
        self.pub_obstacles.publish(obstacles)
        if self.pub_clock is not None:
            self.pub_clock.publish(Clock(clock=to_stamp(ns)))
        self.state_published = True

    # ------------------------------------------------------------------ commands
    def _on_move(self, msg: UInt8) -> None:
        try:
            move = move_from_msg(msg)
        except MessageError as exc:
            self._warn("cmd_move", f"ignored: {exc}")
            return
        if not self.state_published:
            return  # between episodes: no step to answer
        if self.echoed:
            # The step was answered: its command is the move that came with the echo (just
            # before it, or just after when the echo overtook it). Later commands without an
            # echo, such as the policy's watchdog STAY while the sim is paused or slow, do
            # not replace it. A STAY is never locked in: the watchdog's can come just before
            # the answer and the echo overtake that answer, so a move after it still counts.
            if self.answer_locked:
                return
            self.answer_locked = move != STAY
        self.fresh_move = move  # also while paused: it answers the step that is out
        # Lockstep steps on the policy's answer: with a cmd_move/stamp echo publisher, the
        # answer is the command that comes with the echo of this step (a watchdog STAY sent
        # before the policy saw the step has none); without one, any command.
        if (
            self.cfg.step_on_command
            and self.running
            and (self.echoed or self.count_publishers(names.CMD_MOVE_STAMP) == 0)
        ):
            self._advance()

    def _on_move_stamp(self, msg: Header) -> None:
        ns = move_stamp_from_msg(msg)
        sent = self.unanswered.pop(ns, None)
        if sent is None:
            return  # not a step of this run (or answered twice)
        self.latencies_ms.append((time.monotonic_ns() - sent) / 1e6)
        if ns != self.clock_ns:
            self.stat_late += 1  # answered after the next step was out
            return
        self.echoed = True
        self.answer_locked = self.fresh_move is not None and self.fresh_move != STAY
        if self.cfg.step_on_command and self.running and self.fresh_move is not None:
            self._advance()  # the command came first (the usual order)

    # ------------------------------------------------------------------ services
    def _on_reset(self, request: Trigger.Request, response: Trigger.Response) -> Any:
        self.reset_began = time.monotonic()
        if self.world.stats.steps and not self.need_reset:  # not already reported as ended
            self._publish_outcome("reset")
        self._start_episode()
        response.success = not self.need_reset
        response.message = (
            f"episode {self.episode}, seed {self.episode_seed}"
            if response.success
            else f"no episode could start (seeds up to {self.next_seed - 1}): see the log"
        )
        return response

    def _on_pause(self, request: SetBool.Request, response: SetBool.Response) -> Any:
        if request.data:
            self.running = False
            self._publish_stats()
        else:
            # A command that answered the last step before the pause still applies to it.
            self._reset_stats()
            self.running = True
            if self.cfg.max_episodes and self.episodes_done >= self.cfg.max_episodes:
                self.episodes_done = 0
        response.success = True
        response.message = "paused" if request.data else "running"
        return response

    @property
    def running(self) -> bool:
        """Whether the sim steps; a pause stops its statistics' clock too (loop_stats)."""
        return self._running

    @running.setter
    def running(self, value: bool) -> None:
        if self._running and not value:
            self.paused_at = time.monotonic()
        elif value:
            self.paused_at = None
        self._running = value

    # ------------------------------------------------------------------ statistics
    def _reset_stats(self) -> None:
        self.stat_steps = 0
        self.stat_missed = 0
        self.stat_commanded = 0
        self.stat_late = 0
        self.unanswered.clear()
        self.latencies_ms: deque[float] = deque(maxlen=STATS_WINDOW)
        self.step_ms: deque[float] = deque(maxlen=STATS_WINDOW)
        self.stats_since = time.monotonic()
        self.stat_episode_gap_s = 0.0
        self.stat_episodes = 0

    def loop_stats(self) -> dict[str, Any]:
        lat = np.asarray(self.latencies_ms)
        # Paused, the rates are those of the run up to the pause: every report after it says
        # the same (a reader may see only a later one).
        until = self.paused_at if self.paused_at is not None else time.monotonic()
        wall = max(1e-9, until - self.stats_since)
        return {
            "steps": self.stat_steps,
            "missed": self.stat_missed,
            "commanded": self.stat_commanded,
            "late": self.stat_late,
            "echoed": int(lat.size),
            "p50_ms": float(np.percentile(lat, 50)) if lat.size else None,
            "p99_ms": float(np.percentile(lat, 99)) if lat.size else None,
            "max_ms": float(lat.max()) if lat.size else None,
            "rate_hz": self.stat_steps / max(1e-9, wall - self.stat_episode_gap_s),
            "wall_rate_hz": self.stat_steps / wall,
            "episodes_started": self.stat_episodes,
            "step_p50_ms": float(np.percentile(self.step_ms, 50)) if self.step_ms else None,
            "step_p99_ms": float(np.percentile(self.step_ms, 99)) if self.step_ms else None,
            "running": self.running,
            "episode": self.episode,
            "episodes_done": self.episodes_done,
            "executor": self.executor_kind,
            "subscribers": self._subscribers(),
        }

    def _subscribers(self) -> dict[str, int]:
        """How many subscriptions each of the sim's state and episode publishers has matched
        (its own end of each match), as ``~/matched`` answers too (runtime.serve_matched)."""
        pubs = [self.pub_odom, self.pub_scan, self.pub_obstacles, self.pub_map, self.pub_goal,
                self.pub_episode, self.pub_clock]  # fmt: skip
        return {p.topic_name: p.get_subscription_count() for p in pubs if p is not None}

    def _publish_stats(self) -> None:
        self.pub_stats.publish(String(data=json.dumps(self.loop_stats())))


def main(args: Sequence[str] | None = None) -> int:
    return run_node(SimNode, names.SIM_NODE, args)


if __name__ == "__main__":
    raise SystemExit(main())
