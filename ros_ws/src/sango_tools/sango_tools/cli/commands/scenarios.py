"""``sango scenarios``: the scenario names with one line each."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("scenarios", help="list scenario names")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from sango_sim.scenarios import SCENARIOS

    width = max(len(n) for n in SCENARIOS)
    for name, sc in SCENARIOS.items():
        print(f"{name:<{width}}  {sc.description}")
    return 0
