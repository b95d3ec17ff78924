"""Training curves as a table: per bin of env steps, mean discomfort, success, episode length
and return (of the reward that run trained on).

Usage: .venv/bin/python docs/results/curve_table.py [--bin 50000] RUN_DIR [RUN_DIR ...]
(each RUN_DIR holds the episodes.csv that `sango train` writes).
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+", type=Path)
    ap.add_argument("--bin", type=int, default=50_000, help="env steps per row")
    args = ap.parse_args()
    if args.bin < 1:
        print(f"error: --bin must be >= 1, got {args.bin}", file=sys.stderr)
        return 2
    print("| run | steps | episodes | discomfort | success % | episode steps | return |")
    print("|---|---|---|---|---|---|---|")
    for run in args.runs:
        path = run / "episodes.csv"
        if not path.is_file():
            print(f"error: {path}: no such file", file=sys.stderr)
            return 2
        bins: dict[int, list[dict[str, str]]] = {}
        with path.open() as f:
            for row in csv.DictReader(f):
                bins.setdefault(int(row["timesteps"]) // args.bin, []).append(row)
        for b in sorted(bins):
            rows = bins[b]
            n = len(rows)
            disc = sum(float(r["discomfort"]) for r in rows) / n
            succ = 100.0 * sum(int(r["success"]) for r in rows) / n
            length = sum(int(r["steps"]) for r in rows) / n
            ret = sum(float(r["return"]) for r in rows) / n
            span = f"{b * args.bin // 1000}k-{(b + 1) * args.bin // 1000}k"
            print(
                f"| {run.name} | {span} | {n} | {disc:.1f} | {succ:.0f} | {length:.1f} "
                f"| {ret:.0f} |"
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
