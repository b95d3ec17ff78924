"""``sango eval``: metrics over N seeded episodes (table on stdout, optional JSON/JSONL)."""

from __future__ import annotations

import argparse
import contextlib
import json
import sys

from sango_policy.agents.registry import PLANNED
from sango_tools.cli.commands.world_args import add_world_args, world_config


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("eval", help="evaluate a policy over N episodes")
    add_world_args(p)
    p.add_argument("--episodes", type=int, default=100, help="episodes (default %(default)s)")
    p.add_argument(
        "--seed", type=int, default=0, help="seed of the first episode; episode i uses seed + i"
    )
    p.add_argument(
        "--policy",
        default=None,
        help=f"model path or {'/'.join(PLANNED)} (default: the shipped model)",
    )
    p.add_argument("--no-grouping", action="store_true", help="the without-grouping agent")
    p.add_argument("--json", default=None, help="write the result JSON here")
    p.add_argument("--trajectories", default=None, help="write per-step JSONL here")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from sango_policy.evaluation import evaluate, result_json
    from sango_tools.cli import checks, outputs
    from sango_tools.cli.errors import UsageError

    if args.episodes < 1:
        raise UsageError(f"--episodes must be >= 1, got {args.episodes}")
    checks.seed(args.seed)
    checks.output_file(args.json, "--json", args)
    checks.output_file(args.trajectories, "--trajectories", args)
    label, cfg = world_config(args)

    def progress(k: int, outcome: str) -> None:
        sys.stderr.write(f"\repisode {k}/{args.episodes}: {outcome:<8}")
        sys.stderr.flush()

    # A run that fails or is stopped leaves an existing trajectories file as it was
    # (outputs.replacing).
    with contextlib.ExitStack() as stack:
        traj = (
            stack.enter_context(outputs.replacing(args.trajectories))
            if args.trajectories
            else None
        )
        result = evaluate(
            label, cfg, args.episodes, args.seed, args.policy, not args.no_grouping, traj, progress
        )
    sys.stderr.write("\n")
    print(
        f"{result['scenario']}  policy={result['policy']}  grouping={result['grouping']}  "
        f"episodes={result['episodes']}  seed={result['seed']}"
    )
    for k, v in result["metrics"].items():
        print(f"  {k:<30} {v:10.3f}")
    if args.json:
        outputs.write_text(args.json, result_json(result))
    else:
        print(json.dumps(result))
    return 0
