"""``sango train``: PPO with progress bar, TensorBoard, CSV episode log, checkpoints."""

from __future__ import annotations

import argparse
from pathlib import Path


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("train", help="train a PPO agent")
    p.add_argument(
        "--scenario",
        required=True,
        help="scenario name, or several joined by commas (one drawn per episode)",
    )
    p.add_argument("--no-grouping", action="store_true", help="the without-grouping agent")
    p.add_argument(
        "--steps",
        type=int,
        default=250_000,
        help="PPO env steps, after the warm start (default %(default)s)",
    )
    p.add_argument(
        "--seed",
        type=int,
        default=0,
        help="seed of envs, demonstrations and PPO (default %(default)s)",
    )
    p.add_argument("--out", default=None, help="run directory (default runs/<scenario>-...)")
    p.add_argument("--resume", default=None, help="run directory whose checkpoint to continue")
    p.add_argument("--no-progress", action="store_true", help="no progress bar (for logs)")
    p.add_argument(
        "--config",
        default=None,
        help="YAML overriding TrainConfig fields (e.g. gamma: 0.99), RewardConfig fields "
        "under a 'reward:' key (e.g. reward: {group_exp: 5.0}), ObservationConfig fields under "
        "'observation:' (e.g. observation: {move_features: true}) and the scenarios' SimConfig "
        "under a 'sim:' key (e.g. sim: {people: {react_to_robot: true}})",
    )
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from sango_policy.training import train
    from sango_sim.scenarios import get_scenario
    from sango_tools.cli import checks
    from sango_tools.cli.errors import UsageError

    names = tuple(s.strip() for s in args.scenario.split(",") if s.strip())
    if not names:
        raise UsageError(f"--scenario {args.scenario!r}: give at least one scenario name")
    for n in names:
        get_scenario(n)  # unknown names list the valid ones
    if args.steps < 1:
        raise UsageError(f"--steps must be >= 1, got {args.steps}")
    checks.seed(args.seed)
    checks.output_dir(args.out, "--out")
    checks.output_dir(args.resume, "--resume")
    grouping = not args.no_grouping
    tag = f"{names[0] if len(names) == 1 else 'mix'}-{'grouping' if grouping else 'nogrouping'}"
    out = Path(args.out or (args.resume or f"runs/{tag}"))
    cfg = None
    train_fields: tuple[str, ...] | None = None
    reward_fields: tuple[str, ...] | None = None
    reward = None
    sim_overrides = None
    observation = None
    if args.config:
        from sango_policy.reward import RewardConfig
        from sango_policy.training import TrainConfig
        from sango_sim.params import from_dict, load_yaml

        data = dict(load_yaml(args.config))
        over = data.pop("reward", None)
        if over is not None and not isinstance(over, dict):
            raise UsageError(f"{args.config}: 'reward' must be a mapping of RewardConfig fields")
        obs_over = data.pop("observation", None)
        if obs_over is not None:
            if not isinstance(obs_over, dict):
                raise UsageError(
                    f"{args.config}: 'observation' must be a mapping of ObservationConfig fields"
                )
            from sango_policy.observation import ObservationConfig

            observation = from_dict(ObservationConfig, obs_over, prefix="observation.")
        sim = data.pop("sim", None)
        if sim is not None:
            if not isinstance(sim, dict):
                raise UsageError(f"{args.config}: 'sim' must map SimConfig sections to values")
            from sango_policy.env import scenario_config_with

            for n in names:
                scenario_config_with(n, sim)  # validate now: errors name the parameter
            sim_overrides = sim
        # A resumed run takes the TrainConfig fields named here, the rest from its run.json.
        cfg = from_dict(TrainConfig, data, prefix="train.") if data else None
        train_fields = tuple(data)
        if over:
            from dataclasses import asdict

            from sango_policy.reward import reward_preset

            base = asdict(reward_preset((cfg or TrainConfig()).reward_preset))
            reward = from_dict(RewardConfig, {**base, **over}, prefix="reward.")
            reward_fields = tuple(over)  # a resumed run keeps the rest of its own reward
    final = train(
        names,
        grouping,
        args.steps,
        args.seed,
        out,
        cfg=cfg,
        resume=Path(args.resume) if args.resume else None,
        train_fields=train_fields,
        reward_fields=reward_fields,
        progress=not args.no_progress,
        reward=reward,
        sim_overrides=sim_overrides,
        observation=observation,
    )
    print(f"model: {final}")
    return 0
