"""The plumbing all three SANGO nodes share (rclpy is imported only inside run_node).

:func:`run_node` is the Jazzy ``main()`` pattern (``rclpy.init``; spin; on Ctrl-C or
external shutdown destroy the node and ``try_shutdown``) with the executor a node's
read-only ``executor`` parameter picks: ``single`` (SingleThreadedExecutor) or ``events``
(rclpy.experimental.EventsExecutor). Ctrl-C and SIGTERM only ask for the stop
(:mod:`sango_msgs_py.stop`): rclpy shuts the context down, and the spin returns.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Sequence
from typing import Any

from sango_sim.errors import interrupted
from sango_sim.params import param

from .stop import StopSignals

EXECUTORS = ("single", "events")
EVENTS_POLL_S = 0.1


def executor_param() -> Any:
    """The read-only ``executor`` field every node config declares (see :func:`run_node`)."""
    return param(
        "single",
        "rclpy executor: single (SingleThreadedExecutor) or events (experimental EventsExecutor)",
        choices=EXECUTORS,
        read_only=True,
    )


class WarnThrottle:
    """Warnings at most once per ``period_s`` per kind, counting the ones held back.

    rclpy's ``throttle_duration_sec`` throttles per call site, so one helper logging every
    kind of bad input would hide all kinds but the first.
    """

    def __init__(self, logger: Any, period_s: float = 2.0) -> None:
        self.logger = logger
        self.period_s = period_s
        self._last: dict[str, float] = {}
        self._held: dict[str, int] = {}
        self._failed_types: set[str] = set()

    def __call__(self, kind: str, text: str) -> None:
        now = time.monotonic()
        last = self._last.get(kind)
        if last is not None and now - last < self.period_s:
            self._held[kind] = self._held.get(kind, 0) + 1
            return
        held = self._held.pop(kind, 0)
        self._last[kind] = now
        self.logger.warning(
            text + (f" ({held} more like it since the last warning)" if held else "")
        )

    def failed(self, kind: str, text: str, exc: BaseException) -> None:
        """A step a callback skipped because ``exc`` was raised. Inputs that do not fit
        together raise ValueError or IndexError (a pose off the map, sizes that disagree):
        throttled warnings. Any other exception may be a programming error: the first of its
        type is logged as an error with its traceback, so it shows where it is, later ones as
        throttled warnings."""
        import traceback

        name = type(exc).__name__
        seen = self._failed_types
        if isinstance(exc, ValueError | IndexError) or name in seen:
            self(kind, f"{text}: {name}: {exc}")
            return
        seen.add(name)
        tb = "".join(traceback.format_exception(exc)).rstrip()
        self.logger.error(
            f"{text}: {name}: {exc} (the first {name}; later ones are warnings)\n{tb}"
        )


_NOT_REPORTED = ("/rosout", "/parameter_events")
"""Topics every node has, not part of what the graph does."""


def steady_timer(node: Any, period_s: float, callback: Callable[[], None]) -> Any:
    """A timer of ``node`` on the steady clock, not the node's: with ``use_sim_time:=true``
    a node-clock timer waits for ``/clock``, which the sim's own tick publishes (it never
    ticked), and a watchdog stops when ``/clock`` does (when it is needed most). The nodes
    pace and time out in wall time; only stamps are simulated time."""
    from rclpy.clock import Clock, ClockType

    return node.create_timer(period_s, callback, clock=Clock(clock_type=ClockType.STEADY_TIME))


def matched_counts(node: Any) -> dict[str, dict[str, int]]:
    """What ``~/matched`` answers (as JSON): ``publishers``, topic -> the subscriptions the
    node's publisher on it has matched; ``subscriptions``, topic -> the publishers its
    subscription has matched; each by that endpoint's own count, for every topic of the
    node but /rosout and /parameter_events."""
    pubs = {p.topic_name: p.get_subscription_count() for p in node.publishers}
    subs = {s.topic_name: s.get_publisher_count() for s in node.subscriptions}
    return {
        "publishers": {t: n for t, n in sorted(pubs.items()) if t not in _NOT_REPORTED},
        "subscriptions": {t: n for t, n in sorted(subs.items()) if t not in _NOT_REPORTED},
    }


def serve_matched(node: Any) -> None:
    """Offer ``~/matched`` (names.MATCHED_SERVICE, std_srvs/Trigger) on ``node``: its
    :func:`matched_counts` as JSON in the reply's message.

    DDS matches a publisher and a subscription at each end on its own time. A volatile
    message sent before the publisher's end has matched never arrives, nor one sent before
    the subscription's end has (it is dropped as coming from an unknown writer); neither end
    can see the other's. A recorder, observer or player that must get or give a first
    message asks the nodes at the other ends (RosGraph.wait_matched, sango_tools.play)."""
    import json

    from std_srvs.srv import Trigger

    from . import names

    def on_call(request: Any, response: Any) -> Any:
        response.success = True
        response.message = json.dumps(matched_counts(node))
        return response

    node.create_service(Trigger, names.MATCHED_SERVICE, on_call)


class NodeStartError(Exception):
    """A node cannot start (invalid parameter, missing model); the message says why."""


def make_executor(kind: str) -> Any:
    """A fresh executor of the named kind."""
    if kind == "events":
        from rclpy.experimental import EventsExecutor

        return EventsExecutor()
    if kind == "single":
        from rclpy.executors import SingleThreadedExecutor

        return SingleThreadedExecutor()
    raise ValueError(f"executor must be one of {EXECUTORS}, got {kind!r}")


def _warn_unknown_overrides(node: Any) -> None:
    """Log the parameter overrides (``-p``, ``--params-file``) that name no parameter of the
    node: rclpy ignores them, so a misspelt name would otherwise pass unnoticed. A warning,
    not a refusal: a params file shared by several nodes (``/**``) may set what only some of
    them have. rclpy keeps the overrides in a private attribute; without it nothing is
    checked."""
    overrides = getattr(node, "_parameter_overrides", None)
    if not isinstance(overrides, dict):
        return
    unknown = sorted(n for n in overrides if isinstance(n, str) and not node.has_parameter(n))
    if unknown:
        node.get_logger().warning(
            "ignored parameter overrides that name no parameter of this node: "
            + ", ".join(unknown)
        )


def run_node(
    factory: Callable[[], Any],
    name: str,
    args: Sequence[str] | None = None,
    stop: StopSignals | None = None,
) -> int:
    """Build the node with ``factory`` and spin it until Ctrl-C, SIGTERM or shutdown.

    ``stop``: the entry point's :class:`~sango_msgs_py.stop.StopSignals`, else they are
    installed here, before ``rclpy.init`` so that rclpy's handlers call them. Returns 0 on a
    normal stop and 2 when the node refused to start (the reason is logged as one ``error:``
    line).
    """
    import rclpy
    from rclpy.executors import ExternalShutdownException

    if stop is None:
        stop = StopSignals().install()
    try:
        rclpy.init(args=list(args) if args is not None else None)
    except Exception as exc:  # rcl's parse of --ros-args: a bad -p, a missing or bad YAML
        text = str(exc).strip().splitlines()
        sys.stderr.write(f"[{name}] error: cannot start: {text[0] if text else exc!r}\n")
        return 2
    node = None
    code = 0
    try:
        if stop:  # asked before rclpy's handlers were there to shut the context down
            return 0
        with stop.interruptible():  # a stop ends the build at once (KeyboardInterrupt)
            node = factory()
        _warn_unknown_overrides(node)
        executor = make_executor(node.executor_kind)
        if node.executor_kind == "events":
            # EventsExecutor.spin() and spin_once() without a timeout run in C++ and never
            # see SIGINT; short spin_once calls let Python's signal handling in.
            executor.add_node(node)
            while rclpy.ok():
                executor.spin_once(timeout_sec=EVENTS_POLL_S)
        else:
            rclpy.spin(node, executor=executor)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except NodeStartError as exc:
        rclpy.logging.get_logger(name).error(f"error: {exc}")
        sys.stderr.flush()
        code = 2
    except Exception as exc:
        if rclpy.ok() and not interrupted(exc):
            raise
        # Shutdown (SIGINT, SIGTERM) raced with a callback that was still publishing, or
        # Ctrl-C came during a compiled call: a normal stop, not a failure.
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return code
