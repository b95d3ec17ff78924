"""``grouping_node``: DBSCAN groups of the people near the robot, for the policy and RViz.

Subscribes ``obstacles`` and ``odom``; for each step (an obstacles message and the odom with
the same stamp, or within ``sync_slop_s``) runs :class:`sango_grouping.GroupTracker` with
the stamp as time, and publishes ``groups`` (stamped like the step) and ``groups/markers``.
Every GroupingConfig field is a parameter; a change rebuilds the tracker (memory is lost).
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import rclpy
from nav_msgs.msg import Odometry
from numpy.typing import NDArray
from rclpy.node import Node
from sensor_msgs.msg import PointCloud2
from visualization_msgs.msg import MarkerArray

from sango_grouping import Group, GroupingConfig, GroupTracker
from sango_msgs_py import MessageError, names
from sango_msgs_py.groups import groups_to_msg
from sango_msgs_py.markers import group_markers
from sango_msgs_py.obstacles import Obstacles, obstacles_from_msg, obstacles_to_msg
from sango_msgs_py.odom import OdomData, odom_from_msg
from sango_msgs_py.parameters import (
    ParameterStartError,
    ParameterTable,
    specs_from_dataclass,
)
from sango_msgs_py.qos import profile_for
from sango_msgs_py.runtime import (
    NodeStartError,
    WarnThrottle,
    executor_param,
    run_node,
    serve_matched,
)
from sango_msgs_py.stamps import NS_PER_S
from sango_sim.params import param, validate_fields

WARN_EVERY_S = 2.0


@dataclass(frozen=True)
class GroupingNodeConfig:
    """The grouping node's own settings (DBSCAN's are GroupingConfig's)."""

    marker_lifetime_s: float = param(
        1.0,
        "RViz markers vanish this long after the last update (0: never, the ROS convention; "
        "at most a ROS duration's 2^31 - 1 s)",
        low=0.0,
        high=float(2**31 - 1),
    )
    sync_slop_s: float = param(
        0.0,
        "largest stamp difference between obstacles and odom of "
        "one step (0: equal stamps, as the sim node sends)",
        low=0.0,
    )
    executor: str = executor_param()

    def __post_init__(self) -> None:
        validate_fields(self)


def group_step(
    tracker: GroupTracker,
    obstacles: Obstacles,
    agent_xy: NDArray[np.float64],
    t_s: float,
    time_went_back: Callable[[str], None] | None = None,
) -> tuple[list[Group], NDArray[np.float64]]:
    """One tracker update on decoded obstacles: (groups, people positions indexed by id).

    The tracker's member indices are rows of its input, so people are placed at the row of
    their id (rows without a person are NaN and skipped): members are person ids, and a
    person keeps its id when the message order changes. The decoder
    (``obstacles_from_msg``) bounds the ids (``sango_msgs_py.limits.MAX_PERSON_ID``), so the
    array they index stays small.
    """
    ids = obstacles.ids
    size = int(ids.max()) + 1 if len(ids) else 0
    if np.array_equal(ids, np.arange(size)):
        xy, vel = obstacles.xy, obstacles.vel
    else:
        xy = np.full((size, 2), np.nan)
        vel = np.full((size, 2), np.nan)
        xy[ids], vel[ids] = obstacles.xy, obstacles.vel
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", RuntimeWarning)  # NaN gaps are expected, not said
        groups = tracker.update(xy, vel, agent_xy, t_s)
    for w in caught:  # the tracker forgot its groups: said (``time_went_back``), not hidden
        if "time went back" in str(w.message):
            if time_went_back is not None:
                time_went_back(str(w.message))
        elif not issubclass(w.category, RuntimeWarning):  # not ours to hide
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    return groups, xy


def warm_up(cfg: GroupingConfig, marker_lifetime_s: float) -> None:
    """One step of made-up people through the node's whole path (decode, group, encode), on
    a tracker of its own: the compiled kernels load from their cache now, not on the first
    real step, which would otherwise wait a fraction of a second with its inputs queueing
    (and a bag played fast would overflow the subscriptions' queues)."""
    xy = np.array([[0.5, 0.0], [0.0, 0.5], [-0.5, 0.0], [4.0, 4.0]])
    obstacles = obstacles_from_msg(obstacles_to_msg(xy, np.zeros_like(xy), 0.3, 0))
    tracker = GroupTracker(cfg)
    groups, people = group_step(tracker, obstacles, np.zeros(2), 0.0)
    groups_to_msg(groups, 0, lambda g: people[list(g.members)] if g.visible else None)
    group_markers(groups, tracker.previous, 0, marker_lifetime_s)


class GroupingNode(Node):
    """DBSCAN grouping as a ROS 2 node (see the module docstring)."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(names.GROUPING_NODE, **kwargs)
        self.node_params = ParameterTable(
            specs_from_dataclass(GroupingNodeConfig),
            lambda v: GroupingNodeConfig(**v),
            self._node_config_changed,
        )
        self.grouping_params = ParameterTable(
            specs_from_dataclass(GroupingConfig),
            lambda v: GroupingConfig(**v),
            self._grouping_config_changed,
        )
        try:
            self.cfg: GroupingNodeConfig = self.node_params.declare(self)
            self.tracker = GroupTracker(self.grouping_params.declare(self))
        except ParameterStartError as exc:
            raise NodeStartError(str(exc)) from None
        self.executor_kind = self.cfg.executor
        self._warn = WarnThrottle(self.get_logger(), WARN_EVERY_S)
        warm_up(self.tracker.config, self.cfg.marker_lifetime_s)
        self.obstacles: Obstacles | None = None
        self.odom: OdomData | None = None
        self.last_done_ns = -1
        self.pub_groups = self.create_publisher(
            PointCloud2, names.GROUPS, profile_for(names.GROUPS)
        )
        self.pub_markers = self.create_publisher(
            MarkerArray, names.GROUP_MARKERS, profile_for(names.GROUP_MARKERS)
        )
        serve_matched(self)
        self.create_subscription(
            PointCloud2, names.OBSTACLES, self._on_obstacles, profile_for(names.OBSTACLES)
        )
        self.create_subscription(Odometry, names.ODOM, self._on_odom, profile_for(names.ODOM))
        self.get_logger().info(
            f"eps {self.tracker.config.eps_m} m, min_samples {self.tracker.config.min_samples}, "
            f"vicinity {self.tracker.config.vicinity_m} m"
        )

    def _node_config_changed(self, cfg: GroupingNodeConfig, changed: set[str]) -> None:
        self.cfg = cfg

    def _grouping_config_changed(self, cfg: GroupingConfig, changed: set[str]) -> None:
        self.tracker = GroupTracker(cfg)
        self.get_logger().info(f"parameters {sorted(changed)} set; group memory cleared")

    def _on_obstacles(self, msg: PointCloud2) -> None:
        try:
            self.obstacles = obstacles_from_msg(msg)
        except MessageError as exc:
            self._warn("obstacles", f"ignored: {exc}")
            return
        self._try_step()

    def _on_odom(self, msg: Odometry) -> None:
        try:
            self.odom = odom_from_msg(msg)
        except MessageError as exc:
            self._warn("odom", f"ignored: {exc}")
            return
        self._try_step()

    def _try_step(self) -> None:
        obs, odom = self.obstacles, self.odom
        # Topics arrive in order, so an older stamp means the sim restarted its clock.
        if obs is None or odom is None or obs.stamp_ns == self.last_done_ns:
            return
        if abs(obs.stamp_ns - odom.stamp_ns) > self.cfg.sync_slop_s * NS_PER_S:
            return
        try:
            groups, xy = group_step(
                self.tracker,
                obs,
                odom.xy,
                obs.stamp_ns / NS_PER_S,
                lambda text: self._warn("clock", f"obstacles: {text} (a new run or a bag loop)"),
            )

            def member_xy(g: Group) -> NDArray[np.float64] | None:
                return xy[list(g.members)] if g.visible else None

            out = groups_to_msg(groups, obs.stamp_ns, member_xy)
            markers = group_markers(
                groups, self.tracker.previous, obs.stamp_ns, self.cfg.marker_lifetime_s
            )
        except Exception as exc:  # whatever a message made of the step: the node goes on
            if not rclpy.ok():
                raise  # stopping: run_node ends the spin
            self._warn.failed("step", "ignored step", exc)
            return
        self.last_done_ns = obs.stamp_ns
        self.pub_groups.publish(out)
        self.pub_markers.publish(markers)


def main(args: Sequence[str] | None = None) -> int:
    return run_node(GroupingNode, names.GROUPING_NODE, args)


if __name__ == "__main__":
    raise SystemExit(main())
