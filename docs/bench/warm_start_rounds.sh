#!/usr/bin/env bash
# The default configuration's 30k-step training run at another commit and at this checkout,
# alternating, for the warm start's share of the run (time before PPO starts).
#
# Usage (repository root, after make setup): bash docs/bench/warm_start_rounds.sh REV ROUNDS OUTDIR
# e.g. bash docs/bench/warm_start_rounds.sh e060194 2 docs/bench/train-30k/e060194-rounds
# REV is exported (git archive) with its own numba cache and primed by a 2,048-step run. Each
# round runs REV, then the checkout, one after the other, each
#   sango train --no-progress --seed 0 --scenario env-1,env-2,env-3 --steps 30000
# OUTDIR gets each run's run.json and bc.json (before-R-*, after-R-*) and summary.txt: per run
# the wall time, seconds before PPO (run.json's seconds_before_ppo, from train()'s call) and
# its share, the seconds from the command's launch to PPO's start (run.json's mtime) and their
# share, the warm start's parts (bc.json), and the sha256 of the final model's policy.pth and
# policy.optimizer.pth (the same at both commits when training is unchanged).
# CONFIG (default: none, the default configuration) is a training config both sides run with,
# e.g. CONFIG=docs/results/social/social.yaml (the shipped models' recipe: the predictive warm
# start) or CONFIG=docs/bench/social-two-processes.yaml (the same, envs in two processes).
set -euo pipefail
REV="${1:?revision}"
ROUNDS="${2:?rounds}"
OUT="${3:?output directory}"
PY="$(pwd)/.venv/bin/python"
HEAD_REV="$(git rev-parse --short HEAD)$(git diff --quiet HEAD -- . || echo +dirty)"  # the checkout as the runs start
WORK="$(mktemp -d)"
trap 'rm -rf "$WORK"' EXIT
mkdir -p "$OUT"
CFG=()
if [ -n "${CONFIG:-}" ]; then
  CFG=(--config "$(cd "$(dirname "$CONFIG")" && pwd)/$(basename "$CONFIG")")  # the checkout's file
fi
. "$(dirname "$0")/at_rev.sh"
export_rev "$WORK/src" "$REV"
before() { sango_at "$WORK/src" "$@"; }
before train --no-progress --seed 0 --scenario env-1,env-2,env-3 --steps 2048 "${CFG[@]}" \
  --out "$WORK/prime" > /dev/null
run() {  # side, round
  local dir="$WORK/$1-$2" t0 t1
  t0=$(date +%s.%N)
  if [ "$1" = before ]; then
    before train --no-progress --seed 0 --scenario env-1,env-2,env-3 --steps 30000 "${CFG[@]}" \
      --out "$dir" > /dev/null
  else
    .venv/bin/sango train --no-progress --seed 0 --scenario env-1,env-2,env-3 --steps 30000 \
      "${CFG[@]}" --out "$dir" > /dev/null
  fi
  t1=$(date +%s.%N)
  echo "$t0 $t1" > "$dir/wall"
  cp "$dir/run.json" "$OUT/$1-$2-run.json"
  cp "$dir/bc.json" "$OUT/$1-$2-bc.json"
}
for r in $(seq "$ROUNDS"); do
  run before "$r"
  run after "$r"
done
"$PY" - "$WORK" "$ROUNDS" "$(git rev-parse --short "$REV")" "$HEAD_REV" > "$OUT/summary.txt" <<'PYEOF'
import hashlib, json, os, sys, zipfile
work, rounds, rev, head = sys.argv[1], int(sys.argv[2]), sys.argv[3], sys.argv[4]
print("run, wall s, before PPO s (share), from launch to PPO s (share), demonstrations s, "
      "waited for them s, cloning s, sha256[:16] of policy.pth, of policy.optimizer.pth")
for r in range(1, rounds + 1):
    for side, name in (("before", rev), ("after", head)):
        d = f"{work}/{side}-{r}"
        t0, t1 = (float(x) for x in open(f"{d}/wall").read().split())
        pre = json.load(open(f"{d}/run.json"))["seconds_before_ppo"]
        bc = json.load(open(f"{d}/bc.json"))["seconds"]
        with zipfile.ZipFile(f"{d}/model.zip") as z:
            h = [hashlib.sha256(z.read(n)).hexdigest()[:16] for n in ("policy.pth", "policy.optimizer.pth")]
        wall = t1 - t0
        # run.json is written as PPO starts: from the command's launch to then, imports included
        launch = os.stat(f"{d}/run.json").st_mtime - t0
        print(f"{name} round {r}: {wall:.2f}, {pre:.2f} ({pre / wall:.1%}), "
              f"{launch:.2f} ({launch / wall:.1%}), {bc['demonstrations']:.2f}, "
              f"{bc['waited_for_demonstrations']:.2f}, {bc['cloning_and_dagger']:.2f}, "
              f"{h[0]}, {h[1]}")
PYEOF
cat "$OUT/summary.txt"
