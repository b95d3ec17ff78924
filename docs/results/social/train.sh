#!/usr/bin/env bash
# Trains the four shipped models under the social objective (sango_policy/reward.py,
# reward_preset: social, the TrainConfig default) with the settings of social.yaml, one command
# per model, and copies them into sango_policy/models. Run from the repository root after
# make setup. Each command's wall time is written next to its run (runs/<name>/wall_s).
set -euo pipefail
STEPS="${STEPS:-300000}"
COG_STEPS="${COG_STEPS:-150000}"
CFG=docs/results/social/social.yaml
run() {  # name, then the sango train arguments
  local name="$1"; shift
  local t0; t0=$(date +%s)
  .venv/bin/sango train --no-progress --seed 0 --config "$CFG" --out "runs/$name" "$@"
  echo $(( $(date +%s) - t0 )) > "runs/$name/wall_s"
}
pids=()
run social-mix-grouping --scenario env-1,env-2,env-3 --steps "$STEPS" & pids+=($!)
run social-mix-nogrouping --scenario env-1,env-2,env-3 --no-grouping --steps "$STEPS" & pids+=($!)
run social-cog-grouping --scenario cog-complex --steps "$COG_STEPS" & pids+=($!)
run social-cog-nogrouping --scenario cog-complex --no-grouping --steps "$COG_STEPS" & pids+=($!)
for pid in "${pids[@]}"; do
  wait "$pid"  # a run that failed (e.g. into a directory that holds one) stops the script here
done
cp runs/social-mix-grouping/model.zip sango_policy/sango_policy/models/mosang-eval-grouping.zip
cp runs/social-mix-nogrouping/model.zip sango_policy/sango_policy/models/mosang-eval-nogrouping.zip
cp runs/social-cog-grouping/model.zip sango_policy/sango_policy/models/cog-complex-grouping.zip
cp runs/social-cog-nogrouping/model.zip sango_policy/sango_policy/models/cog-complex-nogrouping.zip
