#!/usr/bin/env bash
# Evaluates the move-feature models (docs/RESULTS.md, "Per-move risk features and the discount").
# Usage: bash docs/results/moves/eval.sh [EPISODES] [NAME...]   (default 100; moves moves-g999 moves-g999-1m)
set -euo pipefail
N="${1:-100}"; shift || true
P=docs/results/moves
[ "$#" -gt 0 ] || set -- moves moves-g999 moves-g999-1m
for name in "$@"; do
  for env in env-1 env-2 env-3; do
    .venv/bin/sango eval --scenario "$env" --episodes "$N" --policy "$P/$name-grouping.zip" --json "$P/$env-$name-grouping.json" > /dev/null
    .venv/bin/sango eval --scenario "$env" --episodes "$N" --no-grouping --policy "$P/$name-nogrouping.zip" --json "$P/$env-$name-nogrouping.json" > /dev/null
  done
done
