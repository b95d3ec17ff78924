"""``sango record``: record a running graph's topics to a rosbag2 directory (MCAP).

Joins the ROS domain of ``ROS_DOMAIN_ID`` (or ``--domain-id``) on loopback, discovers the
topics (all but ``/rosout``, ``/parameter_events`` and hidden ones, or ``--topics``) and
writes them with their real types, the QoS their publishers offered and ``/clock``
timestamps (see :mod:`sango_tools.record`). Stops after ``--duration-s`` seconds, after
``--episodes`` finished episodes on ``episode``, or on Ctrl-C; the bag is closed
(metadata.yaml written) in every case.
"""

from __future__ import annotations

import argparse
import contextlib
import signal
import sys
import time
from collections.abc import Iterator
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from sango_tools.record import BagRecorder

LINGER_S = 0.5


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser(
        "record", help="record a running graph's topics to a rosbag2 directory (MCAP)"
    )
    p.add_argument("--out", required=True, metavar="DIR", help="new (or empty) bag directory")
    stop = p.add_mutually_exclusive_group()
    stop.add_argument("--duration-s", type=float, default=None, help="stop after this long")
    stop.add_argument(
        "--episodes", type=int, default=None, help="stop after this many finished episodes"
    )
    p.add_argument(
        "--topics",
        nargs="+",
        default=None,
        metavar="TOPIC",
        help="record only these (e.g. scan odom /clock; default: every topic)",
    )
    p.add_argument(
        "--domain-id", type=int, default=None, help="ROS domain (default: $ROS_DOMAIN_ID, else 0)"
    )
    p.add_argument(
        "--timeout-s",
        type=float,
        default=None,
        help="with --episodes: give up after this long (default: no limit)",
    )
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from sango_tools.cli.checks import domain_id_from_env, positive
    from sango_tools.cli.commands.demo import bag_line
    from sango_tools.cli.errors import UsageError
    from sango_tools.record import BagRecorder, RecordError, check_out_dir

    positive(args.duration_s, "--duration-s")  # NaN is refused too
    if args.episodes is not None and args.episodes < 1:
        raise UsageError(f"--episodes must be >= 1, got {args.episodes}")
    positive(args.timeout_s, "--timeout-s")

    domain = args.domain_id if args.domain_id is not None else domain_id_from_env()
    if not 0 <= domain <= 232:
        raise UsageError(f"--domain-id must be in 0..232, got {domain}")
    try:
        check_out_dir(args.out)
    except RecordError as exc:
        raise UsageError(f"--out {exc}") from None

    recorder = BagRecorder(args.out, domain_id=domain, topics=args.topics)
    until = (
        f"for {args.duration_s:g} s"
        if args.duration_s is not None
        else f"for {args.episodes} episodes"
        if args.episodes is not None
        else "until Ctrl-C"
    )
    t0 = time.monotonic()
    failed: RecordError | None = None
    interrupted = False
    # SIGTERM is a stop from before the start line on (it killed the process there, 143, and
    # later the bag unclosed); a stop during the start closes the (empty) bag there, any
    # later one here.
    try:
        with sigterm_interrupts():
            print(f"sango record: ROS domain {domain} -> {args.out}, {until}")
            sys.stdout.flush()
            try:
                recorder.start()
            except RecordError as exc:
                raise UsageError(f"--out {exc}") from None
            _wait(recorder, args, t0)
    except KeyboardInterrupt:
        if not recorder.is_open:
            raise  # stopped during the start: nothing recorded
        interrupted = True
    except RecordError as exc:
        failed = exc
    finally:
        if recorder.is_open:
            linger = LINGER_S if args.episodes is not None and failed is None else 0.0
            try:
                summary = recorder.stop(linger_s=0.0 if interrupted else linger)
            except RecordError as exc:
                failed = failed or exc
    if failed is not None:
        sys.stderr.write(f"error: {str(failed).splitlines()[0]}\n")
        return 1
    for topic, (msgtype, count) in sorted(summary.topics.items()):
        print(f"  {topic} [{msgtype}]: {count}")
    for topic, why in sorted(summary.skipped.items()):
        print(f"  not recorded: {topic}: {why}")
    print(bag_line(summary) + f"; {time.monotonic() - t0:.1f} s recording")
    return 0


@contextlib.contextmanager
def sigterm_interrupts() -> Iterator[None]:
    """SIGTERM raises KeyboardInterrupt (as Ctrl-C does), so the bag is closed either way."""

    def interrupt(signum: int, frame: Any) -> None:
        raise KeyboardInterrupt

    try:
        old = signal.signal(signal.SIGTERM, interrupt)
    except ValueError:  # not the main thread: leave signals alone
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)


def _wait(recorder: BagRecorder, args: argparse.Namespace, t0: float) -> None:
    if args.duration_s is not None:
        recorder.wait_for(
            lambda: time.monotonic() - t0 >= args.duration_s, args.duration_s + 1.0, "the end"
        )
    elif args.episodes is not None:
        recorder.wait_for(
            lambda: len(recorder.episodes) >= args.episodes,
            args.timeout_s if args.timeout_s is not None else float("inf"),
            f"{args.episodes} episodes",
        )
    else:
        recorder.wait_for(lambda: False, float("inf"), "Ctrl-C")
