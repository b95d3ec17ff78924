"""``sango render``: one episode to GIF/MP4 (groups drawn cyan, previous ones dark green)."""

from __future__ import annotations

import argparse

from sango_tools.cli.commands.world_args import add_world_args, world_config


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("render", help="render one episode to a GIF or MP4")
    add_world_args(p)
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
