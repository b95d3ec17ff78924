#!/usr/bin/env bash
# Wall time of the shipped mix's training run at two commits, side by side on this machine.
#
# Usage (repository root, after make setup):
#   bash docs/bench/train_wall.sh BEFORE_REV AFTER_REV [STEPS] [EXTRA sango train ARGS...]
# e.g. bash docs/bench/train_wall.sh 2454933 HEAD 300000
#      ALONE=1 CONFIG=docs/bench/social-two-processes.yaml \
#        bash docs/bench/train_wall.sh 8865a2b HEAD 300000
# CONFIG (default docs/results/social/social.yaml) is the training config; with ALONE=1 the
# two runs go one after the other (before first), each with the whole machine, as a run that
# steps its envs in two processes needs.
#
# Each commit is exported (git archive) to its own temporary directory with its own numba
# cache, primed by a 2,048-step run (every kernel compiled), then the two runs of
#   sango train --seed 0 --config docs/results/social/social.yaml --scenario env-1,env-2,env-3
# start together, one per core (social.yaml steps the envs in one process), so that both share
# the machine alike. Prints one JSON object: per commit the wall time, the seconds before PPO
# started (the behaviour-cloning warm start and start-up: the first checkpoint of the warm
# start, bc_model.zip, is written when PPO starts), whether the two final models have the
# same weights and the after one the shipped model's, and whether episodes.csv is the same but
# for its wall-clock column (episodes, demonstrations and learning are meant to be identical).
set -euo pipefail
BEFORE="${1:?before revision}"
AFTER="${2:?after revision}"
STEPS="${3:-300000}"
shift $(( $# < 3 ? $# : 3 ))
PY="$(pwd)/.venv/bin/python"
. "$(dirname "$0")/at_rev.sh"
WORK="$(mktemp -d)"
trap 'rm -rf "$WORK"' EXIT
cat > "$WORK/prime.yaml" <<'EOF'
bc_demonstrator: predictive
bc_demo_steps: 300
observation:
  move_features: true
EOF
setup() {  # name, revision: export and prime
  local dir="$WORK/$1"
  export_rev "$dir" "$2"
  run_in "$1" train --no-progress --seed 0 --config "$WORK/prime.yaml" --out "$dir/prime" \
    --scenario env-1,env-2,env-3 --steps 2048 > /dev/null
}
run_in() { local name="$1"; shift; sango_at "$WORK/$name" "$@"; }  # that commit's CLI
timed() {  # name, then extra train arguments: one timed run, its start and end in files
  local name="$1"; shift
  local dir="$WORK/$name"
  date +%s.%N > "$dir/start_s"
  run_in "$name" train --no-progress --seed 0 --config "$CONFIG" \
    --out "$dir/run" --scenario env-1,env-2,env-3 --steps "$STEPS" "$@" > "$dir/train.log" 2>&1
  date +%s.%N > "$dir/end_s"
}
BEFORE_ID="$(git rev-parse --short "$BEFORE")"  # resolved now: HEAD may move during the runs
AFTER_ID="$(git rev-parse --short "$AFTER")"
CONFIG="${CONFIG:-docs/results/social/social.yaml}"
CONFIG="$(cd "$(dirname "$CONFIG")" && pwd)/$(basename "$CONFIG")"  # the checkout's file
setup before "$BEFORE_ID"
setup after "$AFTER_ID"
if [ "${ALONE:-0}" = 1 ]; then
  timed before "$@"
  timed after "$@"
else
  timed before "$@" &
  timed after "$@" &
  wait
fi
"$PY" - "$WORK" "$BEFORE_ID" "$AFTER_ID" "$STEPS" "${ALONE:-0}" "$CONFIG" <<'EOF'
import json, os, sys
import torch
from sango_policy.agents.ppo import load_ppo
work, before, after, steps, alone, config = sys.argv[1:]
out = {"steps": int(steps), "config": os.path.relpath(config), "side_by_side": alone != "1"}
for name, rev in (("before", before), ("after", after)):
    d = os.path.join(work, name)
    t0, t1 = (float(open(os.path.join(d, f)).read()) for f in ("start_s", "end_s"))
    bc = os.path.join(d, "run", "bc_model.zip")
    out[name] = {
        "revision": rev,
        "wall_s": round(t1 - t0, 1),
        "seconds_before_ppo": round(os.path.getmtime(bc) - t0, 1) if os.path.exists(bc) else None,
    }
a, b = (load_ppo(os.path.join(work, n, "run", "model.zip")).policy.state_dict() for n in ("before", "after"))
out["same_weights"] = all(torch.equal(a[k], b[k]) for k in a)
shipped = load_ppo("sango_policy/sango_policy/models/mosang-eval-grouping.zip").policy.state_dict()
out["after_equals_shipped_model"] = all(torch.equal(shipped[k], b[k]) for k in b)


def episodes(name):  # episodes.csv without its wall-clock column
    with open(os.path.join(work, name, "run", "episodes.csv")) as f:
        return [line.rsplit(",", 1)[0] for line in f]


e_before, e_after = episodes("before"), episodes("after")
out["episodes"] = len(e_after) - 1
out["same_episodes"] = e_before == e_after
out["wall_ratio_after_before"] = round(out["after"]["wall_s"] / out["before"]["wall_s"], 3)
print(json.dumps(out, indent=2))
EOF
