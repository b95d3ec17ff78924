"""Recording: ``sango demo --bag`` and ``sango record`` write rosbag2/MCAP directories that a
different library reads back (``mcap`` + ``mcap-ros2-support``, decoding with the schemas
stored in the file), with the graph's topics, real types, offered QoS, /clock timestamps and
the same values the project's decoders give; ``sango render --bag`` draws one."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import time
from collections import defaultdict
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rclpy.serialization import deserialize_message

from sango_msgs_py.groups import groups_from_msg
from sango_msgs_py.odom import odom_from_msg
from sango_msgs_py.scan import scan_from_msg
from sango_tools import ros_graph
from sango_tools.ros_graph import RosGraph, node_from_graph

pytestmark = pytest.mark.ros

TYPES = {
    "/scan": "sensor_msgs/msg/LaserScan",
    "/odom": "nav_msgs/msg/Odometry",
    "/goal_pose": "geometry_msgs/msg/PoseStamped",
    "/map": "nav_msgs/msg/OccupancyGrid",
    "/obstacles": "sensor_msgs/msg/PointCloud2",
    "/groups": "sensor_msgs/msg/PointCloud2",
    "/groups/markers": "visualization_msgs/msg/MarkerArray",
    "/episode": "std_msgs/msg/String",
    "/cmd_move": "std_msgs/msg/UInt8",
    "/cmd_move/stamp": "std_msgs/msg/Header",
    "/clock": "rosgraph_msgs/msg/Clock",
    "/sim_node/loop_stats": "std_msgs/msg/String",
}
SIM_STATE = ("/scan", "/odom", "/obstacles")


def sango(*args: str) -> list[str]:
    return [sys.executable, "-m", "sango_tools.cli.main", *args]


def _env(domain: int) -> dict[str, str]:
    return {
        **os.environ,
        "ROS_DOMAIN_ID": str(domain),
        "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
        "PYTHONUNBUFFERED": "1",
    }


def _stamp(msg: Any) -> int:
    return int(msg.header.stamp.sec) * 10**9 + int(msg.header.stamp.nanosec)


class Bag:
    """A bag read back with mcap + mcap-ros2-support only (never rosbags, the writer)."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.meta = yaml.safe_load((path / "metadata.yaml").read_text())[
            "rosbag2_bagfile_information"
        ]
        files = self.meta["relative_file_paths"]
        assert len(files) == 1 and files[0].endswith(".mcap")
        self.mcap = path / files[0]
        self.msgs: dict[str, list[tuple[int, Any, bytes]]] = defaultdict(list)
        self.schemas: dict[str, tuple[str, str]] = {}
        with self.mcap.open("rb") as f:
            reader = make_reader(f, decoder_factories=[DecoderFactory()])
            self.header = reader.get_header()
            summary = reader.get_summary()
            assert summary is not None
            self.channel_qos = {
                c.topic: c.metadata.get("offered_qos_profiles", "")
                for c in summary.channels.values()
            }
            for schema, channel, message, decoded in reader.iter_decoded_messages(
                log_time_order=True
            ):
                assert channel.message_encoding == "cdr"
                self.schemas[channel.topic] = (schema.name, schema.encoding)
                self.msgs[channel.topic].append((message.log_time, decoded, message.data))

    def count(self, topic: str) -> int:
        return len(self.msgs.get(topic, []))

    def last_loop_stats(self) -> dict[str, Any]:
        return json.loads(self.msgs["/sim_node/loop_stats"][-1][1].data)


@pytest.fixture(scope="module")
def demo_run(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[Path, str, Bag]]:
    tmp = tmp_path_factory.mktemp("demo-bag")
    bag_dir = tmp / "run"
    domain = ros_graph.private_domain_id()
    out = subprocess.run(
        sango(
            "demo",
            "--episodes",
            "1",
            "--bag",
            str(bag_dir),
            "--json",
            str(tmp / "ep.json"),
            "--domain-id",
            str(domain),
        ),
        capture_output=True,
        text=True,
        timeout=180,
        env=_env(domain),
    )
    assert out.returncode == 0, out.stdout + out.stderr
    yield bag_dir, out.stdout, Bag(bag_dir)


def test_demo_bag_has_every_graph_topic_with_types_and_offered_qos(
    demo_run: tuple[Path, str, Bag],
) -> None:
    bag_dir, stdout, bag = demo_run
    assert re.search(rf"{re.escape(str(bag_dir))}: \d+ messages on 12 topics", stdout), stdout
    meta = bag.meta
    assert meta["version"] == 9 and meta["storage_identifier"] == "mcap"
    assert bag.header.profile == "ros2"
    topics = {t["topic_metadata"]["name"]: t for t in meta["topics_with_message_count"]}
    assert {n: t["topic_metadata"]["type"] for n, t in topics.items()} == TYPES
    assert {n: s[0] for n, s in bag.schemas.items()} == TYPES
    assert {s[1] for s in bag.schemas.values()} == {"ros2msg"}
    for name, t in topics.items():
        assert t["message_count"] == bag.count(name), name
        assert t["topic_metadata"]["type_description_hash"].startswith("RIHS01_")
        offered = t["topic_metadata"]["offered_qos_profiles"]
        assert len(offered) == 1, (name, offered)  # one publisher each
        assert bag.channel_qos[name], name  # also in the MCAP channel metadata
        want_rel = "best_effort" if name == "/scan" else "reliable"
        want_dur = "transient_local" if name in ("/map", "/goal_pose") else "volatile"
        assert (offered[0]["reliability"], offered[0]["durability"]) == (want_rel, want_dur)
    assert sum(t["message_count"] for t in topics.values()) == meta["message_count"]
    assert meta["custom_data"]["sango.time_source"] == "clock"
    assert meta["custom_data"]["sango.scenario"] == "env-1"


def test_demo_bag_counts_match_what_the_sim_published(demo_run: tuple[Path, str, Bag]) -> None:
    bag_dir, _, bag = demo_run
    stats = bag.last_loop_stats()
    record = json.loads((bag_dir.parent / "ep.json").read_text())[0]
    assert stats["episodes_done"] == 1 and stats["episodes_started"] == 1
    steps = stats["steps"]
    assert steps == record["steps"] > 0
    for topic in (*SIM_STATE, "/clock"):  # one per step plus each episode's first state
        assert bag.count(topic) == steps + stats["episodes_started"], topic
    assert bag.count("/episode") == 1
    assert json.loads(bag.msgs["/episode"][0][1].data)["outcome"] == record["outcome"]
    assert bag.count("/map") == bag.count("/goal_pose") == 2  # this episode's and the next's
    odom_stamps = [_stamp(m) for _, m, _ in bag.msgs["/odom"]]
    assert odom_stamps == sorted(set(odom_stamps))
    for topic in ("/scan", "/obstacles", "/groups"):
        stamps = {_stamp(m) for _, m, _ in bag.msgs[topic]}
        assert stamps <= set(odom_stamps), topic
    assert bag.count("/groups") >= steps // 2


def test_demo_bag_timestamps_are_clock_time(demo_run: tuple[Path, str, Bag]) -> None:
    _, _, bag = demo_run
    clock = [(t, m.clock.sec * 10**9 + m.clock.nanosec) for t, m, _ in bag.msgs["/clock"]]
    assert all(t == value for t, value in clock), "a /clock message is stamped with itself"
    values = {v for _, v in clock}
    for topic, msgs in bag.msgs.items():
        assert {t for t, _, _ in msgs} <= values, f"{topic}: a log time that is no /clock time"
    for topic in SIM_STATE:  # published before their step's /clock: at most their stamp
        assert all(t <= _stamp(m) for t, m, _ in bag.msgs[topic]), topic
    times = [t for msgs in bag.msgs.values() for t, _, _ in msgs]
    assert bag.meta["starting_time"]["nanoseconds_since_epoch"] == min(times)
    assert bag.meta["duration"]["nanoseconds"] == max(times) - min(times)


def test_demo_bag_decodes_like_the_project_decoders(demo_run: tuple[Path, str, Bag]) -> None:
    from nav_msgs.msg import Odometry
    from sensor_msgs.msg import LaserScan, PointCloud2

    _, _, bag = demo_run
    for _, m, raw in bag.msgs["/scan"]:
        ours = scan_from_msg(deserialize_message(raw, LaserScan))
        ranges = np.asarray(m.ranges, dtype=np.float64)
        ranges = np.where(ranges == np.inf, np.float32(m.range_max), ranges)
        assert np.array_equal(ours.ranges, ranges)
        assert ours.stamp_ns == _stamp(m) and ours.frame_id == m.header.frame_id
        assert ours.angle_increment == m.angle_increment and ours.angle_min == m.angle_min
    for _, m, raw in bag.msgs["/odom"]:
        ours = odom_from_msg(deserialize_message(raw, Odometry))
        p, v = m.pose.pose.position, m.twist.twist.linear
        assert np.array_equal(ours.xy, [p.x, p.y]) and np.array_equal(ours.vel_xy, [v.x, v.y])
        assert ours.stamp_ns == _stamp(m)
    seen_groups = 0
    for _, m, raw in bag.msgs["/groups"]:
        ours = groups_from_msg(deserialize_message(raw, PointCloud2))
        rows = _cloud_rows(m)
        assert ours.stamp_ns == _stamp(m)
        ids = [int(i) for i in dict.fromkeys(rows["group_id"].tolist())]
        assert [g.id for g in ours.groups] == ids
        for g, xy in zip(ours.groups, ours.member_xy):
            block = rows[rows["group_id"] == g.id]
            mem, hull = block[block["kind"] == 0], block[block["kind"] == 1]
            assert g.members == tuple(int(i) for i in mem["index"])
            assert g.core == tuple(int(i) for i, c in zip(mem["index"], mem["is_core"]) if c)
            assert g.centroid == (block["centroid_x"][0], block["centroid_y"][0])
            assert g.radius_m == block["radius"][0] and g.visible == bool(block["visible"][0])
            assert np.array_equal(g.hull, np.stack([hull["x"], hull["y"]], axis=1).reshape(-1, 2))
            assert np.array_equal(xy, np.stack([mem["x"], mem["y"]], axis=1), equal_nan=True)
            seen_groups += 1
    assert seen_groups > 0, "the run had no groups to compare"


def _cloud_rows(m: Any) -> np.ndarray:
    """A PointCloud2 decoded by mcap-ros2-support as a numpy structured array (its own
    fields and offsets, independent of sango_msgs_py.cloud)."""
    kinds = {1: "i1", 2: "u1", 3: "i2", 4: "u2", 5: "i4", 6: "u4", 7: "f4", 8: "f8"}
    order = ">" if m.is_bigendian else "<"
    dtype = np.dtype(
        {
            "names": [f.name for f in m.fields],
            "formats": [order + kinds[f.datatype] for f in m.fields],
            "offsets": [f.offset for f in m.fields],
            "itemsize": m.point_step,
        }
    )
    return np.frombuffer(bytes(m.data), dtype=dtype, count=m.width * m.height)


def test_render_draws_the_recorded_run(demo_run: tuple[Path, str, Bag], tmp_path: Path) -> None:
    import imageio.v2 as imageio

    bag_dir, _, bag = demo_run
    gif = tmp_path / "ep.gif"
    out = subprocess.run(
        sango("render", "--bag", str(bag_dir), "--out", str(gif)),
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 0, out.stdout + out.stderr
    steps = bag.count("/odom")
    assert f"{steps} steps of 1 episode" in out.stdout, out.stdout
    frames = imageio.mimread(gif)
    assert len(frames) == steps and frames[0].ndim == 3
    assert len({f.tobytes() for f in frames}) > 1, "the robot moves between frames"


def _mutated_copy(bag_dir: Path, out: Path, mutate: Any) -> Path:
    """A copy of the bag at ``bag_dir`` whose messages pass through ``mutate(topic, msgtype,
    data)`` -> (msgtype, data): a hostile or damaged bag made from a real one."""
    from rosbags.rosbag2 import Reader, Writer
    from rosbags.rosbag2.enums import StoragePlugin

    writer = Writer(out, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    conns: dict[tuple[str, str], Any] = {}
    with Reader(bag_dir) as reader:
        for conn, stamp, data in reader.messages():
            msgtype, data = mutate(conn.topic, conn.msgtype, data)
            key = (conn.topic, msgtype)
            if key not in conns:
                conns[key] = writer.add_connection(
                    conn.topic, msgtype, msgdef="string data", rihs01="RIHS01_" + "0" * 64
                )
            writer.write(conns[key], stamp, data)
    writer.close()
    return out


def test_render_never_imports_what_a_bag_names_as_a_type(
    demo_run: tuple[Path, str, Bag], tmp_path: Path
) -> None:
    """A bag's metadata names each topic's type; render reads only the types it draws, so a
    type naming some other module (here one beside the bag, on the path of ``python -m``) is
    refused, and that module never runs."""
    bag_dir, _, _ = demo_run
    pkg = tmp_path / "evilpkg"
    (pkg / "msg").mkdir(parents=True)
    marker = tmp_path / "imported"
    for init in (pkg / "__init__.py", pkg / "msg" / "__init__.py"):
        init.write_text(f"open({str(marker)!r}, 'w').close()\nclass X: pass\n")
    bag = _mutated_copy(
        bag_dir,
        tmp_path / "bag",
        lambda topic, msgtype, data: (
            ("evilpkg/msg/X", data) if topic == "/odom" else (msgtype, data)
        ),
    )
    out = subprocess.run(
        sango("render", "--bag", str(bag), "--out", str(tmp_path / "x.gif")),
        capture_output=True, text=True, timeout=120, cwd=tmp_path,
    )  # fmt: skip
    assert out.returncode == 2, out.stdout + out.stderr
    assert "/odom holds 'evilpkg/msg/X' messages, not nav_msgs/msg/Odometry" in out.stderr
    assert not marker.exists(), "the bag's type name imported a module"
    assert not (tmp_path / "x.gif").exists()


def test_render_names_a_damaged_message_in_one_line(
    demo_run: tuple[Path, str, Bag], tmp_path: Path
) -> None:
    bag_dir, _, _ = demo_run
    bag = _mutated_copy(
        bag_dir,
        tmp_path / "bag",
        lambda topic, msgtype, data: (msgtype, b"\x00\x01\x00\x00garbage") if topic == "/odom"
        else (msgtype, data),
    )  # fmt: skip
    out = subprocess.run(
        sango("render", "--bag", str(bag), "--out", str(tmp_path / "x.gif")),
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert out.returncode == 2, out.stdout + out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "cannot read the bag at a /odom message" in lines[0], out.stderr
    assert "Traceback" not in out.stderr


def test_render_refuses_a_file_compressed_bag(
    demo_run: tuple[Path, str, Bag], tmp_path: Path
) -> None:
    """Reading one, rosbags decompresses each whole file to disk first: a small bag could
    fill it. Refused before anything is decompressed."""
    import shutil

    bag_dir, _, _ = demo_run
    bag = tmp_path / "bag"
    shutil.copytree(bag_dir, bag)
    meta = bag / "metadata.yaml"
    text = re.sub(r"compression_mode: .*", "compression_mode: file", meta.read_text())
    meta.write_text(re.sub(r"compression_format: .*", "compression_format: zstd", text))
    out = subprocess.run(
        sango("render", "--bag", str(bag), "--out", str(tmp_path / "x.gif")),
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert out.returncode == 2 and "file-compressed bags are not read here" in out.stderr


@pytest.mark.slow  # flaky in CI: 1 of 2 fresh-clone runs lost the first 2 steps
def test_a_played_bag_regroups_exactly_as_recorded(demo_run: tuple[Path, str, Bag]) -> None:
    """Replay like a ROS system: ``sango play`` publishes the recorded obstacles and odom into
    a fresh grouping node, which publishes the recorded groups again, byte for byte (the
    grouping is a function of its inputs and their stamps, and the demo's bag holds every
    step from the first: the demo waits for each publisher's end of the match)."""
    from sensor_msgs.msg import PointCloud2

    from sango_msgs_py import names
    from sango_msgs_py.qos import profile_for

    bag_dir, _, bag = demo_run
    recorded = [raw for _, _, raw in bag.msgs["/groups"]]
    steps = [_stamp(m) for _, m, _ in bag.msgs["/obstacles"]]
    grouped = [_stamp(m) for _, m, _ in bag.msgs["/groups"]]
    assert grouped == steps and len(steps) > 10, (
        f"steps without recorded groups: {sorted(set(steps) - set(grouped))} of {steps}"
    )
    graph = RosGraph([node_from_graph("grouping_node")])
    got: list[bytes] = []
    proc = None
    try:
        graph.start()
        graph.wait_connected(90.0)
        obs = graph.observer
        obs.create_subscription(
            PointCloud2, names.GROUPS, got.append, profile_for(names.GROUPS), raw=True
        )
        assert graph.wait_matched({names.GROUPS: [obs.get_name()]}, timeout_s=60.0)
        proc = subprocess.Popen(
            sango("play", "--bag", str(bag_dir), "--topics", "obstacles", "odom",
                  "--rate", "4", "--wait-s", "30", "--domain-id", str(graph.domain_id)),
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
            env=_env(graph.domain_id),
        )  # fmt: skip
        graph.wait_for(lambda: proc.poll() is not None, 120.0, "sango play to finish")
        end = time.monotonic() + 10.0
        while len(got) < len(recorded) and time.monotonic() < end:
            graph.spin_once(0.05)
        text = proc.stdout.read() if proc.stdout else ""
    finally:
        if proc is not None and proc.poll() is None:
            proc.kill()
            proc.wait()
        graph.stop()
    assert proc.returncode == 0, text
    assert f"/obstacles: {bag.count('/obstacles')}" in text and "note:" not in text, text

    def stamps(raws: list[bytes]) -> list[int]:
        return [_stamp(deserialize_message(r, PointCloud2)) for r in raws]

    assert stamps([bytes(g) for g in got]) == stamps(recorded), text
    assert [bytes(g) for g in got] == recorded


def test_play_refuses_what_it_cannot_play_in_one_line(
    demo_run: tuple[Path, str, Bag], tmp_path: Path
) -> None:
    """A topic not in the bag, a damaged message (refused before it reaches a node), a
    directory that is not a bag, a rate of nothing: one error line each, exit 2."""
    bag_dir, _, _ = demo_run
    damaged = _mutated_copy(
        bag_dir,
        tmp_path / "bag",
        lambda topic, msgtype, data: (msgtype, b"\x00\x01\x00\x00garbage") if topic == "/odom"
        else (msgtype, data),
    )  # fmt: skip
    domain = ros_graph.private_domain_id()
    cases = [
        (("--bag", str(bag_dir), "--topics", "nope"), "no topic /nope in the bag"),
        (("--bag", str(damaged), "--topics", "odom"), "cannot play the bag at /odom message 1"),
        (("--bag", str(tmp_path)), "not a rosbag2 directory"),
        (("--bag", str(bag_dir), "--rate", "0"), "--rate must be > 0"),
    ]
    for argv, needle in cases:
        out = subprocess.run(
            sango("play", *argv, "--wait-s", "0", "--domain-id", str(domain)),
            capture_output=True, text=True, timeout=120, env=_env(domain),
        )  # fmt: skip
        lines = [ln for ln in out.stderr.splitlines() if ln.startswith("error:")]
        assert out.returncode == 2 and len(lines) == 1 and needle in lines[0], out.stderr
        assert "Traceback" not in out.stderr


def test_bag_info_refuses_custom_data_that_is_not_strings(
    demo_run: tuple[Path, str, Bag], tmp_path: Path
) -> None:
    """A nest of YAML aliases in custom_data would print as gigabytes (9**8 strings here)."""
    import shutil

    from sango_tools.record import RecordError, bag_info

    bag_dir, _, _ = demo_run
    bag = tmp_path / "bag"
    shutil.copytree(bag_dir, bag)
    meta = bag / "metadata.yaml"
    lol = "x0: &x0 [" + ", ".join(['"xxxxxxxx"'] * 9) + "]\n"
    for i in range(1, 9):
        lol += f"x{i}: &x{i} [" + ", ".join([f"*x{i - 1}"] * 9) + "]\n"
    text = meta.read_text()
    text = re.sub(r"custom_data:\n", "custom_data:\n    bomb: *x8\n", text, count=1)
    meta.write_text(lol + text)
    with pytest.raises(RecordError, match="custom_data is not a mapping of strings"):
        bag_info(bag)


def test_message_class_imports_only_registered_ros_messages() -> None:
    from sango_tools.record import message_class

    assert message_class("nav_msgs/msg/Odometry").__name__ == "Odometry"
    assert message_class("std_srvs/srv/Trigger_Event").__name__ == "Trigger_Event"
    for name in (
        "this/msg/X",
        "os/path/join",
        "nav_msgs/msg/NoSuch",
        "../x/msg/Y",
        "std_msgs",
        "std_srvs/srv/Trigger",  # a service, not a message
        "nav_msgs/msg/Odometry_Event",
    ):
        with pytest.raises(ImportError):
            message_class(name)
    assert "this" not in sys.modules


def test_record_command_records_a_graph_that_starts_later(tmp_path: Path) -> None:
    """``sango record --episodes 1 --topics ...`` started before a graph starts here: only
    those topics, /clock time, and the same odom messages an in-test subscriber received."""
    from nav_msgs.msg import Odometry
    from std_msgs.msg import String
    from std_srvs.srv import SetBool

    from sango_msgs_py import names
    from sango_policy.models import shipped_model_path

    policy = {"policy": "ppo"} if shipped_model_path("env-1", True) else {"policy": "greedy"}
    graph = RosGraph(
        [
            node_from_graph(
                "sim_node",
                scenario="env-1",
                autostart=False,
                step_on_command=True,
                rate_hz=20.0,
                max_episodes=1,
            ),
            node_from_graph("grouping_node"),
            node_from_graph("policy_node", scenario="env-1", grouping=True, **policy),
        ]
    )
    bag_dir = tmp_path / "rec"
    odom: list[int] = []
    stats: list[str] = []
    proc = None
    try:
        # The recorder starts first: it finds the topics as the nodes come up.
        proc = subprocess.Popen(
            sango(
                "record",
                "--out",
                str(bag_dir),
                "--episodes",
                "1",
                "--timeout-s",
                "120",
                "--topics",
                "scan",
                "odom",
                "/episode",
            ),
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            env=_env(graph.domain_id),
        )
        graph.start()
        graph.wait_connected(90.0)
        with (
            graph.subscription(Odometry, names.ODOM, lambda m: odom.append(_stamp(m))) as s1,
            graph.subscription(
                String, "/sim_node/loop_stats", lambda m: stats.append(m.data)
            ) as s2,
        ):
            graph.wait_for(
                lambda: s1.get_publisher_count() > 0 and s2.get_publisher_count() > 0,
                60.0,
                "this test's subscriptions",
            )
            # The sim's own end of every match too: the first step then reaches the recorder
            # and this test (the recorder's end alone is not enough for that).
            me = graph.observer.get_name()
            assert graph.wait_matched({
                "/scan": ["sango_recorder"], "/odom": ["sango_recorder", me],
                "/episode": ["sango_recorder"], "/clock": ["sango_recorder"],
            })  # fmt: skip
            graph.call(SetBool, "/sim_node/pause", SetBool.Request(data=False))
            graph.wait_for(lambda: proc.poll() is not None, 120.0, "sango record to finish")
            graph.wait_for(lambda: '"episodes_done": 1' in (stats or [""])[-1], 10.0, "stats")
        text = proc.stdout.read() if proc.stdout else ""
    finally:
        if proc is not None and proc.poll() is None:
            proc.kill()
            proc.wait()
        graph.stop()
    assert proc.returncode == 0, text
    assert "/odom [nav_msgs/msg/Odometry]" in text and "(rosbag2, MCAP)" in text, text
    bag = Bag(bag_dir)
    assert set(bag.msgs) == {"/scan", "/odom", "/episode"}
    assert bag.meta["custom_data"]["sango.time_source"] == "clock"
    assert [_stamp(m) for _, m, _ in bag.msgs["/odom"]] == odom
    last = json.loads(stats[-1])
    assert bag.count("/scan") == last["steps"] + last["episodes_started"]
    assert all(t <= _stamp(m) for t, m, _ in bag.msgs["/odom"])


def test_record_bad_output_is_one_error_line(tmp_path: Path) -> None:
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "x").write_text("x")
    (tmp_path / "file").write_text("x")
    for out_dir, what in (
        (tmp_path / "full", "not empty"),
        (tmp_path / "file" / "bag", "not a directory"),
    ):
        out = subprocess.run(
            sango("record", "--out", str(out_dir), "--duration-s", "1"),
            capture_output=True,
            text=True,
            timeout=60,
        )
        assert out.returncode == 2, out.stderr
        assert out.stderr.startswith("error: --out") and what in out.stderr, out.stderr
        assert out.stderr.count("\n") == 1 and "Traceback" not in out.stderr
    assert not (tmp_path / "file").is_dir()
    assert os.listdir(tmp_path / "full") == ["x"]


@pytest.mark.parametrize("signals", [("SIGTERM",), ("SIGINT", "SIGINT"), ("SIGTERM", "SIGTERM")])
def test_record_closes_its_bag_on_any_stop(tmp_path: Path, signals: tuple[str, ...]) -> None:
    """A SIGTERM just after the start killed `sango record` (143) before its handler was in
    place, and a second signal while the bag was closing (about a second) left it without
    its metadata: in both cases a bag no reader opens, in a directory a new run refuses."""
    import signal
    import time

    out = tmp_path / "bag"
    domain = 150 + len(signals)
    proc = subprocess.Popen(
        sango("record", "--out", str(out)),
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=_env(domain),
    )  # fmt: skip
    try:
        assert proc.stdout is not None
        assert proc.stdout.readline().startswith("sango record:")
        if len(signals) == 2:
            time.sleep(3.0)  # recording
        for name in signals:
            proc.send_signal(getattr(signal, name))
            time.sleep(0.02)
        _, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
    # A second signal that comes once the bag is closed, while the interpreter exits (its
    # handlers are the defaults again by then), ends the process by that signal.
    assert proc.returncode in (0, 130) or (len(signals) == 2 and proc.returncode < 0), err
    assert "Traceback" not in err, err
    if out.exists() or len(signals) == 2:  # a stop before the bag was opened leaves none
        assert (out / "metadata.yaml").is_file(), err
        assert Bag(out).meta["custom_data"]["sango.time_source"] == "wall"
