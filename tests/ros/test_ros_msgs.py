"""sango_msgs_py: core -> message -> core is the identity, and malformed messages are
rejected with a reason. No ROS graph needed (message types only)."""

from __future__ import annotations

import math
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from sensor_msgs.msg import LaserScan, PointCloud2
from std_msgs.msg import String, UInt8

from sango_grouping import GroupingConfig, GroupTracker
from sango_msgs_py import MessageError, limits, names, qos
from sango_msgs_py.commands import (
    move_from_msg,
    move_stamp_from_msg,
    move_stamp_to_msg,
    move_to_msg,
    move_to_twist,
)
from sango_msgs_py.episode import episode_from_msg, episode_to_msg
from sango_msgs_py.grid_map import map_from_msg, map_to_msg
from sango_msgs_py.groups import groups_from_msg, groups_to_msg
from sango_msgs_py.markers import CURRENT_NS, PREVIOUS_NS, group_markers
from sango_msgs_py.obstacles import obstacles_from_msg, obstacles_to_msg
from sango_msgs_py.odom import goal_from_msg, goal_to_msg, odom_from_msg, odom_to_msg
from sango_msgs_py.scan import scan_from_msg, scan_to_msg
from sango_msgs_py.stamps import from_stamp, to_stamp
from sango_sim.actions import KING_MOVES, STAY
from sango_sim.worlds.grid import FREE, WALL

pytestmark = pytest.mark.ros

stamps = st.integers(min_value=0, max_value=2**40)
coords = st.floats(min_value=-1e4, max_value=1e4, allow_nan=False)
speeds = st.floats(min_value=-1e3, max_value=1e3, allow_nan=False)  # limits.MAX_SPEED_MPS
xy_arrays = st.integers(0, 40).flatmap(lambda n: hnp.arrays(np.float64, (n, 2), elements=coords))


@given(stamps)
def test_stamp_round_trip(ns: int) -> None:
    assert from_stamp(to_stamp(ns)) == ns


@given(
    hnp.arrays(np.float32, st.integers(1, 720), elements=st.floats(0, 30, width=32)),
    st.sampled_from([8.0, 30.0, 3.5, 0.1]),
    stamps,
)
def test_scan_round_trip(ranges: np.ndarray, range_max: float, ns: int) -> None:
    ranges = np.minimum(ranges, np.float32(range_max)).astype(np.float64)
    msg = scan_to_msg(ranges, range_max, ns)
    n = len(ranges)
    assert msg.header.frame_id == names.BASE_FRAME
    assert math.isclose(msg.angle_increment, 2 * math.pi / n, rel_tol=1e-6)
    assert math.isclose(
        msg.angle_max, msg.angle_min + (n - 1) * msg.angle_increment, rel_tol=1e-6, abs_tol=1e-6
    )
    back = scan_from_msg(msg)
    assert np.array_equal(back.ranges, ranges)
    assert back.range_max_m == range_max and back.range_min_m == 0.0
    assert back.angle_min == 0.0 and back.stamp_ns == ns


@given(coords, coords, speeds, speeds, stamps)
def test_odom_and_goal_round_trip(x: float, y: float, vx: float, vy: float, ns: int) -> None:
    odom = odom_from_msg(odom_to_msg(np.array([x, y]), np.array([vx, vy]), ns))
    assert odom.xy.tolist() == [x, y] and odom.vel_xy.tolist() == [vx, vy]
    assert odom.stamp_ns == ns
    goal = goal_from_msg(goal_to_msg(np.array([x, y]), ns))
    assert goal.xy.tolist() == [x, y] and goal.stamp_ns == ns


@given(
    hnp.arrays(
        np.int8, st.tuples(st.integers(1, 30), st.integers(1, 30)), elements=st.integers(0, 3)
    ),
    st.sampled_from([0.1, 0.05, 0.25, 1.0, 0.3]),
    stamps,
)
def test_map_round_trip(cells: np.ndarray, res: float, ns: int) -> None:
    msg = map_to_msg(cells, res, ns)
    assert msg.info.width == cells.shape[1] and msg.info.height == cells.shape[0]
    assert (msg.info.origin.position.x, msg.info.origin.position.y) == (0.0, 0.0)
    # row-major from the bottom row: data[0] is cell (row 0, col 0) at the origin
    assert msg.data[0] == (0 if cells[0, 0] == FREE else 100)
    back = map_from_msg(msg)
    assert back.resolution_m == res and back.stamp_ns == ns
    assert np.array_equal(back.occupied, cells != FREE)
    assert set(np.unique(back.cells)) <= {FREE, WALL}


@given(xy_arrays, st.floats(0.05, 2.0), stamps, st.booleans())
def test_obstacles_round_trip(xy: np.ndarray, radius: float, ns: int, shuffle: bool) -> None:
    vel = xy[::-1] / 100.0
    ids = np.random.default_rng(0).permutation(len(xy)) if shuffle else None
    back = obstacles_from_msg(obstacles_to_msg(xy, vel, radius, ns, ids))
    assert np.array_equal(back.xy, xy) and np.array_equal(back.vel, vel)
    assert np.array_equal(back.ids, ids if ids is not None else np.arange(len(xy)))
    assert np.all(back.radius_m == radius) and back.stamp_ns == ns


@settings(max_examples=60, deadline=None)
@given(
    st.lists(st.tuples(st.floats(0, 14), st.floats(0, 14)), max_size=30),
    st.integers(1, 4),
)
def test_groups_round_trip(points: list[tuple[float, float]], steps: int) -> None:
    """Groups from the real tracker (visible and remembered) survive the message exactly."""
    tracker = GroupTracker(GroupingConfig(vicinity_m=50.0, eps_m=1.5, min_samples=2))
    pos = np.array(points, dtype=float).reshape(-1, 2)
    rng = np.random.default_rng(len(points))
    for k in range(steps):
        groups = tracker.update(pos, None, np.zeros(2), float(k))
        pos = pos + rng.normal(0, 2.0, pos.shape) * (k % 2)

        def member_xy(g, pos=pos):  # type: ignore[no-untyped-def]
            return pos[list(g.members)] if g.visible else None

        back = groups_from_msg(groups_to_msg(groups, 7, member_xy))
        assert back.stamp_ns == 7
        assert back.groups == groups  # every field but the hull ...
        for a, b, xy in zip(groups, back.groups, back.member_xy, strict=True):
            assert np.array_equal(a.hull, b.hull)  # ... which is compared here
            expected = pos[list(a.members)] if a.visible else np.full((len(a.members), 2), np.nan)
            assert np.array_equal(xy, expected, equal_nan=True)


def test_group_markers_colours_and_lifetimes() -> None:
    tracker = GroupTracker(GroupingConfig(min_samples=2))
    pts = np.array([[1.0, 1.0], [1.5, 1.2], [1.2, 1.8], [6.0, 6.0], [6.3, 6.1]])
    tracker.update(pts, None, np.zeros(2), 0.0)
    current = tracker.update(pts + 0.1, None, np.zeros(2), 1.0)
    arr = group_markers(current, tracker.previous, 5, lifetime_s=1.5)
    assert arr.markers[0].action == arr.markers[0].DELETEALL
    by_ns: dict[str, list] = {}
    for m in arr.markers[1:]:
        by_ns.setdefault(m.ns, []).append(m)
        assert m.header.frame_id == names.MAP_FRAME
        assert (m.lifetime.sec, m.lifetime.nanosec) == (1, 500_000_000)
    assert {m.color.g for m in by_ns[CURRENT_NS]} == {1.0}  # cyan
    assert all(m.color.r == 0.0 and m.color.b == 0.0 for m in by_ns[PREVIOUS_NS])  # green
    assert len(by_ns[CURRENT_NS]) == len(by_ns[PREVIOUS_NS]) == 2 * len(current)


@given(st.integers(0, 8), stamps)
def test_commands_round_trip(move: int, ns: int) -> None:
    assert move_from_msg(move_to_msg(move)) == move
    assert move_stamp_from_msg(move_stamp_to_msg(ns)) == ns
    t = move_to_twist(move, 0.5)
    dx, dy = KING_MOVES[move]
    assert math.isclose(math.hypot(t.linear.x, t.linear.y), 0.0 if move == STAY else 0.5)
    assert np.sign(t.linear.x) == np.sign(dx) and np.sign(t.linear.y) == np.sign(dy)


def test_episode_round_trip() -> None:
    rec = {"episode": 2, "outcome": "goal", "steps": 40, "seed": 3, "metrics": {"a": 1.0}}
    assert episode_from_msg(episode_to_msg(rec)) == rec
    with pytest.raises(MessageError, match="JSON"):
        episode_from_msg(String(data="{nope"))


# ---------------------------------------------------------------------- malformed input
def _scan(**kw: object) -> LaserScan:
    msg = scan_to_msg(np.full(360, 3.0), 8.0, 1)
    for k, v in kw.items():
        setattr(msg, k, v)
    return msg


@pytest.mark.parametrize(
    ("msg", "reason"),
    [
        (_scan(ranges=[float("nan")] + [1.0] * 359), "NaN"),
        (_scan(ranges=[]), "empty"),
        (_scan(ranges=[1.0] * 180), "full turn"),
        (_scan(range_max=float("nan")), "range_max"),
        (_scan(ranges=[-1.0] * 360), "negative"),
    ],
)
def test_bad_scans_are_rejected(msg: LaserScan, reason: str) -> None:
    with pytest.raises(MessageError, match=reason):
        scan_from_msg(msg)


def test_scan_wrong_frame_and_infinities() -> None:
    msg = _scan()
    msg.header.frame_id = "laser"
    with pytest.raises(MessageError, match="frame_id"):
        scan_from_msg(msg)
    ok = scan_from_msg(_scan(ranges=[float("inf")] * 359 + [float("-inf")]))
    assert ok.ranges[0] == 8.0 and ok.ranges[-1] == 0.0


def test_other_bad_messages_are_rejected() -> None:
    odom = odom_to_msg(np.array([1.0, 2.0]), np.zeros(2), 0)
    odom.pose.pose.position.x = float("nan")
    with pytest.raises(MessageError, match="not finite"):
        odom_from_msg(odom)
    odom = odom_to_msg(np.array([1.0, 2.0]), np.zeros(2), 0)
    odom.child_frame_id = "odom"
    with pytest.raises(MessageError, match="child_frame_id"):
        odom_from_msg(odom)
    goal = goal_to_msg(np.zeros(2), 0)
    goal.header.frame_id = "odom"
    with pytest.raises(MessageError, match="frame_id"):
        goal_from_msg(goal)
    grid = map_to_msg(np.zeros((3, 4)), 0.1, 0)
    grid.data = [0] * 5
    with pytest.raises(MessageError, match="cells"):
        map_from_msg(grid)
    grid = map_to_msg(np.zeros((3, 4)), 0.1, 0)
    grid.info.origin.position.x = 1.0
    with pytest.raises(MessageError, match="origin"):
        map_from_msg(grid)
    empty = PointCloud2()
    empty.header.frame_id = names.MAP_FRAME
    with pytest.raises(MessageError, match="missing fields"):
        obstacles_from_msg(empty)
    with pytest.raises(MessageError, match="missing fields"):
        groups_from_msg(empty)
    bad = obstacles_to_msg(np.array([[np.nan, 1.0]]), np.zeros((1, 2)), 0.3, 0)
    with pytest.raises(MessageError, match="non-finite"):
        obstacles_from_msg(bad)
    short = obstacles_to_msg(np.ones((2, 2)), np.zeros((2, 2)), 0.3, 0)
    short.data = short.data[:-3]
    with pytest.raises(MessageError, match="bytes"):
        obstacles_from_msg(short)
    dup = obstacles_to_msg(np.ones((2, 2)), np.zeros((2, 2)), 0.3, 0, ids=np.array([4, 4]))
    with pytest.raises(MessageError, match="duplicate"):
        obstacles_from_msg(dup)
    with pytest.raises(MessageError, match=r"0\.\.8"):
        move_from_msg(UInt8(data=42))
    # member positions: finite, or all NaN (unknown) for a group out of view only
    tracker = GroupTracker(GroupingConfig(min_samples=2))
    (group,) = tracker.update(np.array([[1.0, 1.0], [1.5, 1.2]]), None, np.zeros(2), 0.0)
    out_of_view = replace(group, visible=False)
    for g, xy in ((group, None), (group, [[1.0, 1.0], [np.nan, 1.2]]),
                  (out_of_view, [[1.0, 1.0], [np.inf, 1.2]])):  # fmt: skip
        msg = groups_to_msg([g], 0, lambda _, xy=xy: xy)
        with pytest.raises(MessageError, match="member positions of group"):
            groups_from_msg(msg)
    assert np.isnan(groups_from_msg(groups_to_msg([out_of_view], 0)).member_xy[0]).all()
    scan = scan_to_msg(np.ones(8), 8.0, 0, scan_time_s=0.1)
    assert scan_from_msg(scan).scan_time_s == 0.1
    scan.scan_time = float("nan")
    with pytest.raises(MessageError, match="scan_time"):
        scan_from_msg(scan)
    # an empty cloud with the fields is valid: nobody around
    assert (
        len(obstacles_from_msg(obstacles_to_msg(np.zeros((0, 2)), np.zeros((0, 2)), 0.3, 0)).ids)
        == 0
    )


def test_values_past_the_limits_are_rejected() -> None:
    """Finite values that once crashed a node (a negative stamp in its echo, a huge position
    in a cell index, a huge range or person id in an allocation) are refused when decoded."""
    odom = odom_to_msg(np.array([1.0, 2.0]), np.zeros(2), 0)
    odom.header.stamp.sec = -1
    with pytest.raises(MessageError, match="stamp must be >= 0"):
        odom_from_msg(odom)
    odom = odom_to_msg(np.array([1.0, 2.0]), np.zeros(2), 0)
    odom.pose.pose.position.x = 1.7e308
    with pytest.raises(MessageError, match="position"):
        odom_from_msg(odom)
    odom = odom_to_msg(np.array([1.0, 2.0]), np.array([1e9, 0.0]), 0)
    with pytest.raises(MessageError, match="velocity"):
        odom_from_msg(odom)
    goal = goal_to_msg(np.array([-2e6, 0.0]), 0)
    with pytest.raises(MessageError, match="position"):
        goal_from_msg(goal)
    for range_max, n, needle in (
        (1e9, 360, "range_max"),
        (8.0, limits.MAX_SCAN_BEAMS + 4, "beams"),
    ):
        with pytest.raises(MessageError, match=needle):
            scan_from_msg(scan_to_msg(np.full(n, 3.0), range_max, 0))
    assert scan_from_msg(scan_to_msg(np.full(limits.MAX_SCAN_BEAMS, 3.0), 100.0, 0))
    far = obstacles_to_msg(np.array([[2e6, 1.0]]), np.zeros((1, 2)), 0.3, 0)
    with pytest.raises(MessageError, match="position"):
        obstacles_from_msg(far)
    wide = obstacles_to_msg(np.ones((1, 2)), np.zeros((1, 2)), 5e3, 0)
    with pytest.raises(MessageError, match="radius"):
        obstacles_from_msg(wide)
    big_id = obstacles_to_msg(np.ones((1, 2)), np.zeros((1, 2)), 0.3, 0, ids=np.array([2**31]))
    with pytest.raises(MessageError, match="ids must be in"):
        obstacles_from_msg(big_id)
    n = limits.MAX_CLOUD_PEOPLE + 1
    crowd = obstacles_to_msg(np.ones((n, 2)), np.zeros((n, 2)), 0.3, 0)
    with pytest.raises(MessageError, match="people, more than"):
        obstacles_from_msg(crowd)
    tracker = GroupTracker(GroupingConfig(min_samples=2))
    (group,) = tracker.update(np.array([[1.0, 1.0], [1.5, 1.2]]), None, np.zeros(2), 0.0)
    huge = replace(group, members=(1, 2**31 - 1))
    with pytest.raises(MessageError, match="member ids must be in"):
        groups_from_msg(groups_to_msg([huge], 0, lambda g: np.ones((2, 2))))
    grid = map_to_msg(np.zeros((3, 4)), 0.1, 0)
    grid.info.width, grid.info.height = 10_000, 10_000
    with pytest.raises(MessageError, match="cells, more than"):
        map_from_msg(grid)


def test_qos_table() -> None:
    assert qos.qos_for(names.SCAN) == qos.SENSOR
    assert qos.qos_for(names.MAP) == qos.LATCHED
    assert qos.qos_for("/scan") == qos.SENSOR and qos.qos_for("/map") == qos.LATCHED  # full names
    assert qos.qos_for(names.ODOM) == qos.DEFAULT == qos.QosSpec(True, False, 10)
    from rclpy.qos import DurabilityPolicy, ReliabilityPolicy, qos_profile_sensor_data

    assert qos.profile_for(names.SCAN) == qos_profile_sensor_data
    latched = qos.profile_for(names.MAP)
    assert latched.durability == DurabilityPolicy.TRANSIENT_LOCAL and latched.depth == 1
    assert qos.profile_for(names.GROUPS).reliability == ReliabilityPolicy.RELIABLE


def test_conversions_and_node_observation_import_without_rclpy() -> None:
    """The message layer and the node's observation assembly import message types only."""
    code = (
        "import sys\n"
        "class Block:\n"
        "    def find_spec(self, name, path=None, target=None):\n"
        "        if name == 'rclpy' or name.startswith('rclpy.'):\n"
        "            raise ImportError('rclpy is blocked')\n"
        "sys.meta_path.insert(0, Block())\n"
        "import sango_msgs_py.scan, sango_msgs_py.odom, sango_msgs_py.grid_map\n"
        "import sango_msgs_py.obstacles, sango_msgs_py.groups, sango_msgs_py.markers\n"
        "import sango_msgs_py.commands, sango_msgs_py.episode, sango_msgs_py.parameters\n"
        "import sango_msgs_py.qos, sango_policy.node_observation, sango_sim_ros.config\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr


def test_a_ctrl_c_inside_a_compiled_call_is_a_stop_not_a_crash() -> None:
    """SIGINT while a node's callback is inside a numba kernel surfaces as a SystemError
    caused by KeyboardInterrupt (the sim node's exit 1 at a demo's stop); run_node must see
    it as Ctrl-C. Reproduced in a child process, which signals itself mid-kernel."""
    code = (
        "import os, signal, threading\n"
        "import numpy as np\n"
        "from numba import njit\n"
        "from sango_msgs_py.runtime import interrupted\n"
        "@njit(nogil=True)\n"
        "def busy(n):\n"
        "    s = 0.0\n"
        "    for i in range(n):\n"
        "        s += (i % 7) * 1e-9\n"
        "    return np.zeros(3), s\n"
        "busy(10)\n"
        "threading.Timer(0.3, lambda: os.kill(os.getpid(), signal.SIGINT)).start()\n"
        "try:\n"
        "    busy(3_000_000_000)\n"  # about 3 s here (0.75 s on a 4x faster machine): the
        # signal comes mid-kernel even when this process starts the call late
        "except BaseException as exc:\n"
        "    print(type(exc).__name__, interrupted(exc), interrupted(SystemError('other')))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.stdout.split() == ["SystemError", "True", "False"], out.stdout + out.stderr
