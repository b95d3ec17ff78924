"""``sango demo``: the three ROS 2 nodes, headless, running K episodes of the shipped policy.

Starts ``sim_node``, ``grouping_node`` and ``policy_node`` as processes on a private ROS
domain (the installed ``ros_ws`` executables when built, else ``python -m``), waits until
the graph is connected, resumes the simulator, prints one line per episode (outcome and
headline metrics from the ``episode`` topic) and a summary table, and shuts every node down
(SIGINT, SIGKILL after 5 s). ``--json`` keeps the full records, ``--bag`` records every topic
to a rosbag2/MCAP directory (:mod:`sango_tools.record`), ``--gif`` renders the run.
The simulator runs in lockstep (it steps as soon as the policy answers), so the demo
takes as long as the computation does.
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
import time
from pathlib import Path
from typing import Any

COLUMNS = (
    # (metric key, table header, format)
    ("collision_pct", "collisions %", "{:.1f}"),
    ("group_intrusion_pct", "group intrusion %", "{:.1f}"),
    ("discomfort", "discomfort", "{:.3f}"),
    ("path_efficiency", "path efficiency", "{:.2f}"),
)
RECORD_WAIT_S = 20.0
MATCH_WAIT_S = 20.0
"""How long the demo waits, before it unpauses the sim, for the nodes' publishers to match
the subscriptions of the run's records, frames and bag (RosGraph.wait_matched)."""


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("demo", help="run the three ROS 2 nodes headless for K episodes")
    p.add_argument("--scenario", default="env-1", help="a name from `sango scenarios`")
    p.add_argument("--episodes", type=int, default=3)
    p.add_argument("--seed", type=int, default=0, help="seed of the first episode")
    p.add_argument(
        "--policy",
        default=None,
        help="model path or greedy (default: the shipped model, else greedy)",
    )
    p.add_argument("--no-grouping", action="store_true", help="the without-grouping model")
    p.add_argument("--gif", default=None, help="also write the episodes to this GIF/MP4")
    p.add_argument("--json", default=None, help="write the full episode records here (JSON)")
    p.add_argument(
        "--bag",
        default=None,
        metavar="DIR",
        help="record every topic to this new rosbag2 directory (MCAP, sim time)",
    )
    p.add_argument(
        "--rate-hz",
        type=float,
        default=20.0,
        help="steps per second when the policy does not answer (default 20)",
    )
    p.add_argument(
        "--timeout-s",
        type=float,
        default=None,
        help="give up after this long (default: from the scenario horizon)",
    )
    p.add_argument(
        "--domain-id",
        type=int,
        default=None,
        help="ROS domain of the nodes (default: a private one; $ROS_DOMAIN_ID is not used)",
    )
    p.set_defaults(run=run)


def _policy_params(args: argparse.Namespace, grouping: bool) -> tuple[dict[str, Any], str]:
    from sango_policy.models import shipped_model_path
    from sango_tools.cli.errors import UsageError

    base: dict[str, Any] = {"scenario": args.scenario, "grouping": grouping}
    if args.policy == "greedy":
        return {**base, "policy": "greedy"}, "greedy"
    if args.policy:
        path = Path(args.policy)
        if not path.is_file():
            raise UsageError(f"--policy {args.policy}: no such model file")
        return {**base, "policy": "ppo", "model_path": str(path.resolve())}, str(path)
    shipped = shipped_model_path(args.scenario, grouping)
    if shipped is None:
        print(
            f"note: no shipped model for {args.scenario} "
            f"({'grouping' if grouping else 'no grouping'}) yet; using the greedy fallback"
        )
        return {**base, "policy": "greedy"}, "greedy"
    return {**base, "policy": "ppo"}, shipped.name


def _metric(record: dict[str, Any], key: str) -> float:
    return float(record["metrics"].get(key, float("nan")))


def episode_line(record: dict[str, Any], total: int) -> str:
    """One readable line for a finished episode."""
    return (
        f"episode {record['episode'] + 1}/{total}  seed {record['seed']}  "
        f"{record['outcome']} after {record['steps']} steps  "
        f"collisions {_metric(record, 'collision_pct'):.1f}% of steps  "
        f"group intrusion {_metric(record, 'group_intrusion_pct'):.1f}%  "
        f"discomfort {_metric(record, 'discomfort'):.3f}  "
        f"path efficiency {_metric(record, 'path_efficiency'):.2f}"
    )


def summary_table(records: list[dict[str, Any]]) -> str:
    """One row per episode and a mean row (plain text, right-aligned columns)."""
    header = ["episode", "seed", "outcome", "steps", *(h for _, h, _ in COLUMNS)]
    rows = [
        [
            str(r["episode"] + 1),
            str(r["seed"]),
            str(r["outcome"]),
            str(r["steps"]),
            *(f.format(_metric(r, k)) for k, _, f in COLUMNS),
        ]
        for r in records
    ]
    if records:
        goals = sum(r["outcome"] == "goal" for r in records)
        rows.append(
            [
                "mean",
                "",
                f"{goals}/{len(records)} goal",
                f"{sum(r['steps'] for r in records) / len(records):.1f}",
                *(
                    f.format(sum(_metric(r, k) for r in records) / len(records))
                    for k, _, f in COLUMNS
                ),
            ]
        )
    widths = [max(len(row[i]) for row in [header, *rows]) for i in range(len(header))]

    def fmt(row: list[str]) -> str:
        cells = [c.ljust(w) if i == 2 else c.rjust(w) for i, (c, w) in enumerate(zip(row, widths))]
        return "  ".join(cells).rstrip()

    lines = [fmt(header), "  ".join("-" * w for w in widths)]
    lines += [fmt(r) for r in rows[:-1]]
    if records:
        lines += ["  ".join("-" * w for w in widths), fmt(rows[-1])]
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    from sango_sim.scenarios import get_scenario
    from sango_tools.cli.commands.record import sigterm_interrupts
    from sango_tools.cli.errors import UsageError
    from sango_tools.record import RecordError, check_out_dir
    from sango_tools.ros_graph import STOP_TIMEOUT_S, RosGraph, RosGraphError, node_from_graph

    if args.episodes < 1:
        raise UsageError(f"--episodes must be >= 1, got {args.episodes}")
    if args.domain_id is not None and not 0 <= args.domain_id <= 232:
        raise UsageError(f"--domain-id must be in 0..232, got {args.domain_id}")
    from sango_tools.cli import checks

    checks.seed(args.seed)
    checks.positive(args.rate_hz, "--rate-hz")  # NaN is refused too
    checks.positive(args.timeout_s, "--timeout-s")
    for flag, out in (("--gif", args.gif), ("--json", args.json)):
        checks.output_file(out, flag, args, written=("bag",))  # its --bag is an output
    if args.gif and not args.gif.lower().endswith((".gif", ".mp4")):
        raise UsageError(f"--gif {args.gif}: must end in .gif or .mp4")
    if args.bag:
        try:
            check_out_dir(args.bag)
        except RecordError as exc:
            raise UsageError(f"--bag {exc}") from None
    sim_cfg = get_scenario(args.scenario).config
    grouping = not args.no_grouping
    pparams, label = _policy_params(args, grouping)
    timeout = (
        args.timeout_s
        if args.timeout_s is not None
        else 60.0 + args.episodes * (sim_cfg.tau / args.rate_hz + 10.0)
    )
    graph = RosGraph(
        [
            node_from_graph(
                "sim_node",
                scenario=args.scenario,
                seed=args.seed,
                autostart=False,
                step_on_command=True,
                rate_hz=float(args.rate_hz),
                max_episodes=args.episodes,
            ),
            node_from_graph("grouping_node"),
            node_from_graph("policy_node", **pparams),
        ],
        domain_id=args.domain_id,
    )
    records: list[dict[str, Any]] = []
    frames = Frames() if args.gif else None
    bag: Any = None
    bag_summary: Any = None
    t0 = time.monotonic()
    failed: Exception | None = None
    completed = False
    try:
        try:
            with sigterm_interrupts():  # SIGTERM stops the nodes and closes the bag, as Ctrl-C
                graph.start()
                how = (
                    "installed ros_ws executables"
                    if _installed(graph)
                    else "python -m (ros_ws not built)"
                )
                print(
                    f"sango demo: {args.scenario}, policy {label}, grouping "
                    f"{'on' if grouping else 'off'}; 3 nodes on ROS domain {graph.domain_id} "
                    f"({how})"
                )
                sys.stdout.flush()
                graph.wait_connected(timeout_s=90.0)
                if args.bag:
                    # Held from its start, so that a stop while it waits for the topics
                    # still closes it (it was left open: an abort and an unreadable bag).
                    bag = _open_bag(args, graph, label, grouping)
                    _wait_bag_topics(bag, grouping)
                _collect(graph, records, frames, args, timeout, bag)
                completed = True
        except (RosGraphError, RecordError) as exc:
            failed = exc
        finally:
            if bag is not None:
                # The last episode's final messages are on their way; then close the bag.
                try:
                    bag_summary = bag.stop(linger_s=0.5 if completed else 0.0)
                except RecordError as exc:
                    failed = failed or exc
    finally:
        codes = graph.stop()
        # Said on every way out, Ctrl-C's too: a node that ignored SIGINT was killed, and a
        # user (or a test) can tell that from a clean stop.
        for name in sorted(graph.killed):
            if codes.get(name) == -signal.SIGKILL:
                sys.stderr.write(
                    f"sango demo: {name} did not stop within {STOP_TIMEOUT_S:g} s of SIGINT; "
                    "killed\n"
                )
    bad = {n: c for n, c in codes.items() if c not in (0, None)}
    for name, tail in graph.failures.items():
        sys.stderr.write(f"{name} exited with status {codes[name]}; its log ends:\n{tail}\n")
    if failed is not None:
        sys.stderr.write(f"error: {str(failed).splitlines()[0]}\n")
        # A node that exits 2 refused what it was given (a model, a parameter): a user
        # error, reported as the CLI reports its own.
        return 2 if 2 in codes.values() else 1
    print()
    print(summary_table(records))
    done = {o: sum(r["outcome"] == o for r in records) for o in ("goal", "timeout")}
    print(
        f"{len(records)} episodes in {time.monotonic() - t0:.1f} s: {done['goal']} goal, "
        f"{done['timeout']} timeout; nodes stopped" + (f" (exit codes {bad})" if bad else "")
    )
    if args.json:
        from sango_tools.cli.outputs import write_text

        write_text(args.json, json.dumps(records, indent=2) + "\n")
        print(f"{args.json}: {len(records)} episode records")
    if bag_summary is not None:
        print(bag_line(bag_summary))
    if frames is not None and frames.frames:
        out = frames.save(args.gif, f"{args.scenario}  {label}")
        print(f"{out}: {len(frames.frames)} frames")
    return 0


def bag_line(summary: Any) -> str:
    """``DIR: N messages on T topics, S s of sim time, X MB (rosbag2, MCAP)``."""
    clock = "sim" if summary.time_source == "clock" else "wall"
    return (
        f"{summary.path}: {summary.messages} messages on {len(summary.topics)} topics, "
        f"{summary.duration_s:.1f} s of {clock} time, {summary.size_bytes / 1e6:.2f} MB "
        "(rosbag2, MCAP)"
    )


def _open_bag(args: argparse.Namespace, graph: Any, label: str, grouping: bool) -> Any:
    """A recorder on the graph's domain, started (its bag open)."""
    from sango_tools.record import BagRecorder

    return BagRecorder(
        args.bag,
        domain_id=graph.domain_id,
        custom_data={
            "sango.scenario": args.scenario,
            "sango.policy": label,
            "sango.grouping": str(grouping).lower(),
            "sango.first_seed": str(args.seed),
            "sango.episodes": str(args.episodes),
        },
    ).start()


def _wait_bag_topics(bag: Any, grouping: bool) -> None:
    """Wait until the recorder is subscribed to the graph's topics, before the run."""
    from sango_msgs_py import names
    from sango_tools.record import RecordError

    wanted = [
        names.SCAN,
        names.ODOM,
        names.OBSTACLES,
        names.MAP,
        names.GOAL_POSE,
        names.EPISODE,
        names.CLOCK,
        names.CMD_MOVE,
        names.CMD_MOVE_STAMP,
        names.SIM_LOOP_STATS,
    ]
    if grouping:
        wanted += [names.GROUPS, names.GROUP_MARKERS]
    try:
        bag.wait_topics(wanted, RECORD_WAIT_S)
    except RecordError:
        missing = [t for t in wanted if not bag.recording(t)]
        print(f"note: not recording {', '.join(missing)} (no publisher seen)")


def _installed(graph: Any) -> bool:
    from sango_tools.ros_graph import installed_executable

    return all(installed_executable(s.package, s.executable, graph.ws) for s in graph.specs)


def _collect(
    graph: Any,
    records: list[dict[str, Any]],
    frames: Frames | None,
    args: argparse.Namespace,
    timeout_s: float,
    bag: Any = None,
) -> None:
    from std_msgs.msg import String
    from std_srvs.srv import SetBool

    from sango_msgs_py import names
    from sango_msgs_py.episode import episode_from_msg

    def on_episode(msg: String) -> None:
        rec = episode_from_msg(msg)
        if rec["outcome"] == "reset":
            return
        rec["episode"] = len(records)
        records.append(rec)
        print(episode_line(rec, args.episodes))
        sys.stdout.flush()

    with graph.subscription(String, names.EPISODE, on_episode):
        if frames is not None:
            frames.attach(graph)
        # The first episode's records, frames and recorded steps are sent once: each
        # publisher (the sim's, the grouping node's, the policy node's) must have matched
        # their subscriptions (its own end) before the sim runs.
        me = graph.observer.get_name()
        subscribers: dict[str, list[str]] = {names.EPISODE: [me]}
        for topic in (names.ODOM, names.OBSTACLES, names.GROUPS) if frames is not None else ():
            subscribers[topic] = [me]
        if bag is not None:
            volatile = (
                *(names.ODOM, names.SCAN, names.OBSTACLES, names.CLOCK, names.EPISODE),
                *(names.GROUPS, names.GROUP_MARKERS, names.CMD_MOVE, names.CMD_MOVE_STAMP),
            )
            for topic in volatile:
                if bag.recording(topic):  # the rest were named in a note already
                    subscribers.setdefault(topic, []).append(bag.node_name)
        if not graph.wait_matched(subscribers, timeout_s=MATCH_WAIT_S):
            print(
                f"note: after {MATCH_WAIT_S:g} s not every publisher had matched every "
                f"subscription on {', '.join(subscribers)}: the first messages may not reach "
                "them all"
            )
        graph.call(SetBool, f"/{names.SIM_NODE}/pause", SetBool.Request(data=False))
        graph.wait_for(
            lambda: len(records) >= args.episodes, timeout_s, f"{args.episodes} episodes"
        )


class Frames:
    """Each step's state decoded from the topics, to render a GIF after the run.

    Fed live (``attach`` subscribes the graph's observer) or from a bag (``sango render
    --bag`` calls the ``on_*`` methods in stamp order). A frame is taken at each ``odom``,
    with the latest map, goal, people and groups; a new goal starts a new episode.
    """

    def __init__(self) -> None:
        self.frames: list[tuple[Any, ...]] = []
        self.grid: Any = None
        self.goal: Any = None
        self.trail: list[Any] = []
        self.groups: Any = None
        self.obstacles: Any = None
        self.episode = 0
        self._subs: list[Any] = []

    def on_map(self, grid: Any) -> None:
        self.grid = grid

    def on_goal(self, goal: Any) -> None:
        self.goal = goal
        self.trail = []
        self.episode += 1

    def on_obstacles(self, obstacles: Any) -> None:
        self.obstacles = obstacles

    def on_groups(self, groups: Any) -> None:
        self.groups = groups

    def on_odom(self, odom: Any) -> None:
        if self.grid is None or self.goal is None:
            return
        self.trail.append(odom.xy)
        people = self.obstacles.xy if self.obstacles is not None else None
        radius = (
            float(self.obstacles.radius_m[0])
            if self.obstacles is not None and len(self.obstacles.radius_m)
            else 0.3
        )
        groups = self.groups.groups if self.groups is not None else []
        self.frames.append(
            (
                self.grid,
                self.goal.xy,
                odom.xy,
                # The episode's trail so far: its list (only appended to, and replaced at a new
                # goal) and its length now, not a copy (copies grow with the square of the steps).
                (self.trail, len(self.trail)),
                people,
                radius,
                groups,
                odom.stamp_ns,
                self.episode,
            )
        )

    def attach(self, graph: Any) -> None:
        from geometry_msgs.msg import PoseStamped
        from nav_msgs.msg import OccupancyGrid, Odometry
        from sensor_msgs.msg import PointCloud2

        from sango_msgs_py import names
        from sango_msgs_py.grid_map import map_from_msg
        from sango_msgs_py.groups import groups_from_msg
        from sango_msgs_py.obstacles import obstacles_from_msg
        from sango_msgs_py.odom import goal_from_msg, odom_from_msg
        from sango_msgs_py.qos import profile_for

        obs = graph.observer
        for tp, topic, decode, cb in (
            (OccupancyGrid, names.MAP, map_from_msg, self.on_map),
            (PoseStamped, names.GOAL_POSE, goal_from_msg, self.on_goal),
            (PointCloud2, names.OBSTACLES, obstacles_from_msg, self.on_obstacles),
            (PointCloud2, names.GROUPS, groups_from_msg, self.on_groups),
            (Odometry, names.ODOM, odom_from_msg, self.on_odom),
        ):
            self._subs.append(
                obs.create_subscription(
                    tp, topic, lambda m, d=decode, c=cb: c(d(m)), profile_for(topic)
                )
            )

    def save(self, out: str, title: str, fps: int = 8, max_frames: int | None = 400) -> Path:
        """Write the frames (every k-th, so at most ``max_frames``) to a GIF or MP4."""
        from types import SimpleNamespace

        import numpy as np

        from sango_sim.rendering import Renderer, save_animation
        from sango_sim.worlds.grid import GridMap

        stride = max(1, len(self.frames) // max_frames) if max_frames else 1
        renderer = Renderer("rgb_array")
        images = []
        grids: dict[int, GridMap] = {}
        prev: list[Any] = []
        for k, (grid, goal, agent, (path, n), people, radius, groups, _, _) in enumerate(
            self.frames
        ):
            trail = path[:n]
            visible = [g for g in groups if g.visible]
            if k % stride == 0:
                gm = grids.setdefault(id(grid), GridMap(grid.cells, grid.resolution_m))
                state = SimpleNamespace(
                    grid=gm,
                    goal_xy=goal,
                    agent_xy=agent,
                    trail=np.asarray(trail),
                    crowd=SimpleNamespace(
                        pos=people if people is not None else np.zeros((0, 2)), radius_m=radius
                    ),
                    t=len(trail) - 1,
                )
                images.append(
                    renderer.draw(state, visible, prev, title=f"{title}  t={len(trail) - 1}")
                )
            prev = visible
        renderer.close()
        return save_animation(images, out, fps=fps)
