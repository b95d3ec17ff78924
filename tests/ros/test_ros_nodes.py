"""The three nodes as real processes over DDS (loopback, private domain): the closed loop
works, and faults (stale inputs, killed nodes, malformed messages) are survived."""

from __future__ import annotations

import contextlib
import json
import math
import re
import signal
import time
from collections.abc import Iterator
from dataclasses import replace
from typing import Any

import numpy as np
import pytest
from nav_msgs.msg import OccupancyGrid, Odometry
from sensor_msgs.msg import LaserScan, PointCloud2
from std_msgs.msg import Header, String, UInt8
from std_srvs.srv import SetBool, Trigger

from sango_grouping import GroupingConfig, GroupTracker
from sango_msgs_py import MessageError, names
from sango_msgs_py.grid_map import map_to_msg
from sango_msgs_py.groups import groups_from_msg, groups_to_msg
from sango_msgs_py.obstacles import obstacles_to_msg
from sango_msgs_py.odom import odom_from_msg, odom_to_msg
from sango_msgs_py.qos import profile_for
from sango_msgs_py.scan import scan_to_msg
from sango_tools.ros_graph import (
    RosGraph,
    RosGraphError,
    grouping_node,
    installed_executable,
    policy_node,
    sim_node,
    workspace_env,
)

pytestmark = pytest.mark.ros

STARTUP_S = 90.0  # two trainings share the two cores; node start-up can be slow
#: env-1 without people: the greedy fallback walks the waypoint path without getting stuck.
EMPTY_WORLD = {"people.n_dynamic": 0}
STAY = 8


class Tap:
    """What the graph publishes, collected by the graph's observer node."""

    def __init__(self, graph: RosGraph) -> None:
        self.graph = graph
        self.odom: list[tuple[int, tuple[float, float]]] = []
        self.moves: list[tuple[float, int]] = []
        self.echoes: list[int] = []
        self.groups: list[Any] = []
        self.stats: dict[str, Any] = {}
        self.stats_log: list[dict[str, Any]] = []  # every loop_stats report, in order
        obs = graph.observer
        self._subs = [
            obs.create_subscription(Odometry, names.ODOM, self._on_odom, profile_for(names.ODOM)),
            obs.create_subscription(UInt8, names.CMD_MOVE, self._on_move, 10),
            obs.create_subscription(
                Header, names.CMD_MOVE_STAMP, lambda m: self.echoes.append(m.stamp.sec), 10
            ),
            obs.create_subscription(PointCloud2, names.GROUPS, self._on_groups, 10),
            obs.create_subscription(String, "/sim_node/loop_stats", self._on_stats, 10),
        ]

    def _on_odom(self, msg: Odometry) -> None:
        with contextlib.suppress(MessageError):  # the malformed-input test sends bad ones
            o = odom_from_msg(msg)
            self.odom.append((o.stamp_ns, (float(o.xy[0]), float(o.xy[1]))))

    def _on_groups(self, msg: PointCloud2) -> None:
        with contextlib.suppress(MessageError):
            self.groups.append(groups_from_msg(msg))

    def _on_stats(self, msg: String) -> None:
        report = json.loads(msg.data)
        self.stats.update(report)
        self.stats_log.append(report)

    def _on_move(self, msg: UInt8) -> None:
        self.moves.append((time.monotonic(), int(msg.data)))

    def spin(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.graph.check_alive()
            self.graph.spin_once(0.05)

    def wait(self, done: Any, timeout_s: float, what: str) -> None:
        self.graph.wait_for(done, timeout_s, what)

    def moved_since(self, k: int) -> bool:
        return len({xy for _, xy in self.odom[k:]}) > 1


@pytest.fixture
def graph() -> Iterator[RosGraph]:
    g = RosGraph()
    g.start_observer()
    try:
        yield g
    finally:
        codes = g.stop()
        for name, proc in g.procs.items():
            assert proc.poll() is not None, f"{name} still running"
        del codes


def _loop(graph: RosGraph, **sim: Any) -> Tap:
    graph.start_node(sim_node(rate_hz=20.0, **{**EMPTY_WORLD, **sim}))
    graph.start_node(grouping_node())
    graph.start_node(policy_node(policy="greedy", input_timeout_s=0.5))
    graph.wait_connected(STARTUP_S)
    return Tap(graph)


def test_installed_executable_runs_after_sourcing_setup() -> None:
    exe = installed_executable("sango_sim", "sim_node")
    if exe is None or not workspace_env():
        pytest.skip("ros_ws is not built (bash ros_ws/build.sh)")
    g = RosGraph([sim_node(autostart=False)])
    try:
        g.start()
        g.wait_connected(STARTUP_S)
        assert "sim_node" in g.log_text("sim_node") or g.node_connected("sim_node")
        # Before the world is built (a cold numba cache compiles for tens of seconds), the
        # node says so; when it is built, how long it took.
        text = g.log_text("sim_node")
        assert "starting: loading scenario env-1 (the first start after an install" in text
        assert re.search(r"world ready in \d+\.\d s \(", text), text
    finally:
        codes = g.stop(timeout_s=30.0)  # a loaded machine can take more than 5 s to stop
    assert codes["sim_node"] == 0


def test_closed_loop_moves_the_robot_and_groups_match_steps(graph: RosGraph) -> None:
    tap = _loop(graph, **{"people.n_dynamic": 20})
    tap.wait(lambda: len(tap.odom) > 30 and tap.moved_since(0), 60, "the robot to move")
    tap.wait(lambda: tap.stats.get("commanded", 0) > 10, 60, "commands to reach the sim")

    # The groups of a step come from the grouping node, one hop behind the odom, and the
    # observer's groups subscription may match its publisher later than its odom one (a CI
    # run on a loaded machine saw no groups yet when the robot had moved): wait for them.
    def groups_match_steps() -> bool:
        odom_stamps = {s for s, _ in tap.odom}
        last = tap.groups[-5:]
        return len(last) == 5 and all(g.stamp_ns in odom_stamps for g in last)

    tap.wait(groups_match_steps, 60, "five groups messages stamped with the sim's steps")
    # The same holds for the policy's topics: wait for them, and then they must be right.
    tap.wait(lambda: len(tap.echoes) > 0, 30, "the policy's stamp echo of a step it answered")
    tap.wait(lambda: len(tap.moves) > 10, 30, "ten of the policy's moves")
    moves = [m for _, m in tap.moves]
    assert set(moves) - {STAY}, "the greedy policy should move"


def test_stale_inputs_make_the_policy_publish_stay(graph: RosGraph) -> None:
    tap = _loop(graph)
    tap.wait(lambda: tap.stats.get("commanded", 0) > 5, 60, "the loop to run")
    # The observer's own cmd_move subscription matches on its own time: wait for its moves.
    tap.wait(lambda: len(tap.moves) > 0, 30, "the policy's moves to reach the observer")
    graph.call(SetBool, "/sim_node/pause", SetBool.Request(data=True))
    tap.spin(1.0)  # longer than input_timeout_s = 0.5
    since = time.monotonic()
    tap.wait(lambda: sum(t > since for t, _ in tap.moves) >= 3, 30, "moves after the pause")
    late = [m for t, m in tap.moves if t > since]
    assert set(late) == {STAY}
    # The warning names what the policy waits for and how old the newest of each is (on a
    # loaded machine the groups may not have reached it yet: then it says so).
    stale = re.compile(
        r"inputs stale \(last complete step: [\d.]+ s ago\): waiting for "
        r"scan \(newest [\d.]+ s old\), odom \(newest [\d.]+ s old\), "
        r"obstacles \(newest [\d.]+ s old\), "
        r"groups \((?:newest [\d.]+ s old|none received)\); "
        r"have map \(newest [\d.]+ s old\), goal_pose \(newest [\d.]+ s old\): publishing STAY"
    )
    tap.wait(lambda: stale.search(graph.log_text("policy_node")), 10, "the stale warning")
    graph.call(SetBool, "/sim_node/pause", SetBool.Request(data=False))
    k = len(tap.odom)
    tap.wait(lambda: tap.moved_since(k), 30, "the robot to move again")


def test_a_pause_keeps_the_answer_the_step_had(graph: RosGraph) -> None:
    """The policy answers the step that is out (command and echo); paused longer than
    input_timeout_s, it then publishes watchdog STAYs without an echo. Those must not replace
    the answer: on resume the robot moves with it (it stood still for a step before)."""
    tap = _loop(graph)
    tap.wait(lambda: tap.moved_since(0) and len(tap.moves) > 0, 60, "the robot to move")
    graph.call(SetBool, "/sim_node/pause", SetBool.Request(data=True))
    since = time.monotonic() + 0.6  # past input_timeout_s = 0.5: only the watchdog's now
    tap.wait(lambda: sum(t > since for t, _ in tap.moves) >= 3, 30, "watchdog STAYs")
    assert {m for t, m in tap.moves if t > since} == {STAY}
    stamp, xy = tap.odom[-1]
    graph.call(SetBool, "/sim_node/pause", SetBool.Request(data=False))
    tap.wait(lambda: any(s > stamp for s, _ in tap.odom), 30, "the first step after the pause")
    after = next(p for s, p in tap.odom if s > stamp)
    assert after != xy, f"the first step after the pause applied STAY at {xy}"


@pytest.mark.parametrize("executor", ["single", "events"])
def test_the_graph_runs_on_sim_time(graph: RosGraph, executor: str) -> None:
    """With ``use_sim_time:=true`` the sim's tick waited for the /clock only the tick
    publishes (nothing was ever published), and the policy's watchdog stopped with /clock."""
    graph.start_node(sim_node(rate_hz=20.0, use_sim_time=True, executor=executor, **EMPTY_WORLD))
    graph.start_node(grouping_node(use_sim_time=True))
    graph.start_node(policy_node(policy="greedy", input_timeout_s=0.5, use_sim_time=True))
    graph.wait_connected(STARTUP_S)
    tap = Tap(graph)
    tap.wait(lambda: len(tap.odom) > 10 and tap.moved_since(0), 60, "the robot to move")
    graph.call(SetBool, "/sim_node/pause", SetBool.Request(data=True))
    since = time.monotonic()  # no /clock now: the watchdog still runs
    tap.wait(lambda: sum(t > since for t, _ in tap.moves) >= 3, 30, "watchdog STAYs")


def test_a_policy_alone_says_which_inputs_it_waits_for(graph: RosGraph) -> None:
    graph.start_node(policy_node(policy="greedy"))
    graph.wait_connected(STARTUP_S)
    graph.wait_for(lambda: "inputs stale" in graph.log_text("policy_node"), 30, "the warning")
    none = ", ".join(
        f"{n} (none received)" for n in ("map", "goal_pose", "scan", "odom", "obstacles", "groups")
    )
    assert f"inputs stale (last complete step: none yet): waiting for {none}: publishing STAY" in (
        graph.log_text("policy_node")
    )
    # A wait that times out says what the nodes last wrote: the clue to why it never ended.
    with pytest.raises(RosGraphError, match=r"(?s)for nothing\npolicy_node's log ends:.*stale"):
        graph.wait_for(lambda: False, 0.3, "nothing")


def test_killed_policy_sim_keeps_stepping_agent_stands_restart_moves(graph: RosGraph) -> None:
    tap = _loop(graph)
    tap.wait(lambda: tap.moved_since(0), 60, "the robot to move")
    graph.stop_node("policy_node", signal.SIGKILL)
    # Commands in flight land: wait until two of the sim's 1 Hz reports after the kill count
    # the same commands (a fixed pause could end before a starved sim applied the last one).
    n_reports = len(tap.stats_log)

    def commands_settled() -> bool:
        after = [r.get("commanded") for r in tap.stats_log[n_reports:]]
        return len(after) >= 2 and after[-1] == after[-2]

    tap.wait(commands_settled, 30, "the sim's command count to settle after the kill")
    k = len(tap.odom)
    tap.wait(lambda: len(tap.odom) - k >= 10, 20, "the sim to keep stepping without a policy")
    assert not tap.moved_since(k), "with no commands the agent stays"
    graph.start_node(policy_node(policy="greedy", input_timeout_s=0.5))
    # The killed node's endpoints stay in the graph until its lease ends, so waiting for the
    # graph to connect says nothing about the new one: the wait for the move covers its start.
    k = len(tap.odom)
    tap.wait(lambda: tap.moved_since(k), STARTUP_S, "the robot to move with the new policy")


def test_killed_grouping_policy_falls_back_then_recovers(graph: RosGraph) -> None:
    tap = _loop(graph, **{"people.n_dynamic": 20})
    tap.wait(lambda: len(tap.echoes) > 10, 60, "the loop to run")

    def deciding_with_groups() -> bool:
        """The policy's last fallback (at start-up it falls back when it comes up before the
        grouping node's first groups) is followed by groups coming back."""
        text = graph.log_text("policy_node")
        last = text.rfind("individuals")
        return last < 0 or text.find("groups are back", last) > 0

    tap.wait(deciding_with_groups, 60, "the policy to decide with groups")
    # Only what the policy logs after the kill counts.
    seen = len(graph.log_text("policy_node"))
    graph.stop_node("grouping_node", signal.SIGKILL)

    def logged(needle: str) -> bool:
        return needle in graph.log_text("policy_node")[seen:]

    tap.wait(lambda: logged("individuals"), 30, "the fallback")
    n = len(tap.echoes)
    tap.wait(lambda: len(tap.echoes) > n + 10, 30, "decisions without groups")
    seen = len(graph.log_text("policy_node"))
    graph.start_node(grouping_node())
    tap.wait(lambda: logged("groups are back"), STARTUP_S, "groups again")


def test_malformed_input_is_rejected_and_nobody_crashes(graph: RosGraph) -> None:
    tap = _loop(graph, **{"people.n_dynamic": 10})
    tap.wait(lambda: len(tap.echoes) > 5, 60, "the loop to run")
    obs = graph.observer
    pub_scan = obs.create_publisher(LaserScan, names.SCAN, profile_for(names.SCAN))
    pub_odom = obs.create_publisher(Odometry, names.ODOM, profile_for(names.ODOM))
    pub_obst = obs.create_publisher(PointCloud2, names.OBSTACLES, profile_for(names.OBSTACLES))
    pub_groups = obs.create_publisher(PointCloud2, names.GROUPS, profile_for(names.GROUPS))
    pub_move = obs.create_publisher(UInt8, names.CMD_MOVE, profile_for(names.CMD_MOVE))
    pub_map = obs.create_publisher(OccupancyGrid, "/bad/map", profile_for(names.MAP))

    def publish_until(pub: Any, msg: Any, *logged: tuple[str, str]) -> None:
        """Publish ``msg`` until each (node, text) is in the node's log: a node's own end of
        the match with a new publisher comes on its own time (the publisher's count shows
        only this end), and what is sent before it is lost (the scan is best effort)."""

        def done() -> bool:
            if all(text in graph.log_text(node) for node, text in logged):
                return True
            pub.publish(msg)
            return False

        tap.wait(done, 60, f"{', '.join(f'{n} to log {t!r}' for n, t in logged)}")

    nan_scan = scan_to_msg(np.full(360, 2.0), 8.0, 10**12)
    nan_scan.ranges[3] = math.nan
    empty_scan = scan_to_msg(np.full(360, 2.0), 8.0, 10**12)
    empty_scan.ranges = []
    wrong_frame = scan_to_msg(np.full(360, 2.0), 8.0, 10**12, frame_id="laser")
    bad_odom = odom_to_msg(np.array([math.nan, 1.0]), np.zeros(2), 10**12)
    wrong_odom = odom_to_msg(np.array([1.0, 1.0]), np.zeros(2), 10**12)
    wrong_odom.header.frame_id = "odom"
    empty_cloud = PointCloud2()
    empty_cloud.header.frame_id = names.MAP_FRAME
    nan_people = obstacles_to_msg(np.array([[math.nan, 0.0]]), np.zeros((1, 2)), 0.3, 10**12)
    # Finite values that once crashed a node: a negative stamp (echoed back), a position of
    # 1.7e308 (a cell index), a range of 1e9 m (the LiDAR tables), a member id of 2**31 - 1
    # (a dense array).
    before_epoch = odom_to_msg(np.array([1.0, 1.0]), np.zeros(2), 10**12)
    before_epoch.header.stamp.sec = -1
    people_before_epoch = obstacles_to_msg(np.ones((1, 2)), np.zeros((1, 2)), 0.3, 10**12)
    people_before_epoch.header.stamp.sec = -1
    far_odom = odom_to_msg(np.array([1.7e308, 1.0]), np.zeros(2), 10**12)
    long_scan = scan_to_msg(np.full(360, 2.0), 1e9, 10**12)
    tracker = GroupTracker(GroupingConfig(min_samples=2))
    (group,) = tracker.update(np.array([[1.0, 1.0], [1.5, 1.2]]), None, np.zeros(2), 0.0)
    huge_ids = groups_to_msg([replace(group, members=(1, 2**31 - 1))], 10**12,
                             lambda g: np.ones((2, 2)))  # fmt: skip
    # Each node's warnings are throttled per kind of input (one per 2 s), so the first bad
    # message of a kind is the one it prints: one at a time, until it is seen.
    publish_until(pub_scan, nan_scan, ("policy_node", "1 of 360 ranges are NaN"))
    publish_until(
        pub_odom,
        bad_odom,
        ("policy_node", "ignored odom: "),
        ("grouping_node", "ignored: odom: position (nan, 1.0) is not finite"),
    )
    publish_until(
        pub_obst,
        empty_cloud,
        ("policy_node", "ignored obstacles: "),
        ("grouping_node", "ignored: obstacles: missing fields"),
    )
    publish_until(pub_groups, empty_cloud, ("policy_node", "ignored groups: "))
    publish_until(pub_move, UInt8(data=42), ("sim_node", "0..8, got 42"))  # fmt: skip
    # Every node has now matched these publishers: the rest, and all of it again, arrive.
    for _ in range(3):
        for pub, msg in ((pub_scan, nan_scan), (pub_scan, empty_scan), (pub_scan, wrong_frame),
                         (pub_odom, bad_odom), (pub_odom, wrong_odom), (pub_obst, empty_cloud),
                         (pub_obst, nan_people), (pub_groups, empty_cloud),
                         (pub_move, UInt8(data=42)),
                         (pub_map, map_to_msg(np.zeros((2, 2)), 0.1, 0)),
                         (pub_odom, before_epoch), (pub_obst, people_before_epoch),
                         (pub_odom, far_odom), (pub_scan, long_scan),
                         (pub_groups, huge_ids)):  # fmt: skip
            pub.publish(msg)
        tap.spin(0.2)
    n = len(tap.echoes)
    tap.wait(lambda: len(tap.echoes) > n + 10, 30, "the loop to go on after bad input")
    graph.check_alive()
    logs = {n: graph.log_text(n) for n in ("sim_node", "grouping_node", "policy_node")}
    assert all("Traceback" not in text for text in logs.values())


def test_reset_service_starts_a_new_episode(graph: RosGraph) -> None:
    records: list[dict[str, Any]] = []
    # The record is sent once: the subscription exists before the sim, and has matched its
    # publisher before the reset (a later match would miss it for good).
    with graph.subscription(
        String, names.EPISODE, lambda m: records.append(json.loads(m.data))
    ) as sub:
        graph.start_node(sim_node(rate_hz=20.0, seed=7))  # no policy: the robot stays (STAY)
        graph.wait_connected(STARTUP_S)
        tap = Tap(graph)
        tap.wait(lambda: sub.get_publisher_count() > 0 and len(tap.odom) > 5, 60, "steps")
        # The publisher's end of the match is the one that decides delivery.
        assert graph.wait_matched({names.EPISODE: [graph.observer.get_name()]})
        reply = graph.call(Trigger, "/sim_node/reset", Trigger.Request())
        assert reply.success and reply.message == "episode 1, seed 8"
        tap.wait(lambda: records, 30, "the reset record")
    assert records[0]["outcome"] == "reset" and records[0]["seed"] == 7
    assert records[0]["steps"] >= 5 and records[0]["metrics"]["success_pct"] == 0.0
    assert not tap.moved_since(0)


def test_reset_after_an_ended_episode_reports_it_once(graph: RosGraph) -> None:
    """With auto_reset off, ~/reset after a timeout once published the ended episode a second
    time (as "reset"), which episode counts and averages took as two."""
    records: list[dict[str, Any]] = []
    with graph.subscription(String, names.EPISODE, lambda m: records.append(json.loads(m.data))):
        # Paused at the start, so the episode cannot end before the subscription matches.
        graph.start_node(sim_node(rate_hz=20.0, seed=3, auto_reset=False, tau=5, autostart=False))
        graph.wait_connected(STARTUP_S)
        tap = Tap(graph)
        tap.wait(lambda: graph.observer.count_publishers(names.EPISODE) > 0, 30, "the topic")
        assert graph.call(SetBool, "/sim_node/pause", SetBool.Request(data=False)).success
        tap.wait(lambda: records, 30, "the timeout record")
        reply = graph.call(Trigger, "/sim_node/reset", Trigger.Request())
        assert reply.success
        tap.spin(1.0)
    assert [r["outcome"] for r in records] == ["timeout"], records


def test_the_sim_reports_its_end_of_each_match(graph: RosGraph) -> None:
    """loop_stats counts the subscriptions each sim publisher has matched; the wait for them
    counts only subscriptions the publisher can serve (a reliable scan subscription never
    matches the best-effort scan, and must not hold the wait up)."""
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    graph.start_node(sim_node(autostart=False))
    graph.wait_connected(STARTUP_S)
    obs = graph.observer
    me = obs.get_name()
    reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    subs = [
        obs.create_subscription(LaserScan, names.SCAN, lambda m: None, profile_for(names.SCAN)),
        obs.create_subscription(LaserScan, names.SCAN, lambda m: None, reliable),  # no match
        obs.create_subscription(Odometry, names.ODOM, lambda m: None, profile_for(names.ODOM)),
    ]
    try:
        assert graph.wait_matched({names.SCAN: [me], names.ODOM: [me]}, timeout_s=60.0)
        reports: list[dict[str, Any]] = []
        with graph.subscription(
            String, "/sim_node/loop_stats", lambda m: reports.append(json.loads(m.data))
        ):
            graph.wait_for(lambda: reports, 30, "a loop_stats report")
        # The sim's own counts: the reliable scan subscription is not among them.
        assert reports[-1]["subscribers"]["/scan"] == 1
        assert reports[-1]["subscribers"]["/odom"] == 1
        # A node that is not there is waited for until the timeout: False, not an error.
        assert not graph.wait_matched({names.ODOM: ["nobody"]}, timeout_s=1.0)
    finally:
        for sub in subs:
            obs.destroy_subscription(sub)


def test_every_node_reports_its_end_of_each_match(graph: RosGraph) -> None:
    """The groups and the commands are published by the grouping and policy nodes: their own
    ends of the matches come from their ``~/matched``, and the wait covers them too."""
    graph.start_node(sim_node(autostart=False))
    graph.start_node(grouping_node())
    graph.start_node(policy_node(policy="greedy"))
    graph.wait_connected(STARTUP_S)
    obs = graph.observer
    me = obs.get_name()
    subs = [
        obs.create_subscription(
            PointCloud2, names.GROUPS, lambda m: None, profile_for(names.GROUPS)
        ),
        obs.create_subscription(
            UInt8, names.CMD_MOVE, lambda m: None, profile_for(names.CMD_MOVE)
        ),
    ]
    try:
        assert graph.wait_matched({names.GROUPS: [me, names.POLICY_NODE], names.CMD_MOVE: [me]})

        def matched(node: str) -> dict[str, dict[str, int]]:
            reply = graph.call(Trigger, f"/{node}/matched", Trigger.Request())
            return json.loads(reply.message)

        # Each end on its own time: the wait covered the ends this test named; the rest (the
        # sim's command subscription, the odom subscriptions) are waited for here.
        def settled() -> bool:
            grouping, policy, sim = (
                matched(n) for n in (names.GROUPING_NODE, names.POLICY_NODE, names.SIM_NODE)
            )
            return (
                grouping["publishers"]["/groups"] == 2  # the policy node and this test
                and policy["publishers"]["/cmd_move"] == 2  # the sim and this test
                and sim["publishers"]["/odom"] == 2  # the grouping and policy nodes
                and grouping["subscriptions"] == {"/obstacles": 1, "/odom": 1}
                and policy["subscriptions"]["/groups"] == 1
                and sim["subscriptions"]["/cmd_move"] == 1
            )

        graph.wait_for(settled, 30.0, "every end of the graph's matches")
        grouping = matched(names.GROUPING_NODE)
        assert "/groups" not in matched(names.SIM_NODE)["publishers"]
        assert "/rosout" not in grouping["publishers"]
        assert "/parameter_events" not in grouping["subscriptions"]
        # A subscription of a node that is not there is waited for until the timeout:
        # False, not an error.
        assert not graph.wait_matched({names.GROUPS: ["nobody"]}, timeout_s=1.0)
    finally:
        for sub in subs:
            obs.destroy_subscription(sub)


def test_the_grouping_node_says_when_time_goes_back() -> None:
    """Stamps going back (a new run, a bag played again) clear the group memory; the node
    hid the tracker's warning with the expected NaN-gap ones. It now passes it on."""
    from sango_grouping_ros.grouping_node import group_step
    from sango_msgs_py.obstacles import obstacles_from_msg

    xy = np.array([[0.5, 0.0], [0.0, 0.5], [-0.5, 0.0]])
    tracker = GroupTracker(GroupingConfig())
    said: list[str] = []
    ids = []
    for t in (10.0, 11.0, 3.0):
        obstacles = obstacles_from_msg(obstacles_to_msg(xy, np.zeros_like(xy), 0.3, int(t * 1e9)))
        groups, _ = group_step(tracker, obstacles, np.zeros(2), t, said.append)
        ids.append([g.id for g in groups])
    assert ids == [[0], [0], [1]]
    assert len(said) == 1 and "time went back from 11.0 s to 3.0 s" in said[0], said


def test_log_text_reads_a_restarted_nodes_runs_in_order(tmp_path: Any) -> None:
    g = RosGraph(log_dir=tmp_path)
    for name, text in [
        ("policy_node.log", "first run\n"),
        ("policy_node-1.log", "second run\n"),
        ("policy_node-2.log", "third run\n"),
        ("policy_node_other.log", "another node\n"),
    ]:
        (tmp_path / name).write_text(text)
    assert g.log_text("policy_node") == "first run\nsecond run\nthird run\n"
