"""``sango report FILE.json ...``: a Markdown table of eval results."""

from __future__ import annotations

import argparse
from pathlib import Path


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("report", help="Markdown table from `sango eval --json` files")
    p.add_argument("files", nargs="+")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from sango_tools.report import results_table

    print(results_table([Path(f) for f in args.files]))
    return 0
