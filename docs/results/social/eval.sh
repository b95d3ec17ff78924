#!/usr/bin/env bash
# The rows of docs/SOCIAL.md: the shipped (social-objective) models on env-1..3 and
# cog-complex, the greedy baseline (one algorithm since the node's and the evaluator's greedy
# were merged), and the generalisation eval on the unseen blueprint. 100 seeded episodes per
# row. Run from the repository root: bash docs/results/social/eval.sh [EPISODES]
set -euo pipefail
N="${1:-100}"
OUT=docs/results
M=sango_policy/sango_policy/models
for env in env-1 env-2 env-3 cog-complex; do
  .venv/bin/sango eval --scenario "$env" --episodes "$N" --json "$OUT/$env-sango.json" > /dev/null
  .venv/bin/sango eval --scenario "$env" --episodes "$N" --no-grouping --json "$OUT/$env-nogrouping.json" > /dev/null
done
for env in env-1 env-2 env-3; do
  .venv/bin/sango eval --scenario "$env" --episodes "$N" --policy greedy --json "$OUT/$env-greedy.json" > /dev/null
done
U="$OUT/unseen"
W=(--blueprint "$U/unseen.png" --dynamic 25 --grid-scale 0.6 --episodes "$N")
.venv/bin/sango eval "${W[@]}" --policy "$M/mosang-eval-grouping.zip" --json "$U/sango.json" > /dev/null
.venv/bin/sango eval "${W[@]}" --no-grouping --policy "$M/mosang-eval-nogrouping.zip" --json "$U/nogrouping.json" > /dev/null
.venv/bin/sango eval "${W[@]}" --policy "$OUT/paper/mosang-grouping.zip" --json "$U/paper-sango.json" > /dev/null
.venv/bin/sango eval "${W[@]}" --no-grouping --policy "$OUT/paper/mosang-nogrouping.zip" --json "$U/paper-nogrouping.json" > /dev/null
.venv/bin/sango eval "${W[@]}" --policy predictive --json "$U/predictive.json" > /dev/null
.venv/bin/sango eval "${W[@]}" --policy predictive --no-grouping --json "$U/predictive-nogrouping.json" > /dev/null
# The first objective's models (docs/SOCIAL.md, section 1), on seeds 500..529.
F=docs/results/social/first-run
for env in env-1 env-2 env-3; do
  .venv/bin/sango eval --scenario "$env" --episodes 30 --seed 500 --policy "$F/mix-grouping.zip" --json "$F/$env-sango.json" > /dev/null
  .venv/bin/sango eval --scenario "$env" --episodes 30 --seed 500 --no-grouping --policy "$F/mix-nogrouping.zip" --json "$F/$env-nogrouping.json" > /dev/null
done
