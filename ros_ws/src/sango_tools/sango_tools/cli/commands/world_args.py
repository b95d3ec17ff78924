"""Shared ``--scenario | --blueprint`` arguments of eval and render."""

from __future__ import annotations

import argparse
from pathlib import Path

from sango_sim.config import SimConfig


def add_world_args(p: argparse.ArgumentParser) -> None:
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--scenario", help="a name from `sango scenarios`")
    g.add_argument("--blueprint", help="a blueprint image (PNG/JPEG): black walls, white floor")
    p.add_argument("--dynamic", type=int, default=None, help="people (with --blueprint)")
    p.add_argument("--grid-scale", type=float, default=None, help="blueprint rescale factor")
    p.add_argument("--config", default=None, help="YAML file overriding scenario parameters")


def world_config(args: argparse.Namespace) -> tuple[str, SimConfig]:
    """(label, config) from the parsed world arguments."""
    from sango_sim.params import load_yaml, override
    from sango_sim.scenarios import blueprint_config, scenario_config
    from sango_tools.cli.errors import UsageError

    if args.scenario:
        if args.dynamic is not None or args.grid_scale is not None:
            raise UsageError("--dynamic and --grid-scale go with --blueprint, not --scenario")
        label, cfg = args.scenario, scenario_config(args.scenario)
    else:
        if args.dynamic is not None and args.dynamic < 0:
            raise UsageError(f"--dynamic must be >= 0, got {args.dynamic}")
        if args.grid_scale is not None and args.grid_scale <= 0:
            raise UsageError(f"--grid-scale must be > 0, got {args.grid_scale}")
        label = Path(args.blueprint).name
        cfg = blueprint_config(args.blueprint, args.dynamic, args.grid_scale)
    if args.config:
        cfg = override(cfg, load_yaml(args.config))
    return label, cfg
