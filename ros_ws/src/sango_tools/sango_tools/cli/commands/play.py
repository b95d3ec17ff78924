"""``sango play``: play a rosbag2 directory back into the graph on a ROS domain.

What ``ros2 bag play`` does on a full install, for the PyPI route (no ros2cli): every topic
of the bag (or ``--topics``) published with its recorded bytes, in log-time order, at the
bag's pace times ``--rate`` (see :mod:`sango_tools.play`). The bag's own ``/clock`` is played
with the rest, so nodes with ``use_sim_time:=true`` follow the recorded time.
"""

from __future__ import annotations

import argparse
import sys

MAX_WAIT_S = 3600.0


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("play", help="play a rosbag2 directory back into a running graph")
    p.add_argument("--bag", required=True, metavar="DIR", help="a rosbag2 directory (MCAP)")
    p.add_argument(
        "--topics",
        nargs="+",
        default=None,
        metavar="TOPIC",
        help="play only these (e.g. obstacles odom /clock; default: every topic in the bag)",
    )
    p.add_argument(
        "--rate", type=float, default=1.0, help="bag seconds per second (default %(default)s)"
    )
    p.add_argument(
        "--wait-s",
        type=float,
        default=5.0,
        help="wait up to this long for the publishers to match the graph's subscriptions "
        "before the first message (default %(default)s)",
    )
    p.add_argument(
        "--domain-id", type=int, default=None, help="ROS domain (default: $ROS_DOMAIN_ID, else 0)"
    )
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from sango_tools.cli.checks import domain_id_from_env, positive
    from sango_tools.cli.commands.record import sigterm_interrupts
    from sango_tools.cli.errors import UsageError
    from sango_tools.play import BagPlayer
    from sango_tools.record import RecordError

    positive(args.rate, "--rate")
    if not 0 <= args.wait_s <= MAX_WAIT_S:  # NaN and inf too
        raise UsageError(f"--wait-s must be in 0..{MAX_WAIT_S:g}, got {args.wait_s}")
    domain = args.domain_id if args.domain_id is not None else domain_id_from_env()
    if not 0 <= domain <= 232:
        raise UsageError(f"--domain-id must be in 0..232, got {domain}")
    player = BagPlayer(
        args.bag, domain_id=domain, topics=args.topics, rate=args.rate, wait_s=args.wait_s
    )

    def progress(n: int) -> None:
        sys.stderr.write(f"\r{n} messages")
        sys.stderr.flush()

    try:
        with sigterm_interrupts():  # SIGTERM stops it between two messages, as Ctrl-C does
            print(f"sango play: {args.bag} -> ROS domain {domain}, rate {args.rate:g}")
            sys.stdout.flush()
            summary = player.play(progress)
    except RecordError as exc:
        raise UsageError(f"--bag {exc}") from None
    sys.stderr.write("\r")
    if not summary.matched:
        print(
            f"note: after {args.wait_s:g} s not every subscription had matched the player: "
            "the first messages may not reach them all"
        )
    for topic, count in sorted(summary.topics.items()):
        print(f"  {topic}: {count}")
    for topic, why in sorted(summary.skipped.items()):
        print(f"  not played: {topic}: {why}")
    print(
        f"{args.bag}: {summary.messages} messages on {len(summary.topics)} topics, "
        f"{summary.bag_s:.1f} s of bag time in {summary.wall_s:.1f} s"
    )
    return 0
