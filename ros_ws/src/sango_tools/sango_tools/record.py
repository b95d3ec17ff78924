"""Record the topics of a running ROS 2 graph to a rosbag2 directory (MCAP storage).

:class:`BagRecorder` is a client library, not a node process: an rclpy node in its own
context (like :class:`sango_tools.ros_graph.RosGraph`'s observer) spun by a background
thread. It discovers the graph's topics (and keeps discovering, so topics that appear later
are recorded from then on), subscribes to each with ``raw=True`` (the CDR bytes as the
publisher serialized them, written unchanged) and a QoS compatible with every publisher
(best effort if any publisher is, transient local if all are, so latched ``map`` and
``goal_pose`` come too), and writes them with ``rosbags.rosbag2.Writer``:

- ``DIR/metadata.yaml`` (rosbag2 version 9, the Jazzy format) and ``DIR/DIR.mcap`` (zstd
  compressed chunks; schemas are the ROS 2 Jazzy message definitions, ``ros2msg``);
- each topic's real type (from the graph), type hash, and the QoS profiles its publishers
  offered (``offered_qos_profiles``);
- timestamps in **simulated time** when the graph has a ``/clock`` publisher: a message's
  timestamp is its receive time expressed in ``/clock`` time, i.e. the value of the last
  ``/clock`` received before it (by the middleware's receive timestamps, so callback order
  does not matter). The sim node publishes ``/clock`` after a step's ``odom``, ``scan`` and
  ``obstacles``, so those carry the previous step's clock and everything caused by the step
  (``groups``, ``cmd_move``, ``episode``) carries its own. Messages received before the
  first ``/clock`` get its value. Without a ``/clock`` publisher, receive (wall) time.

By default every topic is recorded except ``/rosout``, ``/parameter_events`` and hidden
topics (a name part starting with ``_``); ``topics=`` restricts it to a list.
"""

from __future__ import annotations

import contextlib
import functools
import importlib
import os
import re
import signal
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rosbags.interfaces import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from rosbags.rosbag2 import Reader, Writer
from rosbags.rosbag2.enums import CompressionFormat, CompressionMode, StoragePlugin
from rosbags.rosbag2.errors import ReaderError, WriterError
from rosbags.typesys import Stores, get_typestore

from sango_msgs_py import names

DEFAULT_EXCLUDE = ("/rosout", "/parameter_events")
"""Topics every node has; not part of what a graph does."""
CLOCK = names.CLOCK
DISCOVERY_PERIOD_S = 0.2
REORDER_S = 0.25
"""How long a received message waits before it is written, so that messages taken from
different subscriptions are written in the order they were received."""
CLOCK_DECIDE_S = 5.0
"""No ``/clock`` publisher this long after the first message: the bag uses receive (wall)
time."""
SUBSCRIPTION_DEPTH = 1000
NOT_QUIET = (
    names.SIM_LOOP_STATS,
    "/" + names.CMD_MOVE,
    "/" + names.CMD_VEL,
)
"""Topics that go on while the graph has nothing more to say (the sim's 1 Hz stats, the
policy's watchdog STAY and its cmd_vel): they do not hold a stop's linger open. A step's
answer comes with its ``cmd_move/stamp`` echo, which does."""
LINGER_CAP = 4.0
"""A stop's linger ends after this many times its length even while messages keep coming
(a graph that goes on publishing)."""


class RecordError(RuntimeError):
    """The output cannot be written, or the graph cannot be recorded."""


def check_out_dir(path: str | Path) -> Path:
    """The bag directory ``path`` if it can be created (or is an empty directory).

    Raises RecordError when it exists and is not an empty directory, or when its nearest
    existing ancestor is not a directory we can write to (checked by creating a directory).
    """
    out = Path(path).expanduser()
    if out.exists() or out.is_symlink():
        if not out.is_dir():
            raise RecordError(f"{path}: exists and is not a directory")
        if any(out.iterdir()):
            raise RecordError(f"{path}: directory exists and is not empty")
    parent = out.resolve()
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise RecordError(f"{path}: {parent} is not a directory")
    try:
        probe = tempfile.mkdtemp(prefix=".sango-record-", dir=parent)
    except OSError as exc:
        raise RecordError(f"{path}: cannot write to {parent} ({exc.strerror})") from None
    os.rmdir(probe)
    return out


_TYPE_NAME = re.compile(r"([A-Za-z][A-Za-z0-9_]*)/(msg|srv|action)/([A-Z][A-Za-z0-9]*)(_\w+)?")
"""A ROS message type name: ``pkg/msg/Type``, or one a service or an action defines
(``pkg/srv/Type_Event``, ``pkg/action/Type_FeedbackMessage``): ROS 2's rules for names."""


def _interface_prefixes() -> list[Path]:
    """Where installed ROS interface packages are registered: $AMENT_PREFIX_PATH, and this
    environment's prefix (the venv holding rclpy from PyPI)."""
    paths = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    return [Path(p) for p in (*paths, sys.prefix)]


def _registered(pkg: str, kind: str, name: str) -> bool:
    """Whether an installed ROS package registers the interface ``pkg/kind/name`` (the ament
    index's ``rosidl_interfaces`` resource lists each package's interface files)."""
    for prefix in _interface_prefixes():
        index = prefix / "share" / "ament_index" / "resource_index" / "rosidl_interfaces" / pkg
        try:
            files = index.read_text().split()
        except (OSError, UnicodeDecodeError):
            continue
        if f"{kind}/{name}.{kind}" in files or f"{kind}/{name}.idl" in files:
            return True
    return False


def message_class(type_name: str) -> Any:
    """``pkg/msg/Type`` -> the generated rclpy message class (ImportError if not here).

    The name comes from a bag's metadata or from the graph, so it is untrusted: only a
    message an installed ROS package registers is imported (any other module name would
    otherwise be imported, and run, on a bag's say)."""
    m = _TYPE_NAME.fullmatch(type_name)
    if m is None:
        raise ImportError(f"{type_name!r}: not a ROS message type name (pkg/msg/Type)")
    pkg, kind, base, suffix = m.groups()
    if (kind == "msg") == bool(suffix) or not _registered(pkg, kind, base):
        raise ImportError(f"{type_name}: no installed ROS package registers this message")
    name = base + (suffix or "")
    module = importlib.import_module(f"{pkg}.{kind}")
    try:
        return getattr(module, name)
    except AttributeError:
        raise ImportError(f"{type_name}: no such message in {pkg}.{kind}") from None


def full_name(topic: str) -> str:
    """A topic as the graph lists it (``scan`` -> ``/scan``)."""
    return topic if topic.startswith("/") else "/" + topic


def _hidden(topic: str) -> bool:
    return any(part.startswith("_") for part in topic.split("/"))


def _qos_time(duration: Any) -> QosTime:
    ns = int(duration.nanoseconds)
    return QosTime(sec=ns // 1_000_000_000, nsec=ns % 1_000_000_000)


def offered_qos(profile: Any) -> Qos:
    """An rclpy QoSProfile (as a publisher's endpoint info reports it) as rosbags' Qos."""
    return Qos(
        history=QosHistory[profile.history.name],
        depth=int(profile.depth),
        reliability=QosReliability[profile.reliability.name],
        durability=QosDurability[profile.durability.name],
        deadline=_qos_time(profile.deadline),
        lifespan=_qos_time(profile.lifespan),
        liveliness=QosLiveliness[profile.liveliness.name],
        liveliness_lease_duration=_qos_time(profile.liveliness_lease_duration),
        avoid_ros_namespace_conventions=bool(profile.avoid_ros_namespace_conventions),
    )


def subscription_qos(offered: Sequence[Any]) -> Any:
    """A subscription QoS that matches every offered profile (rosbag2's adaptive QoS)."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    reliable = all(p.reliability == ReliabilityPolicy.RELIABLE for p in offered)
    latched = bool(offered) and all(
        p.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in offered
    )
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=SUBSCRIPTION_DEPTH,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
    )


@dataclass
class RecordedTopic:
    """One topic of the bag: its type, the QoS its publishers offered, messages written."""

    name: str
    msgtype: str
    offered: list[Qos]
    connection: Any
    msg_class: Any
    subscription: Any = None
    count: int = 0

    @property
    def is_episode(self) -> bool:
        """An ``episode`` topic (JSON records of finished episodes)."""
        return (
            self.name.rsplit("/", 1)[-1] == names.EPISODE and self.msgtype == "std_msgs/msg/String"
        )


@dataclass
class RecordSummary:
    """What a finished recording wrote."""

    path: Path
    topics: dict[str, tuple[str, int]]
    """topic -> (type, messages)"""
    start_ns: int
    end_ns: int
    time_source: str
    """``clock`` (simulated time from /clock) or ``wall`` (receive time)."""
    skipped: dict[str, str] = field(default_factory=dict)
    """topic -> why it was not recorded"""

    @property
    def messages(self) -> int:
        return sum(n for _, n in self.topics.values())

    @property
    def duration_s(self) -> float:
        return max(0, self.end_ns - self.start_ns) / 1e9

    @property
    def size_bytes(self) -> int:
        return sum(p.stat().st_size for p in self.path.rglob("*") if p.is_file())


@dataclass(order=True)
class _Pending:
    received_ns: int
    seq: int
    topic: str = field(compare=False)
    data: bytes = field(compare=False)
    clock_ns: int | None = field(compare=False, default=None)


@contextlib.contextmanager
def _signals_held() -> Iterator[None]:
    """SIGINT and SIGTERM ignored for the block (in the main thread; elsewhere nothing is
    changed), then their handlers back: what closes a bag must run to its end."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = {s: signal.signal(s, signal.SIG_IGN) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for s, handler in old.items():
            signal.signal(s, handler)


class BagRecorder:
    """Records a graph's topics to a rosbag2/MCAP directory; see the module docstring.

    ``start()`` opens the bag and starts recording in a background thread; ``stop()``
    writes what is still buffered, closes the bag (metadata.yaml) and returns a
    :class:`RecordSummary`. Use it as a context manager to stop on exit.
    """

    def __init__(
        self,
        out: str | Path,
        *,
        domain_id: int | None = None,
        topics: Iterable[str] | None = None,
        exclude: Iterable[str] = DEFAULT_EXCLUDE,
        custom_data: Mapping[str, str] | None = None,
        compress: bool = True,
        node_name: str = "sango_recorder",
    ) -> None:
        self.out = check_out_dir(out)
        self.domain_id = (
            domain_id if domain_id is not None else int(os.environ.get("ROS_DOMAIN_ID", "0") or 0)
        )
        self.wanted = None if topics is None else {full_name(t) for t in topics}
        self.exclude = {full_name(t) for t in exclude}
        self.custom_data = dict(custom_data or {})
        self.compress = compress
        self.node_name = node_name
        self.topics: dict[str, RecordedTopic] = {}
        self.skipped: dict[str, str] = {}
        self.episodes: list[dict[str, Any]] = []
        """Finished-episode records seen on ``episode`` topics (outcome not ``reset``)."""
        self.last_clock_ns: int | None = None
        self.time_source: str | None = None
        self._writer: Writer | None = None
        self._typestore = get_typestore(Stores.ROS2_JAZZY)
        self._ctx: Any = None
        self._node: Any = None
        self._executor: Any = None
        self._thread: threading.Thread | None = None
        self._stopping = threading.Event()
        self._error: BaseException | None = None
        self._pending: list[_Pending] = []
        self._seq = 0
        self._clock_sub: Any = None
        self._clock_class: Any = None
        self._write_clock = False
        self._clock_ns: int | None = None  # /clock time of the last message written
        self._first_message_mono: float | None = None
        self._last_message_mono = 0.0
        self._first_ns: int | None = None
        self._last_ns = 0

    # ------------------------------------------------------------------ lifecycle
    def start(self) -> BagRecorder:
        """Open the bag and start recording (returns self)."""
        os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.signals import SignalHandlerOptions

        try:
            if self.out.is_dir():
                self.out.rmdir()  # an empty directory: the writer creates it
        except OSError as exc:  # another recorder began writing into it meanwhile
            raise RecordError(f"{self.out}: {exc.strerror or exc}") from None
        writer = Writer(self.out, version=Writer.VERSION_LATEST, storage_plugin=StoragePlugin.MCAP)
        if self.compress:
            writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        try:
            writer.open()
        except (WriterError, OSError) as exc:
            raise RecordError(f"{self.out}: {exc}") from None
        self._writer = writer
        try:
            self._ctx = rclpy.Context()
            rclpy.init(
                context=self._ctx,
                domain_id=self.domain_id,
                signal_handler_options=SignalHandlerOptions.NO,
            )
            self._node = rclpy.create_node(
                self.node_name,
                context=self._ctx,
                enable_rosout=False,
                start_parameter_services=False,
            )
            self._executor = SingleThreadedExecutor(context=self._ctx)
            self._executor.add_node(self._node)
        except BaseException:
            self._finish_writer()  # an empty but valid bag
            if self._ctx is not None:
                self._ctx.try_shutdown()
            raise
        self._thread = threading.Thread(target=self._run, name="sango-recorder", daemon=True)
        self._thread.start()
        return self

    @property
    def is_open(self) -> bool:
        """Whether the bag is open: :meth:`start` opened it and :meth:`stop` has not closed it
        (a stop during :meth:`start` closes it there)."""
        return self._writer is not None

    def stop(self, linger_s: float = 0.0) -> RecordSummary:
        """Keep recording until ``linger_s`` has passed without a message (NOT_QUIET's
        aside; at most
        LINGER_CAP times ``linger_s``: what a run's last step caused, its groups and
        command, may still be on its way on a loaded machine), then write everything and
        close the bag. A Ctrl-C or SIGTERM during the linger ends it; during the close (about
        a second) they are held off (:func:`_signals_held`), so an impatient second Ctrl-C
        cannot leave a bag without its metadata."""
        try:
            if linger_s > 0 and self._thread is not None:
                t0 = time.monotonic()
                while (now := time.monotonic()) < t0 + LINGER_CAP * linger_s:
                    if now - max(t0, self._last_message_mono) >= linger_s:
                        break
                    time.sleep(0.02)
        except KeyboardInterrupt:
            pass
        with _signals_held():
            self._stopping.set()
            if self._thread is not None:
                self._thread.join(timeout=10.0)
                self._thread = None
            try:
                if self._writer is not None:
                    self._flush(None)
                    self._finish_writer()
            finally:
                self._shutdown_node()
        if self._error is not None:
            raise RecordError(f"recording failed: {self._error}") from self._error
        return self.summary()

    def summary(self) -> RecordSummary:
        return RecordSummary(
            path=self.out,
            topics={t.name: (t.msgtype, t.count) for t in self.topics.values()},
            start_ns=self._first_ns or 0,
            end_ns=self._last_ns,
            time_source=self.time_source or "wall",
            skipped=dict(self.skipped),
        )

    def __enter__(self) -> BagRecorder:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        if self._writer is not None:
            self.stop()

    def _finish_writer(self) -> None:
        writer, self._writer = self._writer, None
        assert writer is not None
        writer.set_custom_data("sango.time_source", self.time_source or "wall")
        for key, value in self.custom_data.items():
            writer.set_custom_data(key, str(value))
        writer.close()

    def _shutdown_node(self) -> None:
        if self._node is not None:
            self._executor.remove_node(self._node)
            self._node.destroy_node()
            self._executor.shutdown(timeout_sec=1.0)
            self._ctx.try_shutdown()
            self._node = self._executor = self._ctx = None

    # ------------------------------------------------------------------ queries
    def count(self, topic: str) -> int:
        """Messages received so far on ``topic`` (written or still buffered)."""
        t = self.topics.get(full_name(topic))
        pending = sum(p.topic == full_name(topic) for p in list(self._pending))
        return (t.count if t is not None else 0) + pending

    def recording(self, topic: str) -> bool:
        """Whether ``topic`` is subscribed and matched with at least one publisher."""
        t = self.topics.get(full_name(topic))
        return t is not None and t.subscription.get_publisher_count() > 0

    def wait_for(self, done: Callable[[], bool], timeout_s: float, what: str) -> None:
        """Wait (the recorder thread spins) until ``done()``; RecordError on timeout."""
        deadline = time.monotonic() + timeout_s
        while not done():
            self._raise_error()
            if time.monotonic() > deadline:
                raise RecordError(f"timed out after {timeout_s:g} s waiting for {what}")
            time.sleep(0.02)

    def wait_topics(self, topics: Iterable[str], timeout_s: float = 10.0) -> None:
        """Wait until each of ``topics`` is being recorded, its subscription matched with a
        publisher (so a message published from now on is recorded)."""
        wanted = [full_name(t) for t in topics]
        self.wait_for(
            lambda: all(self.recording(t) for t in wanted),
            timeout_s,
            f"subscriptions to {', '.join(wanted)}",
        )

    def _raise_error(self) -> None:
        if self._error is not None:
            raise RecordError(f"recording failed: {self._error}") from self._error

    # ------------------------------------------------------------------ the thread
    def _run(self) -> None:
        try:
            next_discovery = 0.0
            next_flush = 0.0
            while not self._stopping.is_set():
                now = time.monotonic()
                if now >= next_discovery:
                    self._discover()
                    next_discovery = now + DISCOVERY_PERIOD_S
                if now >= next_flush:
                    self._flush(time.time_ns() - int(REORDER_S * 1e9))
                    next_flush = now + 0.1
                self._executor.spin_once(timeout_sec=0.02)
            # What is already in the middleware's queues still counts.
            for _ in range(10000):
                before = self._seq
                self._executor.spin_once(timeout_sec=0.0)
                if self._seq == before:
                    break
        except BaseException as exc:  # reported by stop() and wait_for()
            self._error = exc

    def _discover(self) -> None:
        node = self._node
        own = (self.node_name, node.get_namespace())
        for topic, types in node.get_topic_names_and_types():
            if topic in self.topics or topic in self.skipped:
                continue
            clock_only = False
            if self.wanted is not None:
                if topic not in self.wanted:
                    clock_only = topic == CLOCK
                    if not clock_only:
                        continue
            elif topic in self.exclude or _hidden(topic):
                continue
            if clock_only and self._clock_sub is not None:
                continue
            pubs = [
                p
                for p in node.get_publishers_info_by_topic(topic)
                if (p.node_name, p.node_namespace) != own
            ]
            if not pubs:
                continue
            if len(types) != 1:
                self.skipped[topic] = f"more than one type ({', '.join(types)})"
                continue
            self._subscribe(topic, types[0], pubs, clock_only)
        if self.time_source is None:
            # A node's topics are discovered together, /clock with the sim's other topics;
            # that a graph has no /clock is only known after messages flowed a while.
            if self._clock_sub is not None:
                self.time_source = "clock"
            elif (
                self._first_message_mono is not None
                and time.monotonic() - self._first_message_mono > CLOCK_DECIDE_S
            ):
                self.time_source = "wall"

    def _subscribe(self, topic: str, msgtype: str, pubs: Sequence[Any], clock_only: bool) -> None:
        try:
            cls = message_class(msgtype)
        except (ImportError, ValueError) as exc:
            self.skipped[topic] = f"type {msgtype} not importable here ({exc})"
            return
        profiles = [p.qos_profile for p in pubs]
        callback = functools.partial(self._on_message, topic)
        sub = self._node.create_subscription(
            cls, topic, callback, subscription_qos(profiles), raw=True
        )
        if topic == CLOCK:
            self._clock_sub, self._clock_class = sub, cls
        if clock_only:
            return
        if topic == CLOCK:
            self._write_clock = True
        assert self._writer is not None
        offered = [offered_qos(p) for p in profiles]
        digest = str(pubs[0].topic_type_hash)
        try:
            msgdef, _ = self._typestore.generate_msgdef(msgtype, ros_version=2)
            if not digest.startswith("RIHS01_"):
                digest = self._typestore.hash_rihs01(msgtype)
        except Exception as exc:  # a type rosbags' Jazzy store lacks
            self._node.destroy_subscription(sub)
            self.skipped[topic] = f"no message definition for {msgtype} ({exc})"
            return
        connection = self._writer.add_connection(
            topic, msgtype, msgdef=msgdef, rihs01=digest, offered_qos_profiles=offered
        )
        self.topics[topic] = RecordedTopic(topic, msgtype, offered, connection, cls, sub)

    def _on_message(self, topic: str, data: bytes, info: Mapping[str, Any]) -> None:
        received = int(info.get("received_timestamp") or 0) or time.time_ns()
        now = time.monotonic()
        if topic not in NOT_QUIET:
            self._last_message_mono = now
        if self._first_message_mono is None:
            self._first_message_mono = now
        clock_ns = None
        if topic == CLOCK:
            from rclpy.serialization import deserialize_message

            msg = deserialize_message(data, self._clock_class)
            clock_ns = int(msg.clock.sec) * 1_000_000_000 + int(msg.clock.nanosec)
            self.last_clock_ns = clock_ns
        self._seq += 1
        self._pending.append(_Pending(received, self._seq, topic, bytes(data), clock_ns))

    def _flush(self, cutoff_ns: int | None) -> None:
        """Write the buffered messages received before ``cutoff_ns`` (all when None)."""
        if not self._pending or self._writer is None:
            return
        if self.time_source is None:
            if cutoff_ns is not None:
                return  # not yet known whether the graph has a /clock
            self.time_source = "wall"
        self._pending.sort()
        ready = (
            len(self._pending)
            if cutoff_ns is None
            else next(
                (i for i, p in enumerate(self._pending) if p.received_ns > cutoff_ns),
                len(self._pending),
            )
        )
        if self.time_source == "clock" and self._clock_ns is None:
            first = next((p for p in self._pending[:ready] if p.clock_ns is not None), None)
            if first is None:
                if cutoff_ns is not None:
                    return  # hold everything until the first /clock
                self.time_source = "wall"  # never got a /clock: receive time, consistently
            else:
                self._clock_ns = first.clock_ns
        batch, self._pending = self._pending[:ready], self._pending[ready:]
        for p in batch:
            if p.clock_ns is not None:
                self._clock_ns = p.clock_ns
                if not self._write_clock:
                    continue
            stamp = (
                self._clock_ns
                if self.time_source == "clock" and self._clock_ns is not None
                else p.received_ns
            )
            rec = self.topics[p.topic]
            self._writer.write(rec.connection, stamp, p.data)
            rec.count += 1
            if self._first_ns is None:
                self._first_ns = stamp
            self._first_ns = min(self._first_ns, stamp)
            self._last_ns = max(self._last_ns, stamp)
            if (
                p.topic.rsplit("/", 1)[-1] == names.EPISODE
                and rec.msgtype == "std_msgs/msg/String"
            ):
                self._note_episode(rec, p.data)

    def _note_episode(self, rec: RecordedTopic, data: bytes) -> None:
        from rclpy.serialization import deserialize_message

        from sango_msgs_py import MessageError
        from sango_msgs_py.episode import episode_from_msg

        try:
            record = episode_from_msg(deserialize_message(data, rec.msg_class))
        except MessageError:
            return
        if record.get("outcome") != "reset":
            self.episodes.append(record)


# ---------------------------------------------------------------------- reading back
@dataclass
class BagInfo:
    """A bag's metadata: topics with types and counts, custom data, time span."""

    path: Path
    topics: dict[str, tuple[str, int]]
    custom_data: dict[str, str]
    start_ns: int
    duration_ns: int


def open_bag(path: str | Path) -> Reader:
    """An open rosbags Reader on a bag directory (RecordError if it is not one); close it."""
    p = Path(path)
    if not (p / "metadata.yaml").is_file():
        raise RecordError(f"{path}: not a rosbag2 directory (no metadata.yaml)")
    if _compression_mode(p) == "file":
        # rosbags would decompress each whole file to disk on opening: a small bag could fill
        # it. `sango record` compresses inside the file (mcap chunks) instead.
        raise RecordError(f"{path}: file-compressed bags are not read here")
    try:
        reader = Reader(p)
        reader.open()
    except (ReaderError, OSError) as exc:
        raise RecordError(f"{path}: cannot read the bag ({_first_line(exc)})") from None
    return reader


def _compression_mode(bag: Path) -> str:
    """The ``compression_mode`` a bag's metadata.yaml declares ('' if none or unreadable: the
    Reader then says what is wrong with it)."""
    import yaml

    try:
        meta = yaml.safe_load((bag / "metadata.yaml").read_text())
        mode = meta["rosbag2_bagfile_information"].get("compression_mode") or ""
    except Exception:  # any malformed metadata.yaml: the Reader reports it
        return ""
    return mode.lower() if isinstance(mode, str) else ""  # not str() of an alias nest


def _first_line(exc: BaseException) -> str:
    """An exception's message as one line (a YAML error's runs over several)."""
    lines = [ln.strip() for ln in str(exc).splitlines() if ln.strip()]
    return lines[0] if lines else type(exc).__name__


def bag_info(path: str | Path) -> BagInfo:
    import yaml

    reader = open_bag(path)
    with contextlib.closing(reader):
        try:
            meta = yaml.safe_load((Path(path) / "metadata.yaml").read_text())
        except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
            raise RecordError(f"{path}: cannot read metadata.yaml ({exc})") from None
        info = meta.get("rosbag2_bagfile_information") if isinstance(meta, dict) else None
        custom = (info.get("custom_data") if isinstance(info, dict) else None) or {}
        if not isinstance(custom, dict) or not all(
            isinstance(v, str | int | float | bool) for v in custom.values()
        ):
            # rosbag2 writes strings; anything else (a nest of YAML aliases, too) is refused
            raise RecordError(f"{path}: metadata.yaml: custom_data is not a mapping of strings")
        topics = {c.topic: (c.msgtype, c.msgcount) for c in reader.connections}
        return BagInfo(
            Path(path),
            topics,
            {str(k): str(v) for k, v in custom.items()},
            reader.start_time if reader.message_count else 0,
            reader.duration,
        )


def type_name(cls: Any) -> str:
    """The ``pkg/msg/Type`` name of a generated rclpy message class."""
    return f"{cls.__module__.split('.')[0]}/msg/{cls.__name__}"


def read_messages(
    path: str | Path, types: Mapping[str, Any] | None = None
) -> Iterator[tuple[str, int, Any]]:
    """(topic, bag timestamp ns, rclpy message) for the bag's messages in time order,
    deserialized with rclpy (so the sango_msgs_py decoders apply).

    ``types``: the topics to read, each with the message class it must have; a bag that
    gives one of them another type is refused (RecordError naming the topic), and no module
    is imported on the bag's say. Without it, every topic whose type an installed ROS
    package registers (:func:`message_class`). A bag that cannot be read or decoded part way
    raises RecordError naming the bag and the topic."""
    from rclpy.serialization import deserialize_message

    wanted = None if types is None else {full_name(t): cls for t, cls in types.items()}
    reader = open_bag(path)
    with contextlib.closing(reader):
        classes: dict[str, Any] = {}  # by topic
        for c in reader.connections:
            if wanted is None:
                with contextlib.suppress(ImportError, ValueError):
                    classes[c.topic] = message_class(c.msgtype)
            elif c.topic in wanted:
                if c.msgtype != type_name(wanted[c.topic]):
                    raise RecordError(
                        f"{path}: {c.topic} holds {c.msgtype!r} messages, not "
                        f"{type_name(wanted[c.topic])}"
                    )
                classes[c.topic] = wanted[c.topic]
        conns = [c for c in reader.connections if c.topic in classes]
        if not conns:
            return
        messages = reader.messages(connections=conns)
        topic = ""  # the message being decoded, none while the next one is read
        try:
            while True:
                topic = ""
                try:
                    conn, stamp, data = next(messages)
                except StopIteration:
                    return
                topic = conn.topic
                msg = deserialize_message(data, classes[topic])
                yield topic, stamp, msg
        except Exception as exc:  # a damaged chunk (zstd, mcap) or message (CDR)
            where = f" at a {topic} message" if topic else ""
            raise RecordError(
                f"{path}: cannot read the bag{where} ({type(exc).__name__}: {_first_line(exc)})"
            ) from None
