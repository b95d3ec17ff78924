#!/bin/bash
# Fewer warm-start pairs as a way to the issue's "< 20 % before PPO": the default 30k-step
# recipe with 30,000 (the default) and 10,000 demonstration pairs, training seeds 0-2, each
# model evaluated on env-1..3, 100 episodes from seed 70000 (no value was tuned on them).
# Usage: bash docs/bench/fewer_pairs.sh [DIR]   (output: docs/bench/fewer-pairs.txt)
set -euo pipefail
cd "$(dirname "$0")/../.."
DIR=${1:-$(mktemp -d)}
mkdir -p "$DIR"
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST ROS_DOMAIN_ID=91
for S in 0 1 2; do for D in 30000 10000; do
  out=$DIR/run-$S-$D
  rm -rf "$out"
  printf 'bc_demo_steps: %s\n' "$D" > "$DIR/cfg-$D.yaml"
  t0=$EPOCHREALTIME
  .venv/bin/sango train --no-progress --seed "$S" --scenario env-1,env-2,env-3 --steps 30000 \
    --out "$out" --config "$DIR/cfg-$D.yaml" > "$DIR/train-$S-$D.log" 2>&1
  .venv/bin/python -c "print($EPOCHREALTIME - $t0)" > "$DIR/wall-$S-$D"
  for E in env-1 env-2 env-3; do
    .venv/bin/sango eval --scenario "$E" --episodes 100 --seed 70000 --policy "$out/model.zip" \
      --json "$DIR/eval-$S-$D-$E.json" > /dev/null
  done
done; done
.venv/bin/python - "$DIR" <<'PY'
import json, statistics as st, sys
d = sys.argv[1]
keys = ["success_pct", "collision_pct", "dynamic_collision_pct", "group_intrusion_pct",
        "discomfort", "timeout_pct", "path_length_steps"]
print("default 30k-step recipe (sango train --seed S --scenario env-1,env-2,env-3 --steps 30000"
      " --config 'bc_demo_steps: D')")
print("each model: sango eval --scenario E --episodes 100 --seed 70000; means over env-1..3")
print(f"{'D':>6} {'S':>2} {'before PPO s':>12} {'wall s':>7} {'share':>6} {'demos s':>7} {'bc acc':>6} "
      + " ".join(f"{k[:12]:>12}" for k in keys))
for D in (30000, 10000):
    for S in (0, 1, 2):
        run = json.load(open(f"{d}/run-{S}-{D}/run.json"))
        bc = json.load(open(f"{d}/run-{S}-{D}/bc.json"))
        wall = float(open(f"{d}/wall-{S}-{D}").read())
        m = [json.load(open(f"{d}/eval-{S}-{D}-{E}.json"))["metrics"] for E in ("env-1", "env-2", "env-3")]
        vals = [st.mean(x[k] for x in m) for k in keys]
        print(f"{D:>6} {S:>2} {run['seconds_before_ppo']:>12.1f} {wall:>7.1f} "
              f"{run['seconds_before_ppo'] / wall:>6.1%} {bc['seconds']['demonstrations']:>7.1f} "
              f"{bc['accuracy']:>6.3f} "
              + " ".join(f"{v:>12.2f}" for v in vals))
PY
