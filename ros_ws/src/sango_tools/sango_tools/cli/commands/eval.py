"""``sango eval``: metrics over N seeded episodes (table on stdout, optional JSON/JSONL)."""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import tempfile
from pathlib import Path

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
    from sango_policy.evaluation import evaluate, write_json
    from sango_tools.cli import checks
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

    # The trajectories go to a new file beside the one they are for, which replaces it once
    # the run is done: a run that fails or is stopped leaves an existing file as it was, and
    # no partial one. A symlink is followed (its target is replaced, with its permissions
    # kept), and what is not a regular file (a FIFO, /dev/stdout) is written directly.
    target = Path(args.trajectories).resolve() if args.trajectories else None
    direct = target is not None and target.exists() and not target.is_file()
    partial: Path | None = None
    traj = None
    if target is not None:
        if direct:
            traj = target.open("w")
        else:
            fd, name = tempfile.mkstemp(
                prefix=f".{target.name}.", suffix=".partial", dir=target.parent
            )
            partial = Path(name)
            traj = os.fdopen(fd, "w")
    try:
        result = evaluate(
            label, cfg, args.episodes, args.seed, args.policy, not args.no_grouping, traj, progress
        )
        if traj is not None:
            traj.close()
        if partial is not None and target is not None:
            if target.exists():
                shutil.copymode(target, partial)
            partial.replace(target)
    finally:
        if traj is not None:
            traj.close()
        if partial is not None:
            partial.unlink(missing_ok=True)
    sys.stderr.write("\n")
    print(
        f"{result['scenario']}  policy={result['policy']}  grouping={result['grouping']}  "
        f"episodes={result['episodes']}  seed={result['seed']}"
    )
    for k, v in result["metrics"].items():
        print(f"  {k:<30} {v:10.3f}")
    if args.json:
        write_json(result, args.json)
    else:
        print(json.dumps(result))
    return 0
