"""``sango topic list | echo | hz`` against a running sim node (rclpy graph API only)."""

from __future__ import annotations

import re
import subprocess
from collections.abc import Iterator

import pytest
from test_ros_demo import sango  # tests/ros is on sys.path (rootdir-relative import)

from sango_tools.cli.commands.topic import rate_report, to_yaml_lines
from sango_tools.ros_graph import RosGraph, sim_node

pytestmark = pytest.mark.ros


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
    out = _topic(graph, "hz", "odom", "--duration-s", "3.2")
    assert out.returncode == 0, out.stderr
    rates = [float(r) for r in re.findall(r"average rate: ([\d.]+)", out.stdout)]
    assert rates and 10.0 < rates[-1] < 30.0, out.stdout


def test_topic_errors_are_one_line(graph: RosGraph) -> None:
    out = _topic(graph, "echo", "/nothing", "--count", "1", "--wait-s", "0.5")
    assert out.returncode == 2 and out.stderr.startswith("error: topic /nothing")


def test_yaml_and_rate_helpers() -> None:
    from std_msgs.msg import Header

    lines = to_yaml_lines(Header(frame_id="map"), 16)
    assert lines == ["stamp:", "  sec: 0", "  nanosec: 0", "frame_id: 'map'"]
    assert rate_report([0.0, 0.1, 0.2, 0.3]).startswith("average rate: 10.000")
