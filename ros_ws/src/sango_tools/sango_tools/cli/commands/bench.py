"""``sango bench sim|grouping|train|ros``: benchmarks that print what they measured."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("bench", help="benchmarks")
    bsub = p.add_subparsers(dest="bench", required=True, parser_class=type(p))
    s = bsub.add_parser("sim", help="simulator steps per second")
    s.add_argument("--scenario", default="cog-complex")
    s.add_argument("--steps", type=int, default=3000, help="timed env steps (default %(default)s)")
    s.add_argument("--scaling", action="store_true", help="also 10..1000 people in COG")
    s.add_argument(
        "--ceiling",
        action="store_true",
        help="also SB3 PPO on a trivial env in the same run, and the rates as ratios to it",
    )
    s.add_argument("--json", default=None)
    s.set_defaults(run=run_sim)
    g = bsub.add_parser("grouping", help="fast DBSCAN vs scikit-learn")
    g.add_argument("--json", default=None)
    g.set_defaults(run=run_grouping)
    t = bsub.add_parser("train", help="PPO training throughput vs a trivial-env ceiling")
    t.add_argument(
        "--scenario", default="cog-complex", help="a scenario or a training mix (env-1,env-2)"
    )
    t.add_argument(
        "--policy",
        default=None,
        help="a model zip: train's real workload (its observation, the social objective, "
        "a learner and env driven by its weights, so episodes are a trained agent's)",
    )
    t.add_argument("--steps", type=int, default=4096, help="steps per timed round")
    t.add_argument(
        "--rounds",
        type=int,
        default=3,
        help="interleaved rounds of training and ceiling (medians are reported)",
    )
    t.add_argument(
        "--env-processes",
        type=int,
        default=None,
        help="processes stepping the envs (default: train.env_processes)",
    )
    t.add_argument(
        "--learner-envs",
        type=int,
        default=None,
        help="envs in the learner's process, the rest split over the helpers (default: "
        "train.learner_envs, 0 = an even split)",
    )
    t.add_argument("--json", default=None)
    t.set_defaults(run=run_train)
    r = bsub.add_parser("ros", help="closed-loop latency of the three-node graph")
    r.add_argument("--dynamic", type=int, default=75)
    r.add_argument("--cycles", type=int, default=2000)
    r.add_argument("--executor", default="single", choices=("single", "events"))
    r.add_argument("--json", default=None)
    r.set_defaults(run=run_ros)


def _check_json(args: argparse.Namespace) -> None:
    """Before a benchmark runs: its --json can be written (the result is not lost after it),
    and it is not a file the benchmark reads (--policy, --config)."""
    from sango_tools.cli.checks import output_file

    output_file(args.json, "--json", args)


def _emit(result: dict[str, Any], path: str | None) -> int:
    text = json.dumps(result, indent=2)
    print(text)
    if path:
        from sango_tools.cli.outputs import write_text

        write_text(path, text + "\n")
    return 0


def _at_least_one(**values: int) -> None:
    from sango_tools.cli.errors import UsageError

    for name, v in values.items():
        if v < 1:
            raise UsageError(f"--{name} must be >= 1, got {v}")


def run_sim(args: argparse.Namespace) -> int:
    _check_json(args)
    from sango_tools.benchmarks import bench_sim, bench_sim_scaling

    _at_least_one(steps=args.steps)
    result = bench_sim(args.scenario, args.steps, ceiling=args.ceiling)
    if args.scaling:
        result["scaling"] = bench_sim_scaling()
    return _emit(result, args.json)


def run_grouping(args: argparse.Namespace) -> int:
    _check_json(args)
    from sango_tools.bench_grouping import bench_grouping

    return _emit(bench_grouping(), args.json)


def run_train(args: argparse.Namespace) -> int:
    _check_json(args)
    from sango_policy.training import TrainConfig
    from sango_tools.benchmarks import bench_train
    from sango_tools.cli.errors import UsageError

    _at_least_one(steps=args.steps, rounds=args.rounds)
    n_envs = TrainConfig().n_envs
    if args.env_processes is not None and not 1 <= args.env_processes <= n_envs:
        raise UsageError(f"--env-processes must be in 1..{n_envs}, got {args.env_processes}")
    procs = TrainConfig().env_processes if args.env_processes is None else args.env_processes
    if args.learner_envs is not None and not 0 <= args.learner_envs <= n_envs - procs + 1:
        raise UsageError(
            f"--learner-envs must be in 0..{n_envs - procs + 1} ({n_envs} envs in {procs} "
            f"processes), got {args.learner_envs}"
        )
    if args.policy is not None and not Path(args.policy).is_file():
        raise UsageError(f"--policy {args.policy}: model file not found")
    return _emit(
        bench_train(
            args.scenario,
            args.steps,
            args.env_processes,
            args.rounds,
            args.policy,
            learner_envs=args.learner_envs,
        ),
        args.json,
    )


def run_ros(args: argparse.Namespace) -> int:
    _check_json(args)
    from sango_tools.ros_bench import run_ros_bench

    _at_least_one(cycles=args.cycles)
    if args.dynamic < 0:
        from sango_tools.cli.errors import UsageError

        raise UsageError(f"--dynamic must be >= 0, got {args.dynamic}")
    return _emit(run_ros_bench(args.dynamic, args.cycles, args.executor), args.json)
