"""``sango demo``: the three ROS 2 nodes, headless, running K episodes of the shipped policy.

Starts ``sim_node``, ``grouping_node`` and ``policy_node`` as processes on a private ROS
domain (the installed ``ros_ws`` executables when built, else ``python -m``), waits until
the graph is connected, resumes the simulator, prints each episode's outcome and metrics
from the ``episode`` topic, and shuts every node down (SIGINT, SIGKILL after 5 s).
The simulator runs in lockstep (it steps as soon as the policy answers), so the demo
takes as long as the computation does.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

HEADLINE = (
    "success_pct",
    "collision_pct",
    "group_intrusion_pct",
    "discomfort",
    "path_efficiency",
    "min_human_distance_m",
)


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
    p.add_argument("--json", default=None, help="write the episode records here")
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


def _format(record: dict[str, Any], total: int) -> str:
    m = record["metrics"]
    head = "  ".join(f"{k}={m[k]:.3g}" for k in HEADLINE if k in m)
    return (
        f"episode {record['episode'] + 1}/{total} (seed {record['seed']}): "
        f"{record['outcome']} after {record['steps']} steps  {head}"
    )


def run(args: argparse.Namespace) -> int:
    from sango_sim.scenarios import get_scenario
    from sango_tools.cli.errors import UsageError
    from sango_tools.ros_graph import RosGraph, RosGraphError, node_from_graph

    if args.episodes < 1:
        raise UsageError(f"--episodes must be >= 1, got {args.episodes}")
    if args.rate_hz <= 0:
        raise UsageError(f"--rate-hz must be > 0, got {args.rate_hz}")
    for flag, out in (("--gif", args.gif), ("--json", args.json)):
        if out and not Path(out).resolve().parent.is_dir():
            raise UsageError(f"{flag} {out}: directory does not exist")
    if args.gif and not args.gif.lower().endswith((".gif", ".mp4")):
        raise UsageError(f"--gif {args.gif}: must end in .gif or .mp4")
    sim_cfg = get_scenario(args.scenario).config
    grouping = not args.no_grouping
    pparams, label = _policy_params(args, grouping)
    timeout = args.timeout_s or 60.0 + args.episodes * (sim_cfg.tau / args.rate_hz + 10.0)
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
        ]
    )
    records: list[dict[str, Any]] = []
    recorder = _Recorder() if args.gif else None
    t0 = time.monotonic()
    failed: RosGraphError | None = None
    try:
        graph.start()
        how = (
            "installed ros_ws executables" if _installed(graph) else "python -m (ros_ws not built)"
        )
        print(
            f"sango demo: {args.scenario}, policy {label}, grouping "
            f"{'on' if grouping else 'off'}; 3 nodes on ROS domain {graph.domain_id} ({how})"
        )
        sys.stdout.flush()
        graph.wait_connected(timeout_s=90.0)
        _collect(graph, records, recorder, args, timeout)
    except RosGraphError as exc:
        failed = exc
    finally:
        codes = graph.stop()
    bad = {n: c for n, c in codes.items() if c not in (0, None)}
    for name, tail in graph.failures.items():
        sys.stderr.write(f"{name} exited with status {codes[name]}; its log ends:\n{tail}\n")
    if failed is not None:
        sys.stderr.write(f"error: {str(failed).splitlines()[0]}\n")
        return 1
    done = {o: sum(r["outcome"] == o for r in records) for o in ("goal", "timeout")}
    print(
        f"{len(records)} episodes in {time.monotonic() - t0:.1f} s: {done['goal']} goal, "
        f"{done['timeout']} timeout; nodes stopped" + (f" (exit codes {bad})" if bad else "")
    )
    if args.json:
        Path(args.json).write_text(json.dumps(records, indent=2) + "\n")
    if recorder is not None and recorder.frames:
        out = recorder.save(args.gif, args.scenario, label)
        print(f"{out}: {len(recorder.frames)} frames")
    return 0


def _installed(graph: Any) -> bool:
    from sango_tools.ros_graph import installed_executable

    return all(installed_executable(s.package, s.executable, graph.ws) for s in graph.specs)


def _collect(
    graph: Any,
    records: list[dict[str, Any]],
    recorder: _Recorder | None,
    args: argparse.Namespace,
    timeout_s: float,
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
        print(_format(rec, args.episodes))
        print("  " + json.dumps(rec["metrics"], sort_keys=True))
        sys.stdout.flush()

    with graph.subscription(String, names.EPISODE, on_episode):
        if recorder is not None:
            recorder.attach(graph)
        graph.call(SetBool, f"/{names.SIM_NODE}/pause", SetBool.Request(data=False))
        graph.wait_for(
            lambda: len(records) >= args.episodes, timeout_s, f"{args.episodes} episodes"
        )


class _Recorder:
    """Keeps each step's state from the topics, to render a GIF after the run."""

    def __init__(self) -> None:
        self.frames: list[tuple[Any, ...]] = []
        self.grid: Any = None
        self.goal: Any = None
        self.trail: list[Any] = []
        self.groups: Any = None
        self.obstacles: Any = None
        self._subs: list[Any] = []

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

        def on_map(m: OccupancyGrid) -> None:
            self.grid = map_from_msg(m)

        def on_goal(m: PoseStamped) -> None:
            self.goal = goal_from_msg(m)
            self.trail = []

        def on_obstacles(m: PointCloud2) -> None:
            self.obstacles = obstacles_from_msg(m)

        def on_groups(m: PointCloud2) -> None:
            self.groups = groups_from_msg(m)

        def on_odom(m: Odometry) -> None:
            odom = odom_from_msg(m)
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
                    list(self.trail),
                    people,
                    radius,
                    groups,
                    odom.stamp_ns,
                )
            )

        for tp, topic, cb in (
            (OccupancyGrid, names.MAP, on_map),
            (PoseStamped, names.GOAL_POSE, on_goal),
            (PointCloud2, names.OBSTACLES, on_obstacles),
            (PointCloud2, names.GROUPS, on_groups),
            (Odometry, names.ODOM, on_odom),
        ):
            self._subs.append(obs.create_subscription(tp, topic, cb, profile_for(topic)))

    def save(self, out: str, scenario: str, label: str) -> Path:
        from types import SimpleNamespace

        import numpy as np

        from sango_sim.rendering import Renderer, save_animation
        from sango_sim.worlds.grid import GridMap

        stride = max(1, len(self.frames) // 400)
        renderer = Renderer("rgb_array")
        images = []
        grids: dict[int, GridMap] = {}
        prev: list[Any] = []
        for k, (grid, goal, agent, trail, people, radius, groups, _) in enumerate(self.frames):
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
                    renderer.draw(
                        state, visible, prev, title=f"{scenario}  {label}  t={len(trail) - 1}"
                    )
                )
            prev = visible
        renderer.close()
        return save_animation(images, out, fps=8)
