"""``sango topic list | echo TOPIC | hz TOPIC``: topic introspection over rclpy's graph API.

For machines without ros2cli. Joins the ROS domain of ``ROS_DOMAIN_ID`` (or
``--domain-id``), on loopback only (``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``). Message
types are resolved from the graph and imported dynamically; the subscription's QoS is made
compatible with the publishers' (best effort if any publisher is, transient local if all
are), so ``echo map`` receives the latched map.
"""

from __future__ import annotations

import argparse
import importlib
import math
import os
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

DISCOVERY_S = 10.0
"""Upper bound of ``list``'s discovery (it returns as soon as the graph has settled)."""
SETTLE_S = 1.5
"""``list`` returns once no topic or node has appeared for this long (and not before
``ANNOUNCE_S`` after the first one): one participant's endpoints arrive within ~0.5 s of each
other."""
ANNOUNCE_S = 4.0
"""``list`` listens at least this long after another node's first topic. A participant that
missed this one's first announcements is only heard at its next periodic announcement, and
Fast DDS announces every 3 s by default (``leaseDuration_announcementperiod``). Measured with
docs/bench/discovery_times.py (docs/bench/discovery-times.txt), idle and with both cores busy:
a new participant saw the last node up to 2.9-3.0 s after it started, so a quiet time counted
from the last arrival (2 s used to be the rule) missed a node now and then."""
PUBLISHER_WAIT_S = 5.0
OWN_TOPICS = ("/parameter_events", "/rosout")  # every node has them, this one too


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("topic", help="list, echo or measure the rate of ROS 2 topics")
    tsub = p.add_subparsers(dest="topic_command", required=True, parser_class=type(p))
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument(
        "--domain-id", type=int, default=None, help="ROS domain (default: $ROS_DOMAIN_ID, else 0)"
    )
    common.add_argument(
        "--wait-s",
        type=float,
        default=None,
        help=f"upper bound of graph discovery: list returns once the graph has settled (at "
        f"most {DISCOVERY_S:g} s by default, the whole bound on an empty domain); echo and hz "
        f"wait up to this long for a publisher (default {PUBLISHER_WAIT_S:g} s)",
    )
    ls = tsub.add_parser("list", parents=[common], help="topics and their types")
    ls.add_argument("-t", "--show-types", action="store_true", help="also print the types")
    ls.add_argument(
        "--settle-s",
        type=float,
        default=SETTLE_S,
        help="return once no topic or node has appeared for this long, and not before "
        f"{ANNOUNCE_S:g} s after the first node's topics (a DDS announcement period; "
        "default %(default)s s)",
    )
    ls.set_defaults(run=run_list)
    echo = tsub.add_parser("echo", parents=[common], help="print a topic's messages")
    echo.add_argument("topic")
    echo.add_argument("--count", type=int, default=None, help="exit after N messages")
    echo.add_argument("--timeout-s", type=float, default=None, help="exit after this long")
    echo.add_argument("--type", default=None, help="message type, e.g. std_msgs/msg/String")
    echo.add_argument(
        "--full-length",
        action="store_true",
        help="print whole arrays (default: the first 16 items)",
    )
    echo.set_defaults(run=run_echo)
    hz = tsub.add_parser("hz", parents=[common], help="a topic's message rate")
    hz.add_argument("topic")
    hz.add_argument("--window", type=int, default=100, help="messages averaged (default 100)")
    hz.add_argument("--duration-s", type=float, default=None, help="exit after this long")
    hz.add_argument("--type", default=None, help="message type, e.g. std_msgs/msg/String")
    hz.set_defaults(run=run_hz)


@contextmanager
def _node(args: argparse.Namespace) -> Iterator[tuple[Any, Any]]:
    """A node on the chosen domain with its executor; shut down on exit."""
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    from sango_tools.cli.checks import domain_id_from_env
    from sango_tools.cli.errors import UsageError

    for flag in ("wait_s", "settle_s"):
        value = getattr(args, flag, None)
        if value is not None and not value >= 0:
            raise UsageError(f"--{flag.replace('_', '-')} must be >= 0, got {value}")
    domain = args.domain_id if args.domain_id is not None else domain_id_from_env()
    if not 0 <= domain <= 232:
        raise UsageError(f"--domain-id must be in 0..232, got {domain}")
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain, signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node(f"sango_topic_{os.getpid()}", context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    try:
        yield node, ex
    finally:
        ex.remove_node(node)
        node.destroy_node()
        ex.shutdown(timeout_sec=1.0)
        ctx.try_shutdown()


def _spin_for(ex: Any, seconds: float) -> None:
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        ex.spin_once(timeout_sec=min(0.05, max(0.0, end - time.monotonic())))


def _discover(
    node: Any,
    ex: Any,
    bound_s: float,
    settle_s: float = SETTLE_S,
    announce_s: float = ANNOUNCE_S,
) -> list[tuple[str, list[str]]]:
    """The graph's topics once discovery has settled: polled every 0.1 s and returned once
    ``announce_s`` has passed since another node's first topic was seen (a full announcement
    period of every participant) and nothing has appeared for ``settle_s``; or at ``bound_s``
    at the latest. A fixed wait either wastes time or misses topics."""
    start = time.monotonic()
    seen: Any = None
    changed = start
    first: float | None = None  # when another node's first topic was seen
    while True:
        _spin_for(ex, 0.1)
        now = time.monotonic()
        topics = sorted(node.get_topic_names_and_types())
        state = (topics, sorted(node.get_node_names_and_namespaces()))
        if state != seen:
            seen, changed = state, now
        if first is None and any(name not in OWN_TOPICS for name, _ in topics):
            first = now
        settled = first is not None and now - first >= announce_s and now - changed >= settle_s
        if settled or now - start >= bound_s:
            return topics


def run_list(args: argparse.Namespace) -> int:
    with _node(args) as (node, ex):
        bound = args.wait_s if args.wait_s is not None else DISCOVERY_S
        topics = _discover(node, ex, bound, args.settle_s)
        if all(name in OWN_TOPICS for name, _ in topics):
            print(f"no other node found within {bound:g} s", file=sys.stderr)
        for name, types in topics:
            print(f"{name} [{', '.join(types)}]" if args.show_types else name)
    return 0


def message_class(type_name: str) -> Any:
    """``pkg/msg/Type`` (or ``pkg/Type``) -> the generated Python class."""
    from sango_tools.cli.errors import UsageError

    parts = type_name.split("/")
    if len(parts) == 2:
        parts = [parts[0], "msg", parts[1]]
    if len(parts) != 3 or not all(parts):
        raise UsageError(f"message type {type_name!r}: expected pkg/msg/Type")
    try:
        return getattr(importlib.import_module(f"{parts[0]}.{parts[1]}"), parts[2])
    except (ImportError, AttributeError):
        raise UsageError(f"message type {type_name}: not installed here") from None


def _resolve(node: Any, ex: Any, args: argparse.Namespace) -> tuple[str, Any, Any]:
    """(full topic name, message class, QoS profile compatible with its publishers)."""
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    from sango_tools.cli.errors import UsageError

    full = node.resolve_topic_name(args.topic)
    wait = args.wait_s if args.wait_s is not None else PUBLISHER_WAIT_S
    deadline = time.monotonic() + max(wait, 0.1)
    types: list[str] = []
    while time.monotonic() < deadline:
        types = dict(node.get_topic_names_and_types()).get(full, [])
        if types and node.get_publishers_info_by_topic(full):
            break
        ex.spin_once(timeout_sec=0.05)
    type_name = args.type or (types[0] if types else None)
    if type_name is None:
        raise UsageError(f"topic {full}: no publisher found (pass --type to wait for one)")
    pubs = node.get_publishers_info_by_topic(full)
    best_effort = any(p.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT for p in pubs)
    latched = bool(pubs) and all(
        p.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in pubs
    )
    qos = QoSProfile(
        depth=10,
        reliability=ReliabilityPolicy.BEST_EFFORT if best_effort else ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
    )
    return full, message_class(type_name), qos


def to_yaml_lines(value: Any, max_items: int | None, indent: str = "") -> list[str]:
    """A message as ``ros2 topic echo``-like YAML lines (long arrays cut at ``max_items``)."""
    if hasattr(value, "get_fields_and_field_types"):
        lines = []
        for name in value.get_fields_and_field_types():
            v = getattr(value, name)
            if hasattr(v, "get_fields_and_field_types"):
                lines.append(f"{indent}{name}:")
                lines += to_yaml_lines(v, max_items, indent + "  ")
            elif _is_sequence(v) and len(v) and hasattr(v[0], "get_fields_and_field_types"):
                lines.append(f"{indent}{name}:")
                items = list(v) if max_items is None else list(v)[:max_items]
                for item in items:
                    sub = to_yaml_lines(item, max_items, indent + "  ")
                    lines.append(f"{indent}- {sub[0].strip()}")
                    lines += sub[1:]
                if max_items is not None and len(v) > max_items:
                    lines.append(f"{indent}- '... ({len(v)} items)'")
            else:
                lines.append(f"{indent}{name}: {_scalar(v, max_items)}")
        return lines
    return [f"{indent}{_scalar(value, max_items)}"]


def _is_sequence(v: Any) -> bool:
    return isinstance(v, list | tuple) or type(v).__name__ in ("array", "ndarray")


def _scalar(v: Any, max_items: int | None) -> str:
    if _is_sequence(v):
        items = list(v)
        shown = items if max_items is None else items[:max_items]
        text = ", ".join(_scalar(x, None) for x in shown)
        if len(shown) < len(items):
            text += f", '... ({len(items)} items)'"
        return f"[{text}]"
    if isinstance(v, str):
        return repr(v)
    if isinstance(v, float) and not math.isfinite(v):
        return ".nan" if v != v else (".inf" if v > 0 else "-.inf")
    return str(v)


def run_echo(args: argparse.Namespace) -> int:
    from sango_tools.cli.errors import UsageError

    if args.count is not None and args.count < 1:
        raise UsageError(f"--count must be >= 1, got {args.count}")
    with _node(args) as (node, ex):
        full, cls, qos = _resolve(node, ex, args)
        seen = [0]

        def on_msg(msg: Any) -> None:
            if args.count is not None and seen[0] >= args.count:
                return
            seen[0] += 1
            print("\n".join(to_yaml_lines(msg, None if args.full_length else 16)))
            print("---")
            sys.stdout.flush()

        node.create_subscription(cls, full, on_msg, qos)
        end = time.monotonic() + args.timeout_s if args.timeout_s is not None else math.inf
        while (args.count is None or seen[0] < args.count) and time.monotonic() < end:
            ex.spin_once(timeout_sec=0.1)
    return 0


def run_hz(args: argparse.Namespace) -> int:
    from sango_tools.cli.errors import UsageError

    if args.window < 2:
        raise UsageError(f"--window must be >= 2, got {args.window}")
    with _node(args) as (node, ex):
        full, cls, qos = _resolve(node, ex, args)
        stamps: list[float] = []

        def on_msg(_: Any) -> None:
            stamps.append(time.monotonic())
            del stamps[: -args.window - 1]

        node.create_subscription(cls, full, on_msg, qos, raw=True)
        end = time.monotonic() + args.duration_s if args.duration_s is not None else math.inf
        next_report = time.monotonic() + 1.0
        while time.monotonic() < end:
            ex.spin_once(timeout_sec=0.05)
            if time.monotonic() >= next_report:
                next_report += 1.0
                print(rate_report(stamps) if len(stamps) > 1 else f"{full}: no messages yet")
                sys.stdout.flush()
    return 0


def rate_report(stamps: list[float]) -> str:
    """``average rate: ...`` over the arrival times, as ``ros2 topic hz`` prints it."""
    gaps = [b - a for a, b in zip(stamps, stamps[1:])]
    mean = sum(gaps) / len(gaps)
    std = math.sqrt(sum((g - mean) ** 2 for g in gaps) / len(gaps))
    return (
        f"average rate: {1.0 / mean if mean > 0 else math.inf:.3f}\n"
        f"\tmin: {min(gaps):.3f}s max: {max(gaps):.3f}s std dev: {std:.5f}s "
        f"window: {len(gaps) + 1}"
    )
