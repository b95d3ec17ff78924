"""Play a rosbag2 directory back into a running ROS 2 graph (``sango play``).

The PyPI route has no ``ros2 bag play`` (ros2cli is not installable there), so a bag that
``sango record`` or ``sango demo --bag`` wrote is played here: :class:`BagPlayer` is an rclpy
node in its own context, like the recorder, that publishes each recorded message's CDR bytes
unchanged (``publish`` of raw bytes) on its topic, in log-time order and at the bag's pace
(``rate`` times faster or slower), with the QoS its publishers offered when it was recorded.

What a bag holds is untrusted: a topic's type is used only when an installed ROS package
registers it (:func:`sango_tools.record.message_class`), and every message is decoded before
it is sent, so a damaged one is refused here (a RecordError naming the bag, the topic and the
message) instead of reaching a node. Before the first message, the player waits (up to
``wait_s``) until each of its publishers has matched, at its own end, the subscriptions the
graph shows on its topic: a volatile message sent before that is lost (docs/ROS.md,
``~/matched``).
"""

from __future__ import annotations

import contextlib
import os
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from sango_msgs_py.qos import qos_for, to_profile
from sango_tools.record import (
    RecordError,
    _first_line,
    full_name,
    message_class,
    open_bag,
    type_name,
)

SETTLE_S = 2.0
"""When some topic has no subscription in the player's view, that view must have stayed the
same this long before playing starts: it fills in as discovery goes on (a new participant
can take over a second to see the others on a loaded machine)."""
_UNKNOWN = object()
MATCH_SETTLE_S = 1.0
"""How long the player waits after both ends of every match are there, before the first
message (see :meth:`BagPlayer.play`)."""
SERVICE_GRACE_S = 3.0
"""How long a subscribing node may take to show a ``~/matched`` service before the player
takes it for a node without one."""
CALL_S = 1.0
"""How long one ``~/matched`` call may take before it is asked again (a reply can be lost)."""
ACK_WAIT_S = 2.0
"""How long the reliable publishers may take, after the last message, until every
subscription has acknowledged what they sent (the node is destroyed after that)."""


@dataclass
class PlaySummary:
    """What a play published: messages per topic, the bag time they span, the wall time."""

    path: Path
    topics: dict[str, int] = field(default_factory=dict)
    skipped: dict[str, str] = field(default_factory=dict)
    """Topics of the bag not played, with the reason (a type no installed package has)."""
    bag_s: float = 0.0
    wall_s: float = 0.0
    matched: bool = True
    """Whether every publisher had matched the graph's subscriptions before the first
    message (False: ``wait_s`` ran out, and the first messages may not reach them all)."""

    @property
    def messages(self) -> int:
        return sum(self.topics.values())


def _qos(topic: str, offered: Sequence[Any]) -> Any:
    """A publisher QoS serving every subscription the recorded publishers could serve:
    reliable if any of them was, transient local if any was. The depth is the recorded one
    (the graph reports 0 for many), at least the project's for the topic (sango_msgs_py.qos):
    a reliable message stays in the publisher's history until every subscription has it.
    A topic recorded without profiles gets the project's QoS for it."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    ours = qos_for(topic)
    if not offered:
        return to_profile(ours)
    reliable = any(q.reliability.name == "RELIABLE" for q in offered)
    latched = any(q.durability.name == "TRANSIENT_LOCAL" for q in offered)
    depth = max(ours.depth, *(int(q.depth) for q in offered))
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=min(depth, 1000),
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
    )


class BagPlayer:
    """Publishes a bag's messages into the graph on ``domain_id``; see the module docstring.

    ``topics``: only these (each must be in the bag); ``rate``: bag seconds per wall second
    (2.0 plays twice as fast); ``wait_s``: how long to wait for the publishers to match."""

    def __init__(
        self,
        bag: str | Path,
        *,
        domain_id: int | None = None,
        topics: Iterable[str] | None = None,
        rate: float = 1.0,
        wait_s: float = 5.0,
        node_name: str = "sango_player",
    ) -> None:
        if not rate > 0:  # NaN too
            raise ValueError(f"rate must be > 0, got {rate}")
        self.path = Path(bag)
        self.domain_id = (
            domain_id if domain_id is not None else int(os.environ.get("ROS_DOMAIN_ID", "0") or 0)
        )
        self.wanted = None if topics is None else [full_name(t) for t in topics]
        self.rate = float(rate)
        self.wait_s = float(wait_s)
        self.node_name = node_name

    def play(self, progress: Callable[[int], None] | None = None) -> PlaySummary:
        """Publish the bag (``progress(n)`` after every 100 messages) and return what was
        published. RecordError for a bag that cannot be read, a topic not in it, or a
        message that does not decode; KeyboardInterrupt stops it between two messages."""
        reader = open_bag(self.path)
        with contextlib.closing(reader):
            in_bag = {c.topic for c in reader.connections}
            missing = [t for t in self.wanted or () if t not in in_bag]
            if missing:
                raise RecordError(
                    f"{self.path}: no topic {', '.join(missing)} in the bag "
                    f"(it has {', '.join(sorted(in_bag))})"
                )
            summary = PlaySummary(self.path)
            classes: dict[str, Any] = {}
            offered: dict[str, list[Any]] = {}
            for c in reader.connections:
                if self.wanted is not None and c.topic not in self.wanted:
                    continue
                try:
                    cls = message_class(c.msgtype)
                except ImportError as exc:
                    summary.skipped[c.topic] = str(exc)
                    continue
                if classes.setdefault(c.topic, cls) is not cls:
                    raise RecordError(f"{self.path}: {c.topic} is recorded with two types")
                ext = getattr(c, "ext", None)
                offered.setdefault(c.topic, []).extend(
                    getattr(ext, "offered_qos_profiles", None) or []
                )
            conns = [c for c in reader.connections if c.topic in classes]
            with _PlayerNode(self.domain_id, self.node_name) as node:
                pubs = {
                    t: node.node.create_publisher(cls, t, _qos(t, offered[t]))
                    for t, cls in classes.items()
                }
                summary.matched = node.wait_matched(pubs, self.wait_s)
                # Matched at both ends is not yet delivering: in this session's runs the
                # first messages of new links were still lost in 2 of 3 runs (repaired only at
                # the next heartbeat, seconds later, past the histories' depth), and none
                # with this much time after the match.
                time.sleep(MATCH_SETTLE_S)
                summary.topics = dict.fromkeys(pubs, 0)
                self._publish(reader, conns, classes, pubs, summary, progress)
                node.wait_acked(pubs.values(), ACK_WAIT_S)
        return summary

    def _publish(
        self,
        reader: Any,
        conns: list[Any],
        classes: dict[str, Any],
        pubs: dict[str, Any],
        summary: PlaySummary,
        progress: Callable[[int], None] | None,
    ) -> None:
        from rclpy.serialization import deserialize_message

        if not conns:
            return
        messages = reader.messages(connections=conns)
        first: int | None = None
        t0 = time.monotonic()
        n = 0
        topic = ""
        try:
            while True:
                topic = ""
                try:
                    conn, stamp, data = next(messages)
                except StopIteration:
                    break
                topic = conn.topic
                deserialize_message(data, classes[topic])  # refused here, not by a node
                if first is None:
                    first, t0 = stamp, time.monotonic()
                due = t0 + (stamp - first) / 1e9 / self.rate
                while (wait := due - time.monotonic()) > 0:
                    time.sleep(min(wait, 0.05))  # a Ctrl-C is seen within 50 ms
                pubs[topic].publish(bytes(data))
                summary.topics[topic] += 1
                summary.bag_s = (stamp - first) / 1e9
                n += 1
                if progress is not None and n % 100 == 0:
                    progress(n)
        except (KeyboardInterrupt, RecordError):
            raise
        except Exception as exc:  # a damaged chunk (zstd, mcap) or message (CDR)
            where = f" at {topic} message {summary.topics.get(topic, 0) + 1}" if topic else ""
            raise RecordError(
                f"{self.path}: cannot play the bag{where} ({type(exc).__name__}: "
                f"{_first_line(exc)})"
            ) from None
        finally:
            summary.wall_s = time.monotonic() - t0


class _PlayerNode:
    """An rclpy node in its own context on ``domain_id``, for a ``with`` block."""

    def __init__(self, domain_id: int, name: str) -> None:
        self.domain_id, self.name = domain_id, name
        self.node: Any = None
        self._ctx: Any = None
        self._executor: Any = None
        self._clients: dict[str, Any] = {}
        self._without: set[str] = set()  # ~/matched services not there
        self._first_seen: dict[str, float] = {}  # ~/matched service -> when first looked for

    def __enter__(self) -> _PlayerNode:
        os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.signals import SignalHandlerOptions

        self._ctx = rclpy.Context()
        rclpy.init(
            context=self._ctx,
            domain_id=self.domain_id,
            signal_handler_options=SignalHandlerOptions.NO,
        )
        try:
            self.node = rclpy.create_node(
                self.name, context=self._ctx, enable_rosout=False, start_parameter_services=False
            )
        except BaseException:
            self._ctx.try_shutdown()
            raise
        self._executor = SingleThreadedExecutor(context=self._ctx)
        self._executor.add_node(self.node)
        return self

    def __exit__(self, *exc: object) -> None:
        if self.node is not None:
            self._executor.remove_node(self.node)
            self.node.destroy_node()
            self._executor.shutdown(timeout_sec=1.0)
        self._ctx.try_shutdown()

    def wait_matched(self, pubs: dict[str, Any], timeout_s: float) -> bool:
        """Wait until both ends of every match are there: each publisher's own count reaches
        the subscriptions of its type, with a QoS it can serve, that the graph shows on its
        topic (other than this node's), and each subscribing node that answers
        ``~/matched`` reports its subscription's end matched too; and either every topic has
        a subscription or the view has not changed for SETTLE_S. False after
        ``timeout_s``."""
        from sango_tools.ros_graph import servable

        deadline = time.monotonic() + timeout_s
        seen: dict[str, list[Any]] = {}
        since = time.monotonic()
        while True:
            now_seen = {
                topic: [
                    i
                    for i in self.node.get_subscriptions_info_by_topic(topic)
                    if i.node_name != self.name
                    and i.topic_type == type_name(pub.msg_type)
                    and servable(pub.qos_profile, i.qos_profile)
                ]
                for topic, pub in pubs.items()
            }
            key = {
                t: sorted((i.node_namespace, i.node_name) for i in v) for t, v in now_seen.items()
            }
            if key != {
                t: sorted((i.node_namespace, i.node_name) for i in v) for t, v in seen.items()
            }:
                seen, since = now_seen, time.monotonic()
            # Every topic subscribed, or no change in the view for a while (a topic nobody
            # subscribes to is played all the same).
            everyone = all(seen.values()) or time.monotonic() - since >= SETTLE_S
            if (
                everyone
                and all(pubs[t].get_subscription_count() >= len(v) for t, v in seen.items())
                and self._subscriptions_matched(seen, deadline)
            ):
                return True
            if time.monotonic() > deadline:
                return False
            time.sleep(0.05)

    def _subscriptions_matched(self, seen: dict[str, list[Any]], deadline: float) -> bool:
        """Whether every subscribing node in ``seen`` that offers ``~/matched`` reports, for
        each topic, as many matched publishers as the graph shows that can serve it (this
        player's among them). A node without the service (not one of SANGO's) is not asked:
        only its subscription's own end could tell, and nothing outside it can see that."""
        from sango_tools.ros_graph import servable

        replies: dict[str, Any] = {}
        for topic, subs in seen.items():
            pubs = self.node.get_publishers_info_by_topic(topic)
            for sub in subs:
                node = f"{sub.node_namespace.rstrip('/')}/{sub.node_name}"
                if node not in replies:
                    replies[node] = self._matched_of(node, sub, deadline)
                counts = replies[node]
                if counts is _UNKNOWN:
                    return False  # the node behind the subscription is not known yet
                if counts is None:
                    continue
                want = sum(
                    p.topic_type == sub.topic_type and servable(p.qos_profile, sub.qos_profile)
                    for p in pubs
                )
                if counts.get("subscriptions", {}).get(topic, 0) < want:
                    return False
        return True

    def _matched_of(self, node: str, sub: Any, deadline: float) -> Any:
        """``node``'s ``~/matched`` reply (a dict); None when it offers no such service (not
        one of SANGO's); ``_UNKNOWN`` while discovery has not yet said which node the
        subscription belongs to, or its service did not answer within CALL_S (not matched
        yet: asked again)."""
        import json

        import rclpy
        from std_srvs.srv import Trigger

        from sango_msgs_py import names

        service = f"{node}/{names.MATCHED_SERVICE.removeprefix('~/')}"
        if not sub.node_namespace.startswith("/"):
            return _UNKNOWN
        try:
            offered = self.node.get_service_names_and_types_by_node(
                sub.node_name, sub.node_namespace
            )
        except Exception:  # rclpy's RCLError: the node is not (yet) in this view
            return _UNKNOWN
        if service in self._without:
            return None
        listed = any(name == service for name, _ in offered)
        # A node's service can be seen well after its subscriptions on a loaded machine: one
        # not listed is waited for SERVICE_GRACE_S from the node's first sighting, then the
        # node is taken for one without it (not one of SANGO's).
        first = self._first_seen.setdefault(service, time.monotonic())
        if not listed:
            if time.monotonic() - first >= SERVICE_GRACE_S:
                self._without.add(service)
                return None
            return _UNKNOWN
        client = self._clients.get(service)
        if client is None:
            client = self._clients[service] = self.node.create_client(Trigger, service)
        left = min(CALL_S, deadline - time.monotonic())
        if left <= 0 or not client.wait_for_service(timeout_sec=left):
            return _UNKNOWN  # listed but not ready yet: asked again next round
        future = client.call_async(Trigger.Request())
        rclpy.spin_until_future_complete(
            self.node,
            future,
            executor=self._executor,
            timeout_sec=max(0.0, min(CALL_S, deadline - time.monotonic())),
        )
        if not future.done() or future.result() is None:
            # A new client's first reply can be lost (the server had not matched its
            # reader yet): not an answer, asked again next round on the same client.
            future.cancel()
            return _UNKNOWN
        try:
            reply = json.loads(future.result().message)
        except ValueError:
            return None
        return reply if isinstance(reply, dict) else None

    def wait_acked(self, pubs: Iterable[Any], timeout_s: float) -> None:
        """Give the reliable publishers up to ``timeout_s`` to have every message
        acknowledged (a best-effort publisher returns at once)."""
        from rclpy.duration import Duration

        deadline = time.monotonic() + timeout_s
        for pub in pubs:
            left = max(0.0, deadline - time.monotonic())
            with contextlib.suppress(Exception):  # an rmw without the call: nothing to wait
                pub.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9)))
