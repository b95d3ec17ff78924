#!/usr/bin/env bash
# Evaluates the planner warm-start models (docs/RESULTS.md, "PPO from planner demonstrations").
# Usage: bash docs/results/planner/eval.sh [EPISODES] [NAME...]   (default 100; cv cvs pred pred-strong dagger)
set -euo pipefail
N="${1:-100}"; shift || true
P=docs/results/planner
[ "$#" -gt 0 ] || set -- cv cvs pred pred-strong dagger
for name in "$@"; do
  for env in env-1 env-2 env-3; do
    .venv/bin/sango eval --scenario "$env" --episodes "$N" --policy "$P/$name-grouping.zip" --json "$P/$env-$name-grouping.json" > /dev/null
    .venv/bin/sango eval --scenario "$env" --episodes "$N" --no-grouping --policy "$P/$name-nogrouping.zip" --json "$P/$env-$name-nogrouping.json" > /dev/null
    if [ -f "$P/$name-grouping-bc.zip" ]; then
      .venv/bin/sango eval --scenario "$env" --episodes "$N" --policy "$P/$name-grouping-bc.zip" --json "$P/$env-$name-grouping-bc.json" > /dev/null
      .venv/bin/sango eval --scenario "$env" --episodes "$N" --no-grouping --policy "$P/$name-nogrouping-bc.zip" --json "$P/$env-$name-nogrouping-bc.json" > /dev/null
    fi
  done
done
