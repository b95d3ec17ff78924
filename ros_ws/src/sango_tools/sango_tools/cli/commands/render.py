"""``sango render``: one episode to GIF/MP4 (groups drawn cyan, previous ones dark green).

With ``--bag DIR`` it draws a recorded run (``sango demo --bag``, ``sango record``) from the
bag alone: the map from ``map`` (nav_msgs/OccupancyGrid), the robot from ``odom``, people
from ``obstacles``, groups from ``groups`` and the goal from ``goal_pose``, one frame per
step (the messages of a step matched by their header stamps).
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from typing import Any

from sango_tools.cli.commands.world_args import add_world_args, world_config


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("render", help="render one episode (or a recorded bag) to a GIF or MP4")
    add_world_args(p)
    # --bag is a third choice beside --scenario and --blueprint (exactly one is required).
    p._mutually_exclusive_groups[0].add_argument(
        "--bag", metavar="DIR", help="draw a recorded run from this rosbag2 directory"
    )
    p.add_argument(
        "--episode",
        type=int,
        default=None,
        help="with --bag: only this episode (1 = the first in the bag; default: all)",
    )
    p.add_argument(
        "--policy",
        default=None,
        help="model path or random/greedy/astar/waypoint/predictive (default: shipped model)",
    )
    p.add_argument("--no-grouping", action="store_true", help="use the without-grouping model")
    p.add_argument("--seed", type=int, default=0, help="episode seed (default %(default)s)")
    p.add_argument("--max-steps", type=int, default=None, help="stop after this many steps")
    p.add_argument(
        "--fps", type=int, default=8, help="frames per second of the output (default %(default)s)"
    )
    p.add_argument("--out", required=True, help="output .gif or .mp4")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from sango_policy.episode import make_agent, run_episode, world_config_for
    from sango_policy.world import SangoWorld
    from sango_sim.rendering import Renderer, save_animation
    from sango_sim.simulator import Simulator
    from sango_tools.cli.errors import UsageError

    if not args.out.lower().endswith((".gif", ".mp4")):
        raise UsageError(f"--out {args.out}: must end in .gif or .mp4")
    if args.fps < 1:
        raise UsageError(f"--fps must be >= 1, got {args.fps}")
    from sango_tools.cli import checks

    checks.output_file(args.out, "--out", args)
    if args.bag:
        return run_bag(args)
    if args.episode is not None:
        raise UsageError("--episode goes with --bag")
    checks.seed(args.seed)
    if args.max_steps is not None and args.max_steps < 1:
        raise UsageError(f"--max-steps must be >= 1, got {args.max_steps}")
    label, cfg = world_config(args)
    grouping = not args.no_grouping
    agent, policy_name = make_agent(
        args.policy, label, cfg, grouping, seed=args.seed, default_fallback="random"
    )
    world = SangoWorld(cfg, world_config_for(agent, grouping), seed=args.seed)
    renderer = Renderer("rgb_array")
    frames = []

    def on_step(sim: Simulator, groups: list, previous: list, outcome: str | None) -> None:
        title = f"{label}  {policy_name}  t={sim.t}" + (f"  {outcome}" if outcome else "")
        frames.append(renderer.draw(sim, groups, previous, title=title))

    result = run_episode(world, agent, seed=args.seed, on_step=on_step, max_steps=args.max_steps)
    renderer.close()
    out = save_animation(frames, args.out, fps=args.fps)
    print(f"{out}: {len(frames)} frames, outcome {result.outcome}, policy {policy_name}")
    return 0


def run_bag(args: argparse.Namespace) -> int:
    """Draw a recorded run from a bag's map, goal_pose, odom, obstacles and groups."""
    from pathlib import Path

    from sango_tools.cli.errors import UsageError
    from sango_tools.record import RecordError, bag_info

    for flag, value in (
        ("--policy", args.policy),
        ("--no-grouping", args.no_grouping or None),
        ("--max-steps", args.max_steps),
        ("--config", args.config),
        ("--dynamic", args.dynamic),
        ("--grid-scale", args.grid_scale),
    ):
        if value is not None:
            raise UsageError(f"{flag} does not go with --bag (the bag has the run)")
    if args.episode is not None and args.episode < 1:
        raise UsageError(f"--episode must be >= 1, got {args.episode}")
    try:
        info = bag_info(args.bag)
        frames, outcomes = bag_frames(args.bag)
    except RecordError as exc:
        raise UsageError(f"--bag {exc}") from None
    if not frames.frames:
        raise UsageError(f"--bag {args.bag}: no map, goal_pose and odom to draw")
    episodes = sorted({f[-1] for f in frames.frames})
    if args.episode is not None:
        if args.episode > len(episodes):
            raise UsageError(f"--episode {args.episode}: the bag has {len(episodes)} episodes")
        keep = episodes[args.episode - 1]
        frames.frames = [f for f in frames.frames if f[-1] == keep]
    scenario = info.custom_data.get("sango.scenario") or next(
        (o.get("scenario") for o in outcomes if o.get("scenario")), Path(args.bag).name
    )
    policy = info.custom_data.get("sango.policy", "")
    title = f"{scenario}  {policy}".rstrip()
    out = frames.save(args.out, title, fps=args.fps)
    shown = 1 if args.episode is not None else len(episodes)
    print(
        f"{out}: {len(frames.frames)} steps of {shown} episode{'s' if shown != 1 else ''} "
        f"from {args.bag}"
        + (f" ({', '.join(o['outcome'] for o in outcomes)})" if outcomes else "")
    )
    return 0


def bag_frames(path: str) -> tuple[Any, list[dict[str, Any]]]:
    """(Frames, episode records) of a bag: each step's odom with the map and goal of its
    episode and the obstacles and groups of the same stamp (else the latest before)."""
    import bisect

    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import OccupancyGrid, Odometry
    from sensor_msgs.msg import PointCloud2
    from std_msgs.msg import String

    from sango_msgs_py import MessageError, names
    from sango_msgs_py.episode import episode_from_msg
    from sango_msgs_py.grid_map import map_from_msg
    from sango_msgs_py.groups import groups_from_msg
    from sango_msgs_py.obstacles import obstacles_from_msg
    from sango_msgs_py.odom import goal_from_msg, odom_from_msg
    from sango_tools.cli.commands.demo import Frames
    from sango_tools.record import full_name, read_messages

    # Each topic with the message type the graph gives it (docs/ROS.md) and its decoder.
    read: dict[str, tuple[Any, Callable[[Any], Any]]] = {
        full_name(names.MAP): (OccupancyGrid, map_from_msg),
        full_name(names.GOAL_POSE): (PoseStamped, goal_from_msg),
        full_name(names.ODOM): (Odometry, odom_from_msg),
        full_name(names.OBSTACLES): (PointCloud2, obstacles_from_msg),
        full_name(names.GROUPS): (PointCloud2, groups_from_msg),
        full_name(names.EPISODE): (String, episode_from_msg),
    }
    decoders = {topic: decode for topic, (_, decode) in read.items()}
    by_topic: dict[str, dict[int, Any]] = {t: {} for t in decoders}
    outcomes: list[dict[str, Any]] = []
    for topic, _, msg in read_messages(path, {t: cls for t, (cls, _) in read.items()}):
        try:
            data = decoders[topic](msg)
        except MessageError:
            continue  # a malformed message draws nothing, as the nodes would reject it
        if topic == full_name(names.EPISODE):
            if data.get("outcome") != "reset":
                outcomes.append(data)
            continue
        by_topic[topic][data.stamp_ns] = data

    def latest(topic: str) -> Callable[[int], Any]:
        stamps = sorted(by_topic[topic])

        def at(stamp: int) -> Any:
            k = bisect.bisect_right(stamps, stamp)
            return by_topic[topic][stamps[k - 1]] if k else None

        return at

    grid_at, goal_at = latest(full_name(names.MAP)), latest(full_name(names.GOAL_POSE))
    people_at, groups_at = latest(full_name(names.OBSTACLES)), latest(full_name(names.GROUPS))
    frames = Frames()
    grid = goal = None
    for stamp, odom in sorted(by_topic[full_name(names.ODOM)].items()):
        g, gl = grid_at(stamp), goal_at(stamp)
        if g is not None and g is not grid:
            grid = g
            frames.on_map(g)
        if gl is not None and gl is not goal:
            goal = gl
            frames.on_goal(gl)
        # People and groups of this step (else the latest of this episode).
        start = goal.stamp_ns if goal is not None else 0
        for value, feed in (
            (people_at(stamp), frames.on_obstacles),
            (groups_at(stamp), frames.on_groups),
        ):
            feed(value if value is not None and value.stamp_ns >= start else None)
        frames.on_odom(odom)
    return frames, outcomes
