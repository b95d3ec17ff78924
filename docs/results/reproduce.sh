#!/usr/bin/env bash
# Reproduces docs/RESULTS.md's tables: 100 seeded episodes per row, the shipped models.
# Usage: bash docs/results/reproduce.sh [EPISODES]   (from the repository root, after make setup)
set -euo pipefail
N="${1:-100}"
OUT=docs/results
for env in env-1 env-2 env-3; do
  .venv/bin/sango eval --scenario "$env" --episodes "$N" --json "$OUT/$env-sango.json" > /dev/null
  .venv/bin/sango eval --scenario "$env" --episodes "$N" --no-grouping --json "$OUT/$env-nogrouping.json" > /dev/null
  .venv/bin/sango eval --scenario "$env" --episodes "$N" --policy astar --json "$OUT/$env-astar.json" > /dev/null
  .venv/bin/sango eval --scenario "$env" --episodes "$N" --policy greedy --json "$OUT/$env-greedy.json" > /dev/null
  .venv/bin/sango eval --scenario "$env" --episodes "$N" --policy waypoint --json "$OUT/$env-waypoint.json" > /dev/null
  .venv/bin/sango eval --scenario "$env" --episodes "$N" --policy predictive --json "$OUT/$env-predictive.json" > /dev/null
  .venv/bin/sango eval --scenario "$env" --episodes "$N" --policy predictive --no-grouping --json "$OUT/$env-predictive-nogrouping.json" > /dev/null
done
.venv/bin/sango eval --scenario cog-complex --episodes "$N" --json "$OUT/cog-complex-sango.json" > /dev/null
.venv/bin/sango eval --scenario cog-complex --episodes "$N" --no-grouping --json "$OUT/cog-complex-nogrouping.json" > /dev/null
.venv/bin/sango eval --scenario cog-complex --episodes "$N" --policy astar --json "$OUT/cog-complex-astar.json" > /dev/null
.venv/bin/sango eval --scenario cog-complex --episodes "$N" --policy predictive --json "$OUT/cog-complex-predictive.json" > /dev/null
.venv/bin/sango eval --scenario cog-complex --episodes "$N" --policy predictive --no-grouping --json "$OUT/cog-complex-predictive-nogrouping.json" > /dev/null
A="$OUT/ablation"
for env in env-1 env-2 env-3; do
  .venv/bin/sango eval --scenario "$env" --episodes "$N" --policy "$A/g99-gexp5-grouping.zip" --json "$A/$env-g99-gexp5-grouping.json" > /dev/null
  .venv/bin/sango eval --scenario "$env" --episodes "$N" --no-grouping --policy "$A/g99-nogrouping.zip" --json "$A/$env-g99-nogrouping.json" > /dev/null
done
.venv/bin/sango report "$A"/env-*.json
R="$OUT/react"  # the same shipped models, people who see and avoid the robot
for env in env-1 env-2 env-3; do
  .venv/bin/sango eval --scenario "$env" --episodes "$N" --config "$R/people-react.yaml" --json "$R/$env-sango.json" > /dev/null
  .venv/bin/sango eval --scenario "$env" --episodes "$N" --no-grouping --config "$R/people-react.yaml" --json "$R/$env-nogrouping.json" > /dev/null
done
for env in env-1 env-2 env-3; do  # models trained with reacting people, evaluated with them
  .venv/bin/sango eval --scenario "$env" --episodes "$N" --config "$R/people-react.yaml" --policy "$R/react-trained-grouping.zip" --json "$R/$env-react-trained-grouping.json" > /dev/null
  .venv/bin/sango eval --scenario "$env" --episodes "$N" --no-grouping --config "$R/people-react.yaml" --policy "$R/react-trained-nogrouping.zip" --json "$R/$env-react-trained-nogrouping.json" > /dev/null
done
.venv/bin/sango report "$R"/env-*.json
bash "$OUT/planner/eval.sh" "$N"  # PPO from planner demonstrations
.venv/bin/sango report "$OUT"/planner/env-1-*.json "$OUT"/planner/env-2-*.json "$OUT"/planner/env-3-*.json
bash "$OUT/moves/eval.sh" "$N"  # per-move risk features, gamma 0.97 and 0.999
.venv/bin/sango report "$OUT"/moves/env-*.json
.venv/bin/python "$OUT/discounted_return.py" 50  # what PPO maximises: returns per discount
.venv/bin/sango report "$OUT"/env-1-*.json "$OUT"/env-2-*.json "$OUT"/env-3-*.json "$OUT"/cog-complex-*.json
