#!/usr/bin/env bash
# Reproduces docs/RESULTS.md's tables: 100 seeded episodes per row. The shipped models are
# trained under the social objective (docs/SOCIAL.md); docs/results/paper/ holds the models
# trained under the paper's reward, which the sections before docs/SOCIAL.md measured.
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
P="$OUT/paper"  # the paper-reward agents on the same episodes
for env in env-1 env-2 env-3; do
  .venv/bin/sango eval --scenario "$env" --episodes "$N" --policy "$P/mosang-grouping.zip" --json "$P/$env-sango.json" > /dev/null
  .venv/bin/sango eval --scenario "$env" --episodes "$N" --no-grouping --policy "$P/mosang-nogrouping.zip" --json "$P/$env-nogrouping.json" > /dev/null
done
.venv/bin/sango eval --scenario cog-complex --episodes "$N" --policy "$P/cog-complex-grouping.zip" --json "$P/cog-complex-sango.json" > /dev/null
.venv/bin/sango eval --scenario cog-complex --episodes "$N" --no-grouping --policy "$P/cog-complex-nogrouping.zip" --json "$P/cog-complex-nogrouping.json" > /dev/null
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
R="$OUT/react"  # the paper-reward models, people who see and avoid the robot
for env in env-1 env-2 env-3; do
  .venv/bin/sango eval --scenario "$env" --episodes "$N" --config "$R/people-react.yaml" --policy "$P/mosang-grouping.zip" --json "$R/$env-sango.json" > /dev/null
  .venv/bin/sango eval --scenario "$env" --episodes "$N" --no-grouping --config "$R/people-react.yaml" --policy "$P/mosang-nogrouping.zip" --json "$R/$env-nogrouping.json" > /dev/null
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
U="$OUT/unseen"  # a blueprint no model trained on (docs/results/unseen/make_unseen.py)
W=(--blueprint "$U/unseen.png" --dynamic 25 --grid-scale 0.6 --episodes "$N")
.venv/bin/sango eval "${W[@]}" --policy sango_policy/sango_policy/models/mosang-eval-grouping.zip --json "$U/sango.json" > /dev/null
.venv/bin/sango eval "${W[@]}" --no-grouping --policy sango_policy/sango_policy/models/mosang-eval-nogrouping.zip --json "$U/nogrouping.json" > /dev/null
.venv/bin/sango eval "${W[@]}" --policy "$P/mosang-grouping.zip" --json "$U/paper-sango.json" > /dev/null
.venv/bin/sango eval "${W[@]}" --no-grouping --policy "$P/mosang-nogrouping.zip" --json "$U/paper-nogrouping.json" > /dev/null
.venv/bin/sango eval "${W[@]}" --policy predictive --json "$U/predictive.json" > /dev/null
.venv/bin/sango eval "${W[@]}" --policy predictive --no-grouping --json "$U/predictive-nogrouping.json" > /dev/null
.venv/bin/sango report "$U"/*.json
