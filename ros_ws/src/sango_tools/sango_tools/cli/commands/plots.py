"""``sango plots --logs DIR --out DIR``: training-progress PNGs."""

from __future__ import annotations

import argparse
from pathlib import Path


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("plots", help="training-progress figures from run logs")
    p.add_argument("--logs", required=True, help="directory holding run dirs with episodes.csv")
    p.add_argument("--out", required=True)
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from sango_tools.cli.checks import output_dir
    from sango_tools.plots import make_plots

    output_dir(args.out, "--out")

    for p in make_plots(Path(args.logs), Path(args.out)):
        print(p)
    return 0
