"""Start the SANGO nodes as processes on a private ROS domain, and stop them cleanly.

The graph (which nodes, their packages, executables and parameter files) comes from
``share/sango_bringup/graph.yaml`` of the installed bringup package, the file
``sango.launch.py`` reads too. Installed packages are found the ROS way, on
``AMENT_PREFIX_PATH`` (after ``. ros_ws/install/setup.bash``), or in the workspace that
``SANGO_ROS_WS`` names. Each node runs the installed executable ``PREFIX/lib/PKG/EXE`` (the
file ``ros2 run`` starts), else ``python -m`` on the node module. Every process gets
``ROS_DOMAIN_ID`` (private to this graph) and ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``,
its own process group, a log file, and (on Linux) a parent-death signal, so no node outlives
its launcher. ``stop()`` sends SIGINT to every group, waits up to 5 s, then SIGKILLs what is
left.

An in-process observer node (its own rclpy context on the same domain) answers graph
questions: :meth:`RosGraph.wait_connected` returns once every node publishes and subscribes
what the graph needs.
"""

from __future__ import annotations

import contextlib
import itertools
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from sango_msgs_py import names

_WS_ENV = os.environ.get("SANGO_ROS_WS")
ROS_WS: Path | None = Path(_WS_ENV) if _WS_ENV else None
"""A colcon workspace to use when its setup.bash was not sourced (``SANGO_ROS_WS``)."""
STOP_TIMEOUT_S = 5.0

#: (package, executable) -> module for the ``python -m`` fallback (no built workspace).
NODE_MODULES = {
    ("sango_sim", "sim_node"): "sango_sim_ros.entry",
    ("sango_grouping", "grouping_node"): "sango_grouping_ros.entry",
    ("sango_policy", "policy_node"): "sango_policy_ros.entry",
}

#: What each node must have in the graph before it counts as up: (topic, "pub" | "sub").
NODE_ENDPOINTS = {
    names.SIM_NODE: [
        (names.SCAN, "pub"),
        (names.ODOM, "pub"),
        (names.OBSTACLES, "pub"),
        (names.CMD_MOVE, "sub"),
    ],
    names.GROUPING_NODE: [(names.OBSTACLES, "sub"), (names.GROUPS, "pub")],
    names.POLICY_NODE: [(names.SCAN, "sub"), (names.CMD_MOVE, "pub")],
}

MATCH_SETTLE_S = 1.0
"""How long :meth:`RosGraph.wait_matched` spins on after both ends of every match are there."""
MATCHED_CALL_S = 2.0
"""How long one ``~/matched`` call in :meth:`RosGraph.wait_matched` may take before the wait
asks again."""

_domain_counter = itertools.count()


class RosGraphError(RuntimeError):
    """A node did not start or the graph did not connect in time; names the node and log."""


def private_domain_id() -> int:
    """A ROS domain id for one graph: 40 + pid % 50 + a per-process counter, within 1..101."""
    return 1 + (39 + os.getpid() % 50 + next(_domain_counter)) % 101


def ros_param(value: Any) -> str:
    """A parameter value as ``--ros-args -p name:=VALUE`` needs it (YAML, typed)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, int):
        return str(value)
    text = str(value)
    return f"'{text}'" if text.lower() in ("true", "false", "") or _numeric(text) else text


def _numeric(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


@dataclass(frozen=True)
class NodeSpec:
    """One node process: package, executable, parameters and an optional node name."""

    package: str
    executable: str
    params: Mapping[str, Any] = field(default_factory=dict)
    name: str | None = None
    params_file: str | None = None

    @property
    def node_name(self) -> str:
        return self.name or self.executable


def prefixes(ws: Path | None = ROS_WS) -> list[Path]:
    """Install prefixes to search: ``AMENT_PREFIX_PATH``, then ``ws``'s install/ (if any)."""
    out = [Path(p) for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    if ws is not None:
        install = ws / "install"
        out += sorted(p for p in install.glob("*") if (p / "share").is_dir())
    return out


def package_share(package: str, ws: Path | None = ROS_WS) -> Path | None:
    """``PREFIX/share/PKG`` of an installed package (the ament index), or None."""
    for prefix in prefixes(ws):
        if (prefix / "share" / "ament_index" / "resource_index" / "packages" / package).exists():
            return prefix / "share" / package
    return None


def graph_description(ws: Path | None = ROS_WS) -> dict[str, Any]:
    """The parsed ``share/sango_bringup/graph.yaml`` (RosGraphError when not installed)."""
    import yaml

    share = package_share("sango_bringup", ws)
    if share is None:
        raise RosGraphError(
            "sango_bringup is not installed: build the workspace (make ros-build) and source "
            "ros_ws/install/setup.bash, or set SANGO_ROS_WS"
        )
    path = share / "graph.yaml"
    try:
        data = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise RosGraphError(f"{path}: cannot read the graph description ({exc})") from None
    if not isinstance(data, dict) or not isinstance(data.get("nodes"), list):
        raise RosGraphError(f"{path}: no 'nodes' list")
    return data


def node_from_graph(name: str, ws: Path | None = ROS_WS, **params: Any) -> NodeSpec:
    """The graph.yaml node ``name`` with its installed parameter file and ``params`` (which
    win over the file, as launch arguments do)."""
    for node in graph_description(ws)["nodes"]:
        if node["name"] == name:
            share = package_share("sango_bringup", ws)
            assert share is not None  # graph_description found it
            return NodeSpec(
                node["package"],
                node["executable"],
                params,
                params_file=str(share / "params" / node["params"]),
            )
    raise RosGraphError(f"graph.yaml has no node {name!r}")


def sim_node(**params: Any) -> NodeSpec:
    """``sim_node`` with only ``params`` (the node's own defaults otherwise)."""
    return NodeSpec("sango_sim", "sim_node", params)


def grouping_node(**params: Any) -> NodeSpec:
    return NodeSpec("sango_grouping", "grouping_node", params)


def policy_node(**params: Any) -> NodeSpec:
    return NodeSpec("sango_policy", "policy_node", params)


def installed_executable(package: str, executable: str, ws: Path | None = ROS_WS) -> Path | None:
    """``PREFIX/lib/PKG/EXE`` of an installed package (what ``ros2 run`` starts), or None."""
    for prefix in prefixes(ws):
        exe = prefix / "lib" / package / executable
        if exe.is_file() and os.access(exe, os.X_OK):
            return exe
    return None


_sourced: dict[Path, dict[str, str]] = {}


def workspace_env(ws: Path | None = ROS_WS) -> dict[str, str]:
    """The environment after ``. ws/install/setup.bash`` (cached), or {} without a built
    ``ws`` (an already sourced environment needs nothing more)."""
    if ws is None:
        return {}
    setup = ws / "install" / "setup.bash"
    if not setup.is_file():
        return {}
    if setup not in _sourced:
        out = subprocess.run(
            ["bash", "-c", f'. "{setup}" >/dev/null 2>&1 && env -0'],
            capture_output=True,
            check=True,
            timeout=30,
        )
        pairs = (item.split("=", 1) for item in out.stdout.decode().split("\0") if "=" in item)
        _sourced[setup] = dict(pairs)
    return dict(_sourced[setup])


def node_command(spec: NodeSpec, ws: Path | None = ROS_WS) -> tuple[list[str], bool]:
    """(argv, installed): the installed executable when built, else ``python -m``."""
    exe = installed_executable(spec.package, spec.executable, ws)
    argv = (
        [str(exe)]
        if exe
        else [sys.executable, "-m", NODE_MODULES[(spec.package, spec.executable)]]
    )
    ros_args = []
    if spec.name:
        ros_args += ["-r", f"__node:={spec.name}"]
    if spec.params_file:
        ros_args += ["--params-file", spec.params_file]
    for key, value in spec.params.items():
        ros_args += ["-p", f"{key}:={ros_param(value)}"]
    if ros_args:
        argv += ["--ros-args", *ros_args]
    return argv, exe is not None


def _die_with_parent() -> None:  # pragma: no cover - runs in the child
    """Ask Linux to SIGTERM this child when the launcher dies (no orphans after a crash)."""
    try:
        import ctypes

        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except OSError:
        pass


class RosGraph:
    """Node processes on one private domain, with an observer for graph queries."""

    def __init__(
        self,
        nodes: Sequence[NodeSpec] = (),
        domain_id: int | None = None,
        log_dir: str | Path | None = None,
        ws: Path | None = ROS_WS,
    ) -> None:
        self.specs = list(nodes)
        self.domain_id = domain_id if domain_id is not None else private_domain_id()
        self._tmp = None if log_dir is not None else tempfile.TemporaryDirectory(prefix="sango-")
        self.log_dir = Path(log_dir if log_dir is not None else self._tmp.name)  # type: ignore[union-attr]
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self.ws = ws
        self.procs: dict[str, subprocess.Popen[bytes]] = {}
        self._logs: dict[str, Any] = {}
        self._restarts: dict[str, int] = {}
        self.failures: dict[str, str] = {}
        """Log tails of the nodes that stop() saw exit with a non-zero status."""
        self.killed: set[str] = set()
        """Nodes :meth:`stop` had to SIGKILL: they had not stopped on SIGINT in time."""
        self._stopped: set[str] = set()
        self._ctx: Any = None
        self.observer: Any = None
        self._executor: Any = None
        self._clients: dict[tuple[Any, str], Any] = {}  # the observer's, by (type, service)

    # ------------------------------------------------------------------ environment
    def env(self) -> dict[str, str]:
        env = dict(os.environ)
        env.update(workspace_env(self.ws))
        env.update(
            ROS_DOMAIN_ID=str(self.domain_id),
            ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
            PYTHONUNBUFFERED="1",
            RCUTILS_COLORIZED_OUTPUT="0",
        )
        env.pop("ROS_STATIC_PEERS", None)
        return env

    # ------------------------------------------------------------------ processes
    def start(self) -> RosGraph:
        """Start every node (and the observer); returns self."""
        self.start_observer()
        for spec in self.specs:
            self.start_node(spec)
        return self

    def start_node(self, spec: NodeSpec) -> subprocess.Popen[bytes]:
        """Start (or restart) one node; its output goes to ``log_dir/NAME[-k].log``."""
        name = spec.node_name
        if name in self.procs and self.procs[name].poll() is None:
            raise RosGraphError(f"{name} is already running")
        if spec not in self.specs:
            self.specs.append(spec)
        k = self._restarts.get(name, -1) + 1
        self._restarts[name] = k
        log_path = self.log_dir / (f"{name}.log" if k == 0 else f"{name}-{k}.log")
        log = open(log_path, "wb")  # noqa: SIM115 - closed in stop()
        argv, _ = node_command(spec, self.ws)
        proc = subprocess.Popen(
            argv,
            env=self.env(),
            stdin=subprocess.DEVNULL,
            stdout=log,
            stderr=subprocess.STDOUT,
            start_new_session=True,
            preexec_fn=_die_with_parent if sys.platform.startswith("linux") else None,
        )
        self.procs[name] = proc
        self._logs[name] = log
        self._stopped.discard(name)
        return proc

    def log_text(self, name: str) -> str:
        """Everything a node wrote so far: all its runs, in the order they ran (``NAME.log``,
        then ``NAME-1.log``, ``NAME-2.log``, ...; a plain sort would put ``-1`` first)."""
        runs = [self.log_dir / f"{name}.log"]
        while (nxt := self.log_dir / f"{name}-{len(runs)}.log").is_file():
            runs.append(nxt)
        return "".join(p.read_text(errors="replace") for p in runs if p.is_file())

    def stop_node(
        self, name: str, sig: int = signal.SIGINT, timeout_s: float = STOP_TIMEOUT_S
    ) -> int | None:
        """Signal one node's process group and wait; SIGKILL after ``timeout_s``."""
        proc = self.procs.get(name)
        if proc is None:
            return None
        self._stopped.add(name)
        _signal_group(proc, sig)
        try:
            return proc.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            _signal_group(proc, signal.SIGKILL)
            return proc.wait(timeout=timeout_s)
        finally:
            self._close_log(name)

    def stop(self, timeout_s: float = STOP_TIMEOUT_S) -> dict[str, int | None]:
        """SIGINT every node at once, wait up to ``timeout_s`` in total, SIGKILL the rest."""
        for proc in self.procs.values():
            if proc.poll() is None:
                _signal_group(proc, signal.SIGINT)
        deadline = time.monotonic() + timeout_s
        codes: dict[str, int | None] = {}
        for name, proc in self.procs.items():
            try:
                codes[name] = proc.wait(timeout=max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                _signal_group(proc, signal.SIGKILL)
                self.killed.add(name)
                codes[name] = proc.wait(timeout=timeout_s)
            # A node may leave children; its whole group goes.
            _signal_group(proc, signal.SIGKILL)
            self._close_log(name)
            if codes[name] not in (0, None):
                self.failures[name] = "\n".join(self.log_text(name).strip().splitlines()[-15:])
        self.stop_observer()
        if self._tmp is not None:
            self._tmp.cleanup()
            self._tmp = None
        return codes

    def _close_log(self, name: str) -> None:
        log = self._logs.pop(name, None)
        if log is not None:
            log.close()

    def check_alive(self) -> None:
        """Raise RosGraphError naming a node that exited, with the end of its log."""
        for name, proc in self.procs.items():
            if proc.poll() is not None and name not in self._stopped:
                tail = "\n".join(self.log_text(name).strip().splitlines()[-5:])
                raise RosGraphError(f"{name} exited with status {proc.returncode}:\n{tail}")

    def __enter__(self) -> RosGraph:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    # ------------------------------------------------------------------ observer
    def start_observer(self, name: str = "sango_observer") -> Any:
        """An rclpy node in this process on the graph's domain (no signal handlers)."""
        if self.observer is not None:
            return self.observer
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
        self.observer = rclpy.create_node(name, context=self._ctx)
        self._executor = SingleThreadedExecutor(context=self._ctx)
        self._executor.add_node(self.observer)
        return self.observer

    def stop_observer(self) -> None:
        if self.observer is not None:
            for client in self._clients.values():
                self.observer.destroy_client(client)
            self._clients = {}
            self._executor.remove_node(self.observer)
            self.observer.destroy_node()
            self._executor.shutdown(timeout_sec=1.0)
            self._ctx.try_shutdown()
            self.observer = self._executor = self._ctx = None

    def spin_once(self, timeout_s: float = 0.05) -> None:
        self._executor.spin_once(timeout_sec=timeout_s)

    def wait_for(
        self, done: Callable[[], bool], timeout_s: float, what: str, check_alive: bool = True
    ) -> None:
        """Spin the observer until ``done()``; RosGraphError after ``timeout_s``."""
        if not self._spin_until(done, timeout_s, check_alive):
            raise RosGraphError(
                f"timed out after {timeout_s:g} s waiting for {what}{self._last_words()}"
            )

    def _spin_until(self, done: Callable[[], bool], timeout_s: float, check_alive: bool) -> bool:
        """Spin the observer until ``done()`` (True) or ``timeout_s`` (False)."""
        deadline = time.monotonic() + timeout_s
        while not done():
            if check_alive:
                self.check_alive()
            if time.monotonic() > deadline:
                return False
            self.spin_once(0.05)
        return True

    def _last_words(self, lines: int = 3) -> str:
        """The last lines each started node wrote, for a timeout's message (what the nodes
        saw is what explains a wait that never ended)."""
        parts = []
        for name in self.procs:
            tail = self.log_text(name).strip().splitlines()[-lines:]
            parts.append(f"\n{name}'s log ends:" + "".join(f"\n  {t}" for t in tail))
        return "".join(parts)

    def has_endpoint(self, node: str, topic: str, kind: str) -> bool:
        full = topic if topic.startswith("/") else "/" + topic
        get = (
            self.observer.get_publishers_info_by_topic
            if kind == "pub"
            else self.observer.get_subscriptions_info_by_topic
        )
        return any(i.node_name == node for i in get(full))

    def wait_matched(
        self, subscribers: Mapping[str, Sequence[str]], timeout_s: float = 60.0
    ) -> bool:
        """Wait until both ends of each match on each topic of ``subscribers`` are there:
        the graph's publishers on it have matched every subscription the observer sees on it
        of their type and with a QoS they can serve, those of the nodes it names among them;
        and the subscriptions of the named nodes that are the graph's own (``~/matched``) or
        the observer have matched those publishers. False after ``timeout_s``.

        A subscription sees its publisher (``get_publisher_count``) on its own time, and the
        publisher sees it on its own: a volatile message sent before both ends have matched
        never arrives. Each node reports its ends on ``~/matched`` (runtime.serve_matched);
        call this before the graph steps (the sim unpaused)."""
        from std_srvs.srv import Trigger

        from sango_tools.record import type_name

        wanted = {(t if t.startswith("/") else "/" + t): list(n) for t, n in subscribers.items()}
        ours = set(self.procs)
        deadline = time.monotonic() + timeout_s

        me = self.observer.get_name()

        def ask(node: str, replies: dict[str, Any]) -> dict[str, Any] | None:
            """``node``'s ``~/matched`` (one call per round); None when no reply came within
            MATCHED_CALL_S (a new client's first reply can be lost: asked again next round)
            or the deadline passed."""
            if node not in replies:
                left = min(MATCHED_CALL_S, deadline - time.monotonic())
                if left <= 0:
                    return None
                service = f"/{node}/{names.MATCHED_SERVICE.removeprefix('~/')}"
                try:
                    reply = self.call(Trigger, service, Trigger.Request(), timeout_s=left)
                except RosGraphError:
                    self.check_alive()  # a node that died is an error; a lost reply is not
                    return None
                replies[node] = json.loads(reply.message)
            return replies[node]

        def serving(pubs: Sequence[Any], type_: str, qos: Any) -> int:
            return sum(p.topic_type == type_ and servable(p.qos_profile, qos) for p in pubs)

        def subscribed(node: str, topic: str, pubs: Sequence[Any], subs: Sequence[Any]) -> bool:
            """Whether ``node``'s subscription end on ``topic`` has matched the ``pubs`` that
            can serve it."""
            if node == me:
                return all(
                    s.get_publisher_count() >= serving(pubs, type_name(s.msg_type), s.qos_profile)
                    for s in self.observer.subscriptions
                    if s.topic_name == topic
                )
            if node not in ours:
                return True  # not the graph's: nothing here can see its end
            counts = ask(node, replies)
            want = max(
                (serving(pubs, i.topic_type, i.qos_profile) for i in subs if i.node_name == node),
                default=0,
            )
            return counts is not None and counts["subscriptions"].get(topic, 0) >= want

        replies: dict[str, Any] = {}

        def matched() -> bool:
            replies.clear()  # node -> its counts, one call each per round
            for topic, nodes in wanted.items():
                if not all(self.has_endpoint(n, topic, "sub") for n in nodes):
                    return False
                pubs = [
                    i
                    for i in self.observer.get_publishers_info_by_topic(topic)
                    if i.node_name in ours
                ]
                if not pubs:
                    return False
                subs = self.observer.get_subscriptions_info_by_topic(topic)
                for pub in pubs:
                    can_serve = sum(
                        i.topic_type == pub.topic_type and servable(pub.qos_profile, i.qos_profile)
                        for i in subs
                    )
                    counts = ask(pub.node_name, replies)
                    if counts is None or not counts["publishers"].get(topic, 0) >= can_serve > 0:
                        return False
                if not all(subscribed(n, topic, pubs, subs) for n in nodes):
                    return False
            return True

        try:
            if not self._spin_until(matched, timeout_s, check_alive=True):
                return False
        except RosGraphError:
            self.check_alive()  # a node that died is an error, a reply too late is not
            if time.monotonic() >= deadline:
                return False
            raise
        # Matched at both ends is not yet delivering: the first messages of a new link were
        # still lost in 2 of 3 runs of a replay (repaired only at the next heartbeat, past
        # the histories' depth), none with this much time after the match.
        self._spin_until(lambda: False, MATCH_SETTLE_S, check_alive=True)
        return True

    def node_connected(self, name: str) -> bool:
        return all(self.has_endpoint(name, t, k) for t, k in NODE_ENDPOINTS.get(name, []))

    def wait_connected(self, timeout_s: float = 60.0, nodes: Sequence[str] | None = None) -> None:
        """Wait until every (given) node has its publishers and subscriptions in the graph."""
        wanted = list(nodes) if nodes is not None else [s.node_name for s in self.specs]

        def connected() -> bool:
            return all(self.node_connected(n) for n in wanted)

        self.wait_for(connected, timeout_s, f"the graph to connect ({', '.join(wanted)})")

    def call(self, srv_type: Any, service: str, request: Any, timeout_s: float = 30.0) -> Any:
        """Call a service from the observer and return the response.

        One client per service is kept for the observer's life: ``service_is_ready`` shows
        only the client's end of the match, and a server that has not yet matched a new
        client's reply reader drops the reply, so only a service's first call is exposed to
        that (a loaded machine can take seconds to match)."""
        key = (srv_type, service)
        client = self._clients.get(key)
        if client is None:
            client = self._clients[key] = self.observer.create_client(srv_type, service)
        self.wait_for(lambda: client.service_is_ready(), timeout_s, f"service {service}")
        future = client.call_async(request)
        self.wait_for(future.done, timeout_s, f"the reply of {service}")
        return future.result()

    @contextlib.contextmanager
    def subscription(
        self, msg_type: Any, topic: str, callback: Callable[[Any], None], qos: Any = None
    ) -> Iterator[Any]:
        """An observer subscription for the duration of a ``with`` block."""
        from sango_msgs_py.qos import profile_for

        sub = self.observer.create_subscription(
            msg_type, topic, callback, qos if qos is not None else profile_for(topic)
        )
        try:
            yield sub
        finally:
            self.observer.destroy_subscription(sub)


def servable(pub: Any, sub: Any) -> bool:
    """Whether a publisher of rclpy QoS profile ``pub`` can serve a subscription of profile
    ``sub``: a reliable subscription needs a reliable publisher, a transient-local one a
    transient-local publisher (the sim sets no deadline or liveliness, the other policies
    that can refuse a match)."""
    from rclpy.qos import DurabilityPolicy, ReliabilityPolicy

    if sub.reliability == ReliabilityPolicy.RELIABLE and pub.reliability != sub.reliability:
        return False
    return not (
        sub.durability == DurabilityPolicy.TRANSIENT_LOCAL and pub.durability != sub.durability
    )


def _signal_group(proc: subprocess.Popen[bytes], sig: int) -> None:
    with contextlib.suppress(ProcessLookupError, PermissionError):
        os.killpg(proc.pid, sig)
