"""``sango topic list | echo | hz`` against a running sim node (rclpy graph API only)."""

from __future__ import annotations

import re
import subprocess
import sys
import time
from collections.abc import Iterator
from typing import Any

import pytest

from sango_msgs_py import names
from sango_tools.cli.commands.topic import _discover, rate_report, to_yaml_lines
from sango_tools.ros_graph import RosGraph, grouping_node, policy_node, sim_node

pytestmark = pytest.mark.ros


def sango(*args: str) -> list[str]:
    return [sys.executable, "-m", "sango_tools.cli.main", *args]


@pytest.fixture(scope="module")
def graph() -> Iterator[RosGraph]:
    g = RosGraph([sim_node(rate_hz=20.0)])
    try:
        g.start()
        g.wait_connected(90.0)
        yield g
    finally:
        g.stop()


def _topic(graph: RosGraph, *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        sango("topic", *args, "--domain-id", str(graph.domain_id)),
        capture_output=True,
        text=True,
        timeout=120,
    )


def test_topic_list_shows_the_graph(graph: RosGraph) -> None:
    out = _topic(graph, "list", "-t")
    assert out.returncode == 0, out.stderr
    for line in (
        "/scan [sensor_msgs/msg/LaserScan]",
        "/odom [nav_msgs/msg/Odometry]",
        "/map [nav_msgs/msg/OccupancyGrid]",
        "/obstacles [sensor_msgs/msg/PointCloud2]",
    ):
        assert line in out.stdout


def test_topic_echo_prints_messages_and_latched_map(graph: RosGraph) -> None:
    out = _topic(graph, "echo", "scan", "--count", "2")
    assert out.returncode == 0, out.stderr
    assert out.stdout.count("---") == 2 and "frame_id: 'base_link'" in out.stdout
    assert "range_max: 8.0" in out.stdout and "items)'" in out.stdout
    out = _topic(graph, "echo", "/map", "--count", "1")  # transient local: arrives late too
    assert out.returncode == 0 and "resolution:" in out.stdout


def test_topic_hz_measures_the_step_rate(graph: RosGraph) -> None:
    # 8 s: the CLI's subscription matches the sim's publisher on its own time (seconds on a
    # loaded machine), and the duration counts from the subscription's creation.
    out = _topic(graph, "hz", "odom", "--duration-s", "8")
    assert out.returncode == 0, out.stderr
    rates = [float(r) for r in re.findall(r"average rate: ([\d.]+)", out.stdout)]
    assert rates and 10.0 < rates[-1] < 30.0, out.stdout


def test_topic_errors_are_one_line(graph: RosGraph) -> None:
    out = _topic(graph, "echo", "/nothing", "--count", "1", "--wait-s", "0.5")
    assert out.returncode == 2 and out.stderr.startswith("error: topic /nothing")


def test_topic_list_waits_for_the_whole_graph_under_load() -> None:
    """Three nodes, both cores kept busy while ``list`` discovers them: every topic of the
    graph is listed (a fixed 1.5 s wait used to miss some), and well before the bound."""
    g = RosGraph([sim_node(rate_hz=20.0), grouping_node(), policy_node(policy="greedy")])
    burners: list[subprocess.Popen[bytes]] = []
    try:
        g.start()
        g.wait_connected(90.0)
        wanted = {
            "/" + t
            for t in (names.SCAN, names.ODOM, names.OBSTACLES, names.MAP, names.GOAL_POSE,
                      names.GROUPS, names.CMD_MOVE, names.CMD_MOVE_STAMP, names.EPISODE)
        }  # fmt: skip
        g.wait_for(lambda: wanted <= {n for n, _ in g.observer.get_topic_names_and_types()},
                   30.0, "the observer to see every topic")  # fmt: skip
        burners = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(2)]
        t0 = time.monotonic()
        out = _topic(g, "list", "--wait-s", "30")
        took = time.monotonic() - t0
    finally:
        for p in burners:
            p.kill()
            p.wait()
        g.stop()
    assert out.returncode == 0, out.stderr
    missing = wanted - set(out.stdout.split())
    assert not missing, (missing, out.stdout)
    assert took < 30.0, f"list took {took:.1f} s: discovery never settled"


class _FakeGraph:
    """A node/executor pair whose topics appear at given times after the first poll."""

    def __init__(self, schedule: list[tuple[float, str]]) -> None:
        self.schedule = schedule
        self.t0: float | None = None

    def spin_once(self, timeout_sec: float = 0.0) -> None:
        time.sleep(timeout_sec)

    def get_topic_names_and_types(self) -> list[tuple[str, list[str]]]:
        if self.t0 is None:
            self.t0 = time.monotonic()
        age = time.monotonic() - self.t0
        own = [("/rosout", ["rcl_interfaces/msg/Log"])]
        return own + [(name, ["std_msgs/msg/String"]) for at, name in self.schedule if age >= at]

    def get_node_names_and_namespaces(self) -> list[tuple[str, str]]:
        return [("sango_topic", "/")]


@pytest.mark.parametrize(
    "schedule, settle_s, announce_s, bound_s, want, lo, hi",
    [
        # topics trickling in 0.6 s apart are all waited for; then one settle interval
        ([(0.3, "/a"), (0.9, "/b"), (1.5, "/c")], 1.0, 0.0, 10.0, ["/a", "/b", "/c"], 2.4, 4.5),
        # a node heard only at its next announcement, 2.9 s after the first: a quiet time
        # of 1.5 s alone would have returned without it; the announcement floor waits
        ([(0.1, "/a"), (2.9, "/late")], 1.5, 3.5, 10.0, ["/a", "/late"], 4.3, 6.0),
        # the floor counts from the first node's topics, not from the start: one heard at
        # 0.3 s and one 3.4 s later are both listed
        ([(0.3, "/a"), (3.7, "/late")], 1.5, 4.0, 10.0, ["/a", "/late"], 5.1, 7.0),
        # a graph complete at once still listens for the whole announcement period
        ([(0.1, "/a")], 1.0, 3.0, 10.0, ["/a"], 2.9, 4.5),
        # an empty domain waits the whole bound
        ([], 0.5, 0.0, 1.5, [], 1.4, 3.0),
        # the bound wins over a graph that keeps growing
        ([(0.2 * k, f"/t{k:02d}") for k in range(1, 40)], 1.0, 0.0, 2.0, None, 1.9, 3.5),
    ],
)
def test_discover_returns_once_the_graph_settles(
    schedule: list[tuple[float, str]],
    settle_s: float,
    announce_s: float,
    bound_s: float,
    want: list[str] | None,
    lo: float,
    hi: float,
) -> None:
    fake: Any = _FakeGraph(schedule)
    t0 = time.monotonic()
    topics = _discover(fake, fake, bound_s, settle_s, announce_s)
    took = time.monotonic() - t0
    got = [n for n, _ in topics if n != "/rosout"]
    if want is not None:
        assert got == want
    assert lo <= took <= hi, took


def test_yaml_and_rate_helpers() -> None:
    from std_msgs.msg import Header

    lines = to_yaml_lines(Header(frame_id="map"), 16)
    assert lines == ["stamp:", "  sec: 0", "  nanosec: 0", "frame_id: 'map'"]
    assert rate_report([0.0, 0.1, 0.2, 0.3]).startswith("average rate: 10.000")
