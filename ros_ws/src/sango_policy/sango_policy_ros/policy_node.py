"""``policy_node``: the trained SANGO policy choosing king's moves from topics.

For each step (``scan``, ``odom`` and ``obstacles`` with one stamp, plus ``groups`` with the
same stamp when grouping is on) it builds the observation with the same core function as
the Gymnasium env (:mod:`sango_policy.node_observation`), runs the model and publishes
``cmd_move`` (std_msgs/UInt8), its ``cmd_move/stamp`` echo (the step's stamp) and, when
``publish_cmd_vel``, a ``cmd_vel`` Twist along the move.

Faults: inputs older than ``input_timeout_s`` -> STAY at ``watchdog_hz``; no ``groups``
publisher, or no groups for a step within ``groups_timeout_s`` -> the step is decided
with no groups (people count as individuals), logged, until groups arrive again; malformed
messages are dropped with a throttled warning. ``policy:=greedy`` runs a scan-checked
straight-to-the-waypoint fallback instead of a model; without a model file the node refuses
to start unless it is given.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any

import rclpy
from geometry_msgs.msg import PoseStamped, Twist
from nav_msgs.msg import OccupancyGrid, Odometry
from rclpy.node import Node
from sensor_msgs.msg import LaserScan, PointCloud2
from std_msgs.msg import Header, UInt8

from sango_msgs_py import MessageError, names
from sango_msgs_py.commands import move_stamp_to_msg, move_to_msg, move_to_twist
from sango_msgs_py.grid_map import MapData, map_from_msg
from sango_msgs_py.groups import GroupsData, groups_from_msg
from sango_msgs_py.obstacles import Obstacles, obstacles_from_msg
from sango_msgs_py.odom import GoalData, OdomData, goal_from_msg, odom_from_msg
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
    executor_param,
    run_node,
    serve_matched,
    steady_timer,
)
from sango_msgs_py.scan import ScanData, scan_from_msg
from sango_policy.agents.greedy import greedy_move
from sango_policy.errors import PolicyError
from sango_policy.node_observation import StaticWorld, node_observation_input
from sango_policy.observation import (
    ObservationConfig,
    ObservationInput,
    build_observation,
    observation_space,
)
from sango_sim.actions import STAY
from sango_sim.config import AgentConfig, LidarConfig
from sango_sim.params import from_dict, param, validate_fields
from sango_sim.scenarios import SCENARIOS, get_scenario

WARN_EVERY_S = 2.0
POLICIES = ("ppo", "greedy")
INPUTS = ("map", "goal_pose", "scan", "odom", "obstacles", "groups")
LATCHED = ("map", "goal_pose")  # one message per episode: old is normal


@dataclass(frozen=True)
class PolicyNodeConfig:
    """The policy node's settings (the observation's sizes are ObservationConfig's)."""

    policy: str = param(
        "ppo",
        "ppo (a trained model) or greedy (fallback, no model needed)",
        choices=POLICIES,
        read_only=True,
    )
    scenario: str = param(
        "env-1",
        "scenario whose shipped model runs (sango_policy.models)",
        choices=tuple(SCENARIOS),
        read_only=True,
    )
    grouping: bool = param(
        True,
        "SANGO with groups; false runs the without-grouping model and ignores the groups topic",
        read_only=True,
    )
    model_path: str = param("", "model zip to run instead of the shipped one", read_only=True)
    input_timeout_s: float = param(
        1.0,
        "publish STAY when the newest complete step is older "
        "than this (must exceed the sim's step period)",
        low=0.0,
        low_open=True,
    )
    groups_timeout_s: float = param(
        0.25,
        "decide a step without groups when its groups have not arrived after this long",
        low=0.0,
    )
    watchdog_hz: float = param(
        10.0,
        "rate of the stale-input and groups-timeout checks",
        low=0.0,
        low_open=True,
        high=1000.0,
        read_only=True,
    )
    view_range_m: float = param(
        LidarConfig().view_range_m,
        "people within this distance are in the local view (the sim's lidar.view_range_m)",
        low=0.0,
        low_open=True,
    )
    publish_cmd_vel: bool = param(
        False, "also publish cmd_vel (geometry_msgs/Twist) along each move", read_only=True
    )
    cmd_vel_speed_mps: float = param(0.5, "cmd_vel speed of a move", low=0.0)
    greedy_clearance_m: float = param(
        0.6, "greedy: a direction is free when its scan cone reads farther than this", low=0.0
    )
    executor: str = executor_param()

    def __post_init__(self) -> None:
        validate_fields(self)


def decoded_observation_input(
    static: StaticWorld,
    scan: ScanData,
    odom: OdomData,
    obstacles: Obstacles,
    groups: GroupsData | None,
    view_range_m: float,
    lookahead_m: float,
    step_m: float = 0.0,
    dt_s: float = 0.0,
) -> ObservationInput:
    """The observation input of one step from its decoded messages (what the node acts on)."""
    return node_observation_input(
        static,
        agent_xy=odom.xy,
        agent_vel=odom.vel_xy,
        scan=scan.ranges,
        scan_angle_min=scan.angle_min,
        people_xy=obstacles.xy,
        people_vel=obstacles.vel,
        groups=groups.groups if groups is not None else [],
        member_xy=groups.member_xy if groups is not None else [],
        view_range_m=view_range_m,
        lookahead_m=lookahead_m,
        step_m=step_m,
        dt_s=dt_s,
    )


def _build_config(values: dict[str, Any]) -> PolicyNodeConfig:
    return from_dict(PolicyNodeConfig, nested(values))


def _build_observation(values: dict[str, Any]) -> ObservationConfig:
    return from_dict(ObservationConfig, nested(values, prefix="observation."))


class PolicyNode(Node):
    """The SANGO policy as a ROS 2 node (see the module docstring)."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(names.POLICY_NODE, **kwargs)
        self.params = ParameterTable(
            specs_from_dataclass(PolicyNodeConfig), _build_config, self._config_changed
        )
        try:
            self.cfg = self.params.declare(self)
            self.model_path = self._model_path()
            # The observation.* parameters default to what the model was trained with; a
            # value that differs from it would feed the model inputs it has never seen.
            trained = self._trained_observation()
            self.obs_params = ParameterTable(
                specs_from_dataclass(
                    ObservationConfig,
                    trained,
                    prefix="observation.",
                    read_only=_all_names(ObservationConfig),
                ),
                _build_observation,
            )
            self.obs_cfg: ObservationConfig = self.obs_params.declare(self)
            self._check_observation(trained)
            # The waypoint path keeps the robot's clearance from walls, as in the simulator;
            # the `moves` entry needs the robot's move length (step_cells x the map's cell).
            scenario = get_scenario(self.cfg.scenario).config
            agent = scenario.agent
            self.dt_s = scenario.dt_s  # the step period when a scan does not carry it
            mirrored = [
                s
                for s in specs_from_dataclass(AgentConfig, agent, prefix="agent.")
                if s.name in ("agent.clearance_m", "agent.step_cells")
            ]
            self.agent_params = ParameterTable(
                mirrored,
                lambda v: (float(v["agent.clearance_m"]), int(v["agent.step_cells"])),
                self._agent_changed,
            )
            self.clearance_m, self.step_cells = self.agent_params.declare(self)
        except ParameterStartError as exc:
            raise NodeStartError(str(exc)) from None
        self.executor_kind = self.cfg.executor
        self._warn = WarnThrottle(self.get_logger(), WARN_EVERY_S)
        self.model, self.policy_label = self._load_policy()
        self.map: MapData | None = None
        self.goal: GoalData | None = None
        self.scan: ScanData | None = None
        self.odom: OdomData | None = None
        self.obstacles: Obstacles | None = None
        self.groups: GroupsData | None = None
        self.received: dict[str, float] = {}  # input -> wall time of its newest good message
        self.static: StaticWorld | None = None
        self.static_key: tuple[Any, ...] = ()
        self.last_decided_ns = -1
        self.last_complete_wall: float | None = None
        self.pending_since: float | None = None
        self.without_groups = ""  # why steps are decided without groups ("" when they are not)
        qos = profile_for
        self.pub_move = self.create_publisher(UInt8, names.CMD_MOVE, qos(names.CMD_MOVE))
        self.pub_stamp = self.create_publisher(
            Header, names.CMD_MOVE_STAMP, qos(names.CMD_MOVE_STAMP)
        )
        self.pub_vel = (
            self.create_publisher(Twist, names.CMD_VEL, qos(names.CMD_VEL))
            if self.cfg.publish_cmd_vel
            else None
        )
        serve_matched(self)
        sub = self.create_subscription
        sub(OccupancyGrid, names.MAP, self._on_map, qos(names.MAP))
        sub(PoseStamped, names.GOAL_POSE, self._on_goal, qos(names.GOAL_POSE))
        sub(LaserScan, names.SCAN, self._on_scan, qos(names.SCAN))
        sub(Odometry, names.ODOM, self._on_odom, qos(names.ODOM))
        sub(PointCloud2, names.OBSTACLES, self._on_obstacles, qos(names.OBSTACLES))
        if self.cfg.grouping:
            sub(PointCloud2, names.GROUPS, self._on_groups, qos(names.GROUPS))
        steady_timer(self, 1.0 / self.cfg.watchdog_hz, self._on_watchdog)
        self.get_logger().info(
            f"policy {self.policy_label}, grouping {'on' if self.cfg.grouping else 'off'}"
        )

    # ------------------------------------------------------------------ setup
    def _model_path(self) -> str:
        """The model zip the node runs ("" for the greedy policy)."""
        if self.cfg.policy == "greedy":
            return ""
        from sango_policy.models import models_dir, shipped_model_path

        path = self.cfg.model_path or shipped_model_path(self.cfg.scenario, self.cfg.grouping)
        if not path:
            mode = "grouping" if self.cfg.grouping else "nogrouping"
            raise NodeStartError(
                f"no trained model for scenario {self.cfg.scenario} ({mode}) in {models_dir()}; "
                "pass model_path:=FILE.zip, or policy:=greedy for the fallback policy"
            )
        return str(path)

    def _trained_observation(self) -> ObservationConfig:
        if not self.model_path:
            return ObservationConfig()
        from sango_policy.agents.ppo import model_observation_config

        try:
            return model_observation_config(self.model_path)
        except PolicyError as exc:
            raise NodeStartError(str(exc)) from None

    def _check_observation(self, trained: ObservationConfig) -> None:
        if not self.model_path:
            return
        have, want = asdict(self.obs_cfg), asdict(trained)
        diff = [f"observation.{k}={have[k]!r} (trained: {want[k]!r})" for k in have
                if have[k] != want[k]]  # fmt: skip
        if diff:
            raise NodeStartError(
                f"{self.model_path}: the model was trained with another observation: "
                + ", ".join(diff)
                + "; leave these parameters unset to use the model's"
            )

    def _load_policy(self) -> tuple[Any, str]:
        if not self.model_path:
            return None, "greedy"
        from sango_policy.agents.ppo import load_model

        try:
            model = load_model(self.model_path, observation_space(self.obs_cfg, self.cfg.grouping))
        except PolicyError as exc:
            raise NodeStartError(str(exc)) from None
        return model, self.model_path

    def _agent_changed(self, values: tuple[float, int], changed: set[str]) -> None:
        clearance_m, self.step_cells = values
        if clearance_m != self.clearance_m:
            self.clearance_m = clearance_m
            self.static = None  # re-plan the path with the new clearance

    def _config_changed(self, cfg: PolicyNodeConfig, _: set[str]) -> None:
        self.cfg = cfg

    # ------------------------------------------------------------------ inputs
    def _decode(self, what: str, fn: Any, msg: Any) -> Any:
        try:
            data = fn(msg)
        except MessageError as exc:
            self._warn(what, f"ignored {what}: {exc}")
            return None
        self.received[what] = time.monotonic()
        return data

    def _on_map(self, msg: OccupancyGrid) -> None:
        if (grid := self._decode("map", map_from_msg, msg)) is not None:
            self.map = grid
            self._prepare()

    def _on_goal(self, msg: PoseStamped) -> None:
        if (goal := self._decode("goal_pose", goal_from_msg, msg)) is not None:
            self.goal = goal
            self._prepare()
            self._try_decide()

    def _prepare(self) -> None:
        """Plan the new episode's waypoint field as soon as its map and goal are here (the
        sim node leaves ``episode_start_delay_s`` before the episode's first step)."""
        if self.map is None or self.goal is None or self.goal.stamp_ns != self.map.stamp_ns:
            return
        if self.scan is not None:
            try:
                self._static_world(self.scan.ranges.size, self.scan.range_max_m)
            except Exception as exc:  # a map and scan that do not fit together
                if not rclpy.ok():
                    raise
                self._warn.failed("map", "map not prepared", exc)

    def _on_scan(self, msg: LaserScan) -> None:
        if (scan := self._decode("scan", scan_from_msg, msg)) is not None:
            self.scan = scan
            self._try_decide()

    def _on_odom(self, msg: Odometry) -> None:
        if (odom := self._decode("odom", odom_from_msg, msg)) is not None:
            self.odom = odom
            self._try_decide()

    def _on_obstacles(self, msg: PointCloud2) -> None:
        if (obs := self._decode("obstacles", obstacles_from_msg, msg)) is not None:
            self.obstacles = obs
            self._try_decide()

    def _on_groups(self, msg: PointCloud2) -> None:
        if (groups := self._decode("groups", groups_from_msg, msg)) is None:
            return
        self.groups = groups
        if self.without_groups:
            self.get_logger().info("groups are back; deciding with groups again")
            self.without_groups = ""
        self._try_decide()

    # ------------------------------------------------------------------ deciding
    def _complete_step(self) -> int | None:
        """The stamp of a step whose scan, odom and obstacles are all here and undecided."""
        s, o, ob = self.scan, self.odom, self.obstacles
        if s is None or o is None or ob is None:
            return None
        if not (s.stamp_ns == o.stamp_ns == ob.stamp_ns) or o.stamp_ns == self.last_decided_ns:
            return None
        return o.stamp_ns

    def _try_decide(self) -> None:
        stamp = self._complete_step()
        if stamp is None:
            return
        self.last_complete_wall = time.monotonic()
        if self.map is None or self.goal is None or self.goal.stamp_ns != self.map.stamp_ns:
            self._warn("episode", "waiting for the map and goal_pose of the current episode")
            return
        if not self.cfg.grouping:
            self._decide(stamp, None)
        elif self.groups is not None and self.groups.stamp_ns == stamp:
            self._decide(stamp, self.groups)
        elif self.without_groups or self.count_publishers(names.GROUPS) == 0:
            if not self.without_groups:
                self.without_groups = "no node publishes groups"
                self.get_logger().warning(
                    "no node publishes groups (grouping node gone?): people count as "
                    "individuals until groups arrive"
                )
            self._decide(stamp, None)
        elif self.pending_since is None:
            self.pending_since = time.monotonic()  # the watchdog decides after the timeout

    def _static_world(self, n_beams: int, range_m: float) -> StaticWorld:
        """The grid, ray caster and flow field of the current map and goal (cached)."""
        assert self.map is not None and self.goal is not None
        key = (self.map.stamp_ns, tuple(self.goal.xy), n_beams, range_m)
        if self.static is None or key != self.static_key:
            self.static = StaticWorld(
                self.map.cells,
                self.map.resolution_m,
                self.goal.xy,
                n_beams,
                range_m,
                self.clearance_m,
                reuse=self.static,
            )
            self.static_key = key
        return self.static

    def _decide(self, stamp: int, groups: GroupsData | None) -> None:
        self.pending_since = None
        self.last_decided_ns = stamp
        scan, odom, obs = self.scan, self.odom, self.obstacles
        assert scan is not None and odom is not None and obs is not None
        try:
            static = self._static_world(scan.ranges.size, scan.range_max_m)
            inp = decoded_observation_input(
                static,
                scan,
                odom,
                obs,
                groups,
                self.cfg.view_range_m,
                self.obs_cfg.waypoint_lookahead_m,
                self.step_cells * (self.map.resolution_m if self.map is not None else 0.0),
                scan.scan_time_s or self.dt_s,
            )
            if self.model is None:
                move = greedy_move(inp, scan.range_max_m, self.cfg.greedy_clearance_m)
            else:
                ob = build_observation(inp, self.obs_cfg, self.cfg.grouping)
                action, _ = self.model.predict(ob, deterministic=True)
                move = int(action)
        except Exception as exc:  # inputs that do not fit together: the node goes on
            if not rclpy.ok():
                raise  # stopping: run_node ends the spin
            self._warn.failed("decide", f"step {stamp} not decided", exc)
            return
        self._publish(move, stamp)

    def _publish(self, move: int, stamp: int | None) -> None:
        self.pub_move.publish(move_to_msg(move))
        if stamp is not None:
            self.pub_stamp.publish(move_stamp_to_msg(stamp))
        if self.pub_vel is not None:
            self.pub_vel.publish(move_to_twist(move, self.cfg.cmd_vel_speed_mps))

    def _on_watchdog(self) -> None:
        now = time.monotonic()
        if self.pending_since is not None and now - self.pending_since > self.cfg.groups_timeout_s:
            stamp = self._complete_step()
            self.pending_since = None
            if stamp is not None:
                self.without_groups = "groups timed out"
                self.get_logger().warning(
                    f"no groups within {self.cfg.groups_timeout_s:g} s: people count as "
                    "individuals until groups arrive"
                )
                self._decide(stamp, None)
        last = self.last_complete_wall
        if last is None or now - last > self.cfg.input_timeout_s:
            age = "none yet" if last is None else f"{now - last:.1f} s ago"
            self._warn(
                "stale",
                f"inputs stale (last complete step: {age}): {self._stale_inputs(now)}: "
                "publishing STAY",
            )
            self._publish(STAY, None)

    def _stale_inputs(self, now: float) -> str:
        """Which inputs a decision waits for (none received, or the newest older than
        ``input_timeout_s``; map and goal_pose only when missing) and how old each is."""
        inputs = [n for n in INPUTS if n != "groups" or self.cfg.grouping]

        def age(name: str) -> str:
            t = self.received.get(name)
            return "none received" if t is None else f"newest {now - t:.1f} s old"

        def waiting(name: str) -> bool:
            t = self.received.get(name)
            return t is None or (name not in LATCHED and now - t > self.cfg.input_timeout_s)

        wait = [n for n in inputs if waiting(n)]
        have = ", ".join(f"{n} ({age(n)})" for n in inputs if n not in wait)
        if wait:
            text = "waiting for " + ", ".join(f"{n} ({age(n)})" for n in wait)
        elif (
            self.goal is not None
            and self.map is not None
            and (self.goal.stamp_ns != self.map.stamp_ns)
        ):
            text = "waiting for the map and goal_pose of one episode"
        else:
            text = "waiting for scan, odom and obstacles with one stamp"
        return text + (f"; have {have}" if have else "")


def _all_names(cls: type) -> list[str]:
    return [s.name for s in specs_from_dataclass(cls, prefix="observation.")]


def main(args: Sequence[str] | None = None) -> int:
    return run_node(PolicyNode, names.POLICY_NODE, args)


if __name__ == "__main__":
    raise SystemExit(main())
